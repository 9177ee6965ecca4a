"""The paper's composite ILOS guidance (Zhang et al., Eqs. 14-27, 31, 35): crosswind ILOS with
sideslip compensation, upwind and downwind zigzags (docs/guidance.md)."""
from __future__ import annotations

import math

from autopilot.guidance import (classify_leg_zone, schmitt_tack_side, true_wind_toward,
                                upwind_heading)
from autopilot.guidance_base import GuidanceBase
from autopilot.path import wrap_angle
from autopilot.seamanship import HEAD_TO_WIND
from autopilot.types import GYBE, TACK, GuidanceOutput, NavState
from navlib.angles import TWO_PI

# Where only the magnitude of a wrapped angle counts: abs(remainder(x, 2 pi)) is
# abs(wrap_angle(x)) exactly (the two differ only at -pi, which wrap_angle moves to +pi),
# without the call, which costs more than the wrap.
_remainder = math.remainder


#: The zigzag corridor near a leg's end is never narrower than this fraction of the end
#: waypoint's acceptance radius (docs/guidance.md#finish-on-the-point): the last board then
#: crosses the perpendicular through the waypoint inside the radius, and the tacks stay a board
#: apart (a tack every few metres would only be delayed by TACK_MIN_TIME).
FINISH_FLOOR_FRACTION = 0.5


# ---------------------------------------------------------------------------------------------
# Composite ILOS (the paper)
# ---------------------------------------------------------------------------------------------
#: The turn radius learning's watch (TACK_RAD_LEARN): the excursion has peaked once |y_e| is
#: this far back from its farthest, m; it is given up after this long, s; a manoeuvre is learned
#: from only if its board crossed the path at 37 deg or more (1 - cos = 0.2: on a shallower board
#: the arc term is a few metres and the excursion says little about the radius); the radius moves
#: this fraction of the way to each observation, and stays within these multiples of its start.
_WATCH_PEAK_DROP = 1.0
_WATCH_MAX = 60.0
_ARC_MIN = 0.2
_RADIUS_WEIGHT = 0.5
_RADIUS_RANGE = (0.5, 2.0)
#: The arc term fades out below this |sin| of the course's angle to the path: a boat heading back
#: along the path (near 180 deg) has no defined outward side.
_ARC_SIN_FULL = 0.5
#: Wearing ship (TACK_WEAR_TIME), the heading asked for is this far ahead of the bow, away from
#: the wind: a turn the heading controller makes at its full rate.
_WEAR_STEP = math.radians(60.0)


def turn_arc(lateral_rate: float, along_rate: float) -> float:
    """1 - cos phi, phi the angle of the over-ground velocity (``lateral_rate``, ``along_rate``,
    m/s, across and along the path) to the path: a turn of radius R back to parallel with the
    path goes R times this further across it; 0 with no speed."""
    return _arc_at(along_rate, math.hypot(lateral_rate, along_rate))


def _arc_at(along_rate: float, speed: float) -> float:
    """:func:`turn_arc` given the over-ground speed ``speed`` = hypot(lateral, along), m/s."""
    return 1.0 - along_rate / speed if speed > 0.0 else 0.0


def maneuver_excursion(lateral_rate: float, along_rate: float, lead_time: float,
                       radius: float) -> float:
    """How far the boat goes on across the path after the trigger of a tack or gybe, m (signed:
    the direction it is moving across the path).

    ``lead_time * lateral_rate`` while the turn gets going (TACK_LEAD), plus the arc of a turn of
    ``radius`` from the present course to parallel with the path, ``radius * (1 - cos phi)``
    with phi the course's angle to the path (TACK_RADIUS, GYBE_RADIUS; not in the paper; fitted
    on 130 tacks and gybes over 4-14 m/s, docs/guidance.md#param-tack-radius).

    Parameters
    ----------
    lateral_rate, along_rate : float
        Over-ground velocity across and along the path, m/s.
    lead_time : float
        s.
    radius : float
        m.
    """
    speed = math.hypot(lateral_rate, along_rate)
    if speed <= 0.0:
        return 0.0
    sin_phi = abs(lateral_rate) / speed
    arc = radius * _arc_at(along_rate, speed)       # the speed at hand: one hypot a step
    if sin_phi < _ARC_SIN_FULL:
        arc *= sin_phi / _ARC_SIN_FULL
    return lead_time * lateral_rate + (arc if lateral_rate >= 0.0 else -arc)


