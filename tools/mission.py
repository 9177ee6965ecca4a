"""Mission upload, download, clear, set-current and start over MAVLink.

Usage::

    python -m tools.mission upload FILE   [--connect URL] [options]
    python -m tools.mission download FILE [--connect URL] [options]
    python -m tools.mission clear         [--connect URL] [options]
    python -m tools.mission start         [--connect URL] [options]
    python -m tools.mission set-current SEQ [--connect URL] [options]

``--connect`` is this tool's own end of the link, as MAVProxy's ``--master``: the default
``udpin:0.0.0.0:14550`` listens where the autopilot sends its GCS traffic; ``udpout:HOST:PORT``
talks to an autopilot listening there; any pymavlink URL (``tcp:``, a serial device) works. The
tool waits for the vehicle's HEARTBEAT (sending its own, as a GCS, meanwhile), then runs the
operation with the MAVLink mission protocol's timeouts and retries
(:mod:`mavlink_bridge.mission_protocol`).

Files (the format is recognised from the content on upload, from the extension on download):

ArduPilot's mission convention, the autopilot's (docs/ground-station.md): item 0 is home (the
vehicle replaces it with its own home on upload), the mission proper starts at item 1.

- QGC WPL 110 ``.waypoints`` (:mod:`tools.waypoints`). ArduPilot's tools write the home position
  as line 0 of such a file: **upload** sends every line as it is, line 0 as item 0 (it does not
  move the vehicle's home; ``DO_SET_HOME`` does). ``--no-home-line``: the file has no home line,
  a home item is put in front (file seq k is item k + 1). **Download** writes item 0 as line 0
  with the vehicle's home (``HOME_POSITION``, asked for with ``MAV_CMD_REQUEST_MESSAGE``), so
  ArduPilot tools read the file back as they wrote it.
- QGroundControl ``.plan`` (:mod:`tools.plan`): ``plannedHomePosition`` is item 0 on upload and
  the vehicle's home on download.
- A file with nothing after home is refused (it would clear the vehicle's mission without a
  word) unless ``--allow-empty``; ``clear`` is the operation that clears.

Before connecting, every item is checked as the vehicle will check it
(:func:`mavlink_bridge.mission.validate_item`), and a bad file is reported with its line (or
item index) and the reason; ``--no-check`` skips the command and parameter checks and lets the
vehicle decide. A refused item is reported with the vehicle's ``MAV_MISSION_RESULT`` name, the
item's sequence number and its place in the file.

Exit status: 0 success, 1 the vehicle refused or did not answer, 2 a bad file or usage.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass, replace
from typing import Optional

os.environ["MAVLINK20"] = "1"  # MAVLink 2 (mission_type) before pymavlink.mavutil is imported
from pymavlink import mavutil  # noqa: E402
from mavlink_bridge.link_urls import parse_link_url  # noqa: E402

from mavlink_bridge.mission import (  # noqa: E402
    GLOBAL_FRAMES, INT32_MAX, INT32_MIN, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL,
    POSITIONAL_COMMANDS, HomePosition, MissionItem, MissionItemError, validate_item)
from mavlink_bridge.mission_client import (  # noqa: E402
    CommandRefused, MissionClient, MissionError, MissionRefused)
from mavlink_bridge.mission_protocol import ProtocolTimeouts  # noqa: E402
from tools import plan as planfile  # noqa: E402
from tools import waypoints as wpl  # noqa: E402
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_COMP_ID_MISSIONPLANNER, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE)

DEFAULT_CONNECT = "udpin:0.0.0.0:14550"
GCS_SYSTEM_ID = 255          # the usual ground-station system id
GCS_COMPONENT_ID = MAV_COMP_ID_MISSIONPLANNER
HEARTBEAT_PERIOD_S = 1.0     # our GCS heartbeat while waiting for the vehicle's (s)

EXIT_OK, EXIT_VEHICLE, EXIT_FILE = 0, 1, 2


class MissionFileError(ValueError):
    """A mission file that cannot be uploaded; the message names the file, line and reason."""


@dataclass
class LoadedMission:
    """A mission read from a file, ready to upload."""

    items: list              # MissionItem, seq 0..n-1
    locations: list          # where each item is: "FILE:LINE" or "FILE: mission.items[i]"
    notes: list              # things the user should know (e.g. the home line was dropped)


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------
def _is_plan_text(path) -> bool:
    with open(path, encoding="utf-8", errors="replace") as fh:
        head = fh.read(256).lstrip()
    return head.startswith("{")


def _item_line_numbers(path) -> list:
    """Line numbers of the item lines of a ``.waypoints`` file (non-blank lines after the
    header), in order, matching :func:`tools.waypoints.read_waypoints`' items."""
    with open(path, encoding="utf-8") as fh:
        numbers = [n for n, line in enumerate(fh, start=1) if line.strip()]
    return numbers[1:]


