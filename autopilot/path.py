"""Waypoint path for the guidance laws: straight legs, the path variable and waypoint switching.

Zhang et al. (the controller paper, ``docs/paper-notes.md``) parameterise the reference path by a
path variable eta: the virtual reference point is (x_r(eta), y_r(eta)), the path angle is
psi_r = atan2(y_r', x_r') (primes: d/d eta), and the boat's along-track and cross-track errors are
the reference point's offset rotated into the path frame, Eq. (14). The reference point moves with
the virtual speed u_d of Eq. (21) through the update law (22), which makes x_e obey
dx_e/dt = -k_x x_e, Eq. (23), until u_d saturates at the set speed u_d*.

Here the path is a polyline: leg ``i`` runs from waypoint ``i`` to waypoint ``i + 1``, and on each
leg eta is the leg-local parameter with x_r(eta) = A + eta (B - A): eta = 0 at the leg start A and
eta = 1 at the leg end B, so sqrt(x_r'^2 + y_r'^2) = |B - A| = the leg length (Eq. 22 with the
primes restored, paper-notes note 3).

Everything here is pure scalar ``math``: no numpy, no clocks, deterministic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.types import MISSION_COMPLETE, Event, EventKind
from navlib.angles import wrap_pi as wrap_angle

#: Legs shorter than this are degenerate (two coincident waypoints): they have no direction of
#: their own and are passed as soon as they become active. m. A numerical guard, not a tunable.
DEGENERATE_LEG_LENGTH_M = 1e-6


@dataclass(frozen=True)
class Waypoint:
    """One waypoint of the path, local NED about home.

    Attributes
    ----------
    north, east : float
        Position, m.
    acceptance_radius : float or None
        Radius within which the waypoint counts as reached, m, >= 0; ``None`` uses the guidance's
        default (``GuidanceParams.acceptance_radius``). A mission item's ``param2``.
    """

    north: float
    east: float
    acceptance_radius: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.north) and math.isfinite(self.east)):
            raise ValueError(f"waypoint position must be finite, got ({self.north}, {self.east})")
        r = self.acceptance_radius
        if r is not None and not (math.isfinite(r) and r >= 0.0):
            raise ValueError(f"acceptance radius must be finite and >= 0 m, got {r}")


def as_waypoint(item) -> Waypoint:
    """Convert ``Waypoint``, ``(north, east)`` or ``(north, east, radius)`` to a Waypoint.

    Parameters
    ----------
    item : Waypoint or sequence of 2 or 3 numbers
        Position in m (and radius in m, or None).

    Returns
    -------
    Waypoint
    """
    if isinstance(item, Waypoint):
        return item
    values = tuple(item)
    if len(values) == 2:
        return Waypoint(float(values[0]), float(values[1]))
    if len(values) == 3:
        radius = None if values[2] is None else float(values[2])
        return Waypoint(float(values[0]), float(values[1]), radius)
    raise ValueError(
        f"a waypoint is (north, east) or (north, east, acceptance_radius), got {item!r}")


@dataclass(frozen=True)
class Leg:
    """A straight leg from ``start`` to ``end``.

    Attributes
    ----------
    start_north, start_east, end_north, end_east : float
        Leg start A and end B, m.
    length : float
        |B - A|, m (0 for a degenerate leg).
    unit_north, unit_east : float
        Unit vector along the leg (cos psi_r, sin psi_r). A degenerate leg borrows the direction of
        the nearest non-degenerate leg before it (else after it, else north), so that every
        quantity stays finite.
    path_angle : float
        psi_r = atan2(y_r', x_r'), rad, (-pi, pi] (Sec. 3.1 of the paper).
    scale : float
        sqrt(x_r'^2 + y_r'^2) of the parameterisation x_r(eta) = A + eta scale (cos, sin), m: the
        leg length, or 1 m for a degenerate leg (so that Eq. 22 never divides by zero).
    """

    start_north: float
    start_east: float
    end_north: float
    end_east: float
    length: float
    unit_north: float
    unit_east: float
    path_angle: float
    scale: float

    @property
    def degenerate(self) -> bool:
        """True if the leg is shorter than :data:`DEGENERATE_LEG_LENGTH_M`."""
        return self.length < DEGENERATE_LEG_LENGTH_M

    def along(self, north: float, east: float) -> float:
        """Along-track position of a point measured from the leg start A, m."""
        return ((north - self.start_north) * self.unit_north
                + (east - self.start_east) * self.unit_east)

    def cross(self, north: float, east: float) -> float:
        """Cross-track offset of a point, m, + = to starboard of the path direction (Eq. 14).

        y_e = -sin(psi_r) (x - x_r) + cos(psi_r) (y - y_r); on a straight leg it does not depend on
        where the reference point sits on the leg.
        """
        return (-(north - self.start_north) * self.unit_east
                + (east - self.start_east) * self.unit_north)


def build_legs(points, origin=None) -> list[Leg]:
    """Straight legs between consecutive points.

    Parameters
    ----------
    points : sequence of Waypoint
        At least two.
    origin : (north, east) or None
        If given, replaces ``points[0]`` as the start of the first leg, m.

    Returns
    -------
    list of Leg
        ``len(points) - 1`` legs; leg i runs from points[i] to points[i + 1].
    """
    raw = []
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        if i == 0 and origin is not None:
            an, ae = float(origin[0]), float(origin[1])
        else:
            an, ae = a.north, a.east
        dn, de = b.north - an, b.east - ae
        raw.append((an, ae, b.north, b.east, math.hypot(dn, de), dn, de))
    # Direction of each leg; degenerate legs borrow one (previous, else next, else north).
    directions: list[tuple[float, float] | None] = [
        (dn / length, de / length) if length >= DEGENERATE_LEG_LENGTH_M else None
        for (_, _, _, _, length, dn, de) in raw]
    last = None
    for i, d in enumerate(directions):
        if d is None:
            directions[i] = last
        else:
            last = d
    nxt = None
    for i in range(len(directions) - 1, -1, -1):
        if directions[i] is None:
            directions[i] = nxt
        else:
            nxt = directions[i]
    legs = []
    for (an, ae, bn, be, length, _, _), d in zip(raw, directions):
        un, ue = d if d is not None else (1.0, 0.0)
        scale = length if length >= DEGENERATE_LEG_LENGTH_M else 1.0
        legs.append(Leg(an, ae, bn, be, length, un, ue, math.atan2(ue, un), scale))
    return legs


class PathTracker:
    """Active leg, path variable eta (Eq. 22), errors (Eq. 14), virtual speed (Eq. 21), switching.

    Waypoint switching rule (the paper gives none): the active leg i is left for leg i + 1 when the
    boat is within the acceptance radius of the leg end B = waypoint i + 1, OR its along-track
    projection has passed B (it crossed the line through B perpendicular to the leg), as ArduPilot
    does. Passing the perpendicular matters on zigzag legs, where the boat may cross it up to d_c
    off the track. The guidance may also ask for turn anticipation (``anticipation`` of
    :meth:`step`): the leg is then left when its along-track distance to go is at most that many
    metres (a fly-by turn onto the next line). Each switch emits a ``WAYPOINT_REACHED`` event with ``seq = i + 1``;
    passing the last waypoint emits ``MISSION_COMPLETE`` once, after which the last leg stays
    active and its extension beyond the last waypoint is followed (stopping is for the mode logic). Several switches may happen in one
    update (coincident waypoints, a degenerate leg).

    Path variable: eta is leg-local, x_r(eta) = A + eta (B - A). At the first update eta is set to
    the boat's projection (x_e = 0; the paper gives no eta(0)). On a leg switch eta is placed on the
    new leg so that the along-track lag x_e carries over (no jump in x_e, hence in the controller's
    alpha_u of Eq. 32). The line of each leg is extended beyond both ends, so eta may leave [0, 1].

    Deviation (bounded x_e): the paper's (21)-(22) leave x_e unbounded when the boat cannot be
    slowed to u_d* (u_d saturated, the reference point falls behind): x_e then grows for as long as
    the boat is too fast and afterwards holds alpha_u = (u_d - k_x x_e)/cos below the set speed long
    after the boat has slowed, an integrator wind-up. |x_e| is limited to ``along_track_error_max``
    by dragging the reference point along.

    Parameters
    ----------
    waypoints : sequence of Waypoint
        At least two.
    start_index : int
        First active leg (leg i runs from waypoint i to i + 1), 0 <= start_index <= len - 2.
    origin : (north, east) or None
        Replaces waypoint ``start_index`` as the start of the first active leg (e.g. the boat's
        position, ArduPilot style), m. None: the first leg starts at the waypoint (the paper's
        scenarios: the boat starts off W1 and joins the line W1 -> W2).
    acceptance_radius : float
        Default acceptance radius, m (per-waypoint radii override it).
    along_track_gain : float
        k_x of Eq. (21), 1/s.
    along_track_error_max : float
        Bound on |x_e|, m.
    """

    def __init__(self, waypoints, start_index: int, origin, acceptance_radius: float,
                 along_track_gain: float, along_track_error_max: float) -> None:
        points = [as_waypoint(w) for w in waypoints]
        if len(points) < 2:
            raise ValueError(f"a path needs at least two waypoints, got {len(points)}")
        if not (0 <= int(start_index) <= len(points) - 2):
            raise ValueError(f"start_index must be in [0, {len(points) - 2}], got {start_index}")
        if origin is not None:
            origin = (float(origin[0]), float(origin[1]))
            if not (math.isfinite(origin[0]) and math.isfinite(origin[1])):
                raise ValueError(f"origin must be finite, got {origin}")
        self.waypoints = points
        self.start_index = int(start_index)
        self.origin = origin
        self._legs_from_waypoints = build_legs(points)
        self._radius_default = float(acceptance_radius)
        self._k_x = float(along_track_gain)
        self._x_e_max = float(along_track_error_max)
        self.reset()

    def reset(self) -> None:
        """Back to the first active leg, eta not yet initialised, mission not complete."""
        self.legs = list(self._legs_from_waypoints)
        if self.origin is not None:
            first = build_legs([Waypoint(*self.origin), self.waypoints[self.start_index + 1]])[0]
            if first.degenerate:    # boat on the waypoint: keep the waypoint leg's direction
                ref = self.legs[self.start_index]
                first = Leg(first.start_north, first.start_east, first.end_north, first.end_east,
                            first.length, ref.unit_north, ref.unit_east, ref.path_angle, 1.0)
            self.legs[self.start_index] = first
        self.leg_index = self.start_index
        self.eta = 0.0                   # path variable on the active leg, dimensionless
        self.initialised = False
        self.complete = False
        # Outputs of the last step
        self.along_track_error = 0.0     # x_e, m
        self.cross_track_error = 0.0     # y_e, m
        self.speed_ref = 0.0             # u_d, m/s
        self.distance_to_target = 0.0    # m
        self.bearing_to_target = 0.0     # rad

    @property
    def leg(self) -> Leg:
        """The active leg."""
        return self.legs[self.leg_index]

    @property
    def target_radius(self) -> float:
        """Acceptance radius of the waypoint the active leg ends at, m."""
        end = self.waypoints[self.leg_index + 1]
        return self._radius_default if end.acceptance_radius is None else end.acceptance_radius

    @property
    def target_index(self) -> int:
        """Index of the waypoint the active leg ends at."""
        return self.leg_index + 1

    def _reached(self, leg: Leg, north: float, east: float, anticipation: float = 0.0) -> bool:
        # Asked every step: Leg.degenerate, target_radius and Leg.along inline.
        if leg.length < DEGENERATE_LEG_LENGTH_M:
            return True
        radius = self.waypoints[self.leg_index + 1].acceptance_radius
        if radius is None:
            radius = self._radius_default
        if math.hypot(north - leg.end_north, east - leg.end_east) <= radius:
            return True
        along = ((north - leg.start_north) * leg.unit_north
                 + (east - leg.start_east) * leg.unit_east)
        return along >= leg.length - anticipation

    def _switch_legs(self, north: float, east: float, events: list,
                     anticipation: float = 0.0) -> bool:
        """Advance over every leg already reached; return True if the leg changed.

        ``anticipation`` (m) applies to the leg active on entry only: it is also left when its
        along-track distance to go is at most this (turn anticipation, decided by the guidance).
        """
        switched = False
        while not self.complete and self._reached(self.legs[self.leg_index], north, east,
                                                  anticipation if not switched else 0.0):
            old = self.leg
            x_e_carry = (old.along(north, east) - self.eta * old.scale) if self.initialised else 0.0
            events.append(Event(EventKind.WAYPOINT_REACHED, seq=self.leg_index + 1))
            if self.leg_index + 1 >= len(self.legs):
                self.complete = True
                events.append(MISSION_COMPLETE)
                break
            self.leg_index += 1
            switched = True
            new = self.leg
            if self.initialised:
                self.eta = (new.along(north, east) - x_e_carry) / new.scale
        return switched

    def step(self, north: float, east: float, speed: float, heading: float, sideslip: float,
             set_speed: float, dt: float, events: list, anticipation: float = 0.0) -> bool:
        """One guidance period: switching, errors (14), virtual speed (21), eta update (22).

        Parameters
        ----------
        north, east : float
            Boat position, m.
        speed : float
            U = sqrt(u^2 + (v cos phi)^2) of Eq. (16), m/s.
        heading : float
            psi, rad.
        sideslip : float
            beta_s, rad.
        set_speed : float
            u_d*, m/s.
        dt : float
            Period, s, >= 0 (0: no integration).
        events : list
            Event strings are appended to it.
        anticipation : float
            Turn anticipation, m, >= 0: the active leg is also left when its along-track
            distance to go is at most this (0: only the radius and perpendicular rules).

        Returns
        -------
        bool
            True if the active leg changed in this step.
        """
        switched = self._switch_legs(north, east, events,
                                     anticipation if self.initialised else 0.0)
        leg = self.legs[self.leg_index]
        # Eq. (14), Leg.along and Leg.cross inline (every step).
        along = ((north - leg.start_north) * leg.unit_north
                 + (east - leg.start_east) * leg.unit_east)
        if not self.initialised:
            self.eta = along / leg.scale           # x_e(0) = 0
            self.initialised = True
        # Eq. (14): x_e = (p - x_r(eta)) . (cos psi_r, sin psi_r); y_e = (p - x_r) . (-sin, cos)
        x_e = along - self.eta * leg.scale
        if x_e > self._x_e_max:                    # bounded x_e (see class docstring)
            x_e = self._x_e_max
            self.eta = (along - x_e) / leg.scale
        elif x_e < -self._x_e_max:
            x_e = -self._x_e_max
            self.eta = (along - x_e) / leg.scale
        y_e = (-(north - leg.start_north) * leg.unit_east
               + (east - leg.start_east) * leg.unit_north)
        # Eq. (21): u_d0 = U cos(psi - psi_r + beta_s) + k_x x_e, u_d = min(u_d0, u_d*)
        u_d0 = speed * math.cos(heading - leg.path_angle + sideslip) + self._k_x * x_e
        u_d = u_d0 if u_d0 <= set_speed else set_speed
        # Eq. (22) with the primes (note 3): d eta/dt = u_d / sqrt(x_r'^2 + y_r'^2) = u_d / scale
        self.eta += dt * u_d / leg.scale
        end = self.waypoints[self.leg_index + 1]
        dn, de = end.north - north, end.east - east
        self.along_track_error = x_e
        self.cross_track_error = y_e
        self.speed_ref = u_d
        self.distance_to_target = math.hypot(dn, de)
        self.bearing_to_target = math.atan2(de, dn)
        return switched
