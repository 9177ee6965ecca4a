"""What the ground-station server and the vehicle's command handlers share: the configuration,
the refusal of a command parameter, and the per-link and per-message context."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from . import links as mlinks
from .dialect.sailboat import MAV_RESULT_DENIED
from .signing import SignatureVerifier
from .vehicle_link import DEFAULT_CONFIG as _VEHICLE_LINK_DEFAULTS


@dataclass(frozen=True)
class GroundStationConfig:
    """Tunables of the ground-station side (units in the names)."""

    # Component id of the autopilot on the GCS links; 1 (MAV_COMP_ID_AUTOPILOT1).
    component_id: int = mlinks.AUTOPILOT_COMPONENT_ID
    # HEARTBEAT period, s; (0, 10]; 1 Hz is the MAVLink convention.
    heartbeat_period_s: float = 1.0
    # No GCS heartbeat for this long = ground station lost, s; (0, 120]; ArduPilot's
    # FS_GCS_TIMEOUT default is 5 s.
    gcs_timeout_s: float = 5.0
    # No manual input for this long in MANUAL = rudder centred, sheet eased, s; (0, 60].
    manual_timeout_s: float = 1.0
    # Rudder angle that maps to PWM 1100/1900 in SERVO_OUTPUT_RAW, rad; (0, pi/2]; the vehicle
    # link's default (35 deg) so both describe the same servo travel.
    rudder_limit_rad: float = _VEHICLE_LINK_DEFAULTS.rudder_limit_rad
    # Sheet angle that maps to PWM 1900 (fully eased), rad; (0, pi]; vehicle-link default 90 deg.
    sheet_max_rad: float = _VEHICLE_LINK_DEFAULTS.sheet_max_rad
    # Shortest stream interval a GCS can obtain, s; [0.001, 1]; faster requests are clamped
    # (the effective rate is also bounded by how often poll() runs).
    min_interval_s: float = 0.01
    # Highest REQUEST_DATA_STREAM rate honoured, Hz; [1, 1000]; ArduPilot caps at 50 Hz.
    max_stream_rate_hz: float = 50.0
    # Largest speed DO_CHANGE_SPEED may set, m/s; > 0.
    max_set_speed_mps: float = 20.0
    # Most messages read from one link per poll() (the rest wait for the next poll); >= 1.
    max_messages_per_poll: int = 1000
    # Most STATUSTEXT chunks for one text (longer texts are cut); 1-255.
    statustext_max_chunks: int = 10

    def __post_init__(self):
        def bounded(name, low, high):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and low <= value <= high):
                raise ValueError(f"GroundStationConfig.{name} = {value!r} is outside "
                                 f"[{low}, {high}]")
        bounded("component_id", 1, 255)
        bounded("heartbeat_period_s", 1e-3, 10.0)
        bounded("gcs_timeout_s", 1e-3, 120.0)
        bounded("manual_timeout_s", 1e-3, 60.0)
        bounded("rudder_limit_rad", 1e-6, math.pi / 2)
        bounded("sheet_max_rad", 1e-6, math.pi)
        bounded("min_interval_s", 1e-3, 1.0)
        bounded("max_stream_rate_hz", 1.0, 1000.0)
        bounded("max_set_speed_mps", 1e-3, 1000.0)
        bounded("max_messages_per_poll", 1, 1_000_000)
        bounded("statustext_max_chunks", 1, 255)


class Refused(Exception):
    """A command parameter that is refused: the ACK result and the counter reason."""

    def __init__(self, result: int, reason: str):
        super().__init__(reason)
        self.result = result
        self.reason = reason


def integer_param(value, low: int, high: int) -> int:
    """A command parameter that must be an integer in [low, high] (NaN/inf/fraction refused)."""
    number = float(value)
    if math.isnan(number):
        raise Refused(MAV_RESULT_DENIED, "command_nan")
    if not math.isfinite(number) or number != math.floor(number) or not low <= number <= high:
        raise Refused(MAV_RESULT_DENIED, "command_out_of_range")
    return int(number)


def is_unset(value) -> bool:
    """A parameter left at 0 or NaN (the two ways clients leave one unset)."""
    number = float(value)
    return number == 0.0 or math.isnan(number)












@dataclass
class LinkState:
    """One GCS link and its own stream schedule."""

    index: int
    link: mlinks.Link
    intervals: dict            # message id -> interval s, or None (disabled)
    next_due: dict             # message id -> monotonic time the next one is due
    verifier: Optional[SignatureVerifier] = None
    next_heartbeat: Optional[float] = None


@dataclass
class Context:
    """Where a message came from."""

    link_state: LinkState
    sender: tuple
    now: float
    command_int: bool = False   # a COMMAND_INT: params 5, 6 are x, y (deg * 1e7 for positions)


# Message types owned by the mission server (MISSION_SET_CURRENT is handled here: the vehicle
# owns the current item, see vehicle_state.Vehicle.set_mission_current).
MISSION_MESSAGE_TYPES = frozenset({
    "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT",
    "MISSION_REQUEST", "MISSION_REQUEST_LIST", "MISSION_ACK", "MISSION_CLEAR_ALL",
    "MISSION_WRITE_PARTIAL_LIST"})
PARAM_MESSAGE_TYPES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})
MAX_PEERS = 1024      # (system, component) routes remembered (oldest forgotten)
MAX_GCS_TRACKED = 64  # ground stations whose heartbeats are tracked (oldest forgotten)
