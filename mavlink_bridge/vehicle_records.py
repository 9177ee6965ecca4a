"""The vehicle-link records: frozen dataclasses in SI units that validate their fields, the wire
limits and plausibility bounds, the channel assignment and the contract's timing. Their MAVLink
encoding is :mod:`mavlink_bridge.vehicle_link` (docs/vehicle-link.md)."""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import Union

from navlib.angles import wrap_pi
from navlib.records import stored_at_once

from .dialect import sailboat as mavlink


# ---------------------------------------------------------------------------------------------
# Wire limits and plausibility bounds (a decoded value outside them is rejected, not clipped).
# ---------------------------------------------------------------------------------------------
MAX_TIME_S = 4294967.295
"""Largest time stamp, s: ``ATTITUDE.time_boot_ms`` is a uint32 of milliseconds (49.7 days)."""

MAX_FRAME = 2**32 - 1
"""Largest lockstep frame number (uint32 on the wire)."""

MAX_BOAT_SPEED_MPS = 100.0
"""Plausibility bound on boat velocity components and speed over ground, m/s. A 12 m yacht sails
below 10 m/s; the bound only rejects garbage."""

MAX_ANGULAR_RATE_RPS = 10.0
"""Plausibility bound on roll and yaw rates, rad/s (a yacht stays below 1 rad/s)."""

MAX_WIND_SPEED_MPS = 100.0
"""Plausibility bound on apparent wind speed, m/s (above any hurricane gust at masthead height)."""

MAX_POSITION_ACCURACY_M = 1.0e6
"""Plausibility bound on the GPS horizontal accuracy ``eph_m``, m."""

MAX_GPS_FIX_TYPE = 8
"""Largest ``GPS_FIX_TYPE`` value (8 = GPS_FIX_TYPE_PPP)."""

ANGLE_SNAP_RAD = 1.0e-6
"""Circular angles within this distance of +-pi are set to +pi, rad. It exceeds float32's
half-spacing at pi (1.2e-7 rad), so that float32 rounding across the +-pi seam cannot flip the sign
of a quantised angle and ``quantise`` stays idempotent."""

CONTROL_TOLERANCE = 1.0e-6
"""Normalised actuator controls up to this far outside their range are accepted and clamped;
further out they are rejected (float32 rounding on a real board's side)."""

TICK_TOLERANCE = 0.01
"""Fraction of a wire tick below a tick boundary that still counts as the boundary."""

# ---------------------------------------------------------------------------------------------
# Channel assignment (ArduPilot's sailboat SITL: servo output 1 steering, output 4 main sail).
# ---------------------------------------------------------------------------------------------
RUDDER_CHANNEL = 0
"""Index of the rudder in ``HIL_ACTUATOR_CONTROLS.controls`` and ``ACTUATOR_OUTPUT_STATUS.actuator``
(ArduPilot servo output 1, function 26 GroundSteering)."""

SHEET_CHANNEL = 3
"""Index of the main sheet (sail winch) in both arrays (ArduPilot servo output 4, function 89
MainSail)."""

SAIL_ANGLE_CHANNEL = 4
"""Index of the measured boom (sail) angle in ``ACTUATOR_OUTPUT_STATUS.actuator`` (the channel
ArduPilot's sailboat SITL uses for a directly driven wing sail angle)."""

FEEDBACK_ACTIVE_MASK = (1 << RUDDER_CHANNEL) | (1 << SHEET_CHANNEL) | (1 << SAIL_ANGLE_CHANNEL)
"""``ACTUATOR_OUTPUT_STATUS.active`` bits that must be set (0x19)."""

FRAME_SHIFT = 32
"""The lockstep frame number occupies bits 32-63 of ``HIL_ACTUATOR_CONTROLS.flags``; bits 0-31
are left to the common ``HIL_ACTUATOR_CONTROLS_FLAGS`` (none used by this contract)."""

GPS_INPUT_IGNORED = (
    mavlink.GPS_INPUT_IGNORE_FLAG_ALT
    | mavlink.GPS_INPUT_IGNORE_FLAG_HDOP
    | mavlink.GPS_INPUT_IGNORE_FLAG_VDOP
    | mavlink.GPS_INPUT_IGNORE_FLAG_VEL_VERT
    | mavlink.GPS_INPUT_IGNORE_FLAG_SPEED_ACCURACY
    | mavlink.GPS_INPUT_IGNORE_FLAG_VERTICAL_ACCURACY
)
"""``GPS_INPUT.ignore_flags`` sent (183): only position, horizontal velocity and horizontal
accuracy are carried."""

