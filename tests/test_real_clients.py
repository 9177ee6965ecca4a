"""Real ground-station clients against the running stack (issue 5, "Tests with real clients").

The SITL (``python -m sitl``, speed-up) and the autopilot (``python -m autopilot``) run as
processes on loopback UDP; real clients from PyPI connect to the autopilot's GCS link:

- MAVProxy 1.8.75, driven through its console (stdin): connect, ``wp load``, ``wp list``,
  ``wp save``, ``param fetch`` / ``show`` / ``set``, ``arm throttle``, ``mode AUTO``; the boat
  then sails the mission. A pymavlink observer on a second GCS link reads the parameter back
  from the vehicle and sees ``MISSION_ITEM_REACHED``.
- MAVSDK 4.x (the native binding, ``mavsdk``), in a child process (this file run as a script):
  discovery, ``MissionRaw`` import of a QGroundControl ``.plan``, upload, download and compare,
  parameters, arm, start, mission progress to the end, telemetry position and heading.

Each test is skipped only when its client cannot be imported; see ``docs/real-clients.md`` for the
installation (MAVProxy without its GUI dependencies) and the sessions these tests run.
Speed-up 20: the autopilot's ground-station side runs on the wall clock (timeouts, telemetry
rates), the boat 20 times faster, so a leg of 600 m takes about 8 s.
"""
import contextlib
import dataclasses
import importlib.util
import json
import math
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECT_YAML = os.path.join(ROOT, "missions", "paper_rectangle.yaml")
RECT_WAYPOINTS = os.path.join(ROOT, "missions", "paper_rectangle.waypoints")
HOME_LAT_DEG, HOME_LON_DEG = 38.87, 121.53     # the scenario's home
HOME = f"{HOME_LAT_DEG},{HOME_LON_DEG}"
SPEEDUP = 20                                   # simulation time / wall time
PARAM_NAME = "ILOS_DELTA"                      # a REAL32 parameter, default 15
PARAM_DEFAULT, PARAM_NEW = 15.0, 20.0
MAVSDK_RESULT_TIMEOUT_S = 60.0                 # wall time for the whole MAVSDK session
POSITION_RATE_HZ = 20.0                        # MAVSDK's position rate request, Hz
# The protocol keeps positions at 1e-7 deg (the file has 8 decimals): MAVProxy's `wp list`
# (10 decimals) must match to that; `wp save` writes 6 decimals (pymavlink's "%f").
LATLON_TOLERANCE_DEG = 1.01e-7
SAVED_TOLERANCE_DEG = 0.5e-6 + LATLON_TOLERANCE_DEG
# A `wp list` line: "16 3 38.8700000000 121.5369136000 0.000000 p1=0.0 ... cur=0 auto=1".
_NUM = r"(-?[\d.]+(?:e[-+]?\d+)?)"
LIST_LINE = re.compile(rf"\b(\d+) (\d+) {_NUM} {_NUM} {_NUM} p1={_NUM} p2={_NUM} p3={_NUM} "
                       rf"p4={_NUM} cur=(\d) auto=(\d)")


# ---------------------------------------------------------------------------------------------
# The stack: SITL + autopilot
# ---------------------------------------------------------------------------------------------
def _start_stack(processes, tmp_path, gcs_ports):
    """Start the autopilot (fresh state, no mission, disarmed in HOLD) with one ``udpout`` GCS
    link per port, and the SITL at ``SPEEDUP``; return the autopilot's ManagedProcess once its
    navigation is valid."""
    from tools.hil import free_udp_port, python_module, wait_for

    vehicle_port = free_udp_port()
    gcs = []
    for port in gcs_ports:
        gcs += ["--gcs", f"udpout:127.0.0.1:{port}"]
    ap = processes("autopilot", python_module(
        "autopilot", "--vehicle", f"udpout:127.0.0.1:{vehicle_port}", *gcs,
        "--state-dir", str(tmp_path / "ap_state"), "--home", HOME))
    sitl = processes("sitl", python_module(
        "sitl", "--scenario", RECT_YAML, "--speedup", SPEEDUP,
        "--vehicle", f"udpin:127.0.0.1:{vehicle_port}", "--max-time", 2400))
    assert wait_for(lambda: "failsafe cleared" in ap.output() or not ap.alive(), 30), \
        ap.output() + sitl.output()
    assert ap.alive() and sitl.alive(), ap.output() + sitl.output()
    return ap


