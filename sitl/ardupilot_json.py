"""The SITL as an ArduPilot JSON physics backend: ``python -m sitl --ardupilot-json``.

ArduPilot's SITL firmware (``ardurover --model JSON:127.0.0.1``) flies an external physics model
through a small UDP protocol (docs/ardupilot.md, section "The JSON protocol", describes it in this
project's words). This module is that external model: the same plant, environment, seed, servos
and truth log as the normal SITL process (``sitl/process.py``), but spoken to by ArduPilot instead
of this project's autopilot.

The exchange is a lockstep, one UDP datagram each way per frame:

- ArduPilot sends a binary servo packet (magic 18458 with 16 PWM channels, or 29569 with 32),
  carrying its frame rate and a frame counter;
- the backend answers with one compact JSON line of the vehicle's state at the new time
  (timestamp, body gyro and specific force, NED position and velocity about home, Euler attitude,
  apparent wind for ``windvane``), framed by newlines.

A packet whose counter did not change is a resend (ArduPilot repeats its packet when it has waited
a second for an answer): it is answered with the last line again, without stepping. A counter that
goes backwards is a restarted ArduPilot: the simulation starts again from its initial state (same
seed, so the same gusts and waves) and the truth log is rewritten from t = 0.

Frames and physics steps: the plant keeps its own RK4 step (the scenario's ``physics_dt_s``, 0.05 s
by default, as for every other controller); the frames are ``1 / SIM_RATE_HZ`` apart (the
parameter file's value, 50 Hz: one frame per loop of Rover's 50 Hz main loop), whatever the frame
rate ArduPilot puts in its packets (it follows the timestamps it receives). When a frame's time
passes the end of the current physics step, the latest PWM becomes the servo commands and the
plant is advanced one step; a frame inside a step reports the state linearly interpolated between
the step's two ends (Euler angles and position). The velocity and the Euler rates (hence the
gyro) are the mean over the frame, the change since the previous frame divided by the frame time,
so the gyro is exactly consistent with the attitude sent and the velocity with the position; the
specific force is the change of that velocity over the frame, minus gravity, in body axes.

Conventions of the state line (ArduPilot's): body axes forward-right-down; ``gyro`` = (p, q, r)
body rates, rad/s; ``accel_body`` = specific force, m/s^2, (0, 0, -9.81) at rest; ``position`` and
``velocity`` north-east-down about home, m and m/s (down is 0: the yacht does not heave);
``attitude`` = (roll, pitch, yaw), rad, yaw clockwise from north, pitch 0 (no pitch in the
4-DOF plant); ``windvane.direction`` = the direction the apparent wind comes from, clockwise from
the bow, rad (0 head to wind), and ``windvane.speed`` = apparent wind speed, m/s: the masthead
anemometer's latest measurement, with the same noise and rate as the project's controllers see.
"""
from __future__ import annotations

import json
import math
import os
import signal
import socket
import struct
import sys
import time
from typing import NamedTuple

from sitl.sensors import AnemometerMeasurement

#: Servo packet magic numbers: 16 channels, and 32 channels (ArduPilot's SERVO_32_ENABLE = 1).
MAGIC_16 = 18458
MAGIC_32 = 29569
_HEADER = struct.Struct("<HHI")           # magic, frame_rate (Hz), frame_count
_PACKETS = {MAGIC_16: struct.Struct("<HHI16H"), MAGIC_32: struct.Struct("<HHI32H")}

#: UDP port of the backend for instance 0; instance N uses JSON_PORT + 10 N (ArduPilot's -I N).
JSON_PORT = 9002
#: Frames per simulated second when the parameter file sets no SIM_RATE_HZ: Rover's 50 Hz main
#: loop. ArduPilot follows the timestamps it receives, so the frame rate in its servo packets
#: (1200 Hz unless set) is not used: at 1200 Hz the exchange, not the physics, would set the
#: speed (1.4x real time measured).
FRAME_RATE_HZ = 50.0
#: The longest a receive waits before the loop looks at its stop flag again, s.
RECEIVE_TIMEOUT_S = 0.2
#: Standard gravity, m/s^2 (the specific force at rest is (0, 0, -G)).
GRAVITY = 9.80665
#: ArduPilot's servo output functions the backend reads: ground steering (the rudder) and the
#: mainsail sheet.
FUNCTION_GROUND_STEERING = 26
FUNCTION_MAINSAIL = 89

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
#: The parameter file shipped for this yacht: servo channels and PWM ranges, sensors, sailing.
DEFAULT_PARM = os.path.join(ROOT, "missions", "ardupilot", "xj12.parm")


