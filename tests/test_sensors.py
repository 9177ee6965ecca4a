"""Tests of navlib.geodesy (NED <-> WGS-84) and sitl.sensors (GPS, AHRS, anemometer)."""
from __future__ import annotations

import math
import statistics
import time
from types import SimpleNamespace

import numpy as np
import pytest

from navlib.angles import wrap_pi as wrap_to_pi
from navlib.geodesy import (WGS84_ECCENTRICITY_SQ, WGS84_SEMI_MAJOR_AXIS_M, metres_per_degree,
                            ned_to_geodetic, principal_radii as wgs84_radii)
from sitl.sensors import AhrsMeasurement, AnemometerMeasurement, GpsMeasurement, SensorSuite
from sitl.types import EnvSample

DEG = math.pi / 180.0
HOME_LAT, HOME_LON = 43.5, 16.4  # an arbitrary home point (Adriatic)
CALM = EnvSample(0.0, 0.0)
QUIET = {  # every noise off, every latency 0: measurements equal the truth
    "gps": {"position_noise_m": 0.0, "position_drift_m": 0.0, "velocity_noise_mps": 0.0,
            "latency_s": 0.0},
    "ahrs": {"heading_noise_deg": 0.0, "roll_noise_deg": 0.0, "rate_noise_dps": 0.0,
             "latency_s": 0.0},
    "anemometer": {"speed_noise_mps": 0.0, "angle_noise_deg": 0.0, "latency_s": 0.0},
}


def wind(speed: float = 6.0, alpha_aw: float = 0.5) -> SimpleNamespace:
    """Stand-in for PlantOutputs: apparent wind speed (m/s) and alpha_aw (model convention)."""
    return SimpleNamespace(apparent_wind_speed=speed, apparent_wind_angle=alpha_aw)


def state(north=0.0, east=0.0, phi=0.0, psi=0.0, u=0.0, v=0.0, p=0.0, r=0.0) -> list[float]:
    return [north, east, phi, psi, u, v, p, r]


def merged(base: dict, **sensors: dict) -> dict:
    """``base`` with the per-sensor dicts in ``sensors`` overlaid."""
    result = {name: dict(keys) for name, keys in base.items()}
    for name, keys in sensors.items():
        result.setdefault(name, {}).update(keys)
    return result


def collect(suite, duration, dt, x=None, env=CALM, outputs=None, t_start=0.0):
    """Poll from t_start to t_start + duration; return [(poll_time, measurement)]."""
    x = state() if x is None else x
    outputs = wind() if outputs is None else outputs
    released = []
    for k in range(round(duration / dt) + 1):
        t = t_start + k * dt
        released.extend((t, m) for m in suite.poll(t, x, env, outputs))
    return released


def of_type(released, kind):
    return [m for _, m in released if isinstance(m, kind)]


# ------------------------------------------------------------------------------------------
# geo
# ------------------------------------------------------------------------------------------
def local_inverse(lat_deg, lon_deg, home_lat_deg, home_lon_deg):
    """geodetic -> NED with the meridian and prime-vertical radii at home (written out here)."""
    a, e2 = 6378137.0, (1 / 298.257223563) * (2 - 1 / 298.257223563)
    s = math.sin(math.radians(home_lat_deg))
    meridian = a * (1 - e2) / (1 - e2 * s * s) ** 1.5
    prime_vertical = a / math.sqrt(1 - e2 * s * s)
    dlon = (lon_deg - home_lon_deg + 180.0) % 360.0 - 180.0
    return (math.radians(lat_deg - home_lat_deg) * meridian,
            math.radians(dlon) * prime_vertical * math.cos(math.radians(home_lat_deg)))


def ecef(lat_deg, lon_deg):
    a, e2 = WGS84_SEMI_MAJOR_AXIS_M, WGS84_ECCENTRICITY_SQ
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    return (n * math.cos(lat) * math.cos(lon), n * math.cos(lat) * math.sin(lon),
            n * (1 - e2) * math.sin(lat))


def true_distance(home, point):
    """ECEF chord: shorter than the geodesic by d^3/(24 R^2), 0.13 mm at 5 km."""
    return math.dist(ecef(*home), ecef(*point))


@pytest.mark.parametrize("home", [(HOME_LAT, HOME_LON), (0.0, 0.0), (-33.9, 151.2),
                                  (60.2, 179.99), (-70.0, -179.995)])
