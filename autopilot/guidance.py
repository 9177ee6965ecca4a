"""Composite ILOS guidance (Zhang et al., Eqs. 14-27, 31, 35) and an ArduPilot-Rover-style baseline.

This module holds their parameters (:class:`GuidanceParams`) and the pure helpers of the
equations; the laws are :class:`CompositeILOS` (``autopilot/ilos.py``) and
:class:`BaselineGuidance` (``autopilot/baseline_guidance.py``) on the machinery they share
(``autopilot/guidance_base.py``); both names are importable from here too.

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
from dataclasses import dataclass, field, fields

from autopilot.path import Waypoint, wrap_angle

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


def __getattr__(name):
    # The guidance laws live in their own modules (which import this one); they are also
    # reachable here, as they always were.
    if name == "CompositeILOS":
        from autopilot.ilos import CompositeILOS
        return CompositeILOS
    if name == "BaselineGuidance":
        from autopilot.baseline_guidance import BaselineGuidance
        return BaselineGuidance
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
