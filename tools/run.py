"""Run a scenario and score it.

``python -m tools.run missions/paper_rectangle.yaml --json runs/rect.json`` starts the SITL and the
autopilot as two processes over loopback UDP (lockstep by default; ``--realtime``, ``--speedup N``),
uploads the scenario's mission through the MAVLink mission protocol and starts it, shows progress,
stops both processes at the end or on error, and writes the summary JSON (see :func:`summarise`),
the time series as CSV next to it (``<json stem>.csv``) and the logs (``<json stem>_run/``: the
SITL's true state, the autopilot's per-step log, the ground-station telemetry as a ``.tlog``,
both processes' statistics).

``--in-process`` runs the simulator and the autopilot core in this process with no sockets:
plant, environment, sensors and servo lag on the physics step, the autopilot at its fixed control
rate, fed only with sensor measurements through the same vehicle-link records and quantisation.
Both paths write the same summary.
"""
from __future__ import annotations

import contextlib
import argparse
import csv
import json
import math
import os
import sys
import time

import numpy as np

from autopilot.core import CONTROLLERS, AutopilotCore, CoreConfig
from autopilot.process import deliver_record
from mavlink_bridge.vehicle_link import ActuatorCommandRecord, quantise
from sitl.environment import toward_to_from
from sitl.process import measurement_to_record
from sitl.simulation import Simulation
from tools.metrics import cross_track_error, eq53_metrics, leg_metrics
from tools.scenario import ScenarioError, load_scenario

#: The controllers that are ArduPilot Rover's SITL (tools/ardupilot.py): tuned, and stock.
from tools.ardupilot import CONTROLLERS as ARDUPILOT_CONTROLLERS  # noqa: E402

#: COMPONENT_ARM_DISARM param2 that skips the pre-arm checks (common.xml, ArduPilot).
ARM_FORCE = 21196.0

#: Columns of the time-series CSV, one row per control period.
COLUMNS = ("t", "north", "east", "heel", "heading", "surge", "sway", "roll_rate", "yaw_rate",
           "rudder_cmd", "rudder", "sheet_cmd", "sheet", "sail_angle_cmd", "sail_angle",
           "heading_ref", "zone", "leg", "xte_est", "xte_true", "speed_ref", "set_speed",
           "wind_speed", "wind_from", "true_wind_speed_est", "true_wind_from_est",
           "lambda_gu", "lambda_gr", "failsafe")


def deliver(core: AutopilotCore, m) -> None:
    """Hand one sensor measurement to the autopilot core through the vehicle-link records and
    their wire quantisation, exactly as the SITL process and the autopilot process do."""
    deliver_record(core, quantise(measurement_to_record(m)))


def quantised_command(out, t):
    """The (rudder, sheet) the SITL would receive for a command: normalised and packed as
    ``HIL_ACTUATOR_CONTROLS`` carries it."""
    rec = quantise(ActuatorCommandRecord(t, 0, out.rudder, out.sheet))
    return rec.rudder_rad, rec.sheet_rad


class Progress:
    """A one-line progress display on stderr (only when it is a terminal, or when forced)."""

    def __init__(self, total_s, enabled):
        self.total = total_s
        self.enabled = enabled
        self.last = -1.0

    def update(self, t, text=""):
        if not self.enabled or t - self.last < max(10.0, self.total / 100):
            return
        self.last = t
        sys.stderr.write(f"\r  t = {t:7.1f} s / {self.total:.0f} s  {text}   ")
        sys.stderr.flush()

    def done(self):
        if self.enabled:
            sys.stderr.write("\n")


