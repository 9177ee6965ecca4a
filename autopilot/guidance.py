"""Composite ILOS guidance (Zhang et al., Eqs. 14-27, 31, 35) and an ArduPilot-Rover-style baseline.

Both guidance laws read only :class:`autopilot.types.NavState` and return
:class:`autopilot.types.GuidanceOutput`. They are pure and deterministic: no clocks (time is the sum
of the ``dt`` passed to ``update``), no sockets, no globals, scalar ``math`` only.

:class:`CompositeILOS` is the paper's guidance:

* crosswind legs: integral line of sight, Eqs. (18)-(19), with sideslip compensation (Eq. 16);
* upwind legs: zigzag at theta_max off the wind, Eqs. (24)-(25), tacking when |y_e| reaches d_c1;
* downwind legs: zigzag at vartheta_max off the dead run, Eqs. (26)-(27), gybing at d_c2;
* along the path: the virtual reference point, Eqs. (14), (21), (22) (:mod:`autopilot.path`).

:class:`BaselineGuidance` sails the way ArduPilot Rover does (``Rover/sailboat.cpp``, learnt from
its logic, not copied): an L1-like line of sight to the track; when the desired heading is within
the no-go zone, sail close-hauled on the current tack and tack when the cross-track error reaches
``SAIL_XTRACK_MAX`` while the current tack is taking the boat further out, or when the desired
heading becomes sailable on the other tack; no special downwind handling (Rover has none: it runs
dead downwind).

Places where the printed paper cannot be taken literally are numbered in
``docs/paper-notes.md``; each decision is written beside the code that makes it ("note N")
and collected in ``docs/guidance.md``.

Parameter protocol names (ArduPilot style, at most 16 characters) are declared beside each field of
:class:`GuidanceParams`; :data:`PARAMETER_NAMES` maps them to the fields and
:func:`parameter_table` lists unit, range, default and the paper's value for each.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields

from autopilot.path import PathTracker, Waypoint, as_waypoint, wrap_angle
from autopilot.polar import SpeedPolar
from autopilot.seamanship import Seamanship
from autopilot.types import GuidanceOutput, NavState

__all__ = [
    "GuidanceParams", "CompositeILOS", "BaselineGuidance", "Waypoint", "PARAMETER_NAMES",
    "parameter_table", "wrap_angle", "true_wind_toward", "upwind_heading",
    "saturate_apparent_wind_angle", "saturated_heading_error", "classify_leg_zone",
    "schmitt_tack_side", "ZONES",
]

#: The three guidance zones of the paper's Fig. 3, as ``GuidanceOutput.zone`` spells them.
ZONES = ("crosswind", "upwind", "downwind")

_HALF_PI = 0.5 * math.pi

#: Factor on the tack speed that a boat which fell below it must regain before it may tack again:
#: a hysteresis band (0.15-0.4 m/s) about the wave-induced fluctuation of the speed estimate (std
#: 0.13-0.22 m/s at sea state 5 on the Xiao & Jouffroy yacht), so the permission does not chatter.
#: (The first version added 0.5 m/s, which in 5 m/s of wind asked for more than the boat sails.)
_TACK_SPEED_HYSTERESIS = 1.1
#: Time constant of the boat's steady speed that bounds the tack speed (TACK_SPD_STEADY), s:
#: several wave periods, shorter than a zigzag board (30-90 s).
_STEADY_SPEED_TAU = 30.0


# ---------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------
def _param(default, unit: str, low: float, high: float, name: str, *, scale: float = 1.0,
           paper=None, doc: str = ""):
    """A GuidanceParams field with its unit, closed range [low, high], protocol name and scale.

    ``scale`` converts the field's SI value to the protocol's unit (e.g. 180/pi for an angle whose
    protocol name ends in ``_DEG``). ``paper`` is the value printed in the paper's (52), or None if
    the paper gives none.
    """
    return field(default=default, metadata={"unit": unit, "range": (low, high), "name": name,
                                            "scale": scale, "paper": paper, "doc": doc})


_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class GuidanceParams:
    """Tunables of both guidance laws, SI units (angles in rad). Defaults are the paper's (52).

    Each field carries (in its metadata, see :func:`parameter_table`) its unit, allowed range, the
    MAVLink parameter-protocol name and the paper's value. Fields the paper does not give are
    chosen here; the reason is in the ``doc`` text and in ``docs/guidance.md``.
    """

    # --- composite ILOS, Eqs. (18)-(27), values of (52) ---
    lookahead_distance: float = _param(
        15.0, "m", 0.1, 1000.0, "ILOS_DELTA", paper=15.0,
        doc="Delta, look-ahead distance of the ILOS law (18)-(19)")
    integral_gain: float = _param(
        0.02, "-", 0.0, 10.0, "ILOS_SIGMA", paper=0.02,
        doc="sigma, integral gain of the ILOS law (18)-(19)")
    along_track_gain: float = _param(
        0.1, "1/s", 0.001, 10.0, "ILOS_KX", paper=0.5,
        doc="k_x, along-track gain of the virtual speed (21) and of the controller's alpha_u "
            "(32) (the controller reads it from here). Tuned down from (52)'s 0.5: x_e is the "
            "integral of the speed excess, so k_x acts as an integral gain of the speed loop, "
            "and at 0.5 1/s its zero lies above the loop's crossover (~0.1-0.2 rad/s with the "
            "surge gains of gains.yaml): comparative crosswind MAS 0.129 m/s at 0.5 against "
            "0.100 at 0.1 (seeds 1-6; 0.02-0.1 are alike)")
    no_go_angle: float = _param(
        math.pi / 4.0, "rad", math.radians(5.0), math.radians(85.0), "SAIL_NOGO_DEG", scale=_DEG,
        paper=math.pi / 4.0,
        doc="theta_max, half angle of the no-go (upwind) cone, (24)-(25); also the baseline's "
            "no-go angle")
    dead_run_angle: float = _param(
        math.pi / 6.0, "rad", math.radians(5.0), math.radians(85.0), "SAIL_DEADRUN_DEG", scale=_DEG,
        paper=math.pi / 6.0,
        doc="vartheta_max, half angle of the dead-run (downwind) cone, (26)-(27)")
    tack_distance: float = _param(
        40.0, "m", 1.0, 1000.0, "TACK_DIST", paper=40.0,
        doc="d_c1, cross-track distance at which the upwind zigzag tacks, (24)")
    gybe_distance: float = _param(
        25.0, "m", 1.0, 1000.0, "GYBE_DIST", paper=25.0,
        doc="d_c2, cross-track distance at which the downwind zigzag gybes, (26)")
    # --- not in the paper: zone and zigzag logic (notes 9, 11) ---
    zone_margin: float = _param(
        math.radians(5.0), "rad", 0.0, math.radians(15.0), "ZONE_HYST_DEG", scale=_DEG,
        doc="hysteresis of the leg-zone classification (note 9): a zone is left only when the leg "
            "is outside its cone by more than this, and entered mid-leg only when inside by more "
            "than this; a few degrees above the wobble of the filtered true-wind direction")
    zone_leeway: float = _param(
        math.radians(12.0), "rad", 0.0, math.radians(20.0), "ZONE_LEEWAY_DEG", scale=_DEG,
        doc="a leg is upwind (zigzagged) when it lies within the upwind board angle plus this of "
            "the wind: with the heading held at the board angle (SAIL_CONE_HDG) the course lies "
            "the leeway (and the sag of a seaway) further off, so a leg near the cone cannot be "
            "held by ILOS: at 5 deg, legs 45 deg off the wind had cross-track RMS 5-20 m and a "
            "leg 56.6 deg off in 9-14 m/s and sea state 5-6 RMS 18-23 m (envelope campaign)")
    zigzag_min_crossing: float = _param(
        math.radians(5.0), "rad", 0.0, math.radians(15.0), "ZZ_CROSS_DEG", scale=_DEG,
        doc="least angle at which the zigzag board on the leg's side of the wind crosses the "
            "path: its half angle is max(theta_max, |leg angle off the wind| + this) (the other "
            "board always crosses); equal to the paper's theta_max for every leg more than this "
            "inside the cone; inside the hysteresis band, where the leg lies just outside the "
            "cone, (25) alone would put both boards on one side of the path")
    min_maneuver_interval: float = _param(
        15.0, "s", 0.0, 600.0, "TACK_MIN_TIME",
        doc="least time between two tacks or gybes (note 11); ArduPilot waits >= 5 s after a tack, "
            "a 12 m yacht needs about 10 s to tack and regain speed, and a zigzag board at the "
            "paper's d_c takes 30-40 s, so 15 s never delays a regular tack and stops chatter")
    # --- not in the paper: waypoints ---
    acceptance_radius: float = _param(
        10.0, "m", 0.0, 1000.0, "WP_RADIUS",
        doc="default waypoint acceptance radius (a waypoint's own radius overrides it); a little "
            "under one boat length of a 12 m yacht; the leg is also left when the boat passes the "
            "perpendicular through the waypoint")
    # --- not in the paper: true-wind conditioning ---
    wind_zone_time_constant: float = _param(
        20.0, "s", 0.0, 600.0, "WIND_ZONE_TAU",
        doc="low-pass time constant of the true-wind direction used for the zone decisions (on top "
            "of the navigation estimate); slow, so gusts do not move a leg across a cone; 0 = none")
    wind_heading_time_constant: float = _param(
        2.0, "s", 0.0, 600.0, "WIND_HDG_TAU",
        doc="low-pass time constant of the true-wind direction used in the zigzag headings (25), "
            "(27), the no-go clamp and the baseline; short, it only smooths the estimate; 0 = none")
    min_wind_speed: float = _param(
        1.0, "m/s", 0.0, 20.0, "WIND_MIN_SPD",
        doc="below this true-wind speed the direction is not trusted: the filters hold, the zone "
            "holds (a leg started without wind is crosswind), no no-go clamp")
    # --- not in the paper: speed ---
    set_speed_default: float = _param(
        7.0, "m/s", 0.0, 20.0, "SPEED_SET", paper=7.0,
        doc="u_d* until set_speed() is called; (52) prints 7 m/s, above this yacht's ~5 m/s top "
            "speed: then u_d never saturates and the speed loop never acts (harmless, no wind-up)")
    set_speed_max: float = _param(
        10.0, "m/s", 0.1, 20.0, "SPEED_MAX",
        doc="upper limit applied to u_d* by set_speed() (a bad DO_CHANGE_SPEED cannot ask for "
            "more)")
    along_track_error_max: float = _param(
        10.0, "m", 0.1, 1000.0, "ILOS_XE_MAX",
        doc="bound on |x_e| (the reference point is dragged along beyond it): without it x_e winds "
            "up while the boat cannot be slowed to u_d*; k_x x_e_max = 1 m/s at the default k_x")
    # --- not in the paper: signal conditioning ---
    heading_rate_time_constant: float = _param(
        1.0, "s", 0.0, 10.0, "HDG_RATE_TAU",
        doc="low-pass time constant of the finite-difference heading_ref_rate; 0 = raw difference")
    heading_rate_max: float = _param(
        math.radians(10.0), "rad/s", math.radians(0.5), math.radians(120.0), "HDG_RATE_MAX",
        scale=_DEG, doc="bound on |heading_ref_rate| (protocol value in deg/s); the yacht turns at "
                        "5-10 deg/s, a faster reference rate is a switching artefact")
    sideslip_max: float = _param(
        math.radians(20.0), "rad", 0.0, math.radians(45.0), "SSLIP_MAX_DEG", scale=_DEG,
        doc="bound on the sideslip beta_s used in (18), (21), (25), (27); a sailing yacht's leeway "
            "is under 10 deg, larger values are estimation noise at low speed")
    sideslip_min_speed: float = _param(
        0.5, "m/s", 0.0, 5.0, "SSLIP_MIN_SPD",
        doc="below this speed U the sideslip used is faded out linearly (atan2(v, u) is noise as "
            "u -> 0); 0 = never faded")
    sideslip_time_constant: float = _param(
        5.0, "s", 0.0, 60.0, "SSLIP_TAU",
        doc="first-order low-pass time constant of the sideslip beta_s used by the guidance (after "
            "the bound and the fade); the navigation estimate comes from the GPS course against "
            "the compass heading and swings +-3-5 deg at the wave period (8-10 s at sea state 5) "
            "while the leeway itself changes over tens of seconds; 5 s attenuates the wave part "
            "about 3 times; 0 = none")
    ilos_anti_windup: bool = _param(
        True, "bool", 0.0, 1.0, "ILOS_ANTIWINDUP",
        doc="conditional integration of (19): while the crosswind heading is held off the ILOS "
            "law (ILOS_NOGO_CLAMP, or no tack without way on) the integral y_int may shrink but "
            "not grow; without it, 30 s held close-hauled at a corner wound it up so far that, "
            "once free, the course swung 60-90 deg off the leg (a 39 m excursion at 14 m/s)")
    ilos_no_go_clamp: bool = _param(
        True, "bool", 0.0, 1.0, "ILOS_NOGO_CLAMP",
        doc="on crosswind legs, keep the ILOS heading out of the no-go cone (never closer to the "
            "wind than theta_max, or than the leg itself) and out of the dead-run cone (never "
            "closer to the dead run than vartheta_max, or than the leg); (18) alone steers into "
            "irons when the correction atan((y_e + sigma y_int)/Delta) points more than the leg's "
            "margin upwind")
    tack_min_speed: float = _param(
        1.0, "m/s", 0.0, 10.0, "TACK_MIN_SPD",
        doc="floor of the tack speed (see TACK_SPD_RATIO): no tack (bow through the wind) below "
            "the larger of the two, U of Eq. (16); a due zigzag tack waits, and on crosswind legs "
            "the boat stays close-hauled on its current tack until it has the speed (it must then "
            "exceed it by 10 % once it fell below). 1 m/s: in 4 m/s of wind the yacht sails "
            "close-hauled at 1.4-1.6 m/s in a sea state 3, and a floor of 1.5 m/s locked its "
            "tacks out for minutes (500 m off the line); a tack that does not come through is "
            "caught by TACK_TIMEOUT and the irons recovery")
    tack_speed_ratio: float = _param(
        0.6, "-", 0.0, 1.5, "TACK_SPD_RATIO",
        doc="a tack is only started at a speed U of at least this fraction of the polar's "
            "close-hauled speed in the present true wind (autopilot/polar.yaml), and never below "
            "TACK_MIN_SPD: a 25.9 t yacht carries its way through the 90 deg of a tack only if it "
            "is near its speed on the board; the need grows with the wind, which stops the boat "
            "sooner head to wind (docs/seamanship.md)")
    tack_foot_angle: float = _param(
        math.radians(10.0), "rad", 0.0, math.radians(30.0), "TACK_FOOT_DEG",
        scale=_DEG,
        doc="on a crosswind leg, while a tack is wanted but the boat is below the tack speed, it "
            "sails this much freer than close-hauled on its current tack (footing for speed, as "
            "a helmsman does before a tack in a sea)")
    tack_steady_ratio: float = _param(
        0.9, "-", 0.0, 1.0, "TACK_SPD_STEADY",
        doc="the tack speed is at most this fraction of the boat's own speed over the last "
            "30 s (never below TACK_MIN_SPD): in light air and a sea the yacht sails well below "
            "the calm-water polar, and waiting for TACK_SPD_RATIO of the polar let boards run "
            "20-48 m past d_c at 4 m/s; 0 = the polar alone (the baseline always uses the "
            "polar alone)")
    tack_timeout: float = _param(
        30.0, "s", 5.0, 300.0, "TACK_TIMEOUT",
        doc="a tack whose bow has not crossed the wind onto the new board within this time has "
            "failed: the guidance goes back to the old board; the yacht tacks in 10-15 s")
    irons_speed_ratio: float = _param(
        0.3, "-", 0.0, 1.0, "IRONS_SPD_RATIO",
        doc="in irons: speed U below this fraction of the polar's close-hauled speed with the bow "
            "inside the no-go cone (or the steering stalled) for IRONS_TIME; 0 = never")
    irons_time: float = _param(
        6.0, "s", 0.5, 120.0, "IRONS_TIME",
        doc="how long the in-irons conditions must hold before the recovery starts; longer than "
            "the slow middle of a good tack")
    irons_bear_away: float = _param(
        math.radians(35.0), "rad", math.radians(5.0), math.radians(90.0), "IRONS_BEAR_DEG",
        scale=_DEG,
        doc="recovery heading beyond the no-go cone: the boat bears away to theta_max + this off "
            "the wind (80 deg: a close reach, where the yacht accelerates fastest)")
    irons_build_ratio: float = _param(
        0.7, "-", 0.0, 1.0, "IRONS_BUILD",
        doc="after bearing away, the recovery heading is held until U reaches this fraction of "
            "the polar speed there (or IRONS_BUILD_T)")
    irons_build_timeout: float = _param(
        60.0, "s", 1.0, 600.0, "IRONS_BUILD_T",
        doc="longest time spent building speed after an irons recovery")
    heel_max: float = _param(
        math.radians(20.0), "rad", math.radians(5.0), math.radians(60.0), "SAIL_HEEL_MAX",
        scale=_DEG,
        doc="heel limit of both controllers' sail trim (ArduPilot SAIL_HEEL_MAX): beyond it the "
            "sheet is eased. 20 deg rather than ArduPilot's 15: this yacht's best close-hauled "
            "VMG at 10 m/s comes with 21 deg of steady heel (polar), 15 would cost speed from 8 m/s")
    vmg_boards: bool = _param(
        True, "bool", 0.0, 1.0, "SAIL_VMG_BOARDS",
        doc="1: the zigzag boards lie at the polar's best VMG angle where that is wider than "
            "theta_max (upwind) or further from the dead run than vartheta_max (downwind), in the "
            "true wind low-passed over WIND_ZONE_TAU; 0: the paper's theta_max, vartheta_max. "
            "This yacht's best upwind VMG is at 55 deg in 4 m/s, 50 in 6, 45 from 9 m/s; in "
            "light air at 45 deg it sailed 1.4-1.6 m/s in a sea state 3 and its tacks stalled")
    cone_on_heading: bool = _param(
        True, "bool", 0.0, 1.0, "SAIL_CONE_HDG",
        doc="1: theta_max and vartheta_max bound the HEADING (zigzag boards (25), (27) without "
            "the -beta_s term, and the no-go clamp on the heading), because the sail stalls on the "
            "apparent wind over the bow, not on the course over ground; with this yacht's 8-13 "
            "deg of leeway close-hauled, the printed course form put the heading 32-37 deg off "
            "the wind, where it stalls (polar at 8.5 m/s: 2.4 m/s at 35 deg, 4.1 m/s at 45 deg, "
            "best VMG at about 45 deg). 0: the printed form, the COURSE at theta_max")
    maneuver_lead_time: float = _param(
        4.0, "s", 0.0, 30.0, "TACK_LEAD",
        doc="the Schmitt trigger (24)/(26) acts on the cross-track error predicted this far ahead "
            "from the over-ground lateral velocity, y_e + T dy_e/dt: a tack or gybe takes 8-12 s, "
            "and the boat keeps moving out for about half of it (16 m past d_c1 close-hauled, "
            "8-10 m past d_c2 downwind without a lead); 0 = the printed trigger on y_e")
    turn_rate: float = _param(
        math.radians(7.0), "rad/s", 0.0, math.radians(60.0), "WP_TURN_RATE", scale=_DEG,
        doc="turn anticipation onto a crosswind (line-tracking) leg: the leg is left when the "
            "along-track distance to its end is below R tan(theta/2), theta the larger of the "
            "turn between the two legs and the turn from the boat's course onto the next leg, "
            "R = U / this rate the turning radius (the yacht turns at 7-8 deg/s in the closed "
            "loop, R = 30-40 m at 4-4.5 m/s); protocol value in deg/s; 0 = no anticipation")
    turn_anticipation_max: float = _param(
        60.0, "m", 0.0, 1000.0, "WP_TURN_MAX",
        doc="upper bound of the turn anticipation distance (turns beyond ~115 deg would "
            "otherwise start very early); m")
    # --- baseline (ArduPilot Rover sailboat) ---
    baseline_lookahead: float = _param(
        20.0, "m", 1.0, 1000.0, "BASE_L1_DIST",
        doc="baseline: distance of the pure-pursuit point ahead along the track (L1-like); "
            "ArduPilot's L1 distance ~ 0.24 NAVL1_PERIOD speed is 10-20 m for this yacht")
    baseline_xtrack_max: float = _param(
        10.0, "m", 0.0, 1000.0, "SAIL_XTRACK_MAX",
        doc="baseline: cross-track error that triggers a tack (ArduPilot SAIL_XTRACK_MAX, "
            "default 10 m); 0 = tack only when the target is reachable on the other tack")
    baseline_no_go_pad: float = _param(
        math.radians(10.0), "rad", 0.0, math.radians(30.0), "BASE_NOGO_PAD", scale=_DEG,
        doc="baseline: band beyond the no-go angle inside which the tack logic stays in charge "
            "(ArduPilot SAILBOAT_NOGO_PAD, 10 deg)")
    baseline_tack_accuracy: float = _param(
        math.radians(10.0), "rad", math.radians(1.0), math.radians(45.0), "BASE_TACK_ACC",
        scale=_DEG, doc="baseline: a tack is complete within this of its target heading "
                        "(ArduPilot SAILBOAT_TACKING_ACCURACY_DEG, 10 deg)")
    baseline_tack_timeout: float = _param(
        20.0, "s", 1.0, 120.0, "BASE_TACK_TOUT",
        doc="baseline: a tack is abandoned after this long; ArduPilot uses 5 s for small boats, a "
            "25.9 t yacht turning at 5-10 deg/s needs 10-20 s for 90 deg")
    baseline_tack_retry: float = _param(
        5.0, "s", 0.0, 120.0, "BASE_TACK_RETRY",
        doc="baseline: least time from the end of one tack to the start of the next (ArduPilot "
            "TACK_RETRY_TIME_MS, 5 s)")
    baseline_tack_dead_zone: float = _param(
        math.radians(5.0), "rad", 0.0, math.radians(30.0), "BASE_TACK_DZ", scale=_DEG,
        doc="baseline: apparent-wind dead zone around the bow inside which the current tack is "
            "kept (ArduPilot SAILBOAT_TACK_DZ, 5 deg)")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            low, high = f.metadata["range"]
            if f.metadata["unit"] == "bool":
                if not isinstance(value, bool):
                    raise ValueError(
                        f"{f.name} ({f.metadata['name']}) must be a bool, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{f.name} ({f.metadata['name']}) must be a number, got {value!r}")
            if not (math.isfinite(value) and low <= value <= high):
                scale = f.metadata["scale"]
                raise ValueError(
                    f"{f.name} ({f.metadata['name']}) = {value * scale:g} is outside "
                    f"[{low * scale:g}, {high * scale:g}]")
        if self.no_go_angle + self.dead_run_angle + 2.0 * self.zone_margin >= math.pi:
            raise ValueError("no_go_angle + dead_run_angle + 2 zone_margin must be < pi: the "
                             "upwind and downwind cones (with their hysteresis) would overlap")
        if self.set_speed_default > self.set_speed_max:
            raise ValueError(f"set_speed_default {self.set_speed_default} m/s exceeds "
                             f"set_speed_max {self.set_speed_max} m/s")

    @classmethod
    def from_dict(cls, d: dict | None) -> "GuidanceParams":
        """Build parameters from a YAML-style mapping.

        Keys may be, for each field: the field name (SI value, rad for angles), the field name with
        ``_deg`` appended for angle fields (degrees, or deg/s for ``heading_rate_max``), or the
        parameter-protocol name of :data:`PARAMETER_NAMES` (in the protocol's unit: degrees for
        ``*_DEG`` names and ``HDG_RATE_MAX``, 0/1 for booleans). Unknown keys, or one field given
        twice, raise ``ValueError``.

        Parameters
        ----------
        d : dict or None
            The overrides; None or {} gives the defaults.

        Returns
        -------
        GuidanceParams
        """
        if not d:
            return cls()
        values = {}
        source = {}
        for key, raw in d.items():
            name, scale = _resolve_key(key)
            if name in values:
                raise ValueError(
                    f"guidance parameter {name} given twice ({source[name]!r}, {key!r})")
            meta = _FIELDS[name].metadata
            if meta["unit"] == "bool":
                if isinstance(raw, bool):
                    value = raw
                elif isinstance(raw, (int, float)) and raw in (0, 1):
                    value = bool(raw)
                else:
                    raise ValueError(f"{key} must be a bool or 0/1, got {raw!r}")
            else:
                if isinstance(raw, bool) or not isinstance(raw, (int, float)):
                    raise ValueError(f"{key} must be a number, got {raw!r}")
                value = math.radians(float(raw)) if scale == _DEG else float(raw) / scale
            values[name] = value
            source[name] = key
        return cls(**values)

    def to_parameters(self) -> dict:
        """The parameters as the MAVLink parameter protocol exposes them: name -> float."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.metadata["name"]] = float(value) * f.metadata["scale"]
        return out


