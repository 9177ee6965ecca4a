"""Ground-station side (autopilot/gcs.py, autopilot/modes.py, tools/watch.py) over real UDP links.

The server runs on ``udpin:127.0.0.1:0`` links (free ports) and is polled on a simulated
monotonic clock (``Harness.now``), so rates are measured in simulated seconds while the test runs
far faster than real time; the clients are pymavlink connections (``udpout``), as a ground station
would use. The vehicle is a small fake implementing :class:`autopilot.vehicle_state.Vehicle` that
records every call.
"""
from __future__ import annotations

import io
import math
import random
import threading
import time
from dataclasses import dataclass, field

import pytest

import mavlink_bridge  # noqa: F401  (sets MAVLINK20=1 before pymavlink.mavutil is imported)
from pymavlink import mavutil

from autopilot import gcs as gcs_mod
from autopilot.gcs import (
    GroundStationConfig, GroundStationServer, SigningKey, build_ground_station,
    key_from_passphrase, load_signing_key, split_statustext)
from navlib.geodesy import ned_to_geodetic
from autopilot.gcs import decode_set_mode
from autopilot.modes import SUPPORTED_MODES, Mode
from autopilot.parameters import ParamDef, ParameterStore
from autopilot.types import ControlOutput, GuidanceOutput, NavState
from autopilot.vehicle_state import SpeedSettable, Vehicle
from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.links import Link
from mavlink_bridge.mission import MissionItem, MissionStore
from mavlink_bridge.mission_protocol import MissionServer
from mavlink_bridge.param_protocol import ParamServer
from tools import watch

HOME = (43.1, 5.9)
KEY = bytes(range(32))
WRONG_KEY = bytes(range(1, 33))

MAV_CMD_UNKNOWN = 31999


# ---------------------------------------------------------------------------------------------
# The fake vehicle
# ---------------------------------------------------------------------------------------------
def make_nav(**overrides) -> NavState:
    values = dict(time_s=10.0, north=120.0, east=-40.0, heading=math.radians(30.0),
                  heel=math.radians(12.0), roll_rate=0.02, yaw_rate=-0.03, surge=1.4, sway=0.1,
                  sog=1.5, cog=math.radians(35.0), sideslip=0.05, apparent_wind_speed=5.5,
                  apparent_wind_angle=math.radians(-50.0), true_wind_speed=4.2,
                  true_wind_from=math.radians(300.0))
    values.update(overrides)
    return NavState(**values)


def make_guidance(**overrides) -> GuidanceOutput:
    values = dict(heading_ref=math.radians(40.0), heading_ref_rate=0.0, zone="crosswind",
                  cross_track_error=-3.5, along_track_error=10.0, path_angle=math.radians(38.0),
                  speed_ref=1.8, set_speed=2.0, leg_index=0, target_index=1,
                  distance_to_target=245.4, bearing_to_target=math.radians(37.0), tack_side=0,
                  true_wind_toward=math.radians(120.0))
    values.update(overrides)
    return GuidanceOutput(**values)


@dataclass
class Feedback:
    rudder_rad: float = 0.05
    sheet_rad: float = 0.6
    sail_angle_rad: float = 0.4


@dataclass
class FakeVehicle:
    """Implements the Vehicle protocol (and set_speed) and records every request."""

    store: MissionStore = field(default_factory=MissionStore)
    system_id: int = 1
    mode: int = int(Mode.HOLD)
    armed: bool = False
    nav: object = field(default_factory=make_nav)
    guidance: object = None
    output: object = field(default_factory=lambda: ControlOutput(rudder=math.radians(17.5),
                                                                  sheet=math.radians(45.0),
                                                                  sail_angle=0.3))
    feedback: object = field(default_factory=Feedback)
    home: object = HOME
    failsafe: object = None
    health: dict = field(default_factory=lambda: {
        "gps": (True, True), "ahrs": (True, True), "anemometer": (True, True),
        "vehicle link": (True, True)})
    result: int = 0          # MAV_RESULT the request methods return
    calls: list = field(default_factory=list)

    def sensor_health(self):
        return dict(self.health)

    def boot_time_s(self):
        return 42.25

    def request_mode(self, mode):
        self.calls.append(("request_mode", mode))
        if self.result == 0:
            self.mode = int(mode)
        return self.result

    def request_arm(self, arm, force=False):
        self.calls.append(("request_arm", arm, force))
        if self.result == 0:
            self.armed = arm
        return self.result

    def start_mission(self, first=0, last=0):
        self.calls.append(("start_mission", first, last))
        return self.result

    def set_mission_current(self, seq):
        self.calls.append(("set_mission_current", seq))
        self.store.set_current(seq)
        return True

    def manual_input(self, rudder_norm, sheet_norm):
        self.calls.append(("manual_input", rudder_norm, sheet_norm))

    def mission_changed(self):
        self.calls.append(("mission_changed",))

    def set_speed(self, speed_mps):
        self.calls.append(("set_speed", speed_mps))
        return self.result

    def called(self, name):
        return [c for c in self.calls if c[0] == name]


# ---------------------------------------------------------------------------------------------
# Harness: server on real UDP links, clients, a simulated clock
# ---------------------------------------------------------------------------------------------
class Client:
    """A pymavlink ground station on one of the server's links."""

    def __init__(self, port, system_id=255, component_id=190, key=None, initial_timestamp=None):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}",
                                               source_system=system_id,
                                               source_component=component_id)
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True, initial_timestamp=initial_timestamp)
        self.mav = self.conn.mav
        self.received = []   # (simulated time, message)

    def heartbeat(self, mav_type=mavlink.MAV_TYPE_GCS):
        self.mav.heartbeat_send(mav_type, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                mavlink.MAV_STATE_ACTIVE)

    def command(self, command, *params, target=(1, 1)):
        values = [float(p) for p in params] + [0.0] * (7 - len(params))
        self.mav.command_long_send(target[0], target[1], command, 0, *values)

    def command_int(self, command, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0,
                    target=(1, 1)):
        self.mav.command_int_send(target[0], target[1], 0, command, 0, 0, p1, p2, p3, p4, x, y, z)

    def drain(self, now):
        while True:
            message = self.conn.recv_match(blocking=False)
            if message is None:
                return
            if message.get_type() != "BAD_DATA":
                self.received.append((now, message))

    def of(self, mtype, since=None):
        return [m for t, m in self.received if m.get_type() == mtype and (since is None or t >= since)]

    def acks(self, command=None):
        return [m for m in self.of("COMMAND_ACK") if command is None or m.command == command]

    def texts(self):
        return [m.text for m in self.of("STATUSTEXT")]

    def close(self):
        self.conn.close()