GPS_INPUT_REQUIRED = (
    mavlink.GPS_INPUT_IGNORE_FLAG_VEL_HORIZ | mavlink.GPS_INPUT_IGNORE_FLAG_HORIZONTAL_ACCURACY
)
"""``GPS_INPUT.ignore_flags`` bits that must be clear in a received message."""

# ---------------------------------------------------------------------------------------------
# Contract timing: nominal rates and the staleness limits the two sides are held to.
# ---------------------------------------------------------------------------------------------
NOMINAL_RATE_HZ = {
    "GPS_INPUT": 5.0,
    "ATTITUDE": 20.0,
    "SAILBOAT_APPARENT_WIND": 10.0,
    "ACTUATOR_OUTPUT_STATUS": 10.0,
    "HEARTBEAT": 1.0,
}
"""Nominal sender rates, Hz (the SITL's sensor configuration may change them)."""

GPS_STALE_S = 1.0
"""The autopilot treats GPS as stale when its newest fix is older than this, s."""

ATTITUDE_STALE_S = 0.5
"""The autopilot treats attitude as stale when its newest sample is older than this, s."""

WIND_STALE_S = 2.0
"""The autopilot treats apparent wind as stale when its newest sample is older than this, s."""

FEEDBACK_STALE_S = 1.0
"""Actuator feedback older than this is reported as stale by the autopilot, s (informational: the
controllers do not need it, so it triggers no failsafe)."""

GPS_MIN_FIX_TYPE = 2
"""Smallest ``fix_type`` the autopilot navigates on (2-D fix: a boat needs no altitude); fixes
below it count as no fix and do not reset the GPS staleness timer."""

COMMAND_STALE_S = 1.0
"""The boat (SITL or board) centres the rudder and eases the sheet when no actuator command has
arrived for this long, s (wall clock)."""

LOCKSTEP_FRAME_TIMEOUT_S = 1.0
"""In lockstep the SITL waits this long (wall clock) for the command answering a frame, s; then it
holds the last command, counts a missed frame, and advances."""

HEARTBEAT_LOSS_S = 3.0
"""A peer whose last heartbeat is older than this (three missed 1 Hz heartbeats) is lost, s."""


class InvalidRecordError(ValueError):
    """A record field is non-finite, out of range, or of the wrong type."""


# ---------------------------------------------------------------------------------------------
# Field helpers
# ---------------------------------------------------------------------------------------------
def _set(record: object, name: str, value: object) -> None:
    object.__setattr__(record, name, value)


def _finite(record: object, name: str, low: float = -math.inf, high: float = math.inf) -> float:
    """Coerce field ``name`` to float, check it is finite and in [low, high], and store it."""
    raw = getattr(record, name)
    try:
        value = float(raw)
    except (TypeError, ValueError):
        raise InvalidRecordError(f"{type(record).__name__}.{name} is not a number: {raw!r}") from None
    if not math.isfinite(value):
        raise InvalidRecordError(f"{type(record).__name__}.{name} is not finite: {value!r}")
    if not low <= value <= high:
        raise InvalidRecordError(
            f"{type(record).__name__}.{name} = {value!r} is outside [{low!r}, {high!r}]"
        )
    _set(record, name, value)
    return value


def _integer(record: object, name: str, low: int, high: int) -> int:
    """Coerce field ``name`` to int (exact integers only), check it is in [low, high], store it."""
    raw = getattr(record, name)
    if isinstance(raw, bool):
        raise InvalidRecordError(f"{type(record).__name__}.{name} must be an integer, not bool")
    try:
        value = operator.index(raw)
    except TypeError:
        raise InvalidRecordError(f"{type(record).__name__}.{name} is not an integer: {raw!r}") from None
    if not low <= value <= high:
        raise InvalidRecordError(f"{type(record).__name__}.{name} = {value} is outside [{low}, {high}]")
    _set(record, name, value)
    return value


