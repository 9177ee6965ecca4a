# Wind directions relative to a leg: the true-wind angle (TWA) off the course of leg 0 of each
# scenario, 0 = wind on the nose, 90 = from starboard, 180 = dead run, 270 = from port. Three
# start states: the scenario's, and at 1 m/s close-hauled on either tack.
name: leg_relative
scenarios: [../paper_comparative_crosswind.yaml]
controllers: [paper, baseline]
wind:
  speeds_mps: {start: 6, stop: 12, step: 3}
  directions: {twa_deg: {start: 0, stop: 345, step: 15}, leg: 0}
sea_states: [auto]
gusts: [true, false]
seeds: [1, 2]
start_states: [scenario, port_tack, starboard_tack]
start: {tack_angle_deg: 50, surge_mps: 1.0}
max_time_s: 1200
wall_timeout_s: 300
