"""Companion mode in the loop: this autopilot on ``--board ardupilot:`` flying ArduPilot Rover's
SITL, which flies this project's yacht through the JSON backend
(docs/real-boat.md#companion-mode-in-the-loop).

``python -m tools.run SCENARIO --board ardupilot`` calls :func:`run_companion`:

1. the JSON backend (``python -m sitl --ardupilot-json --hold``) and ``ardurover`` start as for
   ``--controller ardupilot`` (``tools/ardupilot.py``: instance N, temporary directory, the
   yacht's parameter file ``missions/ardupilot/xj12.parm``), ardurover at ``--speedup
   COMPANION_SPEEDUP``;
2. this runner takes ardurover's first MAVLink port (TCP 5760 + 10 N), as the user's ground
   station would, and waits for the EKF to use the GPS;
3. the autopilot starts as a companion on ardurover's second port (TCP 5762 + 10 N) with
   ``--follow-board-clock``; the scenario's mission goes to the autopilot's own ground-station
   link (upload, arm, start), as in ``tools.run``; the autopilot switches the board to MANUAL,
   arms it and steers and sheets it by RC override; once the board is armed in MANUAL the
   backend is released: simulation time 0;
4. at the autopilot's "mission complete" (or the time limit) everything started is stopped;
5. the run is scored as an ArduPilot run is (``tools.ardupilot.TruthSeries`` on the backend's
   truth; tacks and gybes read off the truth), with the legs and waypoint times from the
   autopilot's own log, mapped from the board's boot clock to simulation time.
"""
from __future__ import annotations

import collections
import contextlib
import json
import os
import signal
import time

import yaml

from tools.ardupilot import (BASE_PARM, TruthSeries, find_ardurover, free_instance,
                             scenario_document, start_backend_and_rover)
from tools.hil import ManagedProcess, free_udp_port, python_module

#: ardurover's speed-up for companion runs: the lockstep with the backend would run faster,
#: but the companion's commands come over MAVLink and must keep up (each control period of
#: board time is one autopilot step).
COMPANION_SPEEDUP = 5
#: Rover's MANUAL mode.
ROVER_MANUAL = 0
#: COMPONENT_ARM_DISARM param2 that skips the pre-arm checks (the autopilot's own).
ARM_FORCE = 21196.0