def run_in_process(scenario, controller=None, seed=None, csv_path=None, progress=False,
                   max_time_s=None, wall_timeout_s=None):
    """Sail a scenario with the simulator and the autopilot core in this process.

    Parameters
    ----------
    scenario : tools.scenario.Scenario
    controller : str or None
        ``"paper"`` or ``"baseline"`` (default: the scenario's).
    seed : int or None
        Master seed (default: the scenario's).
    csv_path : str or None
        Where to stream the time series (None: not written).
    progress : bool
        Show progress on stderr.
    max_time_s : float or None
        Override of the scenario's time limit, s.
    wall_timeout_s : float or None
        Wall-clock limit of the run, s (None: none); checked every control period.

    Returns
    -------
    dict
        The run summary (see :func:`summarise`).

    Raises
    ------
    TimeoutError
        When the run takes longer than ``wall_timeout_s`` of wall time.
    """
    sc = scenario
    controller = controller or sc.controller
    seed = sc.seed if seed is None else int(seed)
    max_time = sc.max_time_s if max_time_s is None else float(max_time_s)
    sim = Simulation(sc.initial_state, sc.home_lat_deg, sc.home_lon_deg, sc.environment,
                     sc.sensors, sc.actuators, seed=seed, physics_dt=sc.physics_dt_s)
    core = AutopilotCore(CoreConfig(sc.home_lat_deg, sc.home_lon_deg, controller=controller,
                                    guidance=sc.guidance, gains=sc.gains))
    core.set_mission([(n, e, sc.acceptance_radius_m) for n, e in sc.waypoints], sc.set_speed_mps)
    steps_per_control = int(round(1.0 / (sc.control_rate_hz * sc.physics_dt_s)))
    recorder = TimeSeries(csv_path)
    prog = Progress(max_time, progress)
    events = []
    wall0 = time.perf_counter()
    out = None
    complete_time = None
    step = 0
    n_steps = int(round(max_time / sc.physics_dt_s))
    while step <= n_steps:
        t = sim.time_s
        # Same order as the lockstep SITL: measurements sampled at t reach the autopilot, which
        # then runs its control step at t; the command acts over the following physics steps.
        for m in sim.sample():
            deliver(core, m)
        if step % steps_per_control == 0:
            if wall_timeout_s is not None and time.perf_counter() - wall0 > wall_timeout_s:
                recorder.close()
                raise TimeoutError(f"wall time limit of {wall_timeout_s:g} s exceeded")
            status = core.step(t)
            out = status.output
            sim.command(*quantised_command(out, t))
            g = status.guidance
            for ev in status.events:
                events.append((t, g.leg_index if g else 0, str(ev)))
            recorder.add(t, sim, status, sc.waypoints)
            if status.mission_complete:
                complete_time = t
                break
            if prog.enabled:
                prog.update(t, f"leg {g.leg_index if g else '-'}")
        sim.advance()
        step += 1
    wall = time.perf_counter() - wall0
    prog.done()
    recorder.close()
    return summarise(sc, controller, seed, recorder, events, complete_time, sim.time_s, wall,
                     csv_path)


class TimeSeries:
    """Per-control-period record; keeps the columns needed for scoring in memory and streams the
    full row to CSV (so long runs do not grow in memory beyond the scoring columns)."""

    KEEP = ("t", "north", "east", "heel", "surge", "rudder_cmd", "sail_angle_cmd", "zone", "leg")

    def __init__(self, csv_path=None):
        self.cols = {k: [] for k in self.KEEP}
        self._appends = tuple(self.cols[k].append for k in self.KEEP)
        self.max_heel = 0.0
        self.theta_norm_range = (math.inf, -math.inf)   # ||theta|| of Eq. (39), paper controller
        self._fh = None
        if csv_path:
            os.makedirs(os.path.dirname(os.path.abspath(csv_path)), exist_ok=True)
            self._fh = open(csv_path, "w", newline="", encoding="utf-8")
            self._csv = csv.writer(self._fh)
            self._csv.writerow(COLUMNS)

    def add(self, t, sim, status, waypoints):
        s = sim.state
        g, nav, out = status.guidance, status.nav, status.output
        leg = g.leg_index if g is not None else 0
        leg = min(leg, len(waypoints) - 2)
        sig = out.signals
        values = (t, s[0], s[1], s[2], s[4], out.rudder, out.sail_angle,
                  g.zone if g else "none", leg)                       # in the order of KEEP
        for appended, value in zip(self._appends, values):
            appended(value)
        heel = abs(s[2])
        if heel > self.max_heel:
            self.max_heel = heel
        norm = sig.get("theta_norm")
        if norm is not None and math.isfinite(norm):
            low, high = self.theta_norm_range
            self.theta_norm_range = (min(low, norm), max(high, norm))
        if not self._fh:
            return
        # The CSV's other columns, computed only when there is a CSV to write.
        xte_true = float(cross_track_error(s[0], s[1], waypoints[leg], waypoints[leg + 1]))
        row = {
            **dict(zip(self.KEEP, values)),
            "heading": s[3], "sway": s[5], "roll_rate": s[6], "yaw_rate": s[7],
            "rudder": sim.rudder.angle, "sheet_cmd": out.sheet, "sheet": sim.sail.angle,
            "sail_angle": sim.apparent_wind.sail_angle,
            "heading_ref": g.heading_ref if g else math.nan,
            "xte_est": g.cross_track_error if g else math.nan, "xte_true": xte_true,
            "speed_ref": g.speed_ref if g else math.nan, "set_speed": g.set_speed if g else math.nan,
            "wind_speed": sim.env.wind_speed,
            "wind_from": toward_to_from(sim.env.wind_toward),
            "true_wind_speed_est": nav.true_wind_speed if nav else math.nan,
            "true_wind_from_est": nav.true_wind_from if nav else math.nan,
            "lambda_gu": sig.get("lambda_gu", math.nan), "lambda_gr": sig.get("lambda_gr", math.nan),
            "failsafe": 1 if status.failsafe is not None else 0,
        }
        self._csv.writerow([f"{row[c]:.6g}" if isinstance(row[c], float) else row[c]
                            for c in COLUMNS])

    def close(self):
        if self._fh:
            self._fh.close()
            self._fh = None


