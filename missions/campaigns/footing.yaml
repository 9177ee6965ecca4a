# Footing in a seaway (SAIL_FOOT_MAX, docs/seamanship.md#footing): off against the default 8 deg.
# Both shipped scenarios, paper controller, 9, 11.5 and 14 m/s in the roughest sea specified
# (5, 6, 6), 12 directions, seed 1: 72 runs per variant, about 15 minutes on 2 cores.
#   python -m tools.campaign missions/campaigns/footing.yaml --out runs/footing
name: footing
description: Footing in a seaway off and at 8 deg, 9-14 m/s, rough sea, paper controller.
scenarios:
  - ../paper_comparative_crosswind.yaml
  - ../paper_rectangle.yaml
controllers: [paper]
wind:
  speeds_mps: [9, 11.5, 14]
  directions: {from_deg: {start: 0, stop: 330, step: 30}}
sea_states: [rough]
gusts: [true]
seeds: [1]
start_states: [scenario]
max_time_s: 7000
wall_timeout_s: 900
overrides:
  list:
    - {guidance.foot_max_deg: 0}
    - {}
