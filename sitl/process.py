"""The SITL process: one simulated boat behind a MAVLink vehicle link.

It stands where a real boat's sensor-and-servo board would: it sends the measurements (GPS,
attitude, apparent wind) and the actuator feedback as the vehicle-link contract defines them
(``docs/vehicle-link.md``) and drives its servos from the autopilot's actuator commands.

Modes (``docs/vehicle-link.md`` section 6):

- real time (default): the physics runs against the wall clock;
- ``--speedup N``: N times faster than the wall clock; a frame-end marker is sent once per
  control period so that the autopilot can follow the simulation time;
- ``--lockstep``: one frame per control period; the SITL sends the frame's measurements and its
  end marker and advances only when the command answering that frame has arrived (or after the
  frame timeout, holding the last command and counting a missed frame).

Fault injection (docs/faults.md): ``--outage SENSOR:START_S:DURATION_S`` (repeatable) silences
a sensor over a window of simulation time, so that an outage happens at the same simulated
moment in lockstep, under ``--speedup`` or in real time; the heartbeat reports
``MAV_STATE_CRITICAL`` meanwhile.

This is the only module of ``sitl/`` that imports ``mavlink_bridge``.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import select
import signal
import sys
import time

from mavlink_bridge import links as mlinks
from mavlink_bridge import nmea_encode
from mavlink_bridge import vehicle_link as vl
from mavlink_bridge.nmea_link import NmeaOutput
from sitl.sensors import SENSOR_NAMES, AhrsMeasurement, AnemometerMeasurement, GpsMeasurement
from sitl.latency_stats import LatencyStats  # noqa: F401 (re-exported)
from navlib.cli import attach_negative_lists
from sitl.simulation import Simulation
from sitl.truth_log import TRUTH_COLUMNS, open_truth_log, truth_row  # noqa: F401 (re-exported)
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL)

#: MAVLink HEARTBEAT identity of the board (docs/vehicle-link.md section 2).
AUTOPILOT_COMPONENT = 1

#: ``udpin``: stop sending to an address not heard from for this long, s (pymavlink keeps the
#: last one). A restarted autopilot comes back from a new port; without this the SITL would go
#: on sending every datagram to the dead one as well (and to any stray sender) for ever.
FORGET_PEER_S = 10.0

#: The SITL's safe command before the first command arrives and after commands go stale:
#: rudder centred, sheet fully eased (the sail luffs), as the contract's COMMAND_STALE_S row says.
SAFE_RUDDER_RAD = 0.0
SAFE_SHEET_RAD = math.radians(90.0)

def measurement_to_record(m):
    """The vehicle-link record of one simulated measurement (the one conversion, used by this
    process and by the in-process runner, so both paths quantise alike)."""
    if isinstance(m, GpsMeasurement):
        return vl.GpsRecord(m.time_s, m.lat_deg, m.lon_deg, m.sog_mps, m.cog_rad, m.vel_north_mps,
                            m.vel_east_mps, m.fix_type, m.satellites, m.eph_m)
    if isinstance(m, AhrsMeasurement):
        return vl.AttitudeRecord(m.time_s, m.roll_rad, m.heading_rad, m.roll_rate_rps,
                                 m.yaw_rate_rps)
    if isinstance(m, AnemometerMeasurement):
        return vl.ApparentWindRecord(m.time_s, m.apparent_speed_mps, m.apparent_angle_rad)
    raise TypeError(f"not a measurement: {m!r}")


def feedback_record(sim: Simulation) -> vl.ActuatorFeedbackRecord:
    """Actual servo angles after the lag, and the boom angle, at the simulation's current time."""
    return vl.ActuatorFeedbackRecord(sim.time_s, sim.rudder.angle, sim.sail.angle,
                                     sim.apparent_wind.sail_angle)


