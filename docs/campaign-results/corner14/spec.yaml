# The hardest corner of the envelope, 14 m/s in a sea state 6, over three seeds: both shipped
# scenarios, paper controller, 12 directions: the defaults, and the sheet following the vane
# (FDSC_AWA_ROLL_H 0, docs/controller.md#roll-share): 144 runs (docs/results.md, "More seeds at
# the hardest corner"). The tack-speed variants of docs/guidance.md were sailed with this spec at
# seeds 1-2 and their overrides in the list.
#   python -m tools.campaign missions/campaigns/corner14.yaml --out runs/corner14
name: corner14
description: 14 m/s, sea state 6, seeds 1-3, paper controller; with and without the roll's share.
scenarios:
  - ../paper_comparative_crosswind.yaml
  - ../paper_rectangle.yaml
controllers: [paper]
wind:
  speeds_mps: [14]
  directions: {from_deg: {start: 0, stop: 330, step: 30}}
sea_states: [6]
gusts: [true]
seeds: [1, 2, 3]
start_states: [scenario]
max_time_s: 7000
wall_timeout_s: 900
overrides:
  list:
    - {}
    - {gains.paper.awa_roll_height: 0.0}