class Harness:
    def __init__(self, vehicle=None, links=1, signing=None, rates=None, param_store=None,
                 config=None):
        self.vehicle = vehicle or FakeVehicle()
        self.store = self.vehicle.store
        self.links = [Link("udpin:127.0.0.1:0", 1, 1, decode_records=False) for _ in range(links)]
        self.ports = [link.local_address[1] for link in self.links]
        holder = []
        self.mission_server = MissionServer(self.store, send=lambda m: holder[0].route(m),
                                            dialect=mavlink)
        self.param_server = None
        if param_store is not None:
            self.param_server = ParamServer(param_store, broadcast=lambda m, ex: holder[0].broadcast(m, ex),
                                            dialect=mavlink)
        self.server = GroundStationServer(self.vehicle, self.links, self.mission_server,
                                          self.param_server, signing=signing, rates=rates,
                                          config=config)
        holder.append(self.server)
        self.clients = []
        self.now = 1000.0

    def client(self, link=0, **kwargs):
        client = Client(self.ports[link], **kwargs)
        self.clients.append(client)
        return client

    def pump(self, seconds=0.05, dt=0.01):
        """Advance the simulated clock by ``seconds`` in steps of ``dt``, polling the server and
        draining every client at each step."""
        steps = max(1, int(round(seconds / dt)))
        for _ in range(steps):
            self.now += dt
            self.server.poll(self.now)
            for client in self.clients:
                client.drain(self.now)
        time.sleep(0.002)   # let the last datagrams land
        for client in self.clients:
            client.drain(self.now)

    def connect(self, link=0, **kwargs):
        """A client that has introduced itself (heartbeat), with the first telemetry drained."""
        client = self.client(link, **kwargs)
        client.heartbeat()
        self.pump(0.05)
        return client

    def close(self):
        for client in self.clients:
            client.close()
        self.server.close()


@pytest.fixture
def harness_factory():
    made = []

    def make(**kwargs):
        harness = Harness(**kwargs)
        made.append(harness)
        return harness

    yield make
    for harness in made:
        harness.close()


def mission_items(count=3):
    return [MissionItem.from_global(seq, 16, HOME[0] + 0.001 * (seq + 1), HOME[1] + 0.001)
            for seq in range(count)]


# ---------------------------------------------------------------------------------------------
# modes.decode_set_mode
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("base, custom, sub, expected", [
    (1, 0, 0, Mode.MANUAL), (1, 4, 0, Mode.HOLD), (1, 5, 0, Mode.LOITER), (1, 10, 0, Mode.AUTO),
    (1, 11, 0, Mode.RTL), (129, 10.0, 0.0, Mode.AUTO), (217, 11, math.nan, Mode.RTL),
    (1, 4, 4, Mode.AUTO),                    # PX4 AUTO.MISSION, param form
    (1, 4, 3, Mode.LOITER),                  # PX4 AUTO.LOITER
    (1, 4, 5, Mode.RTL),                     # PX4 AUTO.RTL
    (1, (4 << 16) | (4 << 24), 0, Mode.AUTO),  # PX4 packed custom_mode
    (1, 1 << 16, 0, Mode.MANUAL),            # PX4 MANUAL, packed (sub-mode 0)
    (1, 15, 0, Mode.GUIDED), (1, 1, 0, None), (1, 16, 0, None), (1, 2, 0, None), (1, 99, 0, None),
    (0, 10, 0, None), (192, 0, 0, None),     # no CUSTOM_MODE_ENABLED
    (1, 4, 2, None),                         # PX4 AUTO.TAKEOFF
    (1, 3, 1, None),                         # PX4 POSCTL
    (1, (4 << 16) | (4 << 24), 4, None),     # packed and a sub-mode: ambiguous
    (1, math.nan, 0, None), (math.nan, 10, 0, None), (1, 10.5, 0, None), (1, -1, 0, None),
    (1, math.inf, 0, None), (256, 10, 0, None), (1, 10, 256, None),
])
def test_decode_set_mode(base, custom, sub, expected):
    assert decode_set_mode(base, custom, sub) == expected


def test_supported_modes_are_the_six_and_numbers_are_ardupilot_rover():
    assert SUPPORTED_MODES == {Mode.MANUAL, Mode.HOLD, Mode.AUTO, Mode.LOITER, Mode.RTL,
                               Mode.GUIDED}
    assert (Mode.MANUAL, Mode.ACRO, Mode.STEERING, Mode.HOLD, Mode.LOITER, Mode.AUTO, Mode.RTL,
            Mode.SMART_RTL, Mode.GUIDED, Mode.INITIALISING) == (0, 1, 3, 4, 5, 10, 11, 12, 15, 16)
    rover = mavutil.mode_mapping_bynumber(mavlink.MAV_TYPE_SURFACE_BOAT)
    for mode in Mode:
        assert rover[int(mode)] == mode.name


def test_fake_vehicle_satisfies_the_protocols():
    vehicle = FakeVehicle()
    assert isinstance(vehicle, Vehicle)
    assert isinstance(vehicle, SpeedSettable)


# ---------------------------------------------------------------------------------------------
# Heartbeat
# ---------------------------------------------------------------------------------------------
def test_heartbeat_identity_rate_and_flags(harness_factory):
    h = harness_factory()
    client = h.connect()
    h.pump(3.0)
    beats = client.of("HEARTBEAT")
    assert 3 <= len(beats) <= 5          # 1 Hz over ~3 s
    beat = beats[-1]
    assert (beat.type, beat.autopilot) == (11, 3)
    assert (beat.get_srcSystem(), beat.get_srcComponent()) == (1, 1)
    assert beat.custom_mode == Mode.HOLD
    assert beat.base_mode == mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert beat.system_status == mavlink.MAV_STATE_STANDBY
    assert client.conn.mode_mapping()[ "HOLD"] == 4   # pymavlink names Rover modes for us

    v = h.vehicle
    v.mode, v.armed = int(Mode.AUTO), True
    beat = h.server.heartbeat_message()
    assert beat.base_mode == 1 | 8 | 128 and beat.system_status == mavlink.MAV_STATE_ACTIVE
    v.mode = int(Mode.MANUAL)
    beat = h.server.heartbeat_message()
    assert beat.base_mode == 1 | 64 | 128 and beat.custom_mode == 0
    v.mode = int(Mode.HOLD)
    assert h.server.heartbeat_message().system_status == mavlink.MAV_STATE_STANDBY
    v.failsafe = "gps"
    assert h.server.heartbeat_message().system_status == mavlink.MAV_STATE_CRITICAL
    v.failsafe, v.mode = None, int(Mode.INITIALISING)
    beat = h.server.heartbeat_message()
    assert beat.base_mode == 1 and beat.system_status == mavlink.MAV_STATE_BOOT


