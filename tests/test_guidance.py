"""Composite ILOS guidance (Eqs. 14-27, 31, 35) and the ArduPilot-style baseline guidance.

Geometry and sign conventions, zones with hysteresis, the Schmitt trigger, the path variable, the
waypoint switching, degenerate inputs, and closed loops with a kinematic boat (a point moving at
constant speed along its heading, with a first-order, rate-limited heading response).
"""
import math
from dataclasses import fields

import pytest

from autopilot.guidance import (PARAMETER_NAMES, BaselineGuidance, CompositeILOS, GuidanceParams,
                                Waypoint, classify_leg_zone,
                                saturate_apparent_wind_angle, saturated_heading_error,
                                schmitt_tack_side, true_wind_toward, upwind_heading, wrap_angle)
from autopilot.ilos import maneuver_excursion
from autopilot.tunable import tunables
from autopilot.types import GuidanceOutput, NavState, event_names

DEG = math.pi / 180.0
WIND_SPEED = 8.5          # m/s, the paper's mean wind


# ---------------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------------
def nav(north, east, heading, speed=3.0, wind_from=0.0, wind_speed=WIND_SPEED, sideslip=0.0, t=0.0):
    """NavState of a boat moving at ``speed`` with ``sideslip``; apparent wind from the motion."""
    course = heading + sideslip
    vn, ve = speed * math.cos(course), speed * math.sin(course)
    toward = wind_from + math.pi
    an, ae = wind_speed * math.cos(toward) - vn, wind_speed * math.sin(toward) - ve
    apparent_from = math.atan2(-ae, -an)
    return NavState(time_s=t, north=north, east=east, heading=wrap_angle(heading), heel=0.0,
                    roll_rate=0.0, yaw_rate=0.0, surge=speed * math.cos(sideslip),
                    sway=speed * math.sin(sideslip), sog=speed, cog=wrap_angle(course),
                    sideslip=sideslip, apparent_wind_speed=math.hypot(an, ae),
                    apparent_wind_angle=wrap_angle(apparent_from - heading),
                    true_wind_speed=wind_speed, true_wind_from=wrap_angle(wind_from))


def all_finite(out: GuidanceOutput) -> bool:
    numbers = [getattr(out, f.name) for f in fields(out)
               if isinstance(getattr(out, f.name), (int, float))]
    return all(math.isfinite(x) for x in numbers)


def cross_track(north, east, a, b):
    psi_r = math.atan2(b[1] - a[1], b[0] - a[0])
    return -math.sin(psi_r) * (north - a[0]) + math.cos(psi_r) * (east - a[1])


def sail_kinematic(guidance, start, heading, wind_from, speed=3.0, dt=0.1, max_time=3000.0,
                   heading_tau=1.5, turn_rate_max=0.25, wind_of_time=None):
    """Closed loop with a kinematic boat; returns the list of (t, north, east, output)."""
    north, east, psi = start[0], start[1], heading
    t = 0.0
    log = []
    while t < max_time:
        wf = wind_of_time(t) if wind_of_time else wind_from
        out = guidance.update(nav(north, east, psi, speed, wf, t=t), dt)
        log.append((t, north, east, out))
        if out.mission_complete:
            break
        rate = wrap_angle(out.heading_ref - psi) / heading_tau
        rate = max(-turn_rate_max, min(turn_rate_max, rate))
        psi = wrap_angle(psi + rate * dt)
        north += speed * math.cos(psi) * dt
        east += speed * math.sin(psi) * dt
        t += dt
    return log


def event_times(log, name):
    return [t for (t, _, _, out) in log if name in event_names(out.events)]


# ---------------------------------------------------------------------------------------------
# Angles and the wind convention
# ---------------------------------------------------------------------------------------------
def test_wrap_angle_range_and_pi():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3.0 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-3.0 * math.pi) == pytest.approx(math.pi)
    for k in range(-20, 21):
        w = wrap_angle(0.37 * k)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.cos(w), math.cos(0.37 * k), abs_tol=1e-12)


def test_true_wind_toward_is_from_plus_pi_and_upwind_is_back():
    # Note 1: the paper's psi_tw = 0 (toward north) is wind FROM the south (180 deg).
    assert true_wind_toward(math.pi) == pytest.approx(0.0, abs=1e-15)
    assert true_wind_toward(0.0) == pytest.approx(math.pi)
    assert true_wind_toward(-90 * DEG) == pytest.approx(90 * DEG)
    for frm in (-3.0, -1.0, 0.0, 0.5, 2.9):
        back = upwind_heading(true_wind_toward(frm))
        assert wrap_angle(back - frm) == pytest.approx(0.0, abs=1e-12)
    # psi_tw = 0 exactly: the printed psi_tw - pi sgn(psi_tw) would give 0, the downwind heading.
    assert abs(upwind_heading(0.0)) == pytest.approx(math.pi)


# ---------------------------------------------------------------------------------------------
# Cross-track error sign (Eq. 14) and ILOS steering direction
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("leg_deg", [0, 30, 90, 135, 180, -150, -90, -45])
@pytest.mark.parametrize("side", [+1, -1])
def test_cross_track_sign_and_ilos_turns_back(leg_deg, side):
    psi_r = leg_deg * DEG
    a = (100.0, -50.0)
    b = (a[0] + 1000.0 * math.cos(psi_r), a[1] + 1000.0 * math.sin(psi_r))
    offset, along = 12.0, 300.0
    # starboard of the path direction = path direction + 90 deg
    n = a[0] + along * math.cos(psi_r) + side * offset * math.cos(psi_r + math.pi / 2)
    e = a[1] + along * math.sin(psi_r) + side * offset * math.sin(psi_r + math.pi / 2)
    g = CompositeILOS(GuidanceParams())
    g.set_path([a, b])
    wind_from = psi_r + math.pi / 2          # abeam: a crosswind leg
    out = g.update(nav(n, e, psi_r, wind_from=wind_from), 0.1)
    assert out.zone == "crosswind"
    assert out.cross_track_error == pytest.approx(side * offset, abs=1e-9)
    assert out.along_track_error == pytest.approx(0.0, abs=1e-9)     # eta(0) = projection
    assert wrap_angle(out.path_angle - psi_r) == pytest.approx(0.0, abs=1e-12)
    # (18): boat to starboard (y_e > 0) -> heading to port of the path, and vice versa.
    turn = wrap_angle(out.heading_ref - psi_r)
    assert turn * side < 0.0
    assert turn == pytest.approx(-math.atan(side * offset / 15.0), abs=1e-6)


def test_ilos_sideslip_compensation_and_integral():
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (1000.0, 0.0)])
    beta = 4.0 * DEG
    out = g.update(nav(100.0, 0.0, 0.0, sideslip=beta, wind_from=90 * DEG), 0.1)
    assert out.heading_ref == pytest.approx(-beta, abs=1e-12)        # course on the path
    # y_int integrates Eq. (19): a constant y_e = 5 m for 10 s at sigma = 0.02.
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (1000.0, 0.0)])
    y_int = 0.0
    for _ in range(100):
        g.update(nav(100.0, 5.0, 0.0, wind_from=90 * DEG), 0.1)
        y_int += 0.1 * 15.0 * 5.0 / ((5.0 + 0.02 * y_int) ** 2 + 15.0 ** 2)
    assert g.integral_state == pytest.approx(y_int, rel=1e-12)
    out = g.update(nav(100.0, 5.0, 0.0, wind_from=90 * DEG), 0.0)
    assert out.heading_ref == pytest.approx(-math.atan((5.0 + 0.02 * y_int) / 15.0), abs=1e-12)


# ---------------------------------------------------------------------------------------------
# Zones (notes 1, 9)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("leg_deg", [0.0, 63.0, 180.0, -117.0])
@pytest.mark.parametrize("side", [+1, -1])
@pytest.mark.parametrize("paper_cones", [False, True])
def test_zone_at_cone_boundaries_both_tacks(leg_deg, side, paper_cones):
    # The zone cones: the boards' angles in the wind (SAIL_VMG_BOARDS), the upwind one widened by
    # ZONE_LEEWAY_DEG; with both off, the paper's theta_max and vartheta_max.
    p = (GuidanceParams(vmg_boards=False, zone_leeway=0.0) if paper_cones
         else GuidanceParams())
    psi_r = leg_deg * DEG
    eps = 1e-6
    board = CompositeILOS(p).seamanship
    theta = board.upwind_board_angle(WIND_SPEED) + p.zone_leeway
    vartheta = board.downwind_board_angle(WIND_SPEED)
    if paper_cones:
        assert (theta, vartheta) == (p.no_go_angle, p.dead_run_angle)
    else:
        assert theta == pytest.approx(p.no_go_angle + 12 * DEG)      # 45 deg boards at 8.5 m/s
    cases = [
        (psi_r, "upwind"),                                   # dead upwind
        (psi_r + side * (theta - eps), "upwind"),            # just inside the no-go cone
        (psi_r + side * (theta + eps), "crosswind"),         # just outside
        (psi_r + side * 90 * DEG, "crosswind"),              # abeam
        (psi_r + math.pi + side * (vartheta - eps), "downwind"),
        (psi_r + math.pi + side * (vartheta + eps), "crosswind"),
        (psi_r + math.pi, "downwind"),                       # dead run
    ]
    for wind_from, zone in cases:
        assert classify_leg_zone(psi_r, true_wind_toward(wind_from), theta, vartheta) == zone
        g = CompositeILOS(p)
        g.set_path([(0.0, 0.0), (1000.0 * math.cos(psi_r), 1000.0 * math.sin(psi_r))])
        out = g.update(nav(0.0, 0.0, psi_r, wind_from=wind_from), 0.1)
        assert out.zone == zone, (leg_deg, side, wind_from)
        assert out.true_wind_toward == pytest.approx(wrap_angle(wind_from + math.pi), abs=1e-9)


