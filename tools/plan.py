"""QGroundControl ``.plan`` files: read and write, and conversion to and from mission items.

A ``.plan`` is JSON (QGroundControl's "Plan File Format")::

    {"fileType": "Plan", "version": 1, "groundStation": "...",
     "mission": {"cruiseSpeed": 15, "firmwareType": 3, "globalPlanAltitudeMode": 1,
                 "hoverSpeed": 5, "items": [...], "plannedHomePosition": [lat, lon, alt_amsl],
                 "vehicleType": 11, "version": 2},
     "geoFence": {"circles": [], "polygons": [], "version": 2},
     "rallyPoints": {"points": [], "version": 2}}

with each mission item a ``SimpleItem``::

    {"AMSLAltAboveTerrain": null, "Altitude": 50, "AltitudeMode": 1, "autoContinue": true,
     "command": 16, "doJumpId": 1, "frame": 3, "params": [p1, p2, p3, p4, lat, lon, alt],
     "type": "SimpleItem"}

(items without a position, e.g. ``DO_CHANGE_SPEED``, have no ``Altitude*`` keys; a NaN param
is written ``null``). :func:`read_plan` returns the whole document as a dict and
:func:`write_plan` writes it back, so a read/write round trip keeps every field, including ones
this code does not know. ``ComplexItem`` entries (surveys, corridor scans) are kept in the
document but cannot be converted to mission items: QGroundControl expands them into simple items
only when it uploads, and this tool refuses them with a clear error.

``plannedHomePosition`` is not uploaded: the MAVLink mission protocol's sequence 0 is the first
mission item (see ``docs/ground-station.md``). On download it is set to the vehicle's home.
"""
from __future__ import annotations

import json
import math
from typing import Optional, Sequence

from mavlink_bridge.mission import (
    GLOBAL_FRAMES, NON_POSITIONAL_COMMANDS, POSITIONAL_COMMANDS, HomePosition, MissionItem,
    degrees_to_e7)
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_TYPE_SURFACE_BOAT)

PLAN_FILE_TYPE = "Plan"
PLAN_VERSION = 1
MISSION_VERSION = 2
GEOFENCE_VERSION = 2
RALLY_VERSION = 2
GROUND_STATION = "ilos-sailboat tools.mission"

# QGroundControl's AltitudeMode values (QGroundControlQmlGlobal::AltMode).
ALTITUDE_MODE_RELATIVE = 1
ALTITUDE_MODE_ABSOLUTE = 2
ALTITUDE_MODE_CALC_ABOVE_TERRAIN = 3
ALTITUDE_MODE_TERRAIN_FRAME = 4

# MAV_AUTOPILOT / MAV_TYPE defaults for a generated plan (common.xml).
# QGroundControl's defaults for the planning speeds (m/s); informative only.
DEFAULT_CRUISE_SPEED = 15
DEFAULT_HOVER_SPEED = 5


class PlanFileError(ValueError):
    """A ``.plan`` file that cannot be read or converted; the message names the place."""


def read_plan(path) -> dict:
    """Read a ``.plan`` file and check its structure.

    Returns
    -------
    dict
        The whole JSON document, every field kept.

    Raises
    ------
    PlanFileError
        For invalid JSON (with line and column), a missing or wrong ``fileType``, or a
        malformed mission item (with its index).
    """
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != PLAN_FILE_TYPE:
        raise PlanFileError(f"{path}: not a QGroundControl plan (fileType must be 'Plan')")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise PlanFileError(f"{path}: 'mission.items' must be a list")
    for index, entry in enumerate(mission["items"]):
        _check_item(entry, f"{path}: mission.items[{index}]")
    return doc


def _check_item(entry, where: str) -> None:
    if not isinstance(entry, dict):
        raise PlanFileError(f"{where}: not an object")
    kind = entry.get("type")
    if kind == "ComplexItem":
        return
    if kind != "SimpleItem":
        raise PlanFileError(f"{where}: unknown item type {kind!r}")
    for key in ("command", "frame"):
        value = entry.get(key)
        if not isinstance(value, int) or isinstance(value, bool):
            raise PlanFileError(f"{where}: {key!r} must be an integer, got {value!r}")
    params = entry.get("params")
    if not (isinstance(params, list) and len(params) == 7 and all(
            p is None or (isinstance(p, (int, float)) and not isinstance(p, bool))
            for p in params)):
        raise PlanFileError(f"{where}: 'params' must be a list of 7 numbers or null")
    if not isinstance(entry.get("autoContinue", True), bool):
        raise PlanFileError(f"{where}: 'autoContinue' must be true or false")


def write_plan(path, doc: dict) -> None:
    """Write a plan document (as returned by :func:`read_plan` or :func:`plan_document`).

    Keys keep their order; NaN and infinite numbers are written as ``null``, as QGroundControl
    does; the indentation is QGroundControl's (4 spaces).
    """
    text = json.dumps(_nan_to_null(doc), indent=4, allow_nan=False)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text + "\n")