def test_geo_round_trip_with_local_inverse(home):
    rng = np.random.default_rng(7)
    for north, east in rng.uniform(-5000.0, 5000.0, size=(200, 2)):
        lat, lon = ned_to_geodetic(north, east, *home)
        assert -180.0 <= lon < 180.0
        back_north, back_east = local_inverse(lat, lon, *home)
        assert back_north == pytest.approx(north, abs=1e-6)
        assert back_east == pytest.approx(east, abs=1e-6)


def test_geo_known_radii():
    a, e2 = WGS84_SEMI_MAJOR_AXIS_M, WGS84_ECCENTRICITY_SQ
    meridian, prime_vertical = wgs84_radii(0.0)
    assert meridian == pytest.approx(6335439.327, abs=1e-3)  # a (1 - e2)
    assert prime_vertical == a
    meridian, prime_vertical = wgs84_radii(90.0)
    assert meridian == pytest.approx(6399593.626, abs=1e-3)  # a / sqrt(1 - e2), polar radius
    assert prime_vertical == pytest.approx(a / math.sqrt(1 - e2))
    for lat in (0.0, 20.0, 45.0, 60.0, 80.0):
        # The textbook series for the length of one degree of latitude (truncated, +-5 cm).
        series = (111132.954 - 559.822 * math.cos(2 * math.radians(lat))
                  + 1.175 * math.cos(4 * math.radians(lat)))
        assert metres_per_degree(lat)[0] == pytest.approx(series, abs=0.05)


@pytest.mark.parametrize("home_lat", [0.0, HOME_LAT, 60.0, -45.0])
def test_geo_known_distances(home_lat):
    home = (home_lat, HOME_LON)
    for north, east, tolerance in [(1000, 0, 0.01), (-1000, 0, 0.01), (0, 1000, 0.01),
                                   (0, -1000, 0.01), (5000, 0, 0.025), (0, 5000, 0.01)]:
        point = ned_to_geodetic(north, east, *home)
        assert true_distance(home, point) == pytest.approx(math.hypot(north, east),
                                                           abs=tolerance)


def test_geo_diagonal_distortion_is_the_documented_one():
    # Off the axes the map is equirectangular: about -(e^2/d) tan(lat0) n / (2 R).
    north, east, home = 3000.0, 4000.0, (45.0, HOME_LON)
    d = math.hypot(north, east)
    error = true_distance(home, ned_to_geodetic(north, east, *home)) - d
    predicted = -(east ** 2 / d) * math.tan(math.radians(45.0)) * north / (2 * 6371000.0)
    assert error == pytest.approx(predicted, rel=0.05)


def test_geo_longitude_wraps_across_the_antimeridian():
    lat, lon = ned_to_geodetic(0.0, 2000.0, 10.0, 179.99)
    assert -180.0 < lon < -179.97
    with pytest.raises(ValueError):
        ned_to_geodetic(0.0, 0.0, 89.95, 0.0)


# ------------------------------------------------------------------------------------------
# sensors: timing
# ------------------------------------------------------------------------------------------
def test_default_rates_over_ten_seconds():
    suite = SensorSuite(None, HOME_LAT, HOME_LON, seed=1)
    released = collect(suite, duration=11.0, dt=0.01)
    for kind, rate in [(GpsMeasurement, 5), (AhrsMeasurement, 20), (AnemometerMeasurement, 10)]:
        times = [m.time_s for m in of_type(released, kind) if m.time_s < 10.0 - 1e-9]
        assert len(times) == 10 * rate
        assert times == [k / rate for k in range(10 * rate)]  # on the fixed grid k / rate


def test_configured_rates():
    config = {"gps": {"rate_hz": 10}, "ahrs": {"rate_hz": 50.0}, "anemometer": {"rate_hz": 4}}
    released = collect(SensorSuite(config, HOME_LAT, HOME_LON, 1), duration=11.0, dt=0.005)
    for kind, rate in [(GpsMeasurement, 10), (AhrsMeasurement, 50), (AnemometerMeasurement, 4)]:
        assert len([m for m in of_type(released, kind) if m.time_s < 10.0 - 1e-9]) == 10 * rate