def _waypoint_to_item(wp: wpl.WaypointItem, seq: int, where: str) -> MissionItem:
    scale = 1e7 if wp.frame in GLOBAL_FRAMES else 1.0
    coords = []
    for value, name in ((wp.x, "latitude/x"), (wp.y, "longitude/y")):
        scaled = round(value * scale)
        if not INT32_MIN <= scaled <= INT32_MAX:
            raise MissionFileError(f"{where}: {name} {value} cannot be encoded in MISSION_ITEM_INT")
        coords.append(int(scaled))
    return MissionItem(seq=seq, frame=wp.frame, command=wp.command, current=0,
                       autocontinue=wp.autocontinue, param1=wp.param1, param2=wp.param2,
                       param3=wp.param3, param4=wp.param4, x=coords[0], y=coords[1], z=wp.z)


def home_item(lat_deg: float = 0.0, lon_deg: float = 0.0, altitude_m: float = 0.0) -> MissionItem:
    """Item 0 of an ArduPilot mission: home (``NAV_WAYPOINT``, frame ``GLOBAL``); the vehicle
    replaces it with its own home on upload."""
    return MissionItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT, current=0,
                       autocontinue=1, param1=0.0, param2=0.0, param3=0.0, param4=0.0,
                       x=round(lat_deg * 1e7), y=round(lon_deg * 1e7), z=float(altitude_m))


