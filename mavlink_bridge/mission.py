"""The mission model: mission items, their validation, and the persistent mission store.

A mission is a list of :class:`MissionItem`, one per MAVLink mission item, kept as close to the
``MISSION_ITEM_INT`` message as possible (so an upload followed by a download returns exactly
what was sent). By default sequence 0 is the first mission item, as the common mission protocol
defines; with ``MissionStore(home_item=True)`` (the autopilot's) item 0 is home, ArduPilot's
convention (``docs/ground-station.md``).

What a sailboat does with the supported items (the autopilot's guidance reads them):

| command | number | used fields | meaning on this boat |
| --- | --- | --- | --- |
| ``NAV_WAYPOINT`` | 16 | param1 hold time (s), param2 acceptance radius (m, 0 = default), x, y | sail to the point |
| ``NAV_LOITER_UNLIM`` | 17 | param3 radius (m, 0 = default; the sign, the direction, is ignored), x, y | keep within the radius of the point |
| ``NAV_LOITER_TIME`` | 19 | param1 time (s, >= 0), param3 radius (m, 0 = default), x, y | sail to the point, loiter about it for the time, go on |
| ``NAV_RETURN_TO_LAUNCH`` | 20 | none | sail home |
| ``DO_JUMP`` | 177 | param1 target seq, param2 repeat count (-1 forever) | jump back to the target that many times |
| ``DO_CHANGE_SPEED`` | 178 | param1 speed type (0 or 1, treated alike), param2 speed (m/s; -1 no change, -2 default) | set the speed reference u_d* |

Frames: every global frame (0, 3, 5, 6, 10, 11) is accepted and treated alike, x and y being the
WGS-84 latitude and longitude in degrees * 1e7 and the altitude z ignored (a boat sails on the
surface); the non-positional commands (20, 178) are also accepted in ``MAV_FRAME_MISSION`` (2),
as ArduPilot accepts them and QGroundControl writes them. Anything else is refused with the
precise ``MAV_MISSION_RESULT`` (see :func:`validate_item`).

This module has no dependency beyond the standard library; the numbers below are those of
MAVLink's ``common.xml``.
"""
from __future__ import annotations

import json
import logging
import math
import os
import threading
from dataclasses import asdict, dataclass, fields, replace
from typing import Iterable, Optional, Sequence

from navlib.persistence import atomic_write_text, set_aside
from .dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_LOITER_TIME, MAV_CMD_DO_JUMP, MAV_FRAME_GLOBAL, MAV_FRAME_MISSION,
    MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_INT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT, MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, MAV_MISSION_TYPE_MISSION,
    MAV_MISSION_TYPE_FENCE, MAV_MISSION_TYPE_RALLY, MAV_MISSION_TYPE_ALL,
    MAV_MISSION_ACCEPTED, MAV_MISSION_ERROR, MAV_MISSION_UNSUPPORTED_FRAME,
    MAV_MISSION_UNSUPPORTED, MAV_MISSION_NO_SPACE, MAV_MISSION_INVALID,
    MAV_MISSION_INVALID_PARAM1, MAV_MISSION_INVALID_PARAM2, MAV_MISSION_INVALID_PARAM3,
    MAV_MISSION_INVALID_PARAM4, MAV_MISSION_INVALID_PARAM5_X, MAV_MISSION_INVALID_PARAM6_Y,
    MAV_MISSION_INVALID_PARAM7, MAV_MISSION_INVALID_SEQUENCE, MAV_MISSION_DENIED,
    MAV_MISSION_OPERATION_CANCELLED)