class OutageSchedule:
    """Sensor outages at simulation times: the fault injection of ``--outage`` (docs/faults.md).

    A sensor is off while the simulation time t lies in ``[start_s, start_s + duration_s)`` of
    one of its windows, and on otherwise. :meth:`apply` is called before every sensor sample,
    so in lockstep and under ``--speedup`` an outage begins and ends at exactly the same
    simulation time whatever the wall clock does. Switching uses
    ``SensorSuite.set_enabled(name, on)``: the sensor keeps sampling internally (noise and
    drift carry on), it just emits nothing.

    Parameters
    ----------
    outages : iterable of (str, float, float)
        ``(sensor, start_s, duration_s)``: sensor one of ``sitl.sensors.SENSOR_NAMES``, start
        time >= 0 s and duration > 0 s of simulation time.

    Raises
    ------
    ValueError
        For an unknown sensor, a negative or non-finite start, a non-positive or non-finite
        duration.
    """

    def __init__(self, outages=()):
        self.windows = []
        for sensor, start_s, duration_s in outages:
            if sensor not in SENSOR_NAMES:
                raise ValueError(f"outage: unknown sensor {sensor!r}; sensors: "
                                 + ", ".join(SENSOR_NAMES))
            start_s, duration_s = float(start_s), float(duration_s)
            if not (math.isfinite(start_s) and start_s >= 0.0):
                raise ValueError(f"outage of {sensor}: start {start_s!r} s must be >= 0")
            if not (math.isfinite(duration_s) and duration_s > 0.0):
                raise ValueError(f"outage of {sensor}: duration {duration_s!r} s must be > 0")
            self.windows.append((sensor, start_s, start_s + duration_s))
        self.off = {name: False for name in SENSOR_NAMES}
        self.switches = 0          # on/off transitions applied so far

    @staticmethod
    def parse(text):
        """``"SENSOR:START_S:DURATION_S"`` (the ``--outage`` argument) -> a tuple."""
        parts = str(text).split(":")
        if len(parts) != 3:
            raise ValueError(f"outage {text!r}: expected SENSOR:START_S:DURATION_S")
        try:
            return parts[0], float(parts[1]), float(parts[2])
        except ValueError:
            raise ValueError(f"outage {text!r}: start and duration must be numbers (s)") from None

    def any_off(self):
        """True while at least one sensor is in an outage."""
        return any(self.off.values())

    def apply(self, time_s, sensors, say=None):
        """Switch the sensors of ``sensors`` (a ``SensorSuite``) to their state at ``time_s``.

        Returns
        -------
        list of str
            What changed, e.g. ``["gps off"]`` (empty most of the time).
        """
        if not self.windows:
            return []
        tol = 1e-9          # simulation times are sums of the physics step: absorb rounding
        changes = []
        for name in SENSOR_NAMES:
            off = any(sensor == name and start - tol <= time_s < end - tol
                      for sensor, start, end in self.windows)
            if off != self.off[name]:
                self.off[name] = off
                sensors.set_enabled(name, not off)
                self.switches += 1
                changes.append(f"{name} {'off' if off else 'on'}")
                if say is not None:
                    say(f"t = {time_s:.3f} s: {name} " + ("outage begins" if off else
                                                          "outage ends: back on"))
        return changes


