"""Seamanship on top of either guidance law: getting out of irons, tacking with way on.

Not in the paper (docs/seamanship.md, where the failures it answers and the measurements are). The
guidance laws assume the boat answers the helm; a 25.9 t yacht stopped with its bow in the no-go
cone does not. As a sailor would, this module eases the sheet, lets the bow fall off on the side it
is on, builds speed on a reach and comes back to the course; and it decides when a tack has the
way on it needs, from the boat's polar rather than a fixed speed.

:class:`Seamanship` is owned by the guidance (``autopilot.guidance_base.GuidanceBase``). Each period
it sees the navigation state and the guidance law's heading, and returns the heading to sail and a
sheet ease fraction for the controller (``GuidanceOutput.sail_ease``):

``sailing``
    pass through. Irons are detected when, for ``irons_time``, the speed U is below
    ``irons_speed_ratio`` of the polar's close-hauled speed in the present wind and either the bow
    is inside the no-go cone (|heading - wind| < theta_max) or the steering has stalled (heading
    error over 30 deg with the yaw rate under 1 deg/s), and the bow has not fallen off by 10 deg
    or more over that time.
``irons``
    heading ``theta_max + irons_bear_away`` off the wind on the side the bow is on when irons
    are detected (within HEAD_TO_WIND of the wind: the side the guidance asks for; kept: a
    seaway swings the bow about the wind), sheet fully eased; going astern
    the core reverses the helm. Once the bow is out of the cone, on either side, building on
    that side.
``building``
    15 deg free of the upwind boards, with the controller's own trim, until U reaches the tack speed (or
    ``irons_build_ratio`` of the polar speed at that angle, if less; or ``irons_build_timeout``);
    then back to ``sailing``.

Tacks: :meth:`tack_speed` is the speed a tack needs, ``tack_speed_ratio`` of the polar's
close-hauled speed in the present wind, never below ``tack_min_speed``. :meth:`tack_started`
arms a watch; the tack is complete once the bow has crossed the wind onto the new side, and has
failed if the boat gets into irons first or ``tack_timeout`` passes (:attr:`tack_failed`): the
guidance then goes back to the old board (and recovers from irons on it). A tack that stalls with
the bow HEAD_TO_WIND or more onto the new side has not failed: the boat stays on the new board.

Footing (:meth:`foot_angle`, SAIL_FOOT_MAX): the speed on the upwind boards against the polar's,
low-passed; while it is below SAIL_FOOT_RATIO the zigzag boards lie further off the wind.

Events (the process reports each by STATUSTEXT): ``irons`` (detected, recovering on a side),
``irons_recovered``, ``tack_failed``.
"""
from __future__ import annotations

import math

from autopilot.polar import SpeedPolar
from autopilot.types import IRONS as IRONS_EVENT
from autopilot.types import IRONS_RECOVERED, TACK_FAILED
from navlib.angles import TWO_PI, wrap_pi

SAILING, IRONS, BUILDING = "sailing", "irons", "building"

_FALL_OFF_MARGIN = math.radians(10.0)   # bow this far outside the cone: sheet back in
_STALL_HEADING_ERROR = math.radians(30.0)
_STALL_YAW_RATE = math.radians(1.0)
_BEAR_AWAY_ERROR = math.radians(10.0)   # heading this much short of a bear-away: ease
_BEAR_AWAY_EASE = 0.5                   # fraction of the attack angle eased then
_BUILD_FREE = math.radians(15.0)        # building speed this far off the boards
_BUILD_EARLY = math.radians(15.0)       # sheet in this far inside the cone edge (irons)
_FALLING_OFF = math.radians(10.0)       # bow this much further off over IRONS_TIME: not irons
# Bow this close to head to wind: turning to either side is no tack, so the side is the one the
# heading asked for (a start head to wind at rest chose its board from a 0.01 deg offset and
# spent 70 s recovering on the wrong board before its first tack).
HEAD_TO_WIND = math.radians(10.0)
# Light air (IRONS_SHEET_TWS): the sheet eased this long from the start of a recovery, then held
# in this long, in turn, s. Eased works in flat water (65 s), held in works in a sea (186 s);
# the autopilot does not know the sea, so it tries both, as a sailor would
# (docs/seamanship.md#irons).
_LIGHT_EASED_S = 90.0
_LIGHT_HELD_IN_S = 240.0
# Footing (SAIL_FOOT_MAX): the boat's speed on the upwind boards as a fraction of the polar's,
# averaged over this long (a few wave groups, and several of the boat's own speed responses), s.
_FOOT_TAU = 60.0
_ON_BOARD = math.radians(10.0)          # bow within this of the upwind board: on it
_BOARDS_CACHED = 8                      # _boards values kept (a step asks with 2-3 winds)



