"""ArduPilot's JSON physics-backend protocol (sitl/ardupilot_json.py) over real UDP sockets, and,
with an ``ardurover`` SITL binary present, ArduPilot Rover sailing this yacht.

The protocol tests run the backend in a thread of this process on a free loopback port and speak
to it as ArduPilot does: binary servo packets in, one JSON line back per packet. The ArduPilot
tests need the binary (``--ardupilot PATH`` of tools.run, or ``$ARDUPILOT_SITL``); without it they
skip with the reason.
"""
import json
import math
import os
import socket
import threading

import pytest

from sitl.ardupilot_json import (DEFAULT_PARM, GRAVITY, MAGIC_16, MAGIC_32, JsonBackend,
                                 ServoMap, parse_servo_packet, read_parm, servo_packet)
from sitl.simulation import Simulation

CALM = {"wind": {"speed_mps": 6.0, "from_deg": 90.0, "gusts": False}, "waves": {"enabled": False}}
FRAME_DT = 1.0 / read_parm(DEFAULT_PARM)["SIM_RATE_HZ"]
QUIET = {"anemometer": {"angle_noise_deg": 0.0, "speed_noise_mps": 0.0}}


def strict_json(line: bytes) -> dict:
    """Parse one state line strictly: ASCII, newline-framed, compact (no whitespace at all),
    no duplicate keys, no NaN or infinity."""
    assert line.startswith(b"\n") and line.endswith(b"\n"), line
    body = line[1:-1]
    assert b"\n" not in body and b" " not in body and b"\t" not in body, body
    text = body.decode("ascii")

    def no_dupes(pairs):
        keys = [k for k, _ in pairs]
        assert len(keys) == len(set(keys)), keys
        return dict(pairs)

    def bad_constant(name):
        raise ValueError(f"non-finite number {name} in {text}")

    return json.loads(text, object_pairs_hook=no_dupes, parse_constant=bad_constant)


class Backend:
    """A JsonBackend in a thread on a free port, with a client socket playing ArduPilot."""

    def __init__(self, tmp_path, initial=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                 environment=CALM, sensors=QUIET, hold=False):
        def make():
            return Simulation(list(initial), 38.87, 121.53, environment, sensors, seed=3,
                              physics_dt=0.05)

        self.truth = tmp_path / "truth.csv"
        self.backend = JsonBackend(make, ServoMap(read_parm(DEFAULT_PARM)), port=0,
                                   truth_path=str(self.truth), hold=hold)
        self.thread = threading.Thread(target=self.backend.run, daemon=True)
        self.thread.start()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.addr = ("127.0.0.1", self.backend.port)

    def send_raw(self, data):
        self.sock.sendto(data, self.addr)
        line, _ = self.sock.recvfrom(65536)
        return line

    def frame(self, count, pwm=(1500, 1500, 1500, 1500), channels=16):
        return strict_json(self.send_raw(servo_packet(count, pwm, channels=channels)))

    def close(self):
        self.backend.stop_requested = True
        self.thread.join(5.0)
        self.sock.close()
        assert not self.thread.is_alive()


@pytest.fixture
def backend(tmp_path):
    made = []

    def start(**kw):
        b = Backend(tmp_path, **kw)
        made.append(b)
        return b

    yield start
    for b in made:
        b.close()


def test_servo_packets_16_and_32_channels():
    pwm = list(range(1001, 1017))
    p16 = parse_servo_packet(servo_packet(7, pwm, frame_rate=400))
    assert (p16.magic, p16.frame_rate, p16.frame_count, p16.pwm) == (MAGIC_16, 400, 7, tuple(pwm))
    assert len(servo_packet(7, pwm)) == 8 + 2 * 16
    pwm32 = list(range(1001, 1033))
    p32 = parse_servo_packet(servo_packet(2 ** 32 - 1, pwm32, channels=32))
    assert (p32.magic, p32.frame_count, p32.pwm) == (MAGIC_32, 2 ** 32 - 1, tuple(pwm32))
    assert len(servo_packet(1, pwm32, channels=32)) == 8 + 2 * 32
    for bad in (b"", b"\x1aH", servo_packet(1, pwm)[:-2], b"\x00\x00" + servo_packet(1, pwm)[2:]):
        with pytest.raises(ValueError):
            parse_servo_packet(bad)


