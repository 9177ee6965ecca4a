"""Live terminal view of a boat's telemetry over MAVLink.

Usage::

    python -m tools.watch [--connect URL] [--system N] [--once] [--timeout S]

``--connect`` is this tool's own end of the link, as MAVProxy's ``--master``: the default
``udpin:0.0.0.0:14550`` listens where the autopilot sends its GCS traffic; ``udpout:HOST:PORT``
talks to an autopilot listening there. The tool sends a ground-station HEARTBEAT once a second
(so that the autopilot counts it as a ground station, and a ``udpin`` autopilot learns where to
send) and shows, from the autopilot's standard telemetry (``docs/ground-station.md``):

| line | from |
| --- | --- |
| mode, armed, state, failsafe, unhealthy sensors | ``HEARTBEAT``, ``SYS_STATUS`` |
| position, speed over ground, heading | ``GLOBAL_POSITION_INT``, ``VFR_HUD`` |
| heel | ``ATTITUDE`` roll |
| true wind (FROM), apparent wind | ``WIND``, ``NAMED_VALUE_FLOAT`` ``AppWndSpd``/``AppWndDir`` |
| current waypoint, distance, cross-track error, bearings | ``MISSION_CURRENT``, ``NAV_CONTROLLER_OUTPUT`` |
| rudder and sheet commands | ``SERVO_OUTPUT_RAW`` servo1/servo3 through the PWM maps of ``autopilot.gcs`` |
| last status texts | ``STATUSTEXT`` (long texts reassembled from their chunks) |

On a terminal the view is redrawn in place (ANSI cursor-home and clear; no curses); when the
output is not a terminal one summary line is printed per refresh. ``--once`` prints one full
snapshot as soon as every message above (``NAV_CONTROLLER_OUTPUT`` excepted: it only exists in
the guided modes) has arrived, then exits.

Exit status: 0 success, 1 no vehicle heard (or, with ``--once``, an incomplete snapshot) before
``--timeout``, 2 usage or a link that cannot be opened.
"""
from __future__ import annotations

import argparse
import collections
import math
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Optional

os.environ["MAVLINK20"] = "1"  # MAVLink 2 before pymavlink.mavutil is imported
from pymavlink import mavutil  # noqa: E402
from mavlink_bridge.link_urls import parse_link_url  # noqa: E402

from mavlink_bridge import gcs_encoding  # noqa: E402
from mavlink_bridge.gcs_common import GroundStationConfig  # noqa: E402
from mavlink_bridge.statustext import STATUSTEXT_CHUNK_BYTES  # noqa: E402
from autopilot.modes import mode_name  # noqa: E402
from mavlink_bridge.dialect import sailboat as mavlink  # noqa: E402
from mavlink_bridge.dialect.sailboat import (  # noqa: E402  (MAVLink numbers: from the dialect)
    MAV_AUTOPILOT_INVALID, MAV_COMP_ID_MISSIONPLANNER, MAV_MODE_FLAG_SAFETY_ARMED, MAV_STATE_ACTIVE,
    MAV_STATE_CRITICAL, MAV_TYPE_GCS)

DEFAULT_CONNECT = "udpin:0.0.0.0:14550"
GCS_SYSTEM_ID = 255          # the conventional ground-station system id
GCS_COMPONENT_ID = MAV_COMP_ID_MISSIONPLANNER


def _enum_names(enum: str) -> dict:
    """Value -> short name (prefix cut) of a dialect enum, without its ``_ENUM_END``."""
    return {value: entry.name[len(enum) + 1:] for value, entry in mavlink.enums[enum].items()
            if not entry.name.endswith("_ENUM_END")}


STATE_NAMES = _enum_names("MAV_STATE")
SEVERITY_NAMES = tuple(_enum_names("MAV_SEVERITY").values())

SNAPSHOT_MESSAGES = ("HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD",
                     "WIND", "SERVO_OUTPUT_RAW", "MISSION_CURRENT")
"""Messages a ``--once`` snapshot waits for."""

STATUSTEXT_LINES = 5          # status texts kept for the view
CHUNK_BYTES = STATUSTEXT_CHUNK_BYTES


