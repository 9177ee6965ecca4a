"""The vehicle-link contract: typed records, their MAVLink encoding, validation and quantisation.

This module is the one place where the vehicle link's measurements and commands are turned into
MAVLink messages and back (``docs/vehicle-link.md`` is the human-readable specification; keep the
two in step). Every record is a frozen dataclass in SI units whose constructor validates its
fields, so an invalid record cannot exist; :func:`decode` returns ``None`` for a message whose
content would make an invalid record, and never raises.

| record | MAVLink message (id) | direction | nominal rate |
| --- | --- | --- | --- |
| :class:`GpsRecord` | ``GPS_INPUT`` (232) | boat -> autopilot | 5 Hz |
| :class:`AttitudeRecord` | ``ATTITUDE`` (30) | boat -> autopilot | 20 Hz |
| :class:`ApparentWindRecord` | ``SAILBOAT_APPARENT_WIND`` (58700, dialect) | boat -> autopilot | 10 Hz |
| :class:`ActuatorFeedbackRecord` | ``ACTUATOR_OUTPUT_STATUS`` (375) | boat -> autopilot | 10 Hz |
| :class:`FrameEndRecord` | ``SAILBOAT_FRAME_END`` (58701, dialect) | SITL -> autopilot | once per control period |
| :class:`ActuatorCommandRecord` | ``HIL_ACTUATOR_CONTROLS`` (93) | autopilot -> boat | control rate |

Time stamps. Every record's ``time_s`` is the measurement (or command) time in the sender's time
base: seconds since the sender started, which in the SITL is the simulation time. On the wire it is
truncated to the message's tick (1 us, or 1 ms for ``ATTITUDE.time_boot_ms``), never rounded up,
so a quantised time is never later than the true one (a measurement never appears to come from
the future of the frame that carries it). Times within 1 % of a tick below a tick boundary are
taken as that boundary, to absorb the binary representation error of decimal times such as 0.1 s.

Quantisation. :func:`quantise` passes a record through exactly the bytes the link would carry
(encode, pack, parse, decode), so an in-process run and a run over MAVLink see identical values.
It is idempotent: ``quantise(quantise(r)) == quantise(r)``.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import Callable, Union

from navlib.angles import wrap_pi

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

_TICK_TOLERANCE = 0.01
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


def _time(record: object, name: str = "time_s") -> float:
    return _finite(record, name, 0.0, MAX_TIME_S)


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi], rad, snapping values within ``ANGLE_SNAP_RAD`` of +-pi to +pi."""
    return wrap_pi(angle_rad, ANGLE_SNAP_RAD)


def _ticks(time_s: float, ticks_per_second: float) -> int:
    """Truncate a time to whole wire ticks (see the module docstring for the 1 % tolerance)."""
    return math.floor(time_s * ticks_per_second + _TICK_TOLERANCE)


