"""Issue 13 with real clients: pre-arm checks, home, restart, ArduPilot's mission convention.

MAVProxy (console, stdin) and MAVSDK (in a child process, this file run as a script) against the
autopilot and the SITL as processes on loopback UDP, as in ``tests/test_real_clients.py``:

- MISSION_START and ARM without a fix are refused, MAVProxy shows the ``PreArm:`` reason;
- ``wp load`` of an ArduPilot file with its home line: item 0 is home, the waypoints only are
  sailed; arming sets home from the fix;
- a restarted autopilot is disarmed in HOLD and keeps its mission; at a second launch site (the
  SITL 2 km away) it takes a new home from the first fix;
- MAVSDK: ``is_armable`` true once the sensors are good, ``clear_mission()`` leaves home alone
  and nothing to sail to (``start_mission`` refused, the boat stays disarmed).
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
from tests.test_real_clients import (HOME, HOME_LAT_DEG, HOME_LON_DEG, RECT_WAYPOINTS, RECT_YAML,
                                     SPEEDUP, _short_plan, consoles)  # noqa: F401 (fixture)

MAVSDK_TIMEOUT_S = 60.0


def _autopilot(processes, name, state, vehicle_port, gcs_port, *extra):
    from tools.hil import python_module
    return processes(name, python_module(
        "autopilot", "--vehicle", f"udpout:127.0.0.1:{vehicle_port}", "--gcs",
        f"udpout:127.0.0.1:{gcs_port}", "--state-dir", state, *extra))


def _sitl(processes, name, vehicle_port, *extra):
    from tools.hil import python_module
    return processes(name, python_module(
        "sitl", "--scenario", RECT_YAML, "--speedup", SPEEDUP, "--vehicle",
        f"udpin:127.0.0.1:{vehicle_port}", "--max-time", 2400, *extra))


def _mavproxy(consoles, tmp_path, port, name="mavproxy"):
    home_dir = tmp_path / name
    home_dir.mkdir()
    env = dict(os.environ, HOME=str(home_dir), PYTHONUNBUFFERED="1")
    mp = consoles(name, [sys.executable, "-m", "MAVProxy.mavproxy", "--master",
                         f"udpin:127.0.0.1:{port}", "--state-basedir", str(home_dir),
                         "--cmd", "set param_ftp false"], str(home_dir), env)
    mp.expect(r"Detected vehicle 1:1 on link 0", 20)
    return mp


def test_mavproxy_prearm_home_restart_and_new_launch_site(processes, consoles, tmp_path):
    if importlib.util.find_spec("MAVProxy") is None:
        pytest.skip("MAVProxy is not installed (see docs/real-clients.md)")
    from tools.hil import free_udp_port, wait_for

    state = str(tmp_path / "state")
    vport, gport = free_udp_port(), free_udp_port()
    ap = _autopilot(processes, "autopilot", state, vport, gport)      # no --home, no boat yet
    mp = _mavproxy(consoles, tmp_path, gport)
    mp.expect(r"Mode HOLD", 10)

    # wp load of an ArduPilot file with its home line: 7 items, item 0 home, 6 after it.
    mark = mp.mark()
    mp.send(f"wp load {RECT_WAYPOINTS}")
    mp.expect(r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED", 10, mark)
    assert wait_for(lambda: "mission loaded: 7 items" in ap.output(), 5), ap.output()

    # MISSION_START and ARM without a fix: refused, with the reason.
    mark = mp.mark()
    mp.send("long MISSION_START 0 0")
    mp.expect(r"PreArm: GPS: no fix", 10, mark)
    mp.expect(r"MISSION_START: FAILED", 10, mark)
    mark = mp.mark()
    mp.send("arm throttle")
    mp.expect(r"PreArm: GPS: no fix", 10, mark)
    mp.expect(r"COMPONENT_ARM_DISARM: FAILED", 10, mark)
    assert "armed\n" not in ap.output()

    # The boat: home from the first fix; arming (checks pass) sets it again from the fix.
    sitl = _sitl(processes, "sitl", vport)
    assert wait_for(lambda: "failsafe cleared" in ap.output(), 30), ap.output() + sitl.output()
    assert "home set to" in ap.output()
    mark = mp.mark()
    mp.send("arm throttle")
    mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 10, mark)
    mp.send("mode AUTO")
    mp.expect(r"Mode AUTO", 10, mark)
    # Item 3 is the rectangle's first corner: the file's home line (item 0) is not sailed to.
    assert wait_for(lambda: "reached waypoint 3" in ap.output(), 45), ap.output()
    print(mp.transcript())

    # Restart: disarmed in HOLD, mission kept.
    ap.stop()
    ap2 = _autopilot(processes, "autopilot2", state, vport, gport)
    mark = mp.mark()
    mp.expect(r"Mode HOLD", 20, mark)
    assert wait_for(lambda: "disarmed in HOLD; mission of 7 items kept" in ap2.output(), 10), \
        ap2.output()
    mark = mp.mark()
    mp.send("wp list")
    mp.expect(r"Saved 7 waypoints", 10, mark)
    time.sleep(2.0)
    assert "ARMED" not in "\n".join(mp.lines_since(mark))
    assert "armed\n" not in ap2.output().split("disarmed in HOLD", 1)[1].replace("disarmed", "")

    # A second launch site, 2 km north: the first fix there is the new home.
    ap2.stop()
    sitl.stop()
    from navlib.geodesy import ned_to_geodetic
    lat, lon = ned_to_geodetic(2000.0, 0.0, HOME_LAT_DEG, HOME_LON_DEG)
    _sitl(processes, "sitl2", vport, "--home", f"{lat:.7f},{lon:.7f}")   # waits for it
    ap3 = _autopilot(processes, "autopilot3", state, vport, gport)
    assert wait_for(lambda: "failsafe cleared" in ap3.output(), 30), ap3.output()
    homes = [line for line in ap3.output().splitlines() if "home set to" in line]
    assert homes, ap3.output()
    got = [float(v) for v in homes[-1].rsplit("home set to ", 1)[1].split(",")]
    from navlib.geodesy import geodetic_to_ned
    # The scenario starts the boat at (-100, 50) m from the SITL's home: the new site's fix.
    north, east = geodetic_to_ned(got[0], got[1], HOME_LAT_DEG, HOME_LON_DEG)
    assert math.hypot(north - 1900.0, east - 50.0) < 20.0, (homes, north, east)
    mark = mp.mark()
    mp.send("wp list")
    mp.expect(r"Saved 7 waypoints", 10, mark)
    print(mp.transcript())


def mavsdk_ground_station(port):
    """A MAVSDK ground station listening on ``port``: (mavsdk, the first autopilot, its
    Telemetry), after waiting up to 20 s for ``is_armable``; ``mavsdk.destroy()`` it after."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.telemetry.telemetry import Telemetry

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = mavsdk.first_autopilot(15.0)
    telemetry = Telemetry(system)
    end = time.monotonic() + 20.0
    while time.monotonic() < end and not telemetry.health().is_armable:
        time.sleep(0.2)
    return mavsdk, system, telemetry