def test_zone_hysteresis_boundaries():
    theta, vartheta, m = 45 * DEG, 30 * DEG, 5 * DEG
    eps = 1e-6
    tw = 0.0                           # toward north; upwind heading = 180 deg
    up = math.pi
    def zone(angle, previous):
        return classify_leg_zone(angle, tw, theta, vartheta, m, previous)
    for side in (+1, -1):
        # Held upwind: kept up to theta + m, left beyond.
        assert zone(up + side * (theta + m - eps), "upwind") == "upwind"
        assert zone(up + side * (theta + m + eps), "upwind") == "crosswind"
        # Held crosswind: upwind entered only inside theta - m.
        assert zone(up + side * (theta - m + eps), "crosswind") == "crosswind"
        assert zone(up + side * (theta - m - eps), "crosswind") == "upwind"
        # Downwind the same with vartheta.
        assert zone(side * (vartheta + m - eps), "downwind") == "downwind"
        assert zone(side * (vartheta + m + eps), "downwind") == "crosswind"
        assert zone(side * (vartheta - m + eps), "crosswind") == "crosswind"
        assert zone(side * (vartheta - m - eps), "crosswind") == "downwind"


@pytest.mark.parametrize("side", [+1, -1])
def test_zone_follows_wind_shifts_only_beyond_margin(side):
    # Leg north; wind shifts step by step (no extra zone filtering, so each step acts at once).
    # The paper's cone (45 deg), margin 5 deg.
    g = CompositeILOS(GuidanceParams(wind_zone_time_constant=0.0, vmg_boards=False,
                                     zone_leeway=0.0))
    g.set_path([(0.0, 0.0), (5000.0, 0.0)])
    sequence = [(40, "upwind"), (48, "upwind"), (52, "crosswind"), (44, "crosswind"),
                (41, "crosswind"), (39, "upwind"), (0, "upwind")]
    for off_deg, zone in sequence:
        out = g.update(nav(10.0, 0.0, 0.0, wind_from=side * off_deg * DEG), 0.1)
        assert out.zone == zone, (off_deg, out.zone)


def test_zone_does_not_chatter_with_wobbling_wind_near_the_boundary():
    # A leg 44 deg off the wind (inside the 45 deg cone) with the wind estimate wobbling +-3 deg:
    # the zone is decided once and kept for the leg (default filtering and hysteresis).
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (5000.0, 0.0)])
    zones = set()
    for k in range(3000):
        wobble = 3.0 * DEG * math.sin(0.7 * k * 0.1) * (1 if (k // 37) % 2 else -1)
        out = g.update(nav(10.0, 0.0, 0.0, wind_from=44 * DEG + wobble), 0.1)
        zones.add(out.zone)
    assert zones == {"upwind"}


# ---------------------------------------------------------------------------------------------
# Schmitt trigger (Eqs. 24, 26; note 11)
# ---------------------------------------------------------------------------------------------
def test_schmitt_trigger_flips_exactly_at_dc():
    d = 40.0
    assert schmitt_tack_side(-d + 1e-9, d, +1) == +1
    assert schmitt_tack_side(-d, d, +1) == -1
    assert schmitt_tack_side(d - 1e-9, d, -1) == -1
    assert schmitt_tack_side(d, d, -1) == +1
    assert schmitt_tack_side(+d, d, +1) == +1          # far side: no flip
    assert schmitt_tack_side(-d, d, -1) == -1
    assert schmitt_tack_side(3.0, d, 0) == +1          # no memory: sgn(y_e)
    assert schmitt_tack_side(-3.0, d, 0) == -1


@pytest.mark.parametrize("kind", ["upwind", "downwind"])
def test_zigzag_flips_exactly_at_dc_with_minimum_interval(kind):
    p = GuidanceParams()
    d = p.tack_distance if kind == "upwind" else p.gybe_distance
    event = "tack" if kind == "upwind" else "gybe"
    wind_from = 0.0 if kind == "upwind" else math.pi      # leg north
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    out = g.update(nav(100.0, 20.0, 0.0, wind_from=wind_from), 0.1)
    assert out.zone == kind and out.tack_side == +1 and event_names(out.events) == ()   # starts on its side
    # zeta = +1 steers to port of the path (y_e decreasing), Eq. (25)/(27) sign check.
    assert wrap_angle(out.heading_ref - out.path_angle) < 0.0
    out = g.update(nav(150.0, -d + 1e-6, 0.0, wind_from=wind_from), 1.0)
    assert out.tack_side == +1 and event_names(out.events) == ()
    out = g.update(nav(150.0, -d, 0.0, wind_from=wind_from), 1.0)
    assert out.tack_side == -1 and event_names(out.events) == (event,)
    assert wrap_angle(out.heading_ref - out.path_angle) > 0.0       # now to starboard
    # Immediately on the other boundary: held until min_maneuver_interval has passed.
    t_flip = g.time_s
    while g.time_s - t_flip < p.min_maneuver_interval - 1e-9:
        out = g.update(nav(150.0, d + 1.0, 0.0, wind_from=wind_from), 0.5)
        if g.time_s - t_flip < p.min_maneuver_interval - 1e-9:
            assert out.tack_side == -1 and event_names(out.events) == ()
    assert out.tack_side == +1 and event_names(out.events) == (event,)
    assert g.maneuver_counts == ((2, 0) if kind == "upwind" else (0, 2))


def test_zigzag_initial_side_near_path_follows_heading():
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (5000.0, 0.0)])
    # Within zigzag_start_band of the path, heading already on the starboard board (+45 deg):
    out = g.update(nav(0.0, 2.0, 40 * DEG, wind_from=0.0), 0.1)
    assert out.tack_side == -1                       # board psi_up + theta = +45 deg
    assert out.heading_ref == pytest.approx(45 * DEG, abs=1e-9)
    g.set_path([(0.0, 0.0), (5000.0, 0.0)])
    out = g.update(nav(0.0, 2.0, -40 * DEG, wind_from=0.0), 0.1)
    assert out.tack_side == +1
    assert out.heading_ref == pytest.approx(-45 * DEG, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# Kinematic closed loop: zigzags
# ---------------------------------------------------------------------------------------------
def _expected_maneuvers(length, d, cone, skew):
    """Leg length over the mean along-track run of one board between -d and +d."""
    runs = [2.0 * d / math.tan(cone + skew), 2.0 * d / math.tan(cone - skew)]
    return length / (0.5 * sum(runs))


#: The printed trigger (24)/(26) on y_e: no lead, no turn radius.
PRINTED_TRIGGER = {"maneuver_lead_time": 0.0, "tack_radius": 0.0, "gybe_radius": 0.0}


@pytest.mark.parametrize("printed", [True, False])
@pytest.mark.parametrize("kind", ["upwind", "downwind"])
@pytest.mark.parametrize("skew_deg", [0.0, 12.0, -12.0])
@pytest.mark.parametrize("start_east", [25.0, -25.0])
def test_kinematic_zigzag_geometry(kind, skew_deg, start_east, printed):
    # printed: the trigger (24)/(26) on y_e; by default it acts on y_e plus the excursion of the
    # turn (TACK_LEAD, TACK_RADIUS / GYBE_RADIUS), so this nimble kinematic boat turns early.
    p = GuidanceParams(**PRINTED_TRIGGER) if printed else GuidanceParams()
    length = 1500.0
    skew = skew_deg * DEG
    if kind == "upwind":
        wind_from, d, cone, event = skew, p.tack_distance, p.no_go_angle, "tack"
    else:
        wind_from, d, cone, event = math.pi + skew, p.gybe_distance, p.dead_run_angle, "gybe"
    g = CompositeILOS(p)
    a, b = (0.0, 0.0), (length, 0.0)
    g.set_path([a, b])
    log = sail_kinematic(g, (0.0, start_east), 0.0, wind_from)
    assert log[-1][3].mission_complete
    assert {out.zone for (_, _, _, out) in log} == {kind}
    times = event_times(log, event)
    n = len(times)
    expected = _expected_maneuvers(length, d, cone, skew)
    assert 0.75 * expected <= n <= 1.25 * expected, (n, expected)
    gaps = [t2 - t1 for t1, t2 in zip(times, times[1:])]
    assert min(gaps) >= p.min_maneuver_interval
    ye = [cross_track(nn, ee, a, b) for (_, nn, ee, _) in log]
    assert max(abs(y) for y in ye) <= d + 10.0
    # The boat really uses the band: it reaches both sides (less the trigger's anticipation on
    # the steeper board, crossing at cone + |skew|).
    steep = cone + abs(skew)
    radius = p.tack_radius if kind == "upwind" else p.gybe_radius
    reach = d - 1.0 - maneuver_excursion(3.0 * math.sin(steep), 3.0 * math.cos(steep),
                                         p.maneuver_lead_time, radius)
    assert max(ye) >= reach and min(ye) <= -reach
    other = "gybe" if event == "tack" else "tack"
    assert event_times(log, other) == []


def test_kinematic_zigzag_minimum_interval_binds():
    # With a 5 m band a board would take ~5 s: the 15 s minimum interval spaces the tacks.
    p = GuidanceParams(tack_distance=5.0, min_maneuver_interval=15.0)
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (800.0, 0.0)])
    log = sail_kinematic(g, (0.0, 0.0), 0.0, 0.0)
    times = event_times(log, "tack")
    gaps = [t2 - t1 for t1, t2 in zip(times, times[1:])]
    assert len(times) > 5
    assert min(gaps) >= 15.0 - 1e-9
    assert min(gaps) < 16.0                  # it was the interval, not the band, that spaced them


