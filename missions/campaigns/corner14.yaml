# The hardest corner of the envelope, 14 m/s in a sea state 6, over two seeds: both shipped
# scenarios, paper controller, 12 directions: the defaults (TACK_STEADY_WAIT 30 s) and the
# tack-speed variants tried against the stalled tacks there (docs/results.md, "A second seed at the hardest corner"): 144 runs.
#   python -m tools.campaign missions/campaigns/corner14.yaml --out runs/corner14
name: corner14
description: 14 m/s, sea state 6, seeds 1-2, paper controller; tack-speed variants.
scenarios:
  - ../paper_comparative_crosswind.yaml
  - ../paper_rectangle.yaml
controllers: [paper]
wind:
  speeds_mps: [14]
  directions: {from_deg: {start: 0, stop: 330, step: 30}}
sea_states: [6]
gusts: [true]
seeds: [1, 2]
start_states: [scenario]
max_time_s: 7000
wall_timeout_s: 900
overrides:
  list:
    - {}
    - {guidance.TACK_STEADY_WAIT: 0}
    - {guidance.TACK_SPD_STEADY: 1.0}