#: ``MAV_MISSION_RESULT`` value -> enum name, for messages and exceptions.
MISSION_RESULT_NAMES = {
    MAV_MISSION_ACCEPTED: "MAV_MISSION_ACCEPTED",
    MAV_MISSION_ERROR: "MAV_MISSION_ERROR",
    MAV_MISSION_UNSUPPORTED_FRAME: "MAV_MISSION_UNSUPPORTED_FRAME",
    MAV_MISSION_UNSUPPORTED: "MAV_MISSION_UNSUPPORTED",
    MAV_MISSION_NO_SPACE: "MAV_MISSION_NO_SPACE",
    MAV_MISSION_INVALID: "MAV_MISSION_INVALID",
    MAV_MISSION_INVALID_PARAM1: "MAV_MISSION_INVALID_PARAM1",
    MAV_MISSION_INVALID_PARAM2: "MAV_MISSION_INVALID_PARAM2",
    MAV_MISSION_INVALID_PARAM3: "MAV_MISSION_INVALID_PARAM3",
    MAV_MISSION_INVALID_PARAM4: "MAV_MISSION_INVALID_PARAM4",
    MAV_MISSION_INVALID_PARAM5_X: "MAV_MISSION_INVALID_PARAM5_X",
    MAV_MISSION_INVALID_PARAM6_Y: "MAV_MISSION_INVALID_PARAM6_Y",
    MAV_MISSION_INVALID_PARAM7: "MAV_MISSION_INVALID_PARAM7",
    MAV_MISSION_INVALID_SEQUENCE: "MAV_MISSION_INVALID_SEQUENCE",
    MAV_MISSION_DENIED: "MAV_MISSION_DENIED",
    MAV_MISSION_OPERATION_CANCELLED: "MAV_MISSION_OPERATION_CANCELLED",
}


def mission_result_name(result: int) -> str:
    """The ``MAV_MISSION_RESULT`` enum name of ``result`` (``"MAV_MISSION_RESULT(n)"`` if
    unknown)."""
    return MISSION_RESULT_NAMES.get(result, f"MAV_MISSION_RESULT({result})")


