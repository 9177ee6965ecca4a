# A few short runs: both controllers, two wind speeds, four true-wind angles relative to the
# leg's course (0 = head wind ... 180 = dead run), one seed. About 16 runs of under a second each.
#   python -m tools.campaign missions/campaigns/smoke.yaml --out runs/smoke --report
name: smoke
scenarios: [short_leg.yaml]
controllers: [paper, baseline]
wind:
  speeds_mps: [6, 10]
  directions: {twa_deg: [45, 90, 135, 180], leg: 0}
sea_states: [auto]
gusts: [true]
seeds: [1]
