# Overrides of the controller gains: empty by default.
#
# The gains' defaults, units, ranges and ground-station names are declared once, in
# autopilot.controller.PaperControllerParams and autopilot.baseline.BaselineControllerParams
# (autopilot.tunable); every value and its reason is in docs/controller.md#gains and the table of
# docs/parameters.md. This file, or another given to `from_yaml(path)`, only changes values.
#
# Sections `paper` and `baseline`; each entry is `key: value` or `key: {value: ..., unit, reason}`.
# A key is a field name (SI), `<angle field>_deg` (degrees) or a ground-station name (FDSC_K3,
# ATC_STR_RAT_P, ... in their units). Unknown keys, a field given twice and values outside the
# declared range are refused with an error naming them. Scenario files override under `gains:`.
#
# Example:
#   paper:
#     k_3: {value: 3.0, unit: 1/s, reason: "stiffer heading loop for a lighter boat"}
#   baseline:
#     ATC_STR_RAT_MAX: 12

paper: {}
baseline: {}