def _fmt(value: Optional[float], spec: str, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "--"
    return f"{value:{spec}}{unit}"


@dataclass
class Snapshot:
    """What is known of one vehicle, updated message by message.

    Parameters
    ----------
    system_id : int or None
        The vehicle to follow; None follows the first autopilot heartbeat heard.
    rudder_limit_deg, sheet_max_deg : float
        The PWM maps' full scale (``autopilot.gcs.GroundStationConfig`` defaults 35 and 90 deg).
    """

    system_id: Optional[int] = None
    rudder_limit_deg: float = math.degrees(GroundStationConfig.rudder_limit_rad)
    sheet_max_deg: float = math.degrees(GroundStationConfig.sheet_max_rad)
    mode: Optional[int] = None
    armed: Optional[bool] = None
    system_status: Optional[int] = None
    unhealthy: tuple = ()
    lat_deg: Optional[float] = None
    lon_deg: Optional[float] = None
    sog_mps: Optional[float] = None
    speed_through_water_mps: Optional[float] = None
    heading_deg: Optional[float] = None
    heel_deg: Optional[float] = None
    true_wind_from_deg: Optional[float] = None
    true_wind_speed_mps: Optional[float] = None
    apparent_wind_speed_mps: Optional[float] = None
    apparent_wind_angle_deg: Optional[float] = None
    mission_seq: Optional[int] = None
    mission_total: Optional[int] = None
    wp_dist_m: Optional[float] = None
    xtrack_m: Optional[float] = None
    nav_bearing_deg: Optional[float] = None
    target_bearing_deg: Optional[float] = None
    rudder_deg: Optional[float] = None
    sheet_deg: Optional[float] = None
    texts: collections.deque = field(default_factory=lambda: collections.deque(maxlen=STATUSTEXT_LINES))
    seen: set = field(default_factory=set)
    _chunks: dict = field(default_factory=dict)

    def update(self, msg) -> bool:
        """Take one message into account; True if it came from the followed vehicle."""
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            return False
        source = msg.get_srcSystem()
        if self.system_id is None:
            if (mtype == "HEARTBEAT" and msg.autopilot != MAV_AUTOPILOT_INVALID
                    and msg.type != MAV_TYPE_GCS):
                self.system_id = source
            else:
                return False
        if source != self.system_id:
            return False
        handler = getattr(self, "_on_" + mtype.lower(), None)
        if handler is None:
            return True
        handler(msg)
        self.seen.add(mtype)
        return True

    # -- per message ---------------------------------------------------------------------------
    def _on_heartbeat(self, msg):
        if msg.type == MAV_TYPE_GCS:
            return
        self.mode = int(msg.custom_mode)
        self.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
        self.system_status = int(msg.system_status)

    def _on_sys_status(self, msg):
        present = int(msg.onboard_control_sensors_present)
        health = int(msg.onboard_control_sensors_health)
        names = [name for name, bits in gcs_encoding.SENSOR_BITS.items()
                 if present & bits and (health & bits) != bits]
        if present & gcs_encoding.CONTROL_BITS and (health & gcs_encoding.CONTROL_BITS) != gcs_encoding.CONTROL_BITS:
            names.append("control")
        self.unhealthy = tuple(names)

    def _on_global_position_int(self, msg):
        self.lat_deg = msg.lat / 1e7
        self.lon_deg = msg.lon / 1e7
        self.sog_mps = math.hypot(msg.vx, msg.vy) / 100.0
        if msg.hdg != 65535:
            self.heading_deg = msg.hdg / 100.0

    def _on_vfr_hud(self, msg):
        self.speed_through_water_mps = float(msg.airspeed)
        self.sog_mps = float(msg.groundspeed)
        self.heading_deg = float(msg.heading)

    def _on_attitude(self, msg):
        self.heel_deg = math.degrees(msg.roll)

    def _on_wind(self, msg):
        self.true_wind_from_deg = float(msg.direction) % 360.0
        self.true_wind_speed_mps = float(msg.speed)

    def _on_named_value_float(self, msg):
        name = msg.name.decode("ascii", "replace") if isinstance(msg.name, bytes) else str(msg.name)
        name = name.rstrip("\x00")
        if name == "AppWndSpd":
            self.apparent_wind_speed_mps = float(msg.value)
        elif name == "AppWndDir":
            self.apparent_wind_angle_deg = float(msg.value)

    def _on_mission_current(self, msg):
        self.mission_seq = int(msg.seq)
        self.mission_total = int(getattr(msg, "total", 0))

    def _on_nav_controller_output(self, msg):
        self.wp_dist_m = float(msg.wp_dist)
        self.xtrack_m = float(msg.xtrack_error)
        self.nav_bearing_deg = float(msg.nav_bearing) % 360.0
        self.target_bearing_deg = float(msg.target_bearing) % 360.0

    def _on_servo_output_raw(self, msg):
        rudder_pwm, sheet_pwm = int(msg.servo1_raw), int(msg.servo3_raw)
        if rudder_pwm:
            self.rudder_deg = gcs_encoding.pwm_to_rudder_norm(rudder_pwm) * self.rudder_limit_deg
        if sheet_pwm:
            self.sheet_deg = gcs_encoding.pwm_to_sheet_norm(sheet_pwm) * self.sheet_max_deg

    def _on_statustext(self, msg):
        raw = msg.text.encode("utf-8", "replace") if isinstance(msg.text, str) else bytes(msg.text)
        raw = raw.split(b"\x00", 1)[0]
        chunk_id = int(getattr(msg, "id", 0))
        severity = SEVERITY_NAMES[msg.severity] if 0 <= msg.severity < 8 else str(msg.severity)
        if chunk_id == 0:
            self.texts.append(f"{severity}: {raw.decode('utf-8', 'replace')}")
            return
        parts = self._chunks.setdefault(chunk_id, {})
        parts[int(getattr(msg, "chunk_seq", 0))] = raw
        if len(raw) < CHUNK_BYTES:   # the last chunk is never full
            text = b"".join(parts[i] for i in sorted(parts))
            del self._chunks[chunk_id]
            self.texts.append(f"{severity}: {text.decode('utf-8', 'replace')}")
        while len(self._chunks) > 8:
            del self._chunks[next(iter(self._chunks))]

    # -- output --------------------------------------------------------------------------------
    def missing(self) -> list:
        """Messages of :data:`SNAPSHOT_MESSAGES` not yet received."""
        return [m for m in SNAPSHOT_MESSAGES if m not in self.seen]

    def render(self) -> list:
        """The full view, one string per line."""
        state = STATE_NAMES.get(self.system_status, "--") if self.system_status is not None else "--"
        armed = "--" if self.armed is None else ("ARMED" if self.armed else "disarmed")
        mode = "--" if self.mode is None else mode_name(self.mode)
        health = "all healthy" if not self.unhealthy else "UNHEALTHY: " + ", ".join(self.unhealthy)
        if self.system_status == MAV_STATE_CRITICAL:
            health = "FAILSAFE; " + health
        if self.mission_seq is None:
            waypoint = "--"
        else:
            waypoint = f"{self.mission_seq}" + (f"/{self.mission_total}" if self.mission_total else "")
        lines = [
            f"system {self.system_id if self.system_id is not None else '--'}  mode {mode}  "
            f"{armed}  state {state}  {health}",
            f"position  {_fmt(self.lat_deg, '.7f')} {_fmt(self.lon_deg, '.7f')}   "
            f"SOG {_fmt(self.sog_mps, '.2f', ' m/s')}  STW {_fmt(self.speed_through_water_mps, '.2f', ' m/s')}"
            f"  heading {_fmt(self.heading_deg, '.0f', ' deg')}",
            f"heel      {_fmt(self.heel_deg, '+.1f', ' deg')}",
            f"wind      true from {_fmt(self.true_wind_from_deg, '.0f', ' deg')} at "
            f"{_fmt(self.true_wind_speed_mps, '.1f', ' m/s')}   apparent "
            f"{_fmt(self.apparent_wind_angle_deg, '+.0f', ' deg')} at "
            f"{_fmt(self.apparent_wind_speed_mps, '.1f', ' m/s')}",
            f"waypoint  {waypoint}  distance {_fmt(self.wp_dist_m, '.0f', ' m')}  cross-track "
            f"{_fmt(self.xtrack_m, '+.1f', ' m')}  course to steer "
            f"{_fmt(self.nav_bearing_deg, '.0f', ' deg')}  bearing to target "
            f"{_fmt(self.target_bearing_deg, '.0f', ' deg')}",
            f"actuators rudder {_fmt(self.rudder_deg, '+.1f', ' deg')}  sheet "
            f"{_fmt(self.sheet_deg, '.1f', ' deg')}",
        ]
        lines.extend(f"  {text}" for text in self.texts)
        return lines

    def summary_line(self) -> str:
        """One line for a log (output that is not a terminal)."""
        mode = "--" if self.mode is None else mode_name(self.mode)
        return (f"{mode} {'ARMED' if self.armed else 'disarmed'} "
                f"{_fmt(self.lat_deg, '.7f')},{_fmt(self.lon_deg, '.7f')} "
                f"sog {_fmt(self.sog_mps, '.2f')} hdg {_fmt(self.heading_deg, '.0f')} "
                f"heel {_fmt(self.heel_deg, '+.1f')} wind {_fmt(self.true_wind_from_deg, '.0f')}/"
                f"{_fmt(self.true_wind_speed_mps, '.1f')} wp {self.mission_seq if self.mission_seq is not None else '--'} "
                f"xte {_fmt(self.xtrack_m, '+.1f')} rudder {_fmt(self.rudder_deg, '+.1f')} "
                f"sheet {_fmt(self.sheet_deg, '.1f')}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m tools.watch",
        description="Live terminal view of a sailboat autopilot's MAVLink telemetry.")
    parser.add_argument("--connect", default=DEFAULT_CONNECT,
                        help=f"this tool's end of the link (default {DEFAULT_CONNECT})")
    parser.add_argument("--system", type=int, default=None,
                        help="vehicle system id to show (default: the first autopilot heard)")
    parser.add_argument("--once", action="store_true",
                        help="print one snapshot once every telemetry message has arrived, then exit")
    parser.add_argument("--timeout", type=float, default=10.0,
                        help="--once: give up after this many seconds (default 10); live view: "
                             "report when no vehicle is heard for this long")
    parser.add_argument("--refresh", type=float, default=2.0, help="redraws per second (default 2)")
    parser.add_argument("--rudder-limit-deg", type=float,
                        default=math.degrees(GroundStationConfig.rudder_limit_rad),
                        help="rudder angle of PWM 1100/1900 (default 35)")
    parser.add_argument("--sheet-max-deg", type=float,
                        default=math.degrees(GroundStationConfig.sheet_max_rad),
                        help="sheet angle of PWM 1900 (default 90)")
    parser.add_argument("--source-system", type=int, default=GCS_SYSTEM_ID,
                        help=f"this tool's system id (default {GCS_SYSTEM_ID})")
    return parser


def main(argv=None, out=None, err=None) -> int:
    out = out or sys.stdout
    err = err or sys.stderr
    args = build_parser().parse_args(argv)
    for name in ("timeout", "refresh", "rudder_limit_deg", "sheet_max_deg"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            print(f"watch: error: --{name.replace('_', '-')} must be positive", file=err)
            return 2
    if not 1 <= args.source_system <= 255:
        print("watch: error: --source-system must be 1-255", file=err)
        return 2
    try:
        parse_link_url(args.connect)        # a clear message for a bad URL (issue 13, point 6)
        conn = mavutil.mavlink_connection(args.connect, source_system=args.source_system,
                                          source_component=GCS_COMPONENT_ID)
    except (OSError, ValueError, OverflowError) as exc:
        print(f"watch: error: cannot open {args.connect}: {exc}", file=err)
        return 2
    snapshot = Snapshot(system_id=args.system, rudder_limit_deg=args.rudder_limit_deg,
                        sheet_max_deg=args.sheet_max_deg)
    is_tty = hasattr(out, "isatty") and out.isatty()
    start = time.monotonic()
    next_heartbeat = start
    next_draw = start
    last_heard = None
    try:
        while True:
            now = time.monotonic()
            if now >= next_heartbeat:
                next_heartbeat = now + 1.0
                try:
                    conn.mav.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0,
                                            MAV_STATE_ACTIVE)
                except OSError:
                    pass   # udpin before anyone was heard: nowhere to send yet
            msg = conn.recv_match(blocking=True, timeout=0.05)
            now = time.monotonic()
            if msg is not None and snapshot.update(msg):
                last_heard = now
            if args.once:
                if not snapshot.missing():
                    print("\n".join(snapshot.render()), file=out, flush=True)
                    return 0
                if now - start > args.timeout:
                    if last_heard is None:
                        print(f"watch: no vehicle heard on {args.connect} within "
                              f"{args.timeout:g} s", file=err)
                    else:
                        print("\n".join(snapshot.render()), file=out, flush=True)
                        print("watch: incomplete snapshot, missing " + ", ".join(snapshot.missing()),
                              file=err)
                    return 1
                continue
            if now >= next_draw:
                next_draw = now + 1.0 / args.refresh
                if is_tty:
                    out.write("\x1b[H\x1b[J" + "\n".join(snapshot.render()) + "\n")
                    if last_heard is None or now - last_heard > args.timeout:
                        out.write(f"(no vehicle heard on {args.connect})\n")
                    out.flush()
                elif last_heard is not None:
                    print(snapshot.summary_line(), file=out, flush=True)
    except KeyboardInterrupt:
        return 0
    finally:
        conn.close()


if __name__ == "__main__":
    sys.exit(main())