def test_kinematic_zigzag_survives_wind_shift_into_hysteresis_band():
    # An upwind leg; the wind veers until the leg is 48 deg off it (outside the 45 deg cone but
    # inside the 5 deg hysteresis): still upwind, and both boards still cross the path. The
    # kinematic boat sails at a fixed speed, not the polar's: no footing (SAIL_FOOT_MAX 0).
    p = GuidanceParams(foot_max=0.0)
    g = CompositeILOS(p)
    steep = 93 * DEG        # the far board's crossing: the trigger anticipates its excursion
    early = maneuver_excursion(3.0 * math.sin(steep), 3.0 * math.cos(steep),
                               p.maneuver_lead_time, p.tack_radius)
    # 3000 m: the wind is at 48 deg from about 1000 m on; the last 460 m are left out of the
    # band's reach, where the near board (5 deg across the path) fetches the end point from
    # inside d_c and the corridor narrows to its lay line (docs/guidance.md#finish-on-the-point).
    length = 3000.0
    g.set_path([(0.0, 0.0), (length, 0.0)])
    log = sail_kinematic(g, (0.0, 0.0), 0.0, 0.0,
                         wind_of_time=lambda t: min(48.0, t / 10.0) * DEG)
    assert log[-1][3].mission_complete
    assert {out.zone for (_, _, _, out) in log} == {"upwind"}
    ye = [cross_track(nn, ee, (0.0, 0.0), (length, 0.0)) for (_, nn, ee, _) in log]
    open_leg = [y for y, (_, nn, _, _) in zip(ye, log) if 1000.0 <= nn <= length - 460.0]
    # The far board now crosses the path at 93 deg (not 45), so the kinematic boat overshoots d_c
    # more while it turns through ~100 deg; the zigzag still holds the band.
    assert max(abs(y) for y in ye) <= p.tack_distance + 15.0
    reach = p.tack_distance - 1.0 - early
    assert max(open_leg) >= reach and min(open_leg) <= -reach
    # Every board stays at least theta_max off the wind (course = heading here, no sideslip),
    # within the lag of the 2 s wind filter behind a wind veering at 0.1 deg/s (0.2 deg).
    for t, _, _, out in log[300:]:
        off = abs(wrap_angle(out.heading_ref - min(48.0, t / 10.0) * DEG))
        assert off >= p.no_go_angle - 0.3 * DEG


def test_kinematic_crosswind_converges_without_maneuvers():
    g = CompositeILOS(GuidanceParams())
    a, b = (0.0, 0.0), (1200.0, 600.0)
    g.set_path([a, b])
    leg = math.atan2(600.0, 1200.0)
    log = sail_kinematic(g, (-100.0, 50.0), 0.0, leg - math.pi / 2)   # the crosswind variant
    assert log[-1][3].mission_complete
    assert {out.zone for (_, _, _, out) in log} == {"crosswind"}
    assert all(out.tack_side == 0 for (_, _, _, out) in log)
    tail = [abs(cross_track(n, e, a, b)) for (t, n, e, _) in log if t > 120.0]
    assert max(tail) < 0.5
    assert not any(ev in ("tack", "gybe") for (_, _, _, out) in log for ev in event_names(out.events))


def test_ilos_no_go_clamp():
    # Crosswind leg east, wind from the south; boat 60 m north of the path: (18) asks for a
    # course 76 deg to starboard of the path, i.e. 14 deg off the wind: clamped to theta_max.
    for clamp, expected in ((True, math.pi - 45 * DEG), (False, 90 * DEG + math.atan(60 / 15))):
        g = CompositeILOS(GuidanceParams(ilos_no_go_clamp=clamp))
        g.set_path([(0.0, 0.0), (0.0, 1000.0)])
        out = g.update(nav(60.0, 100.0, 90 * DEG, wind_from=math.pi), 0.1)
        assert out.zone == "crosswind"
        assert out.cross_track_error == pytest.approx(-60.0)
        assert out.heading_ref == pytest.approx(expected, abs=1e-9)


def test_ilos_no_go_clamp_in_light_air_is_the_upwind_boards_angle():
    # As above in 4 m/s: the clamp holds the heading at the zigzag boards' angle (the polar's
    # best VMG angle, wider than theta_max in light air), not at theta_max; with
    # SAIL_VMG_BOARDS off, at theta_max.
    for vmg, wider in ((True, True), (False, False)):
        g = CompositeILOS(GuidanceParams(vmg_boards=vmg))
        g.set_path([(0.0, 0.0), (0.0, 1000.0)])
        out = g.update(nav(60.0, 100.0, 90 * DEG, speed=1.5, wind_from=math.pi, wind_speed=4.0),
                       0.1)
        board = g.seamanship.zigzag_board_angle(4.0)
        assert out.zone == "crosswind"
        assert (board > 50 * DEG) == wider and (board == 45 * DEG) == (not wider)
        assert out.heading_ref == pytest.approx(math.pi - board, abs=1e-9)


@pytest.mark.parametrize("kind", ["upwind", "downwind"])
def test_zigzag_cones_bound_the_heading_not_the_course(kind):
    # SAIL_CONE_HDG (default): (25)/(27) without -beta_s, the heading sits at the cone; the
    # printed form (cone_on_heading off) puts the course there and pinches the heading.
    beta = 8 * DEG
    wind_from = 0.0 if kind == "upwind" else math.pi        # leg north
    cone = GuidanceParams().no_go_angle if kind == "upwind" else GuidanceParams().dead_run_angle
    axis = 0.0 if kind == "upwind" else 0.0                  # upwind and dead-run axes: north
    for on_heading, expected in ((True, axis - cone), (False, axis - cone - beta)):
        g = CompositeILOS(GuidanceParams(cone_on_heading=on_heading,
                                         sideslip_time_constant=0.0))
        g.set_path([(0.0, 0.0), (5000.0, 0.0)])
        # Heading -30 deg: the boat is on the zeta = +1 board, which it keeps (first board).
        out = g.update(nav(100.0, 20.0, -30 * DEG, sideslip=beta, wind_from=wind_from), 0.1)
        assert out.zone == kind and out.tack_side == +1
        assert out.heading_ref == pytest.approx(expected, abs=1e-12)


def test_ilos_clamp_acts_on_the_heading_with_the_side_of_the_course():
    # The comparative-crosswind start: leg 26.57 deg, wind from -63.43 deg (abeam), boat 89 m to
    # starboard, i.e. to leeward. (18) asks for a course 9.6 deg off the wind on its right-hand
    # side; a 10 deg sideslip puts psi_d = course - beta_s on the LEFT of the wind axis. The clamp
    # keeps the course's side and puts the heading at theta_max there (-18.4 deg), instead of
    # tacking onto -108.4 deg.
    leg = math.atan2(900.0, 1800.0)
    wind_from = leg - math.pi / 2
    g = CompositeILOS(GuidanceParams(sideslip_time_constant=0.0))
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    out = g.update(nav(-100.0, 50.0, 0.0, speed=2.0, sideslip=10 * DEG, wind_from=wind_from), 0.1)
    assert out.zone == "crosswind"
    assert out.cross_track_error == pytest.approx(89.44, abs=0.01)
    assert out.heading_ref == pytest.approx(wind_from + 45 * DEG, abs=1e-9)
    # Printed cone on the course: the course goes to the cone edge, the heading is beta_s lower.
    g = CompositeILOS(GuidanceParams(sideslip_time_constant=0.0, cone_on_heading=False))
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    out = g.update(nav(-100.0, 50.0, 0.0, speed=2.0, sideslip=10 * DEG, wind_from=wind_from), 0.1)
    assert out.heading_ref == pytest.approx(wind_from + 45 * DEG - 10 * DEG, abs=1e-9)


def _leg_point(psi_r, along, cross):
    """Position (north, east) at ``along`` m along a leg from the origin at psi_r, ``cross`` m
    to its starboard side."""
    return (along * math.cos(psi_r) - cross * math.sin(psi_r),
            along * math.sin(psi_r) + cross * math.cos(psi_r))


@pytest.mark.parametrize("margin_deg, expected_deg", [(5.0, 135.0), (0.0, -135.0)])
def test_ilos_clamp_side_has_hysteresis(margin_deg, expected_deg):
    # Leg 95 deg, wind from the south: 30 m to leeward, (18) asks for 158.4 deg, inside the
    # no-go cone on its left (east) side: heading 135 deg. 300 m to leeward it asks for 182.1 deg,
    # 2.1 deg past the wind axis: held on the same side while within zone_margin of the axis.
    psi_r = 95 * DEG
    g = CompositeILOS(GuidanceParams(sideslip_time_constant=0.0, zone_margin=margin_deg * DEG))
    g.set_path([(0.0, 0.0), _leg_point(psi_r, 1000.0, 0.0)])
    out = g.update(nav(*_leg_point(psi_r, 100.0, -30.0), 135 * DEG, wind_from=math.pi), 0.1)
    assert out.zone == "crosswind"
    assert out.heading_ref == pytest.approx(135 * DEG, abs=1e-9)
    out = g.update(nav(*_leg_point(psi_r, 100.0, -300.0), 135 * DEG, wind_from=math.pi), 0.1)
    assert out.heading_ref == pytest.approx(expected_deg * DEG, abs=1e-9)


