"""Faults and bad input: the hardened hardware-in-the-loop suite (issue 6; docs/faults.md).

Every case runs the SITL and the autopilot as real processes over loopback UDP, in lockstep or
under ``--speedup`` so that minutes of sailing take seconds, and prints its numbers
(``pytest -s tests/test_faults.py``). The ground station is this test: a pymavlink connection on
the autopilot's GCS link (``--gcs udpin:127.0.0.1:PORT``), system 255, component 190.
"""
import json
import math
import os
import random
import signal
import socket
import time

os.environ["MAVLINK20"] = "1"        # pymavlink reads it when a dialect is chosen

import pytest
import yaml

import mavlink_bridge.links  # noqa: F401  (sets MAVLink 2 before pymavlink's mavutil)
from mavlink_bridge.dialect import sailboat as sbmav
from mavlink_bridge.mission_protocol import MissionClient
from pymavlink import mavutil
from tools.hil import free_udp_port, python_module, wait_for
from tools.impair import Impairment, UdpRelay

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECT = os.path.join(ROOT, "missions", "paper_rectangle.yaml")
CROSS = os.path.join(ROOT, "missions", "paper_comparative_crosswind.yaml")
HOME = "38.87,121.53"
SYSID = 1                       # the autopilot's and the board's system id (instance 0)
GCS_IDS = (255, 190)            # this test as a ground station
BOARD_COMPONENT = 158           # the SITL's component on the vehicle link
AUTO, HOLD, MANUAL = 10, 4, 0   # ArduPilot Rover mode numbers
ARMED_FLAG = sbmav.MAV_MODE_FLAG_SAFETY_ARMED
MAV_STATE_CRITICAL = 5
SENSOR_GPS = 0x20               # MAV_SYS_STATUS_SENSOR_GPS
SENSOR_AIRSPEED = 0x10          # MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE (the anemometer)
CMD_WAYPOINT, CMD_LOITER, CMD_SPEED = 16, 17, 178


# ---------------------------------------------------------------------------------------------
# Scenarios, missions, processes
# ---------------------------------------------------------------------------------------------
def scenario_file(tmp_path, name, base=RECT, waypoints=None, **simulation):
    """A copy of a scenario YAML with other waypoints and simulation settings; its path."""
    with open(base, encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    data["name"] = name
    if waypoints is not None:
        data["waypoints"] = [list(w) for w in waypoints]
    data["simulation"].update(simulation)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return str(path)


def mission_items(scenario):
    """The scenario's mission as the protocol's items (seq 0 DO_CHANGE_SPEED, then waypoints)."""
    from tools.mission import load_mission_file
    from tools.scenario import export_waypoints, load_scenario

    path = os.path.splitext(scenario)[0] + ".waypoints"
    export_waypoints(load_scenario(scenario), path)
    return list(load_mission_file(path).items)


def seed_mission(state_dir, scenario):
    """Put a scenario's mission in an autopilot's store, as a previous upload would have."""
    from mavlink_bridge.mission import MissionStore

    os.makedirs(state_dir, exist_ok=True)
    MissionStore(os.path.join(state_dir, "mission.json")).replace(mission_items(scenario), 0)


def mission_key(items):
    """What a mission is, without the download's ``current`` flag."""
    return [(i.seq, i.frame, i.command, i.autocontinue, i.param1, i.param2, i.param3, i.param4,
             i.x, i.y) for i in items]


def autopilot_argv(vehicle_url, state_dir, gcs_port, *extra):
    return python_module("autopilot", "--vehicle", vehicle_url, "--gcs",
                         f"udpin:127.0.0.1:{gcs_port}", "--state-dir", state_dir, "--home", HOME,
                         *extra)


def sitl_argv(scenario, port, *extra):
    return python_module("sitl", "--scenario", scenario, "--vehicle", f"udpin:127.0.0.1:{port}",
                         *extra)


def lines_with(text, marker):
    return [line for line in text.splitlines() if marker in line]


def reached_sequence(output):
    """Mission items reported reached, in order, from the autopilot's output."""
    return [int(line.rsplit(" ", 1)[1]) for line in lines_with(output, "reached waypoint ")]


def read_json(path):
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def read_csv(path):
    import csv
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# ---------------------------------------------------------------------------------------------
# The ground station
# ---------------------------------------------------------------------------------------------
class GroundStation:
    """A pymavlink ground station on the autopilot's GCS link; remembers status texts,
    heartbeats, SYS_STATUS and mission events with their arrival (monotonic) time."""

    KEPT = ("STATUSTEXT", "HEARTBEAT", "SYS_STATUS", "MISSION_ITEM_REACHED", "MISSION_CURRENT",
            "COMMAND_ACK", "MISSION_ACK", "MISSION_REQUEST_INT", "PARAM_VALUE", "PARAM_ERROR")

    def __init__(self, port, ids=GCS_IDS, key=None, heartbeats=True, mav_type=6):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=ids[0],
                                               source_component=ids[1], dialect="ardupilotmega")
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.mav = self.conn.mav
        self.ids = ids
        self.heartbeats = heartbeats
        self.mav_type = mav_type          # 6 MAV_TYPE_GCS; 18 (a companion) is no ground station
        self.log = []
        self.last_heartbeat_sent = None
        self._next_heartbeat = 0.0
        self.conn.message_hooks.append(self._keep)

    def _keep(self, conn, msg):
        if msg.get_type() in self.KEPT and msg.get_srcSystem() == SYSID:
            self.log.append((time.monotonic(), msg))

    def heartbeat(self):
        self.mav.heartbeat_send(self.mav_type, 8, 0, 0, 4)      # MAV_AUTOPILOT_INVALID, ACTIVE
        self.last_heartbeat_sent = time.monotonic()
        self._next_heartbeat = self.last_heartbeat_sent + 1.0

    def pump(self, seconds=0.0, until=None):
        """Receive (and send GCS heartbeats at 1 Hz) for ``seconds`` or until ``until()``."""
        end = time.monotonic() + seconds
        while True:
            if self.heartbeats and time.monotonic() >= self._next_heartbeat:
                self.heartbeat()
            if until is not None and until():
                return True
            remaining = end - time.monotonic()
            if remaining <= 0:
                return until is None
            self.conn.recv_match(blocking=True, timeout=min(remaining, 0.05))

    def of(self, mtype, since=0.0):
        return [m for t, m in self.log if t >= since and m.get_type() == mtype]

    def _statustexts(self, since=0.0):
        """(arrival time, severity, text) of the STATUSTEXTs, chunks (same ``id``) joined."""
        out, pending = [], {}
        for t, m in self.log:
            if t < since or m.get_type() != "STATUSTEXT":
                continue
            if not m.id:
                out.append((t, m.severity, m.text))
                continue
            first_t, parts = pending.setdefault(m.id, (t, []))
            parts.append(m.text)
            if len(m.text) < 50:                 # the last chunk is the one shorter than 50
                out.append((first_t, m.severity, "".join(parts)))
                del pending[m.id]
        return out

    def texts(self, since=0.0):
        return [text for _, _, text in self._statustexts(since)]

    def text_time(self, fragment, since=0.0):
        return next((t for t, _, text in self._statustexts(since) if fragment in text), None)

    def severities(self, fragment):
        return [severity for _, severity, text in self._statustexts() if fragment in text]

    def wait_text(self, fragment, timeout, since=0.0):
        return self.pump(timeout, lambda: self.text_time(fragment, since) is not None)

    def last_heartbeat(self):
        hbs = self.of("HEARTBEAT")
        return hbs[-1] if hbs else None

    def connect(self, timeout=30.0):
        assert self.pump(timeout, lambda: self.last_heartbeat() is not None), "no heartbeat"

    def mode(self):
        """(custom_mode, armed) of the newest heartbeat, after a fresh one has arrived."""
        since = time.monotonic()
        assert self.pump(3.0, lambda: self.of("HEARTBEAT", since)), "no heartbeat"
        hb = self.of("HEARTBEAT", since)[-1]
        return hb.custom_mode, bool(hb.base_mode & ARMED_FLAG)

    def client(self):
        return MissionClient(self.conn, SYSID, 1)

    def command(self, command, *params, timeout=3.0):
        """COMMAND_LONG -> the result of its COMMAND_ACK (None without one)."""
        values = [float(p) for p in params] + [0.0] * (7 - len(params))
        since = time.monotonic()
        self.mav.command_long_send(SYSID, 1, command, 0, *values)
        def acks():
            return [a for a in self.of("COMMAND_ACK", since) if a.command == command]
        return acks()[-1].result if self.pump(timeout, acks) else None

    def param(self, name, timeout=3.0):
        since = time.monotonic()
        self.mav.param_request_read_send(SYSID, 1, name.encode(), -1)
        def values():
            return [v for v in self.of("PARAM_VALUE", since) if v.param_id == name]
        return values()[-1].param_value if self.pump(timeout, values) else None

    def param_set(self, name, value, timeout=3.0):
        """PARAM_SET -> (the PARAM_VALUE answered or None, the PARAM_ERROR answered or None)."""
        since = time.monotonic()
        self.mav.param_set_send(SYSID, 1, name.encode(), value, 9)
        def values():
            return [v for v in self.of("PARAM_VALUE", since) if v.param_id == name]

        def errors():
            return [e for e in self.of("PARAM_ERROR", since) if e.param_id == name]

        self.pump(timeout, lambda: values() or errors())
        self.pump(0.05)
        return (values() or [None])[-1], (errors() or [None])[-1]

    def param_list(self, timeout=10.0):
        """Every parameter, name -> value (PARAM_REQUEST_LIST)."""
        since = time.monotonic()
        self.mav.param_request_list_send(SYSID, 1)

        def done():
            values = self.of("PARAM_VALUE", since)
            return values and len({v.param_index for v in values}) >= values[0].param_count

        assert self.pump(timeout, done), "parameter list incomplete"
        return {v.param_id: v.param_value for v in self.of("PARAM_VALUE", since)}

    def close(self):
        self.conn.close()