_FIELDS = {f.name: f for f in fields(GuidanceParams)}

#: Parameter-protocol name (<= 16 characters) -> GuidanceParams field name.
PARAMETER_NAMES = {f.metadata["name"]: f.name for f in fields(GuidanceParams)}

assert all(len(n) <= 16 for n in PARAMETER_NAMES), "MAVLink parameter names are at most 16 chars"


def _resolve_key(key: str) -> tuple[str, float]:
    """Field name and the factor from SI to the key's unit (1, or 180/pi for degrees)."""
    if key in _FIELDS:
        return key, 1.0
    if key in PARAMETER_NAMES:
        name = PARAMETER_NAMES[key]
        return name, _FIELDS[name].metadata["scale"]
    if key.endswith("_deg") and key[:-4] in _FIELDS and _FIELDS[key[:-4]].metadata["scale"] == _DEG:
        return key[:-4], _DEG
    raise ValueError(f"unknown guidance parameter {key!r}; known: field names, "
                     f"<angle field>_deg, or {', '.join(sorted(PARAMETER_NAMES))}")


def parameter_table() -> list[dict]:
    """One row per parameter: protocol name, field, unit, range, default, paper value, meaning.

    Range, default and paper value are in the protocol's unit (degrees for ``*_DEG``).
    """
    rows = []
    defaults = GuidanceParams()
    for f in fields(GuidanceParams):
        m = f.metadata
        s = m["scale"]
        unit = "deg" if s == _DEG and m["unit"] == "rad" else (
            "deg/s" if s == _DEG else m["unit"])
        rows.append({"name": m["name"], "field": f.name, "unit": unit,
                     "range": (m["range"][0] * s, m["range"][1] * s),
                     "default": float(getattr(defaults, f.name)) * s,
                     "paper": None if m["paper"] is None else m["paper"] * s, "doc": m["doc"]})
    return rows


