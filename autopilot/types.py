"""Typed records passed between the autopilot's stages: navigation -> guidance -> control.

Units are SI, angles in radians. See docs/architecture.md for the conventions.
"""
from __future__ import annotations

import enum
from collections.abc import MutableMapping
from dataclasses import dataclass, field
from typing import Optional

from navlib.records import stored_at_once



class EventKind(str, enum.Enum):
    """What happened in a step (the value is the event's name in logs and summaries)."""

    TACK = "tack"
    GYBE = "gybe"
    WAYPOINT_REACHED = "waypoint_reached"   # seq: path waypoint (guidance) or mission item (core)
    MISSION_COMPLETE = "mission_complete"
    IRONS = "irons"
    IRONS_RECOVERED = "irons_recovered"
    TACK_FAILED = "tack_failed"
    FAILSAFE = "failsafe"                   # reason: "gps", "ahrs", "wind", "navigation"
    FAILSAFE_CLEARED = "failsafe_cleared"
    WIND_FALLBACK = "wind_fallback"
    WIND_FALLBACK_END = "wind_fallback_end"
    HOLD = "hold"                           # hold_s: the mission's hold time
    RTL = "rtl"
    LOITER = "loiter"
    HOME_REACHED = "home_reached"
    GUIDED_REACHED = "guided_reached"       # GUIDED: the point reached, loitering there


@dataclass(frozen=True)
class Event:
    """One typed event; ``str(event)`` is its name in logs and run summaries
    (``"waypoint_reached:3"``, ``"failsafe:gps"``, ``"hold:5"``, ``"tack"``)."""

    kind: EventKind
    seq: Optional[int] = None
    reason: Optional[str] = None
    hold_s: Optional[float] = None

    def __str__(self) -> str:
        if self.seq is not None:
            return f"{self.kind.value}:{self.seq}"
        if self.reason is not None:
            return f"{self.kind.value}:{self.reason}"
        if self.hold_s is not None:
            return f"{self.kind.value}:{self.hold_s:g}"
        return self.kind.value


TACK = Event(EventKind.TACK)
GYBE = Event(EventKind.GYBE)
MISSION_COMPLETE = Event(EventKind.MISSION_COMPLETE)
IRONS = Event(EventKind.IRONS)
IRONS_RECOVERED = Event(EventKind.IRONS_RECOVERED)
TACK_FAILED = Event(EventKind.TACK_FAILED)


def event_names(events) -> tuple:
    """The events' names (``str`` of each), for logs and comparisons."""
    return tuple(str(e) for e in events)


@stored_at_once
@dataclass(frozen=True)
class NavState:
    """The navigation state estimated from the measurements alone.

    Guidance and control read only this record, never the plant's true state.
    ``autopilot.navigation`` builds it by position, so the field order is part of the contract
    (tests/test_fast_paths.py checks it).
    """

    time_s: float
    north: float            # m, local NED about home
    east: float             # m
    heading: float          # psi, rad, (-pi, pi]
    heel: float             # phi, rad, + heeled to starboard
    roll_rate: float        # p, rad/s
    yaw_rate: float         # r, rad/s (body z)
    surge: float            # u, m/s (body x, through the water assumed = over ground)
    sway: float             # v, m/s (body y, heeled frame as in the model)
    sog: float              # speed over ground, m/s
    cog: float              # course over ground, rad
    sideslip: float         # beta_s = atan2(v cos(phi), u), rad (paper Eq. 16)
    apparent_wind_speed: float   # m/s
    apparent_wind_angle: float   # FROM, bow-relative, + starboard, rad
    true_wind_speed: float       # m/s, filtered estimate
    true_wind_from: float        # rad, direction the true wind comes FROM, clockwise from north
    gps_age_s: float = 0.0
    ahrs_age_s: float = 0.0
    wind_age_s: float = 0.0
    valid: bool = True           # every sensor seen and none stale


