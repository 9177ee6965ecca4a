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
import struct
from typing import Callable

from .dialect import sailboat as mavlink
from .vehicle_records import TICK_TOLERANCE
from .vehicle_records import (  # noqa: F401  (the records are part of this module's API)
    ANGLE_SNAP_RAD, ATTITUDE_STALE_S, ActuatorCommandRecord, ActuatorFeedbackRecord,
    ApparentWindRecord, AttitudeRecord, COMMAND_STALE_S, CONTROL_TOLERANCE, DEFAULT_CONFIG,
    FEEDBACK_ACTIVE_MASK, FEEDBACK_STALE_S, FRAME_SHIFT, FrameEndRecord, GPS_INPUT_IGNORED,
    GPS_INPUT_REQUIRED, GPS_MIN_FIX_TYPE, GPS_STALE_S, GpsRecord, HEARTBEAT_LOSS_S,
    InvalidRecordError, LOCKSTEP_FRAME_TIMEOUT_S, MAX_ANGULAR_RATE_RPS, MAX_BOAT_SPEED_MPS,
    MAX_FRAME, MAX_GPS_FIX_TYPE, MAX_POSITION_ACCURACY_M, MAX_TIME_S, MAX_WIND_SPEED_MPS,
    NOMINAL_RATE_HZ, RUDDER_CHANNEL, SAIL_ANGLE_CHANNEL, SHEET_CHANNEL, VehicleLinkConfig,
    VehicleRecord, WIND_STALE_S, wrap_angle)


def _ticks(time_s: float, ticks_per_second: float) -> int:
    """Truncate a time to whole wire ticks (see the module docstring for the 1 % tolerance)."""
    return math.floor(time_s * ticks_per_second + TICK_TOLERANCE)


