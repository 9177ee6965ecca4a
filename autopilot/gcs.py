"""The autopilot's ground-station side: everything a ground station sees on the ``--gcs`` links.

:class:`GroundStationServer` serves any number of :class:`mavlink_bridge.links.Link` objects
(``decode_records=False``) from the autopilot loop, without threads: :meth:`~GroundStationServer.poll`
receives on every link without blocking, dispatches each message, and sends the heartbeats and
telemetry that are due. It reads and commands the autopilot only through the ``vehicle`` object
(:class:`autopilot.vehicle_state.Vehicle`), hands mission-protocol messages to a
:class:`mavlink_bridge.mission_protocol.MissionServer` and parameter messages to a
:class:`mavlink_bridge.param_protocol.ParamServer`. ``docs/ground-station.md`` is the user-level
description; the decisions are summarised here.

Identity. ``HEARTBEAT`` at 1 Hz from component 1 as ``MAV_TYPE_SURFACE_BOAT`` (11) with
``MAV_AUTOPILOT_ARDUPILOTMEGA`` (3), so that MAVProxy, QGroundControl, MAVSDK and pymavlink name
the modes from ArduPilot Rover's table (:mod:`autopilot.modes`); ``custom_mode`` is the mode
number. ``base_mode`` as ArduPilot Rover computes it: ``CUSTOM_MODE_ENABLED`` always,
``SAFETY_ARMED`` when armed, ``MANUAL_INPUT_ENABLED`` in MANUAL, ``GUIDED_ENABLED`` in AUTO, RTL
and LOITER (ArduPilot never sets ``AUTO_ENABLED``: in MAVLink it means "the system finds its own
goal positions"). ``system_status``: CRITICAL in a failsafe, BOOT while INITIALISING, STANDBY when
disarmed or in HOLD, ACTIVE otherwise.

Commands (``COMMAND_LONG`` and ``COMMAND_INT`` alike; every command addressed to this system (or
0) and component 1 (or 0) is answered with a ``COMMAND_ACK`` to its sender, on the link it came
on; an unknown command gets ``MAV_RESULT_UNSUPPORTED``):

| command | number | parameters used | result |
| --- | --- | --- | --- |
| ``NAV_LOITER_UNLIM`` | 17 | p5/p6 must be 0 or NaN (loiter where the boat is) | the vehicle's ``request_mode(LOITER)`` |
| ``NAV_RETURN_TO_LAUNCH`` | 20 | - | ``request_mode(RTL)`` |
| ``DO_SET_MODE`` | 176 | p1 base mode, p2 custom mode, p3 sub-mode (:func:`mavlink_bridge.modes.decode_set_mode`) | DENIED if it decodes to no supported mode, else ``request_mode`` |
| ``DO_CHANGE_SPEED`` | 178 | p1 type 0/1, p2 speed m/s (-1 no change, -2 default) | ``set_speed`` if the vehicle has it, else UNSUPPORTED |
| ``DO_SET_MISSION_CURRENT`` | 224 | p1 seq (-1 = no change) | DENIED outside the mission; ``set_mission_current``: ACCEPTED + ``MISSION_CURRENT`` or FAILED |
| ``MISSION_START`` | 300 | p1 first, p2 last item (0 = to the end) | DENIED outside the mission, else ``start_mission`` |
| ``COMPONENT_ARM_DISARM`` | 400 | p1 1 arm / 0 disarm, p2 21196 force | ``request_arm`` |
| ``GET_HOME_POSITION`` | 410 | - | ACCEPTED + ``HOME_POSITION``; TEMPORARILY_REJECTED without home |
| ``GET_MESSAGE_INTERVAL`` | 510 | p1 message id | ACCEPTED + ``MESSAGE_INTERVAL`` (-1 disabled, 0 not available) |
| ``SET_MESSAGE_INTERVAL`` | 511 | p1 id, p2 interval us (-1 off, 0 default) | per link; DENIED for an id that is not streamed, for ``HEARTBEAT`` (fixed 1 Hz) and for other negative values |
| ``REQUEST_MESSAGE`` | 512 | p1 id, p2 for ``MESSAGE_INTERVAL``, p7 0/1 requester, 2 all links | ACCEPTED + the message; DENIED for one it cannot produce, TEMPORARILY_REJECTED if it has no data yet |
| ``REQUEST_AUTOPILOT_CAPABILITIES`` | 520 | p1 = 1 | ACCEPTED + ``AUTOPILOT_VERSION`` |

A parameter the command uses that is NaN (where NaN has no "default" meaning), not an integer
where one is required, or out of range gets ``MAV_RESULT_DENIED`` and changes nothing; unused
parameters are ignored whatever they hold (clients fill them with 0 or NaN). ``SET_MODE`` (the
message) is decoded like DO_SET_MODE and answered, as ArduPilot answers it, with a
``COMMAND_ACK`` whose ``command`` is the message id 11. A mode that is not supported is DENIED
(ArduPilot answers FAILED there, but MAVLink defines FAILED as "valid, but execution failed" and
DENIED as "invalid parameters", which this is); a supported mode the vehicle cannot enter now gets
the vehicle's own result.

Telemetry, per link (default rate; ``SET_MESSAGE_INTERVAL`` and ``REQUEST_DATA_STREAM`` change a
link's rates, ``rates=`` the defaults):

| message | Hz | content |
| --- | --- | --- |
| ``GLOBAL_POSITION_INT`` | 4 | lat/lon from ``nav.north/east`` about ``home`` (:func:`navlib.geodesy.ned_to_geodetic`), vx/vy = SOG along COG (cm/s), hdg (cdeg); alt 0 |
| ``ATTITUDE`` | 4 | roll = heel, yaw = heading, roll and yaw rates; pitch 0 |
| ``VFR_HUD`` | 2 | airspeed = surge u (speed through the water, the "speed appropriate for the vehicle"), groundspeed = SOG, heading, throttle = sheet in % of its range (0 sheeted in, 100 eased) |
| ``SYS_STATUS`` | 1 | sensor bitmasks (see :data:`SENSOR_BITS`), failsafe shown as unhealthy; battery unknown |
| ``WIND`` | 2 | true wind: direction it comes FROM (deg, 0-360), speed; followed by ``NAMED_VALUE_FLOAT`` ``AppWndSpd`` (m/s) and ``AppWndDir`` (deg, FROM, bow-relative, + starboard), as ArduPilot sailboats send the apparent wind |
| ``WIND_COV`` | 1 | ``wind_x``/``wind_y``: the true wind's velocity north/east, i.e. where it blows TOWARD (the one exception to "wind is FROM"); unknown fields NaN as common.xml says |
| ``SERVO_OUTPUT_RAW`` | 2 | servo1 = rudder command, servo3 = sheet command, PWM (:func:`rudder_to_pwm`, :func:`sheet_to_pwm`) |
| ``NAV_CONTROLLER_OUTPUT`` | 2 | in AUTO/RTL/LOITER with a guidance output: nav_bearing = psi_d, target_bearing, wp_dist, xtrack_error (+ = boat to starboard of the path), aspd_error = u_d - u |
| ``MISSION_CURRENT`` | 1 | from the mission server |
| ``SYSTEM_TIME`` | 1 | Unix time and boot time |
| ``HOME_POSITION`` | 0.1 | also at once when home changes, and on request |

Manual input (MANUAL mode only; otherwise ignored and counted): ``MANUAL_CONTROL`` y (or r when y
is ``INT16_MAX``, "invalid") -> rudder = value / 1000 (+ = starboard), z -> sheet = clamp(z, 0,
1000) / 1000 (0 sheeted in, 1 eased, the sense of ArduPilot's mainsail output). ``RC_CHANNELS_OVERRIDE``
channel 1 -> rudder = (PWM - 1500) / 400, channel 3 -> sheet = (PWM - 1100) / 800, each clamped,
PWM accepted in 1000-2000; 0 releases a channel (rudder centred / sheet eased), 65535 leaves it
unchanged. Without input for ``manual_timeout_s`` (1 s) in MANUAL the rudder is centred and the
sheet eased.

Ground-station loss: any ``HEARTBEAT`` of ``MAV_TYPE_GCS`` marks a ground station alive; when
none has been heard for ``gcs_timeout_s`` (5 s, ArduPilot's ``FS_GCS_TIMEOUT`` default) the
server says "GCS lost, continuing mission" and :attr:`GroundStationServer.gcs_lost` turns True;
the mission goes on (ArduPilot Rover's default, ``FS_GCS_ENABLE`` = 0). A heartbeat after that
says "GCS connected".

Signing (MAVLink 2, optional, per link): with a key on a link, every received frame must carry a
valid signature made with that key and a timestamp newer than the last one of its stream (link
id, system, component); a new stream may start at most one minute behind the autopilot's signing
clock. Anything else is dropped and counted in :attr:`GroundStationServer.rejected`
(``unsigned``, ``bad_signature``, ``replayed``, ``stale_timestamp``) before it is looked at, so it
changes nothing. Everything sent on the link is signed. ``SETUP_SIGNING`` is refused on every
link: keys come from the key file (:func:`load_signing_key`), never over the air.

Hostile input: well-formed frames with NaN or out-of-range values are refused with the code of the
table above or dropped, and counted by reason in :attr:`GroundStationServer.rejected`; nothing
non-finite reaches the vehicle.
"""
from __future__ import annotations