def raw_upload(gcs, items, count=None, timeout=3.0):
    """Upload with hand-made item messages: ``items[seq]`` is sent when the vehicle requests
    ``seq`` (a callable ``items(seq)`` may return a list of messages, or None to stay silent).
    Returns the
    ``MISSION_ACK`` type (None without one) and the sequence numbers requested."""
    since = time.monotonic()
    count = len(items) if count is None else count
    gcs.mav.mission_count_send(SYSID, 1, count, 0)
    answered = 0
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ack = mission_ack_after(gcs, since, timeout=0.0)
        if ack is not None:
            break
        requests = gcs.of("MISSION_REQUEST_INT", since)
        for req in requests[answered:]:
            msg = items(req.seq) if callable(items) else items[req.seq]
            for one in (msg if isinstance(msg, (list, tuple)) else [msg]):
                if one is not None:
                    gcs.mav.send(one)
        answered = len(requests)
        gcs.pump(0.01)
    return mission_ack_after(gcs, since, timeout=0.0), [r.seq for r in gcs.of(
        "MISSION_REQUEST_INT", since)]


def item_int(gcs, seq, command=CMD_WAYPOINT, frame=6, p1=0.0, p2=0.0, p3=0.0, p4=0.0,
             x=388700000, y=1215300000):
    return gcs.mav.mission_item_int_encode(SYSID, 1, seq, frame, command, 0, 1, p1, p2, p3, p4,
                                           x, y, 0.0, 0)


def mission_ack_after(gcs, since, timeout=3.0):
    """The first MISSION_ACK addressed to this GCS after ``since``: its type, or None."""
    def acks():
        return [a for a in gcs.of("MISSION_ACK", since) if a.target_system == gcs.ids[0]]
    return acks()[0].type if gcs.pump(timeout, acks) else None


# ---------------------------------------------------------------------------------------------
# Sockets of a process, kernel counters
# ---------------------------------------------------------------------------------------------
def _proc_net_udp():
    with open("/proc/net/udp", encoding="ascii") as fh:
        return [line.split() for line in fh.readlines()[1:]]


def udp_ports_of(pid):
    """The local UDP ports of a process (from /proc/PID/fd and /proc/net/udp)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return sorted(int(f[1].split(":")[1], 16) for f in _proc_net_udp() if f[9] in inodes)


def udp_socket_state(port):
    """(receive queue bytes, datagrams dropped by the kernel) of the socket bound to ``port``."""
    for f in _proc_net_udp():
        if int(f[1].split(":")[1], 16) == port:
            return int(f[4].split(":")[1], 16), int(f[12])
    raise LookupError(f"no UDP socket on port {port}")


def flood(port, datagrams, max_queue=32768):
    """Send ``datagrams`` to 127.0.0.1:``port``, pacing on the receiver's queue so that the
    kernel drops as few as possible. Returns the kernel's drop count on that socket meanwhile."""
    _, drops0 = udp_socket_state(port)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for k, data in enumerate(datagrams):
            if k % 64 == 0:
                deadline = time.monotonic() + 2.0
                while udp_socket_state(port)[0] > max_queue and time.monotonic() < deadline:
                    time.sleep(0.0005)
            s.sendto(data, ("127.0.0.1", port))
    deadline = time.monotonic() + 5.0
    while udp_socket_state(port)[0] > 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    return udp_socket_state(port)[1] - drops0


def random_datagrams(count, seed):
    """``count`` datagrams of 1-300 random bytes; a quarter start with the MAVLink 2 marker."""
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        data = bytearray(rng.randbytes(rng.randint(1, 300)))
        if rng.random() < 0.25:
            data[0] = 0xFD
        out.append(bytes(data))
    return out


def corrupted_frames(templates, count, seed):
    """``count`` frames made from the valid ``templates`` (bytes) with 1-4 bytes changed, cut
    short or extended; each is checked not to parse as any valid message."""
    rng = random.Random(seed)
    out = []
    while len(out) < count:
        frame = bytearray(rng.choice(templates))
        how = rng.random()
        if how < 0.8:
            for _ in range(rng.randint(1, 4)):
                frame[rng.randrange(len(frame))] ^= rng.randint(1, 255)
        elif how < 0.9:
            frame = frame[:rng.randrange(1, len(frame))]
        else:
            frame += rng.randbytes(rng.randint(1, 8))
            frame[rng.randrange(len(frame))] ^= rng.randint(1, 255)
        checker = sbmav.MAVLink(None, srcSystem=9, srcComponent=9)
        checker.robust_parsing = True
        parsed = checker.parse_buffer(bytes(frame)) or []
        if any(m.get_type() != "BAD_DATA" for m in parsed):
            continue                  # still a valid frame (a CRC collision): not corrupted
        out.append(bytes(frame))
    return out


def packer(component, system=SYSID):
    return sbmav.MAVLink(None, srcSystem=system, srcComponent=component)


# ---------------------------------------------------------------------------------------------
# 0. The fault-injection and fallback pieces on their own (no processes)
# ---------------------------------------------------------------------------------------------
def test_outage_schedule_switches_sensors_at_simulation_times():
    """``--outage SENSOR:START_S:DURATION_S``: off on [start, start + duration), repeatable,
    overlapping windows merge; bad specifications are refused with the reason."""
    from sitl.process import OutageSchedule

    class Suite:
        def __init__(self):
            self.calls = []

        def set_enabled(self, name, on):
            self.calls.append((name, on))

    sched = OutageSchedule([OutageSchedule.parse("gps:10:5"), ("gps", 12, 10),
                            ("anemometer", 0, 0.3)])
    suite = Suite()
    seen = {}
    for k in range(600):
        t = k * 0.05                                  # the physics step's sample times
        for change in sched.apply(t, suite):
            seen.setdefault(change, round(t, 6))
    assert seen == {"anemometer off": 0.0, "anemometer on": 0.3, "gps off": 10.0,
                    "gps on": 22.0}
    assert suite.calls == [("anemometer", False), ("anemometer", True), ("gps", False),
                           ("gps", True)]
    for bad in ("gps:1", "compass:1:2", "gps:-1:2", "gps:1:0", "gps:x:2", "gps:1:nan"):
        with pytest.raises(ValueError):
            OutageSchedule([OutageSchedule.parse(bad)])


def test_apparent_wind_from_the_held_estimate_inverts_the_navigation():
    """The anemometer fallback's apparent wind (X&J eqs. 17-20 forwards) from the navigation's
    true-wind estimate reproduces the anemometer's reading when nothing changed, heeled and
    turning; with the anemometer stale the core's state is valid for ``wind_fallback_s``."""
    from autopilot.core import AutopilotCore, CoreConfig

    core = AutopilotCore(CoreConfig(38.87, 121.53))
    nav_est = core.navigation
    for k in range(300):
        t = 0.1 * k
        nav_est.on_ahrs(t, 0.2, 0.3, 0.05, 0.02)
        nav_est.on_gps(t, 38.87, 121.53, 3.0, 0.5)
        nav_est.on_wind(t, 9.0, 0.8)
    speed, angle = core._apparent_wind_from_true(nav_est.state(29.9))
    assert math.isclose(speed, 9.0, rel_tol=1e-9) and math.isclose(angle, 0.8, rel_tol=1e-9)
    # Anemometer silent from t = 29.9 s; GPS and AHRS go on.
    for k in range(300, 1000):
        t = 0.1 * k
        nav_est.on_ahrs(t, 0.2, 0.3, 0.05, 0.02)
        nav_est.on_gps(t, 38.87, 121.53, 3.0, 0.5)
        core.step(t)
        state, fallback = core.last_nav, core.wind_fallback
        if t < 31.85:
            assert state.valid and not fallback                     # within FS_WIND_TIMEOUT
        elif 32.05 < t < 89.85:
            assert state.valid and fallback and core.failsafe_reason is None
            assert math.isclose(state.apparent_wind_angle, 0.8, rel_tol=1e-9)
        elif t > 90.05:
            assert not state.valid and not fallback and core.failsafe_reason == "wind"
    assert core.navigation.wind_estimate_age_s > 60.0


# ---------------------------------------------------------------------------------------------
# 1. An impaired vehicle link
# ---------------------------------------------------------------------------------------------
#: A rectangle of the paper's shape at a third of its size (W1 0,0 W2 0,200 W3 600,200 W4 600,0
#: W5 167,0 m): crosswind, downwind, crosswind, upwind legs and four turns in about 400 s, so
#: that it runs in under a minute at 10x real time.
SMALL_RECTANGLE = [(0, 0), (0, 200), (600, 200), (600, 0), (167, 0)]
IMPAIRED_SPEEDUP = 15