def test_servo_map_from_the_shipped_parameters():
    m = ServoMap(read_parm(DEFAULT_PARM))
    assert m.rudder[0] == 1 and m.sail[0] == 4
    lim = math.radians(35.0)
    pwm = [1500, 0, 0, 1000]
    assert m.rudder_rad(pwm, -lim, lim) == 0.0
    assert m.rudder_rad([2000], -lim, lim) == pytest.approx(lim)       # right = starboard
    assert m.rudder_rad([1000], -lim, lim) == pytest.approx(-lim)
    assert m.rudder_rad([1750], -lim, lim) == pytest.approx(lim / 2)
    assert m.rudder_rad([0], -lim, lim) is None                         # not driven
    assert m.sheet_rad(pwm, 0.0, math.pi / 2) == 0.0                     # sheeted in
    assert m.sheet_rad([0, 0, 0, 2000], 0.0, math.pi / 2) == pytest.approx(math.pi / 2)
    assert m.sheet_rad([0, 0, 0, 1500], 0.0, math.pi / 2) == pytest.approx(math.pi / 4)
    reversed_map = ServoMap({**read_parm(DEFAULT_PARM), "SERVO1_REVERSED": 1})
    assert reversed_map.rudder_rad([2000], -lim, lim) == pytest.approx(-lim)
    with pytest.raises(ValueError, match="89"):
        ServoMap({"SERVO1_FUNCTION": 26})


def test_state_line_fields_frames_and_signs(backend):
    """Heading east at 3 m/s, heeled 10 deg to starboard, turning to starboard: the fields,
    their frames and signs as ArduPilot reads them, over a real UDP socket."""
    phi, psi, u, r = math.radians(10.0), math.radians(90.0), 3.0, math.radians(2.0)
    b = backend(initial=(5.0, -7.0, phi, psi, u, 0.0, 0.0, r))
    first = b.frame(1)
    assert set(first) == {"timestamp", "imu", "position", "velocity", "attitude", "windvane"}
    assert set(first["imu"]) == {"gyro", "accel_body"}
    assert first["timestamp"] == 0.0
    assert first["position"] == [5.0, -7.0, 0.0]
    assert first["attitude"] == pytest.approx([phi, 0.0, psi])
    vn, ve, vd = first["velocity"]
    assert (vn, vd) == (pytest.approx(0.0, abs=1e-9), 0.0) and ve == pytest.approx(u)
    # The wind comes from the east, the boat heads east: the apparent wind is from dead ahead.
    assert first["windvane"]["direction"] == pytest.approx(0.0, abs=0.05)
    assert first["windvane"]["speed"] == pytest.approx(6.0 + u, rel=0.05)
    states = [b.frame(k) for k in range(2, 40)]
    dt = states[1]["timestamp"] - states[0]["timestamp"]
    assert dt == pytest.approx(FRAME_DT, abs=1e-9)          # 50 frames per second
    for a, c in zip(states, states[1:]):
        assert c["timestamp"] == pytest.approx(a["timestamp"] + dt, abs=1e-6)
        # The gyro is consistent with the Euler angles sent: p = d roll/dt, and with pitch 0
        # q = d yaw/dt sin(roll), r = d yaw/dt cos(roll).
        d_roll = (c["attitude"][0] - a["attitude"][0]) / dt
        d_yaw = math.remainder(c["attitude"][2] - a["attitude"][2], 2 * math.pi) / dt
        p, q, rr = c["imu"]["gyro"]
        roll = c["attitude"][0]
        assert p == pytest.approx(d_roll, abs=1e-3)
        assert q == pytest.approx(d_yaw * math.sin(roll), abs=1e-3)
        assert rr == pytest.approx(d_yaw * math.cos(roll), abs=1e-3)
        # Position follows the velocity sent.
        assert c["position"][1] - a["position"][1] == pytest.approx(c["velocity"][1] * dt,
                                                                     abs=1e-6)
    s = states[-1]
    assert s["attitude"][1] == 0.0 and s["position"][2] == 0.0 and s["velocity"][2] == 0.0
    # Specific force: about -g cos(roll) down the mast, -g sin(roll) on the body y axis
    # (heeled to starboard, gravity pulls toward +y), plus the small hull accelerations.
    fx, fy, fz = s["imu"]["accel_body"]
    roll = s["attitude"][0]
    assert fz == pytest.approx(-GRAVITY * math.cos(roll), abs=0.5)
    assert fy == pytest.approx(-GRAVITY * math.sin(roll), abs=0.5)
    assert abs(fx) < 1.0