# ---------------------------------------------------------------------------------------------
# Pure helpers
# ---------------------------------------------------------------------------------------------
def true_wind_toward(true_wind_from: float) -> float:
    """The paper's psi_tw, the direction the true wind blows TOWARD, from the FROM direction.

    paper-notes note 1: the zone tests and Eqs. (25), (27) only make sense with psi_tw the "blows
    toward" angle, while every interface of this project (``NavState.true_wind_from``, config,
    MAVLink ``WIND``) carries the meteorological FROM direction. This is the one place in the
    autopilot where the two are converted.

    Parameters
    ----------
    true_wind_from : float
        Direction the true wind comes FROM, rad, clockwise from north.

    Returns
    -------
    float
        psi_tw, rad, (-pi, pi].
    """
    return wrap_angle(true_wind_from + math.pi)


def upwind_heading(psi_tw: float) -> float:
    """The dead-upwind heading wrap(psi_tw + pi), rad.

    Note 1: the printed ``psi_tw - pi sgn(psi_tw)`` collapses onto psi_tw itself for psi_tw = 0
    (sgn(0) = 0), exactly the paper's wind; wrap(psi_tw + pi) is what it means.
    """
    return wrap_angle(psi_tw + math.pi)


def saturate_apparent_wind_angle(beta_ws: float, theta_max: float, vartheta_max: float) -> float:
    """Eq. (31) as intended (paper-notes note 4): keep |beta_ws| in [theta_max, pi - vartheta_max].

    The printed third line, "pi - vartheta_max < beta_ws <= vartheta_max", is an empty interval;
    the intent, read with the fourth line, is pi - vartheta_max < beta_ws <= pi. So: the magnitude
    of the apparent wind angle is kept out of the no-go cone [0, theta_max] and the dead-run cone
    [pi - vartheta_max, pi], symmetric on both tacks, which keeps |sin beta_ws| and hence g_u of
    Eq. (30) away from zero.

    Parameters
    ----------
    beta_ws : float
        Apparent wind angle, rad, any value (the paper uses [0, 2 pi); it is wrapped first).
    theta_max, vartheta_max : float
        No-go and dead-run half angles, rad, > 0, theta_max + vartheta_max < pi.

    Returns
    -------
    float
        The saturated angle in (-pi, pi], rad, on the same side (sign) as the wrapped input; an
        input of exactly 0 is taken as +0 and one of exactly pi stays on the + side.
        (In the paper's [0, 2 pi) form, -theta_max is 2 pi - theta_max.)
    """
    if not (theta_max > 0.0 and vartheta_max > 0.0 and theta_max + vartheta_max < math.pi):
        raise ValueError("need theta_max > 0, vartheta_max > 0, theta_max + vartheta_max < pi")
    wrapped = wrap_angle(beta_ws)
    side = -1.0 if wrapped < 0.0 else 1.0
    magnitude = abs(wrapped)
    upper = math.pi - vartheta_max
    if magnitude < theta_max:          # lines 1 and 6 of (31): no-go cone
        magnitude = theta_max
    elif magnitude > upper:            # lines 3 and 4 of (31), as intended: dead-run cone
        magnitude = upper
    return side * magnitude