class CompositeILOS(GuidanceBase):
    """The paper's composite ILOS guidance: crosswind ILOS, upwind and downwind zigzags.

    Parameters
    ----------
    params : GuidanceParams, optional
        Defaults are the paper's (52).

    Notes
    -----
    Per leg: the zone is classified from the leg's path angle against the (slowly filtered) true
    wind, with hysteresis (notes 1, 9); on entering a leg the ILOS integral y_int is reset and zeta
    is initialised (note 11). Per update (time k):

    * crosswind: psi_d = psi_r - atan((y_e + sigma y_int)/Delta) - beta_s (18), (20); then
      y_int += dt Delta y_e / ((y_e + sigma y_int)^2 + Delta^2) (19), explicit Euler (the rate is
      bounded by |y_e|/Delta, well inside stability at any control period). y_int integrates only
      on crosswind stretches (it is meaningless while zigzagging).
    * upwind: zeta from the Schmitt trigger (24) with d_c1 on the cross-track error plus the
      manoeuvre's excursion (``maneuver_excursion``), at most one flip per
      ``min_maneuver_interval`` and none below ``tack_min_speed``; psi_d = wrap(psi_tw + pi) -
      zeta theta (25) without its -beta_s term
      (``cone_on_heading``), theta = theta_max except for the board on the leg's side of the wind
      when the leg lies within ``zigzag_min_crossing`` of the cone edge or in the hysteresis band
      beyond it.
    * downwind: the same with d_c2, psi_d = psi_tw - zeta vartheta (27).

    With ``cone_on_heading`` off, beta_s in (25)/(27) makes the COURSE over ground sit at theta_max
    (vartheta_max) off the wind, as the paper writes it; the heading is then pinched by the
    leeway (8-13 deg close-hauled on this yacht), which stalls it. Legs are left early before a
    turn onto a crosswind leg (``turn_rate``); beta_s is low-passed (``sideslip_time_constant``).
    """

    def _reset_law_state(self) -> None:
        self._zone: str | None = None       # zone held on the active leg (None: not yet decided)
        self._zone_from_wind = False        # the held zone was decided with a trusted wind
        self._zeta = 0                      # zeta of (24)/(26); 0 = not initialised on this leg
        self._y_int = 0.0                   # y_int of (19), m
        self._clamp_side = [0, 0]           # side of the no-go / dead-run clamp (+-1, 0 = off)
        self._last_maneuver_time = -math.inf   # s, guidance time of the last tack or gybe
        # Turn radius of the trigger's prediction, m, per zone (TACK_RADIUS, GYBE_RADIUS, learned
        # with TACK_RAD_LEARN), and the manoeuvre watched for it: (zone, side it was heading out
        # to, side * y_e at the start, side * dy_e/dt then, 1 - cos of its course's angle to the
        # path then, the farthest side * y_e since, start time).
        self._radius = {"upwind": self.params.tack_radius,
                        "downwind": self.params.gybe_radius}
        self._turn_watch = None
        self._wear_wait = 0.0               # s a crosswind tack has been wanted (TACK_WEAR_TIME)
        self._wearing = False               # wearing ship instead of that tack
        self._tacks = 0
        self._gybes = 0

    @property
    def integral_state(self) -> float:
        """y_int of Eq. (19), m."""
        return self._y_int

    @property
    def zone(self) -> str | None:
        """The zone held on the active leg (None before the first update)."""
        return self._zone

    @property
    def maneuver_counts(self) -> tuple[int, int]:
        """(tacks, gybes) since the last set_path or reset."""
        return self._tacks, self._gybes

    def update(self, nav: NavState, dt: float) -> GuidanceOutput:
        """One guidance period.

        Parameters
        ----------
        nav : NavState
            The navigation estimate; position and heading must be finite.
        dt : float
            Time since the previous update, s, >= 0 (0: evaluate without integrating).

        Returns
        -------
        GuidanceOutput
        """
        p = self.params
        speed, beta, events, switched = self._begin(nav, dt)
        self._board_wind_speed(nav, dt)
        first = self._zone is None
        if switched:
            # New leg: zone decided afresh, zeta re-initialised, ILOS integral reset.
            self._zone = None
            self._zone_from_wind = False
            self._zeta = 0
            self._y_int = 0.0
            self._clamp_side = [0, 0]
            self._turn_watch = None
        path = self._path
        leg = path.legs[path.leg_index]         # PathTracker.leg inline
        psi_r = leg.path_angle
        y_e = path.cross_track_error

        # Zone of the leg (notes 1, 9), on the slowly filtered wind.
        previous = self._zone
        if self._wind_zone.valid:
            upwind_cone, downwind_cone = self._zone_cones()    # locals: *args costs a call
            zone = classify_leg_zone(psi_r, true_wind_toward(self._wind_zone.direction),
                                     upwind_cone, downwind_cone, p.zone_margin,
                                     previous if self._zone_from_wind else None)
            self._zone_from_wind = True
        else:
            zone = previous if previous is not None else "crosswind"
        zone_changed = zone != previous
        if zone_changed:
            self._zeta = 0
        self._zone = zone

        discontinuity = first or switched or zone_changed
        psi_tw = self._psi_tw(nav)
        if zone == "crosswind":
            heading_ref = self._crosswind_heading(nav, psi_r, y_e, beta, psi_tw, speed, dt,
                                                  events)
            tack_side = 0
        else:
            upwind = zone == "upwind"
            wind_axis = upwind_heading(psi_tw) if upwind else psi_tw
            # Board angle: the paper's cone, or the polar's best VMG angle where it is wider
            # (SAIL_VMG_BOARDS, not in the paper): in light air this yacht makes its best VMG at
            # 50-55 deg off the wind, with 35 % more speed than at 45 deg, which also carries it
            # through its tacks.
            tws = self._board_tws
            # Footing in a seaway (SAIL_FOOT_MAX) widens the upwind boards, not the zone cones.
            cone = (self.seamanship.zigzag_board_angle(tws) if upwind
                    else self.seamanship.downwind_board_angle(tws))
            distance = p.tack_distance if upwind else p.gybe_distance
            # Board half angles: the paper's cone; the board on the leg's side of the wind axis
            # (zeta = near) is widened only where the leg lies within zigzag_min_crossing of the
            # cone edge, or beyond it inside the hysteresis band, so that it still crosses the path.
            off_axis = wrap_angle(psi_r - wind_axis)
            near = -1 if off_axis > 0.0 else 1
            widened = abs(off_axis) + p.zigzag_min_crossing
            # max(cone, widened) as a comparison (the builtin costs ten times as much).
            near_half = widened if off_axis != 0.0 and widened > cone else cone
            half_plus = near_half if near == 1 else cone        # half angle of the zeta = +1 board
            half_minus = near_half if near == -1 else cone      # and of the zeta = -1 board
            # beta_s in (25)/(27) only in the printed course form (cone_on_heading off).
            leeway = 0.0 if p.cone_on_heading else beta
            zeta = self._zeta
            if zeta == 0:
                zeta = self._initial_zeta(y_e, nav.heading, wind_axis, half_plus, half_minus,
                                          leeway)
                discontinuity = True
            else:
                # (24) / (26) on the cross-track error the boat reaches once it has turned
                # (deviation, TACK_LEAD, TACK_RADIUS): it keeps moving out while it turns.
                lateral_rate, along_rate = self._track_rates(nav, psi_r, speed, beta)
                self._learn_radius(zone, y_e)
                predicted = y_e + maneuver_excursion(lateral_rate, along_rate,
                                                     p.maneuver_lead_time, self._radius[zone])
                corridor = self._finish_corridor(nav, distance, zeta, off_axis, half_plus,
                                                 half_minus)
                candidate = schmitt_tack_side(predicted, corridor, zeta)
                since_last = self._time - self._last_maneuver_time
                if upwind and candidate != zeta and since_last >= p.min_maneuver_interval:
                    self._tack_due = True       # (TACK_STEADY_WAIT)
                # A due tack also waits until the boat is fast enough to carry it through.
                if (candidate != zeta and since_last >= p.min_maneuver_interval
                        and (not upwind or self._may_tack
                             or self._urgent_tack(zeta, predicted, corridor, speed))
                        and not self.seamanship.recovering):
                    zeta = candidate
                    self._last_maneuver_time = self._time
                    discontinuity = True
                    side = 1.0 if lateral_rate > 0.0 else -1.0
                    self._turn_watch = (zone, side, side * y_e, side * lateral_rate,
                                        turn_arc(lateral_rate, along_rate),
                                        side * y_e, self._time)
                    if upwind:
                        self._tacks += 1
                        events.append(TACK)
                        # On board zeta the bow sits at -zeta theta off the wind axis (25).
                        self.seamanship.tack_started(self._time, -zeta)
                    else:
                        self._gybes += 1
                        events.append(GYBE)
            self._zeta = zeta
            # (25): psi_d = wrap(psi_tw + pi) - zeta theta - beta_s
            # (27): psi_d = psi_tw - zeta vartheta - beta_s
            # Deviation (SAIL_CONE_HDG, default): without the -beta_s term, so that the HEADING,
            # which sets the apparent wind over the bow, sits theta (vartheta) off the wind axis;
            # the course then lies the leeway further off, which widens the boards slightly.
            heading_ref = wrap_angle(wind_axis - zeta * (half_plus if zeta == 1 else half_minus)
                                     - leeway)
            tack_side = zeta
        heading_ref, _, changed = self._supervise(nav, heading_ref, speed, events)
        if self.seamanship.tack_failed and zone == "upwind" and self._zeta != 0:
            # The tack did not come through (timeout, or irons on the way): back to the old board;
            # the next tack waits min_maneuver_interval and the tack speed again.
            self._zeta = -self._zeta
            self._last_maneuver_time = self._time
            # Learn the radius only from tacks that came through: the excursion of a failed one
            # is the boat sagging back on its old board, not the overshoot of a turn.
            self._turn_watch = None
        self._rate.update(heading_ref, dt, discontinuity or changed)
        return self._output(heading_ref, zone, tack_side, events, psi_tw)

    def _urgent_tack(self, zeta: int, predicted: float, corridor: float, speed: float) -> bool:
        """Whether a due zigzag tack the boat is too slow for may start all the same (not in the
        paper): its predicted excursion lies TACK_URG_M beyond the band and U is at least
        TACK_URG_RATIO of the tack speed (no hysteresis), never below TACK_MIN_SPD.

        On a board crossing the path at 80 deg in 14 m/s and a sea state 6 the speed comes and
        goes with the waves; a tack that waited 6 s for it went 60 m out
        (docs/guidance.md#param-tack-urg-m).
        """
        p = self.params
        if p.tack_urgent_dist <= 0.0 or -zeta * predicted < corridor + p.tack_urgent_dist:
            return False
        need = p.tack_urgent_ratio * self._tack_speed
        return speed >= (need if need > p.tack_min_speed else p.tack_min_speed)

    def _learn_radius(self, zone: str, y_e: float) -> None:
        """Learn the trigger's turn radius from the manoeuvre watched (TACK_RAD_LEARN; not in the
        paper).

        Once the excursion after a tack or gybe has peaked (or after 60 s), the radius that
        explains it, (excursion - TACK_LEAD x lateral speed at the start) / (1 - cos phi) with phi
        the course's angle to the path at the start, moves the zone's radius half way toward it,
        within [0.5, 2] x its start value (docs/guidance.md#param-tack-radius).
        """
        watch = self._turn_watch
        if watch is None:
            return
        w_zone, side, start, rate, arc, peak, since = watch
        now = side * y_e
        if w_zone != zone:
            self._turn_watch = None
            return
        if now > peak:
            self._turn_watch = (w_zone, side, start, rate, arc, now, since)
            return
        if now > peak - _WATCH_PEAK_DROP and self._time - since < _WATCH_MAX:
            return
        self._turn_watch = None
        p = self.params
        if not p.maneuver_radius_learn or arc < _ARC_MIN:
            return
        initial = p.tack_radius if zone == "upwind" else p.gybe_radius
        low, high = _RADIUS_RANGE[0] * initial, _RADIUS_RANGE[1] * initial
        observed = (peak - start - p.maneuver_lead_time * rate) / arc
        learned = self._radius[zone] + _RADIUS_WEIGHT * (observed - self._radius[zone])
        self._radius[zone] = low if learned < low else (high if learned > high else learned)

    def _finish_corridor(self, nav: NavState, distance: float, zeta: int, off_axis: float,
                         half_plus: float, half_minus: float) -> float:
        """Half width of the zigzag corridor for the Schmitt trigger (24)/(26), m: d_c on the open
        leg, narrowed near the leg's end to the lay line of the board the boat would tack onto,
        never below half the end waypoint's acceptance radius (docs/guidance.md#finish-on-the-point).

        With zeta = +1 the boat heads for -y_e and tacks onto the zeta = -1 board, which crosses
        the path at half_minus - off_axis; with s the along-track distance to the leg's end, that
        board fetches the end point from y_e = -s tan(half_minus - off_axis). The heading's angle
        is used (the course lies the leeway further off the wind): it underestimates the lay
        line, so the boat tacks a little early, never overstands the mark.
        """
        path = self._path
        leg = path.leg
        to_go = leg.length - leg.along(nav.north, nav.east)
        crossing = (half_minus - off_axis) if zeta == 1 else (half_plus + off_axis)
        # Only over the finish, the last d_c / tan(board half angle) of the leg: on a leg skewed
        # to the cone edge the near board crosses the path at a few degrees and its lay line
        # would narrow the corridor hundreds of metres out (a tack every board on the way).
        narrower = half_minus if half_minus < half_plus else half_plus    # min(), compared
        if (not 0.0 < crossing < 0.5 * math.pi
                or to_go * math.tan(narrower) >= distance):
            return distance
        floor = FINISH_FLOOR_FRACTION * path.target_radius
        return min(distance, max(floor, to_go * math.tan(crossing)))

    def _crosswind_heading(self, nav: NavState, psi_r: float, y_e: float, beta: float,
                           psi_tw: float, speed: float, dt: float, events: list) -> float:
        p = self.params
        delta, sigma = p.lookahead_distance, p.integral_gain
        shifted = y_e + sigma * self._y_int
        course = psi_r - math.atan(shifted / delta)                     # (18) without beta_s
        # (19): dy_int/dt = Delta y_e / ((y_e + sigma y_int)^2 + Delta^2)
        y_int_before = self._y_int
        increment = dt * delta * y_e / (shifted * shifted + delta * delta)
        self._y_int += increment
        heading_ref = wrap_angle(course - beta)                          # (18), (20)
        if not (p.ilos_no_go_clamp and self._wind_heading.valid):
            return heading_ref
        unclamped = heading_ref
        heading_ref = self._clamp_crosswind_heading(nav, psi_r, course, beta, psi_tw,
                                                    heading_ref, dt, events)
        if (p.ilos_anti_windup and abs(_remainder(heading_ref - unclamped, TWO_PI)) > 1e-9
                and increment * y_int_before >= 0.0):
            # Not in the paper (ILOS_ANTIWINDUP, docs/guidance.md#ilos-anti-windup): while the
            # heading is held off the ILOS law (no-go clamp, or no tack without way on) the
            # integral may only unwind; grown, it swung the course 60-90 deg off the leg once free.
            self._y_int = y_int_before
        return heading_ref

    def _clamp_crosswind_heading(self, nav: NavState, psi_r: float, course: float, beta: float,
                                 psi_tw: float, heading_ref: float, dt: float,
                                 events: list) -> float:
        """The ILOS heading held out of the no-go and dead-run cones, and short of a tack the
        boat has no way on for (ILOS_NOGO_CLAMP, TACK_MIN_SPD), or wearing ship once that tack
        has waited TACK_WEAR_TIME, rad."""
        p = self.params
        # Not in the paper (ILOS_NOGO_CLAMP): never steer closer to the wind than theta_max, nor
        # closer to the dead run than vartheta_max, or than the leg itself where the leg lies
        # inside a cone (only in the hysteresis band). With cone_on_heading (default) the clamp
        # acts on the heading psi_d = course - beta_s, as the zigzag boards do; otherwise on the
        # course, as the paper's cones are written. The side of the cone is the side of the ILOS
        # COURSE (where the boat wants to go), held with a zone_margin hysteresis: a heading-based
        # side would flip with the sideslip when the course lies near the axis.
        # The dead-run side is held only ILOS_RUN_DEG off the run: the dead-run cone bounds the
        # zigzag's VMG, not what the boat can sail, and at its edge a broad reach could not
        # correct a cross-track error toward the run (10 m off in 14 m/s, wind 30 deg off the run).
        upwind = upwind_heading(psi_tw)
        # The upwind edge is the zigzag boards' angle (theta_max, or the polar's best VMG angle
        # where wider, plus the footing in a seaway): a leg whose line lies upwind of the boat
        # is joined on the board a beat would sail, not pinched at theta_max (4 m/s, sea state
        # 3: 1 m/s at 45 deg; docs/seamanship.md#vmg-boards).
        no_go = (p.no_go_angle if self._board_tws is None
                 else self.seamanship.zigzag_board_angle(self._board_tws))
        # min() as comparisons (the builtin costs ten times as much with two arguments).
        run_cone = (p.run_clamp_angle if p.run_clamp_angle < p.dead_run_angle
                    else p.dead_run_angle)
        for index, (axis, cone) in enumerate(((upwind, no_go), (psi_tw, run_cone))):
            leg_off = abs(_remainder(psi_r - axis, TWO_PI))
            limit = leg_off if leg_off < cone else cone
            clamped = heading_ref if p.cone_on_heading else course
            if abs(_remainder(clamped - axis, TWO_PI)) >= limit:
                self._clamp_side[index] = 0
                continue
            off_course = wrap_angle(course - axis)
            side = self._clamp_side[index]
            if side == 0 or (side * off_course < 0.0 and abs(off_course) > p.zone_margin):
                side = -1 if off_course < 0.0 else 1
            self._clamp_side[index] = side
            edge = wrap_angle(axis + side * limit)
            heading_ref = edge if p.cone_on_heading else wrap_angle(edge - beta)
        # No tack below tack_min_speed (not in the paper): if reaching heading_ref turns the bow
        # through the wind and the boat is too slow to carry it through, stay close-hauled on the
        # current tack until it has the speed (in-irons prevention, as a helmsman would).
        heading_off = wrap_angle(nav.heading - upwind)
        ref_off = wrap_angle(heading_ref - upwind)
        through_wind = (heading_off * ref_off < 0.0 and abs(heading_off) >= HEAD_TO_WIND
                        and abs(heading_off) + abs(ref_off) < math.pi)
        if through_wind:
            self._tack_due = True               # until the bow is through (TACK_STEADY_WAIT)
        if not through_wind:
            self._wear_wait = 0.0
            self._wearing = False
            return heading_ref
        # The wait runs while the tack is wanted, with or without the speed: in light air the boat
        # reached the speed, turned up, lost it before the wind and bore away again, every 35 s.
        self._wear_wait += dt
        if self._may_tack and not self._wearing:      # once wearing, the turn is carried through
            return heading_ref
        side = -1.0 if heading_off < 0.0 else 1.0
        if 0.0 < p.wear_wait <= self._wear_wait:
            # Wear ship (TACK_WEAR_TIME, not in the paper): the tack has waited this long for a
            # speed the boat does not make, so turn the other way, bearing away through the dead
            # run, which needs no way on. Stalled close-hauled at 0.8-1.1 m/s in 4 m/s of wind
            # after a corner, the boat waited 470 s for 1.1 m/s. Bearing away in steps ahead
            # of the bow; once the short turn to the ILOS heading no longer crosses the wind
            # (through_wind false) the ILOS heading takes over, the rest of the turn by the run.
            if not self._wearing:
                self._wearing = True
                self._gybes += 1
                events.append(GYBE)
            return wrap_angle(upwind + side * (abs(heading_off) + _WEAR_STEP))
        # Footed off by TACK_FOOT_DEG to build the speed for the tack sooner.
        limit = min(p.no_go_angle, abs(wrap_angle(psi_r - upwind))) + p.tack_foot_angle
        return wrap_angle(upwind + side * limit)

    @staticmethod
    def _track_rates(nav: NavState, psi_r: float, speed: float,
                     beta: float) -> tuple[float, float]:
        """(dy_e/dt, dx_e/dt), m/s: the over-ground velocity across and along the path, Eq. (14)
        differentiated.

        From the GPS speed and course when finite, else from U and psi + beta_s (Eq. 16).
        """
        if math.isfinite(nav.sog) and math.isfinite(nav.cog):
            ground, course = nav.sog, nav.cog
        else:
            ground, course = speed, nav.heading + beta
        return ground * math.sin(course - psi_r), ground * math.cos(course - psi_r)

    def _initial_zeta(self, y_e: float, heading: float, wind_axis: float, half_plus: float,
                      half_minus: float, beta: float) -> int:
        """zeta on entering a zigzag leg (note 11): the board the boat is on.

        The board nearer the current heading, so that no tack is spent on entering the leg (a tack
        needs way on, and the boat may have none yet). If that board opens |y_e| beyond d_c the
        Schmitt trigger (24) tacks as soon as the boat has the speed for it
        (docs/seamanship.md#the-first-board-of-a-leg-is-the-one-the-boat-is-on).
        """
        plus = abs(wrap_angle(heading - (wind_axis - half_plus - beta)))
        minus = abs(wrap_angle(heading - (wind_axis + half_minus - beta)))
        return 1 if plus <= minus else -1

    def diagnostics(self) -> dict:
        """Internal state for logs: eta, y_int, zeta, filtered wind directions (FROM, rad)."""
        path = self._path
        return {
            "eta": path.eta if path is not None else math.nan,
            "y_int": self._y_int,
            "zeta": float(self._zeta),
            "wind_from_zone": self._wind_zone.direction if self._wind_zone.valid else math.nan,
            "wind_from_heading": (self._wind_heading.direction if self._wind_heading.valid
                                  else math.nan),
            "tacks": float(self._tacks),
            "gybes": float(self._gybes),
        }