class ServoPacket(NamedTuple):
    """One servo packet from ArduPilot."""

    magic: int
    frame_rate: int        # Hz, ArduPilot's SIM_RATE_HZ
    frame_count: int       # increments per frame; resets when ArduPilot restarts
    pwm: tuple             # 16 or 32 PWM values, us (channel 1 first)


def parse_servo_packet(data: bytes) -> ServoPacket:
    """Decode a servo packet.

    Raises
    ------
    ValueError
        For an unknown magic number or a packet of the wrong length for its magic.
    """
    if len(data) < _HEADER.size:
        raise ValueError(f"servo packet too short: {len(data)} bytes")
    magic = _HEADER.unpack_from(data)[0]
    fmt = _PACKETS.get(magic)
    if fmt is None:
        raise ValueError(f"unknown servo packet magic {magic}")
    if len(data) != fmt.size:
        raise ValueError(f"servo packet with magic {magic}: {len(data)} bytes, expected {fmt.size}")
    fields = fmt.unpack(data)
    return ServoPacket(fields[0], fields[1], fields[2], tuple(fields[3:]))


def servo_packet(frame_count: int, pwm, frame_rate: int = 100, channels: int = 16) -> bytes:
    """Encode a servo packet as ArduPilot sends it (for tests and tools)."""
    magic = MAGIC_16 if channels == 16 else MAGIC_32
    pwm = list(pwm) + [0] * (channels - len(pwm))
    return _PACKETS[magic].pack(magic, frame_rate, frame_count, *pwm[:channels])


def read_parm(path: str) -> dict:
    """An ArduPilot parameter file (``NAME VALUE`` per line, ``#`` comments) as a dict."""
    out = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.replace(",", " ").split()
            if len(parts) < 2:
                raise ValueError(f"{path}: cannot read parameter line {line!r}")
            out[parts[0].upper()] = float(parts[1])
    return out


class ServoMap:
    """PWM -> rudder angle and sheet from ArduPilot's servo parameters.

    The rudder is the channel whose ``SERVOn_FUNCTION`` is 26 (ground steering): ``SERVOn_TRIM``
    is the rudder centred, ``SERVOn_MAX`` full to starboard (ArduPilot's positive steering turns
    right, so does this plant's positive rudder) and ``SERVOn_MIN`` full to port, each mapped to
    the servo's end stop. The sheet is the channel with function 89 (mainsail): ``SERVOn_MIN`` is
    sheeted hard in (ArduPilot's mainsail output 0, ``SAIL_ANGLE_MIN``) and ``SERVOn_MAX`` fully
    eased (output 100, ``SAIL_ANGLE_MAX``), linearly between the sheet servo's range. ``REVERSED``
    swaps the ends. A PWM of 0 (channel not driven yet) leaves the command where it was.
    """

    def __init__(self, params: dict):
        self.rudder = self._channel(params, FUNCTION_GROUND_STEERING, "rudder (ground steering)")
        self.sail = self._channel(params, FUNCTION_MAINSAIL, "mainsail")

    @staticmethod
    def _channel(params, function, what):
        for n in range(1, 33):
            if int(params.get(f"SERVO{n}_FUNCTION", -1)) == function:
                lo = params.get(f"SERVO{n}_MIN", 1100.0)
                hi = params.get(f"SERVO{n}_MAX", 1900.0)
                trim = params.get(f"SERVO{n}_TRIM", 0.5 * (lo + hi))
                if not lo < trim < hi:
                    raise ValueError(f"SERVO{n}: need MIN < TRIM < MAX, got {lo}, {trim}, {hi}")
                return n, lo, trim, hi, bool(params.get(f"SERVO{n}_REVERSED", 0))
        raise ValueError(f"no SERVOn_FUNCTION {function} ({what}) in the parameters")

    def rudder_rad(self, pwm, rudder_min, rudder_max):
        """Rudder angle for a PWM vector, rad (None when the channel is not driven)."""
        n, lo, trim, hi, rev = self.rudder
        value = pwm[n - 1] if n <= len(pwm) else 0
        if value <= 0:
            return None
        x = (value - trim) / (hi - trim) if value >= trim else (value - trim) / (trim - lo)
        x = max(-1.0, min(1.0, -x if rev else x))
        return x * (rudder_max if x >= 0 else -rudder_min)

    def sheet_rad(self, pwm, sheet_min, sheet_max):
        """Sheet (maximum boom angle) for a PWM vector, rad (None when not driven)."""
        n, lo, _, hi, rev = self.sail
        value = pwm[n - 1] if n <= len(pwm) else 0
        if value <= 0:
            return None
        x = max(0.0, min(1.0, (value - lo) / (hi - lo)))
        if rev:
            x = 1.0 - x
        return sheet_min + x * (sheet_max - sheet_min)


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def state_values(t, north, east, roll, yaw, vel_north, vel_east, roll_rate, yaw_rate,
                 accel_north, accel_east, wind_dir, wind_speed) -> tuple:
    """The numbers of one frame's JSON state, in the order of the line (:func:`state_record`
    names them): timestamp, gyro (3), accel_body (3), position (3), velocity (3), attitude (3),
    windvane direction and speed.

    ``roll_rate`` and ``yaw_rate`` are the Euler angle rates (d roll / dt, d yaw / dt), rad/s;
    with pitch 0 the body rates are p = d roll/dt, q = d yaw/dt sin(roll), r = d yaw/dt cos(roll).
    """
    sr, cr = math.sin(roll), math.cos(roll)
    sy, cy = math.sin(yaw), math.cos(yaw)
    # Specific force f = a - g in NED, g = (0, 0, G); to body axes: yaw first, then roll.
    fx = cy * accel_north + sy * accel_east
    fy1 = -sy * accel_north + cy * accel_east
    fz1 = -GRAVITY
    return (t, roll_rate, yaw_rate * sr, yaw_rate * cr, fx, cr * fy1 + sr * fz1,
            -sr * fy1 + cr * fz1, north, east, 0.0, vel_north, vel_east, 0.0, roll, 0.0, yaw,
            wind_dir, wind_speed)


