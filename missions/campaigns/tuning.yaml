# Parameter overrides as a grid (every combination): the zigzag tack distance of the guidance
# (protocol name TACK_DIST, m) for both controllers, and the paper controller's heading gain k_3
# (gains.paper.*: applied to the paper controller only; the baseline's runs are not repeated for
# it). 3 x 2 parameter sets x 8 angles on the short leg.
name: tuning
scenarios: [short_leg.yaml]
controllers: [paper, baseline]
wind:
  speeds_mps: [8.5]
  directions: {twa_deg: [0, 30, 45, 60, 120, 150, 165, 180]}
sea_states: [3]
seeds: [1, 2]
overrides:
  grid:
    guidance.TACK_DIST: [25, 40, 60]
    gains.paper.k_3: [1.0, 2.0]
# The same as an explicit list of parameter sets ({} = the scenario's own values):
# overrides:
#   list:
#     - {}
#     - {guidance.TACK_DIST: 25, gains.paper.k_3: 1.0}
#     - {guidance.ILOS_NOGO_CLAMP: false}
