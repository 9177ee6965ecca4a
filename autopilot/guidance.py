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

Every field of :class:`GuidanceParams` is declared with ``autopilot.tunable.tunable`` (unit,
range, ground-station name, the paper's value); :data:`PARAMETER_NAMES` maps the names to the
fields.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.path import Waypoint, wrap_angle
from navlib.angles import TWO_PI as _TWO_PI
from autopilot.tunable import check, from_mapping, parameter_names, to_protocol, tunable

__all__ = [
    "GuidanceParams", "CompositeILOS", "BaselineGuidance", "Waypoint", "PARAMETER_NAMES",
    "wrap_angle", "true_wind_toward", "upwind_heading",
    "saturate_apparent_wind_angle", "saturated_heading_error", "classify_leg_zone",
    "schmitt_tack_side", "ZONES",
]

#: The three guidance zones of the paper's Fig. 3, as ``GuidanceOutput.zone`` spells them.
ZONES = ("crosswind", "upwind", "downwind")

_HALF_PI = 0.5 * math.pi
_PI = math.pi
# The guidance's per-step helpers wrap inline: math.remainder(x, 2 pi) is wrap_pi but for -pi,
# which wrap_pi moves to +pi (so abs(remainder) is abs(wrap_pi) exactly), at a fraction of the
# cost of the call.
_remainder = math.remainder

#: Factor on the tack speed that a boat which fell below it must regain before it may tack again: a
#: hysteresis band about the wave-induced fluctuation of the speed estimate, so the permission does
#: not chatter (docs/seamanship.md#a-tack-needs-way-on-tack_spd_ratio-tack_min_spd-tack_timeout).
_TACK_SPEED_HYSTERESIS = 1.1
#: Time constant of the boat's steady speed that bounds the tack speed (TACK_SPD_STEADY), s:
#: several wave periods, shorter than a zigzag board (30-90 s).
_STEADY_SPEED_TAU = 30.0


# ---------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GuidanceParams:
    """Tunables of both guidance laws, SI units (angles in rad). Defaults are the paper's (52).

    Each field is a ``tunable`` (unit, range, ground-station name, the paper's value, a short
    description); why each default not given by the paper was chosen is in ``docs/guidance.md``
    (section Parameters).
    """

    # --- composite ILOS, Eqs. (18)-(27), values of (52) ---
    lookahead_distance: float = tunable(
        15.0, "m", 0.1, 1000.0, name="ILOS_DELTA", paper=15.0,
        doc="Delta, look-ahead distance of the ILOS law (18)-(19)")
    integral_gain: float = tunable(
        0.02, "-", 0.0, 10.0, name="ILOS_SIGMA", paper=0.02,
        doc="sigma, integral gain of the ILOS law (18)-(19)")
    along_track_gain: float = tunable(
        0.1, "1/s", 0.001, 10.0, name="ILOS_KX", paper=0.5,
        doc="k_x, along-track gain of the virtual speed (21) and of the controller's alpha_u (32); "
            "tuned down from (52)'s 0.5, it acts as an integral gain of the speed loop "
            "(docs/guidance.md#param-ilos-kx)")
    no_go_angle: float = tunable(
        45.0, "deg", 5.0, 85.0, name="SAIL_NOGO_DEG", paper=45.0,
        doc="theta_max, half angle of the no-go (upwind) cone, (24)-(25); also the baseline's "
            "no-go angle")
    dead_run_angle: float = tunable(
        30.0, "deg", 5.0, 85.0, name="SAIL_DEADRUN_DEG", paper=30.0,
        doc="vartheta_max, half angle of the dead-run (downwind) cone, (26)-(27)")
    tack_distance: float = tunable(
        40.0, "m", 1.0, 1000.0, name="TACK_DIST", paper=40.0,
        doc="d_c1, cross-track distance at which the upwind zigzag tacks, (24)")
    gybe_distance: float = tunable(
        25.0, "m", 1.0, 1000.0, name="GYBE_DIST", paper=25.0,
        doc="d_c2, cross-track distance at which the downwind zigzag gybes, (26)")
    # --- not in the paper: zone and zigzag logic (notes 9, 11) ---
    zone_margin: float = tunable(
        5.0, "deg", 0.0, 15.0, name="ZONE_HYST_DEG",
        doc="hysteresis of the leg-zone classification (note 9): a zone is left only when the leg "
            "is outside its cone by more than this, and entered mid-leg only when inside by more "
            "than this; a few degrees above the wobble of the filtered true-wind direction")
    zone_leeway: float = tunable(
        12.0, "deg", 0.0, 20.0, name="ZONE_LEEWAY_DEG",
        doc="a leg is upwind (zigzagged) when it lies within the upwind board angle plus this of "
            "the wind: the course lies the leeway further off than the heading "
            "(docs/guidance.md#param-zone-leeway-deg)")
    zigzag_min_crossing: float = tunable(
        5.0, "deg", 0.0, 15.0, name="ZZ_CROSS_DEG",
        doc="least angle at which the zigzag board on the leg's side of the wind crosses the path: "
            "its half angle is max(theta_max, |leg angle off the wind| + this) "
            "(docs/guidance.md#param-zz-cross-deg)")
    min_maneuver_interval: float = tunable(
        10.0, "s", 0.0, 600.0, name="TACK_MIN_TIME",
        doc="least time between two tacks or gybes (note 11); longer than a tack, shorter than a "
            "zigzag board (docs/guidance.md#param-tack-min-time)")
    # --- not in the paper: waypoints ---
    acceptance_radius: float = tunable(
        10.0, "m", 0.0, 1000.0, name="WP_RADIUS",
        doc="default waypoint acceptance radius (a waypoint's own radius overrides it); a little "
            "under one boat length of a 12 m yacht; the leg is also left when the boat passes the "
            "perpendicular through the waypoint")
    # --- not in the paper: true-wind conditioning ---
    wind_zone_time_constant: float = tunable(
        20.0, "s", 0.0, 600.0, name="WIND_ZONE_TAU",
        doc="low-pass time constant of the true-wind direction used for the zone decisions (on top "
            "of the navigation estimate); slow, so gusts do not move a leg across a cone; 0 = none")
    wind_heading_time_constant: float = tunable(
        2.0, "s", 0.0, 600.0, name="WIND_HDG_TAU",
        doc="low-pass time constant of the true-wind direction used in the zigzag headings (25), "
            "(27), the no-go clamp and the baseline; short, it only smooths the estimate; 0 = none")
    min_wind_speed: float = tunable(
        1.0, "m/s", 0.0, 20.0, name="WIND_MIN_SPD",
        doc="below this true-wind speed the direction is not trusted: the filters hold, the zone "
            "holds (a leg started without wind is crosswind), no no-go clamp")
    # --- not in the paper: speed ---
    set_speed_default: float = tunable(
        7.0, "m/s", 0.0, 20.0, name="SPEED_SET", paper=7.0,
        doc="u_d* until set_speed() is called; (52) prints 7 m/s, above this yacht's ~5 m/s top "
            "speed: then u_d never saturates and the speed loop never acts (harmless, no wind-up)")
    set_speed_max: float = tunable(
        10.0, "m/s", 0.1, 20.0, name="SPEED_MAX",
        doc="upper limit applied to u_d* by set_speed() (a bad DO_CHANGE_SPEED cannot ask for "
            "more)")
    along_track_error_max: float = tunable(
        10.0, "m", 0.1, 1000.0, name="ILOS_XE_MAX",
        doc="bound on |x_e| (the reference point is dragged along beyond it): without it x_e winds "
            "up while the boat cannot be slowed to u_d*; k_x x_e_max = 1 m/s at the default k_x")
    # --- not in the paper: signal conditioning ---
    heading_rate_time_constant: float = tunable(
        1.0, "s", 0.0, 10.0, name="HDG_RATE_TAU",
        doc="low-pass time constant of the finite-difference heading_ref_rate; 0 = raw difference")
    heading_rate_max: float = tunable(
        10.0, "deg/s", 0.5, 120.0, name="HDG_RATE_MAX",
        doc="bound on |heading_ref_rate| (protocol value in deg/s); the yacht turns at "
                        "5-10 deg/s, a faster reference rate is a switching artefact")
    sideslip_max: float = tunable(
        20.0, "deg", 0.0, 45.0, name="SSLIP_MAX_DEG",
        doc="bound on the sideslip beta_s used in (18), (21), (25), (27); a sailing yacht's leeway "
            "is under 10 deg, larger values are estimation noise at low speed")
    sideslip_min_speed: float = tunable(
        0.5, "m/s", 0.0, 5.0, name="SSLIP_MIN_SPD",
        doc="below this speed U the sideslip used is faded out linearly (atan2(v, u) is noise as "
            "u -> 0); 0 = never faded")
    sideslip_time_constant: float = tunable(
        5.0, "s", 0.0, 60.0, name="SSLIP_TAU",
        doc="low-pass time constant of the sideslip beta_s the guidance uses (after the bound and "
            "the fade): removes its wave-period swing; 0 = none (docs/guidance.md#param-sslip-tau)")
    ilos_anti_windup: bool = tunable(
        True, "bool", name="ILOS_ANTIWINDUP",
        doc="conditional integration of (19): while the crosswind heading is held off the ILOS law "
            "the integral y_int may shrink but not grow (docs/guidance.md#param-ilos-antiwindup)")
    ilos_no_go_clamp: bool = tunable(
        True, "bool", name="ILOS_NOGO_CLAMP",
        doc="on crosswind legs, keep the ILOS heading out of the no-go and dead-run cones (never "
            "closer to the wind than the upwind boards' angle, nor to the dead run than "
            "ILOS_RUN_DEG, or than the leg) (docs/guidance.md#param-ilos-nogo-clamp)")
    run_clamp_angle: float = tunable(
        15.0, "deg", 0.0, 85.0, name="ILOS_RUN_DEG",
        doc="on crosswind legs, the closest the ILOS heading comes to the dead run (with "
            "ILOS_NOGO_CLAMP), at most vartheta_max: a broad reach may steer into the dead-run "
            "cone to hold its line, short of sailing by the lee "
            "(docs/guidance.md#param-ilos-run-deg)")
    tack_min_speed: float = tunable(
        1.0, "m/s", 0.0, 10.0, name="TACK_MIN_SPD",
        doc="floor of the tack speed: no tack (bow through the wind) below the larger of this and "
            "TACK_SPD_RATIO of the polar; a due tack waits close-hauled "
            "(docs/guidance.md#param-tack-min-spd)")
    tack_speed_ratio: float = tunable(
        0.6, "-", 0.0, 1.5, name="TACK_SPD_RATIO",
        doc="a tack is only started at a speed U of at least this fraction of the polar's close-"
            "hauled speed in the present true wind (autopilot/polar.yaml) "
            "(docs/guidance.md#param-tack-spd-ratio)")
    wear_wait: float = tunable(
        40.0, "s", 0.0, 600.0, name="TACK_WEAR_TIME",
        doc="on a crosswind leg, a tack that has waited this long for the tack speed is given up: "
            "the boat wears ship (bears away through the dead run, a gybe), which needs no way "
            "on; 0 = wait for the speed however long (docs/guidance.md#param-tack-wear-time)")
    tack_foot_angle: float = tunable(
        10.0, "deg", 0.0, 30.0, name="TACK_FOOT_DEG",
        doc="on a crosswind leg, while a tack is wanted but the boat is below the tack speed, it "
            "sails this much freer than close-hauled on its current tack (footing for speed, as "
            "a helmsman does before a tack in a sea)")
    tack_steady_ratio: float = tunable(
        0.9, "-", 0.0, 1.0, name="TACK_SPD_STEADY",
        doc="the tack speed is at most this fraction of the boat's own speed over the last 30 s "
            "(never below TACK_MIN_SPD); 0 = the polar alone "
            "(docs/guidance.md#param-tack-spd-steady)")
    tack_steady_wait: float = tunable(
        30.0, "s", 0.0, 600.0, name="TACK_STEADY_WAIT",
        doc="TACK_SPD_STEADY bounds the tack speed only once a due tack has waited this long for "
            "the polar's tack speed (not below IRONS_SHEET_TWS); 0 = at once; the urgent tack "
            "(TACK_URG_M) bounds the wait's cost in the corridor "
            "(docs/guidance.md#param-tack-steady-wait)")
    tack_urgent_dist: float = tunable(
        8.0, "m", 0.0, 200.0, name="TACK_URG_M",
        doc="a due zigzag tack whose predicted excursion lies this far beyond the band no longer "
            "waits for the full tack speed: TACK_URG_RATIO of it will do; 0 = off "
            "(docs/guidance.md#param-tack-urg-m)")
    tack_urgent_ratio: float = tunable(
        0.85, "-", 0.0, 1.0, name="TACK_URG_RATIO",
        doc="fraction of the tack speed (no hysteresis) an urgent tack (TACK_URG_M) needs, "
            "never below TACK_MIN_SPD (docs/guidance.md#param-tack-urg-m)")
    tack_timeout: float = tunable(
        30.0, "s", 5.0, 300.0, name="TACK_TIMEOUT",
        doc="a tack whose bow has not crossed the wind onto the new board within this time has "
            "failed: the guidance goes back to the old board; the yacht tacks in 10-15 s")
    irons_speed_ratio: float = tunable(
        0.3, "-", 0.0, 1.0, name="IRONS_SPD_RATIO",
        doc="in irons: speed U below this fraction of the polar's close-hauled speed with the bow "
            "inside the no-go cone (or the steering stalled) for IRONS_TIME; 0 = never")
    irons_time: float = tunable(
        6.0, "s", 0.5, 120.0, name="IRONS_TIME",
        doc="how long the in-irons conditions must hold before the recovery starts; longer than "
            "the slow middle of a good tack")
    irons_bear_away: float = tunable(
        35.0, "deg", 5.0, 90.0, name="IRONS_BEAR_DEG",
        doc="recovery heading beyond the no-go cone: the boat bears away to theta_max + this off "
            "the wind (80 deg: a close reach, where the yacht accelerates fastest)")
    irons_build_ratio: float = tunable(
        0.7, "-", 0.0, 1.0, name="IRONS_BUILD",
        doc="after bearing away, the recovery heading is held until U reaches this fraction of "
            "the polar speed there (or IRONS_BUILD_T)")
    irons_early_sheet_wind: float = tunable(
        6.0, "m/s", 0.0, 30.0, name="IRONS_SHEET_TWS",
        doc="below this true wind the sheet comes back in 15 deg inside the no-go cone's edge "
            "when recovering from irons, above it IRONS_LATE_DEG outside the edge "
            "(docs/seamanship.md#irons)")
    irons_build_late: float = tunable(
        10.0, "deg", 0.0, 30.0, name="IRONS_LATE_DEG",
        doc="at or above IRONS_SHEET_TWS, the sheet comes back in after irons once the bow is this "
            "far outside the no-go cone: at the edge, slow, the sail's weather helm brought the "
            "bow back in against the rudder (docs/seamanship.md#irons)")
    irons_build_timeout: float = tunable(
        60.0, "s", 1.0, 600.0, name="IRONS_BUILD_T",
        doc="longest time spent building speed after an irons recovery")
    heel_max: float = tunable(
        20.0, "deg", 5.0, 60.0, name="SAIL_HEEL_MAX",
        doc="heel limit of both controllers' sail trim (ArduPilot SAIL_HEEL_MAX): beyond it the "
            "sheet is eased (docs/guidance.md#param-sail-heel-max)")
    vmg_boards: bool = tunable(
        True, "bool", name="SAIL_VMG_BOARDS",
        doc="1: the zigzag boards lie at the polar's best VMG angle where that is wider than "
            "theta_max (or further from the dead run than vartheta_max); 0: the paper's cones "
            "(docs/guidance.md#param-sail-vmg-boards)")
    foot_max: float = tunable(
        8.0, "deg", 0.0, 20.0, name="SAIL_FOOT_MAX",
        doc="footing in a seaway: the upwind boards lie up to this much further off the wind "
            "while the boat makes less than SAIL_FOOT_RATIO of the polar's speed on them "
            "(docs/seamanship.md#footing); 0 = never")
    foot_ratio: float = tunable(
        0.85, "-", 0.5, 1.0, name="SAIL_FOOT_RATIO",
        doc="speed on the upwind boards, as a fraction of the polar's, below which the boat "
            "foots; the full SAIL_FOOT_MAX at half the polar's speed")
    cone_on_heading: bool = tunable(
        True, "bool", name="SAIL_CONE_HDG",
        doc="1: theta_max and vartheta_max bound the HEADING (the sail stalls on the apparent wind "
            "over the bow); 0: the printed form, the COURSE at theta_max "
            "(docs/guidance.md#param-sail-cone-hdg)")
    maneuver_lead_time: float = tunable(
        2.0, "s", 0.0, 30.0, name="TACK_LEAD",
        doc="the Schmitt trigger (24)/(26) acts on the cross-track error the boat reaches once it "
            "has turned: y_e + T dy_e/dt + the arc of TACK_RADIUS / GYBE_RADIUS; T covers the "
            "turn getting going; 0 with both radii 0 = the printed trigger on y_e "
            "(docs/guidance.md#param-tack-radius)")
    tack_radius: float = tunable(
        15.0, "m", 0.0, 200.0, name="TACK_RADIUS",
        doc="turn radius of a tack in the trigger's prediction: the boat goes on out by "
            "R (1 - cos phi), phi its course's angle to the path "
            "(docs/guidance.md#param-tack-radius)")
    gybe_radius: float = tunable(
        18.0, "m", 0.0, 200.0, name="GYBE_RADIUS",
        doc="the same for a gybe (docs/guidance.md#param-tack-radius)")
    maneuver_radius_learn: bool = tunable(
        True, "bool", name="TACK_RAD_LEARN",
        doc="learn the two radii from the manoeuvres sailed (the excursion after each), within "
            "0.5-2 times their set values (docs/guidance.md#param-tack-radius)")
    turn_rate: float = tunable(
        7.0, "deg/s", 0.0, 60.0, name="WP_TURN_RATE",
        doc="turn anticipation onto a crosswind leg: the leg is left R tan(theta/2) before its end, "
            "R = U / this rate; 0 = no anticipation (docs/guidance.md#param-wp-turn-rate)")
    turn_anticipation_max: float = tunable(
        60.0, "m", 0.0, 1000.0, name="WP_TURN_MAX",
        doc="upper bound of the turn anticipation distance (turns beyond ~115 deg would "
            "otherwise start very early); m")
    # --- baseline (ArduPilot Rover sailboat) ---
    baseline_lookahead: float = tunable(
        20.0, "m", 1.0, 1000.0, name="BASE_L1_DIST",
        doc="baseline: distance of the pure-pursuit point ahead along the track (L1-like); "
            "ArduPilot's L1 distance ~ 0.24 NAVL1_PERIOD speed is 10-20 m for this yacht")
    baseline_xtrack_max: float = tunable(
        10.0, "m", 0.0, 1000.0, name="SAIL_XTRACK_MAX",
        doc="baseline: cross-track error that triggers a tack (ArduPilot SAIL_XTRACK_MAX, "
            "default 10 m); 0 = tack only when the target is reachable on the other tack")
    baseline_no_go_pad: float = tunable(
        10.0, "deg", 0.0, 30.0, name="BASE_NOGO_PAD",
        doc="baseline: band beyond the no-go angle inside which the tack logic stays in charge "
            "(ArduPilot SAILBOAT_NOGO_PAD, 10 deg)")
    baseline_tack_accuracy: float = tunable(
        10.0, "deg", 1.0, 45.0, name="BASE_TACK_ACC",
        doc="baseline: a tack is complete within this of its target heading "
                        "(ArduPilot SAILBOAT_TACKING_ACCURACY_DEG, 10 deg)")
    baseline_tack_timeout: float = tunable(
        20.0, "s", 1.0, 120.0, name="BASE_TACK_TOUT",
        doc="baseline: a tack is abandoned after this long; ArduPilot uses 5 s for small boats, a "
            "25.9 t yacht turning at 5-10 deg/s needs 10-20 s for 90 deg")
    baseline_tack_retry: float = tunable(
        5.0, "s", 0.0, 120.0, name="BASE_TACK_RETRY",
        doc="baseline: least time from the end of one tack to the start of the next (ArduPilot "
            "TACK_RETRY_TIME_MS, 5 s)")
    baseline_tack_dead_zone: float = tunable(
        5.0, "deg", 0.0, 30.0, name="BASE_TACK_DZ",
        doc="baseline: apparent-wind dead zone around the bow inside which the current tack is "
            "kept (ArduPilot SAILBOAT_TACK_DZ, 5 deg)")

    def __post_init__(self) -> None:
        check(self)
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
        return cls(**from_mapping(cls, d))

    def to_parameters(self) -> dict:
        """The parameters as the MAVLink parameter protocol exposes them: name -> float."""
        return to_protocol(self)


#: Parameter-protocol name (<= 16 characters) -> GuidanceParams field name.
PARAMETER_NAMES = parameter_names(GuidanceParams)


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
    wrapped = _remainder(true_wind_from + _PI, _TWO_PI)     # wrap_angle, inline
    return _PI if wrapped <= -_PI else wrapped


def upwind_heading(psi_tw: float) -> float:
    """The dead-upwind heading wrap(psi_tw + pi), rad.

    Note 1: the printed ``psi_tw - pi sgn(psi_tw)`` collapses onto psi_tw itself for psi_tw = 0
    (sgn(0) = 0), exactly the paper's wind; wrap(psi_tw + pi) is what it means.
    """
    wrapped = _remainder(psi_tw + _PI, _TWO_PI)             # wrap_angle, inline
    return _PI if wrapped <= -_PI else wrapped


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
    wrapped = _remainder(beta_ws, _TWO_PI)                   # wrap_angle, inline
    if wrapped <= -_PI:
        wrapped = _PI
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
    error = _remainder(psi - psi_r, _TWO_PI)                 # wrap_angle, inline
    if error <= -_PI:
        error = _PI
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
    off_upwind = abs(_remainder(path_angle - upwind_heading(psi_tw), _TWO_PI))
    off_downwind = abs(_remainder(path_angle - psi_tw, _TWO_PI))
    if previous is not None:
        # The held zone's cone widened by the margin, the other narrowed by it.
        theta_max = theta_max + margin if previous == "upwind" else theta_max - margin
        vartheta_max = (vartheta_max + margin if previous == "downwind"
                        else vartheta_max - margin)
    if off_upwind < theta_max:
        return "upwind"
    if off_downwind < vartheta_max:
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