import collections
import hashlib
import hmac
import logging
import math
import os
import struct
import time
from dataclasses import dataclass
from typing import Callable, Mapping, Optional, Sequence

from navlib.angles import wrap_pi
from navlib.geodesy import ned_to_geodetic
from autopilot.modes import AUTOPILOT_MODES, MANUAL_INPUT_MODES, SUPPORTED_MODES, Mode
from autopilot.vehicle_state import (
    SENSOR_AHRS, SENSOR_ANEMOMETER, SENSOR_GPS, SENSOR_VEHICLE_LINK)
from mavlink_bridge import links as mlinks
from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.vehicle_link import DEFAULT_CONFIG as _VEHICLE_LINK_DEFAULTS
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_TYPE_SURFACE_BOAT, MAV_TYPE_GCS, MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_RESULT_ACCEPTED,
    MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED,
    MAV_RESULT_FAILED, MAV_SEVERITY_CRITICAL, MAV_SEVERITY_WARNING, MAV_SEVERITY_INFO,
    MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_DO_SET_MODE,
    MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_DO_SET_MISSION_CURRENT, MAV_CMD_MISSION_START,
    MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_GET_HOME_POSITION, MAV_CMD_GET_MESSAGE_INTERVAL,
    MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_MESSAGE,
    MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, MAVLINK_IFLAG_SIGNED,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV_MODE_FLAG_GUIDED_ENABLED,
    MAV_MODE_FLAG_MANUAL_INPUT_ENABLED, MAV_MODE_FLAG_SAFETY_ARMED)
from mavlink_bridge.modes import decode_set_mode as _decode_mode_request


_MAV_RESULT_MAX = mavlink.MAV_RESULT_ENUM_END - 1   # the highest MAV_RESULT value


ARM_FORCE_MAGIC = 21196.0
"""``COMPONENT_ARM_DISARM`` param2 that forces arming/disarming (common.xml)."""

MSG_HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
MSG_SYS_STATUS = mavlink.MAVLINK_MSG_ID_SYS_STATUS
MSG_SYSTEM_TIME = mavlink.MAVLINK_MSG_ID_SYSTEM_TIME
MSG_SET_MODE = mavlink.MAVLINK_MSG_ID_SET_MODE
MSG_ATTITUDE = mavlink.MAVLINK_MSG_ID_ATTITUDE
MSG_GLOBAL_POSITION_INT = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
MSG_SERVO_OUTPUT_RAW = mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
MSG_MISSION_CURRENT = mavlink.MAVLINK_MSG_ID_MISSION_CURRENT
MSG_NAV_CONTROLLER_OUTPUT = mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT
MSG_VFR_HUD = mavlink.MAVLINK_MSG_ID_VFR_HUD
MSG_AUTOPILOT_VERSION = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
MSG_WIND = mavlink.MAVLINK_MSG_ID_WIND
MSG_WIND_COV = mavlink.MAVLINK_MSG_ID_WIND_COV
MSG_HOME_POSITION = mavlink.MAVLINK_MSG_ID_HOME_POSITION
MSG_MESSAGE_INTERVAL = mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL

SIGNATURE_BLOCK_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN   # 13: link id, 6-byte time, 6-byte hash

INT16_MAX = 32767
UINT16_MAX = 65535
INT32_MAX = 2**31 - 1
MESSAGE_ID_MAX = 2**24 - 1   # MAVLink 2 message ids are 24-bit


def decode_set_mode(base_mode, custom_mode, custom_sub_mode=0) -> Optional[Mode]:
    """A mode request decoded into one of the vehicle's supported modes, or None."""
    number = _decode_mode_request(base_mode, custom_mode, custom_sub_mode, SUPPORTED_MODES)
    return None if number is None else Mode(number)

# ---------------------------------------------------------------------------------------------
# Telemetry streams
# ---------------------------------------------------------------------------------------------
DEFAULT_RATES_HZ = {
    MSG_GLOBAL_POSITION_INT: 4.0,
    MSG_ATTITUDE: 4.0,
    MSG_VFR_HUD: 2.0,
    MSG_SYS_STATUS: 1.0,
    MSG_WIND: 2.0,
    MSG_WIND_COV: 1.0,
    MSG_SERVO_OUTPUT_RAW: 2.0,
    MSG_NAV_CONTROLLER_OUTPUT: 2.0,
    MSG_MISSION_CURRENT: 1.0,
    MSG_SYSTEM_TIME: 1.0,
    MSG_HOME_POSITION: 0.1,
}
"""Default stream rates per message id, Hz (0 = not streamed unless asked)."""

STREAM_NAMES = {
    MSG_GLOBAL_POSITION_INT: "GLOBAL_POSITION_INT", MSG_ATTITUDE: "ATTITUDE",
    MSG_VFR_HUD: "VFR_HUD", MSG_SYS_STATUS: "SYS_STATUS", MSG_WIND: "WIND",
    MSG_WIND_COV: "WIND_COV", MSG_SERVO_OUTPUT_RAW: "SERVO_OUTPUT_RAW",
    MSG_NAV_CONTROLLER_OUTPUT: "NAV_CONTROLLER_OUTPUT", MSG_MISSION_CURRENT: "MISSION_CURRENT",
    MSG_SYSTEM_TIME: "SYSTEM_TIME", MSG_HOME_POSITION: "HOME_POSITION",
}

DATA_STREAM_GROUPS = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: (),
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (MSG_SYS_STATUS, MSG_MISSION_CURRENT,
                                              MSG_NAV_CONTROLLER_OUTPUT),
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: (MSG_SERVO_OUTPUT_RAW,),
    mavlink.MAV_DATA_STREAM_RAW_CONTROLLER: (),
    mavlink.MAV_DATA_STREAM_POSITION: (MSG_GLOBAL_POSITION_INT,),
    mavlink.MAV_DATA_STREAM_EXTRA1: (MSG_ATTITUDE,),
    mavlink.MAV_DATA_STREAM_EXTRA2: (MSG_VFR_HUD,),
    mavlink.MAV_DATA_STREAM_EXTRA3: (MSG_WIND, MSG_WIND_COV, MSG_SYSTEM_TIME),
}
"""``REQUEST_DATA_STREAM`` groups -> messages, following ArduPilot Rover's stream groups
(``GCS_Mavlink.cpp`` ``STREAM_*``); RAW_SENSORS and RAW_CONTROLLER have no equivalent here and
are accepted with nothing in them."""
DATA_STREAM_GROUPS[mavlink.MAV_DATA_STREAM_ALL] = tuple(
    sorted({m for group in DATA_STREAM_GROUPS.values() for m in group}))

# ---------------------------------------------------------------------------------------------
# SYS_STATUS sensor bits
# ---------------------------------------------------------------------------------------------
SENSOR_BITS = {
    SENSOR_GPS: mavlink.MAV_SYS_STATUS_SENSOR_GPS,
    SENSOR_AHRS: (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                  | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_AHRS),
    # No MAV_SYS_STATUS_SENSOR bit names a wind sensor. The masthead anemometer measures the
    # relative air flow, as an aircraft's airspeed sensor (differential pressure) does.
    SENSOR_ANEMOMETER: mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE,
    # The vehicle link carries the servo commands: without it the outputs do not reach the boat.
    SENSOR_VEHICLE_LINK: mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS,
}
"""``sensor_health()`` name -> ``MAV_SYS_STATUS_SENSOR`` bits reported in ``SYS_STATUS``."""

CONTROL_BITS = (mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
                | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL)
"""Heading and path control: present always, enabled in AUTO/RTL/LOITER, unhealthy in a failsafe."""

FAILSAFE_BITS = {
    "gps": SENSOR_BITS[SENSOR_GPS],
    "ahrs": SENSOR_BITS[SENSOR_AHRS],
    "wind": SENSOR_BITS[SENSOR_ANEMOMETER],
    "vehicle link": SENSOR_BITS[SENSOR_VEHICLE_LINK],
}
"""``vehicle.failsafe`` reason -> the bits shown unhealthy while it lasts (plus CONTROL_BITS)."""