def test_impaired_vehicle_link_10pct_loss_20ms_delay_completes_in_order(processes, tmp_path):
    """10 % loss and 20 +- 10 ms delay both ways on the vehicle link, at 10x real time (the
    delay is wall time: 200 +- 100 ms of simulation time each way): every waypoint of the
    rectangle is reached, in order, and the mission completes."""
    sc = scenario_file(tmp_path, "small_rectangle", waypoints=SMALL_RECTANGLE)
    sitl_port = free_udp_port()
    link = Impairment(loss=0.10, delay_s=0.020, jitter_s=0.010, seed=6)
    state = str(tmp_path / "state")
    seed_mission(state, sc)
    stats = tmp_path / "ap_stats.json"
    with UdpRelay(("127.0.0.1", 0), ("127.0.0.1", sitl_port), a_to_b=link, b_to_a=link) as relay:
        ap = processes("autopilot", autopilot_argv(
            f"udpout:127.0.0.1:{relay.listen_address[1]}", state, free_udp_port(), "--auto",
            "--stats", stats))
        sitl = processes("sitl", sitl_argv(sc, sitl_port, "--speedup", IMPAIRED_SPEEDUP,
                                           "--max-time", 900, "--stats", tmp_path / "sitl.json"))
        wall0 = time.monotonic()
        done = wait_for(lambda: "mission complete" in ap.output() or not sitl.alive(), 120, 0.2)
        wall = time.monotonic() - wall0
        sitl.stop()
        ap.stop()
        counts = relay.counts
    out = ap.output()
    st = read_json(tmp_path / "sitl.json")
    reached = reached_sequence(out)
    up, down = counts["b_to_a"], counts["a_to_b"]
    print(f"impaired link (10 % loss, 20 +- 10 ms, x{IMPAIRED_SPEEDUP}): mission complete "
          f"{'mission complete' in out} at t = {st['sim_time_s']:.0f} s sim in {wall:.0f} s "
          f"wall; reached {reached}; SITL->autopilot {up.received} datagrams, {up.dropped} "
          f"dropped ({100 * up.dropped / up.received:.1f} %), mean delay "
          f"{1000 * up.mean_delay_s:.1f} ms; autopilot->SITL {down.received}, {down.dropped} "
          f"dropped ({100 * down.dropped / down.received:.1f} %), mean delay "
          f"{1000 * down.mean_delay_s:.1f} ms; SITL got {st['commands_received']} commands for "
          f"{st['frames']} frames; failsafes: {len(lines_with(out, 'failsafe: '))}")
    assert done and "mission complete" in out, out[-3000:]
    assert reached == [3, 4, 5, 6]      # W1 (item 2; item 0 is home) starts the first leg
    assert 0.08 < up.dropped / up.received < 0.12 and 0.08 < down.dropped / down.received < 0.12
    assert 0.015 < up.mean_delay_s < 0.035 and 0.015 < down.mean_delay_s < 0.035


# ---------------------------------------------------------------------------------------------
# A lockstep run observed by a ground station
# ---------------------------------------------------------------------------------------------
class Run:
    """The autopilot (the scenario's mission seeded in its store, ``--auto``), a ground
    station on its GCS link receiving ``SYS_STATUS`` at ``sys_status_hz`` (wall time: in
    lockstep a second of simulation takes about 10 ms), and a lockstep SITL."""

    def __init__(self, processes, tmp_path, scenario, sitl_extra=(), ap_extra=(),
                 sys_status_hz=50.0):
        self.tmp = tmp_path
        self.state = str(tmp_path / "state")
        seed_mission(self.state, scenario)
        self.vport, self.gport = free_udp_port(), free_udp_port()
        self.files = {k: str(tmp_path / v) for k, v in (
            ("log", "autopilot.csv"), ("stats", "ap_stats.json"), ("truth", "truth.csv"),
            ("sitl_stats", "sitl_stats.json"))}
        self.ap = processes("autopilot", autopilot_argv(
            f"udpout:127.0.0.1:{self.vport}", self.state, self.gport, "--auto", "--log",
            self.files["log"], "--stats", self.files["stats"], *ap_extra))
        self.gcs = GroundStation(self.gport)
        self.gcs.connect()
        assert self.gcs.command(511, 1, 1e6 / sys_status_hz) == 0     # SET_MESSAGE_INTERVAL
        self.sitl = processes("sitl", sitl_argv(
            scenario, self.vport, "--lockstep", "--truth", self.files["truth"], "--stats",
            self.files["sitl_stats"], *sitl_extra))

    def until_complete(self, timeout=120.0):
        """Pump the ground station until the autopilot reports the mission complete."""
        ok = self.gcs.pump(timeout, lambda: "mission complete" in self.ap.output()
                           or not self.sitl.alive())
        return ok and "mission complete" in self.ap.output()

    def finish(self):
        """Stop both (the autopilot first: its stats and log are complete then)."""
        self.ap.stop()
        self.sitl.stop()
        self.gcs.close()
        self.out = self.ap.output()
        self.log = read_csv(self.files["log"])
        self.truth = read_csv(self.files["truth"])
        self.stats = read_json(self.files["stats"])
        self.sitl_stats = read_json(self.files["sitl_stats"])
        return self

    def rows(self, t0, t1, source="log"):
        return [r for r in getattr(self, source) if t0 <= float(r["t"]) < t1]

    def failsafe_window(self, reason, after):
        """(first, last) simulation time of the autopilot's log rows in the failsafe ``reason``
        from ``after`` on (s; before the SITL's first frame the log has rows on the
        autopilot's own clock, in the start-up failsafe)."""
        ts = [float(r["t"]) for r in self.log if r["failsafe"] == reason and float(r["t"]) >= after]
        return (ts[0], ts[-1]) if ts else (None, None)


def sys_status_health(gcs, bits, t0, t1):
    """(healthy, unhealthy) counts of SYS_STATUS received in [t0, t1) (monotonic) for ``bits``."""
    good = bad = 0
    for t, m in gcs.log:
        if t0 <= t < t1 and m.get_type() == "SYS_STATUS" and \
                m.onboard_control_sensors_present & bits == bits:
            if m.onboard_control_sensors_health & bits == bits:
                good += 1
            else:
                bad += 1
    return good, bad


def safe_state_rows(rows):
    """Rows of an autopilot log whose commands are the safe state (rudder 0, sheet 90 deg; the
    log keeps 6 significant digits)."""
    return [r for r in rows if float(r["rudder_cmd"]) == 0.0
            and abs(float(r["sheet_cmd"]) - math.pi / 2) < 1e-5]


# ---------------------------------------------------------------------------------------------
# 2. GPS outage
# ---------------------------------------------------------------------------------------------
GPS_OUTAGE_START_S, GPS_OUTAGE_S = 200.0, 30.0


def test_gps_outage_30s_mid_crosswind_leg_fails_safe_and_resumes(processes, tmp_path):
    """GPS silent for 30 s from t = 200 s, 700 m into the 2 km crosswind leg: the failsafe
    (rudder centred, sail eased) engages within the 1 s GPS timeout, SYS_STATUS shows the GPS
    unhealthy and a STATUSTEXT names it; when the GPS returns the mission resumes and
    completes."""
    run = Run(processes, tmp_path, CROSS,
              sitl_extra=("--outage", f"gps:{GPS_OUTAGE_START_S}:{GPS_OUTAGE_S}"))
    complete = run.until_complete()
    gcs = run.gcs
    # The last "failsafe (gps)": the boot (disarmed, before the first fix) may say one too.
    t_fs = max((t for t, _, text in gcs._statustexts(0.0) if "failsafe (gps)" in text),
               default=None)
    t_clear = gcs.text_time("failsafe cleared", since=t_fs or 0.0)
    run.finish()
    fs0, fs1 = run.failsafe_window("gps", after=GPS_OUTAGE_START_S)
    during = run.rows(fs0, fs1 + 1e-6)
    outage_truth = run.rows(GPS_OUTAGE_START_S, GPS_OUTAGE_START_S + GPS_OUTAGE_S, "truth")
    drift = math.hypot(float(outage_truth[-1]["north"]) - float(outage_truth[0]["north"]),
                       float(outage_truth[-1]["east"]) - float(outage_truth[0]["east"]))
    from tools.metrics import cross_track_error
    line = [(0.0, 0.0), (1800.0, 900.0)]                      # the crosswind leg, m

    def true_xte(row):
        return abs(float(cross_track_error(float(row["north"]), float(row["east"]), *line)))

    after = run.rows(fs1, fs1 + 120.0, "truth")
    xte_back, xte_max = true_xte(after[0]), max(true_xte(r) for r in after)
    good_before, bad_before = sys_status_health(gcs, SENSOR_GPS, 0.0, t_fs)
    good_during, bad_during = sys_status_health(gcs, SENSOR_GPS, t_fs, t_clear)
    severity = gcs.severities("failsafe (gps)")
    print(f"GPS outage {GPS_OUTAGE_S:.0f} s from t = {GPS_OUTAGE_START_S:.0f} s: failsafe "
          f"from t = {fs0:.1f} s to {fs1:.1f} s ({fs0 - GPS_OUTAGE_START_S:.1f} s into the "
          f"outage, {fs1 - GPS_OUTAGE_START_S - GPS_OUTAGE_S:+.1f} s after its end); "
          f"{len(safe_state_rows(during))}/{len(during)} steps in the safe state; boat drifted "
          f"{drift:.0f} m; |xte| {xte_back:.1f} m at recovery, at most {xte_max:.1f} m in the "
          f"next 120 s; SYS_STATUS GPS "
          f"unhealthy {bad_during}/{good_during + bad_during} during, {bad_before} before; "
          f"STATUSTEXT severity {severity}; complete {complete}, reached "
          f"{reached_sequence(run.out)}")
    assert complete
    assert 0.7 <= fs0 - GPS_OUTAGE_START_S <= 1.3            # GPS_STALE_S = 1 s after the fix
    assert 0.0 <= fs1 - (GPS_OUTAGE_START_S + GPS_OUTAGE_S) <= 0.5
    assert len(safe_state_rows(during)) == len(during)
    assert severity and set(severity) == {2}                   # MAV_SEVERITY_CRITICAL
    assert bad_during >= 3 and good_during == 0 and bad_before == 0 and good_before > 0
    assert [int(r["mode"]) for r in during] == [AUTO] * len(during)
    assert reached_sequence(run.out) == [3]


