"""What both guidance laws share: the path, the set speed, the wind filters, the sideslip
conditioning, the seamanship layer and the output record (:class:`GuidanceBase`), and the
heading-reference rate estimator. The laws are :class:`autopilot.ilos.CompositeILOS` (the paper's)
and :class:`autopilot.baseline_guidance.BaselineGuidance`; their parameters are
:class:`autopilot.guidance.GuidanceParams`.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod

from autopilot.guidance import (_STEADY_SPEED_TAU, _TACK_SPEED_HYSTERESIS, GuidanceParams,
                                classify_leg_zone, true_wind_toward)
from autopilot.path import DEGENERATE_LEG_LENGTH_M, PathTracker, as_waypoint, wrap_angle
from autopilot.polar import SpeedPolar
from autopilot.seamanship import Seamanship
from autopilot.types import GuidanceOutput, NavState
from navlib.angles import TWO_PI
from navlib.filters import DirectionLowPass, lowpass


# ---------------------------------------------------------------------------------------------
# Signal conditioning
# ---------------------------------------------------------------------------------------------
class HeadingRateEstimator:
    """heading_ref_rate: filtered finite difference of the wrapped heading_ref.

    d(psi_d)/dt is needed by the controller's alpha_r, Eq. (32). Analytic differentiation of (18)
    would need the derivative of the measured sideslip (noise); (25)/(27) are piecewise constant
    with jumps at tacks. So: raw = wrap(psi_d(k) - psi_d(k-1)) / dt (wrap: no 2 pi/dt spike when
    psi_d crosses +-pi), exact first-order low-pass, bounded. Steps where the guidance itself
    switched (leg change, zone change, tack or gybe, first update) are discontinuities of psi_d,
    not motion: the difference across them is skipped and the previous rate held.
    """

    def __init__(self, time_constant: float, rate_max: float) -> None:
        self._tau = time_constant
        self._max = rate_max
        self.reset()

    def reset(self) -> None:
        self._previous = None
        self.rate = 0.0

    def update(self, heading_ref: float, dt: float, discontinuity: bool) -> float:
        previous = self._previous
        self._previous = heading_ref
        if previous is None or discontinuity or dt <= 0.0:
            return self.rate
        raw = wrap_angle(heading_ref - previous) / dt
        if self._tau > 0.0:
            rate = lowpass(self.rate, raw, dt, self._tau)
        else:
            rate = raw
        if rate > self._max:
            rate = self._max
        elif rate < -self._max:
            rate = -self._max
        self.rate = rate
        return rate


# ---------------------------------------------------------------------------------------------
# Common machinery of both guidance laws
# ---------------------------------------------------------------------------------------------
class GuidanceBase(ABC):
    """Path, set speed, wind filters, sideslip conditioning and the output record."""

    #: Whether TACK_SPD_STEADY bounds the tack speed (see BaselineGuidance).
    _steady_tack_speed = True

    def __init__(self, params: GuidanceParams | None = None,
                 polar: SpeedPolar | None = None) -> None:
        self.params = params if params is not None else GuidanceParams()
        p = self.params
        self._path: PathTracker | None = None
        self._set_speed = p.set_speed_default
        self._wind_zone = DirectionLowPass(p.wind_zone_time_constant, p.min_wind_speed)
        self._wind_heading = DirectionLowPass(p.wind_heading_time_constant, p.min_wind_speed)
        self._rate = HeadingRateEstimator(p.heading_rate_time_constant, p.heading_rate_max)
        self.seamanship = Seamanship(p, polar)
        self._reset_dynamic_state()

    # --- public API ---------------------------------------------------------------------------
    def set_path(self, waypoints, start_index: int = 0, origin=None) -> None:
        """Load a path and restart on it.

        Parameters
        ----------
        waypoints : sequence
            At least two of :class:`Waypoint`, ``(north, east)`` or ``(north, east, radius)``, m.
            Leg i runs from waypoint i to waypoint i + 1.
        start_index : int
            First active leg (it ends at waypoint ``start_index + 1``).
        origin : (north, east) or None
            If given, the first active leg starts here instead of at waypoint ``start_index``
            (ArduPilot style: from where the boat is), m. By default it starts at the waypoint, as
            in the paper's scenarios (the boat starts off W1 and joins the line W1 -> W2).
        """
        p = self.params
        self._path = PathTracker([as_waypoint(w) for w in waypoints], start_index, origin,
                                 p.acceptance_radius, p.along_track_gain, p.along_track_error_max)
        self._reset_dynamic_state()

    def set_speed(self, u: float) -> None:
        """Set the desired speed u_d* of Eq. (21), m/s; limited to [0, ``set_speed_max``]."""
        u = float(u)
        if not math.isfinite(u):
            raise ValueError(f"set speed must be finite, got {u}")
        self._set_speed = min(max(u, 0.0), self.params.set_speed_max)

    def reset(self) -> None:
        """Forget all dynamic state; keep the path (back to its first active leg) and set speed."""
        if self._path is not None:
            self._path.reset()
        self._reset_dynamic_state()

    @property
    def set_speed_value(self) -> float:
        """u_d*, m/s."""
        return self._set_speed

    @property
    def path(self) -> PathTracker | None:
        """The path tracker (legs, path variable eta, last errors), or None before set_path."""
        return self._path

    @property
    def time_s(self) -> float:
        """Guidance time: the sum of the dt passed to update, s."""
        return self._time

    # --- shared internals ---------------------------------------------------------------------
    def _reset_dynamic_state(self) -> None:
        self._time = 0.0
        self._sideslip: float | None = None     # low-passed beta_s, rad (None: no sample yet)
        self._too_slow_to_tack = False          # latched below the tack speed (hysteresis)
        self._may_tack = True                   # this period's tack permission
        self._tack_speed = self.params.tack_min_speed   # this period's tack speed, m/s
        self._steady_speed = None               # U low-passed over _STEADY_SPEED_TAU, m/s
        self._tack_wait = 0.0                   # how long a tack has been due, s
        self._tack_due = False                  # last period: a tack was due (or under way)
        self._sail_ease = 0.0                   # this period's sheet ease (seamanship)
        self._board_tws = None                  # low-passed true wind speed for the boards
        self.seamanship.reset()
        self._wind_zone.reset()
        self._wind_heading.reset()
        self._rate.reset()
        self._reset_law_state()

    @abstractmethod
    def _reset_law_state(self) -> None:
        """Reset the state that belongs to the guidance law itself (zone, zeta, tack, ...)."""

    @abstractmethod
    def update(self, nav: NavState, dt: float) -> GuidanceOutput:
        """One guidance period."""

    def _begin(self, nav: NavState, dt: float) -> tuple[float, float, list, bool]:
        """Validate, advance time, filter the wind, run the path.

        Returns (U, beta_s, events, switched): speed of Eq. (16), m/s; conditioned sideslip, rad;
        the event list of this period; True if the active leg changed.
        """
        if self._path is None:
            raise RuntimeError("set_path() must be called before update()")
        dt = float(dt)
        if not dt >= 0.0 or not math.isfinite(dt):
            raise ValueError(f"dt must be finite and >= 0 s, got {dt}")
        if not (math.isfinite(nav.north) and math.isfinite(nav.east)
                and math.isfinite(nav.heading)):
            raise ValueError("NavState position and heading must be finite (check nav.valid)")
        self._time += dt
        p = self.params
        # U and beta_s of Eq. (16)
        u, v, phi = nav.surge, nav.sway, nav.heel
        speed = math.hypot(u, v * math.cos(phi)) if math.isfinite(u + v + phi) else 0.0
        beta = nav.sideslip if math.isfinite(nav.sideslip) else 0.0
        # Conditioning of beta_s (not in the paper): bounded, faded out at low speed.
        if beta > p.sideslip_max:
            beta = p.sideslip_max
        elif beta < -p.sideslip_max:
            beta = -p.sideslip_max
        if speed < p.sideslip_min_speed:
            beta *= speed / p.sideslip_min_speed
        # Low-pass of the conditioned beta_s (not in the paper; SSLIP_TAU): the estimate comes
        # from the GPS course against the compass heading and swings with the waves. Exact
        # first-order step for the input held over the period.
        if self._sideslip is None or p.sideslip_time_constant <= 0.0:
            self._sideslip = beta
        elif dt > 0.0:
            self._sideslip = lowpass(self._sideslip, beta, dt, p.sideslip_time_constant)
        beta = self._sideslip
        self._wind_zone.update(nav.true_wind_from, nav.true_wind_speed, dt)
        self._wind_heading.update(nav.true_wind_from, nav.true_wind_speed, dt)
        events: list = []
        switched = self._path.step(nav.north, nav.east, speed, nav.heading, beta, self._set_speed,
                                   dt, events,
                                   self._turn_anticipation(speed, wrap_angle(nav.heading + beta)))
        self._update_tack_permission(speed, nav.true_wind_speed, dt)
        return speed, beta, events, switched

    def _update_tack_permission(self, speed: float, true_wind_speed: float, dt: float) -> None:
        """Every period: may the boat tack? U >= the tack speed, with hysteresis.

        The tack speed is :meth:`Seamanship.tack_speed` (TACK_SPD_RATIO of the polar's
        close-hauled speed in this wind, at least TACK_MIN_SPD); once below it the boat must
        regain ``_TACK_SPEED_HYSTERESIS`` times it.
        """
        tws = true_wind_speed if math.isfinite(true_wind_speed) else 0.0
        need = self.seamanship.tack_speed(tws)
        p = self.params
        if p.tack_steady_ratio > 0.0 and self._steady_tack_speed and math.isfinite(speed):
            # The boat's own recent speed bounds it (TACK_SPD_STEADY): in a sea the yacht sails
            # below the calm-water polar, and a tack speed it cannot reach locked tacks out.
            if self._steady_speed is None:
                # From the polar's close-hauled speed, not from the speed at the start: a boat
                # starting at 1 m/s in light air and a sea tacked at once, failed, and fell into
                # irons (docs/seamanship.md#irons); the filter brings the bound down to the
                # speed the boat really makes within _STEADY_SPEED_TAU.
                self._steady_speed = max(speed, self.seamanship.close_hauled_speed(tws))
            else:
                gain = dt / _STEADY_SPEED_TAU
                gain = gain if gain < 1.0 else 1.0      # min(1, dt / tau), as a comparison
                self._steady_speed += gain * (speed - self._steady_speed)
            # Only once a due tack has waited TACK_STEADY_WAIT (default 30 s): in a breeze
            # and a big sea the boat reaches the polar's tack speed between the waves, and fewer
            # tacks fail if it waits (9 % less time at 14 m/s), but the board runs on meanwhile
            # (TACK_URG_M caps that: docs/guidance.md#param-tack-steady-wait). In light air
            # (IRONS_SHEET_TWS) always at once: there, in a sea, the boat sails below the polar
            # for good, and waiting only let the boards run out of the corridor.
            self._tack_wait = self._tack_wait + dt if self._tack_due else 0.0
            if (self._tack_wait >= p.tack_steady_wait
                    or tws < p.irons_early_sheet_wind):
                need = max(p.tack_min_speed,
                           min(need, p.tack_steady_ratio * self._steady_speed))
        self._tack_due = False          # set again by this period's tack decision
        self._tack_speed = need
        if self._too_slow_to_tack:
            regain = need * _TACK_SPEED_HYSTERESIS
            if speed >= regain:
                self._too_slow_to_tack = False
        elif speed < need:
            self._too_slow_to_tack = True
        self._may_tack = not self._too_slow_to_tack

    def _zone_cones(self) -> tuple[float, float]:
        """Half angles of the upwind and downwind cones for the leg zones, rad: the boards'
        angles (SAIL_VMG_BOARDS) in the low-passed wind, the upwind one widened by
        ZONE_LEEWAY_DEG, since a leg is only sailable straight if its COURSE is, and the heading
        cannot come closer to the wind than the boards (cone_on_heading)."""
        tws = self._board_tws if self._board_tws is not None else 0.0
        upwind, downwind, _ = self.seamanship.board_values(tws)
        return upwind + self.params.zone_leeway, downwind

    def _board_wind_speed(self, nav: NavState, dt: float) -> float:
        """True wind speed for the board angles, low-passed over WIND_ZONE_TAU (a gust must not
        swing the boards), m/s."""
        tws = nav.true_wind_speed if math.isfinite(nav.true_wind_speed) else 0.0
        if tws < self.params.min_wind_speed and self._board_tws is not None:
            return self._board_tws            # the wind is not trusted: hold, as the zone does
        tau = self.params.wind_zone_time_constant
        if self._board_tws is None or tau <= 0.0:
            self._board_tws = tws
        else:
            self._board_tws = lowpass(self._board_tws, tws, dt, tau)
        return self._board_tws

    def _supervise(self, nav: NavState, heading_ref: float, speed: float,
                   events: list) -> tuple[float, float, bool]:
        """Seamanship on the law's heading (irons recovery, :mod:`autopilot.seamanship`).

        Returns (heading_ref, sail_ease, changed).
        """
        wind_from = self._wind_heading.direction if self._wind_heading.valid else None
        tws = nav.true_wind_speed if math.isfinite(nav.true_wind_speed) else 0.0
        yaw_rate = nav.yaw_rate if math.isfinite(nav.yaw_rate) else 0.0
        heading_ref, ease, changed = self.seamanship.update(
            self._time, nav.heading, yaw_rate, speed, wind_from, tws, heading_ref, events)
        self._sail_ease = ease
        return heading_ref, ease, changed

    def _turn_anticipation(self, speed: float, course: float) -> float:
        """Distance before the end of the active leg at which it is left (the paper has none), m.

        Only when the next leg is a crosswind leg, i.e. one whose line the boat tracks with ILOS
        (classified as :func:`classify_leg_zone` would on entering it, on the slowly filtered
        wind; a leg entered without a trusted wind starts crosswind too). A zigzag leg tolerates
        +-d_c about its line and its first board is chosen from the side the boat is on (note
        11), so there is nothing to anticipate, and starting it early would only begin it off the
        line. Fly-by geometry: a turn through theta on a circle of radius R = U / turn_rate
        meets the new line R tan(theta/2) after the corner, so it must start that far before it.
        theta is the larger of the turn between the two legs and the turn from the boat's course
        (heading + beta_s) onto the next leg: a boat arriving on a zigzag board 30 deg off its
        leg may have to turn 120 deg, not 90. Bounded by ``turn_anticipation_max``; 0 when
        ``turn_rate`` is 0 or on the last leg.
        """
        p = self.params
        path = self._path
        if p.turn_rate <= 0.0 or not path.initialised or path.complete \
                or path.leg_index + 1 >= len(path.legs):
            return 0.0
        leg, following = path.legs[path.leg_index], path.legs[path.leg_index + 1]
        # Leg.degenerate inline (every step).
        if following.length < DEGENERATE_LEG_LENGTH_M or leg.length < DEGENERATE_LEG_LENGTH_M:
            return 0.0
        if self._wind_zone.valid:
            # The cones as locals, not unpacked into the call (*args costs a call's worth).
            upwind_cone, downwind_cone = self._zone_cones()
            zone = classify_leg_zone(following.path_angle,
                                     true_wind_toward(self._wind_zone.direction),
                                     upwind_cone, downwind_cone)
            if zone != "crosswind":
                return 0.0
        # abs(remainder(x, 2 pi)) is abs(wrap_angle(x)), without the call.
        turn = abs(math.remainder(following.path_angle - leg.path_angle, TWO_PI))
        turn_from_course = abs(math.remainder(following.path_angle - course, TWO_PI))
        if turn_from_course > turn:                  # max(), as a comparison
            turn = turn_from_course
        distance = speed / p.turn_rate * math.tan(0.5 * turn)
        return distance if distance < p.turn_anticipation_max else p.turn_anticipation_max

    def _psi_tw(self, nav: NavState) -> float:
        """psi_tw reported in the output: the heading filter's, else the raw conversion (note 1)."""
        if self._wind_heading.valid:
            return true_wind_toward(self._wind_heading.direction)
        return true_wind_toward(nav.true_wind_from) if math.isfinite(nav.true_wind_from) else 0.0

    def _output(self, heading_ref: float, zone: str, tack_side: int, events: list,
                psi_tw: float) -> GuidanceOutput:
        path = self._path
        leg_index = path.leg_index
        # By position, in the fields' order (the name as a comment where the value's differs):
        # a call with 18 keywords costs as much again as building the record (CPython 3.11).
        # PathTracker.leg and target_index inline.
        return GuidanceOutput(
            heading_ref,
            self._rate.rate,                    # heading_ref_rate
            zone,
            path.cross_track_error,
            path.along_track_error,
            path.legs[leg_index].path_angle,
            path.speed_ref,
            self._set_speed,
            leg_index,
            leg_index + 1,                      # target_index
            path.distance_to_target,
            path.bearing_to_target,
            tack_side,
            psi_tw,                             # true_wind_toward
            tuple(events),
            path.complete,                      # mission_complete
            self._sail_ease,
            self.seamanship.state,              # recovery
        )