def saturated_heading_error(psi: float, psi_r: float, ell: float) -> float:
    """psi_rsat of Eq. (35): psi - psi_r limited to [-(pi/2 - ell), pi/2 - ell].

    The controller's virtual speed control alpha_u = (-k_x x_e + u_d)/cos(psi_rsat), Eq. (32),
    needs cos(psi_rsat) bounded away from 0. Deviation: the printed (35) passes psi - psi_r through
    unchanged on the whole open interval (-pi/2, pi/2), so in the thin bands of width ell just
    inside +-pi/2 it returns values whose cosine tends to 0, the singularity it is meant to remove;
    the continuous clamp used here agrees with (35) everywhere else and guarantees
    cos(psi_rsat) >= sin(ell). paper-notes note 10: even so 1/cos grows like 1/sin(ell) after every
    90 deg corner, so the controller must bound alpha_u itself.

    Parameters
    ----------
    psi, psi_r : float
        Heading and path angle, rad.
    ell : float
        Margin, rad, 0 < ell <= pi/2.

    Returns
    -------
    float
        psi_rsat, rad.
    """
    if not (0.0 < ell <= _HALF_PI):
        raise ValueError(f"ell must be in (0, pi/2], got {ell}")
    error = wrap_angle(psi - psi_r)
    limit = _HALF_PI - ell
    if error > limit:
        return limit
    if error < -limit:
        return -limit
    return error