def test_at_rest_specific_force_is_minus_g(backend):
    b = backend(environment={"wind": {"speed_mps": 0.0, "gusts": False},
                             "waves": {"enabled": False}})
    for k in range(1, 20):
        s = b.frame(k, pwm=(1500, 0, 0, 2000))
    assert s["imu"]["accel_body"] == pytest.approx([0.0, 0.0, -GRAVITY], abs=1e-6)
    assert s["imu"]["gyro"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


def test_resent_frame_does_not_advance_the_plant(backend, tmp_path):
    b = backend(initial=(0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0))
    for k in range(1, 10):
        last = b.send_raw(servo_packet(k, (1500, 0, 0, 1500)))
    steps = b.backend.sim.steps
    for _ in range(5):                                        # ArduPilot's resends
        assert b.send_raw(servo_packet(9, (1500, 0, 0, 1500))) == last
    assert b.backend.sim.steps == steps and b.backend.resends == 5
    nxt = strict_json(b.send_raw(servo_packet(10, (1500, 0, 0, 1500))))
    assert nxt["timestamp"] == pytest.approx(strict_json(last)["timestamp"] + FRAME_DT, abs=1e-6)


def test_frame_count_reset_restarts_the_simulation(backend):
    b = backend(initial=(10.0, 20.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0))
    first = b.frame(1)
    for k in range(2, 200):
        later = b.frame(k, pwm=(1800, 0, 0, 1300))
    assert later["timestamp"] > 3.0 and later["position"][0] > 15.0
    again = b.frame(1)                                        # ArduPilot restarted
    assert b.backend.restarts == 1
    assert again == first
    assert b.frame(2)["timestamp"] == pytest.approx(FRAME_DT, abs=1e-6)
    # The truth log restarts too: it describes the current run from t = 0.
    for k in range(3, 40):
        b.frame(k)
    b.backend.stop_requested = True
    b.thread.join(5.0)
    rows = b.truth.read_text().splitlines()
    assert rows[0].startswith("t,north,east")
    times = [float(r.split(",")[0]) for r in rows[1:]]
    assert times[0] == 0.0 and times == sorted(times) and times[-1] < 1.0


def test_servo_commands_drive_the_plant_servos(backend):
    b = backend(initial=(0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0))
    for k in range(1, 10):
        b.frame(k, pwm=(2000, 0, 0, 1000), channels=32)
    sim = b.backend.sim
    assert sim.rudder.command == pytest.approx(sim.rudder.max_angle)
    assert sim.sail.command == pytest.approx(0.0)
    assert b.backend.channels == 32
    for k in range(10, 20):
        b.frame(k, pwm=(1250, 0, 0, 2000))
    assert sim.rudder.command == pytest.approx(sim.rudder.min_angle / 2)
    assert sim.sail.command == pytest.approx(sim.sail.max_angle)


def test_garbage_is_ignored_and_held_start_waits_for_release(backend):
    b = backend(initial=(0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0), hold=True)
    b.sock.sendto(b"not a servo packet", b.addr)
    held = [b.frame(k) for k in range(1, 30)]
    assert b.backend.bad_packets == 1
    assert all(s["position"] == [0.0, 0.0, 0.0] and s["velocity"] == [0.0, 0.0, 0.0]
               for s in held)
    assert held[-1]["timestamp"] > held[0]["timestamp"]       # ArduPilot's clock runs
    assert b.backend.sim.steps == 0
    b.backend.release_requested = True
    moving = [b.frame(k) for k in range(30, 60)]
    assert moving[-1]["position"][0] > 0.5 and b.backend.sim.steps > 5
    assert b.backend.stats()["release_timestamp_s"] == pytest.approx(
        held[-1]["timestamp"] + FRAME_DT, abs=1e-6)


def test_encode_line_is_compact_json_of_the_record():
    from sitl.ardupilot_json import encode_line, state_record
    rec = state_record(12.5, 1.0, -2.0, 0.1, -3.0, 0.5, 4.0, 0.01, -0.02, 0.3, -0.4, 1.2, 7.5)
    line = encode_line(rec)
    back = strict_json(line)            # compact, newline-framed, no duplicates, finite
    assert list(back) == list(rec) and back["timestamp"] == rec["timestamp"]   # order; exact

    def flat(r):
        return [*r["imu"]["gyro"], *r["imu"]["accel_body"], *r["position"], *r["velocity"],
                *r["attitude"], r["windvane"]["direction"], r["windvane"]["speed"]]
    assert flat(back) == pytest.approx(flat(rec), rel=1e-9, abs=1e-12)      # 10 digits
    with pytest.raises(ValueError):
        encode_line(state_record(math.nan, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))


# --- with the ardurover SITL binary --------------------------------------------------------
def _ardurover():
    from tools.ardupilot import ArduPilotNotFound, find_ardurover
    try:
        return find_ardurover()
    except ArduPilotNotFound as exc:
        pytest.skip(f"ArduPilot Rover SITL binary not available: {exc}")


SMALL_RECTANGLE = os.path.join(os.path.dirname(__file__), "data", "ardupilot_rectangle.yaml")


def _sail_rectangle(path, tmp_path, wall_timeout_s):
    """ArduPilot sails a rectangle scenario to its last waypoint, every leg in its wind zone,
    scored from the truth log; returns the summary."""
    _ardurover()
    from tools.ardupilot import run_ardupilot
    from tools.scenario import load_scenario

    res = run_ardupilot(load_scenario(path), "ardupilot", json_path=str(tmp_path / "rect.json"),
                        wall_timeout_s=wall_timeout_s)
    assert res["mission_complete"], (res["sim_time_s"], res["waypoints_reached"],
                                     res["ardupilot"]["status_texts"][-10:])
    assert res["waypoints_reached"] == [1, 2, 3, 4]
    assert res["waypoint_times_s"] == sorted(res["waypoint_times_s"])
    assert [leg["from"] for leg in res["legs"]] == [0, 1, 2, 3]
    zones = [max(leg["mode_fraction"], key=leg["mode_fraction"].get) for leg in res["legs"]]
    assert zones == ["crosswind", "downwind", "crosswind", "upwind"]
    assert res["legs"][3]["tacks"] >= 1                        # beat up the upwind leg
    assert res["processes"]["sitl_stats"]["restarts"] == 0
    assert res["processes"]["sitl_stats"]["bad_packets"] == 0
    return res


def test_rectangle_completes_under_ardupilot(tmp_path):
    """ArduPilot Rover sails the (quarter-size) rectangle through the two processes: mission
    upload, arm, AUTO, every waypoint, scored from the truth log like the other controllers."""
    res = _sail_rectangle(SMALL_RECTANGLE, tmp_path, wall_timeout_s=120)
    assert 0 < res["travel_time_s"] < 900
    assert res["max_heel_deg"] < 40
    assert (tmp_path / "rect.csv").exists()
    texts = " ".join(t["text"] for t in res["ardupilot"]["status_texts"])
    assert "Reached waypoint" in texts
    out = (tmp_path / "rect_run" / "ardurover.out").read_text()
    for field in ("timestamp", "gyro", "accel_body", "position", "attitude", "velocity",
                  "windvane: direction", "windvane: speed"):
        assert field in out, f"ArduPilot did not read {field!r} from the JSON lines"


FULL_RECTANGLE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                              "missions", "paper_rectangle.yaml")