# ---------------------------------------------------------------------------------------------
# PWM maps (SERVO_OUTPUT_RAW and RC_CHANNELS_OVERRIDE)
# ---------------------------------------------------------------------------------------------
PWM_MIN_US = 1100      # full port rudder / sheet hard in, us
PWM_CENTRE_US = 1500   # rudder centred, us
PWM_MAX_US = 1900      # full starboard rudder / sheet fully eased, us
RC_PWM_VALID = (1000, 2000)   # RC_CHANNELS_OVERRIDE values accepted (clamped to 1100-1900), us
RC_RELEASE = 0                # RC_CHANNELS_OVERRIDE: release the channel
RC_IGNORE = UINT16_MAX        # RC_CHANNELS_OVERRIDE: leave the channel as it is
RUDDER_NEUTRAL = 0.0          # rudder_norm when released or timed out (centred)
SHEET_NEUTRAL = 1.0           # sheet_norm when released or timed out (eased)


def rudder_to_pwm(rudder_rad: float, rudder_limit_rad: float) -> int:
    """Rudder angle -> PWM: 1500 + 400 * rudder / limit, clamped to 1100-1900 us (+ = starboard)."""
    fraction = max(-1.0, min(1.0, rudder_rad / rudder_limit_rad))
    return int(round(PWM_CENTRE_US + (PWM_MAX_US - PWM_CENTRE_US) * fraction))


def sheet_to_pwm(sheet_rad: float, sheet_max_rad: float) -> int:
    """Sheet angle -> PWM: 1100 (hard in, 0 rad) + 800 * sheet / sheet_max, to 1900 (eased)."""
    fraction = max(0.0, min(1.0, sheet_rad / sheet_max_rad))
    return int(round(PWM_MIN_US + (PWM_MAX_US - PWM_MIN_US) * fraction))


def pwm_to_rudder_norm(pwm_us: float) -> float:
    """RC PWM -> rudder_norm in [-1, 1]: (PWM - 1500) / 400, clamped."""
    return max(-1.0, min(1.0, (pwm_us - PWM_CENTRE_US) / (PWM_MAX_US - PWM_CENTRE_US)))


def pwm_to_sheet_norm(pwm_us: float) -> float:
    """RC PWM -> sheet_norm in [0, 1]: (PWM - 1100) / 800, clamped (0 hard in, 1 eased)."""
    return max(0.0, min(1.0, (pwm_us - PWM_MIN_US) / (PWM_MAX_US - PWM_MIN_US)))


# ---------------------------------------------------------------------------------------------
# STATUSTEXT chunking
# ---------------------------------------------------------------------------------------------
STATUSTEXT_CHUNK_BYTES = 50   # width of STATUSTEXT.text


def split_statustext(text: str, max_chunks: int = 10) -> list[bytes]:
    """Split ``text`` (UTF-8) into STATUSTEXT chunks per MAVLink 2's long-statustext rules.

    A text of at most 50 bytes is one chunk (sent with ``id`` 0). A longer one becomes chunks of
    at most 50 bytes, cut between UTF-8 characters; the last chunk must be shorter than 50 bytes
    so that its NUL padding marks the end, so an empty chunk is appended when the text fills its
    last chunk exactly. At most ``max_chunks`` chunks: a longer text is cut at a character
    boundary first.

    Returns
    -------
    list of bytes
        The chunks' text fields in order (``chunk_seq`` 0, 1, ...).
    """
    data = text.encode("utf-8", errors="replace")
    if len(data) <= STATUSTEXT_CHUNK_BYTES:
        return [data]
    limit = max_chunks * STATUSTEXT_CHUNK_BYTES - 1   # leave room for the terminating NUL
    if len(data) > limit:
        cut = limit
        while cut > 0 and (data[cut] & 0xC0) == 0x80:   # do not split a multi-byte character
            cut -= 1
        data = data[:cut]
    chunks = []
    start = 0
    while start < len(data):
        end = min(start + STATUSTEXT_CHUNK_BYTES, len(data))
        while end < len(data) and end > start and (data[end] & 0xC0) == 0x80:
            end -= 1
        chunks.append(data[start:end])
        start = end
    if len(chunks[-1]) == STATUSTEXT_CHUNK_BYTES:
        chunks.append(b"")
    return chunks


# ---------------------------------------------------------------------------------------------
# Signing
# ---------------------------------------------------------------------------------------------
SIGNING_EPOCH_UNIX_S = 1420070400          # 2015-01-01 00:00:00 UTC, the signing time origin
SIGNING_TICKS_PER_S = 100_000              # signing timestamps count 10 us
NEW_STREAM_WINDOW_TICKS = 60 * SIGNING_TICKS_PER_S   # a new stream may lag by one minute
MAX_SIGNING_STREAMS = 256                  # streams remembered per link (oldest forgotten)


def signing_timestamp(unix_time_s: float) -> int:
    """MAVLink 2 signing timestamp for a Unix time: 10 us units since 2015-01-01 UTC, >= 0."""
    return max(0, int((unix_time_s - SIGNING_EPOCH_UNIX_S) * SIGNING_TICKS_PER_S))


@dataclass(frozen=True)
class SigningKey:
    """A MAVLink 2 signing key and the link id this side stamps on what it signs.

    Attributes
    ----------
    secret_key : bytes
        The 32-byte secret shared with the ground stations.
    link_id : int
        0-255, carried in each outgoing signature.
    """

    secret_key: bytes
    link_id: int = 0

    def __post_init__(self):
        if not isinstance(self.secret_key, (bytes, bytearray)) or len(self.secret_key) != 32:
            raise ValueError("a MAVLink 2 signing key is exactly 32 bytes")
        if isinstance(self.link_id, bool) or not isinstance(self.link_id, int) or not (
                0 <= self.link_id <= 255):
            raise ValueError(f"signing link id must be an integer 0-255, got {self.link_id!r}")
        object.__setattr__(self, "secret_key", bytes(self.secret_key))

    def __repr__(self) -> str:   # never print the secret
        return f"SigningKey(secret_key=<32 bytes>, link_id={self.link_id})"


def load_signing_key(path) -> bytes:
    """Read a signing key file: 64 hexadecimal digits (whitespace ignored).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    bytes
        The 32-byte key.

    Raises
    ------
    ValueError
        If the file does not hold exactly 32 bytes in hex.
    OSError
        If it cannot be read.
    """
    with open(path, encoding="ascii", errors="replace") as fh:
        text = "".join(fh.read().split())
    if text.lower().startswith("0x"):
        text = text[2:]
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise ValueError(f"{os.fspath(path)}: a signing key file holds 64 hexadecimal digits")
    if len(key) != 32:
        raise ValueError(f"{os.fspath(path)}: the signing key is {len(key)} bytes, not 32 "
                         "(64 hexadecimal digits)")
    return key


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte key MAVProxy's ``signing setup PASSPHRASE`` derives: SHA-256 of the passphrase."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


class _SignatureVerifier:
    """Checks received frames against one link's key and keeps the signing clock."""

    def __init__(self, key: SigningKey, unix_clock: Callable[[], float]):
        self.key = key
        self._unix_clock = unix_clock
        self.timestamp = signing_timestamp(unix_clock())
        self._streams: collections.OrderedDict = collections.OrderedDict()

    def current_timestamp(self) -> int:
        self.timestamp = max(self.timestamp, signing_timestamp(self._unix_clock()))
        return self.timestamp

    def check(self, message) -> Optional[str]:
        """None if ``message`` is validly signed and new, else the rejection reason."""
        header = message.get_header()
        if not header.incompat_flags & MAVLINK_IFLAG_SIGNED:
            return "unsigned"
        frame = bytes(message.get_msgbuf())
        if len(frame) < SIGNATURE_BLOCK_LEN + 12:
            return "bad_signature"
        expected = hashlib.sha256(self.key.secret_key + frame[:-6]).digest()[:6]
        if not hmac.compare_digest(expected, frame[-6:]):
            return "bad_signature"
        link_id = frame[-SIGNATURE_BLOCK_LEN]
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, header.srcSystem, header.srcComponent)
        last = self._streams.get(stream)
        if last is not None:
            if stamp <= last:
                return "replayed"
        elif stamp + NEW_STREAM_WINDOW_TICKS < self.current_timestamp():
            return "stale_timestamp"
        self._streams[stream] = stamp
        self._streams.move_to_end(stream)
        while len(self._streams) > MAX_SIGNING_STREAMS:
            self._streams.popitem(last=False)
        self.timestamp = max(self.timestamp, stamp)
        return None


def _normalise_key(value, where: str) -> SigningKey:
    if isinstance(value, SigningKey):
        return value
    if isinstance(value, (bytes, bytearray)):
        return SigningKey(bytes(value))
    if isinstance(value, tuple) and len(value) == 2:
        return SigningKey(bytes(value[0]), int(value[1]))
    raise ValueError(f"{where}: expected a SigningKey, 32 key bytes or (key, link_id), "
                     f"got {type(value).__name__}")


