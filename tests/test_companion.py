"""Companion mode on an ArduPilot Rover board (issue 12): the RC mapping read from the board's
parameters, the telemetry -> records conversion and the overrides against a scripted Rover on a
real socket, the refusals, and, with ``$ARDUPILOT_SITL``, the autopilot sailing the quarter-size
rectangle as the companion of ardurover flying this project's yacht (JSON backend)."""
import math
import subprocess
import sys
import threading
import time

import pytest

from mavlink_bridge import vehicle_records as vr
from mavlink_bridge.ardupilot_board import ArduPilotBoard
from mavlink_bridge.ardupilot_setup import (BoardNotReady, RcInput, channel_parameter_names,
                                            check_sailing_setup, parameter_names)
from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.links import Link
from tools.hil import ROOT, free_udp_port, wait_for

#: A sailboat board as xj12.parm sets it up, with ArduPilot's defaults for the rest.
SAILBOAT = {"SAIL_ENABLE": 1, "SAIL_ANGLE_MIN": 0, "SAIL_ANGLE_MAX": 90, "SYSID_MYGCS": 255,
            "RCMAP_ROLL": 1, "RCMAP_THROTTLE": 3, "PILOT_STEER_TYPE": 0, "RC_OVERRIDE_TIME": 3,
            "SERVO1_FUNCTION": 26, "SERVO4_FUNCTION": 89, "MANUAL_STR_EXPO": 0,
            **{f"RC{n}_{k}": v for n in (1, 3) for k, v in
               (("MIN", 1100), ("TRIM", 1500), ("MAX", 1900), ("DZ", 30), ("REVERSED", 0))}}
RUDDER_LIMIT = math.radians(35)


def _ardupilot_control_in(ch: RcInput, pwm):
    """Rover's RC_Channel::pwm_to_angle_dz_trim as a fraction of full scale (the board side)."""
    high, low = ch.trim + ch.dead_zone, ch.trim - ch.dead_zone
    sign = -1 if ch.reversed else 1
    pwm = min(max(pwm, ch.pwm_min), ch.pwm_max)
    if pwm > high:
        return sign * (pwm - high) / (ch.pwm_max - high)
    if pwm < low:
        return sign * (pwm - low) / (low - ch.pwm_min)
    return 0.0


@pytest.mark.parametrize("reversed_", [False, True])
def test_override_pwm_is_what_rover_reads_back(reversed_):
    params = {**SAILBOAT, "RC1_REVERSED": int(reversed_), "RC1_DZ": 20, "RC1_MIN": 1000}
    setup, warnings = check_sailing_setup(params, 255, RUDDER_LIMIT)
    assert warnings == []
    for rudder_deg in (-35, -20, -3, 0, 3, 17.5, 35):
        pwm = setup.steering_pwm(math.radians(rudder_deg))
        back = _ardupilot_control_in(setup.steering, pwm)
        assert back == pytest.approx(rudder_deg / 35, abs=2e-3), (rudder_deg, pwm)
    assert setup.steering_pwm(math.radians(60)) == setup.steering_pwm(math.radians(35))
    for sheet_deg in (0, 10, 45, 90):
        back = _ardupilot_control_in(setup.mainsail, setup.mainsail_pwm(math.radians(sheet_deg)))
        assert back == pytest.approx(sheet_deg / 90, abs=3e-3)       # 0 in, 100 % eased


def test_steering_expo_is_inverted():
    setup, _ = check_sailing_setup({**SAILBOAT, "MANUAL_STR_EXPO": 0.4}, 255, RUDDER_LIMIT)
    for s in (-1.0, -0.5, -0.1, 0.3, 0.8):
        x = _ardupilot_control_in(setup.steering, setup.steering_pwm(s * RUDDER_LIMIT))
        expo = (1 - 0.4) * x / (1 - 0.4 * abs(x))              # Rover's input_expo
        assert expo == pytest.approx(s, abs=4e-3)