# ---------------------------------------------------------------------------------------------
# A console client driven through stdin (MAVProxy)
# ---------------------------------------------------------------------------------------------
class ConsoleClient:
    """A console program fed commands on stdin, its output collected line by line (with the
    wall time since start) by a reader thread. ``stop`` leaves no process behind: it closes
    stdin (MAVProxy exits on EOF), then SIGTERM and SIGKILL to the process group."""

    def __init__(self, argv, log_path, cwd, env):
        self.t0 = time.monotonic()
        self.lines = []
        self._lock = threading.Lock()
        self._log = open(log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=cwd,
                                     env=env, start_new_session=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _record(self, text):
        entry = f"[{time.monotonic() - self.t0:6.2f}] {text}"
        with self._lock:
            self.lines.append(entry)
        self._log.write(entry + "\n")
        self._log.flush()

    def _read(self):
        for line in self.proc.stdout:
            self._record(line.rstrip("\n"))

    def mark(self) -> int:
        """The number of lines so far (``expect(..., since=mark)`` looks only after them)."""
        with self._lock:
            return len(self.lines)

    def send(self, command):
        self._record(f">>> {command}")
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern, timeout, since=0):
        """The first match of ``pattern`` in a line after ``since``, waiting at most ``timeout``
        seconds; fails the test with the transcript otherwise."""
        regex = re.compile(pattern)
        end = time.monotonic() + timeout
        while True:
            with self._lock:
                lines = self.lines[since:]
            for line in lines:
                found = regex.search(line)
                if found:
                    return found
            if time.monotonic() >= end or self.proc.poll() is not None:
                raise AssertionError(f"no line matching {pattern!r} within {timeout} s:\n"
                                     + self.transcript())
            time.sleep(0.02)

    def lines_since(self, mark):
        with self._lock:
            return list(self.lines[mark:])

    def transcript(self) -> str:
        with self._lock:
            return "\n".join(self.lines)

    def stop(self, timeout=5.0):
        if self.proc.poll() is None:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                for sig in (signal.SIGTERM, signal.SIGKILL):
                    try:
                        os.killpg(self.proc.pid, sig)
                    except ProcessLookupError:
                        break
                    try:
                        self.proc.wait(timeout)
                        break
                    except subprocess.TimeoutExpired:
                        continue
        self._reader.join(timeout)
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def consoles(tmp_path):
    """Start console clients with ``start(name, argv, cwd, env)``; all are stopped after the
    test, and the test fails if one is left running."""
    started = []

    def start(name, argv, cwd, env):
        client = ConsoleClient(argv, str(tmp_path / f"{name}.out"), cwd, env)
        started.append(client)
        return client

    yield start
    for client in started:
        client.stop()
    for client in started:
        assert client.proc.poll() is not None, f"pid {client.proc.pid} is still running"


# ---------------------------------------------------------------------------------------------
# A pymavlink observer on a second GCS link
# ---------------------------------------------------------------------------------------------
class Observer:
    """Listens on a ``udpin`` port where the autopilot sends its second GCS link; one thread
    owns the connection (receives, and sends what ``send`` queued)."""

    KEPT = ("HEARTBEAT", "PARAM_VALUE", "MISSION_ITEM_REACHED", "MISSION_CURRENT")

    def __init__(self, port):
        from pymavlink import mavutil

        self._conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=254,
                                                source_component=190)
        self.messages = []
        self._lock = threading.Lock()
        self._outbox = queue.Queue()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            while not self._outbox.empty():
                self._outbox.get()(self._conn.mav)
            msg = self._conn.recv_match(blocking=True, timeout=0.05)
            if msg is not None and msg.get_type() in self.KEPT:
                with self._lock:
                    self.messages.append(msg)

    def send(self, build):
        """Queue ``build(mav)``, which sends one message with the connection's MAVLink object."""
        self._outbox.put(build)

    def find(self, mtype, predicate=lambda m: True):
        with self._lock:
            return [m for m in self.messages if m.get_type() == mtype and predicate(m)]

    def close(self):
        self._stop.set()
        self._thread.join(2.0)
        self._conn.close()


