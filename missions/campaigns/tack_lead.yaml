# The learned tack lead (TACK_LEAD_MAX, docs/guidance.md#param-tack-lead) against the fixed 4 s
# lead, on the rectangle in light air (4 and 6.5 m/s, where the tacks are slowest), 12 wind
# directions, the roughest sea specified, paper controller: 48 runs.
#   python -m tools.campaign missions/campaigns/tack_lead.yaml --out runs/tack_lead
name: tack_lead
description: Rectangle, paper controller, 4 and 6.5 m/s, rough sea; learned vs fixed tack lead.
scenarios: [../paper_rectangle.yaml]
controllers: [paper]
wind:
  speeds_mps: [4, 6.5]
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
    - {guidance.maneuver_lead_max: 4.0}