def test_mainsail_input_channel_by_option():
    params = {**SAILBOAT, "RC6_OPTION": 207,
              **{f"RC6_{k}": v for k, v in (("MIN", 1000), ("TRIM", 1000), ("MAX", 2000),
                                             ("DZ", 0), ("REVERSED", 0))}}
    with pytest.raises(BoardNotReady, match="RC6: need MIN < TRIM - DZ"):
        check_sailing_setup(params, 255, RUDDER_LIMIT)
    params["RC6_TRIM"] = 1050
    setup, _ = check_sailing_setup(params, 255, RUDDER_LIMIT)
    assert setup.mainsail.channel == 6


@pytest.mark.parametrize("change, reason", [
    ({"SAIL_ENABLE": 0}, "SAIL_ENABLE is not 1"),
    ({"SERVO4_FUNCTION": 0}, "no mainsail output"),
    ({"SERVO1_FUNCTION": 0}, "no steering output"),
    ({"SYSID_MYGCS": 250}, "SYSID_MYGCS is 250"),
    ({"RC_OVERRIDE_TIME": -1}, "RC_OVERRIDE_TIME is negative"),
    ({"PILOT_STEER_TYPE": 1}, "PILOT_STEER_TYPE is not 0"),
    ({"RC1_TRIM": None}, "RC1 calibration not read"),
])
def test_boards_not_set_up_for_sailing_are_refused(change, reason):
    params = {k: v for k, v in {**SAILBOAT, **change}.items() if v is not None}
    with pytest.raises(BoardNotReady, match=reason):
        check_sailing_setup(params, 255, RUDDER_LIMIT)


class ScriptedRover:
    """A Rover board on a real UDP socket: heartbeats (mode, arming), parameters, telemetry
    with chosen values, and a record of the RC overrides, mode and arming commands it gets."""

    def __init__(self, params=SAILBOAT):
        self.port = free_udp_port()
        self.link = Link(f"udpin:127.0.0.1:{self.port}", 1, 1, decode_records=False)
        self.params = dict(params)
        self.mode, self.armed = 4, False          # HOLD, disarmed
        self.overrides, self.commands = [], []
        self.boot = time.monotonic()
        self.silent = False                       # True: no ATTITUDE (a failed AHRS)
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _ms(self):
        return int(1000 * (time.monotonic() - self.boot))

    def _run(self):
        mav = self.link.mav
        next_tm = 0.0
        while not self.stop:
            for msg in self.link.recv(0.01):
                kind = msg.get_type()
                if kind == "PARAM_REQUEST_READ":
                    name = msg.param_id
                    if name in self.params:
                        self.link.send(mav.param_value_encode(name.encode(), self.params[name],
                                                              9, len(self.params), 0))
                elif kind == "RC_CHANNELS_OVERRIDE":
                    self.overrides.append((msg.get_srcSystem(), msg.chan1_raw, msg.chan3_raw,
                                           msg.chan2_raw))
                elif kind == "SET_MODE":
                    self.mode = msg.custom_mode
                    self.commands.append(("mode", msg.custom_mode))
                elif kind == "COMMAND_LONG" and msg.command == \
                        mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                    self.armed = msg.param1 == 1
                    self.commands.append(("arm", msg.param1))
            now = time.monotonic()
            if self.link.has_peer and now >= next_tm:
                next_tm = now + 0.05
                base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                    mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
                self.link.send(mav.heartbeat_encode(mavlink.MAV_TYPE_SURFACE_BOAT,
                                                    mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                                    self.mode, 4, 3))
                t = self._ms()
                self.link.send(mav.gps_raw_int_encode(t * 1000, 3, 388700000, 1215300000, 0,
                                                      120, 65535, 300, 9000, 11, h_acc=1500))
                self.link.send(mav.global_position_int_encode(t, 388700000, 1215300000, 0, 0,
                                                              -200, 300, 0, 9000))
                if not self.silent:
                    self.link.send(mav.attitude_encode(t, 0.1, 0.0, -2.0, 0.02, 0.0, -0.05))
                self.link.send(mav.wind_encode(180.0, 8.0, 0.0))
                self.link.send(mav.named_value_float_encode(t, b"AppWndSpd", 9.5))
                self.link.send(mav.named_value_float_encode(t, b"AppWndDir", -40.0))

    def close(self):
        self.stop = True
        self.thread.join(2.0)
        self.link.close()