#: Frames whose x, y are latitude and longitude (deg * 1e7 in MISSION_ITEM_INT); treated alike.
GLOBAL_FRAMES = frozenset({
    MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_FRAME_GLOBAL_TERRAIN_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
#: Commands whose x, y are a position (validated as latitude and longitude).
POSITIONAL_COMMANDS = frozenset({MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM,
                                 MAV_CMD_NAV_LOITER_TIME})
#: Commands without a position: accepted in a global frame or in MAV_FRAME_MISSION.
NON_POSITIONAL_COMMANDS = frozenset({MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_DO_CHANGE_SPEED,
                                     MAV_CMD_DO_JUMP})
SUPPORTED_COMMANDS = POSITIONAL_COMMANDS | NON_POSITIONAL_COMMANDS

#: DO_CHANGE_SPEED param1 values accepted: 0 airspeed, 1 ground speed (both are the boat's set
#: speed through the path, u_d*); 2 and 3 (climb, descent speed) mean nothing on a boat.
SPEED_TYPES = frozenset({0.0, 1.0})
#: DO_CHANGE_SPEED param2 special values: -1 no change, -2 return to the default speed.
SPEED_NO_CHANGE = -1.0
SPEED_DEFAULT = -2.0

LATITUDE_E7_LIMIT = 900_000_000      # |lat| <= 90 deg
LONGITUDE_E7_LIMIT = 1_800_000_000   # |lon| <= 180 deg
INT32_MIN, INT32_MAX = -2**31, 2**31 - 1
UINT16_MAX = 65535                   # MISSION_COUNT.count is a uint16


class MissionItemError(ValueError):
    """An item (or a request) the mission protocol refuses.

    Attributes
    ----------
    result : int
        The ``MAV_MISSION_RESULT`` to answer with.
    result_name : str
        Its enum name.
    """

    def __init__(self, result: int, reason: str):
        self.result = int(result)
        self.result_name = mission_result_name(self.result)
        self.reason = reason
        super().__init__(f"{reason} ({self.result_name})")


@dataclass(frozen=True)
class MissionLimits:
    """Limits applied to uploads and items."""

    # Maximum number of items in the mission (items); range 1..65535; default 1000. A
    # MISSION_COUNT above it is answered MAV_MISSION_NO_SPACE.
    capacity: int = 1000
    # Highest speed a DO_CHANGE_SPEED may set (m/s); range > 0; default 20 (the paper's set
    # speed u_d* is 7 m/s, Eq. (52)). Faster is refused with MAV_MISSION_INVALID_PARAM2.
    max_speed_mps: float = 20.0

    def __post_init__(self):
        if not 1 <= self.capacity <= UINT16_MAX:
            raise ValueError(f"capacity must be in 1..{UINT16_MAX}, got {self.capacity}")
        if not (math.isfinite(self.max_speed_mps) and self.max_speed_mps > 0.0):
            raise ValueError(f"max_speed_mps must be > 0, got {self.max_speed_mps}")


DEFAULT_LIMITS = MissionLimits()


@dataclass(frozen=True)
class MissionItem:
    """One mission item, field for field the ``MISSION_ITEM_INT`` message (minus addressing).

    Attributes
    ----------
    seq : int
        Sequence number, 0 = first mission item.
    frame : int
        ``MAV_FRAME`` of x, y, z.
    command : int
        ``MAV_CMD``.
    current : int
        1 for the current item (meaningful in downloads only; uploads ignore it).
    autocontinue : int
        1 to continue with the next item when this one completes.
    param1, param2, param3, param4 : float
        Command parameters (see the table in the module docstring; units per command).
    x, y : int
        Latitude and longitude in degrees * 1e7 in a global frame, else the raw integer
        param5/param6.
    z : float
        Altitude (m) in a global frame, ignored on a boat; else param7.
    mission_type : int
        ``MAV_MISSION_TYPE``; only 0 (mission) is supported.
    """

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MAV_MISSION_TYPE_MISSION

    @property
    def latitude_deg(self) -> float:
        """Latitude (deg) of a global-frame item."""
        return self.x / 1e7

    @property
    def longitude_deg(self) -> float:
        """Longitude (deg) of a global-frame item."""
        return self.y / 1e7

    @classmethod
    def from_global(cls, seq: int, command: int, latitude_deg: float, longitude_deg: float,
                    frame: int = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, **kwargs) -> "MissionItem":
        """An item at a position given in degrees (rounded to 1e-7 deg, about 1 cm)."""
        return cls(seq=seq, frame=frame, command=command, x=degrees_to_e7(latitude_deg),
                   y=degrees_to_e7(longitude_deg), **kwargs)

    @classmethod
    def from_message(cls, msg) -> "MissionItem":
        """Convert a received ``MISSION_ITEM_INT`` or legacy ``MISSION_ITEM`` message.

        ``MISSION_ITEM_INT`` is taken as is. The legacy ``MISSION_ITEM`` carries x, y as floats:
        in a global frame they are degrees and are scaled by 1e7 and rounded; otherwise they
        are rounded as they are. Every global frame of ``MISSION_ITEM_INT`` is taken as scaled
        by 1e7, the ``_INT`` variants and the others alike, as ArduPilot and PX4 do (the spec
        notes the non-``_INT`` variants are in theory unscaled, which would make the position
        unusable).

        Raises
        ------
        MissionItemError
            If a legacy float x or y cannot be represented (NaN, infinite, outside int32) in a
            position (``MAV_MISSION_INVALID_PARAM5_X`` / ``..._PARAM6_Y``). A non-finite x or y
            of a known non-positional command, or in ``MAV_FRAME_MISSION``, is unused and
            becomes 0.
        """
        legacy = msg.get_type() == "MISSION_ITEM"
        frame = int(msg.frame)
        command = int(msg.command)
        if legacy:
            scale = 1e7 if frame in GLOBAL_FRAMES else 1.0
            unused = frame == MAV_FRAME_MISSION or command in NON_POSITIONAL_COMMANDS
            x = _legacy_coordinate(msg.x, scale, unused, MAV_MISSION_INVALID_PARAM5_X, "x")
            y = _legacy_coordinate(msg.y, scale, unused, MAV_MISSION_INVALID_PARAM6_Y, "y")
        else:
            x, y = int(msg.x), int(msg.y)
        return cls(seq=int(msg.seq), frame=frame, command=command, current=int(msg.current),
                   autocontinue=int(msg.autocontinue), param1=float(msg.param1),
                   param2=float(msg.param2), param3=float(msg.param3), param4=float(msg.param4),
                   x=x, y=y, z=float(msg.z),
                   mission_type=int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION)))

    def message_fields(self) -> dict:
        """Keyword arguments of ``MISSION_ITEM_INT`` for this item (without the addressing)."""
        return {"seq": self.seq, "frame": self.frame, "command": self.command,
                "current": self.current, "autocontinue": self.autocontinue,
                "param1": self.param1, "param2": self.param2, "param3": self.param3,
                "param4": self.param4, "x": self.x, "y": self.y, "z": self.z,
                "mission_type": self.mission_type}

    def to_json(self) -> dict:
        """A JSON-safe dict (non-finite floats as ``None``)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, data: dict) -> "MissionItem":
        """Inverse of :meth:`to_json` (``None`` floats back to NaN).

        Raises
        ------
        ValueError
            If a field is missing, unknown or of the wrong type.
        """
        names = {f.name: f.type for f in fields(cls)}
        if set(data) != set(names):
            raise ValueError(f"item fields {sorted(data)} differ from {sorted(names)}")
        values = {}
        for name, value in data.items():
            if name in _FLOAT_FIELDS:
                if value is None:
                    values[name] = math.nan
                elif isinstance(value, (int, float)) and not isinstance(value, bool):
                    values[name] = float(value)
                else:
                    raise ValueError(f"item field {name}: not a number: {value!r}")
            else:
                if not isinstance(value, int) or isinstance(value, bool):
                    raise ValueError(f"item field {name}: not an integer: {value!r}")
                values[name] = value
        return cls(**values)


_FLOAT_FIELDS = frozenset({"param1", "param2", "param3", "param4", "z"})


def degrees_to_e7(angle_deg: float) -> int:
    """Degrees to the MAVLink integer encoding, degrees * 1e7, rounded to nearest."""
    return int(round(angle_deg * 1e7))


def _legacy_coordinate(value: float, scale: float, unused: bool, result: int, name: str) -> int:
    value = float(value)
    if not math.isfinite(value):
        if unused:
            return 0
        raise MissionItemError(result, f"{name} is not a finite number ({value})")
    scaled = round(value * scale)
    if not INT32_MIN <= scaled <= INT32_MAX:
        if unused:
            return 0
        raise MissionItemError(result, f"{name} = {value} cannot be encoded")
    return int(scaled)


def check_command_and_frame(command: int, frame: int, mission_type: int = 0) -> None:
    """Refuse an unsupported mission type, command or frame.

    Raises
    ------
    MissionItemError
        ``MAV_MISSION_UNSUPPORTED`` for a mission type other than 0 or an unsupported command,
        ``MAV_MISSION_UNSUPPORTED_FRAME`` for a frame the command cannot take.
    """
    if mission_type != MAV_MISSION_TYPE_MISSION:
        raise MissionItemError(MAV_MISSION_UNSUPPORTED,
                               f"mission type {mission_type} (only 0, mission, is supported)")
    if command not in SUPPORTED_COMMANDS:
        raise MissionItemError(MAV_MISSION_UNSUPPORTED, f"command {command} is not supported")
    if command in POSITIONAL_COMMANDS:
        allowed = GLOBAL_FRAMES
    else:
        allowed = GLOBAL_FRAMES | {MAV_FRAME_MISSION}
    if frame not in allowed:
        raise MissionItemError(MAV_MISSION_UNSUPPORTED_FRAME,
                               f"frame {frame} is not supported for command {command}")


def validate_item(item: MissionItem, limits: MissionLimits = DEFAULT_LIMITS) -> None:
    """Check one item; return quietly if the vehicle can fly it.

    The checks, in order, each with the result it answers:

    1. mission type 0, supported command, frame: see :func:`check_command_and_frame`;
    2. positional commands: ``|lat| <= 90`` deg else ``MAV_MISSION_INVALID_PARAM5_X``,
       ``|lon| <= 180`` deg else ``MAV_MISSION_INVALID_PARAM6_Y``;
    3. ``NAV_WAYPOINT``: hold time param1 finite and >= 0 else ``..._PARAM1``; acceptance
       radius param2 finite and >= 0 else ``..._PARAM2``; param3 (pass radius) and param4
       (yaw, NaN allowed) are unused;
    4. ``NAV_LOITER_UNLIM``: radius param3 finite else ``..._PARAM3``; ``NAV_LOITER_TIME``: time
       param1 finite and >= 0 else ``..._PARAM1``, radius param3 finite and >= 0 else
       ``..._PARAM3``; ``DO_JUMP``: target param1 an integer 0-65535 else ``..._PARAM1``,
       repeat param2 an integer >= -1 else ``..._PARAM2``;
    5. ``DO_CHANGE_SPEED``: speed type param1 in {0, 1} else ``..._PARAM1``; speed param2 in
       (0, max_speed_mps] or -1 (no change) or -2 (default) else ``..._PARAM2``; param3
       (throttle) is unused;
    6. altitude z is never checked (ignored on a boat).

    Raises
    ------
    MissionItemError
        With the ``MAV_MISSION_RESULT`` above.
    """
    check_command_and_frame(item.command, item.frame, item.mission_type)
    if item.command in POSITIONAL_COMMANDS:
        if abs(item.x) > LATITUDE_E7_LIMIT:
            raise MissionItemError(MAV_MISSION_INVALID_PARAM5_X,
                                   f"latitude {item.x / 1e7} deg is out of range")
        if abs(item.y) > LONGITUDE_E7_LIMIT:
            raise MissionItemError(MAV_MISSION_INVALID_PARAM6_Y,
                                   f"longitude {item.y / 1e7} deg is out of range")
    if item.command == MAV_CMD_NAV_WAYPOINT:
        if not (math.isfinite(item.param1) and item.param1 >= 0.0):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM1,
                                   f"hold time {item.param1} s must be finite and >= 0")
        if not (math.isfinite(item.param2) and item.param2 >= 0.0):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM2,
                                   f"acceptance radius {item.param2} m must be finite and >= 0")
    elif item.command == MAV_CMD_NAV_LOITER_UNLIM:
        if not math.isfinite(item.param3):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM3,
                                   f"loiter radius {item.param3} m must be finite")
    elif item.command == MAV_CMD_NAV_LOITER_TIME:
        if not (math.isfinite(item.param1) and item.param1 >= 0.0):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM1,
                                   f"loiter time {item.param1} s must be finite and >= 0")
        if not (math.isfinite(item.param3) and item.param3 >= 0.0):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM3,
                                   f"loiter radius {item.param3} m must be finite and >= 0")
    elif item.command == MAV_CMD_DO_JUMP:
        target, repeat = item.param1, item.param2
        if not (math.isfinite(target) and target == int(target) and 0 <= target <= UINT16_MAX):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM1,
                                   f"jump target {target} must be an item number")
        if not (math.isfinite(repeat) and repeat == int(repeat) and repeat >= -1):
            raise MissionItemError(MAV_MISSION_INVALID_PARAM2,
                                   f"jump repeat count {repeat} must be an integer >= -1")
    elif item.command == MAV_CMD_DO_CHANGE_SPEED:
        if item.param1 not in SPEED_TYPES:
            raise MissionItemError(MAV_MISSION_INVALID_PARAM1,
                                   f"speed type {item.param1} (0 or 1 on a boat)")
        speed = item.param2
        if not (speed in (SPEED_NO_CHANGE, SPEED_DEFAULT)
                or (math.isfinite(speed) and 0.0 < speed <= limits.max_speed_mps)):
            raise MissionItemError(
                MAV_MISSION_INVALID_PARAM2,
                f"speed {speed} m/s (must be in (0, {limits.max_speed_mps}], or -1, -2)")


def decode_item(msg, limits: MissionLimits = DEFAULT_LIMITS) -> MissionItem:
    """Convert and validate a received ``MISSION_ITEM_INT`` / ``MISSION_ITEM``.

    The command and frame are checked before the legacy float coordinates are converted, so an
    unsupported command with a NaN latitude is answered ``MAV_MISSION_UNSUPPORTED``.

    Raises
    ------
    MissionItemError
        With the precise ``MAV_MISSION_RESULT`` (see :func:`validate_item`).
    """
    check_command_and_frame(int(msg.command), int(msg.frame),
                            int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION)))
    item = MissionItem.from_message(msg)
    validate_item(item, limits)
    return item


def check_count(count: int, limits: MissionLimits = DEFAULT_LIMITS) -> None:
    """Refuse a mission size above the capacity with ``MAV_MISSION_NO_SPACE``."""
    if count < 0 or count > limits.capacity:
        raise MissionItemError(MAV_MISSION_NO_SPACE,
                               f"{count} items do not fit (capacity {limits.capacity})")


def renumber(items: Iterable[MissionItem]) -> tuple:
    """The items with ``seq`` 0..n-1 in order and ``current`` cleared (how the store keeps them)."""
    return tuple(replace(it, seq=i, current=0) for i, it in enumerate(items))


# ---------------------------------------------------------------------------------------------
# The store.
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class HomePosition:
    """The vehicle's home (where RTL sails to)."""

    latitude_e7: int     # latitude, deg * 1e7, |lat| <= 90 deg
    longitude_e7: int    # longitude, deg * 1e7, |lon| <= 180 deg
    altitude_m: float = 0.0  # altitude AMSL (m), finite; informative only on a boat

    def __post_init__(self):
        if not (abs(self.latitude_e7) <= LATITUDE_E7_LIMIT
                and abs(self.longitude_e7) <= LONGITUDE_E7_LIMIT
                and math.isfinite(self.altitude_m)):
            raise ValueError(f"invalid home position {self}")

    @classmethod
    def from_degrees(cls, latitude_deg: float, longitude_deg: float,
                     altitude_m: float = 0.0) -> "HomePosition":
        return cls(degrees_to_e7(latitude_deg), degrees_to_e7(longitude_deg), float(altitude_m))

    @property
    def latitude_deg(self) -> float:
        return self.latitude_e7 / 1e7

    @property
    def longitude_deg(self) -> float:
        return self.longitude_e7 / 1e7


