"""Guidance the way ArduPilot Rover sails (``Rover/sailboat.cpp``, learnt from its logic, not
copied), for side-by-side comparison with the composite ILOS (docs/guidance.md)."""
from __future__ import annotations

import math

from autopilot.guidance import upwind_heading
from autopilot.guidance_base import GuidanceBase
from autopilot.path import wrap_angle
from autopilot.types import TACK, GuidanceOutput, NavState


# ---------------------------------------------------------------------------------------------
# Baseline: ArduPilot Rover sailboat navigation
# ---------------------------------------------------------------------------------------------
class BaselineGuidance(GuidanceBase):
    """Guidance the way ArduPilot Rover sails, for side-by-side comparison.

    Parameters
    ----------
    params : GuidanceParams, optional
        Uses ``no_go_angle`` (SAIL_NOGO_DEG) and the ``baseline_*`` fields; the path, waypoint
        switching, u_d and x_e are the same machinery as :class:`CompositeILOS`, so the outputs
        mean the same (the baseline controller does not regulate speed and may ignore u_d).

    Notes
    -----
    Logic (as in ArduPilot ``Rover/sailboat.cpp``, re-implemented from its description):

    1. Desired course: bearing to a point ``baseline_lookahead`` ahead of the boat's projection on
       the track, clamped at the target waypoint (pure pursuit, L1-like). No sideslip compensation.
    2. If the desired heading is more than no-go + pad off the true wind (FROM) and no tack is in
       progress: steer it (zone "crosswind"). Downwind too: no special handling, the boat runs
       dead downwind if the track says so; "downwind" is never reported.
    3. Otherwise (zone "upwind"): the current tack comes from the apparent wind (+ from starboard
       = starboard tack, +1), kept inside a dead zone around the bow. If the desired heading is
       outside the no-go cone but inside the pad, steer it unless it lies on the other tack, in
       which case tack. Tack also when |y_e| >= ``baseline_xtrack_max``, the current tack's
       close-hauled heading takes the boat further out and the other one brings it back (the sign
       of dy_e/dt on each heading; ArduPilot's sign test assumes a track into the wind). A tack
       needs ``baseline_tack_retry`` since the last one ended and U >= ``tack_min_speed`` (the
       same permission, with hysteresis, as the composite law's); it targets the other tack's
       close-hauled heading (wind -+ no-go) and ends within ``baseline_tack_accuracy`` of it, or
       is given up after ``baseline_tack_timeout`` (back to the tack the apparent wind says the
       boat is on). Between tacks the boat sails close-hauled on the current tack: heading =
       wind FROM -+ no-go (starboard: -).

    ``tack_side`` is +1 when heading_ref lies on the starboard tack (wind over the starboard
    bow: the same side as zeta = +1 of the composite law's Eq. 25), -1 on port, 0 when steering the
    desired course directly.
    """

    # The tack speed from the polar alone (TACK_SPD_STEADY is not used): with the bound the
    # baseline's light-air tacks stalled (reduced envelope, 4.5 m/s, sea state 3: legs 45 deg off
    # the wind took 3.3-3.6 times their polar time, against 1.5-2.0 beating them on one board).
    _steady_tack_speed = False

    def _reset_law_state(self) -> None:
        self._tacking = False
        self._tack_heading = 0.0
        self._tack_side = 0                # tack the boat is tacking onto (+1 starboard, -1 port)
        self._tack_start = -math.inf
        self._tack_clear = -math.inf
        self._current_tack = 0             # +1 starboard, -1 port, 0 unknown
        self._mode = None                  # last heading source, for the rate's discontinuities
        self._tacks = 0

    @property
    def tacking(self) -> bool:
        """True while a tack is in progress."""
        return self._tacking

    def update(self, nav: NavState, dt: float) -> GuidanceOutput:
        """One guidance period (same contract as :meth:`CompositeILOS.update`)."""
        p = self.params
        speed, _, events, switched = self._begin(nav, dt)
        path = self._path
        leg = path.leg
        psi_tw = self._psi_tw(nav)

        # 1. L1-like desired course: pure pursuit of a point ahead on the track.
        along = leg.along(nav.north, nav.east) + p.baseline_lookahead
        if not path.complete and along > leg.length:
            along = leg.length
        aim_n = leg.start_north + along * leg.unit_north - nav.north
        aim_e = leg.start_east + along * leg.unit_east - nav.east
        desired = math.atan2(aim_e, aim_n) if math.hypot(aim_n, aim_e) > 1e-9 else leg.path_angle

        if not self._wind_heading.valid:
            heading_ref, mode, tack_side = desired, "direct", 0
        else:
            wind_from = upwind_heading(psi_tw)
            heading_ref, mode, tack_side = self._sail(nav, desired, wind_from,
                                                      path.cross_track_error, leg.path_angle,
                                                      events)
        zone = "crosswind" if mode == "direct" else "upwind"
        if TACK in events:
            # Tack target: the other tack's close-hauled heading, bow on side -tack_side.
            self.seamanship.tack_started(self._time, -self._tack_side)
        heading_ref, _, changed = self._supervise(nav, heading_ref, speed, events)
        if self.seamanship.tack_failed and self._tacking:
            self._tacking = False            # back to the tack the apparent wind says
            self._tack_clear = self._time
        discontinuity = switched or mode != self._mode or TACK in events or changed
        self._mode = mode
        self._rate.update(heading_ref, dt, discontinuity)
        return self._output(heading_ref, zone, tack_side, events, psi_tw)

    def _update_current_tack(self, nav: NavState, wind_from: float) -> int:
        p = self.params
        awa = nav.apparent_wind_angle
        if math.isfinite(awa) and awa > p.baseline_tack_dead_zone:
            self._current_tack = 1
        elif math.isfinite(awa) and awa < -p.baseline_tack_dead_zone:
            self._current_tack = -1
        elif self._current_tack == 0:
            # No usable apparent wind yet: the side the true wind comes from.
            self._current_tack = -1 if wrap_angle(wind_from - nav.heading) < 0.0 else 1
        return self._current_tack

    def _sail(self, nav: NavState, desired: float, wind_from: float, y_e: float, psi_r: float,
              events: list) -> tuple[float, str, int]:
        p = self.params
        no_go = p.no_go_angle
        # > 0: the desired heading has the wind on its starboard side
        off_wind = wrap_angle(wind_from - desired)
        current = self._update_current_tack(nav, wind_from)
        starboard_heading = wrap_angle(wind_from - no_go)
        port_heading = wrap_angle(wind_from + no_go)
        if self._tacking:
            target = self._tack_heading
            side = self._tack_side
            if abs(wrap_angle(target - nav.heading)) <= p.baseline_tack_accuracy:
                self._tacking = False
                self._tack_clear = self._time
            elif self._time - self._tack_start > p.baseline_tack_timeout:
                # The tack failed (ArduPilot gives up after its timeout): back to the tack the
                # apparent wind says the boat is on, close-hauled, and retry later.
                self._tacking = False
                self._tack_clear = self._time
                return (starboard_heading, "close_hauled", 1) if current == 1 else (
                    port_heading, "close_hauled", -1)
            else:
                return target, "tacking", side
        if abs(off_wind) > no_go + p.baseline_no_go_pad:
            return desired, "direct", 0

        should_tack = False
        if abs(off_wind) > no_go:
            # Inside the pad: the desired heading is sailable; tack only if it is on the other tack
            # and getting there turns the bow (not the stern) through the wind.
            new_tack = -1 if off_wind < 0.0 else 1
            if new_tack != current:
                awa = nav.apparent_wind_angle if math.isfinite(nav.apparent_wind_angle) else 0.0
                should_tack = abs(awa) + abs(off_wind) < math.pi
            if not should_tack:
                return desired, "pad", new_tack
        if not should_tack and p.baseline_xtrack_max > 0.0 and abs(y_e) >= p.baseline_xtrack_max:
            # ArduPilot tacks at SAIL_XTRACK_MAX when the current tack takes the boat further
            # out. Its test (starboard tack with y_e > 0 ...) assumes a track into the wind; here
            # the sign of dy_e/dt = U sin(heading - psi_r) on each close-hauled heading decides,
            # which holds on any track: tack only if the current board opens |y_e| and the other
            # one closes it (never from a board that is already bringing the boat back).
            here = starboard_heading if current == 1 else port_heading
            there = port_heading if current == 1 else starboard_heading
            opening = math.sin(here - psi_r) * y_e > 0.0
            closing_other = math.sin(there - psi_r) * y_e < 0.0
            should_tack = opening and closing_other
        # ArduPilot: not within TACK_RETRY of the last tack; here also not below tack_min_speed
        # (a 25.9 t yacht that tacks at 1 m/s stops in irons).
        if should_tack and self._time - self._tack_clear > p.baseline_tack_retry \
                and self._may_tack and not self.seamanship.recovering:
            self._tack_side = -current
            self._tack_heading = port_heading if current == 1 else starboard_heading
            self._tacking = True
            self._tack_start = self._time
            self._tacks += 1
            events.append(TACK)
            return self._tack_heading, "tacking", self._tack_side
        if current == 1:
            return starboard_heading, "close_hauled", 1
        return port_heading, "close_hauled", -1

    def diagnostics(self) -> dict:
        """Internal state for logs."""
        return {
            "eta": self._path.eta if self._path is not None else math.nan,
            "tacking": 1.0 if self._tacking else 0.0,
            "current_tack": float(self._current_tack),
            "tacks": float(self._tacks),
        }
