# ArduPilot Rover's SITL (tuned and stock parameters, missions/ardupilot/) against the paper
# controller and the in-house ArduPilot-style baseline: the comparative crosswind leg and the
# rectangle, the scenarios' own wind (8.5 m/s, gusts, sea state 5), seeds 1-5. 40 runs; the
# ArduPilot ones need ardurover ($ARDUPILOT_SITL) and take 10-60 s of wall time each.
#   ARDUPILOT_SITL=PATH python -m tools.campaign missions/campaigns/ardupilot_comparison.yaml \
#       --out runs/ardupilot_comparison --workers 1
name: ardupilot_comparison
description: ArduPilot Rover SITL (tuned, stock) vs paper vs baseline, crosswind and rectangle.
scenarios: [../paper_comparative_crosswind.yaml, ../paper_rectangle.yaml]
controllers: [paper, baseline, ardupilot, ardupilot-stock]
seeds: [1, 2, 3, 4, 5]
start_states: [scenario]
max_time_s: 3000
wall_timeout_s: 300
