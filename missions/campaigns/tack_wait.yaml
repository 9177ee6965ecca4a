# TACK_STEADY_WAIT (docs/guidance.md#param-tack-steady-wait): how long a due tack waits for the
# polar's tack speed before the boat's own steady speed bounds it. Both shipped scenarios, paper
# controller, the lightest and the strongest wind of the envelope in the roughest sea specified
# for it (sea 3 at 4 m/s, sea 6 at 14 m/s), 12 directions: 48 runs per variant, 144 in all.
# Since the light-air exception the 4 m/s runs of every variant are the same; the docs' table
# is the 14 m/s half with seeds 1-3 (seeds: [1, 2, 3]).
#   python -m tools.campaign missions/campaigns/tack_wait.yaml --out runs/tack_wait
name: tack_wait
description: Both scenarios, paper controller, 4 and 14 m/s, rough sea; TACK_STEADY_WAIT 0, 30, 60 s.
scenarios:
  - ../paper_comparative_crosswind.yaml
  - ../paper_rectangle.yaml
controllers: [paper]
wind:
  speeds_mps: [4, 14]
  directions: {from_deg: {start: 0, stop: 330, step: 30}}
sea_states: [rough]
gusts: [true]
seeds: [1]
start_states: [scenario]
max_time_s: 7000
wall_timeout_s: 900
overrides:
  list:
    - {guidance.tack_steady_wait: 0.0}
    - {guidance.tack_steady_wait: 30.0}
    - {guidance.tack_steady_wait: 60.0}