# ---------------------------------------------------------------------------------------------
# 3. Anemometer failure: the held true-wind estimate, then hold
# ---------------------------------------------------------------------------------------------
SHORT_WIND_OUTAGE = (150.0, 40.0)    # within the 60 s fallback: sails on
LONG_WIND_OUTAGE = (300.0, 120.0)    # beyond it: fallback for 60 s, then the failsafe


def test_anemometer_failure_sails_on_held_wind_estimate_then_holds(processes, tmp_path):
    """Anemometer silent for 40 s, then for 120 s, on the crosswind leg: the autopilot sails
    on its last true-wind estimate (apparent wind computed from it) for up to 60 s with
    SYS_STATUS showing the anemometer unhealthy and a warning, then fails safe until the
    anemometer returns; the mission completes."""
    run = Run(processes, tmp_path, CROSS, sitl_extra=(
        "--outage", "anemometer:{}:{}".format(*SHORT_WIND_OUTAGE),
        "--outage", "anemometer:{}:{}".format(*LONG_WIND_OUTAGE)))
    complete = run.until_complete()
    gcs = run.gcs
    texts = gcs.texts()
    t_fallback = gcs.text_time("anemometer stale")
    t_back = gcs.text_time("anemometer fallback ended", since=t_fallback or 0.0)
    run.finish()
    short0, short_len = SHORT_WIND_OUTAGE
    long0, long_len = LONG_WIND_OUTAGE
    fs0, fs1 = run.failsafe_window("wind", after=LONG_WIND_OUTAGE[0])
    short_rows = run.rows(short0 + 2.5, short0 + short_len)
    fallback_rows = run.rows(long0 + 2.5, fs0)
    normal_rows = run.rows(100.0, short0)

    def xte_rms(rows):
        return math.sqrt(sum(float(r["xte"]) ** 2 for r in rows) / len(rows))

    def surge_mean(rows):
        return sum(float(r["surge"]) for r in rows) / len(rows)

    held, actual = run.rows(fs0 - 0.1, fs0)[0], run.rows(fs0 - 0.1, fs0, "truth")[0]
    held_error = math.degrees(abs(math.remainder(float(held["true_wind_from"])
                                                 - float(actual["wind_from"]), 2 * math.pi)))
    good, bad = sys_status_health(gcs, SENSOR_AIRSPEED, t_fallback, t_back)
    control = (mavutil.mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
               | mavutil.mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL)
    control_good, control_bad = sys_status_health(gcs, control, t_fallback, t_back)
    print(f"anemometer outages {SHORT_WIND_OUTAGE} and {LONG_WIND_OUTAGE} s: xte rms "
          f"{xte_rms(normal_rows):.2f} m before, {xte_rms(short_rows):.2f} m on the held "
          f"estimate (40 s outage), {xte_rms(fallback_rows):.2f} m in the 60 s fallback of the "
          f"long one; surge {surge_mean(normal_rows):.2f} / {surge_mean(short_rows):.2f} / "
          f"{surge_mean(fallback_rows):.2f} m/s; failsafe 'wind' from t = {fs0:.1f} s to "
          f"{fs1:.1f} s ({fs0 - long0:.1f} s after the last sample; the held estimate was then "
          f"{held_error:.1f} deg off the wind's direction); SYS_STATUS anemometer "
          f"unhealthy {bad}/{good + bad} in the first fallback, control bits healthy "
          f"{control_good}/{control_good + control_bad}; complete {complete}")
    assert complete and reached_sequence(run.out) == [3]
    # The short outage: no failsafe at all, the controller keeps steering.
    assert not [r for r in run.rows(short0, short0 + short_len + 1.0) if r["failsafe"]]
    assert not safe_state_rows(short_rows)
    assert xte_rms(short_rows) < 10.0
    # The long one: 60 s on the held estimate, then the safe state until the anemometer returns.
    assert 59.5 <= fs0 - long0 <= 61.0
    assert 0.0 <= fs1 - (long0 + long_len) <= 0.5
    assert len(safe_state_rows(run.rows(fs0, fs1 + 1e-6))) == len(run.rows(fs0, fs1 + 1e-6))
    assert sum("anemometer stale: sailing on the last true-wind estimate" in t
               for t in texts) == 2
    assert sum("anemometer fallback ended: anemometer back" in t for t in texts) == 1
    assert any("failsafe (wind)" in t for t in texts)
    assert bad >= 3 and good == 0 and control_bad == 0 and control_good >= 3


# ---------------------------------------------------------------------------------------------
# 4. Random datagrams and corrupted frames on every port
# ---------------------------------------------------------------------------------------------
#: The rectangle sailed twice: long enough to stay in AUTO while every port is flooded.
DOUBLE_RECTANGLE = [(0, 0), (0, 600), (1800, 600), (1800, 0), (0, 0), (0, 600), (1800, 600),
                    (1800, 0), (500, 0)]
RANDOM_DATAGRAMS, CORRUPTED_FRAMES = 100_000, 10_000


def _gcs_templates():
    """Valid frames a ground station could send that would change mode, arming, mission or
    parameters if they got through."""
    mav = packer(GCS_IDS[1], GCS_IDS[0])
    msgs = [mav.command_long_encode(SYSID, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0),         # disarm
            mav.command_long_encode(SYSID, 1, 176, 0, 1, HOLD, 0, 0, 0, 0, 0),      # HOLD
            mav.command_long_encode(SYSID, 1, 224, 0, 3, 0, 0, 0, 0, 0, 0),         # current 3
            mav.set_mode_encode(SYSID, 1, MANUAL),
            mav.mission_count_encode(SYSID, 1, 3, 0),
            mav.mission_clear_all_encode(SYSID, 1, 0),
            mav.mission_item_int_encode(SYSID, 1, 0, 6, CMD_WAYPOINT, 0, 1, 0, 5, 0, 0,
                                        388700000, 1215300000, 0, 0),
            mav.mission_set_current_encode(SYSID, 1, 2),
            mav.param_set_encode(SYSID, 1, b"WP_SPEED", 2.5, 9),
            mav.heartbeat_encode(6, 8, 0, 0, 4)]
    return [m.pack(mav) for m in msgs]


def _board_templates():
    """Valid measurement frames as the SITL sends them, with values that would matter."""
    from mavlink_bridge import vehicle_link as vl
    mav = packer(BOARD_COMPONENT)
    records = [vl.GpsRecord(100.0, 38.9, 121.6, 3.0, 1.0, 1.62, 2.52, 3, 10, 1.0),
               vl.AttitudeRecord(100.0, 0.3, -2.0, 0.1, 0.2),
               vl.ApparentWindRecord(100.0, 20.0, 1.5),
               vl.ActuatorFeedbackRecord(100.0, 0.5, 1.0, 0.8),
               vl.FrameEndRecord(0, 0.0)]
    frames = [vl.encode(r).pack(mav) for r in records]
    return frames + [mav.heartbeat_encode(18, 8, 0, 0, 4).pack(mav)]


def _autopilot_templates():
    """Valid command frames as the autopilot sends them to the SITL: hard over."""
    from mavlink_bridge import vehicle_link as vl
    mav = packer(1)
    return [vl.encode(vl.ActuatorCommandRecord(10.0, 100, 0.6, 0.0)).pack(mav),
            mav.heartbeat_encode(11, 0, 128, AUTO, 4).pack(mav)]


def _flood_in_background(gcs, port, datagrams):
    """Flood ``port`` from a thread while the ground station keeps its heartbeats up."""
    import threading
    result = {}
    thread = threading.Thread(target=lambda: result.update(drops=flood(port, datagrams)))
    t0 = time.monotonic()
    thread.start()
    gcs.pump(600.0, lambda: not thread.is_alive())
    thread.join()
    return result["drops"], time.monotonic() - t0


