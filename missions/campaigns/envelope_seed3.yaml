# The envelope of envelope.yaml (both shipped scenarios, both controllers, 12 wind directions x
# 4-14 m/s x a calm and the roughest specified sea, gusts) at a third seed: 480 runs
# (docs/results.md, "A third seed of the whole envelope").
#   python -m tools.campaign missions/campaigns/envelope_seed3.yaml --out runs/envelope_seed3
#   python -m tools.campaign report runs/envelope_seed3
name: envelope_seed3
description: The envelope of envelope.yaml at seed 3.
scenarios:
  - ../paper_comparative_crosswind.yaml
  - ../paper_rectangle.yaml
controllers: [paper, baseline]
wind:
  speeds_mps: [4, 6.5, 9, 11.5, 14]
  directions: {from_deg: {start: 0, stop: 330, step: 30}}
sea_states: [1, rough]
gusts: [true]
seeds: [3]
start_states: [scenario]
max_time_s: 7000
wall_timeout_s: 900