def run_companion(scenario, seed=None, json_path=None, ardupilot=None, progress=False,
                  max_time_s=None, workdir=None, wall_timeout_s=None, speedup=COMPANION_SPEEDUP):
    """Sail a scenario with the autopilot in companion mode on ArduPilot Rover's SITL.

    Returns
    -------
    dict
        The summary of ``tools.run.summarise`` (controller ``"paper"``) plus ``board``
        (``"ardupilot"``), ``logs``, ``processes`` (exit codes, the backend's and the
        autopilot's statistics) and ``ardupilot`` (instance, status texts).

    Raises
    ------
    tools.ardupilot.ArduPilotNotFound, RuntimeError
    """
    from pymavlink import mavutil

    from mavlink_bridge.dialect import sailboat as mavlink
    from mavlink_bridge.mission_client import MissionClient
    from tools.ardupilot import Telemetry
    from tools.mission import load_mission_file
    from tools.run import _read_csv, summarise
    from tools.scenario import export_waypoints

    binary = find_ardurover(ardupilot)
    sc = scenario
    seed = sc.seed if seed is None else int(seed)
    max_time = sc.max_time_s if max_time_s is None else float(max_time_s)
    if wall_timeout_s is None:
        wall_timeout_s = max(120.0, 3.0 * max_time / speedup)
    if workdir is None:
        base = os.path.splitext(json_path)[0] if json_path else os.path.join("runs", sc.name)
        workdir = base + "_run"
    os.makedirs(workdir, exist_ok=True)
    files = {k: os.path.join(workdir, v) for k, v in (
        ("truth", "truth.csv"), ("sitl_stats", "sitl_stats.json"), ("scenario", "scenario.yaml"),
        ("mission", "mission.waypoints"), ("sitl_out", "sitl.out"),
        ("ardurover_out", "ardurover.out"), ("autopilot_out", "autopilot.out"),
        ("autopilot_log", "autopilot.csv"), ("stats", "loop_stats.json"),
        ("tlog", "board_gcs.tlog"))}
    state_dir = os.path.join(workdir, "state")
    if os.path.isdir(state_dir):
        for f in os.listdir(state_dir):
            os.remove(os.path.join(state_dir, f))
    with open(files["scenario"], "w", encoding="utf-8") as fh:
        yaml.safe_dump(scenario_document(sc), fh, sort_keys=False)
    export_waypoints(sc, files["mission"])
    loaded = load_mission_file(files["mission"])
    first_wp_seq = next(i for i, it in enumerate(loaded.items)
                        if i > 0 and it.command == mavlink.MAV_CMD_NAV_WAYPOINT)
    instance = free_instance()
    backend = rover = conn = ap = gcs = None
    complete = False
    wall0 = time.perf_counter()
    sail_wall0 = None
    telemetry = None
    try:
        started = {}
        try:                                   # the runner is the user's ground station
            start_backend_and_rover(binary, sc, instance, seed, max_time, (BASE_PARM,), files,
                                    started, speedup=speedup)
        finally:
            backend, rover, conn = (started.get(k) for k in ("backend", "rover", "conn"))
        conn.mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_ALL, 0, 0)
        conn.mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_EXTENDED_STATUS,
                                          1, 1)
        telemetry = Telemetry(conn, progress)
        _pump_until(telemetry, lambda: any("using GPS" in t for _, t in telemetry.texts), 120.0,
                    "use the GPS (EKF)", rover)
        gport = free_udp_port()
        ap = ManagedProcess("autopilot", python_module(
            "autopilot", "--board", f"ardupilot:tcp:127.0.0.1:{rover.mavlink_port + 2}",
            "--follow-board-clock", "--gcs", f"udpout:127.0.0.1:{gport}", "--state-dir",
            state_dir, "--log", files["autopilot_log"], "--stats", files["stats"],
            "--speed", sc.set_speed_mps, "--home", f"{sc.home_lat_deg},{sc.home_lon_deg}",
            "--rate", sc.control_rate_hz), files["autopilot_out"])
        gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gport}", source_system=254,
                                         source_component=190)
        if gcs.wait_heartbeat(timeout=90) is None:
            raise RuntimeError("the companion sent no heartbeat within 90 s:\n" + ap.output())
        client = MissionClient(gcs, gcs.target_system, 1)
        client.upload(loaded.items)
        client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, ARM_FORCE)
        client.start()
        _pump_until(telemetry, lambda: telemetry.armed and telemetry.mode == ROVER_MANUAL, 60.0,
                    "arm in MANUAL for the companion", rover,
                    extra=lambda: _drain(gcs) or not ap.alive())
        if not ap.alive():
            raise RuntimeError("the autopilot exited:\n" + ap.output()[-2000:])
        os.kill(backend.pid, signal.SIGUSR1)       # the yacht sails: simulation t = 0
        sail_wall0 = time.perf_counter()
        while True:
            telemetry.pump(0.05)
            msg = gcs.recv_match(type=["STATUSTEXT"], blocking=True, timeout=0.2)
            while msg is not None:
                if progress:
                    print(f"  autopilot: {msg.text}", flush=True)
                if msg.text.startswith("mission complete"):
                    complete = True
                msg = gcs.recv_match(type=["STATUSTEXT"], blocking=False)
            if complete or not backend.alive():
                break
            if not rover.alive():
                raise RuntimeError("ardurover exited:\n" + rover.output()[-2000:])
            if not ap.alive():
                raise RuntimeError("the autopilot exited:\n" + ap.output()[-2000:])
            if time.perf_counter() - sail_wall0 > wall_timeout_s:
                raise TimeoutError(f"wall time limit of {wall_timeout_s:g} s exceeded")
        sail_wall = time.perf_counter() - sail_wall0
    finally:
        codes = {}
        if ap is not None:
            codes["autopilot"] = ap.stop()
        if rover is not None:
            codes["ardurover"] = rover.stop()
        if backend is not None:
            codes["sitl"] = backend.stop()
        for c in (conn, gcs):
            if c is not None:
                c.close()
    with open(files["sitl_stats"], encoding="utf-8") as fh:
        stats = json.load(fh)
    release = stats.get("release_timestamp_s") or 0.0
    aplog = [r for r in _read_csv(files["autopilot_log"]) if float(r["t"]) >= release]
    legs = [(float(r["t"]) - release, max(int(r["leg"]), 0)) for r in aplog]
    n_legs = len(sc.waypoints) - 1

    def leg_at(t):
        leg = 0
        for tl, lg in legs:              # the autopilot's leg at the last step at or before t
            if tl > t + 1e-9:
                break
            leg = lg
        return min(leg, n_legs - 1)

    csv_path = os.path.splitext(json_path)[0] + ".csv" if json_path else None
    series = TruthSeries(sc, files["truth"], _stepper(legs, n_legs), csv_path)
    events, complete_time = [], None
    for r in aplog:
        t = float(r["t"]) - release
        for ev in filter(None, r["events"].split(";")):
            if ev.startswith("waypoint_reached:"):
                events.append((t, leg_at(t), f"waypoint_reached:"
                                              f"{int(ev.split(':', 1)[1]) - first_wp_seq}"))
            elif ev == "mission_complete" and complete_time is None:
                complete_time = t
    events += series.board_events
    events.sort(key=lambda e: e[0])
    sim_end = series.cols["t"][-1] if series.cols["t"] else 0.0
    res = summarise(sc, "paper", seed, series, events, complete_time if complete else None,
                    sim_end, sail_wall, csv_path)
    res["board"] = "ardupilot"
    res["clock"] = "board"
    res["logs"] = {k: os.path.relpath(v, os.path.dirname(os.path.abspath(json_path))
                                      if json_path else ".") for k, v in files.items()}
    res["processes"] = {"exit_codes": codes, "sitl_stats": stats,
                        "wall_time_s": time.perf_counter() - wall0}
    # The autopilot's statistics are optional: a process that was killed wrote none.
    with contextlib.suppress(OSError, ValueError), open(files["stats"], encoding="utf-8") as fh:
        res["processes"]["stats"] = json.load(fh)
    res["ardupilot"] = {"instance": instance, "speedup": speedup,
                        "status_texts": [{"t": None if b is None else b - release, "text": x}
                                         for b, x in telemetry.texts]}
    return res


def _stepper(legs, n_legs):
    """leg_at(t) over the autopilot's (time, leg) rows, for times in increasing order."""
    state = {"i": 0, "leg": 0}

    def leg_at(t):
        i = state["i"]
        while i < len(legs) and legs[i][0] <= t + 1e-9:
            state["leg"] = legs[i][1]
            i += 1
        state["i"] = i
        return min(state["leg"], n_legs - 1)

    return leg_at


def _drain(conn):
    """Read and drop every message waiting on ``conn``; returns None (used in an ``or``)."""
    collections.deque(iter(lambda: conn.recv_match(blocking=False), None), maxlen=0)


def _pump_until(telemetry, done, timeout_s, what, rover, extra=None):
    end = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > end or not rover.alive() or (extra is not None and extra()):
            texts = "; ".join(t for _, t in telemetry.texts[-8:])
            raise RuntimeError(f"ArduPilot did not {what} within {timeout_s:.0f} s "
                               f"(last messages: {texts})")
        telemetry.pump(0.1)
        if extra is not None:
            extra()