def test_fuzz_100k_random_and_10k_corrupted_datagrams_on_every_port(processes, tmp_path):
    """100,000 random datagrams and 10,000 corrupted valid frames to each port of both
    processes while the boat sails in AUTO: no crash, mission, mode and parameters unchanged,
    and both links keep serving (a mission download returns the mission; waypoints are still
    reached)."""
    sc = scenario_file(tmp_path, "double_rectangle", waypoints=DOUBLE_RECTANGLE, max_time_s=6000)
    run = Run(processes, tmp_path, sc)
    gcs = run.gcs
    assert gcs.pump(60.0, lambda: "reached waypoint 3" in run.ap.output())
    reference = mission_items(sc)
    assert mission_key(gcs.client().download()) == mission_key(reference)
    params_before = gcs.param_list()
    mode_before = gcs.mode()
    output_before = len(run.ap.output())
    ap_ports = udp_ports_of(run.ap.pid)
    vehicle_port = [p for p in ap_ports if p != run.gport]
    assert len(vehicle_port) == 1, ap_ports
    targets = [("autopilot vehicle link", vehicle_port[0], _board_templates()),
               ("autopilot GCS link", run.gport, _gcs_templates()),
               ("SITL vehicle link", run.vport, _autopilot_templates())]
    report = []
    for k, (name, port, templates) in enumerate(targets):
        drops_r, wall_r = _flood_in_background(gcs, port, random_datagrams(RANDOM_DATAGRAMS, k))
        drops_c, wall_c = _flood_in_background(gcs, port,
                                               corrupted_frames(templates, CORRUPTED_FRAMES, k))
        report.append(f"{name} (port {port}): {RANDOM_DATAGRAMS} random in {wall_r:.1f} s "
                      f"({drops_r} dropped by the kernel), {CORRUPTED_FRAMES} corrupted in "
                      f"{wall_c:.1f} s ({drops_c} dropped)")
        assert run.ap.alive() and run.sitl.alive(), (name, run.ap.output()[-2000:])
    # Still the same boat: mode, arming, mission, parameters; and the links still serve.
    reached_before = reached_sequence(run.ap.output())
    assert gcs.mode() == mode_before == (AUTO, True)
    assert mission_key(gcs.client().download()) == mission_key(reference)
    assert gcs.param_list() == params_before
    assert gcs.pump(60.0, lambda: len(reached_sequence(run.ap.output())) > len(reached_before))
    changed = [line for line in run.ap.output()[output_before:].splitlines()
               if line.startswith(("autopilot: mode", "autopilot: mission loaded",
                                   "autopilot: armed", "autopilot: disarmed", "autopilot: home"))]
    run.finish()
    apl = run.stats["vehicle_link"]
    gcl = run.stats["gcs"]["links"][0]
    sil = run.sitl_stats["link"]
    for line in report:
        print("fuzz:", line)
    print(f"fuzz: counted bad: autopilot vehicle link {apl['bad_packets']} bad, "
          f"{apl['unknown_messages']} unknown ids, {apl['discarded']} invalid records; GCS link "
          f"{gcl['bad_packets']} bad, {gcl['unknown_messages']} unknown; SITL {sil['bad_packets']}"
          f" bad, {sil['unknown_messages']} unknown; lockstep frames {run.sitl_stats['frames']}, "
          f"missed {run.sitl_stats['missed_frames']}; state changes {changed}")
    assert not changed
    assert "Traceback" not in run.out and "Traceback" not in run.sitl.output()
    assert run.stats["gcs"]["rejected"].get("handler_error", 0) == 0
    for counters in (apl, gcl, sil):
        assert counters["bad_packets"] > RANDOM_DATAGRAMS // 2


# ---------------------------------------------------------------------------------------------
# 5. Well-formed frames with hostile values
# ---------------------------------------------------------------------------------------------
NAN, INF = float("nan"), float("inf")


def _hostile_items(gcs):
    """(what, one-item upload message, the MAV_MISSION_RESULT docs/ground-station.md gives)."""
    m = mavutil.mavlink
    legacy = gcs.mav.mission_item_encode
    return [
        ("latitude 91 deg", item_int(gcs, 0, x=910000000), m.MAV_MISSION_INVALID_PARAM5_X),
        ("latitude -90.5 deg", item_int(gcs, 0, x=-905000000), m.MAV_MISSION_INVALID_PARAM5_X),
        ("longitude 181 deg", item_int(gcs, 0, y=1810000000), m.MAV_MISSION_INVALID_PARAM6_Y),
        ("legacy latitude NaN", legacy(SYSID, 1, 0, 3, CMD_WAYPOINT, 0, 1, 0, 0, 0, 0, NAN,
                                       121.53, 0, 0), m.MAV_MISSION_INVALID_PARAM5_X),
        ("legacy longitude inf", legacy(SYSID, 1, 0, 3, CMD_WAYPOINT, 0, 1, 0, 0, 0, 0, 38.87,
                                        INF, 0, 0), m.MAV_MISSION_INVALID_PARAM6_Y),
        ("hold time NaN", item_int(gcs, 0, p1=NAN), m.MAV_MISSION_INVALID_PARAM1),
        ("hold time -1 s", item_int(gcs, 0, p1=-1.0), m.MAV_MISSION_INVALID_PARAM1),
        ("acceptance radius NaN", item_int(gcs, 0, p2=NAN), m.MAV_MISSION_INVALID_PARAM2),
        ("acceptance radius -5 m", item_int(gcs, 0, p2=-5.0), m.MAV_MISSION_INVALID_PARAM2),
        ("loiter radius NaN", item_int(gcs, 0, CMD_LOITER, p3=NAN), m.MAV_MISSION_INVALID_PARAM3),
        ("speed 1000 m/s", item_int(gcs, 0, CMD_SPEED, 2, 1.0, 1000.0, x=0, y=0),
         m.MAV_MISSION_INVALID_PARAM2),
        ("speed NaN", item_int(gcs, 0, CMD_SPEED, 2, 1.0, NAN, x=0, y=0),
         m.MAV_MISSION_INVALID_PARAM2),
        ("speed type 7", item_int(gcs, 0, CMD_SPEED, 2, 7.0, 3.0, x=0, y=0),
         m.MAV_MISSION_INVALID_PARAM1),
        ("command 31337", item_int(gcs, 0, 31337), m.MAV_MISSION_UNSUPPORTED),
        ("local frame", item_int(gcs, 0, frame=1, x=10, y=10), m.MAV_MISSION_UNSUPPORTED_FRAME),
    ]


#: (what, COMMAND_LONG command and params, MAV_RESULT): out-of-range or NaN parameters.
HOSTILE_COMMANDS = [
    ("DO_CHANGE_SPEED NaN", (178, 1, NAN), 2), ("DO_CHANGE_SPEED 1e9 m/s", (178, 1, 1e9), 2),
    ("DO_CHANGE_SPEED -inf", (178, 1, -INF), 2), ("DO_SET_MODE NaN", (176, 1, NAN), 2),
    ("DO_SET_MODE 99", (176, 1, 99), 2), ("DO_SET_MODE no custom flag", (176, 0, HOLD), 2),
    ("MISSION_START item 500", (300, 500, 0), 2), ("MISSION_START NaN", (300, NAN, 0), 2),
    ("DO_SET_MISSION_CURRENT 1e6", (224, 1e6), 2), ("DO_SET_MISSION_CURRENT NaN", (224, NAN), 2),
    ("ARM NaN", (400, NAN), 2), ("ARM 7", (400, 7), 2),
    ("SET_MESSAGE_INTERVAL heartbeat", (511, 0, 1e5), 2),
    ("SET_MESSAGE_INTERVAL -5 us", (511, 1, -5), 2), ("command 31337", (31337, 1), 3),
]


def _hostile_sensor_frames():
    """(message name, frame) of well-formed measurement messages with values the contract
    refuses (docs/vehicle-link.md section 4), from the board's ids."""
    mav = packer(BOARD_COMPONENT)

    def gps(t_us=100_000_000, lat=388700000, vn=1.0, acc=1.0, fix=3, flags=183):
        return mav.gps_input_encode(t_us, 0, flags, 0, 0, fix, lat, 1215300000, 0, 65535, 65535,
                                    vn, 1.0, 0, 0, acc, 0, 10)

    def att(roll=0.0, yaw=0.0, p=0.0):
        return mav.attitude_encode(100_000, roll, 0, yaw, p, 0, 0)

    def wind(speed=5.0, angle=0.5):
        return mav.sailboat_apparent_wind_encode(100_000_000, speed, angle)

    msgs = [gps(vn=NAN), gps(acc=NAN), gps(acc=-1.0), gps(lat=910000000), gps(vn=500.0),
            gps(t_us=1_700_000_000_000_000), gps(fix=9), gps(flags=183 | 8),
            att(roll=NAN), att(yaw=INF), att(p=100.0), att(roll=4.0),
            wind(speed=NAN), wind(speed=-1.0), wind(angle=NAN), wind(speed=1000.0),
            mav.actuator_output_status_encode(100_000_000, 0x19, [NAN] + [0.0] * 31)]
    return [(m.get_type(), m.pack(mav)) for m in msgs]


def _hostile_command_frames():
    """HIL_ACTUATOR_CONTROLS with NaN, infinite and out-of-range controls, from the
    autopilot's ids, for the SITL."""
    mav = packer(1)
    controls = [[NAN] + [0.0] * 15, [0.0] * 3 + [NAN] + [0.0] * 12, [INF] + [0.0] * 15,
                [5.0] + [0.0] * 15, [0.0] * 3 + [-1.0] + [0.0] * 12]
    return [mav.hil_actuator_controls_encode(10_000_000, c, 0, 0).pack(mav) for c in controls]