def mavsdk_clear_session(port, plan_path, out_path):
    """MAVSDK: is_armable, upload, clear_mission, download, start refused (JSON to out_path)."""
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw, MissionRawError

    result = {}
    mavsdk = None
    try:
        mavsdk, system, telemetry = mavsdk_ground_station(port)
        mission = MissionRaw(system)
        result["is_armable"] = telemetry.health().is_armable
        items = mission.import_qgroundcontrol_mission(plan_path).mission_items
        mission.upload_mission(items)
        result["uploaded"] = len(items)
        mission.clear_mission()
        downloaded = mission.download_mission()
        result["after_clear"] = [[i.seq, i.command, i.x, i.y] for i in downloaded]
        try:
            mission.start_mission()
            result["start"] = "SUCCESS"
        except MissionRawError as exc:
            result["start"] = exc.result.name
        time.sleep(1.0)
        result["mode"] = telemetry.flight_mode().name
        result["armed"] = telemetry.armed()
    finally:
        with open(out_path, "w", encoding="utf-8") as fh:
            json.dump(result, fh)
        if mavsdk is not None:
            mavsdk.destroy()


def test_mavsdk_is_armable_and_clear_mission_leaves_nothing_to_sail(processes, tmp_path):
    pytest.importorskip("mavsdk", reason="mavsdk (4.x) is not installed")
    from tools.hil import free_udp_port, wait_for

    vport, gport = free_udp_port(), free_udp_port()
    ap = _autopilot(processes, "autopilot", str(tmp_path / "state"), vport, gport, "--home", HOME)
    _sitl(processes, "sitl", vport)
    assert wait_for(lambda: "failsafe cleared" in ap.output(), 30), ap.output()
    plan = str(tmp_path / "short.plan")
    _short_plan(plan)
    out = tmp_path / "mavsdk.json"
    session = processes("mavsdk", [sys.executable, os.path.abspath(__file__), "mavsdk-clear",
                                   str(gport), plan, str(out)])
    try:
        code = session.wait(MAVSDK_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        code = None
    print(session.output())
    assert code == 0, session.output() + ap.output()
    r = json.loads(out.read_text())
    print(r)
    assert r["is_armable"] is True
    # Home alone is left (item 0, ArduPilot's): nothing at 0 N 0 E, nothing to sail to.
    assert r["after_clear"] == [[0, 16, round(HOME_LAT_DEG * 1e7), round(HOME_LON_DEG * 1e7)]]
    # MAVSDK switches to AUTO ("MISSION") before MISSION_START; the start is refused and the
    # boat stays disarmed: in the safe state (sail eased, rudder centred) in either mode.
    assert r["start"] == "DENIED" and r["armed"] is False
    assert "no waypoints to sail" in ap.output()


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "mavsdk-clear":
        mavsdk_clear_session(int(sys.argv[2]), sys.argv[3], sys.argv[4])
        sys.exit(0)
    sys.exit("usage: python tests/test_real_clients_arming.py mavsdk-clear PORT PLAN OUT")