STORE_FORMAT = "sailboat-mission"
STORE_VERSION = 1

_log = logging.getLogger(__name__)


class MissionStore:
    """The active mission, its current item and the home position, persisted as JSON.

    Every change is written to disk before it takes effect in memory: the new content goes to a
    temporary file in the same directory, is flushed and fsync'ed, then ``os.replace``'d over
    the old file (and the directory fsync'ed), so a crash leaves either the old or the new file,
    never a mix. If the write fails the change is not made and the ``OSError`` propagates (the
    protocol then answers ``MAV_MISSION_ERROR`` and the previous mission stays).

    At start the file is loaded. A missing file gives an empty mission. A truncated or corrupt
    file (bad JSON, wrong format, an invalid item) is logged as an error, kept beside as
    ``<path>.corrupt`` for inspection, and the store starts empty.

    Parameters
    ----------
    path : str or os.PathLike or None
        The JSON file; ``None`` keeps the mission in memory only.
    limits : MissionLimits
        Capacity and item limits (items loaded from disk are validated against them).
    logger : logging.Logger, optional
        Where load errors go (default: this module's logger).
    home_item : bool
        ArduPilot's convention (the autopilot's, docs/ground-station.md): item 0 is home. It is
        written whenever home is set (a mission of home alone when there was none), replaced
        by home in every upload, and a cleared mission keeps it; navigation starts at item 1.
        False: sequence 0 is the first mission item, as common.xml has it.

    Notes
    -----
    Methods are thread-safe (one lock); the properties return immutable snapshots.
    """

    def __init__(self, path=None, limits: MissionLimits = DEFAULT_LIMITS,
                 logger: Optional[logging.Logger] = None, home_item: bool = False):
        self.path = os.fspath(path) if path is not None else None
        self.home_item = bool(home_item)
        self.limits = limits
        self._log = logger or _log
        self._lock = threading.Lock()
        self._items: tuple = ()
        self._current = 0
        self._home: Optional[HomePosition] = None
        self.load_error: Optional[str] = None  # why the file on disk was not usable, if it wasn't
        if self.path is not None:
            self._load()

    # -- read -----------------------------------------------------------------------------
    @property
    def items(self) -> tuple:
        """The mission items (seq 0..n-1, ``current`` flags cleared)."""
        return self._items

    @property
    def current(self) -> int:
        """Index of the current item (0 for an empty mission)."""
        return self._current

    @property
    def home(self) -> Optional[HomePosition]:
        return self._home

    # -- write ----------------------------------------------------------------------------
    def replace(self, items: Sequence[MissionItem], current: int = 0) -> None:
        """Atomically make ``items`` the mission (renumbered 0..n-1) with ``current`` item.

        Raises
        ------
        MissionItemError
            If an item is invalid or there are too many (nothing changes).
        ValueError
            If ``current`` is outside the new mission.
        OSError
            If the file cannot be written (nothing changes).
        """
        new_items = renumber(items)
        check_count(len(new_items), self.limits)
        for it in new_items:
            validate_item(it, self.limits)
        self._check_current(current, len(new_items))
        with self._lock:
            new_items = self._with_home(new_items, self._home)
            self._write(new_items, current, self._home)
            self._items, self._current = new_items, current

    def clear(self) -> None:
        """Make the mission empty (current item 0); with ``home_item``, home alone stays."""
        self.replace((), 0)

    def _with_home(self, items: tuple, home: Optional[HomePosition]) -> tuple:
        """``items`` with item 0 made the home item (``home_item`` and a known home only)."""
        if not self.home_item or home is None:
            return items
        item = MissionItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT,
                           current=0, autocontinue=1, param1=0.0, param2=0.0, param3=0.0,
                           param4=0.0, x=home.latitude_e7, y=home.longitude_e7,
                           z=float(home.altitude_m))
        return (item,) + tuple(items[1:])

    def set_current(self, seq: int) -> None:
        """Make item ``seq`` current (persisted, so a restart resumes there).

        Raises
        ------
        ValueError
            If ``seq`` is not an item of the mission.
        """
        with self._lock:
            self._check_current(seq, len(self._items))
            if seq != self._current:
                self._write(self._items, seq, self._home)
                self._current = seq

    def set_home(self, home: Optional[HomePosition]) -> None:
        """Set (or forget, with ``None``) the home position."""
        with self._lock:
            items = self._with_home(self._items, home)
            if home != self._home or items != self._items:
                self._write(items, self._current, home)
                self._home, self._items = home, items

    @staticmethod
    def _check_current(current: int, count: int) -> None:
        if not (0 <= current < count or (count == 0 and current == 0)):
            raise ValueError(f"current item {current} is outside the mission of {count} items")

    # -- persistence ----------------------------------------------------------------------
    def _document(self, items, current, home) -> dict:
        return {"format": STORE_FORMAT, "version": STORE_VERSION,
                "current": current,
                "home": None if home is None else asdict(home),
                "items": [it.to_json() for it in items]}

    def _write(self, items, current, home) -> None:
        if self.path is None:
            return
        text = json.dumps(self._document(items, current, home), indent=1, allow_nan=False)
        atomic_write_text(self.path, text + "\n")

    def _load(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                raw = fh.read()
        except FileNotFoundError:
            return
        try:
            items, current, home = self._parse(raw.decode("utf-8"))
        except (ValueError, TypeError, KeyError) as exc:
            corrupt = self.path + ".corrupt"
            self.load_error = f"{self.path}: unreadable mission file ({exc}); kept as {corrupt}"
            self._log.error("%s; starting with an empty mission", self.load_error)
            try:
                set_aside(self.path)
            except OSError as rename_error:
                self._log.error("%s: cannot keep the bad file as %s: %s", self.path, corrupt,
                                rename_error)
            return
        self._items, self._current, self._home = items, current, home

    def _parse(self, text: str):
        doc = json.loads(text)
        if not isinstance(doc, dict) or doc.get("format") != STORE_FORMAT:
            raise ValueError(f"not a {STORE_FORMAT!r} document")
        if doc.get("version") != STORE_VERSION:
            raise ValueError(f"unsupported version {doc.get('version')!r}")
        raw_items = doc["items"]
        if not isinstance(raw_items, list):
            raise ValueError("'items' is not a list")
        items = tuple(MissionItem.from_json(d) for d in raw_items)
        if items != renumber(items):
            raise ValueError("items are not numbered 0..n-1")
        check_count(len(items), self.limits)
        for it in items:
            validate_item(it, self.limits)
        current = doc["current"]
        if not isinstance(current, int) or isinstance(current, bool):
            raise ValueError(f"'current' is not an integer: {current!r}")
        self._check_current(current, len(items))
        home = doc["home"]
        if home is not None:
            if not isinstance(home, dict) or set(home) != {"latitude_e7", "longitude_e7",
                                                          "altitude_m"}:
                raise ValueError(f"bad 'home': {home!r}")
            home = HomePosition(int(home["latitude_e7"]), int(home["longitude_e7"]),
                                float(home["altitude_m"]))  # ValueError if out of range
        return items, current, home