def classify_leg_zone(path_angle: float, psi_tw: float, theta_max: float, vartheta_max: float,
                      margin: float = 0.0, previous: str | None = None) -> str:
    """Zone of a leg from its path angle against the true wind, with hysteresis (note 9).

    paper-notes note 9: the printed tests on psi_ILOS hold only while |y_e + sigma y_int| <
    Delta tan(theta_max), so the zigzag would hand back to ILOS at ~15 m, long before d_c1 = 40 m,
    and chatter. The zone is therefore a property of the LEG (its path angle psi_r), not of the
    instantaneous heading, and is kept with hysteresis.

    * upwind if |wrap(psi_r - wrap(psi_tw + pi))| < theta_max (the no-go cone; note 1);
    * downwind if |wrap(psi_r - psi_tw)| < vartheta_max (the dead-run cone);
    * crosswind otherwise.

    Hysteresis: with ``previous`` None (a new leg) the cones are used as they are. Otherwise the
    cone of the previous zone is widened by ``margin`` (it is left only when the leg is outside by
    more than the margin), and the other cone is narrowed by ``margin`` (entered only when the leg
    is inside by more than the margin). A wobble of the wind estimate smaller than the margin
    never changes the zone.

    Parameters
    ----------
    path_angle : float
        psi_r, rad.
    psi_tw : float
        True wind direction, TOWARD, rad.
    theta_max, vartheta_max : float
        No-go and dead-run half angles, rad.
    margin : float
        Hysteresis, rad, >= 0.
    previous : str or None
        The zone held so far on this leg.

    Returns
    -------
    str
        ``"upwind"``, ``"downwind"`` or ``"crosswind"``.
    """
    off_upwind = abs(wrap_angle(path_angle - upwind_heading(psi_tw)))
    off_downwind = abs(wrap_angle(path_angle - psi_tw))

    def inside(angle: float, cone: float, zone: str) -> bool:
        if previous is None:
            return angle < cone
        if previous == zone:
            return angle < cone + margin
        return angle < cone - margin

    if inside(off_upwind, theta_max, "upwind"):
        return "upwind"
    if inside(off_downwind, vartheta_max, "downwind"):
        return "downwind"
    return "crosswind"