# ---------------------------------------------------------------------------------------------
# Modes
# ---------------------------------------------------------------------------------------------
def test_every_mode_change_path(harness_factory):
    h = harness_factory()
    client = h.connect()
    v = h.vehicle

    client.mav.set_mode_send(1, 1, int(Mode.AUTO))                     # SET_MODE
    h.pump()
    assert v.called("request_mode")[-1] == ("request_mode", Mode.AUTO)
    ack = client.acks(gcs_mod.MSG_SET_MODE)[-1]
    assert ack.result == 0 and (ack.target_system, ack.target_component) == (255, 190)

    client.command(176, 1, int(Mode.RTL))                              # DO_SET_MODE, Rover
    client.command(176, 1, 4, 3)                                       # DO_SET_MODE, PX4 AUTO.LOITER
    client.command_int(176, 1, int(Mode.MANUAL))                       # COMMAND_INT form
    h.pump()
    assert [c[1] for c in v.called("request_mode")[1:]] == [Mode.RTL, Mode.LOITER, Mode.MANUAL]
    assert [a.result for a in client.acks(176)] == [0, 0, 0]
    assert v.mode == Mode.MANUAL

    client.conn.set_mode(int(Mode.HOLD))          # what pymavlink's mavutil sends for ArduPilot
    client.conn.set_mode("AUTO")
    h.pump()
    assert [c[1] for c in v.called("request_mode")[-2:]] == [Mode.HOLD, Mode.AUTO]

    calls_before = len(v.calls)
    client.command(176, 1, int(Mode.STEERING))    # a Rover mode the boat does not have
    client.command(176, 0, int(Mode.AUTO))        # no CUSTOM_MODE_ENABLED
    client.command(176, 1, math.nan)
    client.mav.set_mode_send(1, 1, 99)
    h.pump()
    assert [a.result for a in client.acks(176)[-3:]] == [2, 2, 2]      # DENIED
    assert client.acks(gcs_mod.MSG_SET_MODE)[-1].result == 2
    assert len(v.calls) == calls_before           # nothing reached the vehicle

    v.result = mavlink.MAV_RESULT_TEMPORARILY_REJECTED                 # the vehicle's own answer
    client.command(176, 1, int(Mode.RTL))
    h.pump()
    assert client.acks(176)[-1].result == 1 and v.mode == Mode.AUTO


# ---------------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------------
def test_every_command_is_acknowledged(harness_factory):
    h = harness_factory()
    h.store.replace(mission_items(3))
    client = h.connect()
    v = h.vehicle

    cases = [
        # (command, params, expected result, expected vehicle call or None)
        (400, (1,), 0, ("request_arm", True, False)),
        (400, (1, 21196), 0, ("request_arm", True, True)),
        (400, (0,), 0, ("request_arm", False, False)),
        (400, (2,), 2, None),
        (400, (math.nan,), 2, None),
        (400, (0.5,), 2, None),
        (300, (0, 0), 0, ("start_mission", 0, 0)),
        (300, (1, 2), 0, ("start_mission", 1, 2)),
        (300, (3, 0), 2, None),                   # first item past the mission
        (300, (2, 1), 2, None),                   # last before first
        (300, (math.nan, 0), 2, None),
        (224, (2,), 0, ("set_mission_current", 2)),
        (224, (3,), 2, None),
        (224, (-1,), 0, None),                    # "no change"
        (224, (math.inf,), 2, None),
        (20, (), 0, ("request_mode", Mode.RTL)),
        (17, (), 0, ("request_mode", Mode.LOITER)),
        (17, (0, 0, 0, 0, 43.2, 5.8), 2, None),   # a loiter point elsewhere: refused
        (178, (1, 2.5), 0, ("set_speed", 2.5)),
        (178, (0, -2), 0, ("set_speed", None)),
        (178, (1, -1), 0, None),
        (178, (1, math.nan), 2, None),
        (178, (1, 500.0), 2, None),
        (178, (1, 0.0), 2, None),
        (178, (2, 1.0), 2, None),                 # climb speed
        (MAV_CMD_UNKNOWN, (), 3, None),
        (519, (), 3, None),                       # REQUEST_PROTOCOL_VERSION: not implemented
        (520, (1,), 0, None),
        (520, (math.nan,), 2, None),
        (410, (), 0, None),
        (512, (gcs_mod.MSG_AUTOPILOT_VERSION,), 0, None),
        (512, (9999,), 2, None),
        (512, (math.nan,), 2, None),
        (512, (gcs_mod.MSG_ATTITUDE, 0, 0, 0, 0, 0, 5), 2, None),   # response target 5
    ]
    for command, params, expected, call in cases:
        calls_before = list(v.calls)
        client.command(command, *params)
        h.pump(0.02)
        acks = client.acks(command)
        assert acks, f"no COMMAND_ACK for {command} {params}"
        ack = acks[-1]
        assert ack.result == expected, (command, params, ack.result)
        assert (ack.target_system, ack.target_component) == (255, 190)
        new_calls = v.calls[len(calls_before):]
        assert new_calls == ([call] if call else []), (command, params, new_calls)
        client.received.clear()

    # Commands addressed elsewhere get no answer and change nothing.
    calls_before = len(v.calls)
    client.command(400, 1, target=(7, 1))
    client.command(400, 1, target=(1, 50))
    h.pump()
    assert client.acks(400) == [] and len(v.calls) == calls_before
    # Broadcast target (0, 0) is for us.
    client.command(400, 1, target=(0, 0))
    h.pump()
    assert client.acks(400)[-1].result == 0
    assert h.server.rejected["unsupported_command"] == 2
    assert h.server.rejected["handler_error"] == 0


def test_do_set_mission_current_broadcasts_mission_current(harness_factory):
    h = harness_factory()
    h.store.replace(mission_items(3))
    client = h.connect()
    client.received.clear()
    client.command(224, 1)
    h.pump(0.02)
    kinds = [m.get_type() for _, m in client.received if m.get_type() in ("COMMAND_ACK",
                                                                          "MISSION_CURRENT")]
    assert kinds[:2] == ["COMMAND_ACK", "MISSION_CURRENT"]
    assert client.of("MISSION_CURRENT")[0].seq == 1 and client.of("MISSION_CURRENT")[0].total == 3
    assert h.store.current == 1