# ---------------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------------
class _Refused(Exception):
    """A command parameter that is refused: the ACK result and the counter reason."""

    def __init__(self, result: int, reason: str):
        super().__init__(reason)
        self.result = result
        self.reason = reason


def _integer_param(value, low: int, high: int) -> int:
    """A command parameter that must be an integer in [low, high] (NaN/inf/fraction refused)."""
    number = float(value)
    if math.isnan(number):
        raise _Refused(MAV_RESULT_DENIED, "command_nan")
    if not math.isfinite(number) or number != math.floor(number) or not low <= number <= high:
        raise _Refused(MAV_RESULT_DENIED, "command_out_of_range")
    return int(number)


def _is_unset(value) -> bool:
    """A parameter left at 0 or NaN (the two ways clients leave one unset)."""
    number = float(value)
    return number == 0.0 or math.isnan(number)


def _finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _deg360(angle_rad: float) -> float:
    return math.degrees(angle_rad) % 360.0


def _int_deg360(angle_rad: float) -> int:
    return int(round(_deg360(angle_rad))) % 360


def _clamp_int(value: float, low: int, high: int) -> int:
    return int(max(low, min(high, round(value))))


def _software_version() -> tuple[int, int, int]:
    """(major, minor, patch) of the installed ``ilos-sailboat`` distribution, (0, 0, 0) if unknown."""
    try:
        from importlib.metadata import PackageNotFoundError, version
        text = version("ilos-sailboat")
    except (ImportError, PackageNotFoundError, ValueError):
        return (0, 0, 0)
    parts = []
    for piece in text.split(".")[:3]:
        digits = "".join(ch for ch in piece if ch.isdigit())
        parts.append(min(255, int(digits)) if digits else 0)
    while len(parts) < 3:
        parts.append(0)
    return tuple(parts)


@dataclass
class _LinkState:
    """One GCS link and its own stream schedule."""

    index: int
    link: mlinks.Link
    intervals: dict            # message id -> interval s, or None (disabled)
    next_due: dict             # message id -> monotonic time the next one is due
    verifier: Optional[_SignatureVerifier] = None
    next_heartbeat: Optional[float] = None


@dataclass
class _Context:
    """Where a message came from."""

    link_state: _LinkState
    sender: tuple
    now: float


# Message types owned by the mission server (MISSION_SET_CURRENT is handled here: the vehicle
# owns the current item, see vehicle_state.Vehicle.set_mission_current).
_MISSION_TYPES = frozenset({
    "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT",
    "MISSION_REQUEST", "MISSION_REQUEST_LIST", "MISSION_ACK", "MISSION_CLEAR_ALL",
    "MISSION_WRITE_PARTIAL_LIST"})
_PARAM_TYPES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})
MAX_PEERS = 1024      # (system, component) routes remembered (oldest forgotten)
MAX_GCS_TRACKED = 64  # ground stations whose heartbeats are tracked (oldest forgotten)


