# The leg of the reduced envelope that runs in the test suite (tests/test_envelope.py,
# missions/campaigns/ci_envelope.yaml): 500 m due north, started on the line at 1 m/s heading
# north, so that with the wind from the north the boat starts head to wind. Long enough for an
# upwind leg to tack inside its 40 m corridor, short enough for 48 runs in about a minute.
name: ci_leg
description: >-
  One 500 m leg due north from a start on the line at 1 m/s heading north; the campaign sets the
  wind and the sea.
home: {lat_deg: 38.8700, lon_deg: 121.5300}
waypoints:
  - [0, 0]
  - [500, 0]
set_speed_mps: 4.0
acceptance_radius_m: 20
initial_state: {north_m: 0, east_m: 0, heading_deg: 0, surge_mps: 1.0}
environment:
  wind: {speed_mps: 8.5, from_deg: 270, gusts: true}
  waves: {enabled: true, sea_state: 3}
simulation: {physics_dt_s: 0.05, control_rate_hz: 10, max_time_s: 1500, seed: 1}
metrics: {start_s: 20}
