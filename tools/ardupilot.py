"""ArduPilot Rover as a controller: the real firmware sails this project's yacht.

``python -m tools.run SCENARIO --controller ardupilot`` (tuned parameters) or
``--controller ardupilot-stock`` (ArduPilot's default gains) calls :func:`run_ardupilot`:

1. the SITL starts as ArduPilot's JSON physics backend (``python -m sitl --ardupilot-json
   --hold``: the scenario's plant, environment, seed and servos, the yacht moored at its initial
   state) on UDP 9002 + 10 N;
2. ``ardurover`` (found by ``--ardupilot PATH``, else ``$ARDUPILOT_SITL``) starts in a temporary
   working directory (it writes ``eeprom.bin`` and ``logs/`` there) as instance N, with the
   scenario's home and the parameter files of ``missions/ardupilot/``;
3. over MAVLink on its TCP port 5760 + 10 N: the scenario's mission is uploaded through the
   mission protocol, the vehicle is armed and switched to AUTO, then the backend is released
   (SIGUSR1): simulation time 0 is the moment ArduPilot starts sailing, as for every other
   controller;
4. at the last waypoint (or the time limit) everything started is stopped: ``ardurover`` by
   SIGKILL to its PID (it ignores SIGTERM while it waits for its physics), the backend by SIGTERM;
5. the run is scored from the backend's truth log with ``tools.run.summarise``, exactly as the
   other controllers are; the waypoint and leg times come from ArduPilot's MISSION_CURRENT and
   MISSION_ITEM_REACHED messages, mapped from its boot clock to simulation time.

Where the project's controllers report their own guidance events, ArduPilot's are read off the
truth: the leg zone is the leg's course against the scenario's mean wind (the project guidance's
default cones), a tack is the true wind crossing the bow and a gybe the stern (with a 15 deg
band either side). docs/ardupilot.md says more.

N is chosen per run (every port it implies is checked free), so runs do not collide.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import yaml

from tools.ardupilot_tables import comparison_markdown  # noqa: F401 (re-exported)
from tools.hil import ROOT, ManagedProcess, python_module

#: Environment variable naming the ardurover SITL binary.
ENV_VAR = "ARDUPILOT_SITL"
PARM_DIR = os.path.join(ROOT, "missions", "ardupilot")
BASE_PARM = os.path.join(PARM_DIR, "xj12.parm")
TUNED_PARM = os.path.join(PARM_DIR, "xj12-tuned.parm")
#: Controller name -> ArduPilot parameter files, loaded in this order (``--defaults``).
PARAMETER_SETS = {"ardupilot": (BASE_PARM, TUNED_PARM), "ardupilot-stock": (BASE_PARM,)}
CONTROLLERS = tuple(PARAMETER_SETS)
#: ArduPilot's SITL speed-up cap; far above what the lockstep reaches, so the exchange sets the
#: pace.
SPEEDUP = 1000
ROVER_MODE_AUTO = 10
MAV_CMD_NAV_WAYPOINT = 16
#: Telemetry stream rates requested from ArduPilot, Hz of its (simulated) clock: position (its
#: boot-clock timestamps date the mission events to 0.25 s) and the extended status
#: (MISSION_CURRENT); every other stream is stopped, since parsing them costs the runner's CPU.
STREAM_RATES_HZ = {"POSITION": 4, "EXTENDED_STATUS": 2}
#: A tack (gybe) is counted when the true wind angle goes from one board to the other through
#: the bow (stern), each board being entered by more than this band, rad.
BOARD_BAND = math.radians(15.0)


class ArduPilotNotFound(RuntimeError):
    """No ardurover binary where the caller or the environment said."""


def find_ardurover(path=None) -> str:
    """The ardurover binary: ``path``, else ``$ARDUPILOT_SITL``.

    Raises
    ------
    ArduPilotNotFound
        With what to do, when neither names an executable file.
    """
    candidate = path or os.environ.get(ENV_VAR)
    if not candidate:
        raise ArduPilotNotFound(
            "the ArduPilot Rover SITL binary is needed: pass --ardupilot PATH or set "
            f"{ENV_VAR}=PATH (build it from ArduPilot's source with ./waf configure --board "
            "sitl && ./waf rover; docs/ardupilot.md)")
    candidate = os.path.abspath(os.path.expanduser(candidate))
    if not (os.path.isfile(candidate) and os.access(candidate, os.X_OK)):
        where = "--ardupilot" if path else f"${ENV_VAR}"
        raise ArduPilotNotFound(f"{where} names {candidate}, which is not an executable file")
    return candidate


def instance_ports(n: int) -> dict:
    """The ports ardurover and the backend use as instance N (ArduPilot adds 10 N to each)."""
    return {"tcp": [5760 + 10 * n, 5762 + 10 * n, 5763 + 10 * n],
            "udp": [9002 + 10 * n, 9003 + 10 * n, 9005 + 10 * n, 5501 + 10 * n]}


def _free(kind, port):
    sock_type = socket.SOCK_STREAM if kind == "tcp" else socket.SOCK_DGRAM
    with socket.socket(socket.AF_INET, sock_type) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def free_instance(low=20, high=250, rng=random) -> int:
    """An instance number N whose every port is free now (tried in random order). ardurover
    keeps N in a byte: N < 256."""
    candidates = list(range(low, high))
    rng.shuffle(candidates)
    for n in candidates:
        ports = instance_ports(n)
        if all(_free(kind, p) for kind in ("tcp", "udp") for p in ports[kind]):
            return n
    raise RuntimeError(f"no ArduPilot instance in {low}-{high} has all its ports free")


def scenario_document(sc) -> dict:
    """The simulation part of a Scenario as a scenario YAML document (what ``python -m sitl
    --scenario`` reads), so a scenario built in memory (a campaign's) reaches the backend whole."""
    x, y, phi, psi, u, v, p, r = sc.initial_state
    return {
        "name": sc.name, "home": {"lat_deg": sc.home_lat_deg, "lon_deg": sc.home_lon_deg},
        "waypoints": [list(w) for w in sc.waypoints], "set_speed_mps": sc.set_speed_mps,
        "acceptance_radius_m": sc.acceptance_radius_m,
        "initial_state": {"north_m": x, "east_m": y, "heel_deg": math.degrees(phi),
                          "heading_deg": math.degrees(psi), "surge_mps": u, "sway_mps": v,
                          "roll_rate_dps": math.degrees(p), "yaw_rate_dps": math.degrees(r),
                          "sheet_deg": sc.initial_sheet_deg},
        "environment": sc.environment, "sensors": sc.sensors,
        "simulation": {"physics_dt_s": sc.physics_dt_s, "control_rate_hz": sc.control_rate_hz,
                       "max_time_s": sc.max_time_s, "seed": sc.seed},
    }


class ArduRover:
    """An ardurover SITL process in its own temporary working directory; :meth:`stop` kills it
    by PID (SIGKILL: it ignores SIGTERM while it waits for its physics) and removes the
    directory."""

    def __init__(self, binary, instance, home_lat, home_lon, heading_deg, parm_files, log_path,
                 speedup=SPEEDUP):
        self.instance = instance
        self.workdir = tempfile.mkdtemp(prefix="ardurover-")
        self.log_path = log_path
        self.argv = [binary, "--synthetic-clock", "--wipe", "-I", str(instance),
                     "--model", "JSON:127.0.0.1", "--speedup", str(speedup),
                     "--home", f"{home_lat:.9f},{home_lon:.9f},0,{heading_deg % 360.0:.1f}",
                     "--defaults", ",".join(os.path.abspath(p) for p in parm_files)]
        self._log = open(log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(self.argv, cwd=self.workdir, stdout=self._log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)

    @property
    def pid(self):
        return self.proc.pid

    @property
    def mavlink_port(self):
        return 5760 + 10 * self.instance

    def alive(self):
        return self.proc.poll() is None

    def stop(self):
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.proc.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(10.0)
        if not self._log.closed:
            self._log.close()
        shutil.rmtree(self.workdir, ignore_errors=True)
        return self.proc.returncode

    def output(self):
        try:
            with open(self.log_path, encoding="utf-8", errors="replace") as fh:
                return fh.read()
        except OSError:
            return ""


def _cpu_seconds(pid):
    """User + system CPU time of a running process, s (None when unreadable)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _wait_output(proc, text, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if text in proc.output():
            return True
        if not proc.alive():
            return False
        time.sleep(0.05)
    return False


def _connect(port, timeout_s, rover):
    from pymavlink import mavutil
    end = time.monotonic() + timeout_s
    while True:
        try:
            return mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255,
                                              source_component=190, autoreconnect=False,
                                              retries=0)
        except OSError:
            if time.monotonic() > end or not rover.alive():
                raise RuntimeError(f"ardurover's MAVLink port {port} did not open:\n"
                                   + rover.output()[-2000:]) from None
            time.sleep(0.1)


class Telemetry:
    """What the runner keeps of ArduPilot's messages: its boot clock, the mission's progress
    (target item changes and items reached, each stamped with the boot clock), the status
    texts."""

    def __init__(self, conn, progress=False):
        self.conn = conn
        self.progress = progress
        self.boot_ms = None
        self.armed = False
        self.mode = None
        self.current = []          # (boot_s, seq)
        self.reached = []          # (boot_s, seq)
        self.texts = []            # (boot_s, text)

    def pump(self, timeout_s=0.1):
        """Read what has arrived (waiting up to ``timeout_s`` for the first message)."""
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s)
        while msg is not None:
            self._take(msg)
            msg = self.conn.recv_match(blocking=False)

    def _take(self, msg):
        kind = msg.get_type()
        if msg.get_srcSystem() != 1:
            return
        t = getattr(msg, "time_boot_ms", None)
        if t is not None:
            self.boot_ms = t
        boot_s = None if self.boot_ms is None else self.boot_ms / 1000.0
        if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
            self.armed = bool(msg.base_mode & 128)
            self.mode = msg.custom_mode
        elif kind == "MISSION_CURRENT":
            if not self.current or self.current[-1][1] != msg.seq:
                self.current.append((boot_s, msg.seq))
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.append((boot_s, msg.seq))
        elif kind == "STATUSTEXT":
            repeated = bool(self.texts) and self.texts[-1][1] == msg.text
            self.texts.append((boot_s, msg.text))
            if self.progress and not repeated:
                sys.stderr.write(f"  ardupilot: {msg.text}\n")


def _upload(client, items, telemetry, timeout_s):
    """Upload the mission, again while ArduPilot refuses it (it answers NO_SPACE until its
    mission storage is initialised, a few seconds of its clock after the first heartbeat)."""
    from mavlink_bridge.mission_protocol import MissionRefused
    end = time.monotonic() + timeout_s
    while True:
        try:
            client.upload(items)
            return
        except MissionRefused:
            if time.monotonic() > end:
                raise
            telemetry.pump(0.5)


def _command_until(telemetry, send, done, timeout_s, what, rover, interval_s=1.0):
    end = time.monotonic() + timeout_s
    next_send = 0.0
    while not done():
        now = time.monotonic()
        if now > end or not rover.alive():
            recent = list(dict.fromkeys(t for _, t in reversed(telemetry.texts)))[:8]
            texts = "; ".join(reversed(recent))
            raise RuntimeError(f"ArduPilot did not {what} within {timeout_s:.0f} s "
                               f"(last messages: {texts})")
        if now >= next_send:
            send()
            next_send = now + interval_s
        telemetry.pump(0.05)


def count_board_changes(t, heading, wind_from, leg):
    """Tacks and gybes read off the truth: (time, leg, "tack" | "gybe") each time the boat goes
    from one board to the other, a board being a true wind angle (wind FROM minus heading)
    between ``BOARD_BAND`` and 180 deg - ``BOARD_BAND`` on one side. The change is a tack when the
    angle went through the bow (0), a gybe when it went through the stern (180 deg)."""
    events = []
    board = 0
    last = None                  # the last angle seen outside the band, rad
    for ti, h, w, lg in zip(t, heading, wind_from, leg):
        a = math.remainder(w - h, 2 * math.pi)
        inside = BOARD_BAND < abs(a) < math.pi - BOARD_BAND
        side = (1 if a > 0 else -1) if inside else 0
        if side and board and side != board:
            events.append((ti, lg, "tack" if abs(last) < math.pi / 2 else "gybe"))
        if side:
            board = side
        last = a
    return events


class TruthSeries:
    """The scoring columns of an ArduPilot run (``tools.run.TimeSeries.KEEP``) from the truth
    log, with the legs from ArduPilot's mission progress; also writes the time-series CSV."""

    def __init__(self, sc, truth_csv, leg_at, csv_path=None):
        from autopilot.guidance import GuidanceParams, classify_leg_zone, true_wind_toward
        from tools.metrics import cross_track_error
        from tools.run import COLUMNS, TimeSeries, _read_csv

        rows = _read_csv(truth_csv)
        gp = GuidanceParams()
        wind = (sc.environment or {}).get("wind") or {}
        toward = true_wind_toward(math.radians(float(wind.get("from_deg", 180.0))))
        wps = sc.waypoints
        zones = [classify_leg_zone(math.atan2(b[1] - a[1], b[0] - a[0]), toward,
                                   gp.no_go_angle, gp.dead_run_angle)
                 for a, b in zip(wps, wps[1:])]
        self.cols = {k: [] for k in TimeSeries.KEEP}
        self.max_heel = 0.0
        heading, wind_from = [], []
        fh = open(csv_path, "w", newline="", encoding="utf-8") if csv_path else None
        import csv
        writer = csv.writer(fh) if fh else None
        if writer:
            writer.writerow(COLUMNS)
        for r in rows:
            t = float(r["t"])
            leg = leg_at(t)
            north, east, heel = float(r["north"]), float(r["east"]), float(r["heel"])
            sheet_cmd, sail = float(r["sheet_cmd"]), float(r["sail_angle"])
            # The boom angle the commanded sheet gives: the sail inside the commanded sheet.
            sail_cmd = math.copysign(min(sheet_cmd, abs(sail)), sail)
            for k, v in (("t", t), ("north", north), ("east", east), ("heel", heel),
                         ("surge", float(r["surge"])), ("rudder_cmd", float(r["rudder_cmd"])),
                         ("sail_angle_cmd", sail_cmd), ("zone", zones[leg]), ("leg", leg)):
                self.cols[k].append(v)
            heading.append(float(r["heading"]))
            wind_from.append(float(r["wind_from"]))
            self.max_heel = max(self.max_heel, abs(heel))
            if writer:
                xte = float(cross_track_error(north, east, wps[leg], wps[leg + 1]))
                row = {c: r.get(c, "nan") for c in COLUMNS}
                row.update(sail_angle_cmd=f"{sail_cmd:.6g}", zone=zones[leg], leg=leg,
                           xte_true=f"{xte:.6g}", set_speed=sc.set_speed_mps, failsafe=0,
                           sheet=r["sheet"], rudder=r["rudder"])
                writer.writerow([row[c] for c in COLUMNS])
        if fh:
            fh.close()
        self.board_events = count_board_changes(self.cols["t"], heading, wind_from,
                                                self.cols["leg"])


def start_backend_and_rover(binary, sc, instance, seed, max_time, parm_files, files, started,
                            speedup=SPEEDUP):
    """Start the JSON backend (held: the yacht moored) and ardurover as instance N, and connect
    to ardurover's first MAVLink port (it starts its firmware only then).

    ``files`` names ``scenario``, ``truth``, ``sitl_stats``, ``sitl_out``, ``ardurover_out`` and
    ``tlog``; ``started`` receives ``backend``, ``rover`` and ``conn`` as each comes up, so the
    caller stops whatever started even when a later step fails.

    Raises
    ------
    RuntimeError
        A process did not start or ardurover sent no heartbeat.
    """
    backend = started["backend"] = ManagedProcess("sitl", python_module(
        "sitl", "--ardupilot-json", "--hold", "-I", instance, "--scenario", files["scenario"],
        "--seed", seed, "--truth", files["truth"], "--max-time", max_time,
        "--stats", files["sitl_stats"], "--ardupilot-parm", BASE_PARM), files["sitl_out"])
    if not _wait_output(backend, "waiting for ArduPilot", 30.0):
        raise RuntimeError("the JSON backend did not start:\n" + backend.output()[-2000:])
    heading = math.degrees(sc.initial_state[3])
    rover = started["rover"] = ArduRover(binary, instance, sc.home_lat_deg, sc.home_lon_deg,
                                         heading, parm_files, files["ardurover_out"],
                                         speedup=speedup)
    if not _wait_output(rover, "Waiting for connection", 30.0):
        raise RuntimeError("ardurover did not start:\n" + rover.output()[-2000:])
    conn = started["conn"] = _connect(rover.mavlink_port, 30.0, rover)
    conn.setup_logfile(files["tlog"])
    if conn.wait_heartbeat(timeout=60) is None:
        raise RuntimeError("ardurover sent no heartbeat within 60 s:\n" + rover.output()[-2000:])
    return conn


def run_ardupilot(scenario, controller="ardupilot", seed=None, json_path=None, ardupilot=None,
                  progress=False, max_time_s=None, workdir=None, wall_timeout_s=None,
                  params=None):
    """Sail a scenario with ArduPilot Rover flying the SITL through the JSON backend.

    Parameters
    ----------
    scenario : tools.scenario.Scenario
    controller : str
        ``"ardupilot"`` (the tuned parameters) or ``"ardupilot-stock"`` (ArduPilot's defaults).
    ardupilot : str or None
        The ardurover binary (default ``$ARDUPILOT_SITL``).
    wall_timeout_s : float or None
        Wall-clock limit of the sailing, s (default: max time / 10, at least 60 s).
    params : dict or None
        ArduPilot parameters set on top of the controller's files (``{NAME: value}``), written
        to ``params.parm`` in the run's directory and loaded last.

    Returns
    -------
    dict
        The summary of ``tools.run.summarise`` plus ``logs``, ``processes`` (exit codes, the
        backend's statistics with its real-time factor) and ``ardupilot`` (parameter files,
        instance, status texts).

    Raises
    ------
    ArduPilotNotFound, RuntimeError
    """
    from pymavlink import mavutil

    from mavlink_bridge.mission_protocol import MissionClient
    from tools.mission import load_mission_file
    from tools.run import summarise
    from tools.scenario import export_waypoints

    if controller not in PARAMETER_SETS:
        raise ValueError(f"unknown ArduPilot controller {controller!r}; one of {CONTROLLERS}")
    binary = find_ardurover(ardupilot)
    sc = scenario
    seed = sc.seed if seed is None else int(seed)
    max_time = sc.max_time_s if max_time_s is None else float(max_time_s)
    if wall_timeout_s is None:
        wall_timeout_s = max(60.0, max_time / 10.0)
    if workdir is None:
        base = os.path.splitext(json_path)[0] if json_path else os.path.join("runs", sc.name)
        workdir = base + "_run"
    os.makedirs(workdir, exist_ok=True)
    files = {k: os.path.join(workdir, v) for k, v in (
        ("truth", "truth.csv"), ("tlog", "gcs.tlog"), ("sitl_stats", "sitl_stats.json"),
        ("mission", "mission.waypoints"), ("scenario", "scenario.yaml"),
        ("sitl_out", "sitl.out"), ("ardurover_out", "ardurover.out"))}
    with open(files["scenario"], "w", encoding="utf-8") as fh:
        yaml.safe_dump(scenario_document(sc), fh, sort_keys=False)
    export_waypoints(sc, files["mission"])
    loaded = load_mission_file(files["mission"])
    first_wp_seq = next(i for i, it in enumerate(loaded.items) if it.command == MAV_CMD_NAV_WAYPOINT
                        and i > 0)
    last_seq = len(loaded.items) - 1
    parm_files = PARAMETER_SETS[controller]
    if params:
        files["params"] = os.path.join(workdir, "params.parm")
        with open(files["params"], "w", encoding="utf-8") as fh:
            fh.write("# set on the command line (tools.run --ardupilot-param)\n")
            for name, value in params.items():
                fh.write(f"{str(name).upper()} {float(value):g}\n")
        parm_files = (*parm_files, files["params"])
    instance = free_instance()
    backend = rover = conn = None
    telemetry = None
    complete = False
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    sail_wall0 = None
    try:
        started = {}
        try:
            start_backend_and_rover(binary, sc, instance, seed, max_time, parm_files, files,
                                    started)
        finally:
            backend, rover, conn = (started.get(k) for k in ("backend", "rover", "conn"))
        conn.mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_ALL, 0, 0)
        for name, rate in STREAM_RATES_HZ.items():
            conn.mav.request_data_stream_send(1, 1, getattr(mavutil.mavlink,
                                                            f"MAV_DATA_STREAM_{name}"), rate, 1)
        telemetry = Telemetry(conn, progress)
        client = MissionClient(conn, 1, 1)
        _upload(client, loaded.items, telemetry, 60.0)
        _command_until(telemetry, lambda: conn.mav.command_long_send(
            1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
            lambda: telemetry.armed, 120.0, "arm", rover)
        _command_until(telemetry, lambda: conn.mav.set_mode_send(
            1, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ROVER_MODE_AUTO),
            lambda: telemetry.mode == ROVER_MODE_AUTO, 30.0, "enter AUTO", rover)
        os.kill(backend.pid, signal.SIGUSR1)       # the plant starts: simulation t = 0
        sail_wall0 = time.perf_counter()
        cpu_at_release = {"ardurover": _cpu_seconds(rover.pid), "sitl": _cpu_seconds(backend.pid)}
        while True:
            telemetry.pump(0.2)
            if any(seq == last_seq for _, seq in telemetry.reached):
                complete = True
                break
            if not backend.alive():
                break                                # the time limit
            if not rover.alive():
                raise RuntimeError("ardurover exited:\n" + rover.output()[-2000:])
            if time.perf_counter() - sail_wall0 > wall_timeout_s:
                raise TimeoutError(f"wall time limit of {wall_timeout_s:g} s exceeded")
        cpu = {name: _cpu_seconds(p.pid) for name, p in (("ardurover", rover),
                                                          ("sitl", backend))}
        sail_wall = time.perf_counter() - sail_wall0
    finally:
        codes = {}
        if rover is not None:
            codes["ardurover"] = rover.stop()
        if backend is not None:
            codes["sitl"] = backend.stop()
        if conn is not None:
            conn.close()
    wall = sail_wall
    try:
        with open(files["sitl_stats"], encoding="utf-8") as fh:
            stats = json.load(fh)
    except (OSError, ValueError):
        raise RuntimeError("the JSON backend wrote no statistics:\n"
                           + backend.output()[-2000:]) from None
    release = stats.get("release_timestamp_s") or 0.0

    def sim_time(boot_s):
        return None if boot_s is None else boot_s - release

    changes = [(sim_time(b), seq) for b, seq in telemetry.current if b is not None]
    n_legs = len(sc.waypoints) - 1

    def leg_at(t):
        """Leg i runs to waypoint i + 1; ArduPilot's approach to W1 counts as leg 0."""
        seq = first_wp_seq
        for tc, s in changes:
            if tc <= t + 1e-9:
                seq = s
            else:
                break
        return min(max(seq - first_wp_seq - 1, 0), n_legs - 1)

    csv_path = os.path.splitext(json_path)[0] + ".csv" if json_path else None
    series = TruthSeries(sc, files["truth"], leg_at, csv_path)
    events = []
    complete_time = None
    first_waypoint_s = None
    for b, seq in telemetry.reached:
        t = sim_time(b)
        if t is None or t < 0 or seq < first_wp_seq:
            continue
        k = seq - first_wp_seq
        if k == 0:
            # W1 is where the project's guidance starts its first leg, never "reached"; ArduPilot
            # sails to it first. Kept apart so the waypoint lists compare.
            first_waypoint_s = t
            continue
        events.append((t, k - 1, f"waypoint_reached:{k}"))
        if seq == last_seq and complete:
            complete_time = t
    events += series.board_events
    events.sort(key=lambda e: e[0])
    sim_end = series.cols["t"][-1] if series.cols["t"] else 0.0
    res = summarise(sc, controller, seed, series, events, complete_time, sim_end, wall, csv_path)
    # The real-time factor of the sailing (from the release to the end), as for the others.
    res["real_time_factor"] = sim_end / sail_wall if sail_wall > 0 else None
    res["cpu_s"] = {**cpu, "sitl": stats.get("cpu_s"), "runner": time.process_time() - cpu0}
    # CPU time of the sailing alone (release to end; start-up, mooring and arming excluded).
    res["sail_cpu_s"] = {name: (None if end is None or cpu_at_release[name] is None
                                else end - cpu_at_release[name])
                         for name, end in (("ardurover", cpu["ardurover"]),
                                           ("sitl", stats.get("cpu_s")))}
    res["logs"] = {k: os.path.relpath(v, os.path.dirname(os.path.abspath(json_path))
                                      if json_path else ".") for k, v in files.items()}
    res["clock"] = "lockstep"
    res["processes"] = {"exit_codes": codes, "sitl_stats": stats}
    res["ardupilot"] = {"parameter_files": [os.path.relpath(p, ROOT) for p in parm_files],
                        "params": dict(params or {}),
                        "instance": instance, "first_waypoint_s": first_waypoint_s,
                        "status_texts": [{"t": sim_time(b), "text": x}
                                         for b, x in telemetry.texts]}
    return res


# ------------------------------------------------------------------------------------------
# the comparison tables of docs/ardupilot.md
# ------------------------------------------------------------------------------------------
def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(prog="python -m tools.ardupilot",
                                 description="The comparison tables of docs/ardupilot.md from a "
                                             "campaign directory (tools.campaign).")
    ap.add_argument("command", choices=["table"])
    ap.add_argument("campaign_dirs", nargs="+",
                    help="campaign directories; a run (scenario, controller, seed) of a later "
                         "one replaces the same run of an earlier one")
    args = ap.parse_args(argv)
    from tools.campaign import read_table
    runs = {}
    for d in args.campaign_dirs:
        for r in read_table(d).to_pylist():
            runs[(r["scenario"], r["controller"], r["seed"])] = r
    print(comparison_markdown(list(runs.values())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