def test_hostile_values_are_refused_and_nothing_nan_reaches_the_servos(processes, tmp_path):
    """NaN and out-of-range values in mission items, parameters, commands, sensor messages and
    actuator commands, sent while the boat sails: each is refused with the documented code or
    dropped and counted; mode, mission and parameters do not change; every command the
    controller produced and the SITL received is finite and within the servo limits."""
    sc = scenario_file(tmp_path, "double_rectangle", waypoints=DOUBLE_RECTANGLE, max_time_s=6000)
    run = Run(processes, tmp_path, sc)
    gcs = run.gcs
    assert gcs.pump(60.0, lambda: "reached waypoint 3" in run.ap.output())
    reference = mission_key(mission_items(sc))
    params_before = gcs.param_list()
    wrong = []
    # Mission items.
    items = _hostile_items(gcs)
    for what, msg, expected in items:
        ack, _ = raw_upload(gcs, [msg])
        if ack != expected:
            wrong.append(f"item {what}: {ack} (expected {expected})")
    # Parameters: unknown names, NaN, infinite and out-of-range values.
    wp_speed = params_before["WP_SPEED"]
    param_cases = [("NO_SUCH_PARAM", 1.0), ("", 1.0), ("WP_SPEED", NAN), ("WP_SPEED", INF),
                   ("WP_SPEED", 1000.0), ("WP_SPEED", -4.0), ("LOIT_RADIUS", -INF),
                   ("SERVO_RUD_MAX", 90.0)]
    for name, value in param_cases:
        reply, error = gcs.param_set(name, value)
        if error is None:
            wrong.append(f"PARAM_SET {name}={value}: no PARAM_ERROR")
        if name in params_before and (reply is None or reply.param_value != params_before[name]):
            wrong.append(f"PARAM_SET {name}={value}: answered {reply}")
    # Commands.
    for what, (command, *params), expected in HOSTILE_COMMANDS:
        result = gcs.command(command, *params)
        if result != expected:
            wrong.append(f"command {what}: {result} (expected {expected})")
    # Manual inputs outside MANUAL, and out of range.
    gcs.mav.manual_control_send(SYSID, 0, 5000, 500, 0, 0)
    gcs.mav.rc_channels_override_send(SYSID, 1, 3000, 0, 3000, 0, 0, 0, 0, 0)
    # Sensor messages into the autopilot's vehicle link, actuator commands into the SITL's.
    vehicle_port = [p for p in udp_ports_of(run.ap.pid) if p != run.gport][0]
    sensor_frames = _hostile_sensor_frames()
    command_frames = _hostile_command_frames()
    repeats = 20
    flood(vehicle_port, [f for _, f in sensor_frames] * repeats)
    flood(run.vport, command_frames * repeats)
    gcs.pump(1.0)
    mode_after = gcs.mode()
    mission_after = mission_key(gcs.client().download())
    params_after = gcs.param_list()
    run.finish()
    rejected = run.stats["vehicle_link_rejected"]
    expected_rejected = {}
    for name, _ in sensor_frames:
        expected_rejected[name] = expected_rejected.get(name, 0) + repeats
    sitl_rejected = run.sitl_stats["link_rejected"].get("HIL_ACTUATOR_CONTROLS", 0)
    gcs_rejected = run.stats["gcs"]["rejected"]
    commands = [(float(r["rudder_cmd"]), float(r["sheet_cmd"]), float(r["sail_angle_cmd"]))
                for r in run.log]
    sitl_commands = [(float(r["rudder_cmd"]), float(r["sheet_cmd"])) for r in run.truth]
    numeric = ("north", "east", "heading", "heel", "surge", "sway", "heading_ref", "xte",
               "speed_ref", "set_speed", "rudder_cmd", "sheet_cmd", "sail_angle_cmd",
               "lambda_gu", "lambda_gr", "true_wind_speed", "true_wind_from")
    nonfinite_nav = [r["t"] for r in run.log if float(r["t"]) >= 5.0 and not r["failsafe"]
                     and not all(math.isfinite(float(r[c])) for c in numeric)]
    limit = math.radians(35.0) + 1e-5           # the CSV files keep 6 significant digits
    print(f"hostile values: {len(items)} mission items refused with their codes, "
          f"{len(param_cases)} PARAM_SETs refused, {len(HOSTILE_COMMANDS)} commands refused; "
          f"vehicle link: {sum(rejected.values())} sensor messages dropped and counted "
          f"{rejected}; navigation saw {sum(run.stats['navigation_rejected'].values())} bad "
          f"values; SITL dropped {sitl_rejected} commands; GCS counters {dict(gcs_rejected)}, "
          f"manual ignored {run.stats['gcs']['ignored'].get('manual_not_in_manual_mode', 0)}; "
          f"{len(commands)} autopilot steps and {len(sitl_commands)} SITL frames all finite: "
          f"{not nonfinite_nav}; wrong answers: {wrong}")
    assert not wrong
    assert mode_after == (AUTO, True)
    assert mission_after == reference
    assert params_after == params_before and params_after["WP_SPEED"] == wp_speed
    assert rejected == expected_rejected
    assert sum(run.stats["navigation_rejected"].values()) == 0
    assert sitl_rejected == len(command_frames) * repeats
    assert gcs_rejected.get("handler_error", 0) == 0
    assert "Traceback" not in run.out and "Traceback" not in run.sitl.output()
    assert not nonfinite_nav
    assert all(math.isfinite(v) for c in commands + sitl_commands for v in c)
    assert all(abs(r) <= limit and 0.0 <= s <= math.pi / 2 + 1e-5 for r, s in sitl_commands)


# ---------------------------------------------------------------------------------------------
# 6. Mission upload abuse, against the real autopilot process
# ---------------------------------------------------------------------------------------------
def _msg(gcs, item, seq=None):
    """The MISSION_ITEM_INT of a MissionItem (optionally under another seq)."""
    fields = item.message_fields()
    if seq is not None:
        fields["seq"] = seq
    return gcs.mav.mission_item_int_encode(SYSID, 1, **fields)


def test_mission_upload_abuse_leaves_the_previous_mission_intact(processes, tmp_path):
    """Against the autopilot process: duplicate and out-of-order items (accepted), a count of
    65,535 (NO_SPACE), an item past the count (INVALID_SEQUENCE), an item with no upload
    (ERROR), an upload abandoned half way (OPERATION_CANCELLED after 5 re-requests), a new
    upload from the same GCS in the middle of one (restarts), one from a second GCS (DENIED);
    the previous mission intact in memory and on disk after every refusal; a count of 0
    accepted, the mission then empty."""
    from mavlink_bridge.mission import MissionStore

    m = mavutil.mavlink
    state = str(tmp_path / "state")
    gport = free_udp_port()
    processes("autopilot", autopilot_argv(f"udpout:127.0.0.1:{free_udp_port()}", state, gport))
    gcs = GroundStation(gport)
    gcs.connect()
    rect = mission_items(RECT)
    other = mission_items(scenario_file(tmp_path, "other", waypoints=[(0, 0), (50, 50), (100, 0),
                                                                      (150, 50), (200, 0)]))
    short = mission_items(scenario_file(tmp_path, "short", waypoints=[(0, 0), (80, 80)]))
    gcs.client().upload(rect)
    results, wrong = [], []

    def check(what, ack, expected, mission):
        on_disk = MissionStore(os.path.join(state, "mission.json")).items
        downloaded = mission_key(gcs.client().download())
        ok = ack == expected and downloaded == mission_key(mission) == mission_key(on_disk)
        name = m.enums["MAV_MISSION_RESULT"][ack].name if ack is not None else None
        results.append(f"{what}: {name}{'' if ok else ' WRONG'}")
        if not ok:
            wrong.append((what, ack, expected, len(downloaded), len(on_disk)))

    # A count of 65,535: no space (capacity 1000).
    ack, _ = raw_upload(gcs, [], count=65535)
    check("count 65535", ack, m.MAV_MISSION_NO_SPACE, rect)
    # An item past the count: the transfer ends, refused.
    ack, _ = raw_upload(gcs, lambda seq: _msg(gcs, other[seq]) if seq == 0 else
                        _msg(gcs, other[seq], seq=5), count=3)
    check("item 5 of a 3-item upload", ack, m.MAV_MISSION_INVALID_SEQUENCE, rect)
    # An item with no upload in progress.
    since = time.monotonic()
    gcs.mav.send(_msg(gcs, other[0]))
    check("item without an upload", mission_ack_after(gcs, since), m.MAV_MISSION_ERROR, rect)
    # Stops after half the items: the vehicle asks again 5 times, then cancels.
    half = len(other) // 2
    t0 = time.monotonic()
    ack, requested = raw_upload(gcs, lambda seq: _msg(gcs, other[seq]) if seq < half else None,
                                count=len(other), timeout=5.0)
    cancel_after = time.monotonic() - t0
    repeats = requested.count(half)
    check(f"stopped after {half} of {len(other)} items ({repeats} requests for item {half}, "
          f"cancelled after {cancel_after:.2f} s)", ack, m.MAV_MISSION_OPERATION_CANCELLED, rect)
    if repeats != 6:
        wrong.append(("requests for the missing item", repeats))
    # A new upload from the same GCS in the middle of one: it restarts; the result is the new one.
    since = time.monotonic()
    gcs.mav.mission_count_send(SYSID, 1, len(other), 0)
    for seq in range(half):
        assert gcs.pump(2.0, lambda: [r for r in gcs.of("MISSION_REQUEST_INT", since)
                                      if r.seq == seq])
        gcs.mav.send(_msg(gcs, other[seq]))
    gcs.pump(0.05)
    if mission_key(MissionStore(os.path.join(state, "mission.json")).items) != mission_key(rect):
        wrong.append("mission changed by an unfinished upload")
    ack, _ = raw_upload(gcs, [_msg(gcs, it) for it in short])
    check("new upload from the same GCS mid-upload (restarts)", ack, m.MAV_MISSION_ACCEPTED, short)
    # Another GCS while an upload is in progress: DENIED; the first goes on and completes.
    second = GroundStation(gport, ids=(254, 190))
    second.connect()
    since = time.monotonic()
    gcs.mav.mission_count_send(SYSID, 1, len(other), 0)
    for seq in range(len(other)):
        assert gcs.pump(2.0, lambda: [r for r in gcs.of("MISSION_REQUEST_INT", since)
                                      if r.seq == seq])
        if seq == half:
            t_second = time.monotonic()
            second.mav.mission_count_send(SYSID, 1, len(rect), 0)
            denied = mission_ack_after(second, t_second)
            results.append("second GCS mid-upload: "
                           + m.enums["MAV_MISSION_RESULT"][denied].name)
            if denied != m.MAV_MISSION_DENIED:
                wrong.append(("second GCS", denied))
        gcs.mav.send(_msg(gcs, other[seq]))
    check("the first upload, completed after the denial", mission_ack_after(gcs, since),
          m.MAV_MISSION_ACCEPTED, other)
    second.close()
    # Duplicate and out-of-order items: dropped, the expected one requested again; accepted.
    sent = {"n": 0}

    def scrambled(seq):
        sent["n"] += 1
        if seq == 0:
            return [_msg(gcs, rect[0]), _msg(gcs, rect[0])]              # a duplicate
        if seq == 2 and sent["n"] < 6:
            return [_msg(gcs, rect[3]), _msg(gcs, rect[1])]              # ahead, then behind
        return _msg(gcs, rect[seq])

    ack, requested = raw_upload(gcs, scrambled, count=len(rect))
    check(f"duplicate and out-of-order items ({len(requested)} requests for {len(rect)} items: "
          f"each stray item is dropped and the expected one asked for again)", ack,
          m.MAV_MISSION_ACCEPTED, rect)
    # A count of 0: the empty mission, accepted.
    ack, _ = raw_upload(gcs, [], count=0)
    check("count 0", ack, m.MAV_MISSION_ACCEPTED, rect[:1])   # home (item 0) stays
    for line in results:
        print("mission abuse:", line)
    assert not wrong, wrong


