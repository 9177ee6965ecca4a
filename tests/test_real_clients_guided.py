"""Issue 13, point 5 with real clients: GUIDED and DO_JUMP, over real UDP.

MAVProxy (console, stdin) and MAVSDK (in a child process, this file run as a script) against the
autopilot and the SITL as processes on loopback UDP, as in ``tests/test_real_clients.py``; the
rectangle scenario's weather (8.5 m/s from the south), so a point south of the boat is upwind:

- MAVProxy ``mode GUIDED`` + ``guided LAT LON ALT`` with ``guided_use_reposition`` off
  (MISSION_ITEM_INT with current 2; MAVProxy 1.8.75 sends DO_REPOSITION by default, which the
  MAVSDK test covers): the boat beats to a point 400 m upwind and loiters there, in GUIDED;
- MAVSDK ``action.goto_location`` (DO_REPOSITION, COMMAND_INT, with the change-mode flag): the
  same from HOLD;
- MAVProxy ``wp load`` of a mission with ``DO_JUMP`` (repeat 2): the loop is sailed three times;
- MAVSDK ``geofence.upload_geofence`` is refused at once (no fence: MAV_MISSION_UNSUPPORTED), and
  ``log_files.get_entries`` lists the onboard log.

``pytest -s`` prints the transcripts (docs/real-clients.md shows them).
"""
import importlib.util
import json
import math
import os
import subprocess
import sys
import time

import pytest

if __name__ == "__main__":        # the MAVSDK child process: the repository on the path
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from tests.test_real_clients import (HOME, HOME_LAT_DEG, HOME_LON_DEG,  # noqa: F401 (fixture)
                                     consoles)
from tests.test_real_clients_arming import _autopilot, _mavproxy, _sitl, mavsdk_ground_station

MAVSDK_TIMEOUT_S = 150.0
#: The scenario starts the boat at (-100, 50) m about home; the GUIDED point is 400 m south of
#: it, dead upwind.
GUIDED_POINT_NE = (-500.0, 50.0)


def _latlon(north, east):
    from navlib.geodesy import ned_to_geodetic
    return ned_to_geodetic(north, east, HOME_LAT_DEG, HOME_LON_DEG)


def _stack(processes, tmp_path):
    from tools.hil import free_udp_port, wait_for
    vport, gport = free_udp_port(), free_udp_port()
    ap = _autopilot(processes, "autopilot", str(tmp_path / "state"), vport, gport, "--home", HOME)
    sitl = _sitl(processes, "sitl", vport)
    assert wait_for(lambda: "failsafe cleared" in ap.output(), 60), ap.output() + sitl.output()
    return ap, gport


def _needs_mavproxy():
    if importlib.util.find_spec("MAVProxy") is None:
        pytest.skip("MAVProxy is not installed (see docs/real-clients.md)")