def test_ilos_dead_run_clamp():
    # Leg east, wind from 230 deg (blowing toward 50 deg): the leg is 40 deg off the dead run,
    # a crosswind leg. 10 m to windward, (18) asks for 56.3 deg, 6.3 deg off the dead run:
    # clamped to ILOS_RUN_DEG = 15 deg off it, 65 deg (not to vartheta_max = 30 deg, 80 deg: a
    # broad reach may steer into the dead-run cone to hold its line). 5 m to windward (71.6 deg,
    # 21.6 deg off the run) is not clamped; with ILOS_RUN_DEG = vartheta_max it is, to 80 deg.
    wind_from = 230 * DEG
    cases = ((GuidanceParams(sideslip_time_constant=0.0), -10.0, 65 * DEG),
             (GuidanceParams(sideslip_time_constant=0.0), -5.0, 90 * DEG - math.atan(5 / 15)),
             (GuidanceParams(sideslip_time_constant=0.0, run_clamp_angle=30 * DEG), -5.0,
              80 * DEG),
             (GuidanceParams(sideslip_time_constant=0.0, run_clamp_angle=45 * DEG), -5.0,
              80 * DEG))                # at most vartheta_max
    for params, north, expected in cases:
        g = CompositeILOS(params)
        g.set_path([(0.0, 0.0), (0.0, 1000.0)])
        out = g.update(nav(north, 100.0, 90 * DEG, wind_from=wind_from), 0.1)
        assert out.zone == "crosswind"
        assert out.heading_ref == pytest.approx(expected, abs=1e-9)
    g = CompositeILOS(GuidanceParams(ilos_no_go_clamp=False, sideslip_time_constant=0.0))
    g.set_path([(0.0, 0.0), (0.0, 1000.0)])
    out = g.update(nav(-10.0, 100.0, 90 * DEG, wind_from=wind_from), 0.1)
    assert out.heading_ref == pytest.approx(90 * DEG - math.atan(10 / 15), abs=1e-9)


def test_no_tack_through_the_wind_below_the_minimum_speed():
    # Same start, but the boat's bow is already on the far side of the wind (heading -90 deg,
    # wind from -63.4 deg) and it is slow: it stays close-hauled on its own tack (-108.4 deg)
    # until it has the tack speed (TACK_SPD_RATIO of the polar's close-hauled speed, 2.44 m/s
    # in 8.5 m/s of wind) plus 10 %, then tacks onto the course's side (-18.4 deg). While it
    # waits it foots TACK_FOOT_DEG (10 deg) freer than close-hauled. (The polar alone here:
    # TACK_SPD_STEADY, the bound by the boat's own speed, has its own test below.)
    p = GuidanceParams(tack_steady_ratio=0.0)
    leg = math.atan2(900.0, 1800.0)
    wind_from = leg - math.pi / 2
    g = CompositeILOS(p)
    need = g.seamanship.tack_speed(WIND_SPEED)
    assert need == pytest.approx(p.tack_speed_ratio
                                 * g.seamanship.polar.speed(WIND_SPEED, p.no_go_angle))
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    out = g.update(nav(-100.0, 50.0, -90 * DEG, speed=1.0, wind_from=wind_from), 0.1)
    assert out.heading_ref == pytest.approx(wind_from - 55 * DEG, abs=1e-9)
    out = g.update(nav(-100.0, 50.0, -90 * DEG, speed=1.05 * need, wind_from=wind_from), 0.1)
    assert out.heading_ref == pytest.approx(wind_from - 55 * DEG, abs=1e-9)   # hysteresis
    out = g.update(nav(-100.0, 50.0, -90 * DEG, speed=1.15 * need, wind_from=wind_from), 0.1)
    assert out.heading_ref == pytest.approx(wind_from + 45 * DEG, abs=1e-9)
    # A fast boat tacks at once; TACK_MIN_SPD = TACK_SPD_RATIO = 0 disables the rule.
    for params, speed in ((p, 3.0), (GuidanceParams(tack_min_speed=0.0, tack_speed_ratio=0.0),
                                     0.2)):
        g = CompositeILOS(params)
        g.set_path([(0.0, 0.0), (1800.0, 900.0)])
        out = g.update(nav(-100.0, 50.0, -90 * DEG, speed=speed, wind_from=wind_from), 0.1)
        assert out.heading_ref == pytest.approx(wind_from + 45 * DEG, abs=1e-9)


def test_tack_speed_is_bounded_by_the_boats_own_speed():
    # In a sea the yacht sails below the calm-water polar: sailing steadily at 1.8 m/s, which is
    # below the polar's tack speed (2.44 m/s in 8.5 m/s of wind), it may still tack once its
    # speed is TACK_SPD_STEADY (0.9) of its 30 s mean, and never below TACK_MIN_SPD. The mean
    # starts from the polar's close-hauled speed: just after the start it does not tack yet.
    leg = math.atan2(900.0, 1800.0)
    wind_from = leg - math.pi / 2
    g = CompositeILOS(GuidanceParams(wear_wait=0.0))        # waits, never wears ship
    assert g.seamanship.tack_speed(WIND_SPEED) > 2.0
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    out = None
    for _ in range(5):
        out = g.update(nav(-100.0, 50.0, -90 * DEG, speed=1.8, wind_from=wind_from), 0.1)
    assert out.heading_ref == pytest.approx(wind_from - 55 * DEG, abs=1e-9)    # not yet
    for _ in range(200):        # the mean comes down to 1.8 m/s: a tack after 143 s
        out = g.update(nav(-100.0, 50.0, -90 * DEG, speed=1.8, wind_from=wind_from), 1.0)
    assert out.heading_ref == pytest.approx(wind_from + 45 * DEG, abs=1e-9)    # tacks
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    for _ in range(5):
        out = g.update(nav(-100.0, 50.0, -90 * DEG, speed=0.8, wind_from=wind_from), 0.1)
    assert out.heading_ref == pytest.approx(wind_from - 55 * DEG, abs=1e-9)    # < TACK_MIN_SPD


def test_crosswind_tack_without_the_speed_wears_ship():
    # The boat on the far side of the wind (wind from -63.4 deg), footed close-hauled 55 deg off
    # it (out of the no-go cone: no irons) at 0.8 m/s, below the tack speed: it holds that
    # heading for TACK_WEAR_TIME (40 s), then wears ship,
    # bearing away 60 deg ahead of its bow (one gybe event) and carrying the turn through even
    # once it is fast enough to tack; once the short turn to the ILOS heading no longer crosses
    # the wind (bow past the dead run), the ILOS heading (on the clamp at the upwind boards'
    # angle, 45 deg and the footing the slow board earned) returns.
    p = GuidanceParams(tack_steady_ratio=0.0)
    leg = math.atan2(900.0, 1800.0)
    wind_from = leg - math.pi / 2
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    footed = wind_from - 55 * DEG
    for _ in range(39):
        out = g.update(nav(-100.0, 50.0, footed, speed=0.8, wind_from=wind_from), 1.0)
        assert out.heading_ref == pytest.approx(wind_from - 55 * DEG, abs=1e-9)
        assert event_names(out.events) == ()
    out = g.update(nav(-100.0, 50.0, footed, speed=0.8, wind_from=wind_from), 1.0)
    assert event_names(out.events) == ("gybe",)
    assert out.heading_ref == pytest.approx(wind_from - 115 * DEG, abs=1e-9)
    out = g.update(nav(-100.0, 50.0, -160 * DEG, speed=3.0, wind_from=wind_from), 1.0)
    assert event_names(out.events) == ()
    assert out.heading_ref == pytest.approx(wrap_angle(wind_from - (96.57 + 60.0) * DEG), abs=1e-3)
    out = g.update(nav(-100.0, 50.0, 150 * DEG, speed=3.0, wind_from=wind_from), 1.0)
    board = g.seamanship.zigzag_board_angle(WIND_SPEED)   # 45 deg + the footing of the slow board
    assert 45 * DEG < board < 55 * DEG
    assert out.heading_ref == pytest.approx(wind_from + board, abs=1e-9)
    # TACK_WEAR_TIME = 0: it waits for the speed however long.
    g = CompositeILOS(GuidanceParams(tack_steady_ratio=0.0, wear_wait=0.0))
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    for _ in range(300):
        out = g.update(nav(-100.0, 50.0, footed, speed=0.8, wind_from=wind_from), 1.0)
    assert out.heading_ref == pytest.approx(wind_from - 55 * DEG, abs=1e-9)


def test_due_zigzag_tack_waits_for_the_minimum_speed():
    p = GuidanceParams(**PRINTED_TRIGGER)
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    g.update(nav(100.0, 20.0, 0.0, wind_from=0.0), 0.1)                    # zeta = +1
    out = g.update(nav(150.0, -45.0, 0.0, speed=1.0, wind_from=0.0), 20.0)
    assert out.tack_side == +1 and event_names(out.events) == ()                         # too slow
    out = g.update(nav(150.0, -45.0, 0.0, speed=3.0, wind_from=0.0), 1.0)
    assert out.tack_side == -1 and event_names(out.events) == ("tack",)
    # gybes do not pass the bow through the wind: not held
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    g.update(nav(100.0, 10.0, 0.0, wind_from=math.pi), 0.1)
    out = g.update(nav(150.0, -30.0, 0.0, speed=1.0, wind_from=math.pi), 20.0)
    assert event_names(out.events) == ("gybe",)