def _finite_or_none(x):
    return float(x) if math.isfinite(x) else None


def max_mean_heel_deg(t, heel, window_s=10.0):
    """Largest |mean heel| over any ``window_s`` window, deg: the heel the sail trim sets, without
    the wave roll about it (the instantaneous maximum is ``max_heel_deg``)."""
    if len(t) < 2:
        return math.degrees(max((abs(h) for h in heel), default=0.0))
    h = np.asarray(heel, float)
    dt = float(t[1]) - float(t[0])
    n = max(1, int(round(window_s / dt))) if dt > 0 else 1
    if n >= len(h):
        return math.degrees(abs(float(h.mean())))
    csum = np.concatenate(([0.0], np.cumsum(h)))
    means = (csum[n:] - csum[:-n]) / n
    return math.degrees(float(np.max(np.abs(means))))


def add_polar_times(sc, legs):
    """Per leg: ``polar_time_s``, the time the speed polar (autopilot/polar.yaml) predicts for it
    in the scenario's mean wind, on the best boards (VMG toward the leg's end), and
    ``time_ratio`` = duration / polar time. The first leg starts where the boat starts."""
    from autopilot.polar import SpeedPolar
    polar = SpeedPolar.from_yaml()
    wind = (sc.environment or {}).get("wind") or {}
    tws = float(wind.get("speed_mps", 8.5))
    wind_from = math.radians(float(wind.get("from_deg", 180.0)))
    for leg in legs:
        start = (sc.initial_state[0], sc.initial_state[1]) if leg["from"] == 0 else leg["from_ne"]
        end = leg["to_ne"]
        dn, de = end[0] - start[0], end[1] - start[1]
        length = math.hypot(dn, de)
        polar_time = polar.leg_time(length, math.atan2(de, dn) - wind_from, tws)
        leg["polar_time_s"] = polar_time
        leg["time_ratio"] = leg["duration_s"] / polar_time if polar_time > 0 else None
    return legs