def schmitt_tack_side(cross_track_error: float, distance: float, previous: int) -> int:
    """Eq. (24)/(26): zeta(t) = sgn(y_e(t) + d_c sgn(zeta(t - 1))), a Schmitt trigger on y_e.

    With zeta = +1 the zigzag heading (25)/(27) is psi_wind - theta, to port of the path (the leg
    lies inside the cone), so y_e decreases; zeta stays +1 until y_e reaches -d_c and then becomes
    -1, which steers to starboard of the path until y_e reaches +d_c: y_e oscillates in
    [-d_c, +d_c]. sgn(0) at the threshold itself is resolved as a flip ("zeta changes its sign if
    |y_e| >= d_c", the paper's text). With no previous side (0), zeta = sgn(y_e), +1 at y_e = 0.

    Parameters
    ----------
    cross_track_error : float
        y_e, m.
    distance : float
        d_c, m, > 0.
    previous : int
        zeta(t - 1): +1, -1, or 0 if none.

    Returns
    -------
    int
        zeta(t), +1 or -1.
    """
    if previous > 0:
        return -1 if cross_track_error <= -distance else 1
    if previous < 0:
        return 1 if cross_track_error >= distance else -1
    return -1 if cross_track_error < 0.0 else 1


# ---------------------------------------------------------------------------------------------
# Signal conditioning
# ---------------------------------------------------------------------------------------------
class _DirectionFilter:
    """First-order low-pass of a direction, on its unit vector (no wrap problem at +-pi).

    Exact discretisation: x += (1 - exp(-dt/tau)) (x_in - x). Samples with a wind speed below the
    threshold (or non-finite) are ignored, so the filter holds the last trusted direction.
    """

    def __init__(self, time_constant: float, min_speed: float) -> None:
        self._tau = time_constant
        self._min_speed = min_speed
        self.reset()

    def reset(self) -> None:
        self.valid = False
        self._c = 1.0
        self._s = 0.0
        self.direction = 0.0

    def update(self, direction: float, speed: float, dt: float) -> None:
        if not (math.isfinite(direction) and math.isfinite(speed)) or speed < self._min_speed:
            return
        c, s = math.cos(direction), math.sin(direction)
        if not self.valid or self._tau <= 0.0:
            self._c, self._s = c, s
            self.valid = True
        elif dt > 0.0:
            gain = 1.0 - math.exp(-dt / self._tau)
            self._c += gain * (c - self._c)
            self._s += gain * (s - self._s)
        self.direction = math.atan2(self._s, self._c)


