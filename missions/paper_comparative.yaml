# The paper's Section 5.1 comparative scenario, as printed: W1(0,0) -> W2(1800,900) m with the wind
# toward 0 deg (FROM 180 deg). The leg's course (26.6 deg) lies inside the dead-run cone
# (vartheta_max = 30 deg) of a wind blowing toward 0 deg, so the composite guidance sails it as a
# downwind zigzag (paper-notes note 2), not as the straight run the paper shows.
name: paper_comparative
description: >-
  Zhang et al. Sec. 5.1 as printed; initial state x=-100 m, y=50 m, psi=0, u=1 m/s. Set speed
  4.0 m/s (u_d* = 7 m/s is out of reach for this yacht). Metrics window 65-200 s as in Table 2.
home: {lat_deg: 38.8700, lon_deg: 121.5300}
waypoints:
  - [0, 0]
  - [1800, 900]
set_speed_mps: 4.0
acceptance_radius_m: 20
initial_state: {north_m: -100, east_m: 50, heading_deg: 0, surge_mps: 1.0, sheet_deg: 0}   # Sec. 5: everything else 0
environment:
  wind: {speed_mps: 8.5, from_deg: 180, gusts: true}
  waves: {enabled: true, sea_state: 5}
simulation: {physics_dt_s: 0.05, control_rate_hz: 10, max_time_s: 1500, seed: 1}
metrics: {start_s: 65, end_s: 200}
