# The paper's Section 5.2 path-following scenario: five waypoints, wind toward 0 deg (FROM the
# south, 180 deg) at 8.5 m/s, NORSOK gusts, JONSWAP sea state 5. With this wind the legs are
# crosswind (W1->W2, east), downwind (W2->W3, north), crosswind (W3->W4, west), upwind (W4->W5, south).
name: paper_rectangle
description: >-
  Zhang et al. Sec. 5.2 rectangle W1(0,0) W2(0,600) W3(1800,600) W4(1800,0) W5(500,0) m (north, east).
  Set speed 4.0 m/s instead of the paper's u_d* = 7 m/s, which this 12 m yacht cannot reach
  (its top speed is near 5 m/s, see docs/results.md).
home: {lat_deg: 38.8700, lon_deg: 121.5300}      # off Dalian (the authors' university), arbitrary
waypoints:                                         # [north_m, east_m] about home
  - [0, 0]
  - [0, 600]
  - [1800, 600]
  - [1800, 0]
  - [500, 0]
set_speed_mps: 4.0
acceptance_radius_m: 20
initial_state: {north_m: -100, east_m: 50, heading_deg: 0, surge_mps: 1.0, sheet_deg: 0}   # Sec. 5: everything else 0
environment:
  wind: {speed_mps: 8.5, from_deg: 180, gusts: true}
  waves: {enabled: true, sea_state: 5}
simulation: {physics_dt_s: 0.05, control_rate_hz: 10, max_time_s: 2500, seed: 1}
metrics: {start_s: 65}