class _HeadingRateEstimator:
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
            rate = self.rate + (1.0 - math.exp(-dt / self._tau)) * (raw - self.rate)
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
class _GuidanceBase(ABC):
    #: Whether TACK_SPD_STEADY bounds the tack speed (see BaselineGuidance).
    _steady_tack_speed = True

    """Path, set speed, wind filters, sideslip conditioning and the output record."""

    def __init__(self, params: GuidanceParams | None = None,
                 polar: SpeedPolar | None = None) -> None:
        self.params = params if params is not None else GuidanceParams()
        p = self.params
        self._path: PathTracker | None = None
        self._set_speed = p.set_speed_default
        self._wind_zone = _DirectionFilter(p.wind_zone_time_constant, p.min_wind_speed)
        self._wind_heading = _DirectionFilter(p.wind_heading_time_constant, p.min_wind_speed)
        self._rate = _HeadingRateEstimator(p.heading_rate_time_constant, p.heading_rate_max)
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
            self._sideslip += (1.0 - math.exp(-dt / p.sideslip_time_constant)) * (
                beta - self._sideslip)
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
                self._steady_speed = speed
            else:
                gain = min(1.0, dt / _STEADY_SPEED_TAU)
                self._steady_speed += gain * (speed - self._steady_speed)
            need = max(p.tack_min_speed, min(need, p.tack_steady_ratio * self._steady_speed))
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
        return (self.seamanship.upwind_board_angle(tws) + self.params.zone_leeway,
                self.seamanship.downwind_board_angle(tws))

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
            self._board_tws += (1.0 - math.exp(-dt / tau)) * (tws - self._board_tws)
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
        if following.degenerate or leg.degenerate:
            return 0.0
        if self._wind_zone.valid:
            zone = classify_leg_zone(following.path_angle,
                                     true_wind_toward(self._wind_zone.direction),
                                     *self._zone_cones())
            if zone != "crosswind":
                return 0.0
        turn = abs(wrap_angle(following.path_angle - leg.path_angle))
        turn = max(turn, abs(wrap_angle(following.path_angle - course)))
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
        return GuidanceOutput(
            heading_ref=heading_ref,
            heading_ref_rate=self._rate.rate,
            zone=zone,
            cross_track_error=path.cross_track_error,
            along_track_error=path.along_track_error,
            path_angle=path.leg.path_angle,
            speed_ref=path.speed_ref,
            set_speed=self._set_speed,
            leg_index=path.leg_index,
            target_index=path.target_index,
            distance_to_target=path.distance_to_target,
            bearing_to_target=path.bearing_to_target,
            tack_side=tack_side,
            true_wind_toward=psi_tw,
            events=tuple(events),
            mission_complete=path.complete,
            sail_ease=self._sail_ease,
            recovery=self.seamanship.state,
        )