class SitlProcess:
    """The simulator loop behind a vehicle link.

    Parameters
    ----------
    sim : Simulation
        The boat.
    link : mavlink_bridge.links.Link
        The SITL's end of the vehicle link.
    control_rate_hz : float
        Frame rate (lockstep) or frame-marker rate (free running), Hz.
    mode : str
        ``"realtime"``, ``"speedup"`` or ``"lockstep"``.
    speedup : float
        Simulation seconds per wall second in ``"speedup"`` mode.
    max_time_s : float or None
        Stop after this much simulation time, s.
    truth_path : str or None
        Write the true state once per control period to this CSV file.
    frame_timeout_s : float
        Lockstep: wall time to wait for a frame's command, s.
    exit_on_loss_s : float or None
        Exit (status 3) when the autopilot has been lost this long, s; None: wait for it.
    outages : OutageSchedule or None
        Sensor outages at simulation times (``--outage``); while one is on, the heartbeat
        reports ``MAV_STATE_CRITICAL``, as the contract asks of a board with a failed sensor.
    nmea : mavlink_bridge.nmea_link.NmeaOutput or None
        Also send every measurement as NMEA 0183 sentences here (``--nmea-out``), before the
        frame's end marker, so an NMEA receiver has the frame's samples when the frame ends.
    """

    def __init__(self, sim, link, control_rate_hz=10.0, mode="realtime", speedup=1.0,
                 max_time_s=None, truth_path=None, frame_timeout_s=vl.LOCKSTEP_FRAME_TIMEOUT_S,
                 exit_on_loss_s=None, log=sys.stderr, stats_path=None, outages=None,
                 nmea=None):
        self.sim = sim
        self.link = link
        self.mode = mode
        self.speedup = float(speedup)
        self.period = 1.0 / float(control_rate_hz)
        steps = self.period / sim.dt
        if abs(steps - round(steps)) > 1e-6:
            raise ValueError("the control period must be a whole number of physics steps")
        self.steps_per_frame = int(round(steps))
        self.max_time_s = max_time_s
        self.frame_timeout_s = frame_timeout_s
        self.exit_on_loss_s = exit_on_loss_s
        self.log = log
        self.stats_path = stats_path
        self.outages = outages if outages is not None else OutageSchedule()
        self.nmea = nmea
        # NMEA's UTC: the wall clock at start plus the simulation time (chart plotters show it).
        self.nmea_utc_start = datetime.datetime.now(datetime.timezone.utc)
        self.frame = 0
        self.stop_requested = False
        self.missed_frames = 0
        self.late_commands = 0
        self.latencies = LatencyStats()   # lockstep: frame end sent -> its command received
        self._wall_start = None
        self.commands_received = 0
        self.last_command_wall = None
        self.command_failsafe = False
        self.heartbeat = mlinks.HeartbeatSender(link, MAV_TYPE_ONBOARD_CONTROLLER,
                                                MAV_AUTOPILOT_INVALID,
                                                system_status=MAV_STATE_ACTIVE)
        self.sim.command(SAFE_RUDDER_RAD, SAFE_SHEET_RAD)
        self._truth_fh, self._truth = open_truth_log(truth_path)

    # --- helpers ------------------------------------------------------------------------------
    def say(self, text):
        print(f"sitl: {text}", file=self.log, flush=True)

    def _autopilot_alive(self):
        return self.link.peer_alive(self.link.source_system, AUTOPILOT_COMPONENT)

    def _wait_readable(self, timeout_s):
        fd = self.link.fileno()
        if fd is None or timeout_s <= 0:
            return
        try:
            select.select([fd], [], [], timeout_s)
        except (OSError, ValueError):
            time.sleep(min(timeout_s, 0.01))

    def _receive(self, timeout_s=0.0, want_frame=None):
        """Drain the link; apply commands. Returns True if the command for ``want_frame`` came."""
        got = False
        self._wait_readable(timeout_s)
        for item in self.link.recv():
            if isinstance(item, vl.ActuatorCommandRecord):
                if want_frame is not None and item.frame != want_frame:
                    self.late_commands += 1
                    continue
                self.commands_received += 1
                self.sim.command(item.rudder_rad, item.sheet_rad)
                self.last_command_wall = time.monotonic()
                if self.command_failsafe:
                    self.command_failsafe = False
                    self.say("commands are back")
                if want_frame is not None:
                    got = True
        self.heartbeat.update()
        return got

    def _send_measurements(self, measurements):
        for m in measurements:
            rec = measurement_to_record(m)
            self.link.send(rec)
            if self.nmea is not None:
                # The same sample as NMEA 0183 instruments say it, one datagram per sample.
                self.nmea.send(nmea_encode.sentences(rec, self.nmea_utc_start))

    def _sample(self):
        """The measurements due now, after switching the sensors to their outage state."""
        if self.outages.apply(self.sim.time_s, self.sim.sensors, self.say):
            self.heartbeat.set_state(system_status=MAV_STATE_CRITICAL if self.outages.any_off()
                                     else MAV_STATE_ACTIVE)
        return self.sim.sample()

    def _write_truth(self):
        if self._truth_fh is None:
            return
        self._truth.writerow(truth_row(self.sim, self.frame))

    def _frame_boundary(self):
        """At t = k T: sample, send the measurements and the feedback, and (lockstep and
        speed-up only) the frame's end marker. In real time no marker is sent, so the autopilot
        runs on its own clock as it would with a real boat."""
        self._send_measurements(self._sample())
        self.link.send(feedback_record(self.sim))
        if self.mode != "realtime":
            self.link.send(vl.FrameEndRecord(self.frame, self.sim.time_s))
        self._write_truth()

    def _finished(self):
        return self.stop_requested or (self.max_time_s is not None
                                       and self.sim.time_s >= self.max_time_s - 1e-9)

    def wait_for_autopilot(self):
        """Before the first frame: wait for the autopilot's heartbeat (a udpin end has nowhere
        to send before it)."""
        self.say(f"waiting for the autopilot on {self.link.url} (system {self.link.source_system})")
        while not self.stop_requested:
            self._receive(0.2)
            if self._autopilot_alive():
                self.say("autopilot connected")
                return True
        return False

    def _check_loss(self, lost_since):
        """Returns the new lost_since and whether to exit."""
        alive = self._autopilot_alive()
        now = time.monotonic()
        if alive:
            if lost_since is not None:
                self.say("autopilot is back")
            return None, False
        if lost_since is None:
            self.say(f"autopilot lost (no heartbeat for {vl.HEARTBEAT_LOSS_S:.0f} s); "
                     + ("pausing in lockstep until it returns" if self.mode == "lockstep"
                        else "commands fail safe when stale"))
            lost_since = now
        if self.exit_on_loss_s is not None and now - lost_since >= self.exit_on_loss_s:
            self.say("giving up on the autopilot")
            return lost_since, True
        return lost_since, False

    # --- loops --------------------------------------------------------------------------------
    def run(self) -> int:
        """Run until the time limit, a signal, or (optionally) the autopilot's loss. Exit code."""
        try:
            if not self.wait_for_autopilot():
                return 0
            self._wall_start = time.monotonic()
            return self._run_lockstep() if self.mode == "lockstep" else self._run_free()
        finally:
            self.close()

    def _run_lockstep(self):
        lost_since = None
        while not self._finished():
            self._frame_boundary()
            sent = time.monotonic()
            deadline = sent + self.frame_timeout_s
            answered = False
            while not answered and not self.stop_requested:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    lost_since, give_up = self._check_loss(lost_since)
                    if give_up:
                        return 3
                    if lost_since is not None:
                        # Paused: keep the heartbeat, re-announce the frame when it returns.
                        self._receive(0.2)
                        if self._autopilot_alive():
                            lost_since, _ = self._check_loss(lost_since)
                            self.link.send(vl.FrameEndRecord(self.frame, self.sim.time_s))
                            deadline = time.monotonic() + self.frame_timeout_s
                        continue
                    self.missed_frames += 1
                    break
                answered = self._receive(min(remaining, 0.05), want_frame=self.frame)
                if answered:
                    self.latencies.add(time.monotonic() - sent)
            for k in range(self.steps_per_frame):
                if k:
                    self._send_measurements(self._sample())
                self.sim.advance()
            self.frame += 1
        self.say(f"done at t = {self.sim.time_s:.1f} s: {self.frame} frames, "
                 f"{self.missed_frames} missed, {self.late_commands} late commands")
        return 0

    def _run_free(self):
        speed = self.speedup if self.mode == "speedup" else 1.0
        wall0 = self._wall_start = time.monotonic()
        sim0 = self.sim.time_s
        lost_since = None
        next_loss_check = wall0 + 1.0
        while not self._finished():
            self._frame_boundary()
            for k in range(self.steps_per_frame):
                if k:
                    self._send_measurements(self._sample())
                self.sim.advance()
                # Pace: simulation time may not run ahead of the (scaled) wall clock.
                target_wall = wall0 + (self.sim.time_s - sim0) / speed
                while True:
                    now = time.monotonic()
                    if now >= target_wall:
                        break
                    self._receive(min(target_wall - now, 0.02))
                self._receive(0.0)
            now = time.monotonic()
            if (self.last_command_wall is None or now - self.last_command_wall
                    > vl.COMMAND_STALE_S) and not self.command_failsafe \
                    and self.last_command_wall is not None:
                self.command_failsafe = True
                self.sim.command(SAFE_RUDDER_RAD, SAFE_SHEET_RAD)
                self.say("commands stale: rudder centred, sheet eased")
            if now >= next_loss_check:
                next_loss_check = now + 1.0
                lost_since, give_up = self._check_loss(lost_since)
                if give_up:
                    return 3
            self.frame += 1
        self.say(f"done at t = {self.sim.time_s:.1f} s ({self.frame} frames)")
        return 0

    def stats(self) -> dict:
        """Run statistics: frames, missed frames, real-time factor and lockstep latency (ms)."""
        out = {"mode": self.mode, "frames": self.frame, "missed_frames": self.missed_frames,
               "late_commands": self.late_commands, "sim_time_s": self.sim.time_s,
               "commands_received": self.commands_received,
               "outage_switches": self.outages.switches,
               # What the vehicle link received and dropped (garbage, bad CRC, invalid content).
               "link": self.link.counters.as_dict(),
               "link_rejected": dict(self.link.codec.rejected)}
        if self.nmea is not None:
            out["nmea"] = {"url": self.nmea.url, "sentences_sent": self.nmea.sent,
                           "send_failures": self.nmea.failed}
        if self._wall_start is not None:
            wall = time.monotonic() - self._wall_start
            out["wall_time_s"] = wall
            out["real_time_factor"] = self.sim.time_s / wall if wall > 0 else None
        out.update(self.latencies.summary())
        return out

    def close(self):
        if self.stats_path:
            with open(self.stats_path, "w", encoding="utf-8") as fh:
                json.dump(self.stats(), fh, indent=2)
            self.stats_path = None
        if self._truth_fh:
            self._truth_fh.close()
            self._truth_fh = None
        self.link.close()
        if self.nmea is not None:
            self.nmea.close()


