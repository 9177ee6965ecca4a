"""Tests of the Xiao & Jouffroy yacht plant: boat file, tables, published case, conventions."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.boat import BoatFileError, DEFAULT_BOAT_FILE, load_boat
from sitl.plant import YachtPlant, mass_matrix
from sitl.tables import FoilTable, HullResistance
from sitl.types import EnvSample

DT = 0.05  # s, the simulator's default physics step
RUDDER_LIMIT = math.radians(35.0)  # rad
HEADING_GAIN = 1.0  # rad of rudder per rad of heading error (P law of the tests)


@pytest.fixture(scope="module")
def params():
    return load_boat()


@pytest.fixture(scope="module")
def plant(params):
    return YachtPlant(params)


def heading_hold(heading_ref: float, heading: float) -> float:
    """Proportional rudder law: positive rudder turns to starboard, so rudder ~ (ref - heading)."""
    error = math.remainder(heading_ref - heading, 2.0 * math.pi)
    return max(-RUDDER_LIMIT, min(RUDDER_LIMIT, HEADING_GAIN * error))


def sail_at_heading(plant, state, heading_ref, sheet, env, duration):
    rudder = 0.0
    for _ in range(int(round(duration / DT))):
        rudder = heading_hold(heading_ref, state[3])
        state = plant.step(state, rudder, sheet, env, DT)
    return state, rudder


# ------------------------------------------------------------------------------ boat file
def test_boat_file_loads_with_reference_values(params):
    assert params.mass == 25900.0
    assert params.inertia_xz == 2180.0
    assert params.added_mass_sway_roll == -13160.0
    assert params.sail_height == pytest.approx(11.58)
    assert params.restoring_model == "ab"
    assert params.metacentric_height == pytest.approx(
        params.righting_coeff_b * 180.0 / math.pi / (params.mass * params.gravity), abs=0.005)
    assert len(params.sail_aoa_deg) == 37 and len(params.rudder_cl) == 19
    assert params.hull_resistance[-1] == 27500.0
    assert not params.moving_mass_enabled


def test_boat_overrides_and_errors(tmp_path):
    boat = load_boat(overrides={"yaw_damping": 50000.0, "restoring_model": "gm"})
    assert boat.yaw_damping == 50000.0 and boat.restoring_model == "gm"
    with pytest.raises(BoatFileError, match="yaw_dampng"):
        load_boat(overrides={"yaw_dampng": 1.0})
    with pytest.raises(BoatFileError, match="restoring_model"):
        load_boat(overrides={"restoring_model": "linear"})
    with pytest.raises(BoatFileError, match="'mass' must be > 0"):
        load_boat(overrides={"mass": -1.0})
    text = DEFAULT_BOAT_FILE.read_text(encoding="utf-8")
    wrong_unit = tmp_path / "wrong_unit.yaml"
    wrong_unit.write_text(text.replace("{value: 170.0, unit: m^2,", "{value: 170.0, unit: ft^2,"))
    with pytest.raises(BoatFileError, match="'sail_area' must be given in 'm\\^2'"):
        load_boat(wrong_unit)
    missing = tmp_path / "missing.yaml"
    missing.write_text("\n".join(line for line in text.splitlines()
                                 if not line.startswith("keel_area:")))
    with pytest.raises(BoatFileError, match="keel_area"):
        load_boat(missing)


# ------------------------------------------------------------------------------ tables
@pytest.mark.parametrize("kind", ["sail", "rudder", "keel"])
def test_dense_foil_table_matches_direct_pchip(params, kind):
    aspect = None if kind == "sail" else getattr(params, f"{kind}_aspect_ratio")
    table = FoilTable(getattr(params, f"{kind}_aoa_deg"), getattr(params, f"{kind}_cl"),
                      getattr(params, f"{kind}_cd"), kind, aspect_ratio=aspect)
    alphas = np.random.default_rng(1).uniform(-7.0, 7.0, 20000)
    direct_cl, direct_cd = table.direct(alphas)
    dense = np.array([table.coefficients(a) for a in alphas])
    assert np.max(np.abs(dense[:, 0] - direct_cl)) < 2e-5
    assert np.max(np.abs(dense[:, 1] - direct_cd)) < 2e-5
    # the table passes through the published points (plus induced drag)
    for angle, cl, cd in zip(getattr(params, f"{kind}_aoa_deg"), getattr(params, f"{kind}_cl"),
                             getattr(params, f"{kind}_cd")):
        lift, drag = table.coefficients(math.radians(angle))
        induced = 0.0 if aspect is None else cl * cl / (math.pi * aspect)
        assert lift == pytest.approx(cl, abs=1e-9)
        assert drag == pytest.approx(cd + induced, abs=1e-9)


def test_full_circle_extensions(params):
    rudder = FoilTable(params.rudder_aoa_deg, params.rudder_cl, params.rudder_cd, "rudder")
    sail = FoilTable(params.sail_aoa_deg, params.sail_cl, params.sail_cd, "sail")
    for table in (rudder, sail):
        assert len(table.full_aoa_deg) == 73  # -180..180 deg, 5 deg grid
        for alpha in np.linspace(-math.pi, math.pi, 97):
            cl, cd = table.coefficients(alpha)
            cl_neg, cd_neg = table.coefficients(-alpha)
            assert cl_neg == -cl and cd_neg == cd  # odd / even, exactly
    # C_L(180 - a) = -C_L(a), C_D(180 - a) = C_D(a) for the rudder
    for degrees in (5.0, 30.0, 62.5):
        cl, cd = rudder.coefficients(math.radians(degrees))
        cl_b, cd_b = rudder.coefficients(math.radians(180.0 - degrees))
        assert cl_b == pytest.approx(-cl, abs=2e-5) and cd_b == pytest.approx(cd, abs=2e-5)
    assert rudder.coefficients(math.radians(150.0))[0] == pytest.approx(-1.18, abs=1e-9)
    # wrapping: alpha and alpha + 2 pi give the same coefficients
    assert sail.coefficients(0.6 + 2.0 * math.pi) == pytest.approx(sail.coefficients(0.6))


def test_hull_resistance_table_and_extrapolation(params):
    hull = HullResistance(params.hull_speed, params.hull_resistance)
    speeds = np.linspace(0.0, 12.0, 24001)
    direct = hull.direct(speeds)
    dense = np.array([hull.force(s) for s in speeds])
    inside = speeds < 6.0
    assert np.max(np.abs(dense[inside] - direct[inside])) < 0.5  # N, on forces up to 27.5 kN
    assert np.max(np.abs(dense[~inside] - direct[~inside]) / direct[~inside]) < 1e-12
    assert hull.force(4.5) == pytest.approx(4850.0, abs=1e-6)
    assert np.all(np.diff(dense) >= 0.0)
    assert hull.force(20.0) > hull.force(12.0) > hull.force(6.0)  # linear continuation, rising
    assert hull.force(0.0) == 0.0


# ------------------------------------------------------------------------------ the published case
def test_published_regression_ab(plant):
    """X&J Sec. IV: wind 10 m/s from north, sheet 20 deg, heading 90 deg: heel 16.92 deg."""
    env = EnvSample(wind_speed=10.0, wind_toward=math.pi)
    state = [0.0, 0.0, 0.0, math.pi / 2, 3.0, 0.0, 0.0, 0.0]
    state, rudder = sail_at_heading(plant, state, math.pi / 2, math.radians(20.0), env, 120.0)
    heel = math.degrees(state[2])
    print(f"\nregression (ab): heel {heel:.3f} deg, surge {state[4]:.3f} m/s, "
          f"sway {state[5]:.3f} m/s, rudder {math.degrees(rudder):.3f} deg")
    assert heel == pytest.approx(16.92, abs=0.3)
    assert state[4] == pytest.approx(4.9, abs=0.2)
    assert abs(math.degrees(rudder)) < 0.5  # the paper reports about 0.14 deg
    assert abs(state[6]) < 1e-6 and abs(state[7]) < 1e-6  # steady
    # Force balance at the steady state (checks outputs() against derivatives()):
    out = plant.outputs(state, math.radians(20.0), env, rudder=rudder)
    surge_force = out.sail_force_x + out.rudder_force_x + out.keel_force_x + out.hull_force_x
    roll_moment = out.sail_moment_x + out.rudder_moment_x + out.keel_moment_x + out.hull_moment_x
    assert abs(surge_force) < 1.0  # N (r = 0: no Coriolis term in surge)
    assert roll_moment == pytest.approx(out.righting_moment, rel=1e-6)
    assert out.apparent_wind_angle > 0.0  # wind from port
    assert out.sail_angle == pytest.approx(math.radians(20.0))  # boom eased out to the sheet


def test_gm_restoring_gives_plausible_heel(params):
    plant = YachtPlant(params, restoring="gm")
    env = EnvSample(10.0, math.pi)
    state = [0.0, 0.0, 0.0, math.pi / 2, 3.0, 0.0, 0.0, 0.0]
    state, _ = sail_at_heading(plant, state, math.pi / 2, math.radians(20.0), env, 120.0)
    heel = math.degrees(state[2])
    print(f"\nregression (gm, GM_t = {params.metacentric_height} m): heel {heel:.3f} deg, "
          f"surge {state[4]:.3f} m/s")
    # sin(phi)cos(phi) < phi: a little more heel than the a/b fit, same speed
    assert 16.9 < heel < 19.5
    assert state[4] == pytest.approx(4.9, abs=0.2)


# ------------------------------------------------------------------------------ conventions
def test_positive_rudder_turns_to_starboard(plant):
    state = [0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
    calm = EnvSample(0.0, 0.0)
    for _ in range(100):
        state = plant.step(state, math.radians(10.0), 0.0, calm, DT)
    assert state[7] > 0.0 and state[3] > math.radians(5.0)
    assert state[1] > 0.0  # moving off to the east (starboard of north)


def test_wind_from_port_heels_to_starboard(plant):
    env = EnvSample(10.0, math.pi)  # from north; boat heading east: wind on the port beam
    state = [0.0, 0.0, 0.0, math.pi / 2, 3.0, 0.0, 0.0, 0.0]
    out = plant.outputs(state, math.radians(20.0), env)
    assert out.apparent_wind_angle > 0.0 and out.sail_angle > 0.0  # boom to starboard (leeward)
    for _ in range(100):
        state = plant.step(state, 0.0, math.radians(20.0), env, DT)
    assert state[2] > math.radians(5.0)
    # headwind (heading north into a wind from north): alpha_aw = 0
    head = plant.outputs([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.3, env)
    assert head.apparent_wind_angle == pytest.approx(0.0, abs=1e-12)


def test_port_starboard_mirror_symmetry(plant):
    def run(sign):
        env = EnvSample(9.0, sign * 2.4, 0.2, sign * -0.3, 150.0, sign * 400.0, sign * 3000.0,
                        sign * -800.0)
        state = [0.0, 0.0, sign * 0.05, sign * 0.3, 3.0, sign * 0.1, sign * 0.01, sign * 0.02]
        history = []
        for i in range(2000):
            rudder = sign * math.radians(20.0) * math.sin(0.05 * i * DT * 2.0 * math.pi)
            state = plant.step(state, rudder, math.radians(35.0), env, DT)
            history.append(state)
        return np.array(history)

    mirror = np.array([1.0, -1.0, -1.0, -1.0, 1.0, -1.0, -1.0, -1.0])
    starboard, port = run(1.0), run(-1.0)
    assert np.max(np.abs(starboard - port * mirror)) < 1e-9
    assert np.ptp(starboard[:, 3]) > 0.5  # the run did turn


def test_no_wind_no_waves_boat_comes_to_rest(plant):
    state = [0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
    calm = EnvSample(0.0, 0.0)
    for _ in range(int(400.0 / DT)):
        state = plant.step(state, 0.0, math.radians(20.0), calm, DT)
    assert math.hypot(state[4], state[5]) < 0.05
    assert abs(state[2]) < 1e-9 and abs(state[3]) < 1e-9
    assert 100.0 < state[0] < 400.0  # it coasted forward


def test_uniform_current_carries_the_boat(plant):
    current_north, current_east = 0.4, -0.3
    heading = 0.7
    # Air moving with the water: no relative velocity anywhere, so no force; over the ground the
    # boat moves exactly with the current (kinematics (7)-(8) plus the current).
    with_water = EnvSample(math.hypot(current_north, current_east),
                           math.atan2(current_east, current_north), current_north, current_east)
    drifting = [0.0, 0.0, 0.0, heading, 0.0, 0.0, 0.0, 0.0]
    derivative = plant.derivatives(drifting, 0.0, 0.0, with_water)
    assert derivative[0] == pytest.approx(current_north, abs=1e-12)
    assert derivative[1] == pytest.approx(current_east, abs=1e-12)
    assert max(abs(d) for d in derivative[2:]) < 1e-12
    # No wind, at rest over the ground at t = 0 (the water flows past the hull): the hydrodynamic
    # drag accelerates the boat until it drifts with the current, less a small slip from the
    # air drag of the still air it moves through.
    env = EnvSample(0.0, 0.0, current_north, current_east)
    u0 = -(current_north * math.cos(heading) + current_east * math.sin(heading))
    v0 = -(-current_north * math.sin(heading) + current_east * math.cos(heading))
    state = [0.0, 0.0, 0.0, heading, u0, v0, 0.0, 0.0]
    start = plant.derivatives(state, 0.0, 0.0, env)
    assert abs(start[0]) < 1e-12 and abs(start[1]) < 1e-12  # not moving over the ground
    for _ in range(int(300.0 / DT)):
        state = plant.step(state, 0.0, 0.0, env, DT)
    ground = plant.derivatives(state, 0.0, 0.0, env)
    print(f"\ncurrent ({current_north}, {current_east}) m/s: ground velocity after 300 s "
          f"({ground[0]:.3f}, {ground[1]:.3f}) m/s")
    slip = math.hypot(ground[0] - current_north, ground[1] - current_east)
    assert slip < 0.07  # m/s (measured 0.045: still-air drag on the rig at the 0.5 m/s drift)
    assert math.hypot(ground[0], ground[1]) < math.hypot(current_north, current_east)
    assert state[0] > 50.0 and state[1] < -30.0


def test_moving_mass(params):
    plant = YachtPlant(params)
    with pytest.raises(ValueError, match="moving_mass"):
        plant.derivatives([0.0] * 8, 0.0, 0.0, EnvSample(0.0, 0.0), moving_mass=1.0)
    enabled = YachtPlant(load_boat(overrides={"moving_mass_enabled": True}))
    heel, position = 0.1, 0.5
    state = [0.0, 0.0, heel, 0.0, 0.0, 0.0, 0.0, 0.0]
    derivative = enabled.derivatives(state, 0.0, 0.0, EnvSample(0.0, 0.0), moving_mass=position)
    # At rest: M nu_dot = [0, 0, M_xw - g(phi), M_zw] (eqs. 13, 31-33)
    heel_deg = math.degrees(heel)
    righting = params.righting_coeff_a * heel_deg ** 2 + params.righting_coeff_b * heel_deg
    roll = position * params.moving_mass_weight * params.moving_mass_max_offset * math.cos(heel)
    yaw = position * params.moving_mass_weight * params.moving_mass_x * math.sin(heel)
    expected = np.array(enabled.inverse_mass_matrix) @ np.array([0.0, 0.0, roll - righting, yaw])
    assert np.allclose(derivative[4:], expected, rtol=1e-12, atol=1e-15)
    # Upright, the mass to starboard heels the boat to starboard.
    upright = enabled.derivatives([0.0] * 8, 0.0, 0.0, EnvSample(0.0, 0.0), moving_mass=1.0)
    assert upright[6] > 0.0


def test_mass_matrix_inverse(plant, params):
    product = np.array(mass_matrix(params)) @ np.array(plant.inverse_mass_matrix)
    assert np.allclose(product, np.eye(4), atol=1e-12)


def test_rk4_step_converges(plant):
    env = EnvSample(8.5, math.pi)
    start = [0.0, 0.0, 0.0, math.pi / 2, 3.0, 0.0, 0.0, 0.0]

    def run(dt):
        state = list(start)
        for _ in range(int(round(10.0 / dt))):
            state = plant.step(state, math.radians(5.0), math.radians(25.0), env, dt)
        return np.array(state)

    coarse, fine = run(DT), run(DT / 4.0)
    assert np.max(np.abs(coarse - fine)) < 1e-4


def test_the_derivative_s_inlined_foil_lookups_are_the_tables(params, plant):
    """The derivative looks the foil tables up inline (sitl.plant, FoilTable.dense_table): the
    lift and drag behind its forces are FoilTable.coefficients at the attack angles."""
    import random

    rng = random.Random(17)
    b = params

    def coefficients_behind(force_x, force_y, inflow_angle, q_speed2):
        # F_x = q V^2 (C_L sin a - C_D cos a), F_y = q V^2 (C_D sin a + C_L cos a), (15), (23)
        s, c = math.sin(inflow_angle), math.cos(inflow_angle)
        return (force_x * s + force_y * c) / q_speed2, (force_y * s - force_x * c) / q_speed2

    for _ in range(300):
        state = [0.0, 0.0, rng.uniform(-0.6, 0.6), rng.uniform(-4, 4), rng.uniform(-1, 6),
                 rng.uniform(-1, 1), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)]
        env = EnvSample(rng.uniform(1, 15), rng.uniform(-4, 4))
        rudder = rng.uniform(-1.0, 1.0)
        out = plant.outputs(state, rng.uniform(-0.2, math.pi / 2), env, rudder=rudder)
        _, _, _, _, u, v, p, r = state
        sail_q = 0.5 * b.air_density * b.sail_area * out.apparent_wind_speed ** 2
        got = coefficients_behind(out.sail_force_x, out.sail_force_y, out.apparent_wind_angle,
                                  sail_q)
        assert got == pytest.approx(plant.sail_table.coefficients(out.sail_attack_angle),
                                    rel=1e-9, abs=1e-9)
        for table, area, x, y, z, inflow, attack, fx, fy in (
                (plant.rudder_table, b.rudder_area, b.rudder_x, b.rudder_y, b.rudder_z,
                 out.rudder_inflow_angle, out.rudder_inflow_angle - rudder,
                 out.rudder_force_x, out.rudder_force_y),
                (plant.keel_table, b.keel_area, b.keel_x, b.keel_y, b.keel_z,
                 out.keel_attack_angle, out.keel_attack_angle,
                 out.keel_force_x, out.keel_force_y)):
            speed2 = (-u + r * y) ** 2 + (-v - r * x + p * z) ** 2
            got = coefficients_behind(fx, fy, inflow, 0.5 * b.water_density * area * speed2)
            assert got == pytest.approx(table.coefficients(attack), rel=1e-9, abs=1e-9)


def test_plant_backend_names(monkeypatch):
    """``sitl.accel.resolve_backend``: the names, the environment variable, the errors."""
    from sitl import accel

    assert accel.resolve_backend("python") == "python"
    assert accel.resolve_backend("auto") in ("python", "numba")
    monkeypatch.setenv(accel.BACKEND_VARIABLE, "python")
    assert YachtPlant(load_boat()).backend == "python"
    with pytest.raises(ValueError, match="backend must be one of"):
        accel.resolve_backend("fortran")
    if not accel.numba_available():
        with pytest.raises(ValueError, match="cannot be imported"):
            accel.resolve_backend("numba")


def test_ieee_remainder_is_math_remainder():
    """The numba backend's remainder (CPython's algorithm) gives math.remainder's bits."""
    from sitl import accel

    rng = np.random.default_rng(5)
    values = np.concatenate([rng.uniform(-40.0, 40.0, 20000), np.arange(-30, 31) * math.pi,
                             np.arange(-30, 31) * 0.5, [0.0, -0.0, 1e-300, -1e300]]).tolist()
    functions = [accel.ieee_remainder]
    if accel.numba_available():
        functions.append(accel.jit(accel.ieee_remainder, "test remainder"))
    for function in functions:
        for y in (2.0 * math.pi, 1.0, 0.25):
            for x in values:
                expected = math.remainder(x, y)
                got = function(x, y)
                assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)


