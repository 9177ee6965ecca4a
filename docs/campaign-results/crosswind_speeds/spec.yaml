# The comparative crosswind leg (wind abeam, from 296.57 deg) at 6, 10 and 14 m/s in the roughest
# sea specified for each (5, 6, 6), seeds 1-3, both controllers: speed regulation (MAS) and heel
# across the wind range (docs/results.md).
#   python -m tools.campaign missions/campaigns/crosswind_speeds.yaml --out runs/crosswind_speeds
name: crosswind_speeds
scenarios: [../paper_comparative_crosswind.yaml]
controllers: [paper, baseline]
wind:
  speeds_mps: [6, 10, 14]
sea_states: [rough]
seeds: [1, 2, 3]