def test_full_rectangle_completes_under_ardupilot(tmp_path):
    """The paper's full-size rectangle (600 m and 1800 m legs, the paper's gusts and sea state)
    sailed by ArduPilot through the two processes, to the last waypoint: 1,398 simulated
    seconds (22 tacks up the last leg). At the lockstep's 40-60x that is 25-35 s of sailing
    plus about 15 s of start-up and arming on an idle 2-core machine; at a load average of 13
    it took 570 s, hence the generous wall limit (the result, not the speed, is checked)."""
    _sail_rectangle(FULL_RECTANGLE, tmp_path, wall_timeout_s=900)


def test_resends_and_restart_with_real_ardurover(tmp_path, processes):
    """A paused backend makes ardurover resend its frame (answered without stepping); a killed
    and restarted ardurover (frame count back to 0) restarts the simulation and its truth log."""
    import signal
    import time

    from tools.ardupilot import ArduRover, BASE_PARM, _wait_output, free_instance
    from tools.hil import python_module

    binary = _ardurover()
    n = free_instance()
    truth, stats = tmp_path / "truth.csv", tmp_path / "stats.json"
    backend = processes("sitl", python_module(
        "sitl", "--ardupilot-json", "-I", n, "--scenario", SMALL_RECTANGLE, "--truth", truth,
        "--stats", stats))
    assert _wait_output(backend, "waiting for ArduPilot", 30)
    rovers = []

    def start_rover(k):
        rover = ArduRover(binary, n, 38.87, 121.53, 0.0, [BASE_PARM],
                          str(tmp_path / f"ardurover{k}.out"))
        rovers.append(rover)
        assert _wait_output(rover, "Waiting for connection", 30), rover.output()
        client = socket.create_connection(("127.0.0.1", rover.mavlink_port), timeout=10)
        assert _wait_output(rover, "JSON received", 30), rover.output()
        return rover, client

    try:
        rover, client = start_rover(1)
        time.sleep(1.0)
        os.kill(backend.pid, signal.SIGSTOP)          # the physics stops answering
        time.sleep(2.5)
        os.kill(backend.pid, signal.SIGCONT)
        time.sleep(1.0)
        assert "resending servos" in rover.output()
        rover.stop()
        client.close()
        rover, client = start_rover(2)               # a new ArduPilot: frame count from 0
        time.sleep(1.0)
        rover.stop()
        client.close()
    finally:
        for r in rovers:
            r.stop()
    backend.stop()
    s = json.loads(stats.read_text())
    assert s["resends"] >= 1 and s["restarts"] == 1 and s["bad_packets"] == 0
    times = [float(r.split(",")[0]) for r in truth.read_text().splitlines()[1:]]
    assert times[0] == 0.0 and times == sorted(times)
    assert all(abs(b - a - 0.1) < 1e-6 for a, b in zip(times, times[1:]))
    assert s["sim_time_s"] == pytest.approx(times[-1], abs=0.11)