def load_mission_file(path, home_line: bool = True, check: bool = True,
                      allow_empty: bool = False) -> LoadedMission:
    """Read a ``.waypoints`` or ``.plan`` file into mission items, ArduPilot's convention: item
    0 is home (the vehicle replaces it with its own), the mission starts at item 1.

    Parameters
    ----------
    path : str or os.PathLike
    home_line : bool
        ``.waypoints`` only: line 0 is ArduPilot's home position (uploaded as item 0). False:
        the file has no home line; a home item is put in front, and file seq k is item k + 1.
    check : bool
        Validate every item as the vehicle will (:func:`mavlink_bridge.mission.validate_item`).
    allow_empty : bool
        Accept a file with nothing after home (the upload then clears the vehicle's mission).

    Raises
    ------
    MissionFileError
        With the file, the line or item index, and the reason.
    """
    path = os.fspath(path)
    notes = []
    try:
        if _is_plan_text(path):
            doc = planfile.read_plan(path)
            pairs = planfile.mission_items(doc, path)
            planned = doc.get("mission", {}).get("plannedHomePosition") or [0.0, 0.0, 0.0]
            items = [home_item(*(float(v or 0.0) for v in planned[:3]))] + [
                replace(p[0], seq=p[0].seq + 1) for p in pairs]
            locations = [f"{path}: mission.plannedHomePosition"] + [p[1] for p in pairs]
            notes.append(f"{path}: plannedHomePosition is item 0 (home, ArduPilot convention: "
                         f"the vehicle replaces it with its own home)")
        else:
            rows = wpl.read_waypoints(path)
            lines = _item_line_numbers(path)
            items, locations = [], []
            if not home_line or not rows or len(wpl.mission_items(rows, skip_home=True)) == \
                    len(rows):
                items.append(home_item())
                locations.append(f"{path}: (home item added)")
                notes.append(f"{path}: no home line: item 0 (home) added, file seq k is item "
                             f"k + 1")
            else:
                notes.append(f"{path}:{lines[0]}: line 0 is home (item 0; the vehicle replaces "
                             f"it with its own home)")
            for wp, line in zip(rows, lines):
                seq = len(items)
                where = f"{path}:{line}" + ("" if wp.seq == seq else f" (file seq {wp.seq})")
                items.append(_waypoint_to_item(wp, seq, where))
                locations.append(where)
    except (wpl.WaypointFileError, planfile.PlanFileError) as exc:
        raise MissionFileError(str(exc)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{path}: {exc}") from None
    if len(items) <= 1 and not allow_empty:
        raise MissionFileError(f"{path}: no mission items after home: uploading it would clear "
                               f"the vehicle's mission (--allow-empty to do that)")
    if check:
        for item, where in zip(items, locations):
            try:
                validate_item(item)
            except MissionItemError as exc:
                raise MissionFileError(f"{where}: item {item.seq}: {exc}") from None
    return LoadedMission(items, locations, notes)


def save_mission_file(path, items, home: Optional[HomePosition], vehicle_type: int,
                      autopilot: int) -> list:
    """Write downloaded items to ``path`` (``.plan`` by extension, else QGC WPL 110).

    Returns
    -------
    list of str
        Notes for the user (e.g. the home position was unknown).
    """
    notes = []
    # Item 0 is the vehicle's home (ArduPilot's convention); HOME_POSITION when it answers.
    if home is None and items and items[0].frame in GLOBAL_FRAMES:
        home = HomePosition(items[0].x, items[0].y, float(items[0].z))
    mission = list(items[1:])
    if os.fspath(path).lower().endswith(".plan"):
        if home is None:
            notes.append("the vehicle reported no home position: plannedHomePosition is the "
                         "first waypoint")
        doc = planfile.plan_document(mission, home, firmware_type=autopilot,
                                     vehicle_type=vehicle_type)
        planfile.write_plan(path, doc)
        return notes
    if home is None:
        first = next((it for it in mission if it.frame in GLOBAL_FRAMES
                      and it.command in POSITIONAL_COMMANDS), None)
        lat, lon = (first.x / 1e7, first.y / 1e7) if first is not None else (0.0, 0.0)
        home_row = wpl.WaypointItem(0, 0, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0,
                                    lat, lon, 0.0, 1)
        notes.append("the vehicle reported no home position: line 0 (home) is the first "
                     "waypoint's position")
    else:
        home_row = wpl.WaypointItem(0, items[0].current if items else 0, MAV_FRAME_GLOBAL,
                                    MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, home.latitude_deg,
                                    home.longitude_deg, home.altitude_m, 1)
    rows = [home_row]
    for it in mission:
        scale = 1e7 if it.frame in GLOBAL_FRAMES else 1.0
        rows.append(wpl.WaypointItem(it.seq, it.current, it.frame, it.command, it.param1,
                                     it.param2, it.param3, it.param4, it.x / scale,
                                     it.y / scale, it.z, it.autocontinue))
    wpl.write_waypoints(path, rows)
    return notes


# ---------------------------------------------------------------------------------------------
# Link
# ---------------------------------------------------------------------------------------------
@dataclass
class Vehicle:
    """The vehicle found on the link."""

    system_id: int
    component_id: int
    vehicle_type: int   # HEARTBEAT.type (MAV_TYPE)
    autopilot: int      # HEARTBEAT.autopilot (MAV_AUTOPILOT)


def open_link(url: str, source_system: int = GCS_SYSTEM_ID,
              source_component: int = GCS_COMPONENT_ID):
    """Open this tool's end of the link (a pymavlink connection, MAVLink 2, ardupilotmega)."""
    return mavutil.mavlink_connection(url, source_system=source_system,
                                      source_component=source_component, dialect="ardupilotmega")


def wait_vehicle(conn, target_system: Optional[int], timeout_s: float) -> Vehicle:
    """Wait for a vehicle HEARTBEAT (not a GCS's), sending a GCS heartbeat every second.

    Raises
    ------
    MissionError
        If none arrives within ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    next_beat = 0.0
    while True:
        now = time.monotonic()
        if now >= deadline:
            which = "any vehicle" if target_system is None else f"system {target_system}"
            raise MissionError(f"no HEARTBEAT from {which} within {timeout_s:g} s on this link "
                               f"(is the autopilot running and sending to this address?)")
        if now >= next_beat:
            conn.mav.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE)
            next_beat = now + HEARTBEAT_PERIOD_S
        msg = conn.recv_match(type="HEARTBEAT", blocking=True,
                              timeout=min(deadline, next_beat) - now)
        if msg is None or msg.type == MAV_TYPE_GCS:
            continue
        if msg.get_srcSystem() == conn.source_system:
            continue
        if target_system is not None and msg.get_srcSystem() != target_system:
            continue
        return Vehicle(msg.get_srcSystem(), msg.get_srcComponent(), int(msg.type),
                       int(msg.autopilot))


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
class _Progress:
    """Prints ``upload: 3/10 items`` lines: every item for small missions, else every 10 %."""

    def __init__(self, out):
        self.out = out

    def __call__(self, operation: str, done: int, total: int) -> None:
        step = max(1, math.ceil(total / 10)) if total > 20 else 1
        if done == total or done % step == 0:
            print(f"{operation}: {done}/{total} items", file=self.out, flush=True)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m tools.mission",
        description="Upload, download, clear or start a mission over MAVLink "
                    "(QGC WPL 110 .waypoints or QGroundControl .plan files).")
    sub = parser.add_subparsers(dest="operation", required=True)
    up = sub.add_parser("upload", help="upload FILE as the vehicle's mission")
    up.add_argument("file")
    up.add_argument("--no-home-line", action="store_true",
                    help=".waypoints: line 0 is a mission item, not ArduPilot's home position "
                         "(a home item is put in front)")
    up.add_argument("--allow-empty", action="store_true",
                    help="upload a file with no items after home (clears the mission)")
    up.add_argument("--no-check", action="store_true",
                    help="do not check items before sending (the vehicle decides)")
    down = sub.add_parser("download", help="download the vehicle's mission to FILE")
    down.add_argument("file")
    sub.add_parser("clear", help="clear the vehicle's mission")
    sub.add_parser("start", help="start the mission (MAV_CMD_MISSION_START)")
    cur = sub.add_parser("set-current", help="make item SEQ the current item")
    cur.add_argument("seq", type=int)
    for p in sub.choices.values():
        p.add_argument("--connect", default=DEFAULT_CONNECT,
                       help="this tool's end of the link, a pymavlink URL "
                            f"(default {DEFAULT_CONNECT})")
        p.add_argument("--target-system", type=int, default=None,
                       help="vehicle system id (default: the first vehicle heard)")
        p.add_argument("--target-component", type=int, default=None,
                       help="vehicle component id (default: the heartbeat's; 0 = all)")
        p.add_argument("--source-system", type=int, default=GCS_SYSTEM_ID,
                       help=f"this tool's system id (default {GCS_SYSTEM_ID})")
        p.add_argument("--timeout", type=float, default=ProtocolTimeouts.default_s,
                       help="seconds to wait for a response before resending "
                            f"(default {ProtocolTimeouts.default_s}, the spec's)")
        p.add_argument("--item-timeout", type=float, default=ProtocolTimeouts.item_s,
                       help="seconds to wait for a mission item while downloading "
                            f"(default {ProtocolTimeouts.item_s}, the spec's)")
        p.add_argument("--retries", type=int, default=ProtocolTimeouts.max_retries,
                       help=f"resends before giving up (default {ProtocolTimeouts.max_retries})")
        p.add_argument("--heartbeat-timeout", type=float, default=10.0,
                       help="seconds to wait for the vehicle's heartbeat (default 10)")
        p.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def main(argv=None, out=None, err=None) -> int:
    """Run the tool; returns the exit status (see the module docstring)."""
    out = out or sys.stdout
    err = err or sys.stderr
    args = build_parser().parse_args(argv)
    try:
        timeouts = ProtocolTimeouts(args.timeout, args.item_timeout, args.retries)
    except ValueError as exc:
        print(f"error: {exc}", file=err)
        return EXIT_FILE

    loaded = None
    if args.operation == "upload":
        try:
            loaded = load_mission_file(args.file, home_line=not args.no_home_line,
                                       check=not args.no_check, allow_empty=args.allow_empty)
        except MissionFileError as exc:
            print(f"error: {exc}", file=err)
            return EXIT_FILE
        for note in loaded.notes:
            print(f"note: {note}", file=out)

    try:
        parse_link_url(args.connect)        # a clear message for a bad URL
        conn = open_link(args.connect, source_system=args.source_system)
    except (OSError, ValueError, OverflowError) as exc:
        print(f"error: cannot open {args.connect}: {exc}", file=err)
        return EXIT_VEHICLE
    try:
        try:
            vehicle = wait_vehicle(conn, args.target_system, args.heartbeat_timeout)
        except MissionError as exc:
            print(f"error: {exc}", file=err)
            return EXIT_VEHICLE
        component = vehicle.component_id if args.target_component is None else args.target_component
        client = MissionClient(conn, vehicle.system_id, component, timeouts,
                               progress=None if args.quiet else _Progress(out))
        print(f"vehicle: system {vehicle.system_id} component {vehicle.component_id}", file=out)
        return _run(args, client, vehicle, loaded, out, err)
    finally:
        conn.close()


def _run(args, client: MissionClient, vehicle: Vehicle, loaded: Optional[LoadedMission],
         out, err) -> int:
    try:
        if args.operation == "upload":
            client.upload(loaded.items)
            print(f"uploaded {len(loaded.items)} items from {args.file}", file=out)
        elif args.operation == "download":
            items = client.download()
            home = client.request_home()
            notes = save_mission_file(args.file, items, home, vehicle.vehicle_type,
                                      vehicle.autopilot)
            for note in notes:
                print(f"warning: {note}", file=err)
            print(f"downloaded {len(items)} items to {args.file}", file=out)
        elif args.operation == "clear":
            client.clear()
            print("mission cleared", file=out)
        elif args.operation == "set-current":
            client.set_current(args.seq)
            print(f"current item is {args.seq}", file=out)
        elif args.operation == "start":
            client.start()
            print("mission started", file=out)
    except MissionRefused as exc:
        if args.operation == "upload" and exc.seq is not None and exc.seq < len(loaded.locations):
            print(f"error: the vehicle refused item {exc.seq} ({loaded.locations[exc.seq]}): "
                  f"{exc.result_name}", file=err)
        else:
            print(f"error: {exc}", file=err)
        return EXIT_VEHICLE
    except CommandRefused as exc:
        print(f"error: {exc}", file=err)
        return EXIT_VEHICLE
    except MissionError as exc:
        print(f"error: {exc}", file=err)
        return EXIT_VEHICLE
    except OSError as exc:
        print(f"error: {exc}", file=err)
        return EXIT_FILE
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