class Seamanship:
    """Irons detection and recovery, tack speed from the polar, failed-tack watch.

    Parameters
    ----------
    params : autopilot.guidance.GuidanceParams
        Uses ``no_go_angle``, ``tack_min_speed``, ``tack_speed_ratio``, ``tack_timeout`` and the
        ``irons_*`` fields.
    polar : SpeedPolar, optional
        The boat's polar (default: the packaged table of the simulated yacht).
    """

    def __init__(self, params, polar: SpeedPolar | None = None) -> None:
        self.params = params
        self.polar = polar if polar is not None else SpeedPolar.from_yaml()
        self._boards_cache = {}         # wind -> _boards' value for these two:
        self._boards_polar = None       # the polar and
        self._boards_params = None      # the parameter set the cached values belong to
        self.reset()

    def reset(self, keep_footing: bool = False) -> None:
        """Back to ``sailing``, no tack watched; the footing's speed ratio too unless
        ``keep_footing`` (a lost wind estimate does not calm the sea)."""
        if not keep_footing:
            self.board_speed_ratio = 1.0    # speed on the upwind boards / the polar's, low-passed
            self._ratio_time = None         # time of its last update, s
        self.state = SAILING
        self.side = 0                   # +1: bow clockwise of the wind (wind on the port bow)
        self._suspect_since = None      # time irons conditions started to hold, s
        self._suspect_off = 0.0         # |heading - wind| then, rad
        self._state_since = 0.0
        self._recovery_since = None     # time the recovery (irons, building) began, s
        self._tack = None               # (start time, new side) of the tack being watched
        self.tack_failed = False        # set for one period when a watched tack failed

    # ------------------------------------------------------------------------------------------
    def _boards(self, true_wind_speed: float) -> list:
        """[upwind board angle, downwind board angle, close-hauled polar speed] in this wind,
        computed once per wind value, polar and parameter set: guidance and this module ask
        for them several times per control step, with two or three wind estimates (the
        guidance's filtered one, the navigation's), so a few are kept. The cache is keyed on
        the exact wind speed and belongs to one polar and one (frozen) parameter set: it starts
        afresh when either is replaced. The speed is None until :meth:`close_hauled_speed`
        first asks for it: the guidance's filtered wind needs only the angles."""
        cache = self._boards_cache
        value = cache.get(true_wind_speed)
        if (value is not None and self._boards_polar is self.polar
                and self._boards_params is self.params):
            return value
        return self._compute_boards(true_wind_speed)

    #: :meth:`_boards` under a public name, for callers that want two of its values at once.
    board_values = _boards

    def _compute_boards(self, true_wind_speed: float) -> list:
        """:meth:`_boards`' value, computed and cached."""
        p = self.params
        cache = self._boards_cache
        if (len(cache) >= _BOARDS_CACHED or self._boards_polar is not self.polar
                or self._boards_params is not p):
            cache.clear()
            self._boards_polar, self._boards_params = self.polar, p
        if not p.vmg_boards:
            up, down = p.no_go_angle, p.dead_run_angle
        else:
            best_upwind, best_downwind = self.polar.best_vmg_angles(true_wind_speed)
            up = best_upwind if best_upwind > p.no_go_angle else p.no_go_angle
            best = math.pi - best_downwind
            down = best if best > p.dead_run_angle else p.dead_run_angle
        value = cache[true_wind_speed] = [up, down, None]
        return value

    def upwind_board_angle(self, true_wind_speed: float) -> float:
        """Angle off the wind of the upwind zigzag boards, rad: theta_max, or the polar's best
        VMG angle where that is wider (SAIL_VMG_BOARDS; light air: 55 deg at 4 m/s). The
        zigzag guidance sails them :meth:`foot_angle` further off."""
        return self._boards(true_wind_speed)[0]

    def zigzag_board_angle(self, true_wind_speed: float) -> float:
        """Angle off the wind the upwind zigzag boards are sailed at, rad: the board angle
        (:meth:`upwind_board_angle`) plus the footing in a seaway (:meth:`foot_angle`)."""
        return self._boards(true_wind_speed)[0] + self.foot_angle()

    def foot_angle(self) -> float:
        """How much further off the wind the upwind boards lie in a seaway, rad (SAIL_FOOT_MAX).

        The polar is the calm-water one; when the boat makes less than SAIL_FOOT_RATIO of it on
        the boards (waves stop it), it foots, as a sailor does, the more the slower: the full
        SAIL_FOOT_MAX at half the polar's speed.
        """
        p = self.params
        if p.foot_max <= 0.0:
            return 0.0
        deficit = (p.foot_ratio - self.board_speed_ratio) / (p.foot_ratio - 0.5)
        if deficit <= 0.0:
            return 0.0
        return p.foot_max * (deficit if deficit < 1.0 else 1.0)

    def _track_board_speed(self, time_s: float, off: float, speed: float,
                           true_wind_speed: float) -> None:
        """Low-pass the speed ratio on the upwind boards (sailing, no tack watched, on a board)."""
        last, self._ratio_time = self._ratio_time, time_s
        if (self.params.foot_max <= 0.0 or last is None or self._tack is not None
                or self.state != SAILING):
            return
        board = self.zigzag_board_angle(true_wind_speed)
        if abs(abs(off) - board) > _ON_BOARD or not math.isfinite(speed):
            return
        polar_speed = self.polar.speed(true_wind_speed, abs(off))
        if polar_speed <= 0.0:
            return
        dt = time_s - last
        if dt <= 0.0:
            return
        gain = dt / _FOOT_TAU if dt < _FOOT_TAU else 1.0
        self.board_speed_ratio += gain * (speed / polar_speed - self.board_speed_ratio)

    def downwind_board_angle(self, true_wind_speed: float) -> float:
        """Angle off the dead run of the downwind zigzag boards, rad: vartheta_max, or where the
        polar's best downwind VMG lies further from the dead run (SAIL_VMG_BOARDS)."""
        return self._boards(true_wind_speed)[1]

    def close_hauled_speed(self, true_wind_speed: float) -> float:
        """Polar speed on the upwind boards (:meth:`upwind_board_angle`) in this wind, m/s."""
        value = self._boards(true_wind_speed)
        speed = value[2]
        if speed is None:
            speed = value[2] = self.polar.speed(true_wind_speed, value[0])
        return speed

    def tack_speed(self, true_wind_speed: float) -> float:
        """Speed U a tack needs in this wind, m/s (see the module docstring)."""
        p = self.params
        need = p.tack_speed_ratio * self.close_hauled_speed(true_wind_speed)
        return need if need > p.tack_min_speed else p.tack_min_speed

    def irons_speed(self, true_wind_speed: float) -> float:
        """Speed U under which a boat with its bow in the no-go cone is in irons, m/s."""
        return self.params.irons_speed_ratio * self.close_hauled_speed(true_wind_speed)

    def tack_started(self, time_s: float, new_side: int) -> None:
        """A tack onto ``new_side`` (+1: bow ends clockwise of the wind) begins now."""
        self._tack = (time_s, new_side)

    @property
    def recovering(self) -> bool:
        """True while the heading is this module's, not the guidance law's."""
        return self.state != SAILING

    # ------------------------------------------------------------------------------------------
    def update(self, time_s: float, heading: float, yaw_rate: float, speed: float,
               wind_from: float | None, true_wind_speed: float, heading_ref: float,
               events: list) -> tuple:
        """One period.

        Parameters
        ----------
        time_s : float
            Guidance time, s.
        heading, yaw_rate : float
            psi (rad) and r (rad/s).
        speed : float
            U of Eq. (16), m/s.
        wind_from : float or None
            Filtered true-wind direction (FROM), rad; None when not trusted (then pass through).
        true_wind_speed : float
            m/s.
        heading_ref : float
            The guidance law's psi_d, rad.
        events : list
            Event names are appended here.

        Returns
        -------
        (heading_ref, sail_ease, changed) : (float, float, bool)
            Heading to sail (rad), sheet ease fraction in [0, 1] (1: fully eased), and whether the
            heading source changed this period (a discontinuity for the rate estimate).
        """
        p = self.params
        self.tack_failed = False
        if wind_from is None or not math.isfinite(true_wind_speed):
            changed = self.state != SAILING
            self.reset(keep_footing=True)
            return heading_ref, 0.0, changed
        off = wrap_pi(heading - wind_from)          # > 0: bow clockwise of the wind
        in_cone = abs(off) < p.no_go_angle
        slow = speed < self.irons_speed(true_wind_speed)
        # abs(remainder(x, 2 pi)) is abs(wrap_pi(x)), without the call.
        stalled = (abs(math.remainder(heading_ref - heading, TWO_PI)) > _STALL_HEADING_ERROR
                   and abs(yaw_rate) < _STALL_YAW_RATE)
        # The tack being watched: complete once the bow is across the wind on the new side.
        if self._tack is not None:
            start, new_side = self._tack
            if new_side * off > 0.0 and abs(off) > p.no_go_angle - _FALL_OFF_MARGIN:
                self._tack = None
            elif time_s - start > p.tack_timeout:
                self._tack = None
                if not self._past_the_wind(off, new_side):
                    self.tack_failed = True
                    events.append(TACK_FAILED)
        # Not while the bow is falling off: the boat coming out by itself (a start head to wind,
        # the end of a slow tack) has its bow further from the wind at the end of IRONS_TIME
        # than at its start by _FALLING_OFF (the yaw rate itself swings with every wave).
        if slow and (in_cone or stalled):
            if self._suspect_since is None:
                self._suspect_since = time_s
                self._suspect_off = abs(off)
            elif (time_s - self._suspect_since >= p.irons_time
                  and abs(off) > self._suspect_off + _FALLING_OFF):
                self._suspect_since = time_s          # still falling off: watch again
                self._suspect_off = abs(off)
        else:
            self._suspect_since = None

        changed = False
        self._track_board_speed(time_s, off, speed, true_wind_speed)
        if self.state == SAILING:
            if self._suspect_since is not None and time_s - self._suspect_since >= p.irons_time:
                if self._tack is not None:
                    if not self._past_the_wind(off, self._tack[1]):
                        self.tack_failed = True
                        events.append(TACK_FAILED)
                    self._tack = None
                self._enter(IRONS, time_s)
                self._recovery_since = time_s
                side_off = off
                if abs(off) < HEAD_TO_WIND:
                    side_off = wrap_pi(heading_ref - wind_from)
                self.side = 1 if side_off >= 0.0 else -1
                events.append(IRONS_EVENT)
                changed = True
        if self.state == IRONS:
            # The side is kept (a seaway swings the bow +-20 deg about the wind; following it
            # flipped the helm every few seconds and the boat sailed astern for minutes), unless
            # the bow has fallen right off on the other side: then build speed there.
            if abs(off) >= p.no_go_angle - self._sheet_in_margin(true_wind_speed):
                self.side = 1 if off > 0.0 else -1
                self._enter(BUILDING, time_s)
        elif self.state == BUILDING:
            target_angle = self.upwind_board_angle(true_wind_speed) + _BUILD_FREE
            # Enough way on to sail the law's heading (and tack if it asks): the tack speed, or
            # IRONS_BUILD of the polar speed on the recovery heading if that is less. (The first
            # version held the recovery heading to IRONS_BUILD of the polar there, which on a
            # reach takes the boat 100 m across a 40 m corridor.)
            need = min(self.tack_speed(true_wind_speed),
                       p.irons_build_ratio * self.polar.speed(true_wind_speed, target_angle))
            built = speed >= need
            if built or time_s - self._state_since > p.irons_build_timeout:
                self._enter(SAILING, time_s)
                self._recovery_since = None
                events.append(IRONS_RECOVERED)
                changed = True
            elif slow and abs(off) < p.no_go_angle - self._rebuild_margin(true_wind_speed):
                self._enter(IRONS, time_s)       # lost it again: ease and fall off
        if self.state == BUILDING:
            # Speed is built a little free of the boards, not on the 80 deg of the fall-off: on a
            # reach the boat crossed a 40 m corridor before it had the way to tack. The sheet
            # comes in once the bow is out of the cone (later, the boat lost the way it had).
            angle = self.upwind_board_angle(true_wind_speed) + _BUILD_FREE
            heading_ref = wrap_pi(wind_from + self.side * angle)
        if self.state in (SAILING, BUILDING):
            # Bearing away slowly (after a tack, at a start, building): with the bow near the
            # wind, the boat under the tack speed and the heading asked for further off the wind,
            # half the sail's attack goes, so its weather helm does not hold the bow up against
            # the rudder.
            ease = 0.0
            ref_off = wrap_pi(heading_ref - wind_from)
            if (speed < self.tack_speed(true_wind_speed)
                    and abs(off) < p.no_go_angle + _FALL_OFF_MARGIN
                    and ref_off * off > 0.0 and abs(ref_off) > abs(off) + _BEAR_AWAY_ERROR):
                ease = _BEAR_AWAY_EASE
            return heading_ref, ease, changed
        heading_out = wrap_pi(wind_from + self.side * (p.no_go_angle + p.irons_bear_away))
        ease = self._irons_ease(time_s, true_wind_speed)
        return heading_out, ease, changed

    @staticmethod
    def _past_the_wind(off: float, new_side: int) -> bool:
        """Whether a stalled tack has the bow across the wind on the new side (by HEAD_TO_WIND):
        then it is not failed, and irons, if they follow, are recovered on the new board. Going
        back to the old board from there is a second tack without way on: in 14 m/s and a sea
        state 6, 7 of 22 tacks stalled 10-20 deg past the wind and each went back (40-60 s)."""
        return new_side * off >= HEAD_TO_WIND

    def _irons_ease(self, time_s: float, true_wind_speed: float) -> float:
        """The sheet ease in irons: fully eased; in light air eased and held in by turns."""
        if (true_wind_speed >= self.params.irons_early_sheet_wind
                or self._recovery_since is None):
            return 1.0
        phase = (time_s - self._recovery_since) % (_LIGHT_EASED_S + _LIGHT_HELD_IN_S)
        return 1.0 if phase < _LIGHT_EASED_S else 0.0

    def _sheet_in_margin(self, true_wind_speed: float) -> float:
        """How far inside the cone's edge the sheet comes back in after irons, rad (< 0: outside).

        In light air (IRONS_SHEET_TWS) an eased sheet leaves the bow 30-40 deg off the wind in a
        seaway, with no drive for the rudder: sheeted in there, the sail drives the boat ahead
        and the bow falls off (docs/seamanship.md#irons). In a breeze a sail sheeted in inside
        the cone holds the bow up against the rudder, and the eased sheet gets it past the edge:
        IRONS_LATE_DEG past it. Sheeted in at the edge, at 0.1-0.3 m/s, the sail's weather helm
        brought the bow back into the cone against the rudder three times (a start head to wind
        in 9 m/s, sea state 1: 125 s in irons; 48 s sheeted in 10 deg further off).
        """
        return (_BUILD_EARLY if true_wind_speed < self.params.irons_early_sheet_wind
                else -self.params.irons_build_late)

    def _rebuild_margin(self, true_wind_speed: float) -> float:
        """How far inside the cone's edge a slow bow sends a speed build back to easing, rad:
        at the edge in a breeze; in light air, where the build starts 15 deg inside it,
        _FALL_OFF_MARGIN further in (else it would ease at once)."""
        inside = self._sheet_in_margin(true_wind_speed)
        return inside + _FALL_OFF_MARGIN if inside > 0.0 else 0.0

    def _enter(self, state: str, time_s: float) -> None:
        self.state = state
        self._state_since = time_s
        self._suspect_since = None