def summarise(sc, controller, seed, ts, events, complete_time, sim_time, wall, csv_path):
    """The run summary written as JSON.

    Keys: ``scenario``, ``controller``, ``seed``, ``mission_complete``, ``waypoints_reached`` (list
    of waypoint indices in the order reached, with ``waypoint_times_s``), ``travel_time_s``,
    ``sim_time_s``, ``wall_time_s``, ``real_time_factor``, ``tacks``, ``gybes``,
    ``max_heel_deg``, ``metrics`` (Eq. 53), ``legs`` (per-leg figures), ``events`` (time, leg and
    name of every guidance event), ``timeseries`` (the CSV file name).
    """
    reached, reached_t = [], []
    tacks_by_leg = {}
    for t, leg, ev in events:
        if ev.startswith("waypoint_reached:"):
            reached.append(int(ev.split(":", 1)[1]))
            reached_t.append(t)
        elif ev in ("tack", "gybe"):
            d = tacks_by_leg.setdefault(leg, {"tacks": 0, "gybes": 0})
            d[ev + "s"] += 1
    c = ts.cols
    u_m = sc.set_speed_mps if controller == "paper" else None
    metrics = eq53_metrics(c["t"], c["surge"], c["heel"], c["rudder_cmd"], c["sail_angle_cmd"],
                           sc.metrics_start_s, sc.metrics_end_s, u_m)
    legs = add_polar_times(sc, leg_metrics(c["t"], c["north"], c["east"], c["leg"], c["zone"],
                                           sc.waypoints, tacks_by_leg))
    return {
        "scenario": sc.name, "controller": controller, "seed": seed,
        "mission_complete": complete_time is not None,
        "waypoints_reached": reached, "waypoint_times_s": reached_t,
        "travel_time_s": complete_time,
        "sim_time_s": sim_time, "wall_time_s": wall,
        "real_time_factor": sim_time / wall if wall > 0 else math.inf,
        "tacks": sum(d["tacks"] for d in tacks_by_leg.values()),
        "gybes": sum(d["gybes"] for d in tacks_by_leg.values()),
        "max_heel_deg": math.degrees(ts.max_heel),
        "max_mean_heel_deg": max_mean_heel_deg(c["t"], c["heel"]),
        "theta_norm_min": _finite_or_none(getattr(ts, "theta_norm_range", (math.inf,))[0]),
        "theta_norm_max": _finite_or_none(getattr(ts, "theta_norm_range", (0, -math.inf))[1]),
        "set_speed_mps": sc.set_speed_mps,
        "metrics": metrics, "legs": legs,
        "events": [{"t": t, "leg": leg, "event": ev} for t, leg, ev in events],
        "timeseries": os.path.basename(csv_path) if csv_path else None,
    }


class MergedSeries:
    """The scoring columns of a process run: the SITL's true state joined with the autopilot's
    log by control-period time."""

    def __init__(self, truth_csv, autopilot_csv, first_wp_seq, waypoints, csv_path=None):
        truth = _read_csv(truth_csv)
        ap = _read_csv(autopilot_csv)
        by_t = {round(float(r["t"]), 3): r for r in ap}
        self.cols = {k: [] for k in TimeSeries.KEEP}
        self.max_heel = 0.0
        self.events = []
        self.complete_time = None
        fh = open(csv_path, "w", newline="", encoding="utf-8") if csv_path else None
        writer = csv.writer(fh) if fh else None
        if writer:
            writer.writerow(COLUMNS)
        for r in truth:
            t = round(float(r["t"]), 3)
            a = by_t.get(t)
            if a is None:
                continue
            leg = max(int(a["leg"]), 0)
            north, east = float(r["north"]), float(r["east"])
            for k, v in (("t", t), ("north", north), ("east", east),
                         ("heel", float(r["heel"])), ("surge", float(r["surge"])),
                         ("rudder_cmd", float(a["rudder_cmd"])),
                         ("sail_angle_cmd", float(a["sail_angle_cmd"])), ("zone", a["zone"]),
                         ("leg", leg)):
                self.cols[k].append(v)
            self.max_heel = max(self.max_heel, abs(float(r["heel"])))
            if writer:
                k = min(leg, len(waypoints) - 2)
                xte = float(cross_track_error(north, east, waypoints[k], waypoints[k + 1]))
                row = {**{c: r.get(c, "") for c in COLUMNS}, "rudder_cmd": a["rudder_cmd"],
                       "sheet_cmd": a["sheet_cmd"], "sail_angle_cmd": a["sail_angle_cmd"],
                       "heading_ref": a["heading_ref"], "zone": a["zone"], "leg": leg,
                       "xte_est": a["xte"], "xte_true": f"{xte:.6g}",
                       "speed_ref": a["speed_ref"], "set_speed": a["set_speed"],
                       "true_wind_speed_est": a["true_wind_speed"],
                       "true_wind_from_est": a["true_wind_from"], "lambda_gu": a["lambda_gu"],
                       "lambda_gr": a["lambda_gr"], "failsafe": 1 if a["failsafe"] else 0}
                writer.writerow([row[c] for c in COLUMNS])
        if fh:
            fh.close()
        for a in ap:
            for ev in filter(None, a["events"].split(";")):
                t = float(a["t"])
                if ev.startswith("waypoint_reached:"):
                    ev = f"waypoint_reached:{int(ev.split(':', 1)[1]) - first_wp_seq}"
                if ev == "mission_complete" and self.complete_time is None:
                    self.complete_time = t
                self.events.append((t, max(int(a["leg"]), 0), ev))


