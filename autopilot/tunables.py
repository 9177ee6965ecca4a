"""The parameters the ground station sees: collected from the modules that own them.

Each module declares its tunables next to its code (``autopilot.guidance.parameter_table``,
``autopilot.controller.PAPER_PARAMETERS``, ``autopilot.baseline.BASELINE_PARAMETERS``); this module
only turns them into :class:`autopilot.parameters.ParamDef` rows, adds the autopilot's own
(set speed, loiter radius, failsafe timeouts, servo limits), and maps a store's values back to the
configuration dictionaries the core is built from. ``python -m autopilot.tunables`` prints the
markdown table of ``docs/parameters.md``.
"""
from __future__ import annotations

import math
import sys

from autopilot import baseline as baseline_mod
from autopilot import controller as controller_mod
from autopilot import guidance as guidance_mod
from autopilot.core import CoreConfig
from autopilot.navigation import NavigationConfig
from autopilot.parameters import ParamDef, markdown_table

_CORE = CoreConfig(0.0, 0.0)
_NAV = NavigationConfig()

#: The autopilot's own parameters: (name, default, min, max, unit, description, reboot_required).
#: The defaults are the configuration's (CoreConfig, NavigationConfig), not repeated here.
CORE_PARAMETERS = (
    ("WP_SPEED", _CORE.default_speed_mps, 0.1, 20.0, "m/s",
     "set speed u_d* before any DO_CHANGE_SPEED mission item", False),
    ("LOIT_RADIUS", _CORE.loiter_radius_m, 5.0, 1000.0, "m",
     "LOITER: stay within this distance of the loiter point (hold inside half of it)", False),
    ("MANUAL_TIMEOUT", _CORE.manual_timeout_s, 0.1, 10.0, "s",
     "MANUAL: inputs older than this are dropped (rudder centred, sail eased)", False),
    ("FS_GPS_TIMEOUT", _NAV.gps_timeout_s, 0.1, 60.0, "s",
     "failsafe when the GPS fix is older than this", True),
    ("FS_AHRS_TIMEOUT", _NAV.ahrs_timeout_s, 0.1, 60.0, "s",
     "failsafe when the attitude is older than this", True),
    ("FS_WIND_TIMEOUT", _NAV.wind_timeout_s, 0.1, 60.0, "s",
     "the apparent wind is stale when older than this (then the wind fallback below)", True),
    ("FS_WIND_HOLD", _CORE.wind_fallback_s, 0.0, 600.0, "s",
     "anemometer fallback: sail on the last true-wind estimate while it is at most this old, "
     "then fail safe; 0: fail safe as soon as the apparent wind is stale", False),
    ("SERVO_RUD_MAX", math.degrees(_CORE.rudder_max_rad), 5.0, 35.0, "deg",
     "the rudder limit: both controllers saturate at it, every rudder command is clipped to "
     "+-this; MANUAL full scale. (The vehicle link's normalisation stays at the contract's "
     "35 deg.)", False),
    ("SERVO_SHEET_MAX", math.degrees(_CORE.sheet_max_rad), 10.0, 90.0, "deg",
     "sheet limit (fully eased): every sheet command is clipped to [0, this]; MANUAL full scale",
     False),
    # Arming and restart (autopilot/arming.py, docs/ground-station.md#arming).
    ("ARMING_CHECK", 1.0, 0.0, 1.0, "",
     "1: pre-arm checks before every arming (ARM, MISSION_START, resume); 0: none (as "
     "ArduPilot's ARMING_CHECK 0)", False),
    ("ARM_GPS_EPH", 5.0, 0.5, 100.0, "m",
     "pre-arm: the GPS's horizontal accuracy (1 sigma) must be at most this (ArduPilot checks "
     "HDOP against GPS_HDOP_GOOD; the vehicle link carries the accuracy itself)", False),
    ("BOOT_RESUME", 0.0, 0.0, 1.0, "",
     "1: after a restart, resume the mission armed in the mode the autopilot was armed in (AUTO, "
     "RTL, LOITER), once the pre-arm checks pass; 0: boot disarmed in HOLD (ArduPilot)", False),
    ("BOOT_RESUME_DIST", 5000.0, 0.0, 100000.0, "m",
     "a resume (BOOT_RESUME, --auto) is refused when the first fix is further than this from "
     "the stored home: the boat is at another launch site (a restart mid-mission is within the "
     "mission's reach of home; raise it for longer missions)", False),
)


def parameter_definitions() -> list:
    """Every parameter of the autopilot (guidance, both controllers, core), as ParamDefs."""
    defs = []
    for row in guidance_mod.parameter_table():
        defs.append(ParamDef(row["name"], row["default"], row["range"][0], row["range"][1],
                             row["unit"], row["doc"] or row["field"], "guidance"))
    for group, params, table in (
            ("paper controller", controller_mod.PaperControllerParams(),
             controller_mod.PAPER_PARAMETERS),
            ("baseline controller", baseline_mod.BaselineControllerParams(),
             baseline_mod.BASELINE_PARAMETERS)):
        for row in controller_mod.parameter_table(params, table):
            defs.append(ParamDef(row["name"], row["default"], row["min"], row["max"], row["unit"],
                                 f"{group}: {row['field']}", group, integer=row["integer"]))
    for name, default, low, high, unit, doc, reboot in CORE_PARAMETERS:
        defs.append(ParamDef(name, default, low, high, unit, doc, "autopilot",
                             reboot_required=reboot))
    return defs


def core_configuration(values: dict) -> dict:
    """Store values (name -> protocol value) -> keyword sections for the core.

    Returns a dict with ``guidance`` (GuidanceParams.from_dict keys), ``paper`` and ``baseline``
    (controller ``from_dict`` field values in SI), and ``core`` (set speed, loiter radius, ...).
    """
    guidance = {k: v for k, v in values.items() if k in guidance_mod.PARAMETER_NAMES}
    sections = {"guidance": guidance}
    for key, table, defaults in (
            ("paper", controller_mod.PAPER_PARAMETERS, controller_mod.PaperControllerParams()),
            ("baseline", baseline_mod.BASELINE_PARAMETERS,
             baseline_mod.BaselineControllerParams())):
        out = {}
        for name, field_name, unit, scale, _low, _high in table:
            if name not in values:
                continue
            v = values[name]
            if field_name == "speed_regime":
                out[field_name] = controller_mod.SPEED_REGIMES[int(round(v))]
            elif isinstance(getattr(defaults, field_name), bool):
                out[field_name] = bool(round(v))
            else:
                out[field_name] = v * scale
        sections[key] = out
    sections["core"] = {k: values[k] for k, *_ in CORE_PARAMETERS if k in values}
    return sections


def main(argv=None):
    print(markdown_table(parameter_definitions()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