# ---------------------------------------------------------------------------------------------
# 7. The autopilot killed and restarted
# ---------------------------------------------------------------------------------------------
def test_autopilot_sigkill_mid_mission_resumes_same_item(processes, tmp_path):
    """The rectangle uploaded through the mission protocol and started; the autopilot killed
    with SIGKILL mid-leg and started again (without --auto): it restores AUTO and arming from
    its state directory and the same mission at the same item; the lockstep SITL waits for it;
    the mission completes with no waypoint repeated or skipped."""
    from mavlink_bridge.mission import MissionStore

    state = str(tmp_path / "state")
    vport, gport = free_udp_port(), free_udp_port()
    argv = autopilot_argv(f"udpout:127.0.0.1:{vport}", state, gport)
    ap = processes("autopilot", argv)
    gcs = GroundStation(gport)
    gcs.connect()
    uploaded = mission_items(RECT)
    gcs.client().upload(uploaded)
    # A watchdog-style restart resumes only with BOOT_RESUME (ArduPilot boots disarmed).
    gcs.param_set("BOOT_RESUME", 1.0)
    gcs.client().command_long(400, 1, 21196)      # forced: the SITL (the sensors) starts next
    gcs.client().start()
    sitl = processes("sitl", sitl_argv(RECT, vport, "--lockstep", "--stats",
                                       tmp_path / "sitl.json"))
    assert gcs.pump(60.0, lambda: "reached waypoint 4" in ap.output())
    gcs.pump(0.3)                                  # mid-leg
    ap.proc.send_signal(signal.SIGKILL)
    ap.proc.wait(5.0)
    t_kill = time.monotonic()
    before = reached_sequence(ap.output())
    current_at_kill = MissionStore(os.path.join(state, "mission.json")).current
    gcs.pump(1.5)                                  # the SITL waits (or misses frames)
    ap2 = processes("autopilot2", argv)
    assert gcs.pump(30.0, lambda: "resumed AUTO" in ap2.output())
    downtime = time.monotonic() - t_kill
    restored = lines_with(ap2.output(), "resumed AUTO")[0]
    downloaded = gcs.client().download()
    complete = gcs.pump(90.0, lambda: "mission complete" in ap2.output() or not sitl.alive())
    mode_after = gcs.mode()
    sitl.stop()
    ap2.stop()
    after = reached_sequence(ap2.output())
    st = read_json(tmp_path / "sitl.json")
    print(f"autopilot SIGKILL after waypoints {before} (current item {current_at_kill}), down "
          f"{downtime:.1f} s: '{restored.split(': ', 1)[1]}'; mission download after the "
          f"restart {len(downloaded)} items, unchanged "
          f"{mission_key(downloaded) == mission_key(uploaded)}; reached after the restart "
          f"{after}; complete {complete}; SITL missed {st['missed_frames']} frames, paused: "
          f"{'pausing' in sitl.output()}")
    assert before == [3, 4] and current_at_kill == 5
    assert f"resumed AUTO at mission item {current_at_kill}" in restored
    assert mission_key(downloaded)[1:] == mission_key(uploaded)[1:]      # item 0: home
    assert complete and "mission complete" in ap2.output()
    assert after == [5, 6]
    assert mode_after == (HOLD, True)             # the completed mission ends in HOLD
    assert st["missed_frames"] <= 3               # frames that timed out before it was lost


# ---------------------------------------------------------------------------------------------
# 8. The SITL restarted
# ---------------------------------------------------------------------------------------------
def test_sitl_restart_mid_mission_autopilot_fails_safe_and_recovers(processes, tmp_path):
    """The lockstep SITL killed with SIGKILL mid-mission and started again from where the boat
    was (its simulation time back at 0): the autopilot reports the vehicle link lost and fails
    safe, restarts its navigation on the new time base and completes the mission."""
    run = Run(processes, tmp_path, RECT)
    gcs = run.gcs
    assert gcs.pump(60.0, lambda: "reached waypoint 3" in run.ap.output())
    run.sitl.kill()
    t_kill = time.monotonic()
    assert gcs.wait_text("vehicle link lost", 15.0, since=t_kill)
    t_lost = gcs.text_time("vehicle link lost", since=t_kill)
    t_fs = gcs.text_time("failsafe (", since=t_kill)
    fs_text = next(t for t in gcs.texts(t_kill) if t.startswith("failsafe ("))
    gcs.pump(1.5)
    critical = [hb.system_status for hb in gcs.of("HEARTBEAT", t_lost)]
    motor = mavutil.mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    _, motor_bad = sys_status_health(gcs, motor, t_lost, time.monotonic())
    last = read_csv(run.files["truth"])[-1]             # the last row the killed SITL flushed
    initial = "{},{},{},{}".format(last["north"], last["east"],
                                   math.degrees(float(last["heading"])), last["surge"])
    t_restart = time.monotonic()
    run.sitl = processes("sitl2", sitl_argv(RECT, run.vport, "--lockstep", "--initial", initial,
                                            "--truth", tmp_path / "truth2.csv"))
    assert gcs.wait_text("failsafe cleared", 30.0, since=t_restart)
    t_clear = gcs.text_time("failsafe cleared", since=t_restart)
    complete = run.until_complete(90.0)
    texts = [t for t in gcs.texts(t_kill) if t not in ("tack", "gybe")
             and not t.startswith("reached")]
    out = run.ap.output()
    run.ap.stop()
    run.sitl.stop()
    print(f"SITL restart: killed after {reached_sequence(out)[:1]}; vehicle link lost reported "
          f"{t_lost - t_kill:.1f} s after, '{fs_text}' {t_fs - t_kill:.1f} s after; heartbeat "
          f"CRITICAL {critical.count(MAV_STATE_CRITICAL)}/{len(critical)} and MOTOR_OUTPUTS "
          f"unhealthy in {motor_bad} SYS_STATUS while lost; new SITL from {initial}: failsafe "
          f"cleared {t_clear - t_restart:.1f} s after its start; reached {reached_sequence(out)};"
          f" complete {complete}; status texts {texts}")
    assert t_fs - t_kill < 2.5                          # the markers stop: 1 s, then stale
    assert critical and all(s == MAV_STATE_CRITICAL for s in critical)
    assert "vehicle time base restarted: navigation restarted" in texts
    assert motor_bad >= 1
    assert any("vehicle link back" in t for t in texts)
    assert complete
    assert reached_sequence(out) == [3, 4, 5, 6]


# ---------------------------------------------------------------------------------------------
# 9. Ground-station loss
# ---------------------------------------------------------------------------------------------
GCS_OUTAGE_S = 8.0