def _read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def run_processes(scenario, controller=None, seed=None, json_path=None, clock="lockstep",
                  speedup=10.0, progress=False, max_time_s=None, workdir=None, board="link"):
    """Sail a scenario with the SITL and the autopilot as two processes over loopback UDP.

    The mission goes to the autopilot through the ground-station mission protocol (upload, then
    ``MISSION_START``) before the SITL starts, so that the run begins at t = 0 in AUTO, as the
    in-process run does. Both processes are stopped at the end or on error.

    Parameters
    ----------
    clock : str
        ``"lockstep"`` (default), ``"realtime"`` or ``"speedup"``.
    workdir : str or None
        Where the logs go (default: next to the JSON, ``<stem>_run/``).
    board : str
        ``"link"`` (default): the autopilot's sensors on the vehicle link; ``"nmea"``: the SITL
        also sends them as NMEA 0183 over UDP (``--nmea-out``) and the autopilot reads only
        those (``--board nmea:``), its commands still going over the vehicle link
        (docs/real-boat.md#the-nmea-path-in-simulation).

    Returns
    -------
    dict
        The same summary as :func:`run_in_process`, plus ``logs`` (file names) and
        ``processes`` (exit codes, missed frames).
    """
    from pymavlink import mavutil

    from mavlink_bridge.dialect import sailboat as mavlink
    from mavlink_bridge.mission_client import MissionClient
    from tools.hil import ManagedProcess, free_udp_port, python_module
    from tools.mission import load_mission_file
    from tools.scenario import export_waypoints

    sc = scenario
    controller = controller or sc.controller
    seed = sc.seed if seed is None else int(seed)
    max_time = sc.max_time_s if max_time_s is None else float(max_time_s)
    if workdir is None:
        base = os.path.splitext(json_path)[0] if json_path else os.path.join("runs", sc.name)
        workdir = base + "_run"
    os.makedirs(workdir, exist_ok=True)
    state_dir = os.path.join(workdir, "state")
    if os.path.isdir(state_dir):
        for f in os.listdir(state_dir):
            os.remove(os.path.join(state_dir, f))
    files = {k: os.path.join(workdir, v) for k, v in (
        ("truth", "truth.csv"), ("autopilot_log", "autopilot.csv"), ("tlog", "gcs.tlog"),
        ("stats", "loop_stats.json"), ("sitl_stats", "sitl_stats.json"),
        ("mission", "mission.waypoints"),
        ("sitl_out", "sitl.out"), ("autopilot_out", "autopilot.out"))}
    export_waypoints(sc, files["mission"])
    loaded = load_mission_file(files["mission"])
    # Item 0 is home (ArduPilot's convention): the scenario's W1 is the first waypoint after it.
    first_wp_seq = next(i for i, it in enumerate(loaded.items)
                        if i > 0 and it.command == mavlink.MAV_CMD_NAV_WAYPOINT)
    vport, gport = free_udp_port(), free_udp_port()
    if board not in ("link", "nmea"):
        raise ValueError(f"board {board!r}: link or nmea")
    nport = free_udp_port() if board == "nmea" else None
    board_args = ["--board", f"nmea:udp:127.0.0.1:{nport}"] if nport else []
    nmea_out = ["--nmea-out", f"udp:127.0.0.1:{nport}"] if nport else []
    procs = []
    conn = None
    wall0 = time.perf_counter()
    try:
        ap = ManagedProcess("autopilot", python_module(
            "autopilot", "--vehicle", f"udpout:127.0.0.1:{vport}", "--gcs",
            f"udpout:127.0.0.1:{gport}", "--state-dir", state_dir, "--log",
            files["autopilot_log"], "--stats", files["stats"], "--controller", controller,
            "--speed", sc.set_speed_mps, "--home", f"{sc.home_lat_deg},{sc.home_lon_deg}",
            "--rate", sc.control_rate_hz, *board_args), files["autopilot_out"])
        procs.append(ap)
        conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gport}", source_system=255,
                                          source_component=190)
        conn.setup_logfile(files["tlog"])
        hb = conn.wait_heartbeat(timeout=30)
        if hb is None:
            raise RuntimeError("the autopilot sent no heartbeat within 30 s:\n" + ap.output())
        client = MissionClient(conn, conn.target_system, 1)
        client.upload(loaded.items)
        # Force-armed (param2 21196) before the SITL starts, so that the run starts at the
        # scenario's t = 0 as the in-process run does; MISSION_START alone would be refused
        # until the boat's sensors pass the pre-arm checks (docs/ground-station.md#arming),
        # which the ground-station tests exercise.
        client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, ARM_FORCE)
        client.start()
        mode = {"lockstep": ["--lockstep"], "speedup": ["--speedup", speedup],
                "realtime": []}[clock]
        sitl = ManagedProcess("sitl", python_module(
            "sitl", "--scenario", sc.path, "--vehicle", f"udpin:127.0.0.1:{vport}", "--seed",
            seed, "--truth", files["truth"], "--max-time", max_time, "--stats", files["sitl_stats"],
            *mode, *nmea_out), files["sitl_out"])
        procs.append(sitl)
        complete = False
        while True:
            msg = conn.recv_match(type=["STATUSTEXT"], blocking=True, timeout=0.5)
            if msg is not None:
                text = msg.text
                if progress:
                    sys.stderr.write(f"  autopilot: {text}\n")
                if text.startswith("mission complete"):
                    complete = True
                    break
            if not sitl.alive():
                break
            if not ap.alive():
                raise RuntimeError("the autopilot exited:\n" + ap.output()[-2000:])
    finally:
        codes = {p.name: p.stop() for p in procs}
        if conn is not None:
            conn.close()
    wall = time.perf_counter() - wall0
    csv_path = os.path.splitext(json_path)[0] + ".csv" if json_path else None
    merged = MergedSeries(files["truth"], files["autopilot_log"], first_wp_seq, sc.waypoints,
                          csv_path)
    sim_time = merged.cols["t"][-1] if merged.cols["t"] else 0.0
    res = summarise(sc, controller, seed, merged, merged.events,
                    merged.complete_time if complete else None, sim_time, wall,
                    csv_path)
    res["logs"] = {k: os.path.relpath(v, os.path.dirname(os.path.abspath(json_path))
                                      if json_path else ".") for k, v in files.items()}
    res["clock"] = clock
    if board != "link":                      # (the summary of a normal run is unchanged)
        res["board"] = board
    res["processes"] = {"exit_codes": codes}
    for key in ("sitl_stats", "stats"):
        with contextlib.suppress(OSError, ValueError):   # a process that died writes none
            with open(files[key], encoding="utf-8") as fh:
                res["processes"][key] = json.load(fh)
    return res


