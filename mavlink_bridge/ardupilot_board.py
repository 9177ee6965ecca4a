"""An ArduPilot Rover board as the autopilot's vehicle: ``python -m autopilot --board
ardupilot:URL``, the autopilot on a companion computer (docs/real-boat.md#a-pixhawk-boat-companion-mode).

The board keeps its sensors, its EKF and its servos; the companion reads its standard telemetry
and drives it in MANUAL through RC overrides:

- sensors, as the vehicle-link records the autopilot consumes: ``GLOBAL_POSITION_INT``
  (position, NED velocity; the board's EKF estimate) qualified by ``GPS_RAW_INT`` (fix type,
  satellites, accuracy) -> ``GpsRecord``; ``ATTITUDE`` -> ``AttitudeRecord``; the wind vane's
  ``NAMED_VALUE_FLOAT`` ``AppWndSpd`` (m/s) and ``AppWndDir`` (deg, the direction the apparent
  wind comes from, 0 head to wind, + from starboard: ``AP_WindVane::send_wind``) ->
  ``ApparentWindRecord``; ``WIND`` (the board's true-wind estimate) is kept for comparison only.
  Stream rates are requested (``REQUEST_DATA_STREAM``) and again every ``STREAM_REFRESH_S``.
  Times are the board's boot clock (``time_boot_ms``); the process maps them to its own clock.
- actuators: ``RC_CHANNELS_OVERRIDE`` on the steering and mainsail inputs the board's parameters
  name (:mod:`mavlink_bridge.ardupilot_setup`), sent from ``SYSID_MYGCS``, with the board
  switched to MANUAL and armed when the autopilot starts sailing. When the autopilot stops
  sailing (disarmed, failsafe, the board's heartbeat lost) or exits, the overrides are released
  (0 on the two channels), so the radio and the board's own failsafes take over again; a pilot
  who switches the board out of MANUAL also ends companion control until the autopilot is armed
  again.
- ``follow_clock``: the board's boot clock paces the autopilot (a frame marker each control
  period of board time) instead of the wall clock, for an ArduPilot SITL running faster than
  real time.
"""
from __future__ import annotations

import math
import time

from navlib.angles import wrap_pi

from . import vehicle_records as vr
from .board_link import BoardLink
from .ardupilot_setup import (BoardNotReady, channel_parameter_names, check_sailing_setup,
                              parameter_names)
from .dialect import sailboat as mavlink
from .links import Link

#: The system id the companion sends from (ArduPilot's default SYSID_MYGCS).
COMPANION_SYSTEM_ID = 255
#: Telemetry requested from the board, Hz of its clock: POSITION (GLOBAL_POSITION_INT),
#: EXTENDED_STATUS (GPS_RAW_INT), EXTRA1 (ATTITUDE), EXTRA3 (WIND and the apparent wind).
STREAM_RATES_HZ = {mavlink.MAV_DATA_STREAM_POSITION: 10, mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: 5,
                   mavlink.MAV_DATA_STREAM_EXTRA1: 20, mavlink.MAV_DATA_STREAM_EXTRA3: 10}
#: Stream requests are repeated this often (a rebooted board forgets them), s.
STREAM_REFRESH_S = 10.0
#: Rover's MANUAL mode number.
ROVER_MODE_MANUAL = 0
#: Mode and arming requests are repeated this often until the board reports them, s.
REQUEST_INTERVAL_S = 1.0
#: Wait for the board's first heartbeat, and for its parameters, this long, s.
CONNECT_TIMEOUT_S = 60.0
PARAM_TIMEOUT_S = 30.0
#: A round of parameter requests ends when no answer has come for this long, s.
PARAM_QUIET_S = 1.0
#: The two apparent-wind values pair up when their stamps are this close, s.
WIND_PAIR_S = 0.05
#: RC_CHANNELS_OVERRIDE: chan1-8 0 releases, UINT16_MAX ignores; chan9-18 0 ignores,
#: UINT16_MAX - 1 releases (common.xml).
_IGNORE_LOW, _RELEASE_LOW = 65535, 0
_IGNORE_HIGH, _RELEASE_HIGH = 0, 65534
#: Releases sent when leaving companion control (UDP may lose one).
RELEASE_REPEATS = 3


