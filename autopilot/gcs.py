"""The autopilot's ground-station side: everything a ground station sees on the ``--gcs`` links.

:class:`GroundStationServer` is the protocol machinery of
:class:`mavlink_bridge.gcs_server.GroundStationProtocol` (routing, acknowledgements, stream
scheduling, signing, STATUSTEXT) with the vehicle's side mixed in: what each command does
(:mod:`autopilot.gcs_commands`, GUIDED's inputs :mod:`autopilot.gcs_guided`) and what the
telemetry says (:mod:`autopilot.gcs_telemetry`,
pure functions of the vehicle's state). It reads and commands the autopilot only through the
``vehicle`` object (:class:`autopilot.vehicle_state.Vehicle`). ``docs/ground-station.md`` is the
description: identity, commands and their results, telemetry, manual input, ground-station loss,
signing and hostile input.
"""
from __future__ import annotations

import logging
import time
from typing import Callable, Mapping, Optional, Sequence

from autopilot.gcs_commands import ARM_FORCE_MAGIC, VehicleCommands, decode_set_mode
from autopilot.gcs_guided import GuidedCommands
from autopilot.gcs_telemetry import (
    DATA_STREAM_GROUPS, DEFAULT_RATES_HZ, MSG_ATTITUDE, MSG_GLOBAL_POSITION_INT,
    MSG_HEARTBEAT, MSG_HOME_POSITION, MSG_MISSION_CURRENT, MSG_NAV_CONTROLLER_OUTPUT,
    MSG_SERVO_OUTPUT_RAW, MSG_SYS_STATUS, MSG_SYSTEM_TIME, MSG_VFR_HUD, MSG_WIND, MSG_WIND_COV,
    STREAM_NAMES, VehicleTelemetry)
from mavlink_bridge import links as mlinks
from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.gcs_encoding import (
    CONTROL_BITS, FAILSAFE_BITS, SENSOR_BITS, pwm_to_rudder_norm, pwm_to_sheet_norm,
    rudder_to_pwm, sheet_to_pwm)
from mavlink_bridge.gcs_common import GroundStationConfig
from mavlink_bridge.gcs_server import (MSG_AUTOPILOT_VERSION, MSG_MESSAGE_INTERVAL,
                                       GroundStationProtocol)
from mavlink_bridge.signing import (SigningKey, key_from_passphrase, load_signing_key,
                                    signing_timestamp)
from mavlink_bridge.statustext import STATUSTEXT_CHUNK_BYTES, split_statustext

MSG_SET_MODE = mavlink.MAVLINK_MSG_ID_SET_MODE

__all__ = [
    "ARM_FORCE_MAGIC", "CONTROL_BITS", "DATA_STREAM_GROUPS", "DEFAULT_RATES_HZ", "FAILSAFE_BITS",
    "GroundStationConfig", "GroundStationServer", "MSG_ATTITUDE", "MSG_AUTOPILOT_VERSION",
    "MSG_GLOBAL_POSITION_INT", "MSG_HEARTBEAT", "MSG_HOME_POSITION", "MSG_MESSAGE_INTERVAL",
    "MSG_MISSION_CURRENT", "MSG_NAV_CONTROLLER_OUTPUT", "MSG_SERVO_OUTPUT_RAW", "MSG_SET_MODE",
    "MSG_SYS_STATUS", "MSG_SYSTEM_TIME", "MSG_VFR_HUD", "MSG_WIND", "MSG_WIND_COV",
    "SENSOR_BITS", "STATUSTEXT_CHUNK_BYTES", "STREAM_NAMES", "SigningKey", "build_ground_station",
    "decode_set_mode", "key_from_passphrase", "load_signing_key", "pwm_to_rudder_norm",
    "pwm_to_sheet_norm", "rudder_to_pwm", "sheet_to_pwm", "signing_timestamp", "split_statustext",
]


