"""Hardware-in-the-loop over loopback: the SITL and the autopilot as real processes on real UDP
sockets (and a serial link over pseudo-terminals). Issue 4's acceptance tests."""
import json
import os
import select
import threading
import time

import pytest

from tools.hil import free_udp_port, python_module, wait_for

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECT = os.path.join(ROOT, "missions", "paper_rectangle.yaml")
HOME = "38.87,121.53"


def _seed_mission(state_dir, scenario=RECT):
    """Put a scenario's mission in an autopilot's store (as a previous upload would have)."""
    from mavlink_bridge.mission import MissionStore
    from tools.mission import load_mission_file
    from tools.scenario import export_waypoints, load_scenario

    os.makedirs(state_dir, exist_ok=True)
    wp = os.path.join(state_dir, "m.waypoints")
    export_waypoints(load_scenario(scenario), wp)
    MissionStore(os.path.join(state_dir, "mission.json")).replace(load_mission_file(wp).items, 0)


def _autopilot(vehicle_url, tmp_path, *extra, name="ap"):
    state = str(tmp_path / f"{name}_state")
    _seed_mission(state)
    return python_module("autopilot", "--vehicle", vehicle_url, "--gcs",
                         f"udpout:127.0.0.1:{free_udp_port()}", "--state-dir", state,
                         "--home", HOME, "--auto", *extra)


def test_lockstep_rectangle_start_and_frames(processes, tmp_path):
    """Lockstep over UDP: every frame answered, the boat sails the first legs."""
    port = free_udp_port()
    ap = processes("autopilot", _autopilot(f"udpout:127.0.0.1:{port}", tmp_path, "--log",
                                           str(tmp_path / "ap.csv")))
    sitl = processes("sitl", python_module("sitl", "--scenario", RECT, "--lockstep", "--vehicle",
                                           f"udpin:127.0.0.1:{port}", "--max-time", 300,
                                           "--truth", str(tmp_path / "truth.csv")))
    assert sitl.wait(120) == 0, sitl.output()
    out = sitl.output()
    print(out)
    assert "3000 frames, 0 missed" in out
    text = ap.stop()
    del text
    aplog = ap.output()
    assert "reached waypoint 3" in aplog, aplog        # W2: item 3 (item 0 is home)


def test_realtime_loop_rate_and_jitter(processes, tmp_path):
    """Real time for 20 s: the control loop runs within 1 % of its nominal 20 Hz; jitter printed."""
    port = free_udp_port()
    stats = tmp_path / "stats.json"
    ap = processes("autopilot", _autopilot(f"udpout:127.0.0.1:{port}", tmp_path, "--rate", 20,
                                           "--stats", str(stats)))
    sitl = processes("sitl", python_module("sitl", "--scenario", RECT, "--vehicle",
                                           f"udpin:127.0.0.1:{port}", "--rate", 20,
                                           "--max-time", 22))
    assert sitl.wait(60) == 0, sitl.output()
    ap.stop()
    s = json.loads(stats.read_text())
    print(f"real time 20 Hz: rate {s['rate_hz']:.3f} Hz, jitter p50 {s['jitter_p50_ms']:.3f} ms, "
          f"p99 {s['jitter_p99_ms']:.3f} ms, max {s['jitter_max_ms']:.3f} ms, "
          f"overruns {s['overruns']}")
    assert abs(s["rate_hz"] - 20.0) / 20.0 < 0.01
    assert "following the simulation clock" not in ap.output()
    assert "failsafe cleared" in ap.output()


def _free_instance():
    """An instance number whose default ports (vehicle 9005 + 10 N, GCS 14550 + 10 N) are free."""
    import random
    import socket
    rng = random.Random()
    for _ in range(200):
        n = rng.randrange(20, 250)   # system id 1 + N must stay <= 255
        try:
            for port in (9005 + 10 * n, 14550 + 10 * n):
                if port > 65535:
                    raise OSError
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                    s.bind(("127.0.0.1", port))
        except OSError:
            continue
        return n
    pytest.skip("no free instance ports")


def test_two_instances_side_by_side(processes, tmp_path):
    """``-I N`` shifts every default port: two pairs run at once with no other flag."""
    a = _free_instance()
    b = a + 1 if a < 253 else a - 1
    sitls = []
    for n in (a, b):
        state = str(tmp_path / f"state{n}")
        _seed_mission(state)
        processes(f"ap{n}", python_module("autopilot", "-I", n, "--state-dir", state, "--home",
                                          HOME, "--auto"))
        sitls.append(processes(f"sitl{n}", python_module("sitl", "-I", n, "--scenario", RECT,
                                                         "--lockstep", "--max-time", 60)))
    for s in sitls:
        assert s.wait(90) == 0, s.output()
        assert "600 frames, 0 missed" in s.output(), s.output()
        # Each SITL talked to its own autopilot: system id 1 + N.
    assert f"(system {a + 1})" in sitls[0].output()
    assert f"(system {b + 1})" in sitls[1].output()


def test_sitl_killed_autopilot_fails_safe(processes, tmp_path):
    """SITL killed: the autopilot reports the vehicle link's loss and fails safe; it keeps
    running (and would resume when measurements return)."""
    port = free_udp_port()
    ap = processes("autopilot", _autopilot(f"udpout:127.0.0.1:{port}", tmp_path))
    sitl = processes("sitl", python_module("sitl", "--scenario", RECT, "--speedup", 5,
                                           "--vehicle", f"udpin:127.0.0.1:{port}"))
    assert wait_for(lambda: "failsafe cleared" in ap.output(), 30), ap.output()
    sitl.kill()
    assert wait_for(lambda: "vehicle link lost" in ap.output(), 10), ap.output()
    out = ap.output()
    assert "rudder centred, sail eased" in out.split("failsafe cleared", 1)[1]
    assert ap.alive()