def test_request_message_autopilot_version_home_and_telemetry(harness_factory):
    h = harness_factory()
    client = h.connect()
    client.command(512, gcs_mod.MSG_AUTOPILOT_VERSION)
    h.pump()
    version = client.of("AUTOPILOT_VERSION")[-1]
    caps = version.capabilities
    for bit in (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT, mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT):
        assert caps & bit
    for bit in (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE, mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
                mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET, mavlink.MAV_PROTOCOL_CAPABILITY_FTP,
                mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT):   # no parameter server here
        assert not caps & bit
    assert version.uid != 0 and version.flight_sw_version & 0xFF == mavlink.FIRMWARE_VERSION_TYPE_DEV

    client.received.clear()
    client.command(512, gcs_mod.MSG_HOME_POSITION)
    client.command(512, gcs_mod.MSG_MESSAGE_INTERVAL, gcs_mod.MSG_ATTITUDE)
    client.command(512, gcs_mod.MSG_SERVO_OUTPUT_RAW)
    h.pump(0.02)
    home = client.of("HOME_POSITION")[-1]
    assert (home.latitude, home.longitude) == (round(HOME[0] * 1e7), round(HOME[1] * 1e7))
    interval = client.of("MESSAGE_INTERVAL")[-1]
    assert (interval.message_id, interval.interval_us) == (gcs_mod.MSG_ATTITUDE, 250000)
    assert client.of("SERVO_OUTPUT_RAW")

    h.vehicle.home = None
    h.vehicle.nav = None
    client.received.clear()
    client.command(512, gcs_mod.MSG_HOME_POSITION)
    client.command(410)
    client.command(512, gcs_mod.MSG_GLOBAL_POSITION_INT)
    h.pump(0.02)
    assert [a.result for a in client.acks()] == [1, 1, 1]    # TEMPORARILY_REJECTED: no data yet
    assert not client.of("HOME_POSITION")


def test_capabilities_with_param_server(harness_factory):
    store = ParameterStore([ParamDef("ILOS_DELTA", 10.0, 1.0, 100.0, "m", "lookahead", "guidance")])
    h = harness_factory(param_store=store)
    caps = h.server.autopilot_version_message().capabilities
    assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST


# ---------------------------------------------------------------------------------------------
# Rates
# ---------------------------------------------------------------------------------------------
def rate(client, mtype, since, seconds):
    return len(client.of(mtype, since=since)) / seconds


def test_default_telemetry_rates(harness_factory):
    h = harness_factory()
    h.vehicle.mode, h.vehicle.guidance = int(Mode.AUTO), make_guidance()
    client = h.connect()
    start = h.now
    h.pump(5.0)
    for mtype, hz in (("GLOBAL_POSITION_INT", 4), ("ATTITUDE", 4), ("VFR_HUD", 2),
                      ("SYS_STATUS", 1), ("WIND", 2), ("WIND_COV", 1), ("SERVO_OUTPUT_RAW", 2),
                      ("NAV_CONTROLLER_OUTPUT", 2), ("MISSION_CURRENT", 1), ("SYSTEM_TIME", 1),
                      ("HEARTBEAT", 1)):
        measured = rate(client, mtype, start, 5.0)
        assert abs(measured - hz) <= 0.25 * hz + 0.2, (mtype, measured, hz)
    assert len(client.of("NAMED_VALUE_FLOAT", since=start)) == 2 * len(client.of("WIND", since=start))
    assert 1 <= len(client.of("HOME_POSITION")) <= 2    # at connection, then every 10 s


def test_set_message_interval_changes_the_rate_per_link(harness_factory):
    h = harness_factory(links=2)
    first, second = h.connect(0), h.connect(1)
    first.command(511, gcs_mod.MSG_ATTITUDE, 100000)          # 10 Hz
    h.pump(0.02)
    assert first.acks(511)[-1].result == 0
    start = h.now
    h.pump(3.0)
    assert abs(rate(first, "ATTITUDE", start, 3.0) - 10.0) <= 1.0
    assert abs(rate(second, "ATTITUDE", start, 3.0) - 4.0) <= 0.7     # the other link unchanged
    assert h.server.message_interval(0, gcs_mod.MSG_ATTITUDE) == pytest.approx(0.1)

    first.command(510, gcs_mod.MSG_ATTITUDE)
    first.command(511, gcs_mod.MSG_ATTITUDE, -1)              # off
    h.pump(0.02)
    assert first.of("MESSAGE_INTERVAL")[-1].interval_us == 100000
    start = h.now
    h.pump(2.0)
    assert first.of("ATTITUDE", since=start) == []
    first.command(510, gcs_mod.MSG_ATTITUDE)
    first.command(511, gcs_mod.MSG_ATTITUDE, 0)               # back to the default
    h.pump(0.02)
    assert first.of("MESSAGE_INTERVAL")[-1].interval_us == -1
    start = h.now
    h.pump(3.0)
    assert abs(rate(first, "ATTITUDE", start, 3.0) - 4.0) <= 0.7

    first.command(511, gcs_mod.MSG_ATTITUDE, 10)              # 100 kHz asked: clamped to 100 Hz
    h.pump(0.02)
    assert h.server.message_interval(0, gcs_mod.MSG_ATTITUDE) == pytest.approx(0.01)
    first.received.clear()
    for params in ((gcs_mod.MSG_HEARTBEAT, 500000), (9999, 100000), (gcs_mod.MSG_ATTITUDE, -5),
                   (gcs_mod.MSG_ATTITUDE, math.nan), (math.nan, 100000),
                   (gcs_mod.MSG_ATTITUDE, 1e12)):
        first.command(511, *params)
    first.command(510, 9999)
    h.pump(0.02)
    assert [a.result for a in first.acks(511)] == [2] * 6
    assert first.of("MESSAGE_INTERVAL")[-1].interval_us == 0          # not available
    assert h.server.message_interval(0, gcs_mod.MSG_ATTITUDE) == pytest.approx(0.01)


