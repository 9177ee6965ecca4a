# The rectangle in light air and in a gale (4 and 14 m/s), the roughest sea specified at each,
# 12 wind directions, paper controller: the tack-speed and ILOS refinements of docs/guidance.md
# switched off in turn (docs/results.md, "Rectangle: tacking refinements").
#   python -m tools.campaign missions/campaigns/rectangle_tacking.yaml --out runs/rectangle_tacking
name: rectangle_tacking
description: Rectangle, paper controller, 4 and 14 m/s, rough sea; tack speed and ILOS variants.
scenarios: [../paper_rectangle.yaml]
controllers: [paper]
wind:
  speeds_mps: [4, 14]
  directions: {from_deg: {start: 0, stop: 330, step: 30}}
sea_states: [rough]
gusts: [true]
seeds: [1]
start_states: [scenario]
max_time_s: 7000
wall_timeout_s: 900
overrides:
  list:
    - {}
    - {guidance.tack_steady_ratio: 0.0}
    - {guidance.tack_steady_ratio: 0.0, guidance.tack_foot_angle: 0.0}
    - {guidance.ilos_anti_windup: false}