@pytest.mark.parametrize("restoring", ["ab", "gm"])
def test_numba_step_is_bit_identical_to_python(restoring):
    """The compiled RK4 step (sitl.accel) gives the pure-Python step's bits: random states over
    the whole envelope (boom luffing and at +-sheet, attack angles past pi, the hull table's
    extrapolation, headings wrapped), waves, current and the moving mass."""
    from sitl import accel

    if not accel.numba_available():
        pytest.skip("numba is not installed")
    params = load_boat(overrides={"moving_mass_enabled": True})
    python = YachtPlant(params, restoring, backend="python")
    compiled = YachtPlant(params, restoring, backend="numba")
    assert compiled.backend == "numba"
    rng = np.random.default_rng(11)
    for _ in range(3000):
        state = [rng.uniform(-500, 500), rng.uniform(-500, 500), rng.uniform(-0.8, 0.8),
                 rng.choice([rng.uniform(-3.2, 3.2), math.pi - 1e-4, -math.pi + 1e-4]),
                 rng.uniform(-2.0, 14.0), rng.uniform(-2.0, 2.0), rng.uniform(-0.5, 0.5),
                 rng.uniform(-0.5, 0.5)]
        env = EnvSample(*(float(x) for x in (
            rng.uniform(0.0, 20.0), rng.uniform(-4.0, 4.0), rng.uniform(-1, 1), rng.uniform(-1, 1),
            *rng.uniform(-3e3, 3e3, 4))))
        rudder, sheet = float(rng.uniform(-0.7, 0.7)), float(rng.uniform(0.0, math.pi / 2))
        moving = float(rng.choice([0.0, rng.uniform(-1.0, 1.0)]))
        state = [float(x) for x in state]
        expected = python.step(state, rudder, sheet, env, DT, moving)
        got = compiled.step(state, rudder, sheet, env, DT, moving)
        assert repr(got) == repr(expected)   # bit for bit, signs of zeros included