def test_request_data_stream(harness_factory):
    h = harness_factory()
    client = h.connect()
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_EXTRA1, 10, 1)
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_POSITION, 4, 0)
    h.pump(0.02)
    start = h.now
    h.pump(3.0)
    assert abs(rate(client, "ATTITUDE", start, 3.0) - 10.0) <= 1.0
    assert client.of("GLOBAL_POSITION_INT", since=start) == []
    assert abs(rate(client, "VFR_HUD", start, 3.0) - 2.0) <= 0.5      # untouched group

    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_ALL, 1, 1)
    h.pump(0.02)
    start = h.now
    h.pump(4.0)
    for mtype in ("ATTITUDE", "GLOBAL_POSITION_INT", "VFR_HUD", "SYS_STATUS", "WIND",
                  "SERVO_OUTPUT_RAW", "MISSION_CURRENT"):
        assert abs(rate(client, mtype, start, 4.0) - 1.0) <= 0.3, mtype

    client.mav.request_data_stream_send(1, 1, 77, 1, 1)          # no such stream
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_EXTRA1, 1, 7)
    h.pump(0.02)
    assert h.server.rejected["data_stream_invalid"] == 2
    assert h.server.message_interval(0, gcs_mod.MSG_ATTITUDE) == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------
# Telemetry content
# ---------------------------------------------------------------------------------------------
def test_telemetry_content(harness_factory):
    h = harness_factory()
    v = h.vehicle
    v.mode, v.guidance, v.armed = int(Mode.AUTO), make_guidance(), True
    v.health["anemometer"] = (True, False)
    client = h.connect()
    h.pump(1.1)
    nav = v.nav

    pos = client.of("GLOBAL_POSITION_INT")[-1]
    lat, lon = ned_to_geodetic(nav.north, nav.east, *HOME)
    assert (pos.lat, pos.lon) == (round(lat * 1e7), round(lon * 1e7))
    assert (pos.vx, pos.vy) == (round(150 * math.cos(nav.cog)), round(150 * math.sin(nav.cog)))
    assert pos.hdg == 3000 and pos.time_boot_ms == 42250

    att = client.of("ATTITUDE")[-1]
    assert att.roll == pytest.approx(nav.heel, abs=1e-6)
    assert att.yaw == pytest.approx(nav.heading, abs=1e-6)
    assert (att.rollspeed, att.yawspeed) == pytest.approx((nav.roll_rate, nav.yaw_rate), abs=1e-7)

    hud = client.of("VFR_HUD")[-1]
    assert hud.airspeed == pytest.approx(nav.surge) and hud.groundspeed == pytest.approx(nav.sog)
    assert hud.heading == 30 and hud.throttle == 50            # 45 deg of a 90 deg sheet

    wind = client.of("WIND")[-1]
    assert wind.direction == pytest.approx(300.0, abs=1e-4) and wind.speed == pytest.approx(4.2)
    cov = client.of("WIND_COV")[-1]
    # Wind from 300 deg blows toward 120 deg: south-east.
    assert cov.wind_x == pytest.approx(4.2 * math.cos(math.radians(120)), abs=1e-5)
    assert cov.wind_y == pytest.approx(4.2 * math.sin(math.radians(120)), abs=1e-5)
    named = {m.name: m.value for m in client.of("NAMED_VALUE_FLOAT")}
    assert named["AppWndSpd"] == pytest.approx(5.5) and named["AppWndDir"] == pytest.approx(-50.0, abs=1e-4)

    servo = client.of("SERVO_OUTPUT_RAW")[-1]
    assert (servo.servo1_raw, servo.servo3_raw) == (1700, 1500)   # 17.5/35 deg; 45/90 deg

    ncu = client.of("NAV_CONTROLLER_OUTPUT")[-1]
    assert (ncu.nav_bearing, ncu.target_bearing, ncu.wp_dist) == (40, 37, 245)
    assert ncu.xtrack_error == pytest.approx(-3.5) and ncu.aspd_error == pytest.approx(0.4)

    status = client.of("SYS_STATUS")[-1]
    gps, anemo = gcs_mod.SENSOR_BITS["gps"], gcs_mod.SENSOR_BITS["anemometer"]
    assert status.onboard_control_sensors_present & gps and status.onboard_control_sensors_health & gps
    assert status.onboard_control_sensors_present & anemo
    assert not status.onboard_control_sensors_health & anemo
    assert status.onboard_control_sensors_enabled & gcs_mod.CONTROL_BITS
    assert status.voltage_battery == 65535 and status.battery_remaining == -1

    assert client.of("MISSION_CURRENT") and client.of("SYSTEM_TIME")[-1].time_boot_ms == 42250

    v.failsafe = "gps"
    h.pump(1.1)
    status = client.of("SYS_STATUS")[-1]
    assert not status.onboard_control_sensors_health & gps
    assert not status.onboard_control_sensors_health & gcs_mod.CONTROL_BITS

    v.mode = int(Mode.MANUAL)                  # no NAV_CONTROLLER_OUTPUT outside guided modes
    start = h.now
    h.pump(1.1)
    assert client.of("NAV_CONTROLLER_OUTPUT", since=start) == []


def test_no_data_no_nan_in_telemetry(harness_factory):
    h = harness_factory()
    v = h.vehicle
    v.nav = make_nav(north=math.nan, heel=math.inf, surge=math.nan, true_wind_from=math.nan)
    v.output = ControlOutput(rudder=math.nan, sheet=0.5, sail_angle=0.0)
    client = h.connect()
    h.pump(2.0)
    for mtype in ("GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD", "WIND", "WIND_COV",
                  "SERVO_OUTPUT_RAW"):
        assert client.of(mtype) == [], mtype
    for _, message in client.received:
        if message.get_type() == "WIND_COV":
            continue   # common.xml asks for NaN in its unknown fields
        for name in message.get_fieldnames():
            value = getattr(message, name)
            if isinstance(value, float):
                assert math.isfinite(value), (message.get_type(), name)
    v.nav = make_nav(surge=1e39, true_wind_speed=1e39)   # finite, but beyond float32
    start = h.now
    h.pump(1.1)
    assert h.server.send_errors["VFR_HUD"] >= 1 and h.server.send_errors["WIND"] >= 1
    assert client.of("VFR_HUD", since=start) == [] and client.of("ATTITUDE", since=start)
    v.nav, v.home = None, None
    start = h.now
    h.pump(1.1)
    assert {m.get_type() for t, m in client.received if t >= start} >= {"HEARTBEAT", "SYS_STATUS"}
    assert client.of("GLOBAL_POSITION_INT", since=start) == []


def test_home_position_sent_when_home_changes(harness_factory):
    h = harness_factory()
    h.vehicle.home = None
    client = h.connect()
    h.pump(0.5)
    assert client.of("HOME_POSITION") == []
    h.vehicle.home = (43.2, 6.0)
    h.pump(0.05)
    home = client.of("HOME_POSITION")[-1]
    assert (home.latitude, home.longitude) == (432000000, 60000000)


