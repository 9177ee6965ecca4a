"""Pre-arm checks, as ArduPilot's (docs/ground-station.md#arming).

Every path that arms the boat (``COMPONENT_ARM_DISARM``, ``MISSION_START``, the resume after a
restart) runs :func:`prearm_failures` first, unless the arming is forced (param2 21196) or
``ARMING_CHECK`` is 0. Each failure is a short text that the ground station gets as STATUSTEXT
``"PreArm: <text>"``; ``MAV_CMD_RUN_PREARM_CHECKS`` reports them without arming, and
``SYS_STATUS`` carries the result in ``MAV_SYS_STATUS_PREARM_CHECK`` (healthy when armed, or when
no check fails), which MAVSDK reads as ``is_armable``.

The checks, in ArduPilot's order where it has one:

| check | fails when |
| --- | --- |
| GPS | no fix seen, the last fix not 3D, older than ``FS_GPS_TIMEOUT``, or its horizontal accuracy above ``ARM_GPS_EPH`` |
| AHRS | no attitude, or older than ``FS_AHRS_TIMEOUT`` |
| wind sensor | no apparent wind, or older than ``FS_WIND_TIMEOUT`` |
| vehicle link | no heartbeat from the boat yet, or lost |
| mission | arming for the mission (``MISSION_START``, or into AUTO) with no waypoint in it |
| parameters | a combination the guidance refuses, or ``WP_SPEED`` above ``SPEED_MAX`` |

Pure: the inputs are passed in; nothing here reads a clock or a link.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from autopilot.guidance import GuidanceParams
from autopilot.tunable import tunable

PREARM_PREFIX = "PreArm: "


@dataclass(frozen=True)
class ArmingConfig:
    """The arming and restart parameters; the ground-station side reads them from the parameter
    store by name (``autopilot/vehicle_adapter.py``)."""

    arming_check: bool = tunable(
        True, "bool", name="ARMING_CHECK",
        doc="1: pre-arm checks before every arming (ARM, MISSION_START, resume); 0: none (as "
            "ArduPilot's ARMING_CHECK 0)")
    gps_eph_max_m: float = tunable(
        5.0, "m", 0.5, 100.0, name="ARM_GPS_EPH",
        doc="pre-arm: the GPS's horizontal accuracy (1 sigma) must be at most this (ArduPilot "
            "checks HDOP against GPS_HDOP_GOOD; the vehicle link carries the accuracy itself)")
    boot_resume: bool = tunable(
        False, "bool", name="BOOT_RESUME",
        doc="1: after a restart, resume the mission armed in the mode the autopilot was armed "
            "in (AUTO, RTL, LOITER), once the pre-arm checks pass; 0: boot disarmed in HOLD "
            "(ArduPilot)")
    boot_resume_distance_m: float = tunable(
        5000.0, "m", 0.0, 100000.0, name="BOOT_RESUME_DIST",
        doc="a resume (BOOT_RESUME, --auto) is refused when the first fix is further than this "
            "from the stored home: the boat is at another launch site (a restart mid-mission is "
            "within the mission's reach of home; raise it for longer missions)")


def gps_failure(fix, age_s: float, timeout_s: float, eph_max_m: float,
                min_fix_type: int) -> Optional[str]:
    """The GPS check: ``fix`` the last GPS record (``lat_deg``, ``fix_type``, ``eph_m``) or
    None, ``age_s`` the navigation's GPS age, s."""
    if fix is None or not math.isfinite(age_s):
        return "GPS: no fix"
    if fix.fix_type < min_fix_type:
        return f"GPS: no 3D fix (fix type {fix.fix_type})"
    if age_s > timeout_s:
        return f"GPS: fix {age_s:.1f} s old"
    if not fix.eph_m <= eph_max_m:
        return f"GPS: horizontal accuracy {fix.eph_m:.1f} m (ARM_GPS_EPH {eph_max_m:g} m)"
    return None


def sensor_failure(name: str, age_s: float, timeout_s: float) -> Optional[str]:
    """A sensor that must be fresh: never seen (age infinite) or older than ``timeout_s``."""
    if not math.isfinite(age_s):
        return f"{name}: no data"
    if age_s > timeout_s:
        return f"{name}: data {age_s:.1f} s old"
    return None


def parameter_failure(values: dict, guidance: dict) -> Optional[str]:
    """Parameters the autopilot cannot sail with: the guidance's own checks, and the set speed
    against its limit."""
    try:
        GuidanceParams.from_dict(guidance)
    except ValueError as exc:
        return f"Parameters: {exc}"
    speed, limit = values.get("WP_SPEED"), values.get("SPEED_MAX")
    if speed is not None and limit is not None and speed > limit:
        return f"Parameters: WP_SPEED {speed:g} above SPEED_MAX {limit:g}"
    return None


def prearm_failures(*, fix, nav, timeouts: tuple, eph_max_m: float, min_fix_type: int,
                    vehicle_link: Optional[str], mission: Optional[str],
                    parameters: Optional[str]) -> list:
    """Every failing check, as ``"PreArm: ..."`` texts (empty: the boat may arm).

    Parameters
    ----------
    fix : the last GPS record (``fix_type``, ``eph_m``), or None
    nav : NavState or None (its ``gps_age_s``, ``ahrs_age_s``, ``wind_age_s``)
    timeouts : (gps, ahrs, wind) s, the failsafe timeouts
    eph_max_m : ARM_GPS_EPH, m
    min_fix_type : the least GPS fix type that counts as 3D
    vehicle_link, mission, parameters : None, or why that check fails
    """
    gps_t, ahrs_t, wind_t = timeouts
    inf = math.inf
    checks = (
        gps_failure(fix, nav.gps_age_s if nav is not None else inf, gps_t, eph_max_m,
                    min_fix_type),
        sensor_failure("AHRS", nav.ahrs_age_s if nav is not None else inf, ahrs_t),
        sensor_failure("Wind sensor", nav.wind_age_s if nav is not None else inf, wind_t),
        None if vehicle_link is None else f"Vehicle link: {vehicle_link}",
        None if mission is None else f"Mission: {mission}",
        parameters,
    )
    return [PREARM_PREFIX + text for text in checks if text]