def state_record(*args) -> dict:
    """The JSON state of one frame in ArduPilot's conventions (see the module docstring), from
    the arguments of :func:`state_values`."""
    v = state_values(*args)
    return {
        "timestamp": v[0],
        "imu": {"gyro": list(v[1:4]), "accel_body": list(v[4:7])},
        "position": list(v[7:10]),
        "velocity": list(v[10:13]),
        "attitude": list(v[13:16]),
        "windvane": {"direction": v[16], "speed": v[17]},
    }


#: The state line's format. The timestamp is written exactly (``%r``: the frame times must
#: difference to exactly 1 / SIM_RATE_HZ); every other value with 10 significant digits
#: (``%.10g``, 1e-10 relative: far below any sensor's noise and ArduPilot's float32 IMU), which
#: formats in a third of the time of the shortest exact form.
_LINE = ('\n{"timestamp":%r,"imu":{"gyro":[%.10g,%.10g,%.10g],"accel_body":[%.10g,%.10g,%.10g]},'
         '"position":[%.10g,%.10g,%.10g],"velocity":[%.10g,%.10g,%.10g],'
         '"attitude":[%.10g,%.10g,%.10g],"windvane":{"direction":%.10g,"speed":%.10g}}\n')


def encode_line(record: dict) -> bytes:
    """A state record as ArduPilot reads it: compact JSON (no spaces; ArduPilot's parser does
    not accept a space after a colon), preceded and followed by a newline. Formatted directly
    (the layout of ``json.dumps(record, separators=(",", ":"))``; the timestamp exact, every
    other number to 10 significant digits, see ``_LINE``), in a tenth of ``json.dumps``' time.

    Raises
    ------
    ValueError
        For a non-finite number (JSON has none; ArduPilot would read garbage).
    """
    imu, wv = record["imu"], record["windvane"]
    values = (record["timestamp"], *imu["gyro"], *imu["accel_body"], *record["position"],
              *record["velocity"], *record["attitude"], wv["direction"], wv["speed"])
    return encode_values(tuple(float(v) for v in values))


def encode_values(values: tuple) -> bytes:
    """:func:`encode_line` from the floats of :func:`state_values` (the backend's own path: no
    dictionary per frame).

    Raises
    ------
    ValueError
        For a non-finite number.
    """
    total = sum(values)        # finite iff every value is (inf - inf and nan give nan)
    if total - total != 0.0:
        raise ValueError(f"non-finite value in the state line: {values}")
    return (_LINE % values).encode("ascii")