def print_summary(res, out=sys.stdout):
    """Human-readable summary of a run."""
    p = lambda *a: print(*a, file=out)  # noqa: E731
    p(f"scenario {res['scenario']}  controller {res['controller']}  seed {res['seed']}")
    tt = res["travel_time_s"]
    p(f"  mission complete: {res['mission_complete']}"
      + (f" in {tt:.1f} s" if tt is not None else "")
      + f"; waypoints reached {res['waypoints_reached']}")
    p(f"  tacks {res['tacks']}  gybes {res['gybes']}  max heel {res['max_heel_deg']:.1f} deg  "
      f"real-time factor {res['real_time_factor']:.0f}")
    m = res["metrics"]
    p(f"  Eq.53 [{m['window_s'][0]:.0f}-{m['window_s'][1] if m['window_s'][1] else 0:.0f} s]: "
      f"MAS {m['MAS']:.3f} m/s (u_m {m['u_m']:.2f})  MAR {m['MAR']:.2f} deg  "
      f"MAI r/s {m['MAI_rudder']:.2f}/{m['MAI_sail']:.2f} deg  "
      f"MTV r/s {m['MTV_rudder']:.3f}/{m['MTV_sail']:.3f} deg")
    for leg in res["legs"]:
        zone = max(leg["mode_fraction"], key=leg["mode_fraction"].get)
        p(f"  leg {leg['from']}->{leg['to']} {zone:9s} {leg['duration_s']:6.1f} s  xte rms "
          f"{leg['xte_rms_m']:.2f} m max {leg['xte_max_m']:.1f} m  tacks {leg['tacks']} "
          f"gybes {leg['gybes']}")