_ANY = (-math.inf, math.inf)
"""The bounds of a field that must only be finite."""


def _float_field(name: str, bounds: tuple[float, float] = _ANY) -> tuple:
    """A float field's check for :func:`_validator`: finite, in [low, high]."""
    return name, bounds[0], bounds[1], False


def _integer_field(name: str, low: int, high: int) -> tuple:
    """An integer field's check for :func:`_validator`: an exact integer in [low, high]."""
    return name, low, high, True


def _validator(checks: tuple):
    """A record's ``__post_init__``: check its fields in the order of ``checks``, coercing and
    storing them.

    A value that is already what the field holds (a finite ``float`` within its bounds, an
    ``int`` within its range) is left as it is, in a few operations: :func:`_finite` and
    :func:`_integer` would store the very same object. Anything else goes through them, which
    coerce it or raise :class:`InvalidRecordError` with the field's name. The checks are
    written out as one function per record type (no loop over the checks, no ``getattr``): a
    record is validated at each end of the link for every message.
    """
    namespace = {"isfinite": math.isfinite, "_finite": _finite, "_integer": _integer}
    lines = ["def __post_init__(record):"]
    for k, (name, low, high, integer) in enumerate(checks):
        namespace[f"low_{k}"], namespace[f"high_{k}"] = low, high
        bounds = f"low_{k} <= value <= high_{k}"
        lines.append(f"    value = record.{name}")
        if integer:
            lines.append(f"    if not (type(value) is int and {bounds}):")
            lines.append(f"        _integer(record, {name!r}, low_{k}, high_{k})")
        else:
            lines.append(f"    if not (type(value) is float and {bounds} and isfinite(value)):")
            lines.append(f"        _finite(record, {name!r}, low_{k}, high_{k})")
    exec("\n".join(lines) + "\n", namespace)
    return namespace["__post_init__"]


