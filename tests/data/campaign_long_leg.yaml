# Test data for tests/test_campaign.py: a 20 km leg, about 5000 s simulated (half a minute of
# wall time), so that a campaign's wall timeout of 8 s stops it for certain while the
# 300 m leg of missions/campaigns/short_leg.yaml finishes well within it.
name: campaign_long_leg
home: {lat_deg: 38.8700, lon_deg: 121.5300}
waypoints:
  - [0, 0]
  - [20000, 0]
set_speed_mps: 4.0
acceptance_radius_m: 20
initial_state: {north_m: 0, east_m: 0, heading_deg: 0, surge_mps: 1.0}
environment:
  wind: {speed_mps: 8.5, from_deg: 270, gusts: true}
  waves: {enabled: true, sea_state: 3}
simulation: {physics_dt_s: 0.05, control_rate_hz: 10, max_time_s: 10000, seed: 1}
metrics: {start_s: 20}
