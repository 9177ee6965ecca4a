# A short scenario for campaign tests, smoke runs and the campaign benchmark: one 300 m leg due
# north, started from rest-ish on the leg's start point. With the campaign's wind directions
# given relative to this leg (twa_deg), every true-wind angle is one run of 20-200 s simulated.
name: short_leg
description: >-
  One 300 m leg due north, set speed 4.0 m/s, 8.5 m/s wind from the west (abeam), gusts, sea
  state 3; at most 200 s.
home: {lat_deg: 38.8700, lon_deg: 121.5300}
waypoints:
  - [0, 0]
  - [300, 0]
set_speed_mps: 4.0
acceptance_radius_m: 20
initial_state: {north_m: 0, east_m: 0, heading_deg: 0, surge_mps: 1.0}
environment:
  wind: {speed_mps: 8.5, from_deg: 270, gusts: true}
  waves: {enabled: true, sea_state: 3}
simulation: {physics_dt_s: 0.05, control_rate_hz: 10, max_time_s: 200, seed: 1}
metrics: {start_s: 20}
