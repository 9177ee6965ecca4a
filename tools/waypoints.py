"""QGC WPL 110 ``.waypoints`` files: read and write.

The format (one item per line, tab separated) is the one QGroundControl, Mission Planner and
MAVProxy's ``wp save``/``wp load`` use::

    QGC WPL 110
    <seq> <current> <frame> <command> <p1> <p2> <p3> <p4> <lat/x> <lon/y> <alt/z> <autocontinue>

ArduPilot's tools write the home position as item 0. :func:`read_waypoints` returns every line as
it is; :func:`mission_items` drops that home line when asked (``skip_home=True``), which is what
``tools.mission upload`` does, because the MAVLink mission protocol's sequence 0 is the first
mission item (see docs/ground-station.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_RELATIVE_ALT)

HEADER = "QGC WPL 110"


@dataclass(frozen=True)
class WaypointItem:
    """One line of a ``.waypoints`` file."""

    seq: int
    current: int
    frame: int
    command: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: float          # latitude, deg (global frames)
    y: float          # longitude, deg
    z: float          # altitude, m (ignored on a boat)
    autocontinue: int = 1


class WaypointFileError(ValueError):
    """A ``.waypoints`` file that cannot be read; the message names the line and the problem."""


def read_waypoints(path) -> list[WaypointItem]:
    """Read a QGC WPL 110 file.

    Raises
    ------
    WaypointFileError
        If the header is missing, a line has the wrong number of fields, or a number is not finite.
    """
    with open(path, encoding="utf-8") as fh:
        lines = [ln.rstrip("\r\n") for ln in fh]
    if not lines or not lines[0].strip().startswith("QGC WPL 110"):
        raise WaypointFileError(f"{path}: first line must be 'QGC WPL 110' (got {lines[:1]!r})")
    items = []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 12:
            raise WaypointFileError(
                f"{path}:{lineno}: expected 12 fields (seq current frame command p1 p2 p3 p4 "
                f"lat lon alt autocontinue), found {len(fields)}")
        try:
            ints = [int(fields[i]) for i in (0, 1, 2, 3)]
            floats = [float(v) for v in fields[4:11]]
            auto = int(float(fields[11]))
        except ValueError as exc:
            raise WaypointFileError(f"{path}:{lineno}: {exc}") from None
        if not all(math.isfinite(v) for v in floats):
            raise WaypointFileError(f"{path}:{lineno}: non-finite number")
        items.append(WaypointItem(*ints, *floats, auto))
    return items


def write_waypoints(path, items) -> None:
    """Write items (sequence numbers are rewritten 0..n-1 in order) as a QGC WPL 110 file."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(HEADER + "\n")
        for seq, it in enumerate(items):
            fh.write("\t".join([
                str(seq), str(it.current), str(it.frame), str(it.command),
                *(f"{v:.8f}" for v in (it.param1, it.param2, it.param3, it.param4)),
                f"{it.x:.8f}", f"{it.y:.8f}", f"{it.z:.6f}", str(it.autocontinue)]) + "\n")


def mission_items(items, skip_home=True):
    """The mission items of a file: without ArduPilot's home line (item 0) when ``skip_home``."""
    if skip_home and items and items[0].seq == 0 and items[0].command == MAV_CMD_NAV_WAYPOINT:
        return list(items[1:])
    return list(items)