# ---------------------------------------------------------------------------------------------
# Manual input
# ---------------------------------------------------------------------------------------------
def test_manual_control_and_rc_override_only_in_manual(harness_factory):
    h = harness_factory()
    v = h.vehicle
    client = h.connect()
    client.mav.manual_control_send(1, 0, 500, 250, 0, 0)
    client.mav.rc_channels_override_send(1, 1, 1900, 0, 1100, 0, 0, 0, 0, 0)
    h.pump()
    assert v.called("manual_input") == []
    assert h.server.ignored["manual_not_in_manual_mode"] == 2

    v.mode = int(Mode.MANUAL)
    client.mav.manual_control_send(1, 0, 500, 250, 0, 0)
    h.pump(0.02)
    client.mav.manual_control_send(1, 0, 32767, 32767, -300, 0)   # y invalid: r steers
    h.pump(0.02)
    client.mav.manual_control_send(1, 0, -1000, -400, 0, 0)       # negative thrust: hard in
    h.pump(0.02)
    client.mav.manual_control_send(1, 0, 5000, 100, 0, 0)         # out of range: refused
    client.mav.manual_control_send(9, 0, 100, 100, 0, 0)          # another vehicle's
    h.pump(0.02)
    assert v.called("manual_input") == [("manual_input", 0.5, 0.25), ("manual_input", -0.3, 0.25),
                                        ("manual_input", -1.0, 0.0)]
    assert h.server.rejected["manual_out_of_range"] == 1

    del v.calls[:]
    client.mav.rc_channels_override_send(1, 1, 1900, 0, 1100, 0, 0, 0, 0, 0)
    h.pump(0.02)
    client.mav.rc_channels_override_send(1, 1, 1700, 0, 65535, 0, 0, 0, 0, 0)  # ch3 unchanged
    h.pump(0.02)
    client.mav.rc_channels_override_send(1, 1, 0, 0, 1500, 0, 0, 0, 0, 0)      # ch1 released
    h.pump(0.02)
    client.mav.rc_channels_override_send(1, 1, 2500, 0, 1500, 0, 0, 0, 0, 0)   # refused
    h.pump(0.02)
    assert v.called("manual_input") == [("manual_input", 1.0, 0.0), ("manual_input", 0.5, 0.0),
                                        ("manual_input", 0.0, 0.5)]
    assert h.server.rejected["rc_override_out_of_range"] == 1

    del v.calls[:]
    h.pump(1.2)                                                   # manual timeout, 1 s
    assert v.called("manual_input") == [("manual_input", 0.0, 1.0)]
    assert any("Manual input lost" in t for t in client.texts())
    for call in v.called("manual_input"):
        assert all(math.isfinite(x) for x in call[1:])


# ---------------------------------------------------------------------------------------------
# Mission and parameter protocols through the server
# ---------------------------------------------------------------------------------------------
def test_mission_upload_and_set_current_through_the_server(harness_factory):
    h = harness_factory()
    client = h.connect()
    items = mission_items(2)
    client.mav.mission_count_send(1, 0, len(items), 0)        # target component 0 accepted
    for seq in range(len(items)):
        h.pump(0.02)
        request = client.of("MISSION_REQUEST_INT")[-1]
        assert request.seq == seq and request.target_system == 255
        f = items[seq].message_fields()
        client.mav.mission_item_int_send(1, 1, seq, f["frame"], f["command"], 0, 1, f["param1"],
                                         f["param2"], f["param3"], f["param4"], f["x"], f["y"],
                                         f["z"], 0)
    h.pump(0.02)
    assert client.of("MISSION_ACK")[-1].type == 0
    assert len(h.store.items) == 2
    assert h.vehicle.called("mission_changed") == [("mission_changed",)]

    client.received.clear()
    client.mav.mission_set_current_send(1, 1, 1)
    client.mav.mission_set_current_send(1, 1, 5)              # no such item
    h.pump(0.02)
    assert h.vehicle.called("set_mission_current") == [("set_mission_current", 1)]
    assert client.of("MISSION_CURRENT")[0].seq == 1
    assert any(b"no item 5" in t.encode() if isinstance(t, str) else b"no item 5" in t
               for t in client.texts())

    client.mav.mission_clear_all_send(1, 1, 0)
    h.pump(0.02)
    assert h.store.items == () and len(h.vehicle.called("mission_changed")) == 2
    client.mav.mission_request_list_send(1, 1, 0)
    h.pump(0.02)
    assert client.of("MISSION_COUNT")[-1].count == 0
    assert len(h.vehicle.called("mission_changed")) == 2      # a download changes nothing


def test_parameter_messages_reach_the_param_server(harness_factory):
    store = ParameterStore([ParamDef("ILOS_DELTA", 10.0, 1.0, 100.0, "m", "lookahead", "guidance")])
    h = harness_factory(param_store=store, links=2)
    client, other = h.connect(0), h.connect(1)
    client.mav.param_request_read_send(1, 1, b"ILOS_DELTA", -1)
    client.mav.param_set_send(1, 1, b"ILOS_DELTA", math.nan, mavlink.MAV_PARAM_TYPE_REAL32)
    h.pump(0.02)
    assert client.of("PARAM_VALUE")[0].param_value == pytest.approx(10.0)
    assert store.get("ILOS_DELTA") == 10.0
    client.mav.param_set_send(1, 1, b"ILOS_DELTA", 20.0, mavlink.MAV_PARAM_TYPE_REAL32)
    h.pump(0.02)
    assert store.get("ILOS_DELTA") == 20.0
    assert other.of("PARAM_VALUE")[-1].param_value == pytest.approx(20.0)   # broadcast


# ---------------------------------------------------------------------------------------------
# Status texts, item reached
# ---------------------------------------------------------------------------------------------
def test_split_statustext():
    assert split_statustext("short") == [b"short"]
    assert split_statustext("x" * 50) == [b"x" * 50]
    assert split_statustext("x" * 100) == [b"x" * 50, b"x" * 50, b""]
    chunks = split_statustext("é" * 40)                    # 80 bytes, 2-byte characters
    assert all(len(c) <= 50 for c in chunks) and b"".join(chunks).decode() == "é" * 40
    chunks = split_statustext("y" * 5000, max_chunks=4)
    assert len(chunks) == 4 and len(chunks[-1]) < 50