def _param_id(msg) -> str:
    raw = msg.param_id
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")


def _read_waypoints_rows(path):
    """QGC WPL 110 rows as tuples of numbers (index, current, frame, command, p1-p4, x, y, z,
    autocontinue)."""
    with open(path, encoding="utf-8") as fh:
        lines = [ln for ln in fh.read().splitlines() if ln.strip()]
    assert lines[0].startswith("QGC WPL 110"), lines[:1]
    return [tuple(float(v) for v in ln.split("\t")) for ln in lines[1:]]


# ---------------------------------------------------------------------------------------------
# MAVProxy
# ---------------------------------------------------------------------------------------------
def test_mavproxy_session_loads_sets_and_sails(processes, consoles, tmp_path):
    """MAVProxy: heartbeat and mode shown, ``wp load`` of the rectangle, ``wp list`` and
    ``wp save`` give the file back, parameters fetched, shown and set (read back from the
    vehicle), ``arm throttle``, ``mode AUTO``, and the boat reaches the first corner."""
    if importlib.util.find_spec("MAVProxy") is None:
        pytest.skip("MAVProxy is not installed (pip install --no-deps MAVProxy==1.8.75; "
                    "see docs/real-clients.md)")
    from tools.hil import free_udp_port, wait_for

    mavproxy_port, observer_port = free_udp_port(), free_udp_port()
    observer = Observer(observer_port)
    try:
        ap = _start_stack(processes, tmp_path, [mavproxy_port, observer_port])
        home_dir = tmp_path / "mavproxy"
        home_dir.mkdir()
        env = dict(os.environ, HOME=str(home_dir), PYTHONUNBUFFERED="1")
        # set param_ftp false: MAVProxy first tries MAVLink FTP for the parameter download,
        # which this autopilot does not offer (no FTP capability bit); MAVProxy would fall
        # back to PARAM_REQUEST_LIST only after a 10 s timeout.
        mp = consoles("mavproxy", [sys.executable, "-m", "MAVProxy.mavproxy",
                                   "--master", f"udpin:127.0.0.1:{mavproxy_port}",
                                   "--state-basedir", str(home_dir),
                                   "--cmd", "set param_ftp false"], str(home_dir), env)

        # Connect: the heartbeat is decoded as an ArduPilot Rover, the mode shown by name.
        mp.expect(r"Detected vehicle 1:1 on link 0", 20)
        mp.expect(r"Mode HOLD", 10)

        # Parameters: the whole list (as many as the vehicle announces), one shown.
        count = int(mp.expect(r"Received (\d+) parameters", 20).group(1))
        assert count == observer_read(observer, PARAM_NAME)[-1].param_count
        mark = mp.mark()
        mp.send(f"param show {PARAM_NAME}")
        mp.expect(rf"{PARAM_NAME}\s+15(\.0+)?\b", 5, mark)

        # wp load: the file as it is, home line (seq 0) included: 7 items.
        mark = mp.mark()
        mp.send(f"wp load {RECT_WAYPOINTS}")
        mp.expect(r"Sent all 7 waypoints", 10, mark)
        mp.expect(r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED", 10, mark)
        assert wait_for(lambda: "mission loaded: 7 items" in ap.output(), 5), ap.output()

        # wp list: the download equals the file, positions to the protocol's 1e-7 deg (the
        # list prints 10 decimals).
        original = _read_waypoints_rows(RECT_WAYPOINTS)
        mark = mp.mark()
        mp.send("wp list")
        mp.expect(r"Requesting 7 waypoints", 10, mark)
        mp.expect(r"Saved 7 waypoints", 10, mark)
        listed = [m for m in map(LIST_LINE.search, mp.lines_since(mark)) if m]
        assert len(listed) == 7, mp.transcript()
        for want, got in zip(original, listed):
            command, frame, lat, lon, alt, p1, p2, p3, p4, cur, auto = (
                float(v) for v in got.groups())
            assert (command, frame, p1, p2, p3, p4, alt, auto) == \
                (want[3], want[2], *want[4:8], want[10], want[11]), (want, got.group(0))
            assert abs(lat - want[8]) <= LATLON_TOLERANCE_DEG, (want, got.group(0))
            assert abs(lon - want[9]) <= LATLON_TOLERANCE_DEG, (want, got.group(0))
        # wp save: the same file back, at the %f precision (1e-6 deg) pymavlink writes.
        saved = tmp_path / "saved.waypoints"
        mark = mp.mark()
        mp.send(f"wp save {saved}")
        mp.expect(rf"Saved 7 waypoints to {re.escape(str(saved))}", 10, mark)
        downloaded = _read_waypoints_rows(saved)
        assert len(downloaded) == len(original) == 7
        # The current flag: item 1, the first after home (ArduPilot's), where the file has 0.
        assert [row[1] for row in downloaded] == [0, 1, 0, 0, 0, 0, 0]
        for want, got in zip(original, downloaded):
            assert (got[0], *got[2:8]) == (want[0], *want[2:8]) and got[10:] == want[10:], \
                (want, got)
            assert abs(got[8] - want[8]) <= SAVED_TOLERANCE_DEG, (want, got)
            assert abs(got[9] - want[9]) <= SAVED_TOLERANCE_DEG, (want, got)

        # param set, then read back from the vehicle by the observer (not MAVProxy's cache).
        mark = mp.mark()
        mp.send(f"param set {PARAM_NAME} {PARAM_NEW:g}")
        assert wait_for(lambda: observer.find(
            "PARAM_VALUE", lambda m: _param_id(m) == PARAM_NAME
            and m.param_value == PARAM_NEW), 5), "no PARAM_VALUE broadcast after param set"
        readback = observer_read(observer, PARAM_NAME)
        assert readback[-1].param_value == PARAM_NEW
        assert readback[-1].param_type == 9                     # MAV_PARAM_TYPE_REAL32
        mp.send(f"param show {PARAM_NAME}")
        mp.expect(rf"{PARAM_NAME}\s+20(\.0+)?\b", 5, mark)

        # arm throttle, mode AUTO: the boat sails; MAVProxy announces the waypoints.
        mark = mp.mark()
        mp.send("arm throttle")
        mp.expect(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", 10, mark)
        mark = mp.mark()
        mp.send("mode AUTO")
        mp.expect(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", 10, mark)
        mp.expect(r"Mode AUTO", 10, mark)
        # Item 3 is the first corner (0, 600) m: 600 m of crosswind leg, about 8 s at 20x.
        assert wait_for(lambda: observer.find("MISSION_ITEM_REACHED", lambda m: m.seq == 3),
                        45), mp.transcript() + "\n" + ap.output()
        mp.expect(r"waypoint 4", 10, mark)
        assert "reached waypoint 3" in ap.output()
        # SYS_STATUS reports no geofence, hence none breached (as ArduPilot does).
        assert "fence breach" not in mp.transcript()
        print(mp.transcript())
    finally:
        observer.close()


def observer_read(observer, name, timeout=5.0):
    """PARAM_REQUEST_READ by name from the observer's link; the PARAM_VALUEs of ``name``."""
    from tools.hil import wait_for

    before = len(observer.find("PARAM_VALUE", lambda m: _param_id(m) == name))
    observer.send(lambda mav: mav.param_request_read_send(1, 1, name.encode("ascii"), -1))
    found = wait_for(lambda: (lambda got: got if len(got) > before else None)(
        observer.find("PARAM_VALUE", lambda m: _param_id(m) == name)), timeout)
    assert found, f"no PARAM_VALUE for {name}"
    return found


# ---------------------------------------------------------------------------------------------
# MAVSDK
# ---------------------------------------------------------------------------------------------
def _short_plan(path):
    """The rectangle's first leg and a shortened second one, as a QGroundControl ``.plan``:
    DO_CHANGE_SPEED 4 m/s, W1 (0, 0), W2 (0, 600), W3 (300, 600) m north, east of home;
    the mission items (seq 0 = the speed item)."""
    from navlib.geodesy import ned_to_geodetic
    from tools.mission import load_mission_file
    from tools.plan import plan_document, write_plan
    from mavlink_bridge.mission import HomePosition

    # Item 0 of the file is home (ArduPilot's convention): the plan holds the items after it.
    items = [dataclasses.replace(it, seq=i)
             for i, it in enumerate(load_mission_file(RECT_WAYPOINTS).items[1:4])]  # speed, W1, W2
    lat, lon = ned_to_geodetic(300.0, 600.0, HOME_LAT_DEG, HOME_LON_DEG)
    items.append(dataclasses.replace(items[2], seq=3, x=round(lat * 1e7), y=round(lon * 1e7)))
    write_plan(path, plan_document(items, home=HomePosition.from_degrees(HOME_LAT_DEG,
                                                                         HOME_LON_DEG)))
    return items


ITEM_FIELDS = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2",
               "param3", "param4", "x", "y", "z", "mission_type")


def _item_dict(item):
    return {f: getattr(item, f) for f in ITEM_FIELDS}


def mavsdk_session(port, plan_path, out_path, timeout_s):
    """One MAVSDK session (run in a child process): results written as JSON to ``out_path``."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action.action import Action
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
    from mavsdk.plugins.param.param import Param, ParamError
    from mavsdk.plugins.telemetry.telemetry import Telemetry

    t0 = time.monotonic()
    result = {"events": []}

    def log(text):
        line = f"[{time.monotonic() - t0:6.2f}] {text}"
        result["events"].append(line)
        print(line, flush=True)

    def save():
        with open(out_path, "w", encoding="utf-8") as fh:
            json.dump(result, fh, indent=1)

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        result["version"] = mavsdk.version()
        url = f"udpin://127.0.0.1:{port}"
        log(f"MAVSDK {result['version']}: add_any_connection({url}) -> "
            f"{mavsdk.add_any_connection(url)!r}")
        system = mavsdk.first_autopilot(15.0)
        if system is None:
            log("no autopilot discovered")
            return save()
        result.update(system_id=system.get_system_id(), autopilot=system.autopilot_type().name,
                      vehicle=system.vehicle_type().name, discovered_s=time.monotonic() - t0)
        log(f"discovered system {result['system_id']}: autopilot {result['autopilot']}, "
            f"vehicle {result['vehicle']}")
        mission, telemetry, action, param = (MissionRaw(system), Telemetry(system),
                                             Action(system), Param(system))

        imported = mission.import_qgroundcontrol_mission(plan_path).mission_items
        result["imported"] = [_item_dict(it) for it in imported]
        log(f"import_qgroundcontrol_mission: {len(imported)} items")
        mission.upload_mission(imported)
        log("upload_mission: SUCCESS")
        downloaded = mission.download_mission()
        result["downloaded"] = [_item_dict(it) for it in downloaded]
        log(f"download_mission: {len(downloaded)} items")
        for item in downloaded:
            log(f"  {item}")

        result["param_before"] = param.get_param_float(PARAM_NAME)
        param.set_param_float(PARAM_NAME, PARAM_NEW)
        result["param_after"] = param.get_param_float(PARAM_NAME)
        log(f"{PARAM_NAME}: {result['param_before']} -> set_param_float({PARAM_NEW}) -> "
            f"{result['param_after']}")
        try:
            param.get_param_int(PARAM_NAME)
            result["param_int"] = "accepted"
        except ParamError as exc:
            result["param_int"] = exc.result.name
        log(f"get_param_int({PARAM_NAME}): {result['param_int']}")

        # GLOBAL_POSITION_INT at 20 Hz of wall time (SET_MESSAGE_INTERVAL): at speed-up 20 the
        # boat covers some 80 m of its own in one wall second.
        telemetry.set_rate_position(POSITION_RATE_HZ)
        log(f"set_rate_position({POSITION_RATE_HZ}): SUCCESS")

        progress, lock = [], threading.Lock()

        def on_progress(p, _user):
            with lock:
                progress.append([time.monotonic() - t0, p.current, p.total])

        mission.subscribe_mission_progress(on_progress)
        action.arm()
        log("arm: SUCCESS")
        mission.start_mission()
        log("start_mission: SUCCESS")
        samples = []
        finished, at_finish = False, None
        next_sample = 0.0
        # Polled every 50 ms of wall time (1 s of the boat's at speed-up 20), sampled every
        # 0.5 s; the position is taken as soon as the mission is finished.
        while time.monotonic() - t0 < timeout_s - 5.0:
            time.sleep(0.05)
            if mission.is_mission_finished():
                pos, hdg = telemetry.position(), telemetry.heading()
                finished, at_finish = True, [pos.latitude_deg, pos.longitude_deg,
                                             hdg.heading_deg]
                break
            if time.monotonic() < next_sample:
                continue
            next_sample = time.monotonic() + 0.5
            pos, hdg = telemetry.position(), telemetry.heading()
            samples.append([time.monotonic() - t0, pos.latitude_deg, pos.longitude_deg,
                            hdg.heading_deg, telemetry.flight_mode().name])
            if len(samples) % 4 == 0:
                p = mission.mission_progress()
                log(f"progress {p.current}/{p.total}  position {pos.latitude_deg:.7f} "
                    f"{pos.longitude_deg:.7f}  heading {hdg.heading_deg:.1f} deg  "
                    f"{samples[-1][4]}")
        time.sleep(1.0)            # the mode change after the last item
        p = mission.mission_progress()
        result.update(finished=finished, samples=samples, at_finish=at_finish,
                      final_mode=telemetry.flight_mode().name, final_progress=[p.current, p.total])
        with lock:
            result["progress"] = list(progress)
        log(f"finished {finished}: progress {p.current}/{p.total}, position at the finish "
            f"{at_finish}, then mode {result['final_mode']}")
    finally:
        save()
        mavsdk.destroy()


def test_mavsdk_mission_raw_upload_progress_telemetry(processes, tmp_path):
    """MAVSDK: discovery, MissionRaw upload of a QGroundControl plan, download equal to the
    upload, REAL32 parameters as floats, arm, start, progress to the end, position, heading."""
    pytest.importorskip("mavsdk", reason="mavsdk (4.x, the native binding) is not installed")
    from navlib.geodesy import geodetic_to_ned
    from tools.hil import free_udp_port

    port = free_udp_port()
    ap = _start_stack(processes, tmp_path, [port])
    plan = str(tmp_path / "short.plan")
    items = _short_plan(plan)
    out = tmp_path / "mavsdk.json"
    session = processes("mavsdk", [sys.executable, os.path.abspath(__file__), "mavsdk-session",
                                   str(port), plan, str(out), str(MAVSDK_RESULT_TIMEOUT_S)])
    try:
        code = session.wait(MAVSDK_RESULT_TIMEOUT_S + 10.0)
    except subprocess.TimeoutExpired:
        code = None
    print(session.output())
    assert code == 0, session.output() + ap.output()
    r = json.loads(out.read_text())

    # Discovery: system 1, an ArduPilot autopilot; MAVSDK's vehicle types have no boat, so
    # MAV_TYPE_SURFACE_BOAT is GENERIC to it.
    assert (r["system_id"], r["autopilot"], r["vehicle"]) == (1, "ARDUPILOT", "GENERIC")

    # MAVSDK's plan import for an ArduPilot vehicle puts the plan's home in front as seq 0
    # (frame GLOBAL_INT); the rest are the plan's items, renumbered from 1.
    imported = r["imported"]
    assert len(imported) == len(items) + 1
    home = imported[0]
    assert (home["command"], home["frame"]) == (16, 5)
    assert (home["x"], home["y"]) == (round(HOME_LAT_DEG * 1e7), round(HOME_LON_DEG * 1e7))
    for ours, theirs in zip(items, imported[1:]):
        assert (theirs["command"], theirs["frame"], theirs["x"], theirs["y"]) == \
            (ours.command, ours.frame, ours.x, ours.y)
        assert [theirs[f"param{i}"] for i in range(1, 5)] == \
            [ours.param1, ours.param2, ours.param3, ours.param4]

    # Download equals the upload, field by field, except the current flag (the vehicle's
    # current item is 1 after an upload, the first after home; uploads ignore the flag) and
    # item 0, which the vehicle replaces with its home (frame GLOBAL, as ArduPilot's).
    assert len(r["downloaded"]) == len(imported)
    for up, down in zip(imported[1:], r["downloaded"][1:]):
        assert {k: v for k, v in up.items() if k != "current"} == \
            {k: v for k, v in down.items() if k != "current"}
    home_item = r["downloaded"][0]
    assert (home_item["command"], home_item["frame"], home_item["x"], home_item["y"]) == \
        (16, 0, round(HOME_LAT_DEG * 1e7), round(HOME_LON_DEG * 1e7))
    assert [d["current"] for d in r["downloaded"]] == [0, 1] + [0] * (len(items) - 1)

    # Parameters are REAL32: float calls work, int calls are refused by MAVSDK as WRONG_TYPE.
    assert (r["param_before"], r["param_after"]) == (PARAM_DEFAULT, PARAM_NEW)
    assert r["param_int"] == "WRONG_TYPE"

    # Progress to the end: current reaches total, the mission finishes, the boat holds.
    total = len(imported)
    assert r["finished"], r["events"]
    assert r["final_progress"] == [total, total]
    currents = [c for _, c, t in r["progress"] if t == total]
    assert currents == sorted(currents) and currents[-1] == total
    assert {total - 1, total} <= set(currents)        # W2, W3 (items 3, 4) on the way
    assert r["final_mode"] == "HOLD"
    assert "mission complete" in ap.output()

    # Telemetry: the boat sailed the first leg east (heading near 90 deg from 200 m east on,
    # within 15 m of the line: it joins it from 30 m north, heading 130-140 deg) and
    # finished within the acceptance radius (20 m) of W3, with slack for the 50 ms poll (1 s
    # of the boat's time at 20x, about 4 m) and the telemetry's latency.
    # The closest approach, not the position polled at the finish alone: on a loaded machine
    # the poll lags by a second or more of wall time, 20 s of the boat's.
    w3_north, w3_east = 300.0, 600.0
    positions = [(s[1], s[2], s[3]) for s in r["samples"] if math.isfinite(s[1])]
    assert len(positions) >= 10
    # The samples come every 0.5 s of wall time (10 s of the boat's); the position polled when
    # MAVSDK reports the mission finished (at once, from MISSION_CURRENT's mission_state) is the
    # one nearest the finish.
    track = [geodetic_to_ned(lat, lon, HOME_LAT_DEG, HOME_LON_DEG)
             for lat, lon, _ in positions + [tuple(r["at_finish"])]]
    closest = min(math.hypot(n - w3_north, e - w3_east) for n, e in track)
    assert closest < 35.0, closest
    # On the leg: within 15 m of its line (a sample 28 m off, 115 m along, was the boat still
    # turning onto it at 137 deg).
    east_leg = [h for lat, lon, h in positions
                if abs(geodetic_to_ned(lat, lon, HOME_LAT_DEG, HOME_LON_DEG)[0]) < 15.0
                and 200.0 < geodetic_to_ned(lat, lon, HOME_LAT_DEG, HOME_LON_DEG)[1] < 500.0]
    assert east_leg and all(60.0 < h < 120.0 for h in east_leg), east_leg
    assert all(0.0 <= h < 360.0 for _, _, h in positions)


if __name__ == "__main__":
    # python tests/test_real_clients.py mavsdk-session PORT PLAN OUT_JSON TIMEOUT_S
    if len(sys.argv) == 6 and sys.argv[1] == "mavsdk-session":
        sys.path.insert(0, ROOT)
        mavsdk_session(int(sys.argv[2]), sys.argv[3], sys.argv[4], float(sys.argv[5]))
        sys.exit(0)
    sys.exit("usage: python tests/test_real_clients.py mavsdk-session PORT PLAN OUT TIMEOUT_S")