def _pair(text, what):
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: expected two numbers 'A,B', got {text!r}")
    return a, b


def build_parser():
    ap = argparse.ArgumentParser(
        prog="python -m sitl",
        description="Simulated 12 m sailing yacht behind a MAVLink vehicle link (the boat's "
                    "sensor-and-servo board, simulated). Real time by default.",
        epilog="examples:\n"
               "  python -m sitl --lockstep                       # pair with: python -m autopilot\n"
               "  python -m sitl -I 2 --wind-speed 6 --wind-from 270 --sea-state 3\n"
               "  python -m sitl --scenario missions/paper_rectangle.yaml --speedup 10\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-I", "--instance", type=int, default=0,
                    help="instance N: vehicle-link port 9005 + 10 N, system id 1 + N (default 0)")
    ap.add_argument("--vehicle", default=None,
                    help="this end of the vehicle link (default udpin:127.0.0.1:9005+10N; "
                         "serial: /dev/ttyX,BAUD)")
    ap.add_argument("--sysid", type=int, default=None, help="MAVLink system id (default 1 + N)")
    ap.add_argument("--scenario", default=None,
                    help="take home, initial state, environment, sensors and steps from this "
                         "scenario YAML (the flags below override it)")
    ap.add_argument("--boat", default=None, help="boat YAML (default sitl/boats/xj12.yaml)")
    ap.add_argument("--home", type=lambda s: _pair(s, "--home"), default=None,
                    metavar="LAT,LON", help="home position, deg (default 38.87,121.53)")
    ap.add_argument("--initial", default=None, metavar="N,E,HDG,U",
                    help="initial north, east (m), heading (deg), surge (m/s)")
    ap.add_argument("--wind-speed", type=float, default=None, help="mean true wind, m/s (8.5)")
    ap.add_argument("--wind-from", type=float, default=None,
                    help="direction the wind comes FROM, deg (180)")
    ap.add_argument("--sea-state", type=int, default=None, help="sea state 0-9 (5); 0: no waves")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--gusts", dest="gusts", action="store_true", default=None,
                   help="NORSOK gusts on (default)")
    g.add_argument("--no-gusts", dest="gusts", action="store_false", help="steady wind")
    ap.add_argument("--seed", type=int, default=None, help="master seed (1)")
    ap.add_argument("--gps-rate", type=float, default=None, help="GPS rate, Hz (5)")
    ap.add_argument("--ahrs-rate", type=float, default=None, help="compass/AHRS rate, Hz (20)")
    ap.add_argument("--wind-rate", type=float, default=None, help="anemometer rate, Hz (10)")
    ap.add_argument("--physics-dt", type=float, default=None, help="RK4 step, s (0.05)")
    ap.add_argument("--rate", type=float, default=None,
                    help="control (frame) rate, Hz: must match the autopilot's (10)")
    m = ap.add_mutually_exclusive_group()
    m.add_argument("--lockstep", action="store_true", help="advance only on the autopilot's command")
    m.add_argument("--speedup", type=float, default=None, help="run N times faster than real time")
    ap.add_argument("--max-time", type=float, default=None, help="stop after this simulation time, s")
    ap.add_argument("--truth", default=None, help="write the true state per control period (CSV)")
    ap.add_argument("--stats", default=None,
                    help="write run statistics (frames, real-time factor, latency) as JSON at exit")
    ap.add_argument("--frame-timeout", type=float, default=vl.LOCKSTEP_FRAME_TIMEOUT_S,
                    help="lockstep: wall time to wait for a frame's command, s (1.0)")
    ap.add_argument("--exit-on-loss", type=float, default=None, metavar="S",
                    help="exit when the autopilot has been lost for S seconds (default: wait)")
    ap.add_argument("--outage", action="append", default=[], metavar="SENSOR:START_S:DURATION_S",
                    help="fault injection: silence SENSOR (gps, ahrs, anemometer) from simulation "
                         "time START_S for DURATION_S seconds (repeatable)")
    ap.add_argument("--nmea-out", default=None, metavar="URL",
                    help="also send the sensors as NMEA 0183 (RMC, GGA, VTG, HDT, XDR, ROT, MWV, "
                         "VWR): udp:HOST:PORT, tcpin:HOST:PORT (serve a chart plotter on "
                         "10110), tcp:HOST:PORT or a serial port /dev/ttyX,BAUD")
    from sitl.ardupilot_json import add_arguments
    add_arguments(ap)
    return ap