def _nan_to_null(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _nan_to_null(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nan_to_null(v) for v in value]
    return value


def _number(value) -> float:
    return math.nan if value is None else float(value)


def mission_items(doc: dict, path="plan") -> list:
    """The document's mission as (MissionItem, location) pairs, seq 0.. in file order.

    ``location`` names the item in the file (``"<path>: mission.items[3]"``) for messages.
    Latitude and longitude are rounded to 1e-7 deg (MISSION_ITEM_INT's resolution).

    Raises
    ------
    PlanFileError
        For a ``ComplexItem``, or a position item whose latitude or longitude is null.
    """
    result = []
    for index, entry in enumerate(doc["mission"]["items"]):
        where = f"{path}: mission.items[{index}]"
        if entry.get("type") == "ComplexItem":
            raise PlanFileError(
                f"{where}: complex item ({entry.get('complexItemType', '?')}) is not supported; "
                f"QGroundControl expands it into simple items only when uploading itself")
        params = [_number(p) for p in entry["params"]]
        frame, command = entry["frame"], entry["command"]
        seq = len(result)
        x = _coordinate(params[4], frame, command, f"{where}: latitude (params[4])")
        y = _coordinate(params[5], frame, command, f"{where}: longitude (params[5])")
        item = MissionItem(seq=seq, frame=frame, command=command, current=0,
                           autocontinue=1 if entry.get("autoContinue", True) else 0,
                           param1=params[0], param2=params[1], param3=params[2],
                           param4=params[3], x=x, y=y, z=params[6])
        result.append((item, where))
    return result


def _coordinate(value: float, frame: int, command: int, where: str) -> int:
    if not math.isfinite(value):
        if command in POSITIONAL_COMMANDS:
            raise PlanFileError(f"{where} is null or not finite")
        return 0
    if frame in GLOBAL_FRAMES:
        return degrees_to_e7(value)
    return int(round(value))


def _has_position(item: MissionItem) -> bool:
    return item.command in POSITIONAL_COMMANDS or (
        item.command not in NON_POSITIONAL_COMMANDS and item.frame in GLOBAL_FRAMES)


def _altitude_mode(frame: int) -> int:
    if frame in (3, 6):       # GLOBAL_RELATIVE_ALT(_INT)
        return ALTITUDE_MODE_RELATIVE
    if frame in (10, 11):     # GLOBAL_TERRAIN_ALT(_INT)
        return ALTITUDE_MODE_TERRAIN_FRAME
    return ALTITUDE_MODE_ABSOLUTE


def plan_item(item: MissionItem) -> dict:
    """One mission item as QGroundControl writes it (keys in QGroundControl's sorted order)."""
    if item.frame in GLOBAL_FRAMES:
        x, y = item.x / 1e7, item.y / 1e7
    else:
        x, y = float(item.x), float(item.y)
    params = [item.param1, item.param2, item.param3, item.param4, x, y, item.z]
    params = [None if not math.isfinite(p) else _plain(p) for p in params]
    entry = {}
    if _has_position(item):
        entry["AMSLAltAboveTerrain"] = None
        entry["Altitude"] = params[6]
        entry["AltitudeMode"] = _altitude_mode(item.frame)
    entry.update({"autoContinue": bool(item.autocontinue), "command": item.command,
                  "doJumpId": item.seq + 1, "frame": item.frame, "params": params,
                  "type": "SimpleItem"})
    return entry


def _plain(value: float):
    """Integral floats as ints (QGroundControl writes 0, not 0.0)."""
    return int(value) if float(value).is_integer() and abs(value) < 2**53 else value


def plan_document(items: Sequence[MissionItem], home: Optional[HomePosition] = None,
                  firmware_type: int = MAV_AUTOPILOT_ARDUPILOTMEGA,
                  vehicle_type: int = MAV_TYPE_SURFACE_BOAT,
                  cruise_speed: float = DEFAULT_CRUISE_SPEED,
                  hover_speed: float = DEFAULT_HOVER_SPEED) -> dict:
    """A new plan document holding ``items`` (renumbered from 0) with the given home.

    Without a home, ``plannedHomePosition`` (which QGroundControl requires) is the first
    positional item's position at altitude 0, or 0, 0, 0 for a mission without one.
    """
    entries = [plan_item(MissionItem(**{**it.message_fields(), "seq": i}))
               for i, it in enumerate(items)]
    if home is not None:
        planned_home = [home.latitude_deg, home.longitude_deg, _plain(home.altitude_m)]
    else:
        first = next((it for it in items if it.command in POSITIONAL_COMMANDS
                      and it.frame in GLOBAL_FRAMES), None)
        planned_home = [first.x / 1e7, first.y / 1e7, 0] if first is not None else [0, 0, 0]
    return {
        "fileType": PLAN_FILE_TYPE,
        "geoFence": {"circles": [], "polygons": [], "version": GEOFENCE_VERSION},
        "groundStation": GROUND_STATION,
        "mission": {
            "cruiseSpeed": cruise_speed,
            "firmwareType": firmware_type,
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": hover_speed,
            "items": entries,
            "plannedHomePosition": planned_home,
            "vehicleType": vehicle_type,
            "version": MISSION_VERSION,
        },
        "rallyPoints": {"points": [], "version": RALLY_VERSION},
        "version": PLAN_VERSION,
    }
