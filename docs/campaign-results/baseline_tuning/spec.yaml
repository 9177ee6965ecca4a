# Tuning of the ArduPilot-style baseline's steering (docs/controller.md, "A fair baseline"): the
# heading-to-rate gain ATC_STR_ANG_P and the rate loop's P and FF gains, on the comparative
# crosswind leg (8.5 m/s abeam, sea state 5), seeds 1-3; and the upwind leg of the rectangle's
# wind through the CI leg head to wind (tacking). Compare MAR, MAI/MTV rudder, cross-track.
#   python -m tools.campaign missions/campaigns/baseline_tuning.yaml --out runs/baseline_tuning
#   python -m tools.campaign report runs/baseline_tuning
name: baseline_tuning
scenarios: [../paper_comparative_crosswind.yaml]
controllers: [baseline]
seeds: [1, 2, 3]
overrides:
  grid:
    gains.baseline.steer_angle_p: [0.3, 0.5, 0.8]
    gains.baseline.steer_rate_p: [1.5, 3.0, 5.0]
    gains.baseline.steer_rate_ff: [2.0, 3.0]
