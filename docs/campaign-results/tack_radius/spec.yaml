# The trigger's turn excursion (TACK_LEAD + TACK_RADIUS / GYBE_RADIUS, docs/guidance.md#param-tack-radius):
# learned radii (default), fixed radii, and a lead time alone (T = 4 s, no arc, as before the
# radius), on the rectangle in light air (4 and 6.5 m/s, where the tacks are slowest), 12 wind
# directions, the roughest sea specified, paper controller: 72 runs.
#   python -m tools.campaign missions/campaigns/tack_radius.yaml --out runs/tack_radius
name: tack_radius
description: Rectangle, paper controller, 4 and 6.5 m/s, rough sea; the trigger's turn excursion.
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
    - {guidance.TACK_RAD_LEARN: 0}
    - {guidance.TACK_LEAD: 4.0, guidance.TACK_RADIUS: 0.0, guidance.GYBE_RADIUS: 0.0}