class JsonBackend:
    """The physics side of ArduPilot's JSON SITL interface.

    Parameters
    ----------
    make_simulation : callable
        Returns a new ``sitl.simulation.Simulation`` in its initial state (called at start and
        at every ArduPilot restart, so a restart starts the same run again).
    servo_map : ServoMap
    port : int
        UDP port to listen on (127.0.0.1); 0 picks a free one (see :attr:`port`).
    control_rate_hz : float
        Truth log rate, Hz (one row per control period, as the normal SITL writes it).
    max_time_s : float or None
        Stop after this much simulation time, s.
    truth_path, stats_path : str or None
        The truth CSV (``sitl.truth_log.TRUTH_COLUMNS``) and the run statistics JSON written at exit.
    """

    def __init__(self, make_simulation, servo_map, port=JSON_PORT, control_rate_hz=10.0,
                 max_time_s=None, truth_path=None, stats_path=None, log=sys.stderr,
                 host="127.0.0.1", frame_rate_hz=FRAME_RATE_HZ, hold=False):
        self.frame_rate_hz = float(frame_rate_hz)
        self.hold = bool(hold)
        self.release_requested = False
        self.make_simulation = make_simulation
        self.servo_map = servo_map
        self.max_time_s = max_time_s
        self.truth_path = truth_path
        self.stats_path = stats_path
        self.log = log
        self.control_rate_hz = float(control_rate_hz)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, int(port)))
        self.port = self.sock.getsockname()[1]
        self.stop_requested = False
        self.frames = 0             # state lines sent for new frames
        self.resends = 0            # resent servo packets answered without stepping
        self.restarts = 0           # ArduPilot restarts (frame counter went backwards)
        self.lost_frames = 0        # frame counter jumps (lost servo packets)
        self.bad_packets = 0
        self.channels = None
        self.frame_rate = None
        self._truth_fh = None
        self._wall_start = None
        self._reset()

    def say(self, text):
        print(f"sitl: {text}", file=self.log, flush=True)

    # --- simulation -----------------------------------------------------------------------
    def _reset(self):
        self.sim = self.make_simulation()
        sim = self.sim
        self.steps_per_control = max(1, int(round(1.0 / (self.control_rate_hz * sim.dt))))
        self.last_count = None
        self.last_line = None
        self.frame_dt = 1.0 / self.frame_rate_hz
        self.frame_index = 0        # frames since simulation time 0 (frame time = index * dt)
        self.wind = None            # latest anemometer (direction, speed)
        self._prev = self._next = list(sim.state)
        self._last = None           # (t, north, east, roll, yaw, v_north, v_east) last sent
        self._t0 = sim.time_s
        self.held = self.hold       # moored at the initial pose until released (--hold)
        self.release_requested = False
        self.t_offset = 0.0         # JSON timestamp of simulation time 0 (the release), s
        self._open_truth()

    def _open_truth(self):
        if self._truth_fh is not None:
            self._truth_fh.close()
            self._truth_fh = None
        from sitl.truth_log import open_truth_log
        self._truth_fh, self._truth = open_truth_log(self.truth_path)

    def _apply_servos(self, pwm):
        sim = self.sim
        rudder = self.servo_map.rudder_rad(pwm, sim.rudder.min_angle, sim.rudder.max_angle)
        sheet = self.servo_map.sheet_rad(pwm, sim.sail.min_angle, sim.sail.max_angle)
        sim.command(sim.rudder.command if rudder is None else rudder,
                    sim.sail.command if sheet is None else sheet)

    def _physics_step(self):
        """Sample at t (sensors, truth row), advance one RK4 step to t + dt."""
        sim = self.sim
        for m in sim.sample():
            if isinstance(m, AnemometerMeasurement):
                self.wind = (m.apparent_angle_rad, m.apparent_speed_mps)
        if sim.steps % self.steps_per_control == 0:
            self._write_truth()
        self._prev = sim.state          # advance() replaces the state list, never changes it
        self._t0 = sim.time_s
        sim.advance()
        self._next = sim.state

    def _write_truth(self):
        if self._truth_fh is not None:
            from sitl.truth_log import truth_row
            self._truth.writerow(truth_row(self.sim, self.last_count or 0))

    def _held_values(self):
        """Moored at the initial pose: no motion, the timestamp still advancing."""
        s, out = self.sim.state, self.sim.apparent_wind
        return state_values(self.t_offset, s[0], s[1], s[2], s[3], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                            _wrap(-out.apparent_wind_angle), out.apparent_wind_speed)

    def _frame_values(self, frac):
        """The state at ``t0 + frac dt`` inside the current step (frac 1: its end).

        Rates are differences from the previous frame sent (the mean over the frame), so that
        integrating the gyro and the velocity over a frame gives exactly the change of attitude
        and position sent; on the first frame (and after the release) they are the plant's own.
        """
        sim, a, b = self.sim, self._prev, self._next
        t = self._t0 + frac * sim.dt
        north = a[0] + frac * (b[0] - a[0])
        east = a[1] + frac * (b[1] - a[1])
        roll = a[2] + frac * (b[2] - a[2])
        yaw = _wrap(a[3] + frac * _wrap(b[3] - a[3]))
        last = self._last
        if last is None or t - last[0] <= 1e-12:
            x, y, phi, psi, u, v, p, r = sim.state
            env = sim.env
            vn = u * math.cos(psi) - v * math.sin(psi) * math.cos(phi) + env.current_north
            ve = u * math.sin(psi) + v * math.cos(psi) * math.cos(phi) + env.current_east
            d_roll, d_yaw, an, ae = p, r * math.cos(phi), 0.0, 0.0
        else:
            h = t - last[0]
            vn, ve = (north - last[1]) / h, (east - last[2]) / h
            d_roll, d_yaw = (roll - last[3]) / h, _wrap(yaw - last[4]) / h
            an, ae = (vn - last[5]) / h, (ve - last[6]) / h
        self._last = (t, north, east, roll, yaw, vn, ve)
        if self.wind is None:
            out = sim.apparent_wind
            wind = (_wrap(-out.apparent_wind_angle), out.apparent_wind_speed)
        else:
            wind = self.wind
        return state_values(self.t_offset + t, north, east, roll, yaw, vn, ve, d_roll, d_yaw,
                            an, ae, wind[0], wind[1])

    # --- protocol -------------------------------------------------------------------------
    def handle(self, data: bytes):
        """Answer one datagram from ArduPilot; returns the bytes to send back (None: nothing)."""
        try:
            pkt = parse_servo_packet(data)
        except ValueError as exc:
            self.bad_packets += 1
            if self.bad_packets <= 5:
                self.say(f"ignored datagram: {exc}")
            return None
        if self.channels is None:
            self.channels = len(pkt.pwm)
        if self.last_count is not None and pkt.frame_count == self.last_count:
            self.resends += 1
            return self.last_line
        if self.last_count is not None and pkt.frame_count < self.last_count:
            self.restarts += 1
            self.say(f"ArduPilot restarted (frame {pkt.frame_count} after {self.last_count}): "
                     "the simulation starts again")
            self._reset()
        self.frame_rate = pkt.frame_rate
        if self.last_count is None:
            # First frame of a run: the initial state at t = 0, nothing stepped yet.
            self._apply_servos(pkt.pwm)
            line = encode_values(self._held_values() if self.held else self._frame_values(0.0))
        elif self.held:
            # Moored: ArduPilot's clock runs (its EKF converges, it arms and enters AUTO) while
            # the plant waits at t = 0 for the release (SIGUSR1), so every controller's run
            # starts at t = 0 from the same state.
            if self.release_requested:
                self.held = False
                self.t_offset += self.frame_dt
                self.say(f"released at ArduPilot time {self.t_offset:.2f} s: simulation t = 0")
                self._apply_servos(pkt.pwm)
                line = encode_values(self._frame_values(0.0))
            else:
                self.t_offset += self.frame_dt
                line = encode_values(self._held_values())
        else:
            if pkt.frame_count > self.last_count + 1:
                self.lost_frames += pkt.frame_count - self.last_count - 1
            self.frame_index += 1
            frame_time = self.frame_index * self.frame_dt
            while frame_time > self.sim.time_s + 1e-9:
                self._apply_servos(pkt.pwm)
                self._physics_step()
            line = encode_values(self._frame_values((frame_time - self._t0) / self.sim.dt))
            self.frames += 1
        self.last_count = pkt.frame_count
        self.last_line = line
        return line

    def _finished(self):
        return self.stop_requested or (self.max_time_s is not None
                                       and self.sim.time_s >= self.max_time_s - 1e-9)

    def run(self) -> int:
        self.say(f"ArduPilot JSON backend on udp 127.0.0.1:{self.port}: waiting for ArduPilot "
                 f"(--model JSON:127.0.0.1)")
        sock = self.sock
        # One blocking receive per frame, one system call: the wait is bounded by the kernel
        # (SO_RCVTIMEO), not by Python's socket timeout, which polls before every receive.
        sock.settimeout(None)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                        struct.pack("ll", 0, int(RECEIVE_TIMEOUT_S * 1e6)))
        try:
            while not self._finished():
                try:
                    data, addr = sock.recvfrom(512)
                except (BlockingIOError, InterruptedError):   # nothing for RECEIVE_TIMEOUT_S
                    continue
                if self._wall_start is None:
                    self._wall_start = time.monotonic()
                    self.say(f"ArduPilot connected from {addr[0]}:{addr[1]}")
                reply = self.handle(data)
                if reply is not None:
                    sock.sendto(reply, addr)
            self.say(f"done at t = {self.sim.time_s:.1f} s: {self.frames} frames, "
                     f"{self.resends} resends, {self.restarts} restarts")
            return 0
        finally:
            self.close()

    def stats(self) -> dict:
        out = {"mode": "ardupilot-json", "frames": self.frames, "resends": self.resends,
               "restarts": self.restarts, "lost_frames": self.lost_frames,
               "bad_packets": self.bad_packets, "channels": self.channels,
               "ardupilot_frame_rate_hz": self.frame_rate, "frame_rate_hz": self.frame_rate_hz,
               "sim_time_s": self.sim.time_s, "port": self.port,
               "release_timestamp_s": None if self.held else self.t_offset}
        if self._wall_start is not None:
            wall = time.monotonic() - self._wall_start
            out["wall_time_s"] = wall
            out["real_time_factor"] = self.sim.time_s / wall if wall > 0 else None
        out["cpu_s"] = time.process_time()
        return out

    def close(self):
        if self.stats_path:
            with open(self.stats_path, "w", encoding="utf-8") as fh:
                json.dump(self.stats(), fh, indent=2)
            self.stats_path = None
        if self._truth_fh is not None:
            self._truth_fh.close()
            self._truth_fh = None
        self.sock.close()