def _clamp(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


# ---------------------------------------------------------------------------------------------
# Records
# ---------------------------------------------------------------------------------------------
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

    def __post_init__(self) -> None:
        _time(self)
        _finite(self, "lat_deg", -90.0, 90.0)
        _finite(self, "lon_deg", -180.0, 180.0)
        _finite(self, "sog_mps", 0.0, MAX_BOAT_SPEED_MPS)
        _finite(self, "cog_rad")
        _finite(self, "vel_north_mps", -MAX_BOAT_SPEED_MPS, MAX_BOAT_SPEED_MPS)
        _finite(self, "vel_east_mps", -MAX_BOAT_SPEED_MPS, MAX_BOAT_SPEED_MPS)
        _integer(self, "fix_type", 0, MAX_GPS_FIX_TYPE)
        _integer(self, "satellites", 0, 255)
        _finite(self, "eph_m", 0.0, MAX_POSITION_ACCURACY_M)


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

    def __post_init__(self) -> None:
        _time(self)
        _finite(self, "roll_rad", -math.pi, math.pi)
        _finite(self, "heading_rad")
        _finite(self, "roll_rate_rps", -MAX_ANGULAR_RATE_RPS, MAX_ANGULAR_RATE_RPS)
        _finite(self, "yaw_rate_rps", -MAX_ANGULAR_RATE_RPS, MAX_ANGULAR_RATE_RPS)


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

    def __post_init__(self) -> None:
        _time(self)
        _finite(self, "speed_mps", 0.0, MAX_WIND_SPEED_MPS)
        _finite(self, "angle_rad")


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

    def __post_init__(self) -> None:
        _time(self)
        _integer(self, "frame", 0, MAX_FRAME)
        _finite(self, "rudder_rad")
        _finite(self, "sheet_rad")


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

    def __post_init__(self) -> None:
        _time(self)
        _finite(self, "rudder_rad", -math.pi / 2.0, math.pi / 2.0)
        _finite(self, "sheet_rad", -math.pi, math.pi)
        _finite(self, "sail_angle_rad", -math.pi, math.pi)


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

    def __post_init__(self) -> None:
        _integer(self, "frame", 0, MAX_FRAME)
        _time(self)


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


# ---------------------------------------------------------------------------------------------
# Encoding (record -> MAVLink message object)
# ---------------------------------------------------------------------------------------------
def _encode_gps(record: GpsRecord, config: VehicleLinkConfig) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_gps_input_message(
        time_usec=_ticks(record.time_s, 1.0e6),
        gps_id=config.gps_id,
        ignore_flags=GPS_INPUT_IGNORED,
        time_week_ms=0,
        time_week=0,
        fix_type=record.fix_type,
        lat=int(round(record.lat_deg * 1.0e7)),
        lon=int(round(record.lon_deg * 1.0e7)),
        alt=0.0,
        hdop=65535.0,  # UINT16_MAX: unknown (and flagged ignored)
        vdop=65535.0,
        vn=record.vel_north_mps,
        ve=record.vel_east_mps,
        vd=0.0,
        speed_accuracy=0.0,
        horiz_accuracy=record.eph_m,
        vert_accuracy=0.0,
        satellites_visible=record.satellites,
        yaw=0,
    )


def _encode_attitude(record: AttitudeRecord, config: VehicleLinkConfig) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_attitude_message(
        time_boot_ms=_ticks(record.time_s, 1.0e3),
        roll=record.roll_rad,
        pitch=0.0,
        yaw=wrap_angle(record.heading_rad),
        rollspeed=record.roll_rate_rps,
        pitchspeed=0.0,
        yawspeed=record.yaw_rate_rps,
    )


def _encode_wind(record: ApparentWindRecord, config: VehicleLinkConfig) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_sailboat_apparent_wind_message(
        time_usec=_ticks(record.time_s, 1.0e6),
        speed=record.speed_mps,
        angle=wrap_angle(record.angle_rad),
    )


def _encode_command(record: ActuatorCommandRecord, config: VehicleLinkConfig) -> mavlink.MAVLink_message:
    controls = [0.0] * 16
    controls[RUDDER_CHANNEL] = _clamp(record.rudder_rad / config.rudder_limit_rad, -1.0, 1.0)
    controls[SHEET_CHANNEL] = _clamp(record.sheet_rad / config.sheet_max_rad, 0.0, 1.0)
    return mavlink.MAVLink_hil_actuator_controls_message(
        time_usec=_ticks(record.time_s, 1.0e6),
        controls=controls,
        mode=0,
        flags=record.frame << FRAME_SHIFT,
    )


def _encode_feedback(record: ActuatorFeedbackRecord, config: VehicleLinkConfig) -> mavlink.MAVLink_message:
    actuator = [0.0] * 32
    actuator[RUDDER_CHANNEL] = record.rudder_rad
    actuator[SHEET_CHANNEL] = record.sheet_rad
    actuator[SAIL_ANGLE_CHANNEL] = record.sail_angle_rad
    return mavlink.MAVLink_actuator_output_status_message(
        time_usec=_ticks(record.time_s, 1.0e6),
        active=FEEDBACK_ACTIVE_MASK,
        actuator=actuator,
    )


def _encode_frame_end(record: FrameEndRecord, config: VehicleLinkConfig) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_sailboat_frame_end_message(
        time_usec=_ticks(record.time_s, 1.0e6),
        frame=record.frame,
    )


_ENCODERS: dict[type, Callable[[object, VehicleLinkConfig], mavlink.MAVLink_message]] = {
    GpsRecord: _encode_gps,
    AttitudeRecord: _encode_attitude,
    ApparentWindRecord: _encode_wind,
    ActuatorCommandRecord: _encode_command,
    ActuatorFeedbackRecord: _encode_feedback,
    FrameEndRecord: _encode_frame_end,
}


def encode(record: VehicleRecord, config: VehicleLinkConfig = DEFAULT_CONFIG) -> mavlink.MAVLink_message:
    """Encode a record as its MAVLink message object (not yet packed into bytes).

    Parameters
    ----------
    record : VehicleRecord
        Any contract record (already validated by its constructor).
    config : VehicleLinkConfig
        Actuator scaling.

    Returns
    -------
    MAVLink_message
        A message of the generated sailboat dialect, ready for ``Link.send`` or ``pack``.

    Raises
    ------
    TypeError
        If ``record`` is not a contract record.
    """
    try:
        encoder = _ENCODERS[type(record)]
    except KeyError:
        raise TypeError(f"not a vehicle-link record: {type(record).__name__}") from None
    return encoder(record, config)


# ---------------------------------------------------------------------------------------------
# Decoding (MAVLink message object -> record), with validation
# ---------------------------------------------------------------------------------------------
def _decode_gps(message, config: VehicleLinkConfig) -> GpsRecord:
    missing = message.ignore_flags & GPS_INPUT_REQUIRED
    if missing:
        raise InvalidRecordError(f"GPS_INPUT ignores required fields (ignore_flags 0x{missing:x})")
    vel_north = float(message.vn)
    vel_east = float(message.ve)
    if not (math.isfinite(vel_north) and math.isfinite(vel_east)):
        raise InvalidRecordError(f"GPS_INPUT velocity is not finite: vn={vel_north!r}, ve={vel_east!r}")
    speed = math.hypot(vel_north, vel_east)
    course = wrap_angle(math.atan2(vel_east, vel_north))
    return GpsRecord(
        time_s=message.time_usec / 1.0e6,
        lat_deg=message.lat / 1.0e7,
        lon_deg=message.lon / 1.0e7,
        sog_mps=speed,
        cog_rad=course,
        vel_north_mps=vel_north,
        vel_east_mps=vel_east,
        fix_type=message.fix_type,
        satellites=message.satellites_visible,
        eph_m=message.horiz_accuracy,
    )


def _decode_attitude(message, config: VehicleLinkConfig) -> AttitudeRecord:
    yaw = float(message.yaw)
    return AttitudeRecord(
        time_s=message.time_boot_ms / 1.0e3,
        roll_rad=message.roll,
        heading_rad=wrap_angle(yaw) if math.isfinite(yaw) else yaw,
        roll_rate_rps=message.rollspeed,
        yaw_rate_rps=message.yawspeed,
    )


def _decode_wind(message, config: VehicleLinkConfig) -> ApparentWindRecord:
    angle = float(message.angle)
    return ApparentWindRecord(
        time_s=message.time_usec / 1.0e6,
        speed_mps=message.speed,
        angle_rad=wrap_angle(angle) if math.isfinite(angle) else angle,
    )


def _normalised(value: float, low: float, high: float, name: str) -> float:
    value = float(value)
    if not math.isfinite(value) or not low - CONTROL_TOLERANCE <= value <= high + CONTROL_TOLERANCE:
        raise InvalidRecordError(f"HIL_ACTUATOR_CONTROLS {name} = {value!r} is outside [{low}, {high}]")
    return _clamp(value, low, high)


def _decode_command(message, config: VehicleLinkConfig) -> ActuatorCommandRecord:
    controls = message.controls
    rudder = _normalised(controls[RUDDER_CHANNEL], -1.0, 1.0, f"controls[{RUDDER_CHANNEL}] (rudder)")
    sheet = _normalised(controls[SHEET_CHANNEL], 0.0, 1.0, f"controls[{SHEET_CHANNEL}] (sheet)")
    return ActuatorCommandRecord(
        time_s=message.time_usec / 1.0e6,
        frame=message.flags >> FRAME_SHIFT,
        rudder_rad=rudder * config.rudder_limit_rad,
        sheet_rad=sheet * config.sheet_max_rad,
    )


def _decode_feedback(message, config: VehicleLinkConfig) -> ActuatorFeedbackRecord:
    if message.active & FEEDBACK_ACTIVE_MASK != FEEDBACK_ACTIVE_MASK:
        raise InvalidRecordError(
            f"ACTUATOR_OUTPUT_STATUS active 0x{message.active:x} lacks channels 0x{FEEDBACK_ACTIVE_MASK:x}"
        )
    actuator = message.actuator
    return ActuatorFeedbackRecord(
        time_s=message.time_usec / 1.0e6,
        rudder_rad=actuator[RUDDER_CHANNEL],
        sheet_rad=actuator[SHEET_CHANNEL],
        sail_angle_rad=actuator[SAIL_ANGLE_CHANNEL],
    )


def _decode_frame_end(message, config: VehicleLinkConfig) -> FrameEndRecord:
    return FrameEndRecord(frame=message.frame, time_s=message.time_usec / 1.0e6)


_DECODERS: dict[int, Callable[[object, VehicleLinkConfig], VehicleRecord]] = {
    mavlink.MAVLINK_MSG_ID_GPS_INPUT: _decode_gps,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: _decode_attitude,
    mavlink.MAVLINK_MSG_ID_SAILBOAT_APPARENT_WIND: _decode_wind,
    mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS: _decode_command,
    mavlink.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: _decode_feedback,
    mavlink.MAVLINK_MSG_ID_SAILBOAT_FRAME_END: _decode_frame_end,
}

CONTRACT_MESSAGE_IDS = frozenset(_DECODERS)
"""MAVLink message ids that decode to records: 30, 93, 232, 375, 58700, 58701."""


def is_contract_message(message) -> bool:
    """Return True if ``message`` (a pymavlink message) is one that decodes to a record."""
    try:
        return message.get_msgId() in _DECODERS
    except AttributeError:
        return False


def decode_or_raise(message, config: VehicleLinkConfig = DEFAULT_CONFIG) -> VehicleRecord:
    """Decode a pymavlink message into its record, raising on anything invalid.

    Raises
    ------
    InvalidRecordError
        If the message is not a contract message or its content is invalid (the reason is in the
        exception text).
    """
    try:
        decoder = _DECODERS[message.get_msgId()]
    except (AttributeError, KeyError):
        raise InvalidRecordError(f"not a vehicle-link message: {message!r}") from None
    try:
        return decoder(message, config)
    except InvalidRecordError:
        raise
    except (AttributeError, TypeError, ValueError, IndexError, OverflowError) as error:
        raise InvalidRecordError(f"malformed {message.get_type()}: {error}") from None


def decode(message, config: VehicleLinkConfig = DEFAULT_CONFIG) -> VehicleRecord | None:
    """Decode a pymavlink message into its record; ``None`` if it is invalid or not a contract
    message. Never raises.

    Parameters
    ----------
    message : MAVLink_message
        A decoded pymavlink message of any dialect module.
    config : VehicleLinkConfig
        Actuator scaling (must match the sender's).
    """
    try:
        return decode_or_raise(message, config)
    except InvalidRecordError:
        return None


# ---------------------------------------------------------------------------------------------
# Quantisation: the exact wire round trip, without sockets
# ---------------------------------------------------------------------------------------------
_QUANTISE_PACKER = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
_QUANTISE_PARSER = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def quantise(record: VehicleRecord, config: VehicleLinkConfig = DEFAULT_CONFIG) -> VehicleRecord:
    """Return the record exactly as the receiving end of a link would decode it.

    Encodes, packs into MAVLink 2 bytes, parses those bytes and decodes them: the same code path
    as :class:`mavlink_bridge.links.Link`, so in-process runs see the link's quantisation.

    Parameters
    ----------
    record : VehicleRecord
        Any contract record.
    config : VehicleLinkConfig
        Actuator scaling.

    Returns
    -------
    VehicleRecord
        A record of the same type; ``quantise(quantise(r)) == quantise(r)``.

    Raises
    ------
    TypeError
        If ``record`` is not a contract record.
    InvalidRecordError
        If the receiving side would reject the record (cannot happen for a record that passed its
        constructor; raised rather than returning a different value).
    """
    packed = encode(record, config).pack(_QUANTISE_PACKER)
    message = _QUANTISE_PARSER.decode(bytearray(packed))
    return decode_or_raise(message, config)


class VehicleLinkCodec:
    """Encoder/decoder bound to one :class:`VehicleLinkConfig`, counting rejected messages.

    Attributes
    ----------
    config : VehicleLinkConfig
    rejected : dict[str, int]
        Number of contract messages rejected on decode, per MAVLink message name.
    last_rejection : str
        Reason for the most recent rejection ("" before the first).
    """

    def __init__(self, config: VehicleLinkConfig | None = None) -> None:
        self.config = config if config is not None else DEFAULT_CONFIG
        self.rejected: dict[str, int] = {}
        self.last_rejection = ""

    def encode(self, record: VehicleRecord) -> mavlink.MAVLink_message:
        """Encode a record (see :func:`encode`)."""
        return encode(record, self.config)

    def decode(self, message) -> VehicleRecord | None:
        """Decode a contract message; on rejection count it and return ``None``. Never raises."""
        try:
            return decode_or_raise(message, self.config)
        except InvalidRecordError as reason:
            try:
                name = message.get_type()
            except AttributeError:
                name = type(message).__name__
            self.rejected[name] = self.rejected.get(name, 0) + 1
            self.last_rejection = str(reason)
            return None

    def quantise(self, record: VehicleRecord) -> VehicleRecord:
        """Quantise a record (see :func:`quantise`)."""
        return quantise(record, self.config)

    @property
    def rejected_total(self) -> int:
        """Total number of rejected contract messages."""
        return sum(self.rejected.values())


__all__ = [
    "ANGLE_SNAP_RAD",
    "ATTITUDE_STALE_S",
    "COMMAND_STALE_S",
    "CONTRACT_MESSAGE_IDS",
    "DEFAULT_CONFIG",
    "FEEDBACK_ACTIVE_MASK",
    "FRAME_SHIFT",
    "GPS_INPUT_IGNORED",
    "FEEDBACK_STALE_S",
    "GPS_MIN_FIX_TYPE",
    "GPS_STALE_S",
    "HEARTBEAT_LOSS_S",
    "LOCKSTEP_FRAME_TIMEOUT_S",
    "MAX_FRAME",
    "MAX_TIME_S",
    "NOMINAL_RATE_HZ",
    "RUDDER_CHANNEL",
    "SAIL_ANGLE_CHANNEL",
    "SHEET_CHANNEL",
    "WIND_STALE_S",
    "ActuatorCommandRecord",
    "ActuatorFeedbackRecord",
    "ApparentWindRecord",
    "AttitudeRecord",
    "FrameEndRecord",
    "GpsRecord",
    "InvalidRecordError",
    "VehicleLinkCodec",
    "VehicleLinkConfig",
    "VehicleRecord",
    "decode",
    "decode_or_raise",
    "encode",
    "is_contract_message",
    "quantise",
    "wrap_angle",
]