# ---------------------------------------------------------------------------------------------
# The server
# ---------------------------------------------------------------------------------------------
class GroundStationServer:
    """Serves ground stations on a set of links for the autopilot (see the module docstring).

    Parameters
    ----------
    vehicle : autopilot.vehicle_state.Vehicle
        The autopilot as the ground station sees it.
    links : sequence of mavlink_bridge.links.Link
        The GCS links, opened with ``decode_records=False``, source ids (system id, 1). The
        server sends on them and closes them in :meth:`close`.
    mission_server : mavlink_bridge.mission_protocol.MissionServer
        Gets the mission-protocol messages (``MISSION_SET_CURRENT`` excepted: the server
        handles it through ``vehicle.set_mission_current``). Its ``send`` callback must be this
        server's :meth:`route` (replies are addressed to the requester); build it with a
        late-bound ``send=lambda m: server.route(m)`` or use :func:`build_ground_station`. If
        its ``on_mission_changed`` is None, this server calls ``vehicle.mission_changed()``
        after each change of the store; otherwise that callback must do it (as
        :func:`build_ground_station` wires it, before the ``MISSION_ACK``).
    param_server : mavlink_bridge.param_protocol.ParamServer, optional
        Gets ``PARAM_*``; its ``broadcast`` callback should be :meth:`broadcast`. Without it
        parameter requests are ignored (counted).
    signing : SigningKey, bytes, (bytes, int) or dict, optional
        MAVLink 2 signing: one key for every link, or ``{link index or URL: key}``.
    rates : mapping, optional
        Default stream rates, ``{message name or id: Hz}`` (0 = off), over
        :data:`DEFAULT_RATES_HZ`.
    config : GroundStationConfig, optional
    unix_clock : callable
        Wall clock (s since 1970) for ``SYSTEM_TIME`` and the signing timestamps.
    logger : logging.Logger, optional

    Attributes
    ----------
    rejected : collections.Counter
        Messages refused or dropped for their content, by reason (``unsigned``,
        ``bad_signature``, ``replayed``, ``stale_timestamp``, ``command_nan``,
        ``command_out_of_range``, ``unsupported_command``, ``mode_not_supported``,
        ``manual_out_of_range``, ``rc_override_out_of_range``, ``data_stream_invalid``,
        ``setup_signing_refused``, ``handler_error``, ...).
    ignored : collections.Counter
        Messages not acted on although valid: ``not_for_us``, ``own_echo``,
        ``manual_not_in_manual_mode``, ``unhandled``, ``no_param_server``.
    """

    def __init__(self, vehicle, links: Sequence, mission_server, param_server=None,
                 signing=None, rates: Optional[Mapping] = None, *,
                 config: Optional[GroundStationConfig] = None,
                 unix_clock: Callable[[], float] = time.time,
                 logger: Optional[logging.Logger] = None):
        self.vehicle = vehicle
        self.mission_server = mission_server
        self.param_server = param_server
        self.config = config or GroundStationConfig()
        self._unix_clock = unix_clock
        self._log = logger or logging.getLogger(__name__)
        self.system_id = int(vehicle.system_id)
        self.component_id = int(self.config.component_id)
        self.rejected: collections.Counter = collections.Counter()
        self.ignored: collections.Counter = collections.Counter()
        self.commands_acked: collections.Counter = collections.Counter()
        """ACKs sent, by (command, result)."""
        self.telemetry_skipped: collections.Counter = collections.Counter()
        """Due telemetry not sent for lack of (finite) data, by message name."""
        self.send_errors: collections.Counter = collections.Counter()
        """Messages that could not be packed (a value out of the field's range), by type."""
        self.manual_inputs: collections.Counter = collections.Counter()
        """Manual inputs handed to the vehicle, by source (``manual_control``, ``rc_override``)."""
        self._default_intervals = self._resolve_rates(rates)
        link_list = list(links)
        if not link_list:
            raise ValueError("a ground-station server needs at least one link")
        keys = self._resolve_signing(signing, link_list)
        self._links: list[_LinkState] = []
        for index, link in enumerate(link_list):
            state = _LinkState(index, link, dict(self._default_intervals), {})
            key = keys.get(index)
            if key is not None:
                state.verifier = _SignatureVerifier(key, unix_clock)
                signing_state = link.mav.signing
                signing_state.secret_key = key.secret_key
                signing_state.link_id = key.link_id
                signing_state.sign_outgoing = True
                signing_state.timestamp = state.verifier.current_timestamp()
            self._links.append(state)
        self._peers: collections.OrderedDict = collections.OrderedDict()  # (sys, comp) -> link index
        self._gcs_heartbeats: collections.OrderedDict = collections.OrderedDict()
        self._gcs_seen = False
        self._gcs_lost = False
        self._manual_rudder = RUDDER_NEUTRAL
        self._manual_sheet = SHEET_NEUTRAL
        self._manual_last: Optional[float] = None
        self._manual_timed_out = False
        self._last_home = None
        self._statustext_id = 0
        self._closed = False
        major, minor, patch = _software_version()
        self._flight_sw_version = ((major << 24) | (minor << 16) | (patch << 8)
                                   | mavlink.FIRMWARE_VERSION_TYPE_DEV)
        self._uid = int.from_bytes(hashlib.sha256(
            f"ilos-sailboat autopilot system {self.system_id}".encode()).digest()[:8], "little")
        self._message_handlers = {
            "HEARTBEAT": self._on_heartbeat,
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "SET_MODE": self._on_set_mode,
            "MANUAL_CONTROL": self._on_manual_control,
            "RC_CHANNELS_OVERRIDE": self._on_rc_override,
            "REQUEST_DATA_STREAM": self._on_request_data_stream,
            "MISSION_SET_CURRENT": self._on_mission_set_current,
            "SETUP_SIGNING": self._on_setup_signing,
        }
        self._command_handlers = {
            MAV_CMD_NAV_LOITER_UNLIM: self._cmd_loiter_unlim,
            MAV_CMD_NAV_RETURN_TO_LAUNCH: self._cmd_return_to_launch,
            MAV_CMD_DO_SET_MODE: self._cmd_do_set_mode,
            MAV_CMD_DO_CHANGE_SPEED: self._cmd_do_change_speed,
            MAV_CMD_DO_SET_MISSION_CURRENT: self._cmd_set_mission_current,
            MAV_CMD_MISSION_START: self._cmd_mission_start,
            MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            MAV_CMD_GET_HOME_POSITION: self._cmd_get_home_position,
            MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_message_interval,
            MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_request_capabilities,
        }
        self._builders = {
            MSG_HEARTBEAT: self.heartbeat_message,
            MSG_SYS_STATUS: self._build_sys_status,
            MSG_SYSTEM_TIME: self._build_system_time,
            MSG_ATTITUDE: self._build_attitude,
            MSG_GLOBAL_POSITION_INT: self._build_global_position_int,
            MSG_SERVO_OUTPUT_RAW: self._build_servo_output_raw,
            MSG_MISSION_CURRENT: self._build_mission_current,
            MSG_NAV_CONTROLLER_OUTPUT: self._build_nav_controller_output,
            MSG_VFR_HUD: self._build_vfr_hud,
            MSG_WIND: self._build_wind,
            MSG_WIND_COV: self._build_wind_cov,
            MSG_HOME_POSITION: self._build_home_position,
            MSG_AUTOPILOT_VERSION: self.autopilot_version_message,
        }

    # -- construction helpers ------------------------------------------------------------------
    @staticmethod
    def _resolve_rates(rates: Optional[Mapping]) -> dict:
        by_name = {name: msg_id for msg_id, name in STREAM_NAMES.items()}
        hz = dict(DEFAULT_RATES_HZ)
        for key, value in (rates or {}).items():
            msg_id = by_name.get(key, key) if isinstance(key, str) else key
            if msg_id not in DEFAULT_RATES_HZ:
                raise ValueError(f"rates: {key!r} is not a telemetry stream; streams are "
                                 + ", ".join(sorted(by_name)))
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value >= 0.0):
                raise ValueError(f"rates[{key!r}] = {value!r}: a rate is a finite number of Hz >= 0")
            hz[msg_id] = float(value)
        return {msg_id: (1.0 / rate if rate > 0.0 else None) for msg_id, rate in hz.items()}

    @staticmethod
    def _resolve_signing(signing, links: list) -> dict:
        if signing is None:
            return {}
        if not isinstance(signing, Mapping):
            key = _normalise_key(signing, "signing")
            return {index: key for index in range(len(links))}
        keys = {}
        for where, value in signing.items():
            if isinstance(where, int) and not isinstance(where, bool):
                if not 0 <= where < len(links):
                    raise ValueError(f"signing: there is no link {where} ({len(links)} links)")
                index = where
            else:
                url = mlinks.parse_link_url(str(where)).url
                matches = [i for i, link in enumerate(links) if link.url == url]
                if not matches:
                    raise ValueError(f"signing: no link {where!r}; links: "
                                     + ", ".join(link.url for link in links))
                index = matches[0]
            keys[index] = _normalise_key(value, f"signing[{where!r}]")
        return keys

    # -- public --------------------------------------------------------------------------------
    @property
    def links(self) -> list:
        """The links served, in order (their index is the one :meth:`message_interval` takes)."""
        return [state.link for state in self._links]

    @property
    def gcs_lost(self) -> bool:
        """True once every ground station that sent heartbeats has been silent for
        ``gcs_timeout_s``; False before the first and after a reconnection."""
        return self._gcs_lost

    def filenos(self) -> list:
        """File descriptors of the links, to wait on with ``select``."""
        return [fd for fd in (state.link.fileno() for state in self._links) if fd is not None]

    def close(self) -> None:
        """Close every link (idempotent)."""
        if not self._closed:
            self._closed = True
            for state in self._links:
                state.link.close()

    def poll(self, now: float) -> None:
        """Receive on every link (no waiting), dispatch, then send what is due.

        Parameters
        ----------
        now : float
            Monotonic time, s (the autopilot loop's clock).
        """
        if self._closed:
            return
        for state in self._links:
            if state.link.closed:
                continue
            if state.verifier is not None:
                signing_state = state.link.mav.signing
                signing_state.timestamp = max(signing_state.timestamp,
                                              state.verifier.current_timestamp())
            for message in state.link.recv(max_items=self.config.max_messages_per_poll):
                self._dispatch(state, message, now)
        self.mission_server.update(now)
        if self.param_server is not None:
            for outgoing in self.param_server.poll(now):
                self.send_to(outgoing.destination, outgoing.message)
        self._check_gcs_presence(now)
        self._check_manual(now)
        self._check_home(now)
        self._send_due(now)

    def statustext(self, severity: int, text: str) -> None:
        """Send ``text`` as STATUSTEXT on every link, in chunks if it is longer than 50 bytes.

        Parameters
        ----------
        severity : int
            ``MAV_SEVERITY``, 0 (emergency) to 7 (debug).
        text : str
        """
        if isinstance(severity, bool) or not isinstance(severity, int) or not 0 <= severity <= 7:
            raise ValueError(f"STATUSTEXT severity must be 0-7, got {severity!r}")
        chunks = split_statustext(str(text), self.config.statustext_max_chunks)
        if len(chunks) == 1:
            chunk_id = 0
        else:
            self._statustext_id = self._statustext_id % UINT16_MAX + 1   # 1..65535
            chunk_id = self._statustext_id
        for seq, chunk in enumerate(chunks):
            self._send_all(mavlink.MAVLink_statustext_message(severity, chunk, chunk_id, seq))

    def mission_item_reached(self, seq: int) -> None:
        """Broadcast MISSION_ITEM_REACHED for mission item ``seq`` (0-65535)."""
        if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= UINT16_MAX:
            raise ValueError(f"mission item sequence must be 0-65535, got {seq!r}")
        self._send_all(mavlink.MAVLink_mission_item_reached_message(seq))

    def route(self, message) -> None:
        """Send a message where its target is: to the link its ``target_system`` (and
        component) was last heard on, or to every link when it has no target, targets 0 or
        an unknown peer. The mission server's ``send`` callback."""
        target_system = int(getattr(message, "target_system", 0) or 0)
        if target_system == 0:
            self._send_all(message)
            return
        target = (target_system, int(getattr(message, "target_component", 0) or 0))
        index = self._peers.get(target)
        if index is None:
            indices = {i for (system, _), i in self._peers.items() if system == target_system}
            if not indices:
                self._send_all(message)
                return
        else:
            indices = {index}
        for i in sorted(indices):
            self._send(self._links[i], message)

    def send_to(self, peer: tuple, message) -> None:
        """Send a message to ``peer`` (system, component) on the link it was heard on (every
        link if unknown). The way :class:`ParamServer` replies are delivered."""
        index = self._peers.get((int(peer[0]), int(peer[1])))
        if index is None:
            self._send_all(message)
        else:
            self._send(self._links[index], message)

    def broadcast(self, message, exclude: Optional[tuple] = None) -> None:
        """Send a message to every ground station except ``exclude`` (which got its own copy):
        on every link other than ``exclude``'s, and on that one too if other peers use it. The
        parameter server's ``broadcast`` callback."""
        skip = None
        if exclude is not None:
            index = self._peers.get((int(exclude[0]), int(exclude[1])))
            if index is not None and not any(
                    i == index and peer != tuple(exclude) for peer, i in self._peers.items()):
                skip = index
        for state in self._links:
            if state.index != skip:
                self._send(state, message)

    def message_interval(self, link_index: int, message_id: int) -> Optional[float]:
        """The stream interval of ``message_id`` on link ``link_index``, s (None if off)."""
        if message_id == MSG_HEARTBEAT:
            return self.config.heartbeat_period_s
        return self._links[link_index].intervals.get(message_id)

    def stats(self) -> dict:
        """Counters for logs and tests: rejected, ignored, ACKs, link counters."""
        return {
            "rejected": dict(self.rejected),
            "ignored": dict(self.ignored),
            "commands_acked": {f"{c}:{r}": n for (c, r), n in self.commands_acked.items()},
            "telemetry_skipped": dict(self.telemetry_skipped),
            "manual_inputs": dict(self.manual_inputs),
            "send_errors": dict(self.send_errors),
            "gcs_lost": self._gcs_lost,
            "links": [{"url": s.link.url, "signed": s.verifier is not None,
                       **s.link.counters.as_dict()} for s in self._links],
        }

    # -- sending -------------------------------------------------------------------------------
    def _send(self, state: _LinkState, message) -> bool:
        if state.link.closed:
            return False
        try:
            return state.link.send(message)
        except (struct.error, OverflowError, TypeError, ValueError) as exc:
            # A field the wire format cannot carry (e.g. a finite value beyond float32): the
            # message is dropped, the loop goes on. Logged once per message type.
            mtype = message.get_type()
            if not self.send_errors[mtype]:
                self._log.error("cannot pack %s: %s (dropped; counted in send_errors)", mtype, exc)
            self.send_errors[mtype] += 1
            return False

    def _send_all(self, message) -> None:
        for state in self._links:
            self._send(state, message)

    def _ack(self, ctx: _Context, command: int, result: int) -> None:
        self.commands_acked[(command, result)] += 1
        self._send(ctx.link_state, mavlink.MAVLink_command_ack_message(
            command=command, result=result, progress=0, result_param2=0,
            target_system=ctx.sender[0], target_component=ctx.sender[1]))

    # -- receiving -----------------------------------------------------------------------------
    def _dispatch(self, state: _LinkState, message, now: float) -> None:
        if state.verifier is not None:
            reason = state.verifier.check(message)
            if reason is not None:
                self.rejected[reason] += 1
                return
        sender = (message.get_srcSystem(), message.get_srcComponent())
        if sender == (self.system_id, self.component_id):
            self.ignored["own_echo"] += 1
            return
        self._remember_peer(sender, state.index)
        ctx = _Context(state, sender, now)
        mtype = message.get_type()
        try:
            handler = self._message_handlers.get(mtype)
            if handler is not None:
                handler(message, ctx)
            elif mtype in _MISSION_TYPES:
                self._on_mission_message(message, ctx)
            elif mtype in _PARAM_TYPES:
                self._on_param_message(message, ctx)
            else:
                self.ignored["unhandled"] += 1
        except Exception:   # one bad message (or a bug) must not stop the autopilot loop
            self.rejected["handler_error"] += 1
            self._log.exception("error handling %s from %s on %s", mtype, sender, state.link.url)

    def _remember_peer(self, sender: tuple, index: int) -> None:
        self._peers[sender] = index
        self._peers.move_to_end(sender)
        while len(self._peers) > MAX_PEERS:
            self._peers.popitem(last=False)

    def _for_us(self, target_system, target_component=0) -> bool:
        return (int(target_system) in (0, self.system_id)
                and int(target_component) in (0, self.component_id))

    def _on_heartbeat(self, message, ctx: _Context) -> None:
        if message.type != MAV_TYPE_GCS:
            return
        key = (ctx.link_state.index,) + ctx.sender
        self._gcs_heartbeats[key] = ctx.now
        self._gcs_heartbeats.move_to_end(key)
        while len(self._gcs_heartbeats) > MAX_GCS_TRACKED:
            self._gcs_heartbeats.popitem(last=False)
        self._gcs_seen = True
        self._check_gcs_presence(ctx.now)

    def _on_setup_signing(self, message, ctx: _Context) -> None:
        self.rejected["setup_signing_refused"] += 1
        self._log.warning("SETUP_SIGNING from %s refused: signing keys come from the key file",
                          ctx.sender)

    def _on_mission_message(self, message, ctx: _Context) -> None:
        before = self.mission_server.store.items
        consumed = self.mission_server.handle_message(message, ctx.now, ctx.sender)
        if not consumed:
            self.ignored["not_for_us"] += 1
            return
        # Without an on_mission_changed callback (which runs before the MISSION_ACK), the vehicle
        # is told here, right after the store was replaced (a new items tuple).
        if (self.mission_server.on_mission_changed is None
                and self.mission_server.store.items is not before):
            self._call_vehicle("mission_changed")

    def _on_param_message(self, message, ctx: _Context) -> None:
        if self.param_server is None:
            self.ignored["no_param_server"] += 1
            return
        for outgoing in self.param_server.handle_message(message, ctx.now, ctx.sender):
            self.send_to(outgoing.destination, outgoing.message)

    def _on_mission_set_current(self, message, ctx: _Context) -> None:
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

    # -- vehicle calls -------------------------------------------------------------------------
    def _call_vehicle(self, name: str, *args):
        """Call a vehicle method; an exception is logged and returned as None."""
        try:
            return getattr(self.vehicle, name)(*args)
        except Exception:
            self.rejected["vehicle_error"] += 1
            self._log.exception("vehicle.%s%r failed", name, args)
            return None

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

    # -- commands ------------------------------------------------------------------------------
    def _on_command_long(self, message, ctx: _Context) -> None:
        params = (message.param1, message.param2, message.param3, message.param4,
                  message.param5, message.param6, message.param7)
        self._run_command(message, params, ctx)

    def _on_command_int(self, message, ctx: _Context) -> None:
        params = (message.param1, message.param2, message.param3, message.param4,
                  float(message.x), float(message.y), message.z)
        self._run_command(message, params, ctx)

    def _run_command(self, message, params: tuple, ctx: _Context) -> None:
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        command = int(message.command)
        handler = self._command_handlers.get(command)
        follow_up = None
        if handler is None:
            result = MAV_RESULT_UNSUPPORTED
            self.rejected["unsupported_command"] += 1
        else:
            try:
                outcome = handler(params, ctx)
            except _Refused as refusal:
                outcome = refusal.result
                self.rejected[refusal.reason] += 1
            if isinstance(outcome, tuple):
                result, follow_up = outcome
            else:
                result = outcome
        self._ack(ctx, command, result)
        if follow_up is not None and result == MAV_RESULT_ACCEPTED:
            follow_up()

    def _request_mode(self, mode: Mode) -> int:
        return self._vehicle_result("request_mode", mode)

    def _cmd_do_set_mode(self, params: tuple, ctx: _Context) -> int:
        if math.isnan(float(params[0])) or math.isnan(float(params[1])):
            raise _Refused(MAV_RESULT_DENIED, "command_nan")
        mode = decode_set_mode(params[0], params[1], params[2])
        if mode is None:
            raise _Refused(MAV_RESULT_DENIED, "mode_not_supported")
        return self._request_mode(mode)

    def _on_set_mode(self, message, ctx: _Context) -> None:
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

    def _cmd_return_to_launch(self, params: tuple, ctx: _Context) -> int:
        return self._request_mode(Mode.RTL)

    def _cmd_loiter_unlim(self, params: tuple, ctx: _Context) -> int:
        if not (_is_unset(params[4]) and _is_unset(params[5])):
            # A loiter point other than "here" cannot be handed to the vehicle.
            raise _Refused(MAV_RESULT_DENIED, "loiter_position_not_supported")
        return self._request_mode(Mode.LOITER)

    def _cmd_arm_disarm(self, params: tuple, ctx: _Context) -> int:
        arm = _integer_param(params[0], 0, 1)
        force_param = float(params[1])
        force = math.isfinite(force_param) and force_param == ARM_FORCE_MAGIC
        return self._vehicle_result("request_arm", bool(arm), force)

    def _mission_count(self) -> int:
        return len(self.mission_server.store.items)

    def _cmd_mission_start(self, params: tuple, ctx: _Context) -> int:
        first = _integer_param(params[0], 0, UINT16_MAX)
        last = _integer_param(params[1], 0, UINT16_MAX)
        count = self._mission_count()
        if count and (first >= count or last >= count or (last and last < first)):
            raise _Refused(MAV_RESULT_DENIED, "command_out_of_range")
        return self._vehicle_result("start_mission", first, last)

    def _cmd_set_mission_current(self, params: tuple, ctx: _Context):
        seq = _integer_param(params[0], -1, UINT16_MAX)
        if seq == -1:
            return MAV_RESULT_ACCEPTED   # "-1: the current item" (reset without a change)
        if seq >= self._mission_count():
            raise _Refused(MAV_RESULT_DENIED, "command_out_of_range")
        if self._call_vehicle("set_mission_current", seq) is not True:
            return MAV_RESULT_FAILED
        return MAV_RESULT_ACCEPTED, lambda: self._send_all(
            self.mission_server.mission_current_message())

    def _cmd_do_change_speed(self, params: tuple, ctx: _Context) -> int:
        _integer_param(params[0], 0, 1)   # 0 airspeed, 1 ground speed: both mean boat speed
        speed = float(params[1])
        if math.isnan(speed):
            raise _Refused(MAV_RESULT_DENIED, "command_nan")
        if speed == -1.0:
            return MAV_RESULT_ACCEPTED    # "no change"
        if speed == -2.0:
            return self._vehicle_result("set_speed", None)   # back to the default speed
        if not (math.isfinite(speed) and 0.0 < speed <= self.config.max_set_speed_mps):
            raise _Refused(MAV_RESULT_DENIED, "command_out_of_range")
        return self._vehicle_result("set_speed", speed)

    def _response_links(self, response_target, ctx: _Context) -> list:
        target = float(response_target)
        if math.isnan(target) or target in (0.0, 1.0):
            return [ctx.link_state]
        if target == 2.0:
            return list(self._links)
        raise _Refused(MAV_RESULT_DENIED, "command_out_of_range")

    def _reply_with(self, messages: list, states: list):
        def send():
            for state in states:
                for message in messages:
                    self._send(state, message)
        return send

    def _cmd_request_message(self, params: tuple, ctx: _Context):
        msg_id = _integer_param(params[0], 0, MESSAGE_ID_MAX)
        states = self._response_links(params[6], ctx)
        if msg_id == MSG_MESSAGE_INTERVAL:
            asked = _integer_param(params[1], 0, UINT16_MAX)   # MESSAGE_INTERVAL.message_id
            messages = [self._message_interval_message(ctx.link_state, asked)]
        else:
            builder = self._builders.get(msg_id)
            if builder is None:
                raise _Refused(MAV_RESULT_DENIED, "message_not_available")
            built = builder()
            messages = [] if built is None else built if isinstance(built, list) else [built]
            if not messages:
                return MAV_RESULT_TEMPORARILY_REJECTED
        return MAV_RESULT_ACCEPTED, self._reply_with(messages, states)

    def _cmd_request_capabilities(self, params: tuple, ctx: _Context):
        _integer_param(params[0], 1, 1)
        return MAV_RESULT_ACCEPTED, self._reply_with([self.autopilot_version_message()],
                                                     [ctx.link_state])

    def _cmd_get_home_position(self, params: tuple, ctx: _Context):
        home = self._build_home_position()
        if not home:
            return MAV_RESULT_TEMPORARILY_REJECTED
        return MAV_RESULT_ACCEPTED, self._reply_with(home, [ctx.link_state])

    def _message_interval_message(self, state: _LinkState, msg_id: int):
        if msg_id == MSG_HEARTBEAT:
            interval_us = int(round(self.config.heartbeat_period_s * 1e6))
        elif msg_id in state.intervals:
            interval = state.intervals[msg_id]
            interval_us = -1 if interval is None else int(round(interval * 1e6))
        else:
            interval_us = 0   # "not available"
        return mavlink.MAVLink_message_interval_message(msg_id, interval_us)

    def _cmd_get_message_interval(self, params: tuple, ctx: _Context):
        msg_id = _integer_param(params[0], 0, UINT16_MAX)   # MESSAGE_INTERVAL.message_id
        return MAV_RESULT_ACCEPTED, self._reply_with(
            [self._message_interval_message(ctx.link_state, msg_id)], [ctx.link_state])

    def _cmd_set_message_interval(self, params: tuple, ctx: _Context) -> int:
        msg_id = _integer_param(params[0], 0, MESSAGE_ID_MAX)
        interval_us = float(params[1])
        if math.isnan(interval_us):
            raise _Refused(MAV_RESULT_DENIED, "command_nan")
        if msg_id not in DEFAULT_RATES_HZ:
            # The heartbeat stays at its fixed rate; other messages are not streamed here.
            raise _Refused(MAV_RESULT_DENIED, "message_not_streamable")
        state = ctx.link_state
        if interval_us == -1.0:
            state.intervals[msg_id] = None
        elif interval_us == 0.0:
            state.intervals[msg_id] = self._default_intervals[msg_id]
        elif math.isfinite(interval_us) and 0.0 < interval_us <= INT32_MAX:
            state.intervals[msg_id] = max(self.config.min_interval_s, interval_us * 1e-6)
        else:
            raise _Refused(MAV_RESULT_DENIED, "command_out_of_range")
        state.next_due.pop(msg_id, None)   # the new schedule starts now
        return MAV_RESULT_ACCEPTED

    # -- streams requested the old way ---------------------------------------------------------
    def _on_request_data_stream(self, message, ctx: _Context) -> None:
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        group = DATA_STREAM_GROUPS.get(int(message.req_stream_id))
        start_stop = int(message.start_stop)
        if group is None or start_stop not in (0, 1):
            self.rejected["data_stream_invalid"] += 1
            return
        rate_hz = min(float(message.req_message_rate), self.config.max_stream_rate_hz)
        interval = None if start_stop == 0 or rate_hz <= 0.0 else max(
            self.config.min_interval_s, 1.0 / rate_hz)
        state = ctx.link_state
        for msg_id in group:
            state.intervals[msg_id] = interval
            state.next_due.pop(msg_id, None)

    # -- manual input --------------------------------------------------------------------------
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

    def _on_manual_control(self, message, ctx: _Context) -> None:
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

    def _on_rc_override(self, message, ctx: _Context) -> None:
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

    # -- ground-station presence ---------------------------------------------------------------
    def _check_gcs_presence(self, now: float) -> None:
        if not self._gcs_seen:
            return
        timeout = self.config.gcs_timeout_s
        alive = any(now - heard <= timeout for heard in self._gcs_heartbeats.values())
        if not alive and not self._gcs_lost:
            self._gcs_lost = True
            self._log.warning("ground station lost (no GCS heartbeat for %.1f s)", timeout)
            self.statustext(MAV_SEVERITY_WARNING, "GCS lost, continuing mission")
        elif alive and self._gcs_lost:
            self._gcs_lost = False
            self.statustext(MAV_SEVERITY_INFO, "GCS connected")

    # -- home ----------------------------------------------------------------------------------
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

    # -- telemetry schedule --------------------------------------------------------------------
    @staticmethod
    def _next_due(due: Optional[float], now: float, interval: float) -> float:
        if due is None or now - due >= interval:
            return now + interval       # first time, or after a stall: restart, no burst
        return due + interval

    def _send_due(self, now: float) -> None:
        built: dict = {}
        for state in self._links:
            if state.link.closed or not state.link.has_peer:
                continue
            if state.next_heartbeat is None or now >= state.next_heartbeat:
                state.next_heartbeat = self._next_due(state.next_heartbeat, now,
                                                      self.config.heartbeat_period_s)
                self._send(state, self.heartbeat_message())
            for msg_id, interval in state.intervals.items():
                if interval is None:
                    continue
                due = state.next_due.get(msg_id)
                if due is not None and now < due:
                    continue
                state.next_due[msg_id] = self._next_due(due, now, interval)
                if msg_id not in built:
                    built[msg_id] = self._build_stream(msg_id)
                for message in built[msg_id]:
                    self._send(state, message)

    def _build_stream(self, msg_id: int) -> list:
        try:
            result = self._builders[msg_id]()
        except Exception:
            self._log.exception("building %s failed", STREAM_NAMES.get(msg_id, msg_id))
            result = None
        messages = [] if result is None else result if isinstance(result, list) else [result]
        if not messages:
            self.telemetry_skipped[STREAM_NAMES.get(msg_id, str(msg_id))] += 1
        return messages

    # -- message builders ----------------------------------------------------------------------
    def _time_boot_ms(self) -> int:
        boot = self.vehicle.boot_time_s()
        return int(boot * 1000.0) & 0xFFFFFFFF if _finite(boot) and boot >= 0.0 else 0

    def _time_boot_us(self) -> int:
        boot = self.vehicle.boot_time_s()
        return int(boot * 1e6) if _finite(boot) and boot >= 0.0 else 0

    def heartbeat_message(self):
        """The HEARTBEAT for the vehicle's current mode, arming and failsafe state."""
        mode = self._vehicle_mode()
        armed = bool(self.vehicle.armed)
        base_mode = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if mode in MANUAL_INPUT_MODES:
            base_mode |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if mode in AUTOPILOT_MODES:
            base_mode |= MAV_MODE_FLAG_GUIDED_ENABLED
        if armed and mode != Mode.INITIALISING:
            base_mode |= MAV_MODE_FLAG_SAFETY_ARMED
        if self.vehicle.failsafe:
            status = mavlink.MAV_STATE_CRITICAL
        elif mode == Mode.INITIALISING:
            status = mavlink.MAV_STATE_BOOT
        elif not armed or mode == Mode.HOLD:
            status = mavlink.MAV_STATE_STANDBY
        else:
            status = mavlink.MAV_STATE_ACTIVE
        return mavlink.MAVLink_heartbeat_message(
            type=MAV_TYPE_SURFACE_BOAT, autopilot=MAV_AUTOPILOT_ARDUPILOTMEGA, base_mode=base_mode,
            custom_mode=mode & 0xFFFFFFFF, system_status=status, mavlink_version=3)

    def capabilities(self) -> int:
        """``MAV_PROTOCOL_CAPABILITY`` bits that are true of this server."""
        bits = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT     # MISSION_ITEM accepted
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
        if self.param_server is not None:
            bits |= (mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                     | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)
        return bits

    def autopilot_version_message(self):
        """AUTOPILOT_VERSION: capabilities, this package's version (DEV type), a stable uid."""
        return mavlink.MAVLink_autopilot_version_message(
            capabilities=self.capabilities(), flight_sw_version=self._flight_sw_version,
            middleware_sw_version=0, os_sw_version=0, board_version=0,
            flight_custom_version=[0] * 8, middleware_custom_version=[0] * 8,
            os_custom_version=[0] * 8, vendor_id=0, product_id=0, uid=self._uid)

    def _build_sys_status(self):
        try:
            health = self.vehicle.sensor_health()
        except Exception:
            self._log.exception("vehicle.sensor_health() failed")
            health = {}
        failsafe = self.vehicle.failsafe
        present = enabled = healthy = 0
        for name, bits in SENSOR_BITS.items():
            entry = health.get(name) if isinstance(health, Mapping) else None
            if not (isinstance(entry, tuple) and len(entry) == 2):
                continue
            if entry[0]:
                present |= bits
                enabled |= bits
                if entry[1]:
                    healthy |= bits
        present |= CONTROL_BITS
        if self._vehicle_mode() in AUTOPILOT_MODES:
            enabled |= CONTROL_BITS
        healthy |= CONTROL_BITS
        if failsafe:
            healthy &= ~(FAILSAFE_BITS.get(str(failsafe), 0) | CONTROL_BITS)
        # No geofence (not present, not enabled), so never breached: its health bit is set, as
        # ArduPilot sets it whenever the fence has not failed. MAVProxy's fence module reads a
        # clear bit as "fence breach" (docs/real-clients.md).
        healthy |= mavlink.MAV_SYS_STATUS_GEOFENCE
        good = sum(s.link.counters.packets_received for s in self._links)
        bad = sum(s.link.counters.bad_packets for s in self._links)
        drop_rate = _clamp_int(10000.0 * bad / (good + bad), 0, 10000) if good + bad else 0
        return mavlink.MAVLink_sys_status_message(
            onboard_control_sensors_present=present, onboard_control_sensors_enabled=enabled,
            onboard_control_sensors_health=healthy, load=0, voltage_battery=UINT16_MAX,
            current_battery=-1, battery_remaining=-1, drop_rate_comm=drop_rate,
            errors_comm=bad & 0xFFFF, errors_count1=0, errors_count2=0, errors_count3=0,
            errors_count4=0)

    def _build_system_time(self):
        unix = self._unix_clock()
        return mavlink.MAVLink_system_time_message(
            time_unix_usec=max(0, int(unix * 1e6)) if _finite(unix) else 0,
            time_boot_ms=self._time_boot_ms())

    def _build_attitude(self):
        nav = self.vehicle.nav
        if nav is None or not _finite(nav.heel, nav.heading, nav.roll_rate, nav.yaw_rate):
            return None
        yaw = wrap_pi(nav.heading)
        return mavlink.MAVLink_attitude_message(
            time_boot_ms=self._time_boot_ms(), roll=nav.heel, pitch=0.0, yaw=yaw,
            rollspeed=nav.roll_rate, pitchspeed=0.0, yawspeed=nav.yaw_rate)

    def _build_global_position_int(self):
        nav, home = self.vehicle.nav, self.vehicle.home
        if nav is None or home is None:
            return None
        if not _finite(nav.north, nav.east, nav.sog, nav.cog, nav.heading, home[0], home[1]):
            return None
        lat, lon = ned_to_geodetic(nav.north, nav.east, home[0], home[1])
        if not (_finite(lat, lon) and -90.0 <= lat <= 90.0):
            return None
        return mavlink.MAVLink_global_position_int_message(
            time_boot_ms=self._time_boot_ms(), lat=_clamp_int(lat * 1e7, -900000000, 900000000),
            lon=_clamp_int(lon * 1e7, -1800000000, 1800000000), alt=0, relative_alt=0,
            vx=_clamp_int(100.0 * nav.sog * math.cos(nav.cog), -32768, 32767),
            vy=_clamp_int(100.0 * nav.sog * math.sin(nav.cog), -32768, 32767), vz=0,
            hdg=int(round(_deg360(nav.heading) * 100.0)) % 36000)

    def _build_vfr_hud(self):
        nav, output = self.vehicle.nav, self.vehicle.output
        if nav is None or not _finite(nav.surge, nav.sog, nav.heading):
            return None
        throttle = 0
        if output is not None and _finite(output.sheet):
            throttle = _clamp_int(100.0 * output.sheet / self.config.sheet_max_rad, 0, 100)
        return mavlink.MAVLink_vfr_hud_message(
            airspeed=nav.surge, groundspeed=nav.sog, heading=_int_deg360(nav.heading),
            throttle=throttle, alt=0.0, climb=0.0)

    def _build_servo_output_raw(self):
        output = self.vehicle.output
        if output is None or not _finite(output.rudder, output.sheet):
            return None
        return mavlink.MAVLink_servo_output_raw_message(
            time_usec=self._time_boot_us() & 0xFFFFFFFF, port=0,
            servo1_raw=rudder_to_pwm(output.rudder, self.config.rudder_limit_rad), servo2_raw=0,
            servo3_raw=sheet_to_pwm(output.sheet, self.config.sheet_max_rad), servo4_raw=0,
            servo5_raw=0, servo6_raw=0, servo7_raw=0, servo8_raw=0)

    def _build_nav_controller_output(self):
        guidance = self.vehicle.guidance
        if guidance is None or self._vehicle_mode() not in AUTOPILOT_MODES:
            return None
        if not _finite(guidance.heading_ref, guidance.bearing_to_target,
                       guidance.distance_to_target, guidance.cross_track_error):
            return None
        nav = self.vehicle.nav
        speed_error = 0.0
        if nav is not None and _finite(guidance.speed_ref, nav.surge):
            speed_error = guidance.speed_ref - nav.surge
        return mavlink.MAVLink_nav_controller_output_message(
            nav_roll=0.0, nav_pitch=0.0, nav_bearing=_int_deg360(guidance.heading_ref),
            target_bearing=_int_deg360(guidance.bearing_to_target),
            wp_dist=_clamp_int(guidance.distance_to_target, 0, UINT16_MAX), alt_error=0.0,
            aspd_error=speed_error, xtrack_error=guidance.cross_track_error)

    def _build_mission_current(self):
        return self.mission_server.mission_current_message()

    def _build_wind(self):
        nav = self.vehicle.nav
        if nav is None:
            return None
        messages = []
        if _finite(nav.true_wind_from, nav.true_wind_speed):
            messages.append(mavlink.MAVLink_wind_message(
                direction=_deg360(nav.true_wind_from), speed=nav.true_wind_speed, speed_z=0.0))
        if _finite(nav.apparent_wind_speed, nav.apparent_wind_angle):
            boot_ms = self._time_boot_ms()
            angle = wrap_pi(nav.apparent_wind_angle)
            messages.append(mavlink.MAVLink_named_value_float_message(
                boot_ms, b"AppWndSpd", nav.apparent_wind_speed))
            messages.append(mavlink.MAVLink_named_value_float_message(
                boot_ms, b"AppWndDir", math.degrees(angle)))
        return messages

    def _build_wind_cov(self):
        nav = self.vehicle.nav
        if nav is None or not _finite(nav.true_wind_from, nav.true_wind_speed):
            return None
        # Velocity components point where the wind goes: toward = from + pi.
        wind_north = -nav.true_wind_speed * math.cos(nav.true_wind_from)
        wind_east = -nav.true_wind_speed * math.sin(nav.true_wind_from)
        return mavlink.MAVLink_wind_cov_message(
            time_usec=self._time_boot_us(), wind_x=wind_north, wind_y=wind_east,
            wind_z=math.nan, var_horiz=math.nan, var_vert=math.nan, wind_alt=math.nan,
            horiz_accuracy=0.0, vert_accuracy=0.0)

    def _build_home_position(self):
        home = self.vehicle.home
        if home is None or not _finite(home[0], home[1]) or not -90.0 <= home[0] <= 90.0:
            return None
        return [mavlink.MAVLink_home_position_message(
            latitude=_clamp_int(home[0] * 1e7, -900000000, 900000000),
            longitude=_clamp_int(home[1] * 1e7, -1800000000, 1800000000), altitude=0,
            x=0.0, y=0.0, z=0.0, q=[1.0, 0.0, 0.0, 0.0], approach_x=0.0, approach_y=0.0,
            approach_z=0.0, time_usec=self._time_boot_us())]


# ---------------------------------------------------------------------------------------------
# Assembly for the autopilot process
# ---------------------------------------------------------------------------------------------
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
        on_mission_changed=lambda items, current: server[0]._call_vehicle("mission_changed"))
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


__all__ = [
    "CONTROL_BITS",
    "DATA_STREAM_GROUPS",
    "DEFAULT_RATES_HZ",
    "GroundStationConfig",
    "GroundStationServer",
    "SENSOR_BITS",
    "SigningKey",
    "build_ground_station",
    "key_from_passphrase",
    "load_signing_key",
    "pwm_to_rudder_norm",
    "pwm_to_sheet_norm",
    "rudder_to_pwm",
    "sheet_to_pwm",
    "signing_timestamp",
    "split_statustext",
]