# ---------------------------------------------------------------------------------------------
# Composite ILOS (the paper)
# ---------------------------------------------------------------------------------------------
class CompositeILOS(_GuidanceBase):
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
    * upwind: zeta from the Schmitt trigger (24) with d_c1 on the cross-track error predicted
      ``maneuver_lead_time`` ahead, at most one flip per ``min_maneuver_interval`` and none below
      ``tack_min_speed``; psi_d = wrap(psi_tw + pi) - zeta theta (25) without its -beta_s term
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
        path = self._path
        leg = path.leg
        psi_r = leg.path_angle
        y_e = path.cross_track_error

        # Zone of the leg (notes 1, 9), on the slowly filtered wind.
        previous = self._zone
        if self._wind_zone.valid:
            zone = classify_leg_zone(psi_r, true_wind_toward(self._wind_zone.direction),
                                     *self._zone_cones(), p.zone_margin,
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
            heading_ref = self._crosswind_heading(nav, psi_r, y_e, beta, psi_tw, speed, dt)
            tack_side = 0
        else:
            upwind = zone == "upwind"
            wind_axis = upwind_heading(psi_tw) if upwind else psi_tw
            # Board angle: the paper's cone, or the polar's best VMG angle where it is wider
            # (SAIL_VMG_BOARDS, not in the paper): in light air this yacht makes its best VMG at
            # 50-55 deg off the wind, with 35 % more speed than at 45 deg, which also carries it
            # through its tacks.
            tws = self._board_tws
            cone = (self.seamanship.upwind_board_angle(tws) if upwind
                    else self.seamanship.downwind_board_angle(tws))
            distance = p.tack_distance if upwind else p.gybe_distance
            # Board half angles: the paper's cone; the board on the leg's side of the wind axis
            # (zeta = near) is widened only where the leg lies within zigzag_min_crossing of the
            # cone edge, or beyond it inside the hysteresis band, so that it still crosses the path.
            off_axis = wrap_angle(psi_r - wind_axis)
            near = -1 if off_axis > 0.0 else 1
            near_half = (max(cone, abs(off_axis) + p.zigzag_min_crossing) if off_axis != 0.0
                         else cone)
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
                # (24) / (26) on the cross-track error predicted maneuver_lead_time ahead
                # (deviation, TACK_LEAD): the boat keeps moving out while it turns.
                predicted = y_e + p.maneuver_lead_time * self._lateral_rate(nav, psi_r, speed,
                                                                            beta)
                candidate = schmitt_tack_side(predicted, distance, zeta)
                since_last = self._time - self._last_maneuver_time
                # A due tack also waits until the boat is fast enough to carry it through.
                if (candidate != zeta and since_last >= p.min_maneuver_interval
                        and (not upwind or self._may_tack)
                        and not self.seamanship.recovering):
                    zeta = candidate
                    self._last_maneuver_time = self._time
                    discontinuity = True
                    if upwind:
                        self._tacks += 1
                        events.append("tack")
                        # On board zeta the bow sits at -zeta theta off the wind axis (25).
                        self.seamanship.tack_started(self._time, -zeta)
                    else:
                        self._gybes += 1
                        events.append("gybe")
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
        self._rate.update(heading_ref, dt, discontinuity or changed)
        return self._output(heading_ref, zone, tack_side, events, psi_tw)

    def _crosswind_heading(self, nav: NavState, psi_r: float, y_e: float, beta: float,
                           psi_tw: float, speed: float, dt: float) -> float:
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
                                                    heading_ref)
        if (p.ilos_anti_windup and abs(wrap_angle(heading_ref - unclamped)) > 1e-9
                and increment * y_int_before >= 0.0):
            # Not in the paper (ILOS_ANTIWINDUP, docs/guidance.md#ilos-anti-windup): while the
            # heading is held off the ILOS law (no-go clamp, or no tack without way on) the
            # integral may only unwind; grown, it swung the course 60-90 deg off the leg once free.
            self._y_int = y_int_before
        return heading_ref

    def _clamp_crosswind_heading(self, nav: NavState, psi_r: float, course: float, beta: float,
                                 psi_tw: float, heading_ref: float) -> float:
        """The ILOS heading held out of the no-go and dead-run cones, and short of a tack the
        boat has no way on for (ILOS_NOGO_CLAMP, TACK_MIN_SPD), rad."""
        p = self.params
        # Not in the paper (ILOS_NOGO_CLAMP): never steer closer to the wind than theta_max, nor
        # closer to the dead run than vartheta_max, or than the leg itself where the leg lies
        # inside a cone (only in the hysteresis band). With cone_on_heading (default) the clamp
        # acts on the heading psi_d = course - beta_s, as the zigzag boards do; otherwise on the
        # course, as the paper's cones are written. The side of the cone is the side of the ILOS
        # COURSE (where the boat wants to go), held with a zone_margin hysteresis: a heading-based
        # side would flip with the sideslip when the course lies near the axis.
        upwind = upwind_heading(psi_tw)
        for index, (axis, cone) in enumerate(((upwind, p.no_go_angle),
                                              (psi_tw, p.dead_run_angle))):
            limit = min(cone, abs(wrap_angle(psi_r - axis)))
            clamped = heading_ref if p.cone_on_heading else course
            if abs(wrap_angle(clamped - axis)) >= limit:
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
        through_wind = heading_off * ref_off < 0.0 and abs(heading_off) + abs(ref_off) < math.pi
        if through_wind and not self._may_tack:
            # Footed off by TACK_FOOT_DEG to build the speed for the tack sooner.
            limit = min(p.no_go_angle, abs(wrap_angle(psi_r - upwind))) + p.tack_foot_angle
            heading_ref = wrap_angle(upwind + (-limit if heading_off < 0.0 else limit))
        return heading_ref

    @staticmethod
    def _lateral_rate(nav: NavState, psi_r: float, speed: float, beta: float) -> float:
        """dy_e/dt, m/s: the over-ground velocity across the path, Eq. (14) differentiated.

        From the GPS speed and course when finite, else from U and psi + beta_s (Eq. 16).
        """
        if math.isfinite(nav.sog) and math.isfinite(nav.cog):
            return nav.sog * math.sin(nav.cog - psi_r)
        return speed * math.sin(nav.heading + beta - psi_r)

    def _initial_zeta(self, y_e: float, heading: float, wind_axis: float, half_plus: float,
                      half_minus: float, beta: float) -> int:
        """zeta on entering a zigzag leg (note 11): the board the boat is on.

        The board nearer the current heading, so that no tack is spent on entering the leg (a tack
        needs way on, and the boat may have none yet). If that board opens |y_e| beyond d_c the
        Schmitt trigger (24) tacks as soon as the boat has the speed for it. (The first version
        took zeta = sgn(y_e) more than 5 m off the path, which at a start head to wind, or on the
        other board, asked for a tack with no way on.)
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


# ---------------------------------------------------------------------------------------------
# Baseline: ArduPilot Rover sailboat navigation
# ---------------------------------------------------------------------------------------------
class BaselineGuidance(_GuidanceBase):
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
        if "tack" in events:
            # Tack target: the other tack's close-hauled heading, bow on side -tack_side.
            self.seamanship.tack_started(self._time, -self._tack_side)
        heading_ref, _, changed = self._supervise(nav, heading_ref, speed, events)
        if self.seamanship.tack_failed and self._tacking:
            self._tacking = False            # back to the tack the apparent wind says
            self._tack_clear = self._time
        discontinuity = switched or mode != self._mode or "tack" in events or changed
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
            events.append("tack")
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
