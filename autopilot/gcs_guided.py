"""GUIDED inputs from a ground station: the three ways a client hands the boat a point to sail to.

A mixin of :class:`autopilot.gcs.GroundStationServer`, like :mod:`autopilot.gcs_commands`. Each
input is checked here (frame, finite latitude and longitude in range) and handed to
``vehicle.guided_goto(lat_deg, lon_deg, change_mode)``, which sails there in GUIDED (mode 15,
ArduPilot Rover's number) and loiters on arrival (docs/ground-station.md#guided):

| input | sent by | outside GUIDED | answer |
| --- | --- | --- | --- |
| ``MAV_CMD_DO_REPOSITION`` (192), ``COMMAND_INT`` or ``COMMAND_LONG`` | MAVSDK ``goto_location``, MAVProxy with ``guided_use_reposition`` | switches to GUIDED when param2 has ``MAV_DO_REPOSITION_FLAGS_CHANGE_MODE``, else DENIED | ``COMMAND_ACK`` |
| ``MISSION_ITEM_INT`` / ``MISSION_ITEM`` with ``current`` = 2 | MAVProxy ``guided LAT LON ALT`` | refused (``MAV_MISSION_ERROR``), as ArduPilot Rover | ``MISSION_ACK`` |
| ``SET_POSITION_TARGET_GLOBAL_INT`` | offboard scripts | ignored (counted), as ArduPilot | none |

Altitudes are ignored (a boat sails on the surface). Velocity, acceleration and heading targets
(a type mask that ignores the position) are refused and counted: the sailboat is steered by its
guidance to a point, never to a heading or a speed vector.
"""
from __future__ import annotations

import math

from autopilot.modes import Mode
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_CMD_DO_REPOSITION, MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, MAV_MISSION_ACCEPTED,
    MAV_MISSION_ERROR, MAV_MISSION_TYPE_MISSION, MAV_MISSION_UNSUPPORTED, MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED, POSITION_TARGET_TYPEMASK_X_IGNORE, POSITION_TARGET_TYPEMASK_Y_IGNORE)
from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.gcs_common import Context, Refused
from mavlink_bridge.mission import (GLOBAL_FRAMES, POSITIONAL_COMMANDS, MissionItem,
                                    MissionItemError)

#: MISSION_ITEM ``current`` value that makes the item a GUIDED target (common.xml, ArduPilot).
GUIDED_ITEM_CURRENT = 2
_POSITION_IGNORED = POSITION_TARGET_TYPEMASK_X_IGNORE | POSITION_TARGET_TYPEMASK_Y_IGNORE


def _valid_position(lat_deg: float, lon_deg: float) -> bool:
    """Finite, in range, and not 0, 0 (what a client sends for "no position")."""
    return (math.isfinite(lat_deg) and math.isfinite(lon_deg) and abs(lat_deg) <= 90.0
            and abs(lon_deg) <= 180.0 and not (lat_deg == 0.0 and lon_deg == 0.0))


class GuidedCommands:
    """GUIDED input handlers (mixed into the ground-station server)."""

    def _init_guided(self) -> None:
        self._message_handlers.update({
            "SET_POSITION_TARGET_GLOBAL_INT": self._on_position_target_global_int,
            "MISSION_ITEM_INT": self._on_mission_item,
            "MISSION_ITEM": self._on_mission_item,
        })
        self._command_handlers[MAV_CMD_DO_REPOSITION] = self._cmd_do_reposition

    def _cmd_do_reposition(self, params: tuple, ctx: Context) -> int:
        """p1 speed (ignored: the set speed stays WP_SPEED / DO_CHANGE_SPEED's), p2 flags,
        p5 latitude, p6 longitude (deg; COMMAND_INT: deg * 1e7), p7 altitude (ignored)."""
        flags = float(params[1])
        change_mode = math.isfinite(flags) and (int(flags) & MAV_DO_REPOSITION_FLAGS_CHANGE_MODE)
        scale = 1e-7 if ctx.command_int else 1.0
        lat, lon = float(params[4]) * scale, float(params[5]) * scale
        if not _valid_position(lat, lon):
            raise Refused(MAV_RESULT_DENIED, "command_out_of_range")
        return self._vehicle_result("guided_goto", lat, lon, bool(change_mode))

    def _on_mission_item(self, message, ctx: Context) -> None:
        if int(message.current) != GUIDED_ITEM_CURRENT:
            self._on_mission_message(message, ctx)       # an upload's item
            return
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        mission_type = int(getattr(message, "mission_type", MAV_MISSION_TYPE_MISSION))
        result = MAV_MISSION_ERROR
        try:
            item = MissionItem.from_message(message)
            if mission_type != MAV_MISSION_TYPE_MISSION or item.command not in POSITIONAL_COMMANDS \
                    or item.frame not in GLOBAL_FRAMES:
                result = MAV_MISSION_UNSUPPORTED
                self.rejected["guided_item_unsupported"] += 1
            elif not _valid_position(item.x / 1e7, item.y / 1e7):
                self.rejected["guided_item_out_of_range"] += 1
            elif self._vehicle_result("guided_goto", item.x / 1e7, item.y / 1e7,
                                      False) == MAV_RESULT_ACCEPTED:
                result = MAV_MISSION_ACCEPTED
        except MissionItemError:
            self.rejected["guided_item_out_of_range"] += 1
        self._send(ctx.link_state, mavlink.MAVLink_mission_ack_message(
            target_system=ctx.sender[0], target_component=ctx.sender[1], type=result,
            mission_type=mission_type))

    def _on_position_target_global_int(self, message, ctx: Context) -> None:
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        if self._vehicle_mode() != Mode.GUIDED:
            self.ignored["position_target_not_guided"] += 1
            return
        lat, lon = message.lat_int / 1e7, message.lon_int / 1e7
        if int(message.type_mask) & _POSITION_IGNORED:
            self.rejected["position_target_without_position"] += 1
        elif int(message.coordinate_frame) not in GLOBAL_FRAMES or not _valid_position(lat, lon):
            self.rejected["position_target_invalid"] += 1
        else:
            self._call_vehicle("guided_goto", lat, lon, False)