def test_autopilot_killed_sitl_reports_and_exits(processes, tmp_path):
    """Autopilot killed in lockstep: the SITL reports the loss, pauses, and with
    ``--exit-on-loss`` exits with status 3."""
    port = free_udp_port()
    ap = processes("autopilot", _autopilot(f"udpout:127.0.0.1:{port}", tmp_path))
    sitl = processes("sitl", python_module("sitl", "--scenario", RECT, "--lockstep", "--vehicle",
                                           f"udpin:127.0.0.1:{port}", "--exit-on-loss", 2))
    assert wait_for(lambda: "autopilot connected" in sitl.output(), 30), sitl.output()
    time.sleep(1.0)
    ap.kill()
    assert sitl.wait(20) == 3
    assert "autopilot lost" in sitl.output()


def _pty_pair_bridge(stop):
    """Two pseudo-terminals joined back to back by a relay thread: returns their device paths.
    Each process opens one as its serial port, as it would a USB serial adapter."""
    m1, s1 = os.openpty()
    m2, s2 = os.openpty()
    paths = (os.ttyname(s1), os.ttyname(s2))

    def relay():
        while not stop.is_set():
            r, _, _ = select.select([m1, m2], [], [], 0.1)
            for fd in r:
                try:
                    data = os.read(fd, 4096)
                except OSError:
                    continue
                os.write(m2 if fd == m1 else m1, data)

    t = threading.Thread(target=relay, daemon=True)
    t.start()
    return paths, (m1, s1, m2, s2), t


def test_serial_vehicle_link_over_pty(processes, tmp_path):
    """The vehicle link over a serial line (pseudo-terminal pair), as a real boat would use."""
    stop = threading.Event()
    (dev_sitl, dev_ap), fds, thread = _pty_pair_bridge(stop)
    try:
        processes("autopilot", _autopilot(f"{dev_ap},115200", tmp_path))
        sitl = processes("sitl", python_module("sitl", "--scenario", RECT, "--lockstep",
                                               "--vehicle", f"{dev_sitl},115200",
                                               "--max-time", 30,
                                               # What is tested is that every frame crosses the
                                               # serial line; the default 1 s lockstep wait can
                                               # elapse once on a loaded 2-core machine (seen in
                                               # CI: 1 of 300 frames), which is a timing fact.
                                               "--frame-timeout", 10))
        assert sitl.wait(90) == 0, sitl.output()
        assert "300 frames, 0 missed" in sitl.output(), sitl.output()
    finally:
        stop.set()
        thread.join(2)
        for fd in fds:
            os.close(fd)


@pytest.fixture(scope="module")
def rectangle_both_paths(tmp_path_factory):
    """The rectangle through the full stack in lockstep (mission uploaded through the mission
    protocol, MISSION_START) and in process, same seed."""
    from tools.run import run_in_process, run_processes
    from tools.scenario import load_scenario

    sc = load_scenario(RECT)
    d = tmp_path_factory.mktemp("rect")
    udp = run_processes(sc, json_path=str(d / "rect.json"))
    inproc = run_in_process(sc)
    return udp, inproc


def test_rectangle_completes_in_lockstep_over_udp(rectangle_both_paths):
    udp, _ = rectangle_both_paths
    st = udp["processes"]["sitl_stats"]
    print(f"lockstep over UDP: complete {udp['mission_complete']} in {udp['travel_time_s']} s, "
          f"waypoints {udp['waypoints_reached']}, {st['frames']} frames, "
          f"{st['missed_frames']} missed, RTF {st['real_time_factor']:.0f}")
    assert udp["mission_complete"]
    assert [w for w in udp["waypoints_reached"] if w >= 1] == [1, 2, 3, 4]
    assert st["missed_frames"] == 0
    assert udp["processes"]["exit_codes"] == {"autopilot": 0, "sitl": 0}


def test_lockstep_matches_in_process(rectangle_both_paths):
    """Same seed, same records and quantisation: arrival times within 1 s (0.3 % on long legs), every leg's
    cross-track RMS within 5 %."""
    udp, ip = rectangle_both_paths
    print("arrival times (udp, in-process):", udp["waypoint_times_s"], ip["waypoint_times_s"])
    assert udp["waypoints_reached"] == ip["waypoints_reached"]
    for a, b in zip(udp["waypoint_times_s"], ip["waypoint_times_s"]):
        # 1 s, or 0.3 % of the time: the last leg beats 650 s with 14 tacks, and since the
        # corridor narrows to the lay line at its end (docs/guidance.md#finish-on-the-point) a
        # last tack one period earlier or later moves the arrival by up to 2 s.
        assert abs(a - b) <= max(1.0, 0.003 * b)
    assert len(udp["legs"]) == len(ip["legs"])
    for la, lb in zip(udp["legs"], ip["legs"]):
        print(f"leg {la['from']}: xte rms {la['xte_rms_m']:.4f} vs {lb['xte_rms_m']:.4f} m")
        assert abs(la["xte_rms_m"] - lb["xte_rms_m"]) <= 0.05 * lb["xte_rms_m"]