@stored_at_once
@dataclass(frozen=True)
class GuidanceOutput:
    """What the guidance law hands to the controllers (paper Eqs. 14-27, 31).

    ``autopilot.guidance_base`` builds it by position: the field order is part of the contract
    (tests/test_fast_paths.py checks it).
    """

    heading_ref: float           # psi_d, rad
    heading_ref_rate: float      # d(psi_d)/dt, rad/s
    zone: str                    # "crosswind" | "upwind" | "downwind"
    cross_track_error: float     # y_e, m, + = boat to starboard of the path direction (Eq. 14)
    along_track_error: float     # x_e, m (Eq. 14)
    path_angle: float            # psi_r, rad
    speed_ref: float             # u_d of Eq. (21), m/s
    set_speed: float             # u_d*, m/s
    leg_index: int
    target_index: int
    distance_to_target: float    # m
    bearing_to_target: float     # rad
    tack_side: int               # zeta of Eqs. (24)/(26): +1/-1 on zigzag legs, 0 on crosswind legs
    true_wind_toward: float      # psi_tw, rad, the direction the wind blows TOWARD (note 1)
    events: tuple = ()           # Event: TACK, GYBE, WAYPOINT_REACHED (seq = waypoint index),
    #                              MISSION_COMPLETE, IRONS, IRONS_RECOVERED, TACK_FAILED
    mission_complete: bool = False
    sail_ease: float = 0.0       # seamanship: 0 none; (0, 1) take this fraction of the sail's
    #                              attack angle away (bearing away slowly); 1 sheet fully out
    recovery: str = "sailing"    # seamanship state: "sailing" | "irons" | "building"


class SignalNames:
    """The names of a controller's internal signals, in the order its steps give the values.

    Parameters
    ----------
    names : str
        The signal names; every :class:`Signals` made with this layout takes its values in
        this order.
    """

    __slots__ = ("names", "index")

    def __init__(self, *names: str) -> None:
        self.names = names
        self.index = {name: position for position, name in enumerate(names)}
        if len(self.index) != len(names):
            raise ValueError("signal names must be distinct")


class Signals(MutableMapping):
    """One control step's internal signals for logs and telemetry: a mapping name -> value.

    The step hands over its values as a tuple in the order of a shared :class:`SignalNames`
    (no dictionary built per step: most steps' signals are never read, or only one or two of
    them); the dictionary is made on the first write or deletion. Reads, iteration, equality
    and ``repr`` are those of the dictionary ``dict(zip(layout.names, values))``.

    Parameters
    ----------
    layout : SignalNames
        The names of ``values``, in order.
    values : tuple
        One value per name.
    """

    __slots__ = ("_layout", "_values", "_dict")

    def __init__(self, layout: SignalNames, values: tuple) -> None:
        self._layout = layout
        self._values = values
        self._dict = None

    def _as_dict(self) -> dict:
        if self._dict is None:
            self._dict = dict(zip(self._layout.names, self._values))
        return self._dict

    def __getitem__(self, name):
        if self._dict is not None:
            return self._dict[name]
        return self._values[self._layout.index[name]]

    def get(self, name, default=None):
        if self._dict is not None:
            return self._dict.get(name, default)
        position = self._layout.index.get(name)
        return default if position is None else self._values[position]

    def __contains__(self, name) -> bool:
        if self._dict is not None:
            return name in self._dict
        return name in self._layout.index

    def __setitem__(self, name, value) -> None:
        self._as_dict()[name] = value

    def __delitem__(self, name) -> None:
        del self._as_dict()[name]

    def __iter__(self):
        return iter(self._layout.names if self._dict is None else self._dict)

    def __len__(self) -> int:
        return len(self._layout.names if self._dict is None else self._dict)

    def __repr__(self) -> str:
        return repr(self._as_dict())


@dataclass
class ControlOutput:
    """Actuator commands and the controller's internal signals for the log."""

    rudder: float                # delta_r command, rad, + turns to starboard
    sheet: float                 # maximum sail angle command, rad, in [0, pi/2]
    sail_angle: float            # the controller's intended boom angle delta_s, rad
    #: name -> value (a dict, or the Signals of a controller step)
    signals: MutableMapping = field(default_factory=dict)


@stored_at_once
@dataclass(frozen=True)
class CoreStatus:
    """What one :meth:`autopilot.core.AutopilotCore.step` did: the command and the state after it."""

    time_s: float
    output: ControlOutput        # the actuator command of this step
    nav: Optional[NavState]      # the navigation state it used
    guidance: Optional[GuidanceOutput]   # the latest guidance output (None before the first)
    mode: int                    # autopilot.modes.Mode
    armed: bool
    failsafe: Optional[str]      # None, or why the safe state is commanded ("gps", ...)
    wind_fallback: bool          # sailing on the held true-wind estimate
    mission_complete: bool
    current_seq: int             # the mission item being sailed to (MISSION_CURRENT)
    events: tuple = ()           # Event, in the order they happened