def test_latency_shifts_the_release():
    config = {"gps": {"latency_s": 0.3}, "ahrs": {"latency_s": 0.0},
              "anemometer": {"latency_s": 0.137}}
    dt = 0.001
    released = collect(SensorSuite(config, HOME_LAT, HOME_LON, 2), duration=5.0, dt=dt)
    for kind, latency in [(GpsMeasurement, 0.3), (AhrsMeasurement, 0.0),
                          (AnemometerMeasurement, 0.137)]:
        delays = [t - m.time_s for t, m in released if isinstance(m, kind)]
        assert delays
        assert min(delays) >= latency - 1e-9
        assert max(delays) <= latency + dt + 1e-9
    # ordered by release time within every poll
    release = [m.time_s + {GpsMeasurement: 0.3, AhrsMeasurement: 0.0,
                           AnemometerMeasurement: 0.137}[type(m)] for _, m in released]
    assert release == sorted(release)


def test_first_sample_is_the_first_grid_instant_after_the_first_poll():
    suite = SensorSuite(QUIET, HOME_LAT, HOME_LON, 3)
    released = collect(suite, duration=1.0, dt=0.01, t_start=3.01)
    assert min(m.time_s for m in of_type(released, GpsMeasurement)) == pytest.approx(3.2)
    assert min(m.time_s for m in of_type(released, AhrsMeasurement)) == pytest.approx(3.05)


@pytest.mark.parametrize("dt", [0.05, 0.3, 1.7])
def test_samples_do_not_depend_on_the_caller_step(dt):
    # Constant state: the measurements depend only on the seed and the grid, whether the
    # caller steps finer than the sensors or (dt = 0.3, 1.7 s) coarser.
    x = state(north=120.0, east=-40.0, phi=0.1, psi=2.0, u=3.0, v=0.2, p=0.01, r=-0.02)
    env = EnvSample(7.0, 1.0, 0.3, -0.1)
    fine = [m for _, m in collect(SensorSuite(None, HOME_LAT, HOME_LON, 4), 20.4, 0.001, x, env)]
    coarse = [m for _, m in collect(SensorSuite(None, HOME_LAT, HOME_LON, 4), 20.4, dt, x, env)]
    for kind in (GpsMeasurement, AhrsMeasurement, AnemometerMeasurement):
        coarse_kind = [m for m in coarse if isinstance(m, kind)]
        fine_kind = [m for m in fine if isinstance(m, kind)][:len(coarse_kind)]
        assert len(coarse_kind) > 10
        assert coarse_kind == fine_kind


def test_time_must_not_go_backwards_or_be_nan():
    suite = SensorSuite(None, HOME_LAT, HOME_LON, 5)
    suite.poll(1.0, state(), CALM, wind())
    with pytest.raises(ValueError, match="backwards"):
        suite.poll(0.5, state(), CALM, wind())
    with pytest.raises(ValueError):
        suite.poll(math.nan, state(), CALM, wind())


# ------------------------------------------------------------------------------------------
# sensors: values and noise
# ------------------------------------------------------------------------------------------
def test_noise_std_matches_configuration():
    config = {"ahrs": {"heading_noise_deg": 0.8, "roll_noise_deg": 0.3, "rate_noise_dps": 0.2,
                       "heading_bias_deg": 0.0},
              "anemometer": {"speed_noise_mps": 0.25, "angle_noise_deg": 3.0},
              "gps": {"velocity_noise_mps": 0.07}}
    x = state(phi=0.2, psi=1.0, u=4.0, p=0.05, r=0.01)
    released = collect(SensorSuite(config, HOME_LAT, HOME_LON, 6), duration=1000.0, dt=1.0,
                       x=x, outputs=wind(8.0, 0.7))
    ahrs = of_type(released, AhrsMeasurement)
    anemometer = of_type(released, AnemometerMeasurement)
    gps = of_type(released, GpsMeasurement)
    assert len(ahrs) >= 19000 and len(anemometer) >= 9500 and len(gps) >= 4900
    checks = [([m.heading_rad for m in ahrs], 1.0, 0.8 * DEG),
              ([m.roll_rad for m in ahrs], 0.2, 0.3 * DEG),
              ([m.roll_rate_rps for m in ahrs], 0.05, 0.2 * DEG),
              ([m.yaw_rate_rps for m in ahrs], 0.01, 0.2 * DEG),
              ([m.apparent_speed_mps for m in anemometer], 8.0, 0.25),
              ([m.apparent_angle_rad for m in anemometer], -0.7, 3.0 * DEG),
              ([m.vel_north_mps for m in gps], 4.0 * math.cos(1.0), 0.07),
              ([m.vel_east_mps for m in gps], 4.0 * math.sin(1.0), 0.07)]
    for values, truth, std in checks:
        standard_error = std / math.sqrt(len(values))
        assert statistics.fmean(values) == pytest.approx(truth, abs=4 * standard_error)
        assert statistics.pstdev(values) == pytest.approx(std, rel=0.04)