@pytest.mark.parametrize("beyond, speed_ratio, urgent, tacks", [
    (8.5, 0.9, 8.0, True),      # far enough out: 0.85 of the tack speed will do
    (7.5, 0.9, 8.0, False),     # not yet TACK_URG_M beyond the band: waits for the speed
    (8.5, 0.8, 8.0, False),     # under TACK_URG_RATIO of it: waits
    (8.5, 0.9, 0.0, False),     # TACK_URG_M = 0: off
])
def test_urgent_zigzag_tack_needs_less_speed(beyond, speed_ratio, urgent, tacks):
    # The printed trigger (no lead, no arc), the polar's tack speed alone (no steady bound).
    p = GuidanceParams(**PRINTED_TRIGGER, tack_steady_ratio=0.0, tack_urgent_dist=urgent)
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    g.update(nav(100.0, 20.0, 0.0, wind_from=0.0), 0.1)                    # zeta = +1
    need = g.seamanship.tack_speed(WIND_SPEED)
    assert need * p.tack_urgent_ratio > p.tack_min_speed
    east = -p.tack_distance - beyond
    out = g.update(nav(150.0, east, 0.0, speed=speed_ratio * need, wind_from=0.0), 20.0)
    assert (out.tack_side == -1) == tacks
    assert event_names(out.events) == (("tack",) if tacks else ())


def test_maneuver_excursion_is_the_lead_plus_the_arc_of_the_turn():
    # y_e + T dy_e/dt + R (1 - cos phi) toward the side the boat moves to; the arc fades below
    # |sin phi| = 0.5 (a boat heading back along the path has no outward side).
    for phi_deg, lateral_sign in ((45.0, 1.0), (45.0, -1.0), (115.0, 1.0), (90.0, -1.0)):
        phi = phi_deg * DEG
        lateral, along = lateral_sign * 2.0 * math.sin(phi), 2.0 * math.cos(phi)
        expected = 2.0 * lateral + lateral_sign * 15.0 * (1.0 - math.cos(phi))
        assert maneuver_excursion(lateral, along, 2.0, 15.0) == pytest.approx(expected, rel=1e-12)
    # 170 deg: sin = 0.17, a third of the arc.
    phi = 170 * DEG
    lateral, along = 2.0 * math.sin(phi), 2.0 * math.cos(phi)
    arc = 15.0 * (1.0 - math.cos(phi)) * math.sin(phi) / 0.5
    assert maneuver_excursion(lateral, along, 2.0, 15.0) == pytest.approx(2.0 * lateral + arc)
    assert maneuver_excursion(0.0, 0.0, 2.0, 15.0) == 0.0
    assert maneuver_excursion(1.0, 1.0, 0.0, 0.0) == 0.0          # the printed trigger


@pytest.mark.parametrize("kind", ["upwind", "downwind"])
def test_maneuver_lead_flips_on_the_predicted_cross_track_error(kind):
    # zeta = +1 board, the boat moving to port across the path (course = heading here): the
    # flip comes when y_e plus the excursion of the turn reaches -d_c.
    p = GuidanceParams()
    d = p.tack_distance if kind == "upwind" else p.gybe_distance
    cone = p.no_go_angle if kind == "upwind" else p.dead_run_angle
    radius = p.tack_radius if kind == "upwind" else p.gybe_radius
    wind_from = 0.0 if kind == "upwind" else math.pi
    speed = 3.0
    early = -maneuver_excursion(-speed * math.sin(cone), speed * math.cos(cone),
                                p.maneuver_lead_time, radius)
    assert early == pytest.approx(p.maneuver_lead_time * speed * math.sin(cone)
                                  + radius * (1.0 - math.cos(cone)))
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    out = g.update(nav(100.0, 20.0, -cone, speed=speed, wind_from=wind_from), 0.1)
    assert out.tack_side == +1
    out = g.update(nav(150.0, -d + early + 0.01, -cone, speed=speed, wind_from=wind_from), 20.0)
    assert out.tack_side == +1 and event_names(out.events) == ()
    out = g.update(nav(150.0, -d + early - 0.01, -cone, speed=speed, wind_from=wind_from), 0.1)
    assert out.tack_side == -1 and event_names(out.events) != ()
    # moving away from the boundary (just after a flip) the prediction never flips back early
    out = g.update(nav(150.0, -d + 5.0, -cone, speed=speed, wind_from=wind_from), 30.0)
    assert out.tack_side == -1


@pytest.mark.parametrize("learn", [True, False])
def test_maneuver_radius_is_learned_from_the_excursion_after_a_tack(learn):
    # A tack triggered on a board crossing the path at 45 deg (2.1 m/s across it); the boat
    # goes on out for 8 s (17 m) before it comes back. The radius that explains it,
    # (17 - TACK_LEAD x 2.1) / (1 - cos 45), 43.5 m, is beyond 2 x TACK_RADIUS: the radius moves
    # half way, to 29.2 m, within the bound; the next trigger on that side comes that much
    # earlier. TACK_RAD_LEARN off: nothing is learned.
    p = GuidanceParams(maneuver_radius_learn=learn)
    d, cone, speed = p.tack_distance, p.no_go_angle, 3.0
    rate = speed * math.sin(cone)
    arc = 1.0 - math.cos(cone)
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    g.update(nav(100.0, 20.0, -cone, speed=speed), 0.1)
    y_trigger = -d + p.maneuver_lead_time * rate + p.tack_radius * arc - 0.01
    out = g.update(nav(150.0, y_trigger, -cone, speed=speed), 20.0)
    assert event_names(out.events) == ("tack",)
    y = y_trigger
    for _ in range(80):                              # 8 s more on out at 2.1 m/s
        y -= rate * 0.1
        g.update(nav(160.0, y, -cone, speed=speed), 0.1)
    for _ in range(30):                              # then back across the path
        y += rate * 0.1
        g.update(nav(170.0, y, cone, speed=speed), 0.1)
    observed = (8.0 * rate - p.maneuver_lead_time * rate) / arc
    learned = p.tack_radius + 0.5 * (observed - p.tack_radius)
    expected = min(learned, 2.0 * p.tack_radius) if learn else p.tack_radius
    assert g._radius["upwind"] == pytest.approx(expected, rel=1e-6)
    assert g._radius["downwind"] == p.gybe_radius
    # The next tack, from the zeta = -1 board crossing to +y, anticipates the learned radius.
    early = p.maneuver_lead_time * rate + expected * arc
    out = g.update(nav(200.0, d - early - 0.02, cone, speed=speed), 20.0)
    assert event_names(out.events) == ()
    out = g.update(nav(200.0, d - early + 0.01, cone, speed=speed), 0.1)
    assert event_names(out.events) == ("tack",)


# ---------------------------------------------------------------------------------------------
# Heading wrap at +-pi and the heading_ref rate
# ---------------------------------------------------------------------------------------------
def test_heading_wrap_on_a_southbound_leg():
    g = CompositeILOS(GuidanceParams(heading_rate_time_constant=0.0))
    g.set_path([(0.0, 0.0), (-2000.0, 0.0)])           # psi_r = 180 deg
    refs, rates = [], []
    for k in range(201):
        east = -10.0 + 0.1 * k                          # crosses the path: y_e from + to -
        out = g.update(nav(-100.0 - k * 0.1, east, math.pi, wind_from=90 * DEG), 0.1)
        assert out.path_angle == pytest.approx(math.pi)
        assert out.cross_track_error == pytest.approx(-east, abs=1e-9)
        assert -math.pi < out.heading_ref <= math.pi
        refs.append(out.heading_ref)
        rates.append(out.heading_ref_rate)
    assert refs[0] < 0.0 < refs[-1] or refs[0] > 0.0 > refs[-1]     # it did cross +-pi
    assert max(abs(r) for r in rates) < 0.1                         # no 2 pi / dt spike
    # The rate is the (wrapped) finite difference of heading_ref.
    assert rates[150] == pytest.approx(wrap_angle(refs[150] - refs[149]) / 0.1, rel=1e-9)


def test_upwind_zigzag_on_a_southbound_leg_wraps():
    # The kinematic boat's fixed speed is not the polar's: no footing (SAIL_FOOT_MAX 0).
    g = CompositeILOS(GuidanceParams(foot_max=0.0))
    g.set_path([(0.0, 0.0), (-2000.0, 0.0)])
    log = sail_kinematic(g, (0.0, 0.0), math.pi, math.pi)       # wind from the south: upwind
    assert log[-1][3].mission_complete
    headings = {round(out.heading_ref / DEG) for (_, _, _, out) in log}
    assert headings == {135, -135}
    assert len(event_times(log, "tack")) >= 20


def test_heading_rate_has_no_spike_at_tacks():
    p = GuidanceParams()
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (1500.0, 0.0)])
    log = sail_kinematic(g, (0.0, 0.0), 0.0, 0.0)
    assert max(abs(out.heading_ref_rate) for (_, _, _, out) in log) <= p.heading_rate_max