def _simulation_from_args(args):
    home = (38.87, 121.53)
    initial = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    environment, sensors, actuators = {}, {}, {}
    dt, rate, seed, max_time = 0.05, 10.0, 1, None
    if args.scenario:
        from sitl.scenario import load_scenario
        sc = load_scenario(args.scenario)
        home = (sc.home_lat_deg, sc.home_lon_deg)
        initial = list(sc.initial_state)
        environment = {k: dict(v) if isinstance(v, dict) else v
                       for k, v in sc.environment.items()}
        sensors = dict(sc.sensors)
        actuators = sc.actuators
        dt, rate, seed = sc.physics_dt_s, sc.control_rate_hz, sc.seed
    if args.home:
        home = args.home
    if args.initial:
        try:
            n, e, hdg, u = (float(v) for v in args.initial.split(","))
        except ValueError:
            raise SystemExit("error: --initial expects N,E,HDG,U (m, m, deg, m/s)")
        initial = [n, e, 0.0, math.radians(hdg), u, 0.0, 0.0, 0.0]
    wind = environment.setdefault("wind", {})
    if args.wind_speed is not None:
        wind["speed_mps"] = args.wind_speed
    if args.wind_from is not None:
        wind["from_deg"] = args.wind_from
    if args.gusts is not None:
        wind["gusts"] = args.gusts
    if args.sea_state is not None:
        waves = environment.setdefault("waves", {})
        if args.sea_state == 0:
            waves["enabled"] = False
        else:
            waves.update(enabled=True, sea_state=args.sea_state)
    for key, value in (("gps", args.gps_rate), ("ahrs", args.ahrs_rate),
                       ("anemometer", args.wind_rate)):
        if value is not None:
            sensors.setdefault(key, {})["rate_hz"] = value
    dt = args.physics_dt or dt
    rate = args.rate or rate
    seed = seed if args.seed is None else args.seed
    max_time = args.max_time if args.max_time is not None else max_time
    sim = Simulation(initial, home[0], home[1], environment, sensors, actuators, seed=seed,
                     physics_dt=dt, boat=args.boat)
    return sim, rate, max_time


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(attach_negative_lists(argv, ("--initial", "--home")))
    if args.ardupilot_json:
        from sitl import ardupilot_json
        try:
            _, rate, max_time = _simulation_from_args(args)
        except (ValueError, OSError) as exc:
            print(f"sitl: error: {exc}", file=sys.stderr)
            return 2
        return ardupilot_json.main(args, lambda: _simulation_from_args(args)[0], rate, max_time)
    try:
        sim, rate, max_time = _simulation_from_args(args)
        sysid = args.sysid if args.sysid is not None else mlinks.default_system_id(args.instance)
        url = args.vehicle or mlinks.default_vehicle_urls(args.instance)[0]
        outages = OutageSchedule([OutageSchedule.parse(o) for o in args.outage])
        link = mlinks.Link(url, sysid, mlinks.BOARD_COMPONENT_ID, decode_records=True,
                           udp_client_timeout_s=FORGET_PEER_S)
        nmea = NmeaOutput(args.nmea_out) if args.nmea_out else None
    except (ValueError, OSError) as exc:
        print(f"sitl: error: {exc}", file=sys.stderr)
        return 2
    mode = "lockstep" if args.lockstep else ("speedup" if args.speedup else "realtime")
    proc = SitlProcess(sim, link, rate, mode, args.speedup or 1.0, max_time, args.truth,
                       args.frame_timeout, args.exit_on_loss, stats_path=args.stats,
                       outages=outages, nmea=nmea)

    def _stop(signum, frame):
        proc.stop_requested = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    return proc.run()


if __name__ == "__main__":
    sys.exit(main())