class ArduPilotBoard(BoardLink):
    """The companion's side of an ArduPilot Rover board.

    Parameters
    ----------
    url : str
        MAVLink link URL to the board (a telemetry port: ``/dev/ttyACM0,115200``,
        ``tcp:HOST:PORT``, ``udpin:HOST:PORT``).
    say : callable
        ``say(text, severity=6)``: status text of the autopilot.
    control_period_s : float
        The autopilot's control period (frame markers with ``follow_clock``), s.
    follow_clock : bool
        Pace the autopilot with the board's boot clock (SITL faster than real time).
    config : VehicleLinkConfig
        ``rudder_limit_rad``: the rudder angle at full steering.

    Raises
    ------
    BoardNotReady
        No ArduPilot Rover board answered, or it is not set up for companion sailing.
    """

    def __init__(self, url, say=None, control_period_s=0.1, follow_clock=False,
                 config=vr.DEFAULT_CONFIG, clock=time.monotonic):
        self.say = say or (lambda text, severity=6: None)
        self._clock = clock
        super().__init__(Link(url, COMPANION_SYSTEM_ID, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER,
                              decode_records=False))
        try:
            self.target = self._wait_board()
            params = self._read_parameters()
            self.setup, warnings = check_sailing_setup(params, COMPANION_SYSTEM_ID,
                                                       config.rudder_limit_rad)
        except BaseException:
            self.link.close()
            raise
        for text in warnings:
            self.say(text, 4)
        self.say(f"ArduPilot board {self.target}: steering on RC{self.setup.steering.channel}, "
                 f"mainsail on RC{self.setup.mainsail.channel}")
        self.period = float(control_period_s)
        self.follow_clock = bool(follow_clock)
        self._next_frame = None
        self._frame = 0
        self.released = True
        self.left_manual = False       # the pilot took the board out of MANUAL
        self._manual_seen = False      # MANUAL reported since companion control began
        self._release_left = 0
        self._last_request = -math.inf
        self._streams_sent = -math.inf
        self.board_mode = None
        self.board_armed = False
        self._gps_raw = None
        self._wind_speed = None        # (time_s, m/s)
        self.board_true_wind = None    # (from_rad, speed_mps) of WIND
        self.counters_extra = {"overrides_sent": 0, "releases_sent": 0, "stale_pairs": 0}
        self._request_streams(self._clock())

    # --- start-up -------------------------------------------------------------------------
    def _wait_board(self):
        end = self._clock() + CONNECT_TIMEOUT_S
        while self._clock() < end:
            self.link.send_heartbeat(mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                     mavlink.MAV_AUTOPILOT_INVALID)
            for msg in self.link.recv(0.5):
                if msg.get_type() == "HEARTBEAT" and msg.autopilot == \
                        mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
                    if msg.type not in (mavlink.MAV_TYPE_SURFACE_BOAT,
                                        mavlink.MAV_TYPE_GROUND_ROVER):
                        raise BoardNotReady(f"the ArduPilot board on {self.link.url} is not "
                                            f"Rover (MAV_TYPE {msg.type})")
                    return msg.get_srcSystem(), msg.get_srcComponent()
        raise BoardNotReady(f"no ArduPilot heartbeat on {self.link.url} within "
                            f"{CONNECT_TIMEOUT_S:.0f} s")

    def _fetch(self, names, timeout_s, rounds=2):
        """PARAM_REQUEST_READ by name, again (up to ``rounds`` times) for those not answered;
        a round ends when answers stop for ``PARAM_QUIET_S``. A name never answered is one this
        firmware does not have (its default applies)."""
        sysid, compid = self.target
        values, wanted = {}, list(dict.fromkeys(names))
        deadline = self._clock() + timeout_s
        for _ in range(rounds):
            if not wanted or self._clock() > deadline:
                break
            for name in wanted:
                self.link.send(self.link.mav.param_request_read_encode(
                    sysid, compid, name.encode("ascii"), -1))
            last_answer = self._clock()
            while wanted and self._clock() < deadline \
                    and self._clock() - last_answer < PARAM_QUIET_S:
                for msg in self.link.recv(0.05):
                    if msg.get_type() == "PARAM_VALUE":
                        pid = msg.param_id
                        pid = pid.decode("ascii", "replace") if isinstance(pid, bytes) else pid
                        values[pid.rstrip("\x00")] = float(msg.param_value)
                        last_answer = self._clock()
                wanted = [n for n in wanted if n not in values]
        return values

    def _read_parameters(self):
        values = self._fetch(parameter_names(), PARAM_TIMEOUT_S)
        if not values:
            raise BoardNotReady(f"the ArduPilot board on {self.link.url} answered no parameter "
                                "request")
        steer = int(values.get("RCMAP_ROLL", 1))
        options = [n for n in range(1, 17) if int(values.get(f"RC{n}_OPTION", 0)) == 207]
        sail = options[0] if options else int(values.get("RCMAP_THROTTLE", 3))
        values.update(self._fetch(channel_parameter_names(steer) + channel_parameter_names(sail),
                                  PARAM_TIMEOUT_S))
        missing = [n for n in parameter_names() if n not in values]
        if missing:
            self.say("board parameters not found (their defaults apply): " + ", ".join(missing))
        return values

    def _request_streams(self, now):
        sysid, compid = self.target
        for stream, rate in STREAM_RATES_HZ.items():
            self.link.send(self.link.mav.request_data_stream_encode(sysid, compid, stream, rate, 1))
        self._streams_sent = now

    # --- telemetry -> records ---------------------------------------------------------------
    def recv(self) -> list:
        now = self._clock()
        if now - self._streams_sent > STREAM_REFRESH_S:
            self._request_streams(now)
        out = []
        for msg in self.link.recv():
            if (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
                continue
            kind = msg.get_type()
            try:
                rec = getattr(self, f"_on_{kind.lower()}", _ignore)(msg)
            except vr.InvalidRecordError:
                self.link.counters.discarded += 1
                continue
            if rec is None:
                continue
            out.append(rec)
            if self.follow_clock and isinstance(rec, vr.AttitudeRecord):
                out.extend(self._frames_to(rec.time_s))
        return out

    def _frames_to(self, board_time_s):
        """Frame markers for every control period of board time passed."""
        if self._next_frame is None:
            self._next_frame = math.floor(board_time_s / self.period) * self.period
        out = []
        while self._next_frame <= board_time_s + 1e-9:
            out.append(vr.FrameEndRecord(self._frame, self._next_frame))
            self._frame += 1
            self._next_frame += self.period
        return out

    def _on_heartbeat(self, msg):
        self.board_mode = msg.custom_mode
        self.board_armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        if not self.released and self.board_mode != ROVER_MODE_MANUAL and self._manual_seen:
            self.left_manual = True
            self.say(f"the board left MANUAL (mode {self.board_mode}): companion control "
                     "released until the autopilot is armed again", 4)
            self._start_release()
        if self.board_mode == ROVER_MODE_MANUAL:
            self._manual_seen = True
        return None

    def _on_gps_raw_int(self, msg):
        self._gps_raw = msg
        return None

    def _on_global_position_int(self, msg):
        raw = self._gps_raw
        fix = int(raw.fix_type) if raw is not None else 0
        sats = int(raw.satellites_visible) if raw is not None else 0
        h_acc = getattr(raw, "h_acc", 0) if raw is not None else 0
        if h_acc:
            eph = h_acc / 1000.0                          # mm
        elif raw is not None and raw.eph not in (0, 65535):
            eph = raw.eph / 100.0 * 2.0                   # HDOP x 100, 2 m per unit HDOP
        else:
            eph = 10.0
        vn, ve = msg.vx / 100.0, msg.vy / 100.0          # cm/s
        return vr.GpsRecord(msg.time_boot_ms / 1000.0, msg.lat / 1e7, msg.lon / 1e7,
                            math.hypot(vn, ve), math.atan2(ve, vn) if vn or ve else 0.0,
                            vn, ve, min(fix, vr.MAX_GPS_FIX_TYPE), min(sats, 255), eph)

    def _on_attitude(self, msg):
        return vr.AttitudeRecord(msg.time_boot_ms / 1000.0, msg.roll, wrap_pi(msg.yaw),
                                 msg.rollspeed, msg.yawspeed)

    def _on_named_value_float(self, msg):
        name = msg.name.decode("ascii", "replace") if isinstance(msg.name, bytes) else msg.name
        name = name.rstrip("\x00")
        t = msg.time_boot_ms / 1000.0
        if name == "AppWndSpd":
            self._wind_speed = (t, float(msg.value))
        elif name == "AppWndDir":
            if self._wind_speed is None or abs(self._wind_speed[0] - t) > WIND_PAIR_S:
                self.counters_extra["stale_pairs"] += 1
                return None
            return vr.ApparentWindRecord(t, self._wind_speed[1],
                                         wrap_pi(math.radians(float(msg.value))))
        return None

    def _on_wind(self, msg):
        self.board_true_wind = (math.radians(msg.direction), float(msg.speed))
        return None

    # --- commands -> RC overrides ---------------------------------------------------------
    def set_released(self, released: bool):
        """The process says, every step, whether the autopilot is sailing (False) or not
        (True: disarmed, failsafe, board lost)."""
        if released:
            if not self.released:
                self._start_release()
            # A pilot's take-over lasts until the autopilot itself stops sailing.
            self.left_manual = False
        elif self.released and not self.left_manual:
            self.released = False
            self._manual_seen = self.board_mode == ROVER_MODE_MANUAL
            self.say("companion control: board to MANUAL, rudder and sheet by RC override")

    def _start_release(self):
        self.released = True
        self._release_left = RELEASE_REPEATS
        self.say("companion control released: RC overrides off", 4)

    def _overrides(self, steering, mainsail, release=False):
        chans = [_IGNORE_LOW] * 8 + [_IGNORE_HIGH] * 10
        for ch, pwm in ((self.setup.steering.channel, steering),
                        (self.setup.mainsail.channel, mainsail)):
            if release:
                pwm = _RELEASE_LOW if ch <= 8 else _RELEASE_HIGH
            chans[ch - 1] = int(pwm)
        sysid, compid = self.target
        return self.link.mav.rc_channels_override_encode(sysid, compid, *chans)

    def send(self, item) -> bool:
        """An actuator command becomes an RC override (or a release); other items go as they
        are."""
        if not isinstance(item, vr.ActuatorCommandRecord):
            return self.link.send(item)
        now = self._clock()
        if self.released:
            if self._release_left > 0:
                self._release_left -= 1
                self.counters_extra["releases_sent"] += 1
                return self.link.send(self._overrides(0, 0, release=True))
            return True
        sysid, compid = self.target
        if now - self._last_request >= REQUEST_INTERVAL_S:
            if self.board_mode != ROVER_MODE_MANUAL:
                self.link.send(self.link.mav.set_mode_encode(
                    sysid, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ROVER_MODE_MANUAL))
                self._last_request = now
            elif not self.board_armed:
                self.link.send(self.link.mav.command_long_encode(
                    sysid, compid, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
                self._last_request = now
        self.counters_extra["overrides_sent"] += 1
        return self.link.send(self._overrides(self.setup.steering_pwm(item.rudder_rad),
                                              self.setup.mainsail_pwm(item.sheet_rad)))

    def send_heartbeat(self, mav_type, autopilot, base_mode=0, custom_mode=0,
                       system_status=mavlink.MAV_STATE_ACTIVE) -> bool:
        """The companion's heartbeat (an onboard controller; the board counts it as its
        ground station's, SYSID_MYGCS)."""
        return self.link.send_heartbeat(mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                        mavlink.MAV_AUTOPILOT_INVALID, base_mode, custom_mode,
                                        system_status)

    # --- what the process reads like a Link (the rest passes through BoardLink) ------------
    @property
    def peers(self):
        return {k: v for k, v in self.link.peers.items() if k == self.target}

    @property
    def has_peer(self):
        return self.link.peer_alive(*self.target)

    def stats(self) -> dict:
        wind = self.board_true_wind
        return {"ardupilot": {"url": self.link.url, "target": list(self.target),
                              **self.counters_extra,
                              "board_true_wind": None if wind is None else {
                                  "from_deg": math.degrees(wind[0]), "speed_mps": wind[1]}}}

    def close(self):
        """Release the overrides, then close the link."""
        if not self.link.closed:
            for _ in range(RELEASE_REPEATS):
                self.link.send(self._overrides(0, 0, release=True))
            self.link.close()


def _ignore(msg):
    return None
