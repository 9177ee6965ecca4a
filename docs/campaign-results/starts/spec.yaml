# Any start (docs/seamanship.md): the comparative crosswind leg from the three made-up starts of
# the campaign tool (head to wind at rest, and 50 deg off the wind at 1 m/s on either tack),
# 8 wind directions x 3 wind speeds, the roughest sea specified at each wind, gusts on, both
# controllers, one seed: 144 runs, about 15 minutes on 2 free cores.
#   python -m tools.campaign missions/campaigns/starts.yaml --out runs/starts
#   python -m tools.campaign report runs/starts
name: starts
description: Comparative crosswind leg from rest head to wind and from either tack, 8 x 3 winds.
scenarios:
  - ../paper_comparative_crosswind.yaml
controllers: [paper, baseline]
wind:
  speeds_mps: [4, 9, 14]
  directions: {from_deg: {start: 0, stop: 315, step: 45}}
sea_states: [rough]
gusts: [true]
seeds: [1]
start_states: [head_to_wind, port_tack, starboard_tack]
start: {tack_angle_deg: 50, surge_mps: 1.0}
max_time_s: 5000
wall_timeout_s: 900