def test_statustext_chunks_and_item_reached(harness_factory):
    h = harness_factory()
    client = h.connect()
    text = "Tacking onto port: heading 045 deg, wind from 300 deg at 4.2 m/s, xte 3.1 m"
    h.server.statustext(6, text)
    h.server.statustext(4, "GPS glitch")
    h.server.mission_item_reached(3)
    h.pump(0.02)
    parts = [m for m in client.of("STATUSTEXT") if m.id != 0]
    assert [p.chunk_seq for p in parts] == [0, 1] and len({p.id for p in parts}) == 1
    assert "".join(p.text for p in parts) == text
    assert [m.text for m in client.of("STATUSTEXT") if m.id == 0] == ["GPS glitch"]
    assert client.of("MISSION_ITEM_REACHED")[-1].seq == 3
    with pytest.raises(ValueError):
        h.server.statustext(9, "bad severity")
    with pytest.raises(ValueError):
        h.server.mission_item_reached(-1)


# ---------------------------------------------------------------------------------------------
# Ground-station loss
# ---------------------------------------------------------------------------------------------
def test_gcs_loss_and_reconnection(harness_factory):
    h = harness_factory()
    h.vehicle.mode, h.vehicle.armed = int(Mode.AUTO), True
    client = h.connect()
    companion = h.client(component_id=191)
    companion.heartbeat(mavlink.MAV_TYPE_ONBOARD_CONTROLLER)   # not a ground station
    h.pump(4.0)
    assert not h.server.gcs_lost
    for _ in range(3):                                         # the companion keeps talking
        companion.heartbeat(mavlink.MAV_TYPE_ONBOARD_CONTROLLER)
        h.pump(0.5)
    assert h.server.gcs_lost
    assert client.texts().count("GCS lost, continuing mission") == 1
    assert h.vehicle.called("request_mode") == [] and h.vehicle.mode == Mode.AUTO
    h.pump(3.0)
    assert client.texts().count("GCS lost, continuing mission") == 1   # said once
    client.heartbeat()
    h.pump(0.05)
    assert not h.server.gcs_lost and "GCS connected" in client.texts()


# ---------------------------------------------------------------------------------------------
# Signing
# ---------------------------------------------------------------------------------------------
def test_signing_unsigned_and_wrongly_signed_change_nothing(harness_factory):
    h = harness_factory(signing=SigningKey(KEY, link_id=7))
    v = h.vehicle
    unsigned = h.client()
    wrong = h.client(system_id=254, key=WRONG_KEY)
    stale = h.client(system_id=253, key=KEY, initial_timestamp=1000)
    signed = h.client(system_id=252, key=KEY)
    for client in (unsigned, wrong, stale):
        client.heartbeat()
        client.command(400, 1)
        client.command(176, 1, int(Mode.AUTO))
        client.mav.mission_count_send(1, 1, 1, 0)
        client.mav.setup_signing_send(1, 1, list(bytes(32)), 0)
    h.pump(0.1)
    assert v.calls == [] and not h.server._gcs_seen
    assert h.server.rejected["unsigned"] == 5
    assert h.server.rejected["bad_signature"] == 5
    assert h.server.rejected["stale_timestamp"] >= 1
    assert not h.mission_server.upload_in_progress

    signed.heartbeat()
    signed.command(400, 1)
    h.pump(0.05)
    assert v.calls == [("request_arm", True, False)]
    ack = signed.acks(400)[-1]
    assert ack.result == 0 and ack.target_system == 252
    assert signed.conn.mav.signing.goodsig_count > 0              # our replies are signed
    assert signed.conn.mav.signing.badsig_count == 0
    # (udpin sends to every address heard from, so the others overhear ACKs meant for 252.)
    assert all(a.target_system == 252 for a in unsigned.acks() + wrong.acks())

    # A captured signed frame replayed changes nothing.
    frame = signed.mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(signed.mav)
    signed.conn.write(frame)
    signed.conn.write(frame)
    h.pump(0.05)
    assert v.calls == [("request_arm", True, False), ("request_arm", False, False)]
    assert h.server.rejected["replayed"] == 1
    # SETUP_SIGNING, even signed, cannot change the key.
    signed.mav.setup_signing_send(1, 1, list(bytes(32)), 0)
    h.pump(0.05)
    assert h.server.rejected["setup_signing_refused"] == 1
    signed.command(400, 1)
    h.pump(0.05)
    assert signed.acks(400)[-1].result == 0 and len(v.calls) == 3


def test_signing_per_link_and_key_files(harness_factory, tmp_path):
    h = harness_factory(links=2, signing={1: KEY})
    open_client, signed_link_client = h.client(0), h.client(1)
    open_client.command(400, 1)
    signed_link_client.command(400, 1)
    h.pump(0.05)
    assert h.vehicle.calls == [("request_arm", True, False)]
    assert open_client.acks(400) and not signed_link_client.acks(400)

    path = tmp_path / "key.hex"
    path.write_text(KEY.hex() + "\n")
    assert load_signing_key(path) == KEY
    path.write_text("00" * 31)
    with pytest.raises(ValueError):
        load_signing_key(path)
    path.write_text("zz" * 32)
    with pytest.raises(ValueError):
        load_signing_key(path)
    assert len(key_from_passphrase("correct horse")) == 32
    with pytest.raises(ValueError):
        SigningKey(b"short")
    assert "\\x" not in repr(SigningKey(KEY)) and KEY.hex() not in repr(SigningKey(KEY))


# ---------------------------------------------------------------------------------------------
# Hostile values
# ---------------------------------------------------------------------------------------------
def test_hostile_values_are_refused_and_nothing_nan_reaches_the_vehicle(harness_factory):
    h = harness_factory()
    h.store.replace(mission_items(3))
    v = h.vehicle
    client = h.connect()
    rng = random.Random(20240605)
    specials = [math.nan, math.inf, -math.inf, 1e30, -1e30, -1.0, 0.5, 65536.0, 3.0e9, 21196.0]
    commands = [17, 20, 176, 178, 224, 300, 400, 410, 510, 511, 512, 520, MAV_CMD_UNKNOWN]
    sent = 0
    for _ in range(300):
        command = rng.choice(commands)
        params = [rng.choice(specials + [0.0, 1.0, 10.0]) for _ in range(7)]
        client.command(command, *params)
        sent += 1
        if sent % 25 == 0:
            h.pump(0.02)
    for _ in range(50):
        client.mav.manual_control_send(1, rng.randint(-32768, 32767), rng.randint(-32768, 32767),
                                       rng.randint(-32768, 32767), rng.randint(-32768, 32767), 0)
        client.mav.rc_channels_override_send(1, 1, rng.randint(0, 65535), 0,
                                             rng.randint(0, 65535), 0, 0, 0, 0, 0)
        client.mav.set_mode_send(1, rng.randint(0, 255), rng.randint(0, 2**32 - 1))
        client.mav.request_data_stream_send(1, 1, rng.randint(0, 255), rng.randint(0, 65535),
                                            rng.randint(0, 255))
    v.mode = int(Mode.MANUAL)
    for _ in range(50):
        client.mav.manual_control_send(1, rng.randint(-32768, 32767), rng.randint(-32768, 32767),
                                       rng.randint(-32768, 32767), rng.randint(-32768, 32767), 0)
        client.mav.rc_channels_override_send(1, 1, rng.randint(0, 65535), 0,
                                             rng.randint(0, 65535), 0, 0, 0, 0, 0)
    h.pump(0.2)
    assert len(client.of("COMMAND_ACK")) == sent + 50           # every command answered (+ SET_MODE)
    assert h.server.rejected["handler_error"] == 0 and h.server.rejected["vehicle_error"] == 0
    assert h.server.rejected["command_nan"] > 0 and h.server.rejected["command_out_of_range"] > 0
    for call in v.calls:
        for value in call[1:]:
            if isinstance(value, float):
                assert math.isfinite(value), call
        if call[0] == "manual_input":
            assert -1.0 <= call[1] <= 1.0 and 0.0 <= call[2] <= 1.0
        if call[0] == "request_mode":
            assert call[1] in SUPPORTED_MODES
        if call[0] == "set_speed":
            assert call[1] is None or 0.0 < call[1] <= GroundStationConfig().max_set_speed_mps
    assert len(h.store.items) == 3                              # the mission is untouched