_TIME_CHECK = _float_field("time_s", (0.0, MAX_TIME_S))
_BOAT_VELOCITY = (-MAX_BOAT_SPEED_MPS, MAX_BOAT_SPEED_MPS)
_ANGULAR_RATE = (-MAX_ANGULAR_RATE_RPS, MAX_ANGULAR_RATE_RPS)


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi], rad, snapping values within ``ANGLE_SNAP_RAD`` of +-pi to +pi."""
    return wrap_pi(angle_rad, ANGLE_SNAP_RAD)






# ---------------------------------------------------------------------------------------------
# Records
# ---------------------------------------------------------------------------------------------
@stored_at_once
@dataclass(frozen=True, slots=True)
class GpsRecord:
    """A GNSS fix: boat -> autopilot as ``GPS_INPUT`` (id 232), nominal 5 Hz.

    Attributes
    ----------
    time_s : float
        Measurement time, s, in [0, MAX_TIME_S]; wire: ``time_usec`` (us, truncated).
    lat_deg, lon_deg : float
        WGS-84 latitude in [-90, 90] and longitude in [-180, 180], deg; wire: ``lat``, ``lon``
        (int32 degE7, rounded to nearest: resolution 1e-7 deg, about 1.1 cm).
    sog_mps : float
        Speed over ground, m/s, in [0, MAX_BOAT_SPEED_MPS]. Not carried: the receiver derives it
        as ``hypot(vn, ve)``, as a GNSS receiver does.
    cog_rad : float
        Course over ground, clockwise from true north, rad (any finite value; wrapped). Not
        carried: derived as ``atan2(ve, vn)`` (0 when the boat is still).
    vel_north_mps, vel_east_mps : float
        Velocity over ground in NED, m/s, each within +-MAX_BOAT_SPEED_MPS; wire: ``vn``, ``ve``
        (float32).
    fix_type : int
        ``GPS_FIX_TYPE`` (0 no GPS, 1 no fix, 2 2-D, 3 3-D, 4 DGPS, 5 RTK float, 6 RTK fixed,
        7 static, 8 PPP); wire: ``fix_type``.
    satellites : int
        Satellites visible, 0-255; wire: ``satellites_visible``.
    eph_m : float
        Horizontal position accuracy (1-sigma), m, in [0, MAX_POSITION_ACCURACY_M]; wire:
        ``horiz_accuracy`` (float32).
    """

    time_s: float
    lat_deg: float
    lon_deg: float
    sog_mps: float
    cog_rad: float
    vel_north_mps: float
    vel_east_mps: float
    fix_type: int
    satellites: int
    eph_m: float

    _CHECKS = (
        _TIME_CHECK,
        _float_field("lat_deg", (-90.0, 90.0)),
        _float_field("lon_deg", (-180.0, 180.0)),
        _float_field("sog_mps", (0.0, MAX_BOAT_SPEED_MPS)),
        _float_field("cog_rad"),
        _float_field("vel_north_mps", _BOAT_VELOCITY),
        _float_field("vel_east_mps", _BOAT_VELOCITY),
        _integer_field("fix_type", 0, MAX_GPS_FIX_TYPE),
        _integer_field("satellites", 0, 255),
        _float_field("eph_m", (0.0, MAX_POSITION_ACCURACY_M)),
    )

    __post_init__ = _validator(_CHECKS)


@stored_at_once
@dataclass(frozen=True, slots=True)
class AttitudeRecord:
    """Compass heading, heel and rates (AHRS): boat -> autopilot as ``ATTITUDE`` (id 30), 20 Hz.

    Attributes
    ----------
    time_s : float
        Measurement time, s; wire: ``time_boot_ms`` (uint32 ms, truncated: resolution 1 ms, see
        ``docs/vehicle-link.md`` for what that does to lockstep times).
    roll_rad : float
        Heel, rad, + = heeled to starboard, in [-pi, pi]; wire: ``roll`` (float32).
    heading_rad : float
        Heading, clockwise from true north, rad (any finite value; wrapped to (-pi, pi]); wire:
        ``yaw`` (float32).
    roll_rate_rps : float
        Roll rate p, rad/s, within +-MAX_ANGULAR_RATE_RPS; wire: ``rollspeed`` (float32).
    yaw_rate_rps : float
        Yaw rate r (body z), rad/s, within +-MAX_ANGULAR_RATE_RPS; wire: ``yawspeed`` (float32).

    ``pitch`` and ``pitchspeed`` are sent as 0 and ignored on receipt.
    """

    time_s: float
    roll_rad: float
    heading_rad: float
    roll_rate_rps: float
    yaw_rate_rps: float

    _CHECKS = (
        _TIME_CHECK,
        _float_field("roll_rad", (-math.pi, math.pi)),
        _float_field("heading_rad"),
        _float_field("roll_rate_rps", _ANGULAR_RATE),
        _float_field("yaw_rate_rps", _ANGULAR_RATE),
    )

    __post_init__ = _validator(_CHECKS)


@stored_at_once
@dataclass(frozen=True, slots=True)
class ApparentWindRecord:
    """Masthead anemometer: boat -> autopilot as ``SAILBOAT_APPARENT_WIND`` (id 58700), 10 Hz.

    Attributes
    ----------
    time_s : float
        Measurement time, s; wire: ``time_usec`` (us, truncated).
    speed_mps : float
        Apparent wind speed, m/s, in [0, MAX_WIND_SPEED_MPS]; wire: ``speed`` (float32).
    angle_rad : float
        Direction the apparent wind comes FROM, relative to the bow, clockwise positive (wind from
        the starboard bow > 0), rad (any finite value; wrapped to (-pi, pi]); wire: ``angle``
        (float32). This is ``-alpha_aw`` of the Xiao & Jouffroy model.
    """

    time_s: float
    speed_mps: float
    angle_rad: float

    _CHECKS = (
        _TIME_CHECK,
        _float_field("speed_mps", (0.0, MAX_WIND_SPEED_MPS)),
        _float_field("angle_rad"),
    )

    __post_init__ = _validator(_CHECKS)


@stored_at_once
@dataclass(frozen=True, slots=True)
class ActuatorCommandRecord:
    """Rudder and sheet command: autopilot -> boat as ``HIL_ACTUATOR_CONTROLS`` (id 93).

    Attributes
    ----------
    time_s : float
        Time the command applies from, s: in lockstep the end time of the frame it answers (the
        ``FrameEndRecord.time_s``); wire: ``time_usec`` (us, truncated).
    frame : int
        Lockstep frame answered, 0 to MAX_FRAME; in real time the autopilot's control-step counter.
        Wire: bits 32-63 of ``flags``.
    rudder_rad : float
        Rudder angle command, rad, + turns the boat to starboard (any finite value). Wire:
        ``controls[0] = rudder / rudder_limit``, saturated to [-1, 1] (float32).
    sheet_rad : float
        Sheet command = maximum boom angle, rad (any finite value). Wire:
        ``controls[3] = sheet / sheet_max``, saturated to [0, 1] (float32).
    """

    time_s: float
    frame: int
    rudder_rad: float
    sheet_rad: float

    _CHECKS = (
        _TIME_CHECK,
        _integer_field("frame", 0, MAX_FRAME),
        _float_field("rudder_rad"),
        _float_field("sheet_rad"),
    )

    __post_init__ = _validator(_CHECKS)


@stored_at_once
@dataclass(frozen=True, slots=True)
class ActuatorFeedbackRecord:
    """Actual actuator angles after the servo lag: boat -> autopilot as ``ACTUATOR_OUTPUT_STATUS``
    (id 375), nominal 10 Hz.

    Attributes
    ----------
    time_s : float
        Measurement time, s; wire: ``time_usec`` (us, truncated).
    rudder_rad : float
        Actual rudder angle, rad, + turns to starboard, within +-pi/2; wire: ``actuator[0]``
        (float32, rad).
    sheet_rad : float
        Actual sheet (maximum boom angle the sheet allows), rad, within +-pi (a sensor near 0 may
        read slightly negative); wire: ``actuator[3]`` (float32, rad).
    sail_angle_rad : float
        Measured boom angle delta_s, rad, within +-pi, + = boom on the starboard side (Xiao &
        Jouffroy eq. 30: delta_s has the sign of alpha_aw, the boom goes to leeward); wire:
        ``actuator[4]`` (float32, rad).
    """

    time_s: float
    rudder_rad: float
    sheet_rad: float
    sail_angle_rad: float

    _CHECKS = (
        _TIME_CHECK,
        _float_field("rudder_rad", (-math.pi / 2.0, math.pi / 2.0)),
        _float_field("sheet_rad", (-math.pi, math.pi)),
        _float_field("sail_angle_rad", (-math.pi, math.pi)),
    )

    __post_init__ = _validator(_CHECKS)


@stored_at_once
@dataclass(frozen=True, slots=True)
class FrameEndRecord:
    """Lockstep frame marker: SITL -> autopilot as ``SAILBOAT_FRAME_END`` (id 58701), once per frame.

    Attributes
    ----------
    frame : int
        Frame number, 0 to MAX_FRAME; wire: ``frame`` (uint32).
    time_s : float
        Simulation time at the end of the frame, s; wire: ``time_usec`` (us, truncated).
    """

    frame: int
    time_s: float

    _CHECKS = (_integer_field("frame", 0, MAX_FRAME), _TIME_CHECK)

    __post_init__ = _validator(_CHECKS)


VehicleRecord = Union[
    GpsRecord, AttitudeRecord, ApparentWindRecord, ActuatorCommandRecord, ActuatorFeedbackRecord,
    FrameEndRecord,
]
"""Any record of the vehicle-link contract."""


# ---------------------------------------------------------------------------------------------
# Link configuration
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class VehicleLinkConfig:
    """Scaling of the actuator command; both ends of a link must use the same values.

    Attributes
    ----------
    rudder_limit_rad : float
        Rudder angle that ``controls[0] = +-1`` stands for, rad, in (0, pi/2]; default 35 deg.
    sheet_max_rad : float
        Sheet angle that ``controls[3] = 1`` stands for, rad, in (0, pi]; default 90 deg.
    gps_id : int
        ``GPS_INPUT.gps_id`` sent, 0-255; default 0 (received fixes of any id are accepted).
    """

    rudder_limit_rad: float = math.radians(35.0)
    sheet_max_rad: float = math.radians(90.0)
    gps_id: int = 0

    def __post_init__(self) -> None:
        _finite(self, "rudder_limit_rad", 1.0e-6, math.pi / 2.0)
        _finite(self, "sheet_max_rad", 1.0e-6, math.pi)
        _integer(self, "gps_id", 0, 255)


DEFAULT_CONFIG = VehicleLinkConfig()
