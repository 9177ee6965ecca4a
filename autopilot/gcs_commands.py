"""The vehicle's side of the ground-station commands: what each command and manual input does.

A mixin of :class:`autopilot.gcs.GroundStationServer` (the protocol machinery, routing and
acknowledgement, is :class:`mavlink_bridge.gcs_server.GroundStationProtocol`). The commands, their
parameters and results are tabulated in docs/ground-station.md.
"""
from __future__ import annotations

import math
from typing import Optional

from autopilot.modes import MANUAL_INPUT_MODES, SUPPORTED_MODES, Mode
from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_DO_SET_MISSION_CURRENT,
    MAV_CMD_DO_SET_HOME, MAV_CMD_DO_SET_MODE, MAV_CMD_GET_HOME_POSITION, MAV_CMD_MISSION_START,
    MAV_CMD_RUN_PREARM_CHECKS,
    MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED, MAV_RESULT_FAILED, MAV_RESULT_TEMPORARILY_REJECTED, MAV_SEVERITY_WARNING)
from mavlink_bridge.gcs_encoding import (RC_IGNORE, RC_PWM_VALID, RC_RELEASE, RUDDER_NEUTRAL,
                                         SHEET_NEUTRAL, pwm_to_rudder_norm, pwm_to_sheet_norm)
from mavlink_bridge.gcs_common import Context, Refused, integer_param, is_unset
from mavlink_bridge.gcs_server import UINT16_MAX
from mavlink_bridge.modes import decode_set_mode as _decode_mode_request

_MAV_RESULT_MAX = mavlink.MAV_RESULT_ENUM_END - 1   # the highest MAV_RESULT value
INT16_MAX = 32767
MSG_SET_MODE = mavlink.MAVLINK_MSG_ID_SET_MODE
MSG_HOME_POSITION = mavlink.MAVLINK_MSG_ID_HOME_POSITION

ARM_FORCE_MAGIC = 21196.0
"""``COMPONENT_ARM_DISARM`` param2 that forces arming/disarming (common.xml)."""


def decode_set_mode(base_mode, custom_mode, custom_sub_mode=0) -> Optional[Mode]:
    """A mode request decoded into one of the vehicle's supported modes, or None."""
    number = _decode_mode_request(base_mode, custom_mode, custom_sub_mode, SUPPORTED_MODES)
    return None if number is None else Mode(number)