def test_tacks_and_gybes_read_off_the_truth():
    from tools.ardupilot import count_board_changes
    d = math.radians
    # Wind from the north: heading 45 -> -45 through 0 is a tack; -135 -> 135 through 180 a gybe;
    # a wobble about dead downwind that stays within the band is neither.
    headings = [45, 20, 5, -10, -30, -45, -90, -135, -160, -175, 175, 160, 135, 170, 190, 172]
    t = list(range(len(headings)))
    events = count_board_changes(t, [d(h) for h in headings], [0.0] * len(t), [2] * len(t))
    assert [e[2] for e in events] == ["tack", "gybe"]
    assert events[0][:2] == (4, 2) and events[1][:2] == (11, 2)


def test_campaign_spec_accepts_ardupilot_and_refuses_its_gain_overrides():
    pytest.importorskip("pyarrow")
    from tools.campaign import SpecError, expand, parse_spec
    base = {"name": "ap", "scenarios": [SMALL_RECTANGLE], "seeds": [1, 2],
            "controllers": ["paper", "ardupilot", "ardupilot-stock"]}
    spec = parse_spec(base, path=SMALL_RECTANGLE)
    assert [t.controller for t in expand(spec)].count("ardupilot") == 2
    with pytest.raises(SpecError, match="ArduPilot"):
        parse_spec({**base, "controllers": ["ardupilot"],
                    "overrides": {"grid": {"gains.steer_rate_p": [1.0, 2.0]}}},
                   path=SMALL_RECTANGLE)