def test_mavproxy_guided_reaches_a_point_upwind(processes, consoles, tmp_path):
    _needs_mavproxy()
    from tools.hil import wait_for
    ap, gport = _stack(processes, tmp_path)
    mp = _mavproxy(consoles, tmp_path, gport)
    mark = mp.mark()
    mp.send("arm throttle")
    mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 10, mark)
    mp.send("mode GUIDED")
    mp.expect(r"GUIDED>|Mode GUIDED", 10, mark)
    mp.send("set guided_use_reposition 0")        # the MISSION_ITEM_INT form (current 2)
    lat, lon = _latlon(*GUIDED_POINT_NE)
    mark = mp.mark()
    mp.send(f"guided {lat:.7f} {lon:.7f} 0")
    mp.expect(r"AP: guided to", 10, mark)
    mp.expect(r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED", 10, mark)
    assert wait_for(lambda: "reached the guided point" in ap.output(), 90), ap.output()
    text = ap.output()
    assert text.count("autopilot: tack") >= 1, text      # it beat up to the point
    time.sleep(2.0)
    assert "GUIDED>" in "\n".join(mp.lines_since(mark)[-5:]) or "GUIDED" in mp.transcript()
    print(mp.transcript())


def mavsdk_goto_session(port, lat, lon, out_path):
    """MAVSDK: arm, goto_location (from HOLD), follow the position until within 30 m."""
    from mavsdk.plugins.action.action import Action

    t0 = time.monotonic()
    log = []
    result = {"log": log}

    def say(text):
        line = f"[{time.monotonic() - t0:6.2f}] {text}"
        log.append(line)
        print(line, flush=True)

    mavsdk = None
    try:
        mavsdk, system, telemetry = mavsdk_ground_station(port)
        action = Action(system)
        action.arm()
        say("arm: SUCCESS")
        action.goto_location(lat, lon, 0.0, math.nan)
        say(f"goto_location({lat:.7f}, {lon:.7f}): SUCCESS")
        best = math.inf
        end = time.monotonic() + 120.0       # about 50 s on an idle machine
        from navlib.geodesy import geodetic_to_ned
        while time.monotonic() < end:
            p = telemetry.position()
            n, e = geodetic_to_ned(p.latitude_deg, p.longitude_deg, lat, lon)
            best = min(best, math.hypot(n, e))
            say(f"position {p.latitude_deg:.7f} {p.longitude_deg:.7f}  {math.hypot(n, e):5.0f} m "
                f"to go  mode {telemetry.flight_mode().name}")
            if best < 30.0:
                break
            time.sleep(2.0)
        result["closest_m"] = best
        result["mode"] = telemetry.flight_mode().name
    finally:
        with open(out_path, "w", encoding="utf-8") as fh:
            json.dump(result, fh)
        if mavsdk is not None:
            mavsdk.destroy()


def test_mavsdk_goto_location_reaches_a_point_upwind(processes, tmp_path):
    pytest.importorskip("mavsdk", reason="mavsdk (4.x) is not installed")
    from tools.hil import wait_for
    ap, gport = _stack(processes, tmp_path)
    lat, lon = _latlon(*GUIDED_POINT_NE)
    out = tmp_path / "mavsdk.json"
    session = processes("mavsdk", [sys.executable, os.path.abspath(__file__), "mavsdk-goto",
                                   str(gport), f"{lat:.7f}", f"{lon:.7f}", str(out)])
    try:
        code = session.wait(MAVSDK_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        code = None
    print(session.output())
    assert code == 0, session.output() + ap.output()
    r = json.loads(out.read_text())
    assert r["closest_m"] < 30.0, r
    # MAVSDK has no GUIDED flight mode: ArduPilot's GUIDED shows as OFFBOARD or UNKNOWN.
    assert "mode GUIDED" in ap.output() and "guided to" in ap.output(), ap.output()
    assert wait_for(lambda: "reached the guided point" in ap.output(), 20), ap.output()


def mavsdk_fence_and_logs_session(port, lat, lon, out_path):
    """MAVSDK: a geofence upload (refused: how long until it says so), the log entries."""
    from mavsdk.plugins.geofence.geofence import (FenceType, Geofence, GeofenceData,
                                                  GeofenceError, Point, Polygon)
    from mavsdk.plugins.log_files.log_files import LogFiles

    result = {}
    mavsdk = None
    try:
        mavsdk, system, _telemetry = mavsdk_ground_station(port)
        square = [Point(lat + dlat, lon + dlon) for dlat, dlon in
                  ((0.01, 0.01), (0.01, -0.01), (-0.01, -0.01), (-0.01, 0.01))]
        t0 = time.monotonic()
        try:
            Geofence(system).upload_geofence(GeofenceData(
                [Polygon(square, FenceType.INCLUSION)], []))
            result["fence"] = "SUCCESS"
        except GeofenceError as exc:
            result["fence"] = str(exc).split(";")[0]          # "ERROR"
        result["fence_s"] = time.monotonic() - t0
        print(f"upload_geofence: {result['fence']} after {result['fence_s']:.2f} s", flush=True)
        entries = LogFiles(system).get_entries()
        result["logs"] = [[e.id, e.size_bytes] for e in entries]
        print(f"log_files.get_entries: {result['logs']}", flush=True)
    finally:
        with open(out_path, "w", encoding="utf-8") as fh:
            json.dump(result, fh)
        if mavsdk is not None:
            mavsdk.destroy()


def test_mavsdk_geofence_refused_at_once_and_log_entries(processes, tmp_path):
    pytest.importorskip("mavsdk", reason="mavsdk (4.x) is not installed")
    ap, gport = _stack(processes, tmp_path)
    out = tmp_path / "mavsdk.json"
    session = processes("mavsdk", [sys.executable, os.path.abspath(__file__), "mavsdk-fence",
                                   str(gport), str(HOME_LAT_DEG), str(HOME_LON_DEG), str(out)])
    try:
        code = session.wait(MAVSDK_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        code = None
    print(session.output())
    assert code == 0, session.output() + ap.output()
    r = json.loads(out.read_text())
    assert r["fence"] == "ERROR" and r["fence_s"] < 3.0, r      # at once, not a timeout
    assert len(r["logs"]) == 1 and r["logs"][0][1] > 0, r


JUMP_MISSION = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t{home_lat}\t{home_lon}\t0\t1
1\t0\t3\t16\t0\t0\t0\t0\t{w1[0]:.8f}\t{w1[1]:.8f}\t0\t1
2\t0\t3\t16\t0\t20\t0\t0\t{w2[0]:.8f}\t{w2[1]:.8f}\t0\t1
3\t0\t3\t16\t0\t20\t0\t0\t{w3[0]:.8f}\t{w3[1]:.8f}\t0\t1
4\t0\t0\t177\t2\t2\t0\t0\t0\t0\t0\t1
5\t0\t3\t16\t0\t20\t0\t0\t{w5[0]:.8f}\t{w5[1]:.8f}\t0\t1
"""


def test_mavproxy_do_jump_repeats_the_loop(processes, consoles, tmp_path):
    _needs_mavproxy()
    from tools.hil import wait_for
    ap, gport = _stack(processes, tmp_path)
    mp = _mavproxy(consoles, tmp_path, gport)
    path = tmp_path / "mavproxy" / "jump.waypoints"
    path.write_text(JUMP_MISSION.format(
        home_lat=HOME_LAT_DEG, home_lon=HOME_LON_DEG, w1=_latlon(-100.0, 50.0),
        w2=_latlon(-100.0, 300.0), w3=_latlon(50.0, 175.0), w5=_latlon(150.0, 50.0)))
    mp.expect(r"Saved \d+ parameters", 30)      # a loaded machine: the upload after the fetch
    for attempt in range(2):
        # Under load MAVProxy may answer the item requests too late (the vehicle cancels after
        # five requests of 250 ms, the spec's timeouts): a user loads again, so does the test.
        mark = mp.mark()
        mp.send("wp load jump.waypoints")
        found = mp.expect(r"Got MISSION_ACK: TYPE_MISSION: (ACCEPTED|OPERATION_CANCELLED)", 15,
                          mark)
        if found.group(1) == "ACCEPTED":
            break
        time.sleep(2.0)
    assert found.group(1) == "ACCEPTED", mp.transcript()
    mp.send("arm throttle")
    mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 10, mark)
    mp.send("mode AUTO")
    assert wait_for(lambda: "mission complete" in ap.output(), 120), ap.output()
    reached = [int(line.rsplit(" ", 1)[1]) for line in ap.output().splitlines()
               if "autopilot: reached waypoint" in line]
    print(mp.transcript())
    print(reached)
    # The loop W2, W3 (jump back to 2, twice): three passes, then W5.
    assert reached.count(2) == 3 and reached.count(3) == 3 and reached[-1] == 5, reached


if __name__ == "__main__":
    if len(sys.argv) == 6 and sys.argv[1] == "mavsdk-goto":
        mavsdk_goto_session(int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), sys.argv[5])
        sys.exit(0)
    if len(sys.argv) == 6 and sys.argv[1] == "mavsdk-fence":
        mavsdk_fence_and_logs_session(int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]),
                                      sys.argv[5])
        sys.exit(0)
    sys.exit("usage: python tests/test_real_clients_guided.py mavsdk-goto|mavsdk-fence PORT LAT "
             "LON OUT")