def main(args, make_simulation, rate, max_time) -> int:
    """``python -m sitl --ardupilot-json`` (called by ``sitl.process.main`` with its parsed
    arguments and the simulation they describe)."""
    try:
        params = read_parm(args.ardupilot_parm or DEFAULT_PARM)
        servo_map = ServoMap(params)
        port = args.json_port if args.json_port is not None else JSON_PORT + 10 * args.instance
        backend = JsonBackend(make_simulation, servo_map, port, rate, max_time, args.truth,
                              args.stats, hold=args.hold,
                              frame_rate_hz=params.get("SIM_RATE_HZ", FRAME_RATE_HZ))
    except (ValueError, OSError) as exc:
        print(f"sitl: error: {exc}", file=sys.stderr)
        return 2

    def _stop(signum, frame):
        backend.stop_requested = True

    def _release(signum, frame):
        backend.release_requested = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGUSR1, _release)
    return backend.run()


def add_arguments(parser) -> None:
    """The SITL command line's options for this backend (``python -m sitl --help``)."""
    j = parser.add_argument_group("ArduPilot JSON physics backend (docs/ardupilot.md)")
    j.add_argument("--ardupilot-json", action="store_true",
                   help="serve ArduPilot's JSON SITL protocol instead of the vehicle link: "
                        "ardurover --model JSON:127.0.0.1 flies this yacht (UDP 9002 + 10 N)")
    j.add_argument("--ardupilot-parm", default=None, metavar="FILE",
                   help="ArduPilot parameter file giving the servo channels and PWM ranges "
                        "(default missions/ardupilot/xj12.parm)")
    j.add_argument("--json-port", type=int, default=None,
                   help="UDP port of the JSON backend (default 9002 + 10 N)")
    j.add_argument("--hold", action="store_true",
                   help="keep the yacht moored at its initial state (ArduPilot's clock running) "
                        "until SIGUSR1: the run's t = 0 is the release")