def gps_errors(config, duration, seed):
    """North and east position errors (m) of a GPS at rest at home."""
    released = collect(SensorSuite(config, HOME_LAT, HOME_LON, seed), duration, dt=10.0)
    pairs = [local_inverse(m.lat_deg, m.lon_deg, HOME_LAT, HOME_LON)
             for m in of_type(released, GpsMeasurement)]
    return np.array(pairs)


def autocorrelation(series, lag):
    series = series - series.mean()
    return float(np.dot(series[:-lag], series[lag:]) / np.dot(series, series))


def test_gps_position_error_is_gauss_markov_plus_white():
    # Short correlation time (2 s) so that 10,000 s hold 5,000 correlation times.
    markov = gps_errors({"gps": {"position_drift_m": 1.5, "position_drift_time_s": 2.0,
                                 "position_noise_m": 0.0}}, duration=10000.0, seed=8)
    assert len(markov) >= 49000
    for axis in (0, 1):
        assert markov[:, axis].std() == pytest.approx(1.5, rel=0.06)
        assert autocorrelation(markov[:, axis], 1) == pytest.approx(math.exp(-0.2 / 2.0), abs=0.02)
        assert autocorrelation(markov[:, axis], 10) == pytest.approx(math.exp(-1.0), abs=0.06)
    white = gps_errors({"gps": {"position_drift_m": 0.0, "position_noise_m": 0.4}},
                       duration=4000.0, seed=9)
    for axis in (0, 1):
        assert white[:, axis].std() == pytest.approx(0.4, rel=0.04)
        assert abs(autocorrelation(white[:, axis], 1)) < 0.04
    # The defaults are correlated over a minute: neighbouring fixes move by far less than the
    # error itself.
    default = gps_errors(None, duration=600.0, seed=10)
    steps = np.diff(default[:, 0])
    assert steps.std() < 0.6 and np.abs(default[:, 0]).max() > 0.3


def test_gps_reports_position_fix_and_uncertainty():
    config = merged(QUIET, gps={"fix_type": 4, "satellites": 9})
    x = state(north=1000.0, east=-250.0)
    gps = of_type(collect(SensorSuite(config, HOME_LAT, HOME_LON, 11), 1.0, 0.05, x),
                  GpsMeasurement)
    first = gps[0]
    assert (first.lat_deg, first.lon_deg) == ned_to_geodetic(1000.0, -250.0, HOME_LAT, HOME_LON)
    assert (first.fix_type, first.satellites) == (4, 9)
    default = of_type(collect(SensorSuite(None, HOME_LAT, HOME_LON, 11), 1.0, 0.05),
                      GpsMeasurement)[0]
    assert default.eph_m == pytest.approx(math.sqrt(2 * (1.0 ** 2 + 0.3 ** 2)))
    assert (default.fix_type, default.satellites) == (3, 12)


@pytest.mark.parametrize("x, env, expected_north, expected_east", [
    # heading north at 2 m/s, current 1 m/s toward east
    (state(psi=0.0, u=2.0), EnvSample(0.0, 0.0, 0.0, 1.0), 2.0, 1.0),
    # heading east, sway 1 m/s to starboard (= south), no heel
    (state(psi=math.pi / 2, v=1.0), CALM, -1.0, 0.0),
    # same, heeled 60 deg: only v cos(phi) = 0.5 m/s of the sway is horizontal
    (state(phi=math.pi / 3, psi=math.pi / 2, v=1.0), CALM, -0.5, 0.0),
    # heading south-west at 3 m/s into a 0.5 m/s north-going current
    (state(psi=-3 * math.pi / 4, u=3.0), EnvSample(0.0, 0.0, 0.5, 0.0),
     -3.0 / math.sqrt(2) + 0.5, -3.0 / math.sqrt(2)),
])
def test_gps_velocity_over_ground_includes_current(x, env, expected_north, expected_east):
    suite = SensorSuite(QUIET, HOME_LAT, HOME_LON, 12)
    first = of_type(collect(suite, 0.5, 0.05, x, env), GpsMeasurement)[0]
    assert first.vel_north_mps == pytest.approx(expected_north, abs=1e-12)
    assert first.vel_east_mps == pytest.approx(expected_east, abs=1e-12)
    assert first.sog_mps == pytest.approx(math.hypot(expected_north, expected_east), abs=1e-12)
    assert first.cog_rad == pytest.approx(math.atan2(expected_east, expected_north), abs=1e-9)