# ---------------------------------------------------------------------------------------------
# Path variable (Eqs. 21, 22), waypoint switching
# ---------------------------------------------------------------------------------------------
def test_eta_update_law_and_virtual_speed():
    p = GuidanceParams(sideslip_time_constant=0.0)      # the sideslip used as given
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (400.0, 0.0), (400.0, 1000.0)])
    g.set_speed(10.0)
    dt, speed = 0.1, 3.0
    north = 50.0
    out = g.update(nav(north, 0.0, 0.0, speed, wind_from=90 * DEG), dt)
    eta0 = 50.0 / 400.0
    # after the first update eta has advanced by u_d dt / L with u_d = U cos(0) + k_x * 0 = U
    assert out.speed_ref == pytest.approx(speed)
    assert g.path.eta == pytest.approx(eta0 + speed * dt / 400.0)
    for k in range(1, 50):
        north += speed * dt
        out = g.update(nav(north, 0.0, 0.0, speed, wind_from=90 * DEG), dt)
        assert out.along_track_error == pytest.approx(0.0, abs=1e-9)
    assert g.path.eta == pytest.approx(eta0 + 50 * speed * dt / 400.0)
    # Saturated: u_d* = 1 m/s < U: u_d = u_d*, d eta/dt = u_d*/L, x_e grows at U - u_d*.
    g.set_speed(1.0)
    eta = g.path.eta
    x_e = []
    for k in range(30):
        north += speed * dt
        out = g.update(nav(north, 0.0, 0.0, speed, wind_from=90 * DEG), dt)
        x_e.append(out.along_track_error)
        assert out.speed_ref == 1.0
        assert out.set_speed == 1.0
    assert g.path.eta == pytest.approx(eta + 30 * 1.0 * dt / 400.0)
    assert x_e[-1] - x_e[-2] == pytest.approx((speed - 1.0) * dt, rel=1e-9)
    # x_e is bounded (along_track_error_max): the reference point is dragged along.
    for k in range(200):
        north += speed * dt
        out = g.update(nav(north, 0.0, 0.0, speed, wind_from=90 * DEG), dt)
    assert out.along_track_error == pytest.approx(GuidanceParams().along_track_error_max)
    # Below the set speed u_d = U cos(psi - psi_r + beta_s) + k_x x_e (Eq. 21).
    g.set_speed(10.0)
    out = g.update(nav(north, 0.0, 20 * DEG, speed, wind_from=90 * DEG, sideslip=3 * DEG), 0.0)
    assert out.speed_ref == pytest.approx(speed * math.cos(23 * DEG)
                                          + p.along_track_gain * out.along_track_error)


def test_along_track_error_carries_over_a_leg_switch():
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (400.0, 0.0), (400.0, 1000.0)])
    g.set_speed(2.5)
    dt, speed, north = 0.1, 3.0, 350.0
    previous = g.update(nav(north, 0.0, 0.0, speed, wind_from=90 * DEG), dt)
    while True:
        north += speed * dt
        out = g.update(nav(north, 0.0, 0.0, speed, wind_from=90 * DEG), dt)
        if out.leg_index == 1:
            break
        previous = out
    assert event_names(out.events) == ("waypoint_reached:1",) and out.target_index == 2
    assert 0.0 < previous.along_track_error < 10.0                       # not at the bound
    # x_e keeps growing at (U - u_d*) dt through the switch: no jump
    assert out.along_track_error == pytest.approx(previous.along_track_error + 0.5 * dt, abs=1e-9)
    # Second leg is 1000 m long: d eta/dt = u_d / 1000 (Eq. 22)
    eta = g.path.eta
    out = g.update(nav(north, 0.0, 90 * DEG, speed, wind_from=0.0), dt)
    assert g.path.eta - eta == pytest.approx(out.speed_ref * dt / 1000.0)


def test_set_speed_limits():
    g = CompositeILOS(GuidanceParams())
    assert g.set_speed_value == 7.0                  # (52)
    g.set_speed(50.0)
    assert g.set_speed_value == GuidanceParams().set_speed_max
    g.set_speed(-1.0)
    assert g.set_speed_value == 0.0
    with pytest.raises(ValueError):
        g.set_speed(float("nan"))


def test_waypoint_switching_and_mission_complete():
    wps = [(0.0, 0.0), (300.0, 0.0), (300.0, 300.0)]
    g = CompositeILOS(GuidanceParams())
    g.set_path(wps)
    log = sail_kinematic(g, (-20.0, 10.0), 0.0, -45 * DEG)     # both legs crosswind
    events = [ev for (_, _, _, out) in log for ev in event_names(out.events)]
    assert events == ["waypoint_reached:1", "waypoint_reached:2", "mission_complete"]
    legs = [out.leg_index for (_, _, _, out) in log]
    assert legs == sorted(legs) and set(legs) == {0, 1}
    assert all(out.target_index == out.leg_index + 1 for (_, _, _, out) in log)
    last = log[-1][3]
    assert last.mission_complete and last.leg_index == 1
    # After completion: no more events, the extension of the last leg is followed.
    out = g.update(nav(300.0, 320.0, 90 * DEG, wind_from=-45 * DEG), 0.1)
    assert out.mission_complete and event_names(out.events) == () and out.leg_index == 1
    assert out.distance_to_target == pytest.approx(20.0)


def test_switching_by_radius_and_by_passing_the_perpendicular():
    p = GuidanceParams(acceptance_radius=10.0)
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)])
    out = g.update(nav(80.0, 0.0, 0.0, wind_from=90 * DEG), 0.1)
    assert out.leg_index == 0 and out.distance_to_target == pytest.approx(20.0)
    assert out.bearing_to_target == pytest.approx(0.0)
    out = g.update(nav(91.0, 0.0, 0.0, wind_from=90 * DEG), 0.1)     # inside 10 m, not passed
    assert out.leg_index == 1 and event_names(out.events) == ("waypoint_reached:1",)
    # passing the perpendicular 30 m off the track
    g.set_path([(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)])
    out = g.update(nav(99.0, -30.0, 0.0, wind_from=90 * DEG), 0.1)
    assert out.leg_index == 0
    out = g.update(nav(100.5, -30.0, 0.0, wind_from=90 * DEG), 0.1)
    assert out.leg_index == 1 and event_names(out.events) == ("waypoint_reached:1",)
    # a waypoint's own radius overrides the default
    g.set_path([(0.0, 0.0), Waypoint(100.0, 0.0, acceptance_radius=40.0), (100.0, 100.0, 5.0)])
    out = g.update(nav(61.0, 0.0, 0.0, wind_from=90 * DEG), 0.1)
    assert out.leg_index == 1
    out = g.update(nav(100.0, 94.0, 90 * DEG, wind_from=0.0), 0.1)
    assert not out.mission_complete
    out = g.update(nav(100.0, 95.5, 90 * DEG, wind_from=0.0), 0.1)
    assert out.mission_complete and event_names(out.events) == ("waypoint_reached:2", "mission_complete")


def test_turn_anticipation_onto_a_crosswind_leg():
    # Leg north then east. R = U / WP_TURN_RATE; a 90 deg turn starts R tan(45 deg) = R before
    # the corner, but only when the next leg is a crosswind (line-tracking) leg.
    p = GuidanceParams()
    speed = 3.0
    lead = speed / p.turn_rate * math.tan(math.pi / 4)
    path = [(0.0, 0.0), (400.0, 0.0), (400.0, 1000.0)]

    def leg_at(along, wind_from, params=p):
        g = CompositeILOS(params)
        g.set_path(path)
        g.update(nav(100.0, 0.0, 0.0, speed=speed, wind_from=wind_from), 0.1)
        return g.update(nav(along, 0.0, 0.0, speed=speed, wind_from=wind_from), 0.1)

    # wind from the north: leg 0 upwind, leg 1 a beam reach (crosswind)
    assert leg_at(400.0 - lead - 0.01, 0.0).leg_index == 0
    out = leg_at(400.0 - lead + 0.01, 0.0)
    assert out.leg_index == 1 and event_names(out.events) == ("waypoint_reached:1",)
    assert out.cross_track_error == pytest.approx(lead - 0.01, abs=1e-9)   # south: starboard
    # wind from the west: leg 1 runs dead downwind (zigzag), nothing to anticipate
    assert leg_at(400.0 - lead + 0.01, 270 * DEG).leg_index == 0
    assert leg_at(400.0 - p.acceptance_radius + 0.01, 270 * DEG).leg_index == 1
    # arriving on a course 30 deg to the left of the leg, the turn onto leg 1 is 120 deg
    g = CompositeILOS(GuidanceParams(sideslip_time_constant=0.0))
    g.set_path(path)
    g.update(nav(100.0, 0.0, 0.0, speed=speed, wind_from=0.0), 0.1)
    wide = speed / p.turn_rate * math.tan(60 * DEG)
    out = g.update(nav(400.0 - wide - 0.01, 0.0, -20 * DEG, speed=speed, sideslip=-10 * DEG,
                       wind_from=0.0), 0.1)
    assert out.leg_index == 0
    out = g.update(nav(400.0 - wide + 0.01, 0.0, -20 * DEG, speed=speed, sideslip=-10 * DEG,
                       wind_from=0.0), 0.1)
    assert out.leg_index == 1
    # WP_TURN_RATE = 0 switches off the anticipation
    assert leg_at(400.0 - lead + 0.01, 0.0, GuidanceParams(turn_rate=0.0)).leg_index == 0
    # a sharp turn is bounded by WP_TURN_MAX
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (400.0, 0.0), (400.0 - 1000.0 * math.cos(30 * DEG),
                                             1000.0 * math.sin(30 * DEG))])   # 150 deg turn
    g.update(nav(100.0, 0.0, 0.0, speed=speed, wind_from=60 * DEG), 0.1)
    assert speed / p.turn_rate * math.tan(75 * DEG) > p.turn_anticipation_max
    out = g.update(nav(400.0 - p.turn_anticipation_max - 0.01, 0.0, 0.0, speed=speed,
                       wind_from=60 * DEG), 0.1)
    assert out.leg_index == 0
    out = g.update(nav(400.0 - p.turn_anticipation_max + 0.01, 0.0, 0.0, speed=speed,
                       wind_from=60 * DEG), 0.1)
    assert out.leg_index == 1 and out.zone == "crosswind"


