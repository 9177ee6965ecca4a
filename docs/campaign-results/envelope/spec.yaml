# The envelope of both shipped scenarios and both controllers (docs/seamanship.md): 12 absolute
# wind directions x 5 true-wind speeds from 4 to 14 m/s x 2 sea states (a calm sea state 1, and
# the roughest sea the autopilot is specified for at that wind: 3 below 6 m/s, 5 below 10, 6
# above), gusts on, one seed: 480 runs. The time limit allows light air upwind (the rectangle
# takes up to ~3000 s at 4 m/s); about an hour of wall time on 2 cores.
#   python -m tools.campaign missions/campaigns/envelope.yaml --out runs/envelope
#   python -m tools.campaign report runs/envelope
name: envelope
description: Both shipped scenarios, both controllers, 12 directions x 5 speeds x 2 sea states.
scenarios:
  - ../paper_comparative_crosswind.yaml
  - ../paper_rectangle.yaml
controllers: [paper, baseline]
wind:
  speeds_mps: [4, 6.5, 9, 11.5, 14]
  directions: {from_deg: {start: 0, stop: 330, step: 30}}
sea_states: [1, rough]
gusts: [true]
seeds: [1]
start_states: [scenario]
max_time_s: 7000
wall_timeout_s: 900