def _clamp(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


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
# Packing (message object -> MAVLink 2 frame), the bytes of pymavlink's ``pack`` in less time
# ---------------------------------------------------------------------------------------------
_HEADER_V2 = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_LAYOUTS: dict = {}


def _checksum_without_objects():
    """pymavlink's own C checksum (its dependency ``fastcrc``), or None without it."""
    try:
        from fastcrc.crc16 import mcrf4xx
    except ImportError:
        return None
    return mcrf4xx


_MCRF4XX = _checksum_without_objects()


def frame_checksum(data: bytes) -> int:
    """The frame checksum (CRC-16/MCRF4XX) of ``data``, as pymavlink's ``x25crc`` computes it
    (without its object when pymavlink has its C checksum)."""
    if _MCRF4XX is not None:
        return _MCRF4XX(data, 0xFFFF)
    return mavlink.x25crc(data).crc


def _layout(message_type):
    """(scalar fields getter or None, [(name, array length)]) of a message type, in wire order;
    None for a type with text fields (pymavlink converts those as it packs)."""
    layout = _LAYOUTS.get(message_type, ())
    if layout == ():
        fields = list(zip(message_type.ordered_fieldnames, message_type.array_lengths))
        if "char" in message_type.fieldtypes:
            _LAYOUTS[message_type] = None
            return None
        scalars_only = not any(length for _, length in fields)
        getter = operator.attrgetter(*message_type.ordered_fieldnames) if scalars_only else None
        layout = _LAYOUTS[message_type] = (getter, fields)
    return layout


def pack_message(message: mavlink.MAVLink_message, mav: mavlink.MAVLink) -> bytes:
    """The MAVLink 2 frame of a message: the same bytes as ``message.pack(mav)``
    (tests/test_fast_paths.py) without pymavlink's per-frame objects. A signed link, and a
    message with text fields (none in this contract), take pymavlink's own path. ``mav.seq`` is
    read, not advanced (as ``pack`` does)."""
    layout = _layout(type(message))
    if layout is None or mav.signing.sign_outgoing:
        return message.pack(mav)
    getter, fields = layout
    if getter is not None:
        values = getter(message)
        if len(fields) == 1:
            values = (values,)
    else:
        values = []
        for name, length in fields:
            if length:
                values.extend(getattr(message, name))
            else:
                values.append(getattr(message, name))
    payload = message.unpacker.pack(*values)
    # MAVLink 2 drops the payload's trailing zero bytes, keeping at least one.
    payload = payload[:max(1, len(payload.rstrip(b"\0")))]
    msg_id = message.id
    header = _HEADER_V2.pack(253, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                             msg_id & 0xFFFF, msg_id >> 16)
    crc = frame_checksum(header[1:] + payload + bytes((message.crc_extra,)))
    return header + payload + _CRC.pack(crc)


def pack(record: VehicleRecord, mav: mavlink.MAVLink,
         config: VehicleLinkConfig = DEFAULT_CONFIG) -> bytes:
    """A record as the MAVLink 2 frame a link sends (:func:`encode`, then
    :func:`pack_message`)."""
    return pack_message(encode(record, config), mav)


# ---------------------------------------------------------------------------------------------
# Decoding (MAVLink message object -> record), with validation
# ---------------------------------------------------------------------------------------------
# Each message is decoded by a function of its fields' values (``_*_record``): the decoders read
# a message's fields and call it; :func:`quantise` calls it with the values a receiver unpacks,
# so both take the same conversion and the same validation.
def _gps_record(time_usec, ignore_flags, fix_type, lat, lon, vn, ve, horiz_accuracy,
                satellites_visible) -> GpsRecord:
    missing = ignore_flags & GPS_INPUT_REQUIRED
    if missing:
        raise InvalidRecordError(f"GPS_INPUT ignores required fields (ignore_flags 0x{missing:x})")
    vel_north = float(vn)
    vel_east = float(ve)
    if not (math.isfinite(vel_north) and math.isfinite(vel_east)):
        raise InvalidRecordError(f"GPS_INPUT velocity is not finite: vn={vel_north!r}, ve={vel_east!r}")
    speed = math.hypot(vel_north, vel_east)
    course = wrap_angle(math.atan2(vel_east, vel_north))
    # time_s, lat_deg, lon_deg, sog_mps, cog_rad, vel_north_mps, vel_east_mps, fix_type,
    # satellites, eph_m
    return GpsRecord(time_usec / 1.0e6, lat / 1.0e7, lon / 1.0e7, speed, course, vel_north,
                     vel_east, fix_type, satellites_visible, horiz_accuracy)


def _decode_gps(message, config: VehicleLinkConfig) -> GpsRecord:
    return _gps_record(message.time_usec, message.ignore_flags, message.fix_type, message.lat,
                       message.lon, message.vn, message.ve, message.horiz_accuracy,
                       message.satellites_visible)


def _attitude_record(time_boot_ms, roll, yaw, rollspeed, yawspeed) -> AttitudeRecord:
    yaw = float(yaw)
    # time_s, roll_rad, heading_rad, roll_rate_rps, yaw_rate_rps
    return AttitudeRecord(time_boot_ms / 1.0e3, roll,
                          wrap_angle(yaw) if math.isfinite(yaw) else yaw, rollspeed, yawspeed)


def _decode_attitude(message, config: VehicleLinkConfig) -> AttitudeRecord:
    return _attitude_record(message.time_boot_ms, message.roll, message.yaw, message.rollspeed,
                            message.yawspeed)


def _wind_record(time_usec, speed, angle) -> ApparentWindRecord:
    angle = float(angle)
    # time_s, speed_mps, angle_rad
    return ApparentWindRecord(time_usec / 1.0e6, speed,
                              wrap_angle(angle) if math.isfinite(angle) else angle)


def _decode_wind(message, config: VehicleLinkConfig) -> ApparentWindRecord:
    return _wind_record(message.time_usec, message.speed, message.angle)


def _normalised(value: float, low: float, high: float, name: str) -> float:
    value = float(value)
    if not math.isfinite(value) or not low - CONTROL_TOLERANCE <= value <= high + CONTROL_TOLERANCE:
        raise InvalidRecordError(f"HIL_ACTUATOR_CONTROLS {name} = {value!r} is outside [{low}, {high}]")
    return _clamp(value, low, high)


_RUDDER_CONTROL = f"controls[{RUDDER_CHANNEL}] (rudder)"
_SHEET_CONTROL = f"controls[{SHEET_CHANNEL}] (sheet)"


def _command_record(time_usec, rudder_control, sheet_control, flags,
                    config: VehicleLinkConfig) -> ActuatorCommandRecord:
    rudder = _normalised(rudder_control, -1.0, 1.0, _RUDDER_CONTROL)
    sheet = _normalised(sheet_control, 0.0, 1.0, _SHEET_CONTROL)
    # time_s, frame, rudder_rad, sheet_rad
    return ActuatorCommandRecord(time_usec / 1.0e6, flags >> FRAME_SHIFT,
                                 rudder * config.rudder_limit_rad, sheet * config.sheet_max_rad)


def _decode_command(message, config: VehicleLinkConfig) -> ActuatorCommandRecord:
    controls = message.controls
    return _command_record(message.time_usec, controls[RUDDER_CHANNEL], controls[SHEET_CHANNEL],
                           message.flags, config)


def _feedback_record(time_usec, rudder, sheet, sail_angle) -> ActuatorFeedbackRecord:
    # time_s, rudder_rad, sheet_rad, sail_angle_rad
    return ActuatorFeedbackRecord(time_usec / 1.0e6, rudder, sheet, sail_angle)


def _decode_feedback(message, config: VehicleLinkConfig) -> ActuatorFeedbackRecord:
    if message.active & FEEDBACK_ACTIVE_MASK != FEEDBACK_ACTIVE_MASK:
        raise InvalidRecordError(
            f"ACTUATOR_OUTPUT_STATUS active 0x{message.active:x} lacks channels 0x{FEEDBACK_ACTIVE_MASK:x}"
        )
    actuator = message.actuator
    return _feedback_record(message.time_usec, actuator[RUDDER_CHANNEL], actuator[SHEET_CHANNEL],
                            actuator[SAIL_ANGLE_CHANNEL])


def _frame_end_record(time_usec, frame) -> FrameEndRecord:
    return FrameEndRecord(frame, time_usec / 1.0e6)


def _decode_frame_end(message, config: VehicleLinkConfig) -> FrameEndRecord:
    return _frame_end_record(message.time_usec, message.frame)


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

#: What a decoder raises on malformed content besides InvalidRecordError (a missing or
#: mistyped field); :func:`decode_or_raise` turns these into InvalidRecordError.
DECODE_ERRORS = (AttributeError, TypeError, ValueError, IndexError, OverflowError)


def contract_decoders() -> dict:
    """MAVLink message id -> its decoder ``(message, config) -> record`` (raising on invalid
    content), for :mod:`mavlink_bridge.contract_frames`, which decodes frames without
    pymavlink's message objects."""
    return dict(_DECODERS)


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
    except DECODE_ERRORS as error:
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


_FLOAT32_1, _FLOAT32_2, _FLOAT32_3, _FLOAT32_4 = (struct.Struct(f"<{count}f")
                                                  for count in range(1, 5))


# Each record through the values the receiving end unpacks from the payload (the encoders'
# values, float fields rounded to float32: struct "f", as pymavlink packs them), then through
# the decoder's own function of those fields (``_*_record``).
def _quantise_gps(record: GpsRecord, config: VehicleLinkConfig) -> GpsRecord:
    vn, ve, horiz_accuracy = _FLOAT32_3.unpack(_FLOAT32_3.pack(
        record.vel_north_mps, record.vel_east_mps, record.eph_m))
    return _gps_record(_ticks(record.time_s, 1.0e6), GPS_INPUT_IGNORED, record.fix_type,
                       int(round(record.lat_deg * 1.0e7)), int(round(record.lon_deg * 1.0e7)),
                       vn, ve, horiz_accuracy, record.satellites)


def _quantise_attitude(record: AttitudeRecord, config: VehicleLinkConfig) -> AttitudeRecord:
    roll, yaw, rollspeed, yawspeed = _FLOAT32_4.unpack(_FLOAT32_4.pack(
        record.roll_rad, wrap_angle(record.heading_rad), record.roll_rate_rps,
        record.yaw_rate_rps))
    return _attitude_record(_ticks(record.time_s, 1.0e3), roll, yaw, rollspeed, yawspeed)


def _quantise_wind(record: ApparentWindRecord, config: VehicleLinkConfig) -> ApparentWindRecord:
    speed, angle = _FLOAT32_2.unpack(_FLOAT32_2.pack(record.speed_mps,
                                                     wrap_angle(record.angle_rad)))
    return _wind_record(_ticks(record.time_s, 1.0e6), speed, angle)


def _quantise_command(record: ActuatorCommandRecord,
                      config: VehicleLinkConfig) -> ActuatorCommandRecord:
    rudder, sheet = _FLOAT32_2.unpack(_FLOAT32_2.pack(
        _clamp(record.rudder_rad / config.rudder_limit_rad, -1.0, 1.0),
        _clamp(record.sheet_rad / config.sheet_max_rad, 0.0, 1.0)))
    return _command_record(_ticks(record.time_s, 1.0e6), rudder, sheet,
                           record.frame << FRAME_SHIFT, config)


def _quantise_feedback(record: ActuatorFeedbackRecord,
                       config: VehicleLinkConfig) -> ActuatorFeedbackRecord:
    rudder, sheet, sail_angle = _FLOAT32_3.unpack(_FLOAT32_3.pack(
        record.rudder_rad, record.sheet_rad, record.sail_angle_rad))
    # (ACTUATOR_OUTPUT_STATUS.active is FEEDBACK_ACTIVE_MASK, which its decoder checks.)
    return _feedback_record(_ticks(record.time_s, 1.0e6), rudder, sheet, sail_angle)


def _quantise_frame_end(record: FrameEndRecord, config: VehicleLinkConfig) -> FrameEndRecord:
    return _frame_end_record(_ticks(record.time_s, 1.0e6), record.frame)


#: record type -> its quantisation without packing and parsing.
_QUANTISERS: dict[type, Callable] = {
    GpsRecord: _quantise_gps,
    AttitudeRecord: _quantise_attitude,
    ApparentWindRecord: _quantise_wind,
    ActuatorCommandRecord: _quantise_command,
    ActuatorFeedbackRecord: _quantise_feedback,
    FrameEndRecord: _quantise_frame_end,
}


def quantise_wire(record: VehicleRecord, config: VehicleLinkConfig = DEFAULT_CONFIG) -> VehicleRecord:
    """:func:`quantise` the long way: encode, pack into MAVLink 2 bytes, parse those bytes and
    decode them (the code path of :class:`mavlink_bridge.links.Link`). The reference that the
    fast path is tested against (tests/test_fast_paths.py)."""
    packed = encode(record, config).pack(_QUANTISE_PACKER)
    message = _QUANTISE_PARSER.decode(bytearray(packed))
    return decode_or_raise(message, config)


def quantise(record: VehicleRecord, config: VehicleLinkConfig = DEFAULT_CONFIG) -> VehicleRecord:
    """Return the record exactly as the receiving end of a link would decode it.

    The values a receiver unpacks (the encoder's, float fields rounded to float32) go through the
    same decoder and validation as :class:`mavlink_bridge.links.Link` uses, without building the
    bytes: the same record as :func:`quantise_wire`, which packs and parses, in a tenth of the
    time; in-process runs see the link's quantisation.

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
    try:
        quantiser = _QUANTISERS[type(record)]
    except KeyError:
        raise TypeError(f"not a vehicle-link record: {type(record).__name__}") from None
    return quantiser(record, config)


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

    def pack(self, record: VehicleRecord, mav: mavlink.MAVLink) -> bytes:
        """A record as a MAVLink 2 frame (see :func:`pack`)."""
        return pack(record, mav, self.config)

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
    "frame_checksum",
    "is_contract_message",
    "pack",
    "pack_message",
    "quantise",
    "quantise_wire",
    "wrap_angle",
]
