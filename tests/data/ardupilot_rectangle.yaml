# The paper's rectangle (missions/paper_rectangle.yaml) at a quarter of its size, for the
# ArduPilot SITL tests (tests/test_ardupilot_json.py): the same wind and the same four kinds of
# leg (crosswind east, downwind north, crosswind west, upwind south), about 400 s of sailing,
# ten seconds of wall time in lockstep. Steady wind and sea state 3 instead of gusts and sea
# state 5: the test is of the two processes, the protocol and the scoring, and in gusts and
# sea state 5 about one run in ten ended in irons on the upwind leg (ArduPilot has no irons
# recovery; docs/ardupilot.md), which would make it flaky.
name: ardupilot_rectangle
description: Quarter-size paper rectangle for the ArduPilot SITL tests.
home: {lat_deg: 38.8700, lon_deg: 121.5300}
waypoints:
  - [0, 0]
  - [0, 150]
  - [450, 150]
  - [450, 0]
  - [125, 0]
set_speed_mps: 4.0
acceptance_radius_m: 20
initial_state: {north_m: -25, east_m: 12, heading_deg: 0, surge_mps: 1.0, sheet_deg: 0}
environment:
  wind: {speed_mps: 8.5, from_deg: 180, gusts: false}
  waves: {enabled: true, sea_state: 3}
simulation: {physics_dt_s: 0.05, control_rate_hz: 10, max_time_s: 900, seed: 1}
metrics: {start_s: 30}