class GroundStationServer(VehicleCommands, GuidedCommands, VehicleTelemetry,
                          GroundStationProtocol):
    """Serves ground stations on a set of links for the autopilot; the parameters, attributes
    and counters are :class:`mavlink_bridge.gcs_server.GroundStationProtocol`'s, with ``vehicle``
    an :class:`autopilot.vehicle_state.Vehicle`."""

    def __init__(self, vehicle, links: Sequence, mission_server, param_server=None,
                 signing=None, rates: Optional[Mapping] = None, *,
                 config: Optional[GroundStationConfig] = None,
                 unix_clock: Callable[[], float] = time.time,
                 logger: Optional[logging.Logger] = None):
        super().__init__(vehicle, links, mission_server, param_server, signing, rates,
                         config=config, unix_clock=unix_clock,
                         logger=logger or logging.getLogger(__name__))
        self._init_commands()
        self._init_guided()
        self._init_telemetry()


def build_ground_station(vehicle, urls: Sequence[str], *, mission_store=None,
                         parameter_store=None, signing=None, signing_key_path=None,
                         rates: Optional[Mapping] = None,
                         config: Optional[GroundStationConfig] = None,
                         logger: Optional[logging.Logger] = None) -> GroundStationServer:
    """Open the GCS links and wire a :class:`GroundStationServer` with its protocol servers.

    Parameters
    ----------
    vehicle : autopilot.vehicle_state.Vehicle
        Also provides the defaults below: ``vehicle.mission_store``, ``vehicle.parameter_store``
        (optional) and ``vehicle.args.signing_key`` (a key file path, optional), as
        ``autopilot.process.AutopilotProcess`` has them.
    urls : sequence of str
        GCS link URLs (``mavlink_bridge.links.parse_link_url`` forms).
    mission_store : mavlink_bridge.mission.MissionStore, optional
    parameter_store : autopilot.parameters.ParameterStore, optional
        Served over the parameter protocol; its changes are broadcast.
    signing : see :class:`GroundStationServer`; overrides ``signing_key_path``.
    signing_key_path : str, optional
        File with the key in hex (:func:`load_signing_key`), used on every link.
    rates, config, logger : see :class:`GroundStationServer`.

    Raises
    ------
    ValueError, OSError
        A bad URL or key file, a link that cannot be opened (the others are closed again).
    """
    from mavlink_bridge.mission_protocol import MissionServer
    from mavlink_bridge.param_protocol import ParamServer

    config = config or GroundStationConfig()
    if mission_store is None:
        mission_store = getattr(vehicle, "mission_store", None)
        if mission_store is None:
            raise ValueError("build_ground_station needs a mission store")
    if parameter_store is None:
        parameter_store = getattr(vehicle, "parameter_store", None)
    if signing is None:
        if signing_key_path is None:
            signing_key_path = getattr(getattr(vehicle, "args", None), "signing_key", None)
        if signing_key_path:
            signing = SigningKey(load_signing_key(signing_key_path))
    system_id = int(vehicle.system_id)
    links = []
    try:
        for url in urls:
            links.append(mlinks.Link(url, system_id, config.component_id, decode_records=False))
    except (ValueError, OSError):
        for link in links:
            link.close()
        raise
    server: list = []   # filled below; the protocol servers' callbacks bind late
    mission_server = MissionServer(
        mission_store, send=lambda message: server[0].route(message), system_id=system_id,
        component_id=config.component_id, dialect=mavlink, logger=logger,
        # The vehicle reloads its plan before the GCS hears MISSION_ACK, so a MISSION_START sent
        # on the ACK runs the new mission.
        on_mission_changed=lambda items, current: server[0]._call_vehicle("mission_changed"),
        mission_status=(vehicle.mission_state if hasattr(vehicle, "mission_state") else None),
        statustext=lambda severity, text: server[0].statustext(severity, text))
    param_server = None
    if parameter_store is not None:
        param_server = ParamServer(
            parameter_store, system_id=system_id, component_id=config.component_id,
            broadcast=lambda message, exclude: server[0].broadcast(message, exclude),
            dialect=mavlink, logger=logger)
        parameter_store.on_change(lambda name, old, new: param_server.notify_changed(name))
    try:
        gcs = GroundStationServer(vehicle, links, mission_server, param_server, signing, rates,
                                  config=config, logger=logger)
    except ValueError:
        for link in links:
            link.close()
        raise
    server.append(gcs)
    return gcs