def test_start_index_and_origin():
    wps = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]
    g = CompositeILOS(GuidanceParams())
    g.set_path(wps, start_index=1)
    out = g.update(nav(50.0, 20.0, 0.0, wind_from=0.0), 0.1)
    assert out.leg_index == 1 and out.target_index == 2
    assert out.path_angle == pytest.approx(90 * DEG)
    assert out.cross_track_error == pytest.approx(50.0)     # 50 m to starboard of an eastbound leg
    g.set_path(wps, start_index=1, origin=(50.0, 20.0))
    out = g.update(nav(50.0, 20.0, 0.0, wind_from=0.0), 0.1)
    assert out.cross_track_error == pytest.approx(0.0, abs=1e-9)
    assert out.path_angle == pytest.approx(math.atan2(80.0, 50.0))
    with pytest.raises(ValueError):
        g.set_path(wps, start_index=2)
    with pytest.raises(ValueError):
        g.set_path([(0.0, 0.0)])
    with pytest.raises(RuntimeError):
        CompositeILOS(GuidanceParams()).update(nav(0.0, 0.0, 0.0), 0.1)


# ---------------------------------------------------------------------------------------------
# Eq. (31) and Eq. (35) helpers
# ---------------------------------------------------------------------------------------------
def test_saturate_apparent_wind_angle():
    th, vt = 45 * DEG, 30 * DEG
    f = saturate_apparent_wind_angle
    assert f(0.0, th, vt) == th
    assert f(0.1, th, vt) == th
    assert f(-0.1, th, vt) == -th
    assert f(1.0, th, vt) == 1.0
    assert f(-2.0, th, vt) == -2.0
    assert f(math.pi, th, vt) == pytest.approx(math.pi - vt)
    assert f(-math.pi + 0.1, th, vt) == pytest.approx(-(math.pi - vt))
    # the paper's [0, 2 pi) form: 2 pi - 0.1 is -0.1 -> 2 pi - theta_max, i.e. -theta_max
    assert f(2 * math.pi - 0.1, th, vt) == pytest.approx(-th)
    assert f(math.pi + 0.2, th, vt) == pytest.approx(-(math.pi - vt))
    for k in range(-400, 401):
        x = k * 0.01
        y = f(x, th, vt)
        assert th <= abs(y) <= math.pi - vt + 1e-12
        if x != 0.0 and abs(wrap_angle(x)) != math.pi:
            assert f(-x, th, vt) == pytest.approx(-y)                 # symmetric on both tacks
        if th <= abs(wrap_angle(x)) <= math.pi - vt:
            assert y == pytest.approx(wrap_angle(x))                  # untouched between cones
    with pytest.raises(ValueError):
        f(0.3, 100 * DEG, 90 * DEG)


def test_saturated_heading_error():
    ell = 0.1
    f = saturated_heading_error
    assert f(0.3, 0.0, ell) == pytest.approx(0.3)
    assert f(0.0, 0.3, ell) == pytest.approx(-0.3)
    assert f(math.pi / 2, 0.0, ell) == pytest.approx(math.pi / 2 - ell)
    assert f(-2.0, 0.0, ell) == pytest.approx(-(math.pi / 2 - ell))
    # continuous clamp, also inside the ell-wide band just below pi/2
    assert f(math.pi / 2 - ell / 2, 0.0, ell) == pytest.approx(math.pi / 2 - ell)
    assert f(3.0, -3.0, ell) == pytest.approx(wrap_angle(6.0))                     # wrapped first
    for k in range(-700, 701):
        e = f(k * 0.01, 0.0, ell)
        assert math.cos(e) >= math.sin(ell) - 1e-12
    with pytest.raises(ValueError):
        f(0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# Degenerate inputs
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cls", [CompositeILOS, BaselineGuidance])
def test_degenerate_inputs_stay_finite(cls):
    g = cls(GuidanceParams())
    # zero-length first leg: passed at once
    g.set_path([(0.0, 0.0), (0.0, 0.0), (100.0, 0.0)])
    out = g.update(nav(-5.0, 3.0, 0.0), 0.1)
    assert all_finite(out)
    assert out.leg_index == 1 and event_names(out.events) == ("waypoint_reached:1",)
    # boat exactly on the first waypoint, and exactly on the target
    g.set_path([(0.0, 0.0), (100.0, 0.0)])
    assert all_finite(g.update(nav(0.0, 0.0, 0.0), 0.1))
    out = g.update(nav(100.0, 0.0, 0.0), 0.1)
    assert all_finite(out) and out.mission_complete
    # a path of two coincident points
    g.set_path([(5.0, 5.0), (5.0, 5.0)])
    out = g.update(nav(5.0, 5.0, 1.0), 0.1)
    assert all_finite(out) and out.mission_complete
    # zero wind, zero speed, NaN wind and sideslip, dt = 0
    g.set_path([(0.0, 0.0), (100.0, 0.0)])
    for state in (nav(10.0, 1.0, 0.0, speed=0.0, wind_speed=0.0),
                  nav(10.0, 1.0, 0.0, speed=0.0, wind_speed=0.0, sideslip=1.5),
                  NavState(0.0, 10.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.nan,
                           math.nan, math.nan, math.nan, math.nan)):
        for dt in (0.1, 0.0):
            out = g.update(state, dt)
            assert all_finite(out), state
            assert out.zone == "crosswind"
    with pytest.raises(ValueError):
        g.update(nav(math.nan, 0.0, 0.0), 0.1)
    with pytest.raises(ValueError):
        g.update(nav(0.0, 0.0, 0.0), -0.1)


def test_wind_dropping_out_keeps_the_zone_and_direction():
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (1000.0, 0.0)])
    out = g.update(nav(0.0, 20.0, 0.0, wind_from=0.0), 0.1)
    assert out.zone == "upwind" and out.tack_side == +1
    for _ in range(50):
        out = g.update(nav(0.0, 20.0, 0.0, wind_from=2.0, wind_speed=0.2), 0.1)
    assert out.zone == "upwind"
    assert out.heading_ref == pytest.approx(-45 * DEG, abs=1e-9)     # last trusted wind


def test_sideslip_is_bounded_and_faded_at_low_speed():
    g = CompositeILOS(GuidanceParams(sideslip_time_constant=0.0))
    g.set_path([(0.0, 0.0), (1000.0, 0.0)])
    out = g.update(nav(100.0, 0.0, 0.0, speed=3.0, sideslip=80 * DEG, wind_from=90 * DEG), 0.1)
    assert out.heading_ref == pytest.approx(-20 * DEG, abs=1e-9)
    out = g.update(nav(100.0, 0.0, 0.0, speed=0.25, sideslip=10 * DEG, wind_from=90 * DEG), 0.0)
    assert out.heading_ref == pytest.approx(-5 * DEG, abs=1e-9)


def test_sideslip_low_pass_is_an_exact_first_order_step():
    # SSLIP_TAU: the first sample initialises, then beta += (1 - exp(-dt/tau)) (beta_in - beta);
    # dt = 0 evaluates without filtering further. The bound and fade act before the filter.
    tau = GuidanceParams().sideslip_time_constant
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (1000.0, 0.0)])
    out = g.update(nav(100.0, 0.0, 0.0, sideslip=0.0, wind_from=90 * DEG), 0.1)
    assert out.heading_ref == pytest.approx(0.0, abs=1e-12)
    beta = 0.0
    for _ in range(30):
        out = g.update(nav(100.0, 0.0, 0.0, sideslip=6 * DEG, wind_from=90 * DEG), 0.1)
        beta += (1.0 - math.exp(-0.1 / tau)) * (6 * DEG - beta)
        assert out.heading_ref == pytest.approx(-beta, abs=1e-12)     # course on the path
    held = g.update(nav(100.0, 0.0, 0.0, sideslip=-6 * DEG, wind_from=90 * DEG), 0.0)
    assert held.heading_ref == pytest.approx(-beta, abs=1e-12)
    assert 0.4 * 6 * DEG < beta < 0.5 * 6 * DEG                       # 3 s of a 5 s filter


def test_determinism_and_reset():
    def run(g):
        g.set_path([(0.0, 0.0), (600.0, 0.0), (600.0, 600.0)])
        return sail_kinematic(g, (0.0, 15.0), 0.0, 10 * DEG, max_time=600.0)
    a, b = run(CompositeILOS(GuidanceParams())), run(CompositeILOS(GuidanceParams()))
    assert [x[3] for x in a] == [x[3] for x in b]
    g = CompositeILOS(GuidanceParams())
    run(g)
    g.reset()
    fresh = CompositeILOS(GuidanceParams())
    fresh.set_path([(0.0, 0.0), (600.0, 0.0), (600.0, 600.0)])
    state = nav(0.0, 15.0, 0.0, wind_from=10 * DEG)
    assert g.update(state, 0.1) == fresh.update(state, 0.1)


# ---------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------
def test_params_defaults_are_the_papers():
    p = GuidanceParams()
    assert (p.lookahead_distance, p.integral_gain) == (15.0, 0.02)
    # k_x deliberately tuned (0.1, not 0.5; reason in its doc text and docs/guidance.md)
    assert p.along_track_gain == 0.1
    assert p.no_go_angle == math.pi / 4 and p.dead_run_angle == math.pi / 6
    assert (p.tack_distance, p.gybe_distance) == (40.0, 25.0)
    declared = tunables(GuidanceParams)
    assert {meta.name for meta in declared.values()} == set(PARAMETER_NAMES)
    assert all(len(name) <= 16 for name in PARAMETER_NAMES)
    for meta in declared.values():
        if meta.paper is not None and meta.name != "ILOS_KX":
            assert meta.default == pytest.approx(meta.paper)


