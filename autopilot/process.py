"""The autopilot process: the core loop behind a vehicle link and ground-station links.

Clock (docs/vehicle-link.md section 6):

- Real time: the loop runs at a fixed rate on the monotonic clock with absolute deadlines (no
  drift); measurement time stamps, which are in the boat's time base, are mapped onto this clock
  with :class:`ClockMapper`.
- Simulation time: when the boat is a SITL that sends ``SAILBOAT_FRAME_END`` markers (lockstep or
  ``--speedup N``), the autopilot steps once per marker at the marker's time and answers with the
  frame number. It switches back to its own clock when the markers stop for ``SIM_CLOCK_LOSS_S``.
  A time stamp that jumps back by more than a second (a restarted SITL) restarts the navigation
  estimate.

Failsafes: stale sensors -> the core's safe state (rudder centred, sheet eased), reported by status
text and in ``SYS_STATUS``; the vehicle link's heartbeat lost -> reported; the ground station lost
-> reported, the mission continues (as ArduPilot does by default).

This module and ``autopilot/gcs.py`` are the only ones of ``autopilot/`` that use ``mavlink_bridge``.
"""
from __future__ import annotations

import argparse
import collections
import contextlib
import csv
import gc
import json
import math
import os
import select
import signal
import sys
import time

from autopilot.core import CONTROLLERS, AutopilotCore, CoreConfig
from autopilot.mission_plan import plan_from_items  # noqa: F401 (the process's conversion)
from autopilot.modes import Mode
from autopilot.parameters import ParameterStore
from autopilot.tunables import core_configuration, parameter_definitions
from autopilot.types import EventKind
from autopilot.boards import (board_sailing, markers_stopped, open_board, parse_board,
                              vehicle_filenos)
from autopilot.vehicle_adapter import VehicleAdapter
from mavlink_bridge import links as mlinks
from mavlink_bridge import vehicle_link as vl
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_AUTOPILOT_GENERIC, MAV_MODE_FLAG_SAFETY_ARMED, MAV_TYPE_SURFACE_BOAT)
from mavlink_bridge.mission import HomePosition, MissionStore
from navlib.cli import attach_negative_lists
from navlib.persistence import atomic_write_text

#: Real time: heartbeats, ground-station traffic and link checks are not started when the next
#: control step is due within this, s, so that they never delay it (jitter).
BACKGROUND_GUARD_S = 0.003
#: Markers older than this (wall time) mean the SITL stopped driving the clock, s.
SIM_CLOCK_LOSS_S = 1.0
#: A time stamp this far behind the last one means the boat's time base restarted, s.
TIME_RESET_S = 1.0
#: HEARTBEAT identity on the vehicle link (docs/vehicle-link.md section 2).

LOG_COLUMNS = ("t", "frame", "mode", "armed", "north", "east", "heading", "heel", "surge", "sway",
               "heading_ref", "zone", "leg", "target_seq", "xte", "speed_ref", "set_speed",
               "rudder_cmd", "sheet_cmd", "sail_angle_cmd", "lambda_gu", "lambda_gr",
               "true_wind_speed", "true_wind_from", "failsafe", "events")


_MEASUREMENTS = (vl.GpsRecord, vl.AttitudeRecord, vl.ApparentWindRecord)
_ATTITUDE, _WIND, _GPS = vl.AttitudeRecord, vl.ApparentWindRecord, vl.GpsRecord
_GPS_MIN_FIX_TYPE = vl.GPS_MIN_FIX_TYPE


def deliver_record(core: AutopilotCore, rec, time_s=None) -> bool:
    """Hand one vehicle-link measurement record to the core; ``time_s`` overrides its stamp
    (mapped onto the autopilot's clock). Returns False for records that are not measurements."""
    t = rec.time_s if time_s is None else time_s
    # The most frequent first: two attitude samples a control period, one wind, half a GPS fix.
    if isinstance(rec, _ATTITUDE):
        core.on_ahrs(t, rec.roll_rad, rec.heading_rad, rec.roll_rate_rps, rec.yaw_rate_rps)
    elif isinstance(rec, _WIND):
        core.on_wind(t, rec.speed_mps, rec.angle_rad)
    elif isinstance(rec, _GPS):
        core.on_gps(t, rec.lat_deg, rec.lon_deg, rec.sog_mps, rec.cog_rad,
                    rec.fix_type >= _GPS_MIN_FIX_TYPE)
    else:
        return False
    return True