def test_gcs_loss_continues_the_mission_and_reconnects_seamlessly(processes, tmp_path):
    """The ground station's link cut both ways for 8 s (impairment relay, 100 % loss) while the
    boat sails in lockstep: after 5 s without a GCS heartbeat the autopilot says "GCS lost,
    continuing mission" (seen by a companion-computer observer on a second address, which is no
    ground station) and keeps sailing in AUTO; when the link returns the GCS hears "GCS
    connected" and everything works as before."""
    sc = scenario_file(tmp_path, "double_rectangle", waypoints=DOUBLE_RECTANGLE, max_time_s=6000)
    state = str(tmp_path / "state")
    seed_mission(state, sc)
    vport, gport = free_udp_port(), free_udp_port()
    ap = processes("autopilot", autopilot_argv(f"udpout:127.0.0.1:{vport}", state, gport,
                                               "--auto"))
    cut = Impairment(loss=1.0)
    with UdpRelay(("127.0.0.1", 0), ("127.0.0.1", gport)) as relay:
        gcs = GroundStation(relay.listen_address[1])
        observer = GroundStation(gport, ids=(253, 191), mav_type=18)
        gcs.connect()
        observer.connect()
        processes("sitl", sitl_argv(sc, vport, "--lockstep"))
        assert gcs.pump(60.0, lambda: "reached waypoint 3" in ap.output())
        # Drain what the observer holds from before (HOLD, disarmed until the pre-arm checks
        # passed and --auto armed), so that only heartbeats sent during the cut are counted.
        observer.pump(0.3)
        relay.set_impairment(a_to_b=cut, b_to_a=cut)
        t_cut = time.monotonic()
        t_last_heartbeat = gcs.last_heartbeat_sent
        observer.pump(GCS_OUTAGE_S)
        # In lockstep the boat sails as fast as the CPU lets it: on a loaded machine 8 s may not
        # reach the next waypoint, so the cut lasts until one is reached (at most 40 s more).
        observer.pump(40.0, lambda: observer.of("MISSION_ITEM_REACHED", t_cut))
        reached_during = [m.seq for m in observer.of("MISSION_ITEM_REACHED", t_cut)]
        modes_during = {(hb.custom_mode, bool(hb.base_mode & ARMED_FLAG))
                        for hb in observer.of("HEARTBEAT", t_cut)}
        t_lost = observer.text_time("GCS lost, continuing mission", since=t_cut)
        severity = observer.severities("GCS lost, continuing mission")
        relay.set_impairment(a_to_b=Impairment(), b_to_a=Impairment())
        t_back = time.monotonic()
        assert gcs.pump(5.0, lambda: gcs.of("HEARTBEAT", t_back))
        first_heartbeat = gcs.of("HEARTBEAT", t_back) and time.monotonic() - t_back
        assert gcs.wait_text("GCS connected", 5.0, since=t_back)
        t_connected = gcs.text_time("GCS connected", since=t_back)
        mode_after = gcs.mode()
        mission_after = mission_key(gcs.client().download())
        dropped = relay.counts["a_to_b"].dropped + relay.counts["b_to_a"].dropped
        gcs.close()
        observer.close()
    print(f"GCS loss {GCS_OUTAGE_S:.0f} s ({dropped} datagrams cut): 'GCS lost, continuing "
          f"mission' (severity {severity}) {t_lost - t_last_heartbeat:.1f} s after the last GCS "
          f"heartbeat got through; modes during "
          f"{modes_during}; waypoints reached during {reached_during}; after the link returned: "
          f"heartbeat in {first_heartbeat:.2f} s, 'GCS connected' {t_connected - t_back:.2f} s, "
          f"mode {mode_after}, mission download unchanged "
          f"{mission_after == mission_key(mission_items(sc))}")
    assert 5.0 <= t_lost - t_last_heartbeat <= 7.0    # gcs_timeout_s = 5 s (FS_GCS_TIMEOUT)
    assert severity == [4]                            # MAV_SEVERITY_WARNING
    assert modes_during == {(AUTO, True)}
    assert reached_during
    assert t_connected - t_back < 2.0
    assert mode_after == (AUTO, True)
    assert mission_after == mission_key(mission_items(sc))


# ---------------------------------------------------------------------------------------------
# 10. Signing
# ---------------------------------------------------------------------------------------------
ATTACK_MESSAGES = 1000


def _attack_messages(mav):
    """One round of what an unauthenticated station might send: commands, mode changes, an
    upload, a clear, parameter writes, manual inputs (10 messages)."""
    return [mav.command_long_encode(SYSID, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0),   # force disarm
            mav.command_long_encode(SYSID, 1, 176, 0, 1, MANUAL, 0, 0, 0, 0, 0),
            mav.set_mode_encode(SYSID, 1, HOLD),
            mav.mission_count_encode(SYSID, 1, 2, 0),
            mav.mission_item_int_encode(SYSID, 1, 0, 6, CMD_WAYPOINT, 0, 1, 0, 5, 0, 0,
                                        388800000, 1215400000, 0, 0),
            mav.mission_clear_all_encode(SYSID, 1, 0),
            mav.mission_set_current_encode(SYSID, 1, 3),
            mav.param_set_encode(SYSID, 1, b"WP_SPEED", 1.5, 9),
            mav.command_long_encode(SYSID, 1, 300, 0, 3, 0, 0, 0, 0, 0, 0),
            mav.rc_channels_override_encode(SYSID, 1, 1900, 0, 1100, 0, 0, 0, 0, 0)]


def test_signing_1000_unsigned_or_wrongly_signed_change_nothing(processes, tmp_path):
    """With ``--signing-key`` on the GCS link: 500 unsigned and 500 wrongly signed commands,
    mode changes, uploads, clears and parameter writes change nothing and get no answer;
    replayed signed frames are refused; signed commands and uploads work."""
    key = bytes(range(32))
    key_file = tmp_path / "key.hex"
    key_file.write_text(key.hex() + "\n")
    state = str(tmp_path / "state")
    gport = free_udp_port()
    stats = tmp_path / "ap_stats.json"
    ap = processes("autopilot", autopilot_argv(f"udpout:127.0.0.1:{free_udp_port()}", state,
                                               gport, "--signing-key", key_file, "--stats",
                                               stats))
    gcs = GroundStation(gport, key=key)
    gcs.connect()
    assert gcs.conn.mav.signing.goodsig_count > 0                 # the autopilot signs
    rect = mission_items(RECT)
    gcs.client().upload(rect)
    gcs.client().command_long(400, 1, 21196)      # forced: no vehicle, no sensors here
    gcs.client().start()
    before = (gcs.mode(), mission_key(gcs.client().download()), gcs.param_list())
    attackers = [GroundStation(gport, ids=(250, 190), heartbeats=False),
                 GroundStation(gport, ids=(251, 190), key=bytes(32), heartbeats=False)]
    sent = 0
    for attacker in attackers:
        for k in range(ATTACK_MESSAGES // 2):
            attacker.mav.send(_attack_messages(attacker.mav)[k % 10])
            sent += 1
            if k % 50 == 0:
                gcs.pump(0.01)
    # A signed frame of the real GCS, captured and replayed.
    replay = gcs.mav.command_long_encode(SYSID, 1, 176, 0, 1, MANUAL, 0, 0, 0, 0, 0)
    frame = replay.pack(gcs.mav)
    since = time.monotonic()
    gcs.conn.write(frame)
    gcs.pump(1.0, lambda: gcs.of("COMMAND_ACK", since))
    result_first = [a.result for a in gcs.of("COMMAND_ACK", since)]
    gcs.command(176, 1, AUTO)                                    # back to AUTO, signed
    for _ in range(5):
        gcs.conn.write(frame)                                    # replays: refused
    gcs.pump(1.0)
    for attacker in attackers:
        attacker.pump(0.5)
    answers = sum(len([m for m in a.of(t) if getattr(m, "target_system", 0) == a.ids[0]])
                  for a in attackers for t in ("COMMAND_ACK", "MISSION_ACK", "MISSION_REQUEST_INT",
                                               "PARAM_VALUE", "PARAM_ERROR"))
    after = (gcs.mode(), mission_key(gcs.client().download()), gcs.param_list())
    # Signed ones work: a mode change and an upload.
    mode_result = gcs.command(176, 1, HOLD)
    other = mission_items(scenario_file(tmp_path, "other", waypoints=[(0, 0), (300, 300)]))
    gcs.client().upload(other)
    signed_works = (mode_result == 0 and gcs.mode() == (HOLD, True)
                    and mission_key(gcs.client().download()) == mission_key(other))
    for station in [gcs] + attackers:
        station.close()
    ap.stop()
    rejected = read_json(stats)["gcs"]["rejected"]
    print(f"signing: {sent} unsigned/wrongly signed messages: state unchanged "
          f"{after == before}, answers to the attackers {answers}; refused: {rejected}; a "
          f"captured signed frame worked once ({result_first}) and its 5 replays were refused; "
          f"signed mode change and upload work: {signed_works}")
    assert sent == ATTACK_MESSAGES
    assert after == before and before[0] == (AUTO, True)
    assert answers == 0
    assert rejected.get("unsigned") == ATTACK_MESSAGES // 2
    assert rejected.get("bad_signature") == ATTACK_MESSAGES // 2
    assert rejected.get("replayed") == 5
    assert result_first == [0]
    assert signed_works