class VehicleCommands:
    """Command, mode-request and manual-input handlers (mixed into the ground-station server)."""

    def _init_commands(self) -> None:
        self._manual_rudder = RUDDER_NEUTRAL
        self._manual_sheet = SHEET_NEUTRAL
        self._manual_last: Optional[float] = None
        self._manual_timed_out = False
        self._last_home = None
        self._message_handlers.update({
            "SET_MODE": self._on_set_mode,
            "MANUAL_CONTROL": self._on_manual_control,
            "RC_CHANNELS_OVERRIDE": self._on_rc_override,
            "MISSION_SET_CURRENT": self._on_mission_set_current,
        })
        self._command_handlers.update({
            MAV_CMD_NAV_LOITER_UNLIM: self._cmd_loiter_unlim,
            MAV_CMD_NAV_RETURN_TO_LAUNCH: self._cmd_return_to_launch,
            MAV_CMD_DO_SET_MODE: self._cmd_do_set_mode,
            MAV_CMD_DO_CHANGE_SPEED: self._cmd_do_change_speed,
            MAV_CMD_DO_SET_MISSION_CURRENT: self._cmd_set_mission_current,
            MAV_CMD_MISSION_START: self._cmd_mission_start,
            MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            MAV_CMD_GET_HOME_POSITION: self._cmd_get_home_position,
            MAV_CMD_DO_SET_HOME: self._cmd_do_set_home,
            MAV_CMD_RUN_PREARM_CHECKS: lambda params, ctx: self._vehicle_result(
                "run_prearm_checks"),
        })

    def _poll_vehicle(self, now: float) -> None:
        self._check_manual(now)
        self._check_home(now)

    def _on_mission_set_current(self, message, ctx: Context) -> None:
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        seq = int(message.seq)
        count = len(self.mission_server.store.items)
        if not 0 <= seq < count:
            self.rejected["mission_seq_out_of_range"] += 1
            self.statustext(MAV_SEVERITY_WARNING,
                            f"Mission: no item {seq} to set current ({count} items)")
            return
        if self._call_vehicle("set_mission_current", seq) is True:
            self._send_all(self.mission_server.mission_current_message())
        else:
            self.statustext(MAV_SEVERITY_WARNING, f"Mission: cannot set current item {seq}")

    def mission_current_changed(self) -> None:
        """Broadcast MISSION_CURRENT now (the current item or the mission state changed)."""
        self._send_all(self.mission_server.mission_current_message())

    def _vehicle_result(self, name: str, *args) -> int:
        """A vehicle request returning a MAV_RESULT; anything else counts as FAILED."""
        result = self._call_vehicle(name, *args)
        if isinstance(result, bool) or not isinstance(result, int) or not (
                0 <= result <= _MAV_RESULT_MAX):
            if result is not None:
                self._log.error("vehicle.%s returned %r, not a MAV_RESULT", name, result)
            return MAV_RESULT_FAILED
        return result

    def _vehicle_mode(self) -> int:
        try:
            return int(self.vehicle.mode)
        except (TypeError, ValueError):
            return int(Mode.INITIALISING)

    def _request_mode(self, mode: Mode) -> int:
        return self._vehicle_result("request_mode", mode)

    def _cmd_do_set_mode(self, params: tuple, ctx: Context) -> int:
        if math.isnan(float(params[0])) or math.isnan(float(params[1])):
            raise Refused(MAV_RESULT_DENIED, "command_nan")
        mode = decode_set_mode(params[0], params[1], params[2])
        if mode is None:
            raise Refused(MAV_RESULT_DENIED, "mode_not_supported")
        return self._request_mode(mode)

    def _on_set_mode(self, message, ctx: Context) -> None:
        if not self._for_us(message.target_system):
            self.ignored["not_for_us"] += 1
            return
        mode = decode_set_mode(message.base_mode, message.custom_mode, 0)
        if mode is None:
            self.rejected["mode_not_supported"] += 1
            result = MAV_RESULT_DENIED
        else:
            result = self._request_mode(mode)
        self._ack(ctx, MSG_SET_MODE, result)   # ArduPilot acknowledges SET_MODE this way

    def _cmd_return_to_launch(self, params: tuple, ctx: Context) -> int:
        return self._request_mode(Mode.RTL)

    def _cmd_loiter_unlim(self, params: tuple, ctx: Context) -> int:
        if not (is_unset(params[4]) and is_unset(params[5])):
            # A loiter point other than "here" cannot be handed to the vehicle.
            raise Refused(MAV_RESULT_DENIED, "loiter_position_not_supported")
        return self._request_mode(Mode.LOITER)

    def _cmd_arm_disarm(self, params: tuple, ctx: Context) -> int:
        arm = integer_param(params[0], 0, 1)
        force_param = float(params[1])
        force = math.isfinite(force_param) and force_param == ARM_FORCE_MAGIC
        return self._vehicle_result("request_arm", bool(arm), force)

    def _mission_count(self) -> int:
        return len(self.mission_server.store.items)

    def _cmd_mission_start(self, params: tuple, ctx: Context) -> int:
        first = integer_param(params[0], 0, UINT16_MAX)
        last = integer_param(params[1], 0, UINT16_MAX)
        count = self._mission_count()
        if count and (first >= count or last >= count or (last and last < first)):
            raise Refused(MAV_RESULT_DENIED, "command_out_of_range")
        return self._vehicle_result("start_mission", first, last)

    def _cmd_set_mission_current(self, params: tuple, ctx: Context):
        seq = integer_param(params[0], -1, UINT16_MAX)
        if seq == -1:
            return MAV_RESULT_ACCEPTED   # "-1: the current item" (reset without a change)
        if seq >= self._mission_count():
            raise Refused(MAV_RESULT_DENIED, "command_out_of_range")
        if self._call_vehicle("set_mission_current", seq) is not True:
            return MAV_RESULT_FAILED
        return MAV_RESULT_ACCEPTED, lambda: self._send_all(
            self.mission_server.mission_current_message())

    def _cmd_do_change_speed(self, params: tuple, ctx: Context) -> int:
        integer_param(params[0], 0, 1)   # 0 airspeed, 1 ground speed: both mean boat speed
        speed = float(params[1])
        if math.isnan(speed):
            raise Refused(MAV_RESULT_DENIED, "command_nan")
        if speed == -1.0:
            return MAV_RESULT_ACCEPTED    # "no change"
        if speed == -2.0:
            return self._vehicle_result("set_speed", None)   # back to the default speed
        if not (math.isfinite(speed) and 0.0 < speed <= self.config.max_set_speed_mps):
            raise Refused(MAV_RESULT_DENIED, "command_out_of_range")
        return self._vehicle_result("set_speed", speed)

    def _cmd_do_set_home(self, params: tuple, ctx: Context) -> int:
        """p1 1: here (the current fix); 0: p5 latitude, p6 longitude (deg; COMMAND_INT: deg
        * 1e7), as ArduPilot."""
        use_current = integer_param(params[0], 0, 1)
        if use_current:
            return self._vehicle_result("set_home", None, None)
        scale = 1e-7 if ctx.command_int else 1.0
        lat, lon = float(params[4]) * scale, float(params[5]) * scale
        if not (math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90.0
                and abs(lon) <= 180.0) or (lat == 0.0 and lon == 0.0):
            raise Refused(MAV_RESULT_DENIED, "command_out_of_range")
        return self._vehicle_result("set_home", lat, lon)

    def _cmd_get_home_position(self, params: tuple, ctx: Context):
        home = self._build_home_position()
        if not home:
            return MAV_RESULT_TEMPORARILY_REJECTED
        return MAV_RESULT_ACCEPTED, self._reply_with(home, [ctx.link_state])

    def _apply_manual(self, rudder: Optional[float], sheet: Optional[float], now: float,
                      kind: str) -> None:
        if self._vehicle_mode() not in MANUAL_INPUT_MODES:
            self.ignored["manual_not_in_manual_mode"] += 1
            return
        if rudder is not None:
            self._manual_rudder = rudder
        if sheet is not None:
            self._manual_sheet = sheet
        self._manual_last = now
        self._manual_timed_out = False
        self.manual_inputs[kind] += 1
        self._call_vehicle("manual_input", self._manual_rudder, self._manual_sheet)

    def _on_manual_control(self, message, ctx: Context) -> None:
        if int(message.target) not in (0, self.system_id):
            self.ignored["not_for_us"] += 1
            return
        axes = {}
        for name in ("y", "z", "r"):
            value = int(getattr(message, name))
            if value == INT16_MAX:
                axes[name] = None    # "this axis is invalid"
            elif -1000 <= value <= 1000:
                axes[name] = value
            else:
                self.rejected["manual_out_of_range"] += 1
                return
        steer = axes["y"] if axes["y"] is not None else axes["r"]
        rudder = None if steer is None else steer / 1000.0
        sheet = None if axes["z"] is None else max(0, axes["z"]) / 1000.0
        self._apply_manual(rudder, sheet, ctx.now, "manual_control")

    def _on_rc_override(self, message, ctx: Context) -> None:
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        values = []
        for channel, convert, neutral in ((message.chan1_raw, pwm_to_rudder_norm, RUDDER_NEUTRAL),
                                          (message.chan3_raw, pwm_to_sheet_norm, SHEET_NEUTRAL)):
            pwm = int(channel)
            if pwm == RC_IGNORE:
                values.append(None)
            elif pwm == RC_RELEASE:
                values.append(neutral)
            elif RC_PWM_VALID[0] <= pwm <= RC_PWM_VALID[1]:
                values.append(convert(pwm))
            else:
                self.rejected["rc_override_out_of_range"] += 1
                return
        self._apply_manual(values[0], values[1], ctx.now, "rc_override")

    def _check_manual(self, now: float) -> None:
        if self._vehicle_mode() not in MANUAL_INPUT_MODES:
            self._manual_rudder, self._manual_sheet = RUDDER_NEUTRAL, SHEET_NEUTRAL
            self._manual_last = None
            self._manual_timed_out = False
            return
        if (self._manual_last is not None and not self._manual_timed_out
                and now - self._manual_last > self.config.manual_timeout_s):
            self._manual_timed_out = True
            self._manual_rudder, self._manual_sheet = RUDDER_NEUTRAL, SHEET_NEUTRAL
            self._call_vehicle("manual_input", RUDDER_NEUTRAL, SHEET_NEUTRAL)
            self.statustext(MAV_SEVERITY_WARNING, "Manual input lost: rudder centred, sail eased")

    def _check_home(self, now: float) -> None:
        home = self.vehicle.home
        if home == self._last_home:
            return
        self._last_home = home
        messages = self._build_home_position()
        if messages:
            for state in self._links:
                for message in messages:
                    self._send(state, message)
                if state.intervals.get(MSG_HOME_POSITION) is not None:
                    state.next_due[MSG_HOME_POSITION] = now + state.intervals[MSG_HOME_POSITION]
