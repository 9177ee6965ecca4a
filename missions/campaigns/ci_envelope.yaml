# The reduced envelope of the test suite (tests/test_envelope.py): a 500 m leg through 8 wind
# directions x 3 wind speeds, the roughest sea specified at each wind, gusts on, both
# controllers: 48 runs on the local process pool. Every run must meet the envelope criteria of
# docs/seamanship.md, so that a change that breaks one wind cannot land.
#   python -m tools.campaign missions/campaigns/ci_envelope.yaml --out runs/ci_envelope
name: ci_envelope
description: 500 m leg, 8 directions x 3 wind speeds x rough sea, both controllers.
scenarios: [ci_leg.yaml]
controllers: [paper, baseline]
wind:
  speeds_mps: [4.5, 9, 13.5]
  directions: {twa_deg: {start: 0, stop: 315, step: 45}, leg: 0}
sea_states: [rough]
gusts: [true]
seeds: [2]
start_states: [scenario]
max_time_s: 1500
wall_timeout_s: 120