def test_campaign_runs_ardupilot(tmp_path):
    """One campaign run of ArduPilot on the small rectangle, its first 100 s: a row like any
    other (the whole rectangle is the test above)."""
    pytest.importorskip("pyarrow")
    _ardurover()
    from tools.campaign import parse_spec, read_table, run_campaign
    spec = parse_spec({"name": "ap", "scenarios": [SMALL_RECTANGLE], "seeds": [1],
                       "controllers": ["ardupilot"], "wall_timeout_s": 120, "max_time_s": 100},
                      path=SMALL_RECTANGLE)
    stats = run_campaign(spec, str(tmp_path / "c"), workers=1)
    assert stats["ran"] == 1 and stats["errors"] == 0
    rows = read_table(str(tmp_path / "c")).to_pylist()
    assert rows[0]["controller"] == "ardupilot" and rows[0]["status"] == "incomplete"
    assert rows[0]["sim_time_s"] == pytest.approx(100.0, abs=0.2)
    assert rows[0]["n_waypoints_reached"] >= 1 and rows[0]["leg0_reached_s"] > 0


def test_scenario_document_round_trip(tmp_path):
    """A scenario built in memory (a campaign's, with overrides) reaches the backend whole."""
    import yaml

    from tools.ardupilot import scenario_document
    from tools.scenario import load_scenario
    sc = load_scenario(SMALL_RECTANGLE, overrides={
        "environment": {"wind": {"speed_mps": 6.0, "from_deg": 200.0, "gusts": False}},
        "initial_state": {"north_m": 3, "east_m": 4, "heading_deg": 30, "heel_deg": 5,
                          "surge_mps": 2, "sheet_deg": 40},
        "simulation": {"seed": 7, "max_time_s": 123}})
    path = tmp_path / "sc.yaml"
    path.write_text(yaml.safe_dump(scenario_document(sc)))
    back = load_scenario(str(path))
    for field in ("home_lat_deg", "home_lon_deg", "waypoints", "environment", "sensors", "seed",
                  "physics_dt_s", "control_rate_hz", "max_time_s", "initial_sheet_deg",
                  "set_speed_mps", "acceptance_radius_m"):
        assert getattr(back, field) == getattr(sc, field), field
    assert back.initial_state == pytest.approx(sc.initial_state, abs=1e-12)


def test_missing_binary_is_a_clear_error(tmp_path, monkeypatch):
    from tools.ardupilot import ENV_VAR, ArduPilotNotFound, find_ardurover
    monkeypatch.delenv(ENV_VAR, raising=False)
    with pytest.raises(ArduPilotNotFound, match="--ardupilot PATH or set ARDUPILOT_SITL"):
        find_ardurover()
    with pytest.raises(ArduPilotNotFound, match="not an executable"):
        find_ardurover(str(tmp_path / "nothing"))


def test_run_cli_without_binary_says_what_to_do(tmp_path):
    import subprocess
    import sys
    env = {k: v for k, v in os.environ.items() if k != "ARDUPILOT_SITL"}
    p = subprocess.run([sys.executable, "-m", "tools.run", SMALL_RECTANGLE, "--controller",
                        "ardupilot", "--json", str(tmp_path / "r.json")], capture_output=True,
                       text=True, env=env, timeout=60,
                       cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert p.returncode == 2
    assert "--ardupilot PATH or set ARDUPILOT_SITL" in p.stderr
