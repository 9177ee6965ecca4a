# Documented variant of the comparative scenario (paper-notes note 2): the same leg W1(0,0) ->
# W2(1800,900) m, but with the mean wind abeam of it, FROM 296.57 deg (the leg's course 26.57 deg
# minus 90 deg: wind on the port beam), so the whole leg is a crosswind leg on which the speed
# regulator can act, which is what the paper's Table 2 measures.
name: paper_comparative_crosswind
description: >-
  Comparative leg with the wind abeam (from 296.57 deg), 8.5 m/s, gusts, sea state 5. Set speed
  4.0 m/s. Metrics window 65-200 s as in Table 2.
home: {lat_deg: 38.8700, lon_deg: 121.5300}
waypoints:
  - [0, 0]
  - [1800, 900]
set_speed_mps: 4.0
acceptance_radius_m: 20
initial_state: {north_m: -100, east_m: 50, heading_deg: 0, surge_mps: 1.0, sheet_deg: 0}   # Sec. 5: everything else 0
environment:
  wind: {speed_mps: 8.5, from_deg: 296.57, gusts: true}
  waves: {enabled: true, sea_state: 5}
simulation: {physics_dt_s: 0.05, control_rate_hz: 10, max_time_s: 1500, seed: 1}
metrics: {start_s: 65, end_s: 200}