@pytest.fixture
def rover():
    made = []

    def start(**kw):
        r = ScriptedRover(**kw)
        made.append(r)
        return r

    yield start
    for r in made:
        r.close()


def test_telemetry_becomes_records_with_ardupilot_units_and_signs(rover):
    r = rover()
    said = []
    board = ArduPilotBoard(f"udpout:127.0.0.1:{r.port}", say=lambda t, s=6: said.append(t))
    try:
        assert board.target == (1, 1)
        assert "steering on RC1, mainsail on RC3" in said[-1]
        got = {}

        def latest():       # the newest of each; a GPS record before GPS_RAW_INT has no fix yet
            for x in board.recv():
                got[type(x)] = x
            return len(got) == 3 and got[vr.GpsRecord].fix_type == 3

        assert wait_for(latest, 5.0)
        gps, att, wind = got[vr.GpsRecord], got[vr.AttitudeRecord], got[vr.ApparentWindRecord]
        assert (gps.vel_north_mps, gps.vel_east_mps) == (-2.0, 3.0)      # cm/s -> m/s
        assert gps.cog_rad == pytest.approx(math.atan2(3, -2))
        assert (gps.fix_type, gps.satellites, gps.eph_m) == (3, 11, 1.5)  # h_acc in mm
        assert (att.roll_rad, att.heading_rad, att.yaw_rate_rps) == pytest.approx((0.1, -2.0,
                                                                                   -0.05))
        assert wind.speed_mps == pytest.approx(9.5)
        assert wind.angle_rad == pytest.approx(math.radians(-40))      # FROM port: negative
        assert gps.time_s == pytest.approx(att.time_s, abs=0.2)         # the boot clock
        assert board.board_true_wind[1] == pytest.approx(8.0)
    finally:
        board.close()


def test_overrides_manual_arming_and_release(rover):
    r = rover()
    board = ArduPilotBoard(f"udpout:127.0.0.1:{r.port}")
    try:
        cmd = vr.ActuatorCommandRecord(1.0, 1, math.radians(17.5), math.radians(45))
        board.send(cmd)                        # not sailing yet: nothing overridden
        board.set_released(False)
        assert wait_for(lambda: board.recv() is not None and board.send(cmd) and r.mode == 0
                        and r.armed and board.board_armed, 5.0, interval=0.1)
        assert ("mode", 0) in r.commands and ("arm", 1.0) in r.commands
        assert wait_for(lambda: r.overrides, 2.0)
        sysid, steer, sail, other = r.overrides[-1]
        assert sysid == 255 and other == 65535                      # from SYSID_MYGCS; others
        assert steer == 1500 + 30 + round(0.5 * 370)                # half to starboard
        assert sail == 1500 + 30 + round(0.5 * 370)                 # sheet half eased
        board.set_released(True)                                     # disarmed / failsafe
        for _ in range(5):
            board.send(cmd)
        assert wait_for(lambda: r.overrides[-3:] == [(255, 0, 0, 65535)] * 3, 2.0)  # released
        time.sleep(0.3)
        n = len(r.overrides)
        board.send(cmd)
        time.sleep(0.3)
        assert len(r.overrides) == n and r.overrides[-4][1:3] == (1715, 1715)  # then nothing
    finally:
        board.close()


def test_pilot_leaving_manual_ends_companion_control(rover):
    r = rover()
    said = []
    board = ArduPilotBoard(f"udpout:127.0.0.1:{r.port}", say=lambda t, s=6: said.append(t))
    cmd = vr.ActuatorCommandRecord(1.0, 1, 0.1, 0.5)
    try:
        board.set_released(False)
        assert wait_for(lambda: board.recv() is not None and board.send(cmd) and r.mode == 0
                        and board.board_mode == 0, 5.0, interval=0.1)
        r.mode = 4                                                   # the pilot's mode switch
        assert wait_for(lambda: board.recv() is not None and board.released, 3.0)
        assert any("left MANUAL" in t for t in said)
        board.set_released(False)                                    # still armed: stays off
        assert board.released
        board.set_released(True)                                     # disarmed ...
        board.set_released(False)                                    # ... armed again: back
        assert not board.released
    finally:
        board.close()