def test_params_from_dict():
    p = GuidanceParams.from_dict({"ILOS_DELTA": 20, "SAIL_NOGO_DEG": 40, "TACK_DIST": 30,
                                  "gybe_distance": 20.0, "dead_run_angle_deg": 25,
                                  "ILOS_NOGO_CLAMP": 0, "HDG_RATE_MAX": 5})
    assert p.lookahead_distance == 20.0 and p.tack_distance == 30.0 and p.gybe_distance == 20.0
    assert p.no_go_angle == pytest.approx(40 * DEG) and p.dead_run_angle == pytest.approx(25 * DEG)
    assert p.ilos_no_go_clamp is False and p.heading_rate_max == pytest.approx(5 * DEG)
    assert GuidanceParams.from_dict(None) == GuidanceParams()
    assert GuidanceParams.from_dict({"SAIL_NOGO_DEG": 85}).no_go_angle == pytest.approx(85 * DEG)
    back = GuidanceParams.from_dict(p.to_parameters())
    assert back.to_parameters() == pytest.approx(p.to_parameters())
    with pytest.raises(ValueError, match="unknown"):
        GuidanceParams.from_dict({"ILOS_DELTAA": 1})
    with pytest.raises(ValueError, match="twice"):
        GuidanceParams.from_dict({"ILOS_DELTA": 1, "lookahead_distance": 2})
    with pytest.raises(ValueError, match="outside"):
        GuidanceParams.from_dict({"TACK_DIST": -1})
    with pytest.raises(ValueError, match="overlap"):
        GuidanceParams.from_dict({"SAIL_NOGO_DEG": 85, "SAIL_DEADRUN_DEG": 85})
    with pytest.raises(ValueError):
        GuidanceParams.from_dict({"ILOS_NOGO_CLAMP": 0.5})


# ---------------------------------------------------------------------------------------------
# Baseline (ArduPilot Rover style)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("skew_deg", [0.0, 15.0, -15.0])
def test_baseline_tacks_within_xtrack_corridor(skew_deg):
    p = GuidanceParams()
    g = BaselineGuidance(p)
    length = 600.0
    g.set_path([(0.0, 0.0), (length, 0.0)])
    wind_from = skew_deg * DEG
    log = sail_kinematic(g, (0.0, 0.0), 0.0, wind_from, heading_tau=1.0, turn_rate_max=0.5)
    assert log[-1][3].mission_complete
    tacks = event_times(log, "tack")
    expected = _expected_maneuvers(length, p.baseline_xtrack_max, p.no_go_angle, skew_deg * DEG)
    assert 0.5 * expected <= len(tacks) <= 1.5 * expected, (len(tacks), expected)
    ye = [cross_track(n, e, (0.0, 0.0), (length, 0.0)) for (_, n, e, _) in log]
    assert max(abs(y) for y in ye) <= p.baseline_xtrack_max + 10.0
    # Tacking mode: close-hauled at the no-go angle, or the desired course when it lies in the pad
    # beyond it. Direct ("crosswind") only when the desired course is beyond no-go + pad (briefly,
    # on a skewed leg when the boat has overshot the corridor).
    close_hauled = direct = 0
    for (_, _, _, out) in log[20:]:
        off = abs(wrap_angle(out.heading_ref - wind_from))
        if out.zone == "upwind":
            assert out.tack_side in (1, -1)
            assert p.no_go_angle - 1e-9 <= off <= p.no_go_angle + p.baseline_no_go_pad + 1e-9
            close_hauled += abs(off - p.no_go_angle) < 1e-9
        else:
            assert out.zone == "crosswind" and out.tack_side == 0
            assert off > p.no_go_angle + p.baseline_no_go_pad
            direct += 1
    assert close_hauled > 0.5 * (len(log) - 20)
    assert direct < 0.05 * (len(log) - 20)
    assert all(out.speed_ref <= out.set_speed for (_, _, _, out) in log)


def test_baseline_runs_dead_downwind_and_steers_crosswind_directly():
    p = GuidanceParams()
    g = BaselineGuidance(p)
    g.set_path([(0.0, 0.0), (800.0, 0.0)])
    log = sail_kinematic(g, (0.0, 10.0), 0.0, math.pi)          # wind from astern
    assert log[-1][3].mission_complete
    assert {out.zone for (_, _, _, out) in log} == {"crosswind"}
    assert not any(event_names(out.events) for (_, _, _, out) in log[:-1])
    assert all(out.tack_side == 0 for (_, _, _, out) in log)
    assert abs(log[-1][3].heading_ref) < 2 * DEG                # dead downwind
    # crosswind: pure pursuit of a point 20 m ahead on the track
    g.set_path([(0.0, 0.0), (800.0, 0.0)])
    out = g.update(nav(100.0, 20.0, 0.0, wind_from=90 * DEG), 0.1)
    assert out.heading_ref == pytest.approx(math.atan2(-20.0, p.baseline_lookahead))
    assert out.zone == "crosswind" and out.tack_side == 0


def test_baseline_tacks_when_target_is_on_the_other_tack():
    # Close-hauled on starboard tack (wind over the starboard bow) toward a target that lies
    # 50 deg off the wind on the other side, inside the 10 deg pad: it tacks onto port.
    p = GuidanceParams(baseline_lookahead=1000.0)
    g = BaselineGuidance(p)
    target = (1000.0 * math.cos(50 * DEG), 1000.0 * math.sin(50 * DEG))
    g.set_path([(0.0, 0.0), target])
    out = g.update(nav(0.0, 0.0, -45 * DEG, wind_from=0.0), 0.1)
    assert event_names(out.events) == ("tack",)
    assert out.heading_ref == pytest.approx(45 * DEG) and out.tack_side == -1
    assert g.tacking
    # the tack completes within 10 deg of its target; then the desired heading (pad) is steered
    out = g.update(nav(0.0, 0.0, 40 * DEG, wind_from=0.0), 0.1)
    assert not g.tacking
    out = g.update(nav(0.0, 0.0, 45 * DEG, wind_from=0.0), 0.1)
    assert out.heading_ref == pytest.approx(50 * DEG, abs=0.2 * DEG)
    assert out.zone == "upwind" and event_names(out.events) == ()


def test_baseline_never_tacks_from_a_board_that_closes_the_cross_track_error():
    # The comparative-crosswind start: 89 m to leeward of a beam-reach leg, the desired course in
    # the no-go zone, close-hauled on port tack (heading wind + 45 deg = -18.4 deg), which brings
    # the boat back. ArduPilot's sign test (port tack and y_e > 0: tack) assumes a track into the
    # wind; here the board closes |y_e|, so no tack, and the boat joins the line.
    leg = math.atan2(900.0, 1800.0)
    wind_from = leg - math.pi / 2
    g = BaselineGuidance(GuidanceParams())
    g.set_path([(0.0, 0.0), (1800.0, 900.0)])
    log = sail_kinematic(g, (-100.0, 50.0), 0.0, wind_from, max_time=200.0)
    assert event_times(log, "tack") == []
    first = log[1][3]
    assert first.zone == "upwind" and first.heading_ref == pytest.approx(wind_from + 45 * DEG)
    ye = [cross_track(n, e, (0.0, 0.0), (1800.0, 900.0)) for (_, n, e, _) in log]
    assert abs(ye[-1]) < 2.0 and min(ye) > -10.0
    # On a track into the wind the same board opens |y_e| beyond SAIL_XTRACK_MAX: it tacks.
    g = BaselineGuidance(GuidanceParams())
    g.set_path([(0.0, 0.0), (1000.0, 0.0)])                     # north, wind from the north
    out = g.update(nav(100.0, 12.0, 45 * DEG, wind_from=0.0), 0.1)   # port tack, y_e = +12
    assert event_names(out.events) == ("tack",) and out.tack_side == +1
    assert out.heading_ref == pytest.approx(-45 * DEG)


def test_baseline_no_tack_below_the_minimum_speed_and_tack_timeout():
    p = GuidanceParams()
    g = BaselineGuidance(p)
    g.set_path([(0.0, 0.0), (1000.0, 0.0)])
    slow = nav(100.0, 12.0, 45 * DEG, speed=0.8, wind_from=0.0)       # below TACK_MIN_SPD
    out = g.update(slow, 0.1)
    assert event_names(out.events) == () and out.heading_ref == pytest.approx(45 * DEG)   # stays on port
    out = g.update(nav(100.0, 12.0, 45 * DEG, speed=3.0, wind_from=0.0), 0.1)
    assert event_names(out.events) == ("tack",) and g.tacking
    # The bow never gets through the wind: after BASE_TACK_TOUT the tack is given up and the
    # boat sails close-hauled on the tack the apparent wind says it is on (still port).
    t = 0.0
    while g.tacking:
        out = g.update(nav(100.0, 12.0, 20 * DEG, speed=3.0, wind_from=0.0), 0.5)
        t += 0.5
        assert t <= p.baseline_tack_timeout + 0.5
    assert t > p.baseline_tack_timeout - 0.5
    assert out.heading_ref == pytest.approx(45 * DEG) and out.tack_side == -1
    # and retries only after BASE_TACK_RETRY
    out = g.update(nav(100.0, 12.0, 45 * DEG, speed=3.0, wind_from=0.0), 0.5)
    assert event_names(out.events) == ()
    out = g.update(nav(100.0, 12.0, 45 * DEG, speed=3.0, wind_from=0.0), p.baseline_tack_retry)
    assert event_names(out.events) == ("tack",)