def build_parser():
    ap = argparse.ArgumentParser(prog="python -m tools.run", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario YAML file (missions/*.yaml)")
    ap.add_argument("--in-process", action="store_true",
                    help="run simulator and autopilot in this process, no sockets (default: "
                         "the two processes over loopback UDP)")
    clock = ap.add_mutually_exclusive_group()
    clock.add_argument("--realtime", action="store_true", help="processes: real time")
    clock.add_argument("--speedup", type=float, default=None,
                       help="processes: simulation N times faster than real time")
    ap.add_argument("--controller", choices=CONTROLLERS + ARDUPILOT_CONTROLLERS, default=None,
                    help="controller (default: the scenario's, normally 'paper'); 'ardupilot' "
                         "and 'ardupilot-stock': ArduPilot Rover's SITL flies the yacht "
                         "(tuned or stock parameters, docs/ardupilot.md)")
    ap.add_argument("--ardupilot", default=None, metavar="PATH",
                    help="the ardurover SITL binary for the ardupilot controllers (default "
                         "$ARDUPILOT_SITL)")
    ap.add_argument("--ardupilot-param", action="append", default=[], metavar="NAME=VALUE",
                    help="ardupilot controllers: set an ArduPilot parameter on top of the "
                         "controller's parameter files (repeatable)")
    ap.add_argument("--seed", type=int, default=None, help="master seed (default: scenario's)")
    ap.add_argument("--max-time", type=float, default=None, help="time limit, s")
    ap.add_argument("--json", default=None, help="write the summary JSON here (and the time "
                    "series as CSV next to it)")
    ap.add_argument("--quiet", action="store_true", help="no progress, no summary")
    ap.add_argument("--board", choices=("link", "nmea", "ardupilot"), default="link",
                    help="processes: the autopilot's sensors from the vehicle link (default), "
                         "from the SITL's NMEA 0183 output, or the autopilot as a companion to "
                         "ArduPilot Rover's SITL (ardupilot; needs the binary) "
                         "(docs/real-boat.md)")
    return ap


def _name_value(text):
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise ValueError(f"expected NAME=VALUE, got {text!r}")
    return name.strip().upper(), float(value)


def main(argv=None):
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario)
    except (OSError, ScenarioError) as exc:
        ap.exit(2, f"error: {exc}\n")
    csv_path = None
    if args.json:
        csv_path = os.path.splitext(args.json)[0] + ".csv"
    show = not args.quiet and sys.stderr.isatty()
    if args.controller in ARDUPILOT_CONTROLLERS:
        from tools.ardupilot import ArduPilotNotFound, run_ardupilot
        if args.in_process or args.realtime or args.speedup:
            ap.exit(2, "error: the ardupilot controllers run lockstep through the two "
                       "processes only\n")
        try:
            params = dict(_name_value(p) for p in args.ardupilot_param)
        except ValueError as exc:
            ap.exit(2, f"error: --ardupilot-param: {exc}\n")
        try:
            res = run_ardupilot(sc, args.controller, args.seed, args.json, args.ardupilot,
                                progress=not args.quiet, max_time_s=args.max_time,
                                params=params)
        except ArduPilotNotFound as exc:
            ap.exit(2, f"error: {exc}\n")
        except (RuntimeError, OSError) as exc:
            ap.exit(1, f"error: {exc}\n")
    elif args.board == "ardupilot":
        from tools.ardupilot import ArduPilotNotFound
        from tools.companion import run_companion
        try:
            res = run_companion(sc, args.seed, args.json, args.ardupilot,
                                progress=not args.quiet, max_time_s=args.max_time)
        except ArduPilotNotFound as exc:
            ap.exit(2, f"error: {exc}\n")
        except (RuntimeError, OSError) as exc:
            ap.exit(1, f"error: {exc}\n")
    elif args.in_process:
        res = run_in_process(sc, args.controller, args.seed, csv_path, progress=show,
                             max_time_s=args.max_time)
    else:
        clock = "realtime" if args.realtime else ("speedup" if args.speedup else "lockstep")
        try:
            res = run_processes(sc, args.controller, args.seed, args.json, clock,
                                args.speedup or 10.0, progress=not args.quiet,
                                max_time_s=args.max_time, board=args.board)
        except (RuntimeError, OSError) as exc:
            ap.exit(1, f"error: {exc}\n")
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=2)
    if not args.quiet:
        print_summary(res)
    return 0 if res["mission_complete"] else 1


if __name__ == "__main__":
    sys.exit(main())