def test_autopilot_refuses_a_board_not_set_up_for_sailing(rover, tmp_path):
    r = rover(params={**SAILBOAT, "SAIL_ENABLE": 0})
    p = subprocess.run([sys.executable, "-m", "autopilot", "--board",
                        f"ardupilot:udpout:127.0.0.1:{r.port}", "--no-gcs", "--state-dir",
                        str(tmp_path / "s")], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2, p.stderr
    assert "not set up for companion sailing: SAIL_ENABLE is not 1" in p.stderr


def test_autopilot_process_overrides_and_releases_on_failsafe(rover, processes, tmp_path):
    """The autopilot process as companion (``--board ardupilot:``, the stored mission, --auto):
    it takes the board into MANUAL, armed, and overrides; a stale attitude fails safe and
    releases the overrides; when the attitude returns, the overrides resume."""
    from tests.test_hil import _autopilot
    r = rover()
    ap = processes("autopilot", _autopilot("udpout:127.0.0.1:9", tmp_path, "--board",
                                           f"ardupilot:udpout:127.0.0.1:{r.port}"))
    assert wait_for(lambda: len(r.overrides) > 20, 90), ap.output()
    assert r.mode == 0 and r.armed and r.overrides[-1][0] == 255
    assert r.overrides[-1][1] not in (0, 65535)
    r.silent = True
    assert wait_for(lambda: r.overrides[-3:] == [(255, 0, 0, 65535)] * 3, 10), ap.output()
    assert wait_for(lambda: "failsafe (ahrs)" in ap.output(), 5)
    time.sleep(0.3)
    n = len(r.overrides)
    time.sleep(1.0)
    assert len(r.overrides) == n                          # released: the board has control
    r.silent = False
    assert wait_for(lambda: len(r.overrides) > n and r.overrides[-1][1] != 0, 10), ap.output()
    assert wait_for(lambda: "failsafe cleared" in ap.output(), 5), ap.output()
    ap.stop()
    assert r.overrides[-1][1:3] == (0, 0)                 # released at exit


def test_parameter_names_cover_both_channels():
    names = set(parameter_names())
    assert {"SAIL_ENABLE", "SYSID_MYGCS", "RC_OVERRIDE_TIME", "RC16_OPTION"} <= names
    assert channel_parameter_names(3) == ["RC3_MIN", "RC3_TRIM", "RC3_MAX", "RC3_DZ",
                                          "RC3_REVERSED"]


@pytest.mark.timeout(900)
def test_rectangle_sailed_as_companion_of_ardupilot_sitl(tmp_path):
    """In the loop: ardurover flies this project's yacht (JSON backend) and this autopilot, its
    companion, sails the quarter-size rectangle through it (MANUAL, RC overrides); the summary
    figures against the same scenario sailed normally (in process)."""
    from tests.test_ardupilot_json import SMALL_RECTANGLE, _ardurover
    _ardurover()
    from tools.companion import run_companion
    from tools.run import run_in_process
    from tools.scenario import load_scenario

    sc = load_scenario(SMALL_RECTANGLE)
    res = run_companion(sc, json_path=str(tmp_path / "companion.json"))
    normal = run_in_process(sc)
    for x in (normal, res):
        print({k: x[k] for k in ("mission_complete", "waypoints_reached", "travel_time_s",
                                 "tacks", "gybes", "max_heel_deg")},
              [round(leg["xte_rms_m"], 2) for leg in x["legs"]])
    assert res["mission_complete"], res["waypoints_reached"]
    assert res["waypoints_reached"] == normal["waypoints_reached"] == [1, 2, 3, 4]
    assert res["travel_time_s"] == pytest.approx(normal["travel_time_s"], rel=0.15)
    for a, b in zip(res["legs"], normal["legs"]):
        assert a["xte_rms_m"] < b["xte_rms_m"] + 5.0
    board = res["processes"]["stats"]["board"]["ardupilot"]
    assert board["overrides_sent"] > 0.9 * res["sim_time_s"] * sc.control_rate_hz
    assert res["processes"]["sitl_stats"]["restarts"] == 0
