"""Tests of navlib.geodesy and autopilot.navigation (issue 3, "Navigation state").

The synthetic boat builds every measurement analytically from a known true state with the model's
own forward equations (Xiao & Jouffroy eqs. 7-8 for the GPS velocity, eqs. 17-20 for the apparent
wind), independently of the estimator's inverse code, and checks that the estimator recovers the
state.
"""
from __future__ import annotations

import math

import pytest

from navlib.geodesy import (
    WGS84_ECCENTRICITY_SQ,
    WGS84_SEMI_MAJOR_AXIS_M,
    geodetic_to_ned,
    ned_to_geodetic,
    principal_radii,
)
from autopilot.navigation import NavigationConfig, NavigationEstimator
from navlib.angles import wrap_pi as wrap_angle
from autopilot.types import NavState

HOME_LAT = 47.3769
HOME_LON = 8.5417
SAIL_Z = -11.58          # m, z_s of X&J Table II (the default anemometer position)
DEG = math.pi / 180.0


def angle_difference(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


# ----------------------------------------------------------------------------- synthetic boat

def model_apparent_wind(u, v, heel, heading, roll_rate, yaw_rate, wind_speed, wind_from,
                        sensor=(0.0, 0.0, SAIL_Z)):
    """Forward model: anemometer (speed, FROM angle bow-relative, + starboard), X&J eqs. 17-20."""
    x_s, y_s, z_s = sensor
    alpha_tw = wind_from + math.pi                     # toward angle of the model
    v_awu = wind_speed * math.cos(alpha_tw - heading) - u + yaw_rate * y_s
    v_awv = (wind_speed * math.sin(alpha_tw - heading) * math.cos(heel) - v
             - yaw_rate * x_s + roll_rate * z_s)
    alpha_aw = math.atan2(v_awv, -v_awu)               # > 0 when the wind comes from port
    return math.hypot(v_awu, v_awv), -alpha_aw


def model_gps_velocity(u, v, heel, heading):
    """Forward kinematics (X&J eqs. 7-8), no current: (sog, cog)."""
    north_rate = u * math.cos(heading) - v * math.sin(heading) * math.cos(heel)
    east_rate = u * math.sin(heading) + v * math.cos(heading) * math.cos(heel)
    return math.hypot(north_rate, east_rate), math.atan2(east_rate, north_rate)


def feed_boat(nav, time_s, u, v, heel, heading, roll_rate, yaw_rate, wind_speed, wind_from,
              lat=HOME_LAT, lon=HOME_LON):
    sog, cog = model_gps_velocity(u, v, heel, heading)
    apparent_speed, apparent_angle = model_apparent_wind(u, v, heel, heading, roll_rate, yaw_rate,
                                                         wind_speed, wind_from)
    nav.on_ahrs(time_s, heel, heading, roll_rate, yaw_rate)
    nav.on_gps(time_s, lat, lon, sog, cog)
    nav.on_wind(time_s, apparent_speed, apparent_angle)
    return apparent_speed, apparent_angle


# Cases on both tacks, several headings, heel to leeward, non-zero roll and yaw rates:
# (u, v, heel, heading, p, r, wind speed, wind from), angles in deg, rates in rad/s.
BOAT_CASES = [
    (4.9, -0.20, 16.9, 90.0, 0.00, 0.00, 10.0, 0.0),      # X&J regression case: beam reach, port tack
    (4.5, 0.25, -15.0, -90.0, 0.03, -0.02, 10.0, 0.0),    # beam reach, starboard tack
    (3.8, -0.30, 22.0, 50.0, -0.08, 0.05, 8.5, 0.0),      # close hauled, port tack
    (3.8, 0.30, -22.0, -50.0, 0.08, -0.05, 8.5, 0.0),     # close hauled, starboard tack
    (5.2, 0.05, -4.0, 170.0, 0.10, 0.01, 12.0, -20.0),    # broad reach across the +-pi wrap
    (2.0, -0.10, 8.0, -179.0, -0.12, 0.08, 6.0, 135.0),
    (4.0, 0.00, 0.0, 0.0, 0.00, 0.00, 7.0, 180.0),        # dead run, wind from astern
]


@pytest.mark.parametrize("u, v, heel_deg, heading_deg, p, r, wind_speed, wind_from_deg", BOAT_CASES)
def test_synthetic_boat_recovers_velocity_sideslip_and_true_wind(u, v, heel_deg, heading_deg, p, r,
                                                                 wind_speed, wind_from_deg):
    heel, heading, wind_from = heel_deg * DEG, heading_deg * DEG, wind_from_deg * DEG
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    feed_boat(nav, 12.0, u, v, heel, heading, p, r, wind_speed, wind_from)
    state = nav.state(12.0)
    assert isinstance(state, NavState)
    assert state.valid
    assert state.surge == pytest.approx(u, abs=1e-9)
    assert state.sway == pytest.approx(v, abs=1e-9)
    assert state.sideslip == pytest.approx(math.atan2(v * math.cos(heel), u), abs=1e-9)
    assert state.heel == pytest.approx(heel, abs=1e-12)
    assert angle_difference(state.heading, heading) < 1e-12
    assert state.roll_rate == p and state.yaw_rate == r
    assert state.true_wind_speed == pytest.approx(wind_speed, abs=1e-9)
    assert angle_difference(state.true_wind_from, wind_from) < 1e-9
    assert nav.instant_true_wind_speed == pytest.approx(wind_speed, abs=1e-9)
    assert angle_difference(nav.instant_true_wind_from, wind_from) < 1e-9
    assert -math.pi < state.true_wind_from <= math.pi
    assert -math.pi < state.heading <= math.pi


def test_wind_from_north_on_east_heading_reports_from_zero():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    apparent_speed, apparent_angle = feed_boat(nav, 3.0, 4.9, -0.2, 16.9 * DEG, 90.0 * DEG,
                                               0.0, 0.0, 10.0, 0.0)
    # The wind from the north reaches a boat heading east over its port side (FROM angle < 0) and
    # from forward of the beam (|angle| < 90 deg) because of the boat's own speed.
    assert -90.0 * DEG < apparent_angle < 0.0
    assert apparent_speed > 10.0
    state = nav.state(3.0)
    assert state.true_wind_from == pytest.approx(0.0, abs=1e-9)
    assert state.true_wind_speed == pytest.approx(10.0, abs=1e-9)
    assert state.apparent_wind_angle == pytest.approx(apparent_angle)
    assert state.apparent_wind_speed == pytest.approx(apparent_speed)


def test_hand_computed_true_wind_cases():
    # Boat at rest heading east, wind from the port beam at 8 m/s: true wind 8 m/s from north.
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    nav.on_ahrs(0.0, 0.0, math.pi / 2, 0.0, 0.0)
    nav.on_gps(0.0, HOME_LAT, HOME_LON, 0.0, 0.0)
    nav.on_wind(0.0, 8.0, -math.pi / 2)
    state = nav.state(0.0)
    assert state.true_wind_speed == pytest.approx(8.0, abs=1e-12)
    assert state.true_wind_from == pytest.approx(0.0, abs=1e-12)
    # Motoring north at 5 m/s in calm air: 5 m/s apparent from dead ahead is no true wind at all.
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    nav.on_ahrs(0.0, 0.0, 0.0, 0.0, 0.0)
    nav.on_gps(0.0, HOME_LAT, HOME_LON, 5.0, 0.0)
    nav.on_wind(0.0, 5.0, 0.0)
    assert nav.state(0.0).true_wind_speed == pytest.approx(0.0, abs=1e-12)
    # Rolling to port at p = -0.1 rad/s, masthead 11.58 m above the CG, upright, at rest, calm air:
    # the masthead moves to port at 1.158 m/s, so the anemometer sees 1.158 m/s from port; the
    # estimator must attribute all of it to the motion (omega x r term of X&J eq. 18).
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    nav.on_ahrs(0.0, 0.0, 0.0, -0.1, 0.0)
    nav.on_gps(0.0, HOME_LAT, HOME_LON, 0.0, 0.0)
    nav.on_wind(0.0, 1.158, -math.pi / 2)
    assert nav.state(0.0).true_wind_speed == pytest.approx(0.0, abs=1e-12)


def test_staggered_time_stamps_in_a_steady_turn():
    """AHRS, GPS and anemometer sampled at different instants of a constant-rate turn."""
    u, v, heel, yaw_rate = 4.2, -0.15, 12.0 * DEG, 0.06
    wind_speed, wind_from = 9.0, 30.0 * DEG
    heading0 = 40.0 * DEG
    config = {"velocity_time_constant_s": 0.0, "true_wind_time_constant_s": 0.0}
    nav = NavigationEstimator(HOME_LAT, HOME_LON, config)

    def heading_at(t):
        return heading0 + yaw_rate * math.cos(heel) * t      # psi_dot = r cos(phi), X&J eq. 10

    for k in range(20):
        t_ahrs, t_gps, t_wind = 0.1 * k, 0.1 * k + 0.03, 0.1 * k + 0.07
        nav.on_ahrs(t_ahrs, heel, heading_at(t_ahrs), 0.0, yaw_rate)
        sog, cog = model_gps_velocity(u, v, heel, heading_at(t_gps))
        nav.on_gps(t_gps, HOME_LAT, HOME_LON, sog, cog)
        speed, angle = model_apparent_wind(u, v, heel, heading_at(t_wind), 0.0, yaw_rate,
                                           wind_speed, wind_from)
        nav.on_wind(t_wind, speed, angle)
        state = nav.state(0.1 * k + 0.1)
        assert angle_difference(state.heading, heading_at(0.1 * k + 0.1)) < 1e-12
        assert state.surge == pytest.approx(u, abs=1e-9)
        assert state.sway == pytest.approx(v, abs=1e-9)
        assert state.true_wind_speed == pytest.approx(wind_speed, abs=1e-9)
        assert angle_difference(state.true_wind_from, wind_from) < 1e-9


# ----------------------------------------------------------------------------- filters

def test_true_wind_filter_time_constant_exact_on_irregular_stamps():
    tau = 6.0
    nav = NavigationEstimator(HOME_LAT, HOME_LON, {"true_wind_time_constant_s": tau})
    heading = 0.0
    nav.on_ahrs(0.0, 0.0, heading, 0.0, 0.0)
    nav.on_gps(0.0, HOME_LAT, HOME_LON, 0.0, 0.0)
    nav.on_wind(0.0, 10.0, 0.0)                    # at rest: true wind 10 m/s from north
    # Step: 10 m/s from the east (toward west), sampled at irregular intervals.
    stamps = [0.0]
    t = 0.0
    for k in range(40):
        t += 0.05 + 0.3 * ((k * 7) % 5) / 4.0       # 0.05 .. 0.35 s, deterministic
        stamps.append(t)
        nav.on_ahrs(t, 0.0, heading, 0.0, 0.0)
        nav.on_gps(t, HOME_LAT, HOME_LON, 0.0, 0.0)
        nav.on_wind(t, 10.0, math.pi / 2)
    elapsed = stamps[-1]
    decay = math.exp(-elapsed / tau)
    # Toward vector: before (-10, 0) (blowing south), after (0, -10) (blowing west).
    expected_north = -10.0 * decay
    expected_east = -10.0 * (1.0 - decay)
    state = nav.state(t)
    assert state.true_wind_speed == pytest.approx(math.hypot(expected_north, expected_east), abs=1e-9)
    assert angle_difference(state.true_wind_from,
                            math.atan2(expected_east, expected_north) + math.pi) < 1e-9
    # The instantaneous estimate already shows the new wind; the filtered one lags.
    assert nav.instant_true_wind_from == pytest.approx(math.pi / 2, abs=1e-12)
    assert state.true_wind_speed < 10.0 - 1.0           # vector averaging shrinks the magnitude


def test_velocity_filter_time_constant():
    tau = 0.5
    nav = NavigationEstimator(HOME_LAT, HOME_LON, {"velocity_time_constant_s": tau})
    nav.on_ahrs(0.0, 0.0, 0.0, 0.0, 0.0)
    nav.on_gps(0.0, HOME_LAT, HOME_LON, 2.0, 0.0)
    assert nav.state(0.0).surge == pytest.approx(2.0)
    for k in range(1, 6):                           # 5 Hz fixes after a step to 4 m/s
        nav.on_ahrs(0.2 * k, 0.0, 0.0, 0.0, 0.0)
        nav.on_gps(0.2 * k, HOME_LAT, HOME_LON, 4.0, 0.0)
    expected = 4.0 - 2.0 * math.exp(-1.0 / tau)
    assert nav.state(1.0).surge == pytest.approx(expected, abs=1e-12)
    # Zero time constant: no filtering.
    raw = NavigationEstimator(HOME_LAT, HOME_LON, {"velocity_time_constant_s": 0.0})
    raw.on_ahrs(0.0, 0.0, 0.0, 0.0, 0.0)
    raw.on_gps(0.0, HOME_LAT, HOME_LON, 2.0, 0.0)
    raw.on_gps(0.2, HOME_LAT, HOME_LON, 4.0, 0.0)
    assert raw.state(0.2).surge == 4.0


def test_low_speed_fallback_fades_to_sog_without_sway():
    def surge_sway(sog):
        nav = NavigationEstimator(HOME_LAT, HOME_LON)
        nav.on_ahrs(0.0, 0.0, 0.0, 0.0, 0.0)
        nav.on_gps(0.0, HOME_LAT, HOME_LON, sog, math.pi / 2)   # course 90 deg off the heading
        state = nav.state(0.0)
        return state.surge, state.sway, state.sideslip
    surge, sway, sideslip = surge_sway(0.1)                 # below cog_min_speed (0.3 m/s)
    assert (surge, sway, sideslip) == (pytest.approx(0.1), 0.0, 0.0)
    surge, sway, _ = surge_sway(0.55)                        # half-way through the fade (0.3 .. 0.8)
    assert surge == pytest.approx(0.5 * 0.55, abs=1e-12)
    assert sway == pytest.approx(0.5 * 0.55, abs=1e-12)
    surge, sway, sideslip = surge_sway(2.0)                  # above: the COG is used fully
    assert surge == pytest.approx(0.0, abs=1e-12)
    assert sway == pytest.approx(2.0, abs=1e-12)
    assert sideslip == pytest.approx(math.pi / 2, abs=1e-12)


# ----------------------------------------------------------------------------- position

def test_dead_reckoning_between_fixes_and_bounded_horizon():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    cog = 30.0 * DEG
    lat, lon = ned_to_geodetic(100.0, -50.0, HOME_LAT, HOME_LON)
    nav.on_ahrs(10.0, 0.0, cog, 0.0, 0.0)
    nav.on_gps(10.0, lat, lon, 5.0, cog)
    at_fix = nav.state(10.0)
    assert at_fix.north == pytest.approx(100.0, abs=1e-6)
    assert at_fix.east == pytest.approx(-50.0, abs=1e-6)
    for step in (0.1, 0.5, 1.0, 2.0):
        state = nav.state(10.0 + step)
        assert state.north == pytest.approx(100.0 + 5.0 * math.cos(cog) * step, abs=1e-6)
        assert state.east == pytest.approx(-50.0 + 5.0 * math.sin(cog) * step, abs=1e-6)
    held = nav.state(30.0)                                 # horizon 2 s: no further extrapolation
    assert held.north == pytest.approx(100.0 + 5.0 * math.cos(cog) * 2.0, abs=1e-6)
    assert not held.valid                                  # and the fix is stale by then
    # A requested time before the fix does not extrapolate backwards.
    assert nav.state(9.5).north == pytest.approx(100.0, abs=1e-6)


def test_gps_latency_compensation_when_configured():
    nav = NavigationEstimator(HOME_LAT, HOME_LON, {"gps_latency_s": 0.2})
    nav.on_gps(1.0, HOME_LAT, HOME_LON, 5.0, 0.0)
    state = nav.state(1.0)
    assert state.north == pytest.approx(5.0 * 0.2, abs=1e-9)   # the fix described t = 0.8 s
    assert state.gps_age_s == pytest.approx(0.2)
    plain = NavigationEstimator(HOME_LAT, HOME_LON)
    plain.on_gps(1.0, HOME_LAT, HOME_LON, 5.0, 0.0)
    assert plain.state(1.0).north == pytest.approx(0.0, abs=1e-9)


def test_set_home_re_expresses_last_fix():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    lat, lon = ned_to_geodetic(300.0, 400.0, HOME_LAT, HOME_LON)
    nav.on_gps(0.0, lat, lon, 0.0, 0.0)
    new_home = ned_to_geodetic(100.0, 100.0, HOME_LAT, HOME_LON)
    nav.set_home(*new_home)
    assert nav.home == new_home
    state = nav.state(0.0)
    assert state.north == pytest.approx(200.0, abs=0.01)
    assert state.east == pytest.approx(300.0, abs=0.01)


# ----------------------------------------------------------------------------- staleness

def test_ages_and_valid_flag():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    never = nav.state(0.0)
    assert not never.valid
    assert never.gps_age_s == never.ahrs_age_s == never.wind_age_s == math.inf
    assert (never.north, never.east, never.true_wind_speed) == (0.0, 0.0, 0.0)
    assert nav.wind_estimate_age_s == math.inf
    nav.on_gps(1.0, HOME_LAT, HOME_LON, 3.0, 0.0)
    nav.on_ahrs(1.0, 0.1, 0.0, 0.0, 0.0)
    assert not nav.state(1.0).valid                        # anemometer never seen
    nav.on_wind(1.0, 5.0, 0.3)
    fresh = nav.state(1.4)
    assert fresh.valid
    assert fresh.gps_age_s == pytest.approx(0.4)
    assert fresh.ahrs_age_s == pytest.approx(0.4)
    assert fresh.wind_age_s == pytest.approx(0.4)
    assert not nav.state(1.51).valid                       # AHRS older than 0.5 s
    nav.on_ahrs(1.5, 0.1, 0.0, 0.0, 0.0)
    assert nav.state(1.99).valid
    assert not nav.state(2.01).valid                       # GPS older than 1.0 s
    nav.on_gps(2.0, HOME_LAT, HOME_LON, 3.0, 0.0)
    nav.on_ahrs(2.0, 0.1, 0.0, 0.0, 0.0)
    assert nav.state(2.0).valid
    nav.on_gps(2.9, HOME_LAT, HOME_LON, 3.0, 0.0)
    nav.on_ahrs(2.9, 0.1, 0.0, 0.0, 0.0)
    stale_wind = nav.state(3.1)                            # anemometer older than 2.0 s
    assert not stale_wind.valid
    assert stale_wind.wind_age_s == pytest.approx(2.1)


def test_stale_anemometer_keeps_last_true_wind():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    feed_boat(nav, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 9.0, 45.0 * DEG)
    for k in range(1, 40):                                 # 4 s more of GPS and AHRS, no wind
        nav.on_ahrs(0.1 * k, 0.0, 0.0, 0.0, 0.0)
        nav.on_gps(0.1 * k, HOME_LAT, HOME_LON, 4.0, 0.0)
    state = nav.state(3.9)
    assert not state.valid
    assert state.true_wind_speed == pytest.approx(9.0, abs=1e-9)
    assert angle_difference(state.true_wind_from, 45.0 * DEG) < 1e-9
    assert nav.wind_estimate_age_s == pytest.approx(3.9)


def test_true_wind_not_updated_with_stale_attitude():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    feed_boat(nav, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 9.0, 45.0 * DEG)
    nav.on_gps(1.0, HOME_LAT, HOME_LON, 4.0, 0.0)
    nav.on_wind(1.0, 30.0, 1.0)                            # AHRS is 1.0 s old: > 0.5 s timeout
    assert nav.true_wind_skipped == 1
    assert nav.state(1.0).apparent_wind_speed == 30.0      # apparent wind is still reported
    assert nav.state(1.0).true_wind_speed == pytest.approx(9.0, abs=1e-9)
    before_gps = NavigationEstimator(HOME_LAT, HOME_LON)
    before_gps.on_ahrs(0.0, 0.0, 0.0, 0.0, 0.0)
    before_gps.on_wind(0.0, 5.0, 0.0)
    assert before_gps.true_wind_skipped == 1
    assert math.isnan(before_gps.instant_true_wind_speed)


# ----------------------------------------------------------------------------- input hygiene

BAD = (math.nan, math.inf, -math.inf)


@pytest.mark.parametrize("bad", BAD)
def test_non_finite_inputs_rejected_counted_and_not_stored(bad):
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    feed_boat(nav, 0.0, 4.0, -0.1, 10.0 * DEG, 30.0 * DEG, 0.01, 0.02, 9.0, 0.0)
    reference = nav.state(0.1)
    for index in range(5):
        args = [0.05, HOME_LAT + 0.001, HOME_LON, 4.5, 0.5]
        args[index] = bad
        nav.on_gps(*args)
        args = [0.05, 0.3, 1.0, 0.1, 0.1]
        args[index] = bad
        nav.on_ahrs(*args)
    for index in range(3):
        args = [0.05, 12.0, 0.2]
        args[index] = bad
        nav.on_wind(*args)
    assert nav.rejected == {"gps": 5, "ahrs": 5, "wind": 3}
    after = nav.state(0.1)
    assert after == reference
    assert all(math.isfinite(value) for value in (after.north, after.surge, after.sway,
                                                  after.heading, after.true_wind_from))


def test_finite_inputs_whose_sum_overflows_are_accepted():
    """The finiteness test on a sample's sum falls back to each value when the sum overflows."""
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    nav.on_ahrs(0.0, 1e308, 1e308, 1e308, 1e308)
    nav.on_wind(0.0, 1e308, 1e308)
    nav.on_gps(0.0, HOME_LAT, 1e308, 1e308, 1e308)
    assert nav.rejected == {"gps": 0, "ahrs": 0, "wind": 0}
    assert nav.out_of_order == {"gps": 0, "ahrs": 0, "wind": 0}


def test_impossible_and_out_of_order_inputs():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    nav.on_gps(1.0, HOME_LAT, HOME_LON, -1.0, 0.0)        # negative speed
    nav.on_gps(1.0, 91.0, HOME_LON, 1.0, 0.0)             # latitude beyond the pole
    nav.on_wind(1.0, -3.0, 0.0)
    assert nav.rejected == {"gps": 2, "ahrs": 0, "wind": 1}
    nav.on_gps(1.0, HOME_LAT, HOME_LON, 1.0, 0.0)
    nav.on_gps(0.5, HOME_LAT + 0.01, HOME_LON, 1.0, 0.0)  # older than the last accepted fix
    nav.on_ahrs(1.0, 0.0, 0.0, 0.0, 0.0)
    nav.on_ahrs(0.9, 0.5, 0.5, 0.0, 0.0)
    assert nav.out_of_order == {"gps": 1, "ahrs": 1, "wind": 0}
    state = nav.state(1.0)
    assert state.north == pytest.approx(0.0, abs=1e-9) and state.heel == 0.0
    nav.on_gps(1.2, HOME_LAT + 0.01, HOME_LON, 1.0, 0.0, fix_ok=False)
    assert nav.gps_no_fix_count == 1
    assert nav.state(1.2).north == pytest.approx(1.0 * 0.2, abs=1e-9)   # dead reckoned, not 1.1 km


def test_attitude_propagation_bounded():
    nav = NavigationEstimator(HOME_LAT, HOME_LON)
    nav.on_ahrs(0.0, 0.1, 3.13, 0.05, 0.2)
    state = nav.state(0.1)
    assert state.heel == pytest.approx(0.1 + 0.05 * 0.1, abs=1e-12)
    assert state.heading == pytest.approx(3.13 + 0.2 * math.cos(0.1) * 0.1 - 2.0 * math.pi, abs=1e-12)
    assert state.heading < 0.0                             # wrapped past +pi
    far = nav.state(5.0)                                   # held after the 0.2 s horizon
    assert far.heel == pytest.approx(0.1 + 0.05 * 0.2, abs=1e-12)
    held = NavigationEstimator(HOME_LAT, HOME_LON, {"attitude_prediction_horizon_s": 0.0})
    held.on_ahrs(0.0, 0.1, 1.0, 0.05, 0.2)
    assert held.state(0.1).heading == 1.0


def test_config_validation():
    assert NavigationConfig().wind_sensor_z_m == SAIL_Z
    with pytest.raises(ValueError):
        NavigationEstimator(HOME_LAT, HOME_LON, {"gps_timeout_s": 0.0})
    with pytest.raises(ValueError):
        NavigationEstimator(HOME_LAT, HOME_LON, {"cog_min_speed_mps": 1.0, "cog_full_speed_mps": 0.5})
    with pytest.raises(ValueError):
        NavigationEstimator(HOME_LAT, HOME_LON, {"no_such_key": 1.0})
    with pytest.raises(ValueError):
        NavigationEstimator(HOME_LAT, HOME_LON, {"true_wind_time_constant_s": math.nan})
    with pytest.raises(ValueError):
        NavigationEstimator(HOME_LAT, HOME_LON).state(math.nan)


def test_deterministic():
    def run():
        nav = NavigationEstimator(HOME_LAT, HOME_LON)
        out = []
        for k in range(50):
            t = 0.1 * k
            feed_boat(nav, t, 4.0 + 0.01 * k, -0.1, 0.2, 0.01 * k, 0.01, 0.02, 9.0, 0.1 * k)
            out.append(nav.state(t + 0.05))
        return out
    assert run() == run()


# ----------------------------------------------------------------------------- geodesy

def test_radii_known_values():
    meridian, prime_vertical = principal_radii(0.0)
    assert prime_vertical == pytest.approx(WGS84_SEMI_MAJOR_AXIS_M, abs=1e-6)
    assert meridian == pytest.approx(6335439.327, abs=1e-3)     # a (1 - e^2), WGS-84
    meridian45, _ = principal_radii(45.0)
    assert meridian45 == pytest.approx(6367381.8, abs=0.1)      # M at 45 deg, WGS-84


@pytest.mark.parametrize("home_lat, home_lon", [(47.3769, 8.5417), (-33.86, 151.21), (0.0, 0.0),
                                                (64.1, -21.9), (10.0, 179.999)])
def test_geodesy_round_trip(home_lat, home_lon):
    for north in (-5000.0, -12.5, 0.0, 0.3, 2500.0):
        for east in (-3000.0, 0.0, 7.7, 4000.0):
            lat, lon = ned_to_geodetic(north, east, home_lat, home_lon)
            back_north, back_east = geodetic_to_ned(lat, lon, home_lat, home_lon)
            assert back_north == pytest.approx(north, abs=1e-6)
            assert back_east == pytest.approx(east, abs=1e-6)
            assert -180.0 <= lon < 180.0


def test_one_kilometre_north_within_one_centimetre():
    """Against the meridian arc length of the ellipsoid (Simpson's rule over M(lat))."""
    home_lat = HOME_LAT
    a, e_sq = WGS84_SEMI_MAJOR_AXIS_M, WGS84_ECCENTRICITY_SQ

    def meridian_radius(lat_rad):
        return a * (1.0 - e_sq) / (1.0 - e_sq * math.sin(lat_rad) ** 2) ** 1.5

    def arc_length(lat0, lat1, intervals=200):
        h = (lat1 - lat0) / intervals
        total = meridian_radius(lat0) + meridian_radius(lat1)
        for i in range(1, intervals):
            total += (4 if i % 2 else 2) * meridian_radius(lat0 + i * h)
        return total * h / 3.0

    lat0 = math.radians(home_lat)
    lat1 = lat0 + 1000.0 / meridian_radius(lat0)
    for _ in range(6):                      # Newton on the true arc: the point exactly 1 km north
        lat1 -= (arc_length(lat0, lat1) - 1000.0) / meridian_radius(lat1)
    north, east = geodetic_to_ned(math.degrees(lat1), HOME_LON, home_lat, HOME_LON)
    assert abs(north - 1000.0) < 0.01
    assert east == 0.0
    # East along the parallel: the parallel's radius is N cos(lat), so 1 km east is exact.
    _, prime_vertical = principal_radii(home_lat)
    lon1 = HOME_LON + math.degrees(1000.0 / (prime_vertical * math.cos(lat0)))
    assert geodetic_to_ned(home_lat, lon1, home_lat, HOME_LON)[1] == pytest.approx(1000.0, abs=1e-6)


def test_geodesy_antimeridian_and_pole_guard():
    north, east = geodetic_to_ned(0.0, -179.99, 0.0, 179.99)
    assert east == pytest.approx(math.radians(0.02) * WGS84_SEMI_MAJOR_AXIS_M, rel=1e-12)
    with pytest.raises(ValueError):
        geodetic_to_ned(89.95, 0.0, 89.95, 0.0)


def test_wrap_angle_half_open_interval():
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(3.0 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-0.5) == -0.5
    assert wrap_angle(2.0 * math.pi + 0.25) == pytest.approx(0.25, abs=1e-12)