def test_heading_bias_is_added_and_wrapped():
    config = merged(QUIET, ahrs={"heading_bias_deg": 3.0})
    for psi_deg, expected_deg in [(10.0, 13.0), (179.0, -178.0), (-90.0, -87.0)]:
        suite = SensorSuite(config, HOME_LAT, HOME_LON, 13)
        ahrs = of_type(collect(suite, 0.2, 0.05, state(psi=psi_deg * DEG)), AhrsMeasurement)
        assert ahrs[0].heading_rad == pytest.approx(expected_deg * DEG, abs=1e-12)
    noisy = {"ahrs": {"heading_bias_deg": -2.0}}
    ahrs = of_type(collect(SensorSuite(noisy, HOME_LAT, HOME_LON, 14), 200.0, 1.0,
                           state(psi=0.5)), AhrsMeasurement)
    assert statistics.fmean(m.heading_rad for m in ahrs) == pytest.approx(0.5 - 2.0 * DEG,
                                                                          abs=0.02 * DEG)


def test_ahrs_reports_truth_without_noise():
    x = state(phi=-0.15, psi=-2.5, p=0.03, r=-0.04)
    ahrs = of_type(collect(SensorSuite(QUIET, HOME_LAT, HOME_LON, 15), 0.2, 0.05, x),
                   AhrsMeasurement)[0]
    assert (ahrs.roll_rad, ahrs.heading_rad, ahrs.roll_rate_rps, ahrs.yaw_rate_rps) == \
        pytest.approx((-0.15, -2.5, 0.03, -0.04), abs=1e-15)


@pytest.mark.parametrize("alpha_aw, expected", [(0.6, -0.6), (-1.2, 1.2), (math.pi, math.pi),
                                                (-math.pi, math.pi), (0.0, 0.0)])
def test_apparent_wind_angle_convention(alpha_aw, expected):
    # Model alpha_aw > 0: wind from port -> the anemometer reports a negative (port) angle.
    suite = SensorSuite(QUIET, HOME_LAT, HOME_LON, 16)
    first = of_type(collect(suite, 0.2, 0.05, outputs=wind(5.5, alpha_aw)),
                    AnemometerMeasurement)[0]
    assert first.apparent_angle_rad == pytest.approx(expected, abs=1e-15)
    assert first.apparent_speed_mps == 5.5
    if 0.0 < alpha_aw < math.pi:
        assert first.apparent_angle_rad < 0


def test_apparent_speed_is_never_negative():
    config = {"anemometer": {"speed_noise_mps": 0.5}}
    anemometer = of_type(collect(SensorSuite(config, HOME_LAT, HOME_LON, 17), 100.0, 1.0,
                                 outputs=wind(0.0, 0.0)), AnemometerMeasurement)
    speeds = [m.apparent_speed_mps for m in anemometer]
    assert min(speeds) == 0.0 and max(speeds) > 0.0


def test_all_angles_wrapped():
    config = {"ahrs": {"heading_noise_deg": 40.0, "roll_noise_deg": 40.0},
              "anemometer": {"angle_noise_deg": 40.0},
              "gps": {"velocity_noise_mps": 0.5}}
    # unwrapped plant heading (7 rad) and a wind near dead astern
    x = state(phi=3.0, psi=7.0, u=-0.1)
    released = collect(SensorSuite(config, HOME_LAT, HOME_LON, 18), 200.0, 1.0, x,
                       outputs=wind(3.0, 3.1))
    angles = ([m.heading_rad for m in of_type(released, AhrsMeasurement)]
              + [m.roll_rad for m in of_type(released, AhrsMeasurement)]
              + [m.apparent_angle_rad for m in of_type(released, AnemometerMeasurement)]
              + [m.cog_rad for m in of_type(released, GpsMeasurement)])
    assert len(angles) > 7000
    assert all(-math.pi < a <= math.pi for a in angles)
    assert max(angles) > 3.0 and min(angles) < -3.0  # both sides of the cut were visited
    assert wrap_to_pi(-math.pi) == math.pi and wrap_to_pi(3 * math.pi) == math.pi
    assert wrap_to_pi(7.0) == pytest.approx(7.0 - 2 * math.pi)