class ClockMapper:
    """Maps the boat's time stamps onto the autopilot's monotonic clock (real-time mode).

    The offset is the lower envelope of (local arrival time - remote stamp): transport delay only
    ever adds to it. It relaxes by ``drift`` per second so that a slow drift between the two
    clocks is followed, and re-anchors when the remote time base jumps back (a restart).
    """

    def __init__(self, drift=1e-4):
        self.drift = drift
        self.offset = None
        self._last_local = None
        self._last_remote = None

    def to_local(self, remote_s, local_now):
        sample = local_now - remote_s
        reset = self._last_remote is not None and remote_s < self._last_remote - TIME_RESET_S
        if self.offset is None or reset:
            self.offset = sample
        else:
            self.offset = min(self.offset + self.drift * (local_now - self._last_local), sample)
        self._last_local = local_now
        self._last_remote = remote_s
        return remote_s + self.offset


#: Steps whose timing is kept for percentiles: the first and the most recent ones (5 minutes
#: at 10 Hz). The memory of the statistics is then fixed however long the autopilot runs.
LOOP_STATS_WINDOW = 3000


def _timing_summary(intervals, durations, period):
    """Percentiles (ms) of step intervals (as jitter |interval - period|) and step durations."""
    out = {"steps": len(durations)}
    if durations:
        d = sorted(durations)
        out.update(step_p50_ms=1000 * d[len(d) // 2],
                   step_p99_ms=1000 * d[min(len(d) - 1, int(0.99 * len(d)))],
                   step_max_ms=1000 * d[-1])
    if len(intervals) >= 2:
        jit = sorted(abs(x - period) for x in intervals)
        out.update(jitter_p50_ms=1000 * jit[len(jit) // 2],
                   jitter_p99_ms=1000 * jit[min(len(jit) - 1, int(0.99 * len(jit)))])
    return out


class LoopStats:
    """Control-loop timing: step intervals (jitter), step durations and overruns, in fixed
    memory: counts, rate, mean interval and maximum jitter over the whole run; percentiles over
    the first and over the most recent ``window`` steps."""

    def __init__(self, window=LOOP_STATS_WINDOW):
        self.window = int(window)
        self.first_intervals, self.first_durations = [], []
        self.intervals = collections.deque(maxlen=self.window)
        self.durations = collections.deque(maxlen=self.window)
        self.overruns = 0
        self.steps = 0
        self.interval_count = 0
        self.interval_sum = 0.0
        self.jitter_max = 0.0
        self._last = None

    def record(self, start, end, period):
        if self._last is not None:
            interval = start - self._last
            self.intervals.append(interval)
            if len(self.first_intervals) < self.window:
                self.first_intervals.append(interval)
            self.interval_count += 1
            self.interval_sum += interval
            self.jitter_max = max(self.jitter_max, abs(interval - period))
        self._last = start
        duration = end - start
        self.durations.append(duration)
        if len(self.first_durations) < self.window:
            self.first_durations.append(duration)
        self.steps += 1
        if duration > period:
            self.overruns += 1

    def summary(self, period):
        """``steps``, ``overruns``, ``rate_hz``, ``interval_mean_ms``, ``jitter_max_ms`` (whole
        run); ``jitter_p50_ms``, ``jitter_p99_ms``, ``step_p50_ms`` (the most recent steps);
        ``start`` and ``end``: the percentiles of the first and of the most recent steps."""
        out = {"steps": self.steps, "overruns": self.overruns}
        if self.interval_count >= 2:
            recent = _timing_summary(self.intervals, self.durations, period)
            out.update(rate_hz=self.interval_count / self.interval_sum,
                       interval_mean_ms=1000 * self.interval_sum / self.interval_count,
                       jitter_p50_ms=recent["jitter_p50_ms"],
                       jitter_p99_ms=recent["jitter_p99_ms"],
                       jitter_max_ms=1000 * self.jitter_max, step_p50_ms=recent["step_p50_ms"])
        if self.durations:
            out["start"] = _timing_summary(self.first_intervals, self.first_durations, period)
            out["end"] = _timing_summary(self.intervals, self.durations, period)
        return out


class AutopilotProcess(VehicleAdapter):
    """The loop. See the module docstring."""

    def __init__(self, args, log=sys.stderr):
        self.args = args
        self.log = log
        self.period = 1.0 / args.rate
        self.system_id = args.sysid if args.sysid is not None else mlinks.default_system_id(
            args.instance)
        self.t0 = time.monotonic()
        self.state_dir = args.state_dir or os.path.join(
            os.path.expanduser("~"), ".local", "state", "ilos-sailboat", f"instance-{args.instance}")
        os.makedirs(self.state_dir, exist_ok=True)
        # ArduPilot's convention: mission item 0 is home (docs/ground-station.md).
        self.mission_store = MissionStore(os.path.join(self.state_dir, "mission.json"),
                                          home_item=True)
        home = args.home
        stored_home = self.mission_store.home
        if home is None and stored_home is not None:
            home = (stored_home.latitude_deg, stored_home.longitude_deg)
        self.home = home
        # A home given (--home, DO_SET_HOME) is kept at arming; otherwise home is the first fix,
        # then the fix at arming (docs/ground-station.md#restart-and-home).
        self.home_locked = args.home is not None
        self.last_fix = None             # the last GPS record (pre-arm checks, home at arming)
        self.resume_pending = None       # the mode a restart resumes once the checks pass
        self.resume_home = None
        self.mission_started = False
        self.parameter_store = ParameterStore(parameter_definitions(),
                                              os.path.join(self.state_dir, "params.json"))
        self.core = AutopilotCore(CoreConfig(
            home[0] if home else 0.0, home[1] if home else 0.0, controller=args.controller,
            **self._core_settings(navigation=True)))
        self.parameter_store.on_change(self._parameter_changed)
        self.gcs = None                  # say() before the ground-station links are up
        self.vehicle = open_board(args.board, args.vehicle or mlinks.default_vehicle_urls(
            args.instance)[1], self.system_id, self.say, self.period, args.follow_board_clock)
        self.vehicle_hb = mlinks.HeartbeatSender(self.vehicle, MAV_TYPE_SURFACE_BOAT,
                                                 MAV_AUTOPILOT_GENERIC)
        self.clock_map = ClockMapper()
        self.sim_clock = False
        self.last_frame_wall = None
        self.last_remote_time = None
        self.frame = 0
        self.feedback = None
        self.stats = LoopStats()
        self.stop_requested = False
        self.vehicle_lost = None
        self._state_path = os.path.join(self.state_dir, "state.json")
        self._log_fh = None
        if args.log:
            os.makedirs(os.path.dirname(os.path.abspath(args.log)) or ".", exist_ok=True)
            self._log_fh = open(args.log, "w", newline="", encoding="utf-8")
            self._log = csv.writer(self._log_fh)
            self._log.writerow(LOG_COLUMNS)
        self.gcs = None
        self._setup_gcs()
        self.onboard_log = self._open_onboard_log()
        if args.home is not None:
            self.mission_store.set_home(HomePosition.from_degrees(*args.home))
        self._load_mission(initial=True)
        self._restore_state()

    # --- parameters ------------------------------------------------------------------------------
    def _core_settings(self, navigation=False):
        """CoreConfig keywords from the parameter store (and ``--speed``, which wins)."""
        sec = core_configuration(self.parameter_store.values())
        out = {"guidance": sec["guidance"], "gains": sec[self.args.controller], **sec["core"]}
        if self.args.speed is not None:
            out["default_speed_mps"] = self.args.speed
        if navigation:       # read at start only (reboot_required)
            out["navigation"] = sec["navigation"]
        return out

    def _parameter_changed(self, name, old, new):
        if self.parameter_store.definition(name).reboot_required:
            self.say(f"{name} = {new:g}: takes effect after a restart")
            return
        settings = self._core_settings()
        try:
            self.core.reconfigure(settings.pop("guidance"), settings.pop("gains"), **settings)
        except ValueError as exc:
            self.say(f"{name} = {new:g} refused: {exc}; restored {old:g}", 4)
            self.parameter_store.set(name, old)
            return
        self.say(f"{name} = {new:g}")

    # --- state that survives a restart ----------------------------------------------------------
    def _restore_state(self):
        """Boot disarmed in HOLD with the stored mission and current item, as ArduPilot boots; a
        resume (BOOT_RESUME, or --auto) waits for the first fix and the pre-arm checks, and is
        refused from a home more than BOOT_RESUME_DIST away (vehicle_adapter._check_resume)."""
        stored = None
        try:
            with open(self._state_path, encoding="utf-8") as fh:
                stored = json.load(fh)
            if not isinstance(stored, dict):
                raise ValueError("not a JSON object")
        except FileNotFoundError:
            stored = None              # the first boot: no state saved yet
        except (OSError, ValueError, TypeError) as exc:
            self.say(f"ignoring unreadable {self._state_path}: {exc}")
            stored = None
        items = len(self.mission_store.items)
        self.say(f"disarmed in HOLD; mission of {items} items kept"
                 + (f" at item {self.mission_store.current}" if items > 1 else ""))
        self._plan_resume(stored)
        self._save_state()

    def _save_state(self):
        atomic_write_text(self._state_path, json.dumps({"mode": int(self.core.mode),
                                                        "armed": bool(self.core.armed)}))

    def _load_mission(self, initial=False):
        items = self.mission_store.items
        if not initial:
            self.say(f"mission loaded: {len(items)} items")
        if self.home is None:
            self.core.set_plan([], None)       # sailed from the first fix (home) on
            return
        # Item 0 is home, never a navigation target (ArduPilot's convention).
        self.core.set_plan(plan_from_items(items[1:], *self.home), self.mission_store.current)

    def _set_home(self, lat, lon):
        self.home = (lat, lon)
        self.core.set_home(lat, lon)
        self.mission_store.set_home(HomePosition.from_degrees(lat, lon))
        self._load_mission()
        self.say(f"home set to {lat:.7f}, {lon:.7f}")

    # --- ground station ---------------------------------------------------------------------
    def _setup_gcs(self):
        if self.args.no_gcs:
            return
        from autopilot.gcs import build_ground_station
        urls = self.args.gcs or [mlinks.default_gcs_url(self.args.instance)]
        self.gcs = build_ground_station(self, urls)

    def _open_onboard_log(self):
        """The telemetry log of both links (autopilot/onboard_log.py); None if LOG_TLOG is 0 or
        it cannot be opened (said, and the autopilot runs on without it)."""
        from autopilot.log_config import OnboardLogConfig
        from autopilot.onboard_log import open_onboard_log, serve_logs
        config = OnboardLogConfig(**core_configuration(self.parameter_store.values())["log"])
        links = [self.vehicle] + (self.gcs.links if self.gcs is not None else [])
        try:
            log = open_onboard_log(self.state_dir, config, links)
        except OSError as exc:
            self.say(f"onboard log not written: {exc}", 3)
            return None
        if log is not None and self.gcs is not None:
            serve_logs(self.gcs, log)
        return log

    def say(self, text, severity=6):
        print(f"autopilot: {text}", file=self.log, flush=True)
        if self.gcs is not None:
            self.gcs.statustext(severity, text)

    # --- the loop ----------------------------------------------------------------------------
    def _core_time(self):
        if self.sim_clock and self.last_remote_time is not None:
            return self.last_remote_time
        return time.monotonic() - self.t0

    def _on_record(self, rec, now):
        if isinstance(rec, vl.FrameEndRecord):
            if not self.sim_clock:
                self.sim_clock = True
                self.core.reset_navigation()
                self.say("following the simulation clock (frame markers)")
            self._check_time_reset(rec.time_s)
            self.last_frame_wall = now
            self.frame = rec.frame
            self._step(rec.time_s, rec.frame)
            return
        if isinstance(rec, vl.ActuatorFeedbackRecord):
            self.feedback = rec
            return
        if not isinstance(rec, _MEASUREMENTS):
            return                      # heartbeats and other traffic: the Link tracks peers
        if self.sim_clock:
            self._check_time_reset(rec.time_s)
            deliver_record(self.core, rec)
        else:
            deliver_record(self.core, rec, self.clock_map.to_local(rec.time_s, now - self.t0))
        if isinstance(rec, vl.GpsRecord):
            first = self.last_fix is None or self.last_fix.fix_type < vl.GPS_MIN_FIX_TYPE
            self.last_fix = rec
            if first and rec.fix_type >= vl.GPS_MIN_FIX_TYPE:
                self._first_fix(rec)

    def _first_fix(self, rec):
        """Home is the first 3D fix unless it was given (ArduPilot); a pending resume is first
        checked against the stored home (so a new launch site refuses it)."""
        self._check_resume()
        if not self.home_locked and self.resume_pending is None and (
                self.home is None or not self.core.armed):
            self._set_home(rec.lat_deg, rec.lon_deg)

    def _check_time_reset(self, t):
        if self.last_remote_time is not None and t < self.last_remote_time - TIME_RESET_S:
            self.core.reset_navigation()
            self.say("vehicle time base restarted: navigation restarted", 4)
        self.last_remote_time = max(t, self.last_remote_time or t) if (
            self.last_remote_time is None or t >= self.last_remote_time - TIME_RESET_S) else t

    def _step(self, t, frame):
        start = time.monotonic()
        prev_fs = self.core.failsafe_reason
        status = self.core.step(t)
        out = status.output
        # Companion mode: the board's own control takes over while the autopilot is not sailing.
        board_sailing(self.vehicle, status.armed and status.failsafe is None
                      and self.vehicle_lost is None)
        self.vehicle.send(vl.ActuatorCommandRecord(max(0.0, t), frame, out.rudder, out.sheet))
        end = time.monotonic()
        self.stats.record(start, end, self.period)
        self._after_step(t, frame, status, prev_fs)

    def _after_step(self, t, frame, status, prev_fs):
        core = self.core
        if self.resume_pending is not None:
            self._check_resume()
        out = status.output
        for ev in status.events:
            kind = ev.kind
            if kind is EventKind.WAYPOINT_REACHED:
                self.say(f"reached waypoint {ev.seq}")
                if self.gcs is not None:
                    self.gcs.mission_item_reached(ev.seq)
            elif kind in (EventKind.TACK, EventKind.GYBE):
                self.say(kind.value)
            elif kind is EventKind.IRONS:
                self.say("in irons: sheet eased, bearing away to build speed", 4)
            elif kind is EventKind.IRONS_RECOVERED:
                self.say("out of irons: speed built, back on course")
            elif kind is EventKind.TACK_FAILED:
                self.say("tack failed: back to the old board", 4)
            elif kind is EventKind.MISSION_COMPLETE:
                self.say("mission complete" + (
                    "" if core.mode == Mode.HOLD else f": {core.mode.name} (MIS_DONE_BEHAVE)"))
                self._save_state()
            elif kind is EventKind.FAILSAFE:
                self.say(f"failsafe ({ev.reason}): rudder centred, sail eased", 2)
            elif kind is EventKind.FAILSAFE_CLEARED:
                self.say("failsafe cleared: sensors back", 5)
            elif kind is EventKind.WIND_FALLBACK:
                self.say(f"anemometer stale: sailing on the last true-wind estimate for up to "
                         f"{core.config.wind_fallback_s:g} s", 4)
            elif kind is EventKind.WIND_FALLBACK_END:
                back = status.nav.wind_age_s <= core.navigation.config.wind_timeout_s
                self.say("anemometer fallback ended" + (": anemometer back" if back else ""), 5)
            elif kind in (EventKind.RTL, EventKind.LOITER, EventKind.HOME_REACHED):
                self.say(kind.value.replace("_", " "))
                self._save_state()
            elif kind is EventKind.GUIDED_REACHED:
                self.say("reached the guided point: loitering there")
        seq = status.current_seq
        if self.mission_store.items and seq != self.mission_store.current:
            # A seq the store does not hold (a mission replaced meanwhile) is not persisted.
            with contextlib.suppress(ValueError):
                self.mission_store.set_current(seq)
        if self.gcs is not None and any(ev.kind in (EventKind.WAYPOINT_REACHED,
                                                    EventKind.MISSION_COMPLETE)
                                        for ev in status.events):
            self.gcs.mission_current_changed()   # at once, as ArduPilot (MAVSDK's progress)
        if self._log_fh:
            g, nav = status.guidance, status.nav
            sig = out.signals
            self._log.writerow([
                f"{t:.6g}", frame, int(status.mode), int(status.armed),
                *(f"{v:.6g}" for v in ((nav.north, nav.east, nav.heading, nav.heel, nav.surge,
                                         nav.sway) if nav else (math.nan,) * 6)),
                f"{g.heading_ref:.6g}" if g else "nan", g.zone if g else "none",
                g.leg_index if g else -1, seq, f"{g.cross_track_error:.6g}" if g else "nan",
                f"{g.speed_ref:.6g}" if g else "nan", f"{g.set_speed:.6g}" if g else "nan",
                f"{out.rudder:.6g}", f"{out.sheet:.6g}", f"{out.sail_angle:.6g}",
                f"{sig.get('lambda_gu', math.nan):.6g}", f"{sig.get('lambda_gr', math.nan):.6g}",
                f"{nav.true_wind_speed:.6g}" if nav else "nan",
                f"{nav.true_wind_from:.6g}" if nav else "nan",
                status.failsafe or "", ";".join(map(str, status.events))])

    def _wait(self, timeout):
        fds = [f for f in vehicle_filenos(self.vehicle) + (self.gcs.filenos() if self.gcs else [])
               if f is not None]
        if timeout <= 0 or not fds:
            return
        try:
            select.select(fds, [], [], timeout)
        except (OSError, ValueError):
            time.sleep(min(timeout, 0.005))

    def run(self) -> int:
        # Start-up objects (the 2 MB dialect, tables) move to the permanent generation, so the
        # cyclic garbage collector's passes during the loop stay short (real-time jitter).
        gc.collect()
        gc.freeze()
        next_deadline = time.monotonic() + self.period
        next_check = time.monotonic() + 1.0
        while not self.stop_requested:
            now = time.monotonic()
            if self.sim_clock:
                timeout = 0.05
            else:
                timeout = next_deadline - now
            self._wait(max(0.0, min(timeout, 0.05)))
            now = time.monotonic()
            for rec in self.vehicle.recv():
                self._on_record(rec, now)
            now = time.monotonic()
            if self.sim_clock and now - self.last_frame_wall > SIM_CLOCK_LOSS_S:
                self.sim_clock = False
                markers_stopped(self.vehicle)
                self.core.reset_navigation()
                self.clock_map = ClockMapper()
                self.say("frame markers stopped: back on the autopilot's own clock", 4)
                next_deadline = now + self.period
            if not self.sim_clock and now >= next_deadline:
                late = now - next_deadline
                self.frame += 1
                self._step(now - self.t0, self.frame)
                next_deadline += self.period
                if late > self.period:     # overrun: skip the missed periods, keep the phase
                    missed = int(late / self.period)
                    next_deadline += missed * self.period
            if not self.sim_clock and next_deadline - time.monotonic() < BACKGROUND_GUARD_S:
                continue                 # the control step is due soon: background work waits
            self.vehicle_hb.set_state(base_mode=(MAV_MODE_FLAG_SAFETY_ARMED if self.core.armed else 0),
                                      custom_mode=int(self.core.mode))
            self.vehicle_hb.update(now)
            if self.gcs is not None:
                self.gcs.poll(now)
            if now >= next_check:
                next_check = now + 1.0
                self._check_vehicle_link(now)
        return 0

    def _check_vehicle_link(self, now):
        peers = self.vehicle.peers
        if not peers:
            return                      # never heard from the boat yet: not a loss
        alive = any(self.vehicle.peer_alive(sid, cid) for sid, cid in peers)
        if not alive and self.vehicle_lost is None:
            self.vehicle_lost = now
            self.say("vehicle link lost: no heartbeat from the boat", 2)
        elif alive and self.vehicle_lost is not None:
            self.vehicle_lost = None
            self.say("vehicle link back", 5)

    def close(self):
        summary = self.stats.summary(self.period)
        if self.args.stats:
            # Loop timing, plus what the links received and dropped and what the navigation and
            # the ground-station server refused (the fault tests read these counters).
            counters = {"vehicle_link": self.vehicle.counters.as_dict(),
                        "vehicle_link_rejected": dict(self.vehicle.codec.rejected),
                        "navigation_rejected": dict(self.core.navigation.rejected),
                        "failsafe_events": self.core.failsafe_events}
            if self.gcs is not None:
                counters["gcs"] = self.gcs.stats()
            board_stats = getattr(self.vehicle, "stats", None)
            if board_stats is not None:
                counters["board"] = board_stats()
            with open(self.args.stats, "w", encoding="utf-8") as fh:
                json.dump({**summary, **counters}, fh, indent=2)
        self.say(f"stopping: {summary.get('steps', 0)} steps, {summary.get('overruns', 0)} "
                 f"overruns" + (f", rate {summary['rate_hz']:.2f} Hz, jitter p99 "
                                f"{summary['jitter_p99_ms']:.2f} ms" if "rate_hz" in summary else ""))
        if self._log_fh:
            self._log_fh.close()
            self._log_fh = None
        if self.gcs is not None:
            self.gcs.close()
        self.vehicle.close()
        if self.onboard_log is not None:
            self.onboard_log.close()


def _pair(text):
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON, got {text!r}")
    if not (-90 <= a <= 90 and -180 <= b <= 180):
        raise argparse.ArgumentTypeError("latitude/longitude out of range")
    return a, b


def build_parser():
    ap = argparse.ArgumentParser(
        prog="python -m autopilot",
        description="Sailboat autopilot: composite ILOS guidance and robust fuzzy DSC control "
                    "over a MAVLink vehicle link, with MAVLink ground-station links.",
        epilog="examples:\n"
               "  python -m autopilot                         # pairs with: python -m sitl\n"
               "  python -m autopilot -I 2 --gcs udpout:127.0.0.1:14570\n"
               "  python -m autopilot --vehicle /dev/ttyUSB0,57600 --gcs udpin:0.0.0.0:14550\n",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-I", "--instance", type=int, default=0,
                    help="instance N: vehicle link udpout:127.0.0.1:9005+10N, GCS "
                         "udpout:127.0.0.1:14550+10N, system id 1+N (default 0)")
    ap.add_argument("--vehicle", default=None, help="vehicle-link URL (udpin:/udpout:/tcp:/serial); "
                    "with --board nmea: the servo board's")
    ap.add_argument("--board", type=parse_board, default=None, metavar="KIND[:URL]",
                    help="the boat: link (default: sensors and servos on --vehicle), nmea:URL "
                         "(NMEA 0183 instruments from URL, servos on --vehicle) or ardupilot:URL "
                         "(companion to an ArduPilot Rover board); docs/real-boat.md")
    ap.add_argument("--gcs", action="append", default=None,
                    help="ground-station link URL (repeatable; default udpout:127.0.0.1:14550+10N)")
    ap.add_argument("--no-gcs", action="store_true", help="no ground-station link at all")
    ap.add_argument("--follow-board-clock", action="store_true",
                    help="--board ardupilot: step on the board's boot clock instead of the wall "
                         "clock (an ArduPilot SITL running faster than real time)")
    ap.add_argument("--sysid", type=int, default=None, help="MAVLink system id (default 1 + N)")
    ap.add_argument("--rate", type=float, default=10.0, help="control rate, Hz (default 10)")
    ap.add_argument("--controller", choices=CONTROLLERS, default="paper",
                    help="paper (composite ILOS + robust fuzzy DSC) or baseline (ArduPilot-style)")
    ap.add_argument("--speed", type=float, default=None,
                    help="set speed before any DO_CHANGE_SPEED item, m/s (default: parameter "
                         "WP_SPEED, 4.0)")
    ap.add_argument("--home", type=_pair, default=None, metavar="LAT,LON",
                    help="home position (default: the stored one, else the first GPS fix)")
    ap.add_argument("--state-dir", default=None,
                    help="where the mission, parameters and mode persist "
                         "(default ~/.local/state/ilos-sailboat/instance-N)")
    ap.add_argument("--auto", action="store_true",
                    help="arm and start the stored mission at start-up, once the pre-arm checks "
                         "pass (refused more than BOOT_RESUME_DIST from the stored home)")
    ap.add_argument("--log", default=None, help="write one CSV row per control step here")
    ap.add_argument("--stats", default=None, help="write loop timing statistics (JSON) at exit")
    ap.add_argument("--signing-key", default=None,
                    help="file with a 32-byte MAVLink 2 signing key (64 hex digits) for the GCS links")
    return ap


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(attach_negative_lists(argv, ("--home",)))
    if args.rate <= 0 or not math.isfinite(args.rate):
        print("autopilot: error: --rate must be positive", file=sys.stderr)
        return 2
    try:
        proc = AutopilotProcess(args)
    except (ValueError, OSError) as exc:
        print(f"autopilot: error: {exc}", file=sys.stderr)
        return 2

    def _stop(signum, frame):
        proc.stop_requested = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    try:
        return proc.run()
    finally:
        proc.close()


if __name__ == "__main__":
    sys.exit(main())