# ---------------------------------------------------------------------------------------------
# build_ground_station
# ---------------------------------------------------------------------------------------------
def test_build_ground_station_wires_everything(tmp_path):
    @dataclass
    class ProcessLike(FakeVehicle):
        mission_store: MissionStore = None
        parameter_store: object = None

    store = MissionStore()
    params = ParameterStore([ParamDef("ILOS_DELTA", 10.0, 1.0, 100.0, "m", "lookahead", "guidance")])
    vehicle = ProcessLike(store=store, mission_store=store, parameter_store=params)
    key_file = tmp_path / "key"
    key_file.write_text(KEY.hex())
    server = build_ground_station(vehicle, ["udpin:127.0.0.1:0"], signing_key_path=str(key_file))
    try:
        port = server.links[0].local_address[1]
        assert server.filenos()
        client = Client(port, key=KEY)
        client.heartbeat()
        client.mav.mission_count_send(1, 1, 0, 0)
        client.mav.param_request_read_send(1, 1, b"ILOS_DELTA", -1)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and not (client.of("MISSION_ACK") and client.of("PARAM_VALUE")):
            server.poll(time.monotonic())
            client.drain(0.0)
            time.sleep(0.002)
        assert client.of("MISSION_ACK")[-1].type == 0
        assert vehicle.called("mission_changed") == [("mission_changed",)]   # once, via the callback
        assert client.of("PARAM_VALUE")[-1].param_value == pytest.approx(10.0)
        params.set("ILOS_DELTA", 12.0)             # a change by other means is broadcast
        server.poll(time.monotonic())
        time.sleep(0.01)
        client.drain(0.0)
        assert client.of("PARAM_VALUE")[-1].param_value == pytest.approx(12.0)
        client.close()
    finally:
        server.close()
    assert server.links[0].closed
    with pytest.raises(ValueError):
        build_ground_station(FakeVehicle(), ["udpin:127.0.0.1:0"])    # no mission store


# ---------------------------------------------------------------------------------------------
# tools.watch
# ---------------------------------------------------------------------------------------------
def test_watch_snapshot_from_messages():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    snap = watch.Snapshot()
    heartbeat = mavlink.MAVLink_heartbeat_message(11, 3, 1 | 8 | 128, 10, 4, 3)

    def feed(message):
        decoded = mav.decode(bytearray(message.pack(mav)))
        snap.update(decoded)

    feed(heartbeat)
    feed(mavlink.MAVLink_servo_output_raw_message(0, 0, 1100, 0, 1900, 0, 0, 0, 0, 0))
    feed(mavlink.MAVLink_statustext_message(6, b"a" * 50, 9, 0))
    feed(mavlink.MAVLink_statustext_message(6, b"bc", 9, 1))
    assert snap.system_id == 1 and snap.mode == Mode.AUTO and snap.armed
    assert snap.rudder_deg == pytest.approx(-35.0) and snap.sheet_deg == pytest.approx(90.0)
    assert snap.texts[-1] == "INFO: " + "a" * 50 + "bc"
    assert "GLOBAL_POSITION_INT" in snap.missing()
    text = "\n".join(snap.render())
    assert "mode AUTO" in text and "ARMED" in text and "--" in text


def test_watch_once_against_the_server(harness_factory):
    h = harness_factory()
    h.vehicle.mode, h.vehicle.armed, h.vehicle.guidance = int(Mode.AUTO), True, make_guidance()
    out, err = io.StringIO(), io.StringIO()
    result = {}
    argv = ["--connect", f"udpout:127.0.0.1:{h.ports[0]}", "--once", "--timeout", "8"]
    thread = threading.Thread(target=lambda: result.update(code=watch.main(argv, out=out, err=err)))
    thread.start()
    deadline = time.monotonic() + 10.0
    while thread.is_alive() and time.monotonic() < deadline:
        h.server.poll(time.monotonic())
        time.sleep(0.005)
    thread.join(1.0)
    assert result.get("code") == 0, err.getvalue()
    text = out.getvalue()
    lat, lon = ned_to_geodetic(h.vehicle.nav.north, h.vehicle.nav.east, *HOME)
    assert "mode AUTO" in text and "ARMED" in text
    assert f"{round(lat * 1e7) / 1e7:.7f}" in text and f"{round(lon * 1e7) / 1e7:.7f}" in text
    assert "heel      +12.0 deg" in text
    assert "true from 300 deg at 4.2 m/s" in text and "apparent -50 deg at 5.5 m/s" in text
    assert "cross-track -3.5 m" in text and "rudder +17.5 deg" in text and "sheet 45.0 deg" in text
    assert h.server.gcs_lost is False and h.server._gcs_seen     # its heartbeats counted


def test_watch_once_times_out_without_a_vehicle():
    probe = Link("udpin:127.0.0.1:0", 9, 1, decode_records=False)
    port = probe.local_address[1]
    probe.close()
    err = io.StringIO()
    code = watch.main(["--connect", f"udpin:127.0.0.1:{port}", "--once", "--timeout", "0.3"],
                      out=io.StringIO(), err=err)
    assert code == 1 and "no vehicle heard" in err.getvalue()
    assert watch.main(["--once", "--timeout", "-1"], out=io.StringIO(), err=io.StringIO()) == 2