# ------------------------------------------------------------------------------------------
# sensors: seeds, outages, configuration, cost
# ------------------------------------------------------------------------------------------
def run_values(config, seed, duration=30.0, dt=0.05, outage=None):
    suite = SensorSuite(config, HOME_LAT, HOME_LON, seed)
    x = state(north=5.0, east=6.0, phi=0.1, psi=0.4, u=3.0, v=0.1, p=0.02, r=0.01)
    released = []
    for k in range(round(duration / dt) + 1):
        t = k * dt
        if outage is not None:
            name, start, end = outage
            suite.set_enabled(name, not (start <= t < end))
        released.extend(suite.poll(t, x, EnvSample(6.0, 0.0, 0.2, 0.1), wind()))
    return released


def test_determinism_by_seed():
    first, again = run_values(None, 42), run_values(None, 42)
    assert first == again and len(first) > 1000
    assert run_values(None, 43) != first
    assert run_values(None, np.random.SeedSequence(42)) == run_values(None,
                                                                      np.random.SeedSequence(42))


def test_sensor_streams_are_independent():
    baseline = run_values(None, 42)
    changed = run_values({"ahrs": {"heading_noise_deg": 5.0, "rate_hz": 40.0}}, 42)
    for kind in (GpsMeasurement, AnemometerMeasurement):
        assert [m for m in changed if isinstance(m, kind)] == \
            [m for m in baseline if isinstance(m, kind)]
    assert [m for m in changed if isinstance(m, AhrsMeasurement)] != \
        [m for m in baseline if isinstance(m, AhrsMeasurement)]


def test_disabled_sensor_emits_nothing_and_resumes_unperturbed():
    baseline = run_values(None, 42)
    with_outage = run_values(None, 42, outage=("gps", 10.0, 20.0))
    gps = [m for m in with_outage if isinstance(m, GpsMeasurement)]
    assert gps and not any(9.9 < m.time_s < 20.0 for m in gps)
    expected = [m for m in baseline if isinstance(m, GpsMeasurement)
                and not 9.9 < m.time_s < 20.0]
    assert gps == expected  # the other fixes, before and after the outage, are untouched
    assert [m for m in with_outage if not isinstance(m, GpsMeasurement)] == \
        [m for m in baseline if not isinstance(m, GpsMeasurement)]
    silent = SensorSuite({"anemometer": {"enabled": False}}, HOME_LAT, HOME_LON, 1)
    assert not silent.is_enabled("anemometer")
    assert not of_type(collect(silent, 5.0, 0.05), AnemometerMeasurement)
    with pytest.raises(ValueError, match="unknown sensor"):
        silent.set_enabled("lidar", False)


def test_disabling_drops_queued_measurements():
    suite = SensorSuite({"gps": {"latency_s": 0.15}}, HOME_LAT, HOME_LON, 19)
    assert not [m for m in suite.poll(0.0, state(), CALM, wind()) if isinstance(m, GpsMeasurement)]
    suite.set_enabled("gps", False)  # the fix sampled at t = 0 is still in flight
    suite.set_enabled("gps", True)
    assert not of_type([(0.1, m) for m in suite.poll(0.16, state(), CALM, wind())],
                       GpsMeasurement)


@pytest.mark.parametrize("config, message", [
    ({"lidar": {}}, "unknown sensor"),
    ({"gps": {"rate": 5}}, "rate"),
    ({"ahrs": {"heading_noise": 1.0}}, "heading_noise"),
    ({"gps": {"rate_hz": 0.0}}, "rate_hz"),
    ({"anemometer": {"latency_s": -0.1}}, "latency_s"),
    ({"gps": {"satellites": 12.5}}, "satellites"),
    ({"ahrs": {"heading_bias_deg": "3"}}, "heading_bias_deg"),
    ({"gps": {"enabled": "yes"}}, "enabled"),
])
def test_bad_config_raises(config, message):
    with pytest.raises(ValueError, match=message):
        SensorSuite(config, HOME_LAT, HOME_LON, 1)


def test_poll_cost_when_nothing_is_due():
    suite = SensorSuite(None, HOME_LAT, HOME_LON, 20)
    x, outputs = state(u=3.0, psi=0.5), wind()
    durations = []
    clock = time.perf_counter_ns
    for k in range(20000):
        t = k * 0.001
        start = clock()
        suite.poll(t, x, CALM, outputs)
        durations.append(clock() - start)
    # Most 1 ms steps have nothing due; the contract allows 10 us median (measured ~0.15 us).
    assert statistics.median(durations) < 10_000
