"""Tests of the paper controller (autopilot/controller.py, autopilot/fuzzy.py) and the baseline.

Plant-based tests drive ``sitl.plant.YachtPlant`` with the sitl servos and feed the controller the
true state as a NavState (no sensors): they check signs and closed-loop behaviour, not metrics.
"""
from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import os
import re

import pytest

from autopilot.baseline import BaselineController, BaselineControllerParams
from autopilot.controller import (PAPER_PARAMETER_NAMES, LiftFit, PaperController,
                                  PaperControllerParams, dsc_filter_step)
from autopilot.tunable import tunables
from autopilot.fuzzy import PAPER_LOWER, PAPER_UPPER, FuzzyBasis
from autopilot.guidance import CompositeILOS, GuidanceParams
from autopilot.types import GuidanceOutput, NavState, SignalNames, Signals
from sitl.actuators import rudder_servo, sail_servo
from sitl.boat import load_boat
from sitl.plant import YachtPlant
from sitl.types import EnvSample

DEG = math.pi / 180.0
MISSIONS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "missions")


def make_nav(**changes) -> NavState:
    """A beam reach on starboard... wind from port: apparent wind 70 deg on the port bow."""
    values = dict(time_s=0.0, north=0.0, east=0.0, heading=0.0, heel=0.1, roll_rate=0.0,
                  yaw_rate=0.0, surge=3.5, sway=-0.2, sog=3.5, cog=0.0, sideslip=-0.05,
                  apparent_wind_speed=9.0, apparent_wind_angle=-70.0 * DEG,
                  true_wind_speed=8.5, true_wind_from=-90.0 * DEG)
    values.update(changes)
    return NavState(**values)


def make_guidance(**changes) -> GuidanceOutput:
    values = dict(heading_ref=0.0, heading_ref_rate=0.0, zone="crosswind", cross_track_error=0.0,
                  along_track_error=0.0, path_angle=0.0, speed_ref=3.5, set_speed=4.0,
                  leg_index=0, target_index=1, distance_to_target=1000.0, bearing_to_target=0.0,
                  tack_side=0, true_wind_toward=90.0 * DEG)
    values.update(changes)
    return GuidanceOutput(**values)


# ------------------------------------------------------------------------------ fuzzy basis
def test_fuzzy_basis_layout_follows_the_paper():
    basis = FuzzyBasis()
    assert len(basis.centres) == 21
    assert basis.centres[0] == pytest.approx(PAPER_LOWER)
    assert basis.centres[-1] == pytest.approx(PAPER_UPPER)
    # 2 rule spacings: u 2 m/s, v 0.5 m/s, p 0.3 rad/s, r 0.16 rad/s
    assert basis.widths == pytest.approx((2.0, 0.5, 0.3, 0.16))


@pytest.mark.parametrize("state", [
    (4.0, 0.2, 0.05, 0.02), (0.0, 0.0, 0.0, 0.0), (15.0, 2.5, 1.5, 0.8), (-5.0, -2.5, -1.5, -0.8),
    (15.0, -2.5, 1.5, -0.8), (1e6, -1e6, 30.0, -40.0), (-1e9, 1e9, 0.0, 0.0),
])
def test_fuzzy_basis_is_normalised_and_finite(state):
    basis = FuzzyBasis()
    theta, norm = basis.evaluate(*state)
    assert all(t >= 0.0 for t in theta)
    assert math.fsum(theta) == pytest.approx(1.0, abs=1e-12)
    assert 1.0 / math.sqrt(21.0) - 1e-12 <= norm <= 1.0 + 1e-12
    assert basis.norm(*state) == pytest.approx(norm, rel=1e-12)


def test_fuzzy_basis_peaks_at_the_nearest_rule():
    basis = FuzzyBasis()
    # On rule 10 (the centre of the box) the basis is largest there and symmetric about it.
    theta, _ = basis.evaluate(5.0, 0.0, 0.0, 0.0)
    assert max(range(21), key=lambda i: theta[i]) == 10
    assert theta[9] == pytest.approx(theta[11], rel=1e-12)


# ------------------------------------------------------------------------------ DSC filter
@pytest.mark.parametrize("tau", [0.02, 0.5, 2.0])
def test_dsc_filter_matches_the_analytic_step_response(tau):
    dt = 0.1
    beta, alpha = 3.0, 4.0
    for k in range(1, 60):
        previous = beta
        beta, slope = dsc_filter_step(beta, alpha, dt, tau)
        exact = alpha + (3.0 - alpha) * math.exp(-k * dt / tau)
        assert beta == pytest.approx(exact, abs=1e-12)
        # the slope is the mean of the analytic derivative over the step
        assert slope * dt == pytest.approx(beta - previous, abs=1e-12)


def test_dsc_filter_slope_tends_to_the_continuous_derivative():
    beta, slope = dsc_filter_step(1.0, 2.0, 1e-6, 0.5)
    assert slope == pytest.approx((2.0 - 1.0) / 0.5, rel=1e-5)


def test_controller_filter_state_follows_the_analytic_response():
    params = PaperControllerParams.from_dict({"speed_regime": "paper_literal", "tau_u": 0.5})
    controller = PaperController(params)
    nav = make_nav()
    controller.step(nav, make_guidance(speed_ref=3.0), 0.1)         # beta_u(0) = alpha_u(0)
    alpha_0 = controller.beta_u
    for k in range(1, 20):
        out = controller.step(nav, make_guidance(speed_ref=4.0), 0.1)
        alpha = out.signals["alpha_u"]
        assert out.signals["beta_u"] == pytest.approx(
            alpha + (alpha_0 - alpha) * math.exp(-k * 0.1 / 0.5), abs=1e-12)


# ------------------------------------------------------------------------------ robustness
def test_no_nan_or_infinity_and_saturations_over_a_grid_of_states():
    params = PaperControllerParams()
    eps1 = params.lift.rudder_eps1
    rudder_inverse_max = math.pi / (2.0 * params.lift.rudder_eps2)
    grid = itertools.product(
        (-2.0, 0.0, 0.01, 4.0, 15.0),                         # surge
        (-80.0 * DEG, 0.0, 45.0 * DEG, 80.0 * DEG),           # heel
        (-math.pi, -0.1, 0.0, 0.6, math.pi),                  # apparent wind angle (from)
        (0.0, 9.0),                                           # apparent wind speed (0 = calm)
        (0.0, math.pi, -3.0),                                 # heading reference (psi = 0.3)
        (-1e4, 0.0, 50.0),                                    # along-track error
        (0.0, 4.0, 20.0),                                     # set speed
    )
    controllers = (PaperController(params),
                   PaperController(dataclasses.replace(params, speed_regime="paper_literal")))
    checked = 0
    for surge, heel, awa, aws, psi_d, x_e, set_speed in grid:
        nav = make_nav(surge=surge, heel=heel, apparent_wind_angle=awa, apparent_wind_speed=aws,
                       heading=0.3, yaw_rate=0.5, roll_rate=-1.0, sway=3.0)
        guidance = make_guidance(heading_ref=psi_d, heading_ref_rate=0.2, along_track_error=x_e,
                                 set_speed=set_speed, speed_ref=min(set_speed, 2.0),
                                 path_angle=2.0)
        for controller in controllers:
            out = controller.step(nav, guidance, 0.1)
            assert math.isfinite(out.rudder) and math.isfinite(out.sheet)
            assert math.isfinite(out.sail_angle)
            assert all(math.isfinite(value) for value in out.signals.values())
            assert abs(out.rudder) <= min(params.rudder_max, rudder_inverse_max) + 1e-12
            assert 0.0 <= out.sheet <= params.sheet_max + 1e-12
            assert abs(out.sail_angle) == pytest.approx(out.sheet)
            assert abs(out.signals["u_dr_applied"]) <= eps1 + 1e-12
            # Projection about the online nominal 1/g of (30).
            for ratio in (controller.gain_ratio_u, controller.gain_ratio_r):
                assert params.lambda_min_ratio - 1e-12 <= ratio <= params.lambda_max_ratio + 1e-12
            assert controller.lambda_gu == pytest.approx(controller.gain_ratio_u
                                                         / controller.nominal_gu)
            assert controller.lambda_gr == pytest.approx(controller.gain_ratio_r
                                                         / controller.nominal_gr)
            checked += 1
    assert checked == 2 * 5 * 4 * 5 * 2 * 3 * 3 * 3


@pytest.mark.parametrize("dt", [0.0, -1.0, 1e-4, 5.0])
def test_odd_time_steps_are_handled(dt):
    controller = PaperController()
    for _ in range(5):
        out = controller.step(make_nav(), make_guidance(heading_ref=1.0), dt)
        assert math.isfinite(out.rudder) and math.isfinite(out.sheet)


def test_non_finite_input_keeps_the_last_command():
    controller = PaperController()
    good = controller.step(make_nav(), make_guidance(heading_ref=0.2), 0.1)
    bad = controller.step(make_nav(surge=float("nan")), make_guidance(), 0.1)
    assert (bad.rudder, bad.sheet) == (good.rudder, good.sheet)
    assert bad.signals["nonfinite_input"] == 1.0


def test_only_a_non_finite_input_holds_the_command():
    """Inputs whose sum overflows are each finite: the step runs (no hold)."""
    controller = PaperController()
    controller.step(make_nav(), make_guidance(), 0.1)
    out = controller.step(make_nav(north=0.0), make_guidance(along_track_error=1e308,
                                                             set_speed=1e308), 0.1)
    assert "nonfinite_input" not in out.signals
    for name in ("surge", "sway", "heel", "heading", "sideslip", "apparent_wind_speed"):
        for bad_value in (math.inf, -math.inf, math.nan):
            out = controller.step(make_nav(**{name: bad_value}), make_guidance(), 0.1)
            assert out.signals["nonfinite_input"] == 1.0, name


def test_step_signals_read_as_a_dict():
    out = PaperController().step(make_nav(), make_guidance(heading_ref=0.2), 0.1)
    signals = out.signals
    assert isinstance(signals, Signals)
    plain = dict(signals)
    assert list(plain) == list(signals) and len(plain) == len(signals) == 31
    assert signals == plain and repr(signals) == repr(plain)
    assert signals.get("theta_norm") == plain["theta_norm"] == signals["theta_norm"]
    assert signals.get("missing", 7.0) == 7.0 and "missing" not in signals
    with pytest.raises(KeyError):
        signals["missing"]
    signals["helm_reversed"] = 1.0            # as the core marks a reversed helm
    assert signals["helm_reversed"] == 1.0 and signals["theta_norm"] == plain["theta_norm"]
    assert dict(signals) == dict(plain, helm_reversed=1.0)
    del signals["helm_reversed"]
    assert signals == plain


def test_signal_names_are_distinct():
    with pytest.raises(ValueError):
        SignalNames("a", "b", "a")
    layout = SignalNames("a", "b")
    assert Signals(layout, (1.0, 2.0)) == {"a": 1.0, "b": 2.0}


def test_adaptive_parameters_stay_bounded_without_projection_in_a_long_run():
    """Synthetic plant-free loop (first-order surge and yaw with disturbances), 2 h at 10 Hz.

    The projection is widened to 1e-3..1e3 so that only the leakage and the saturation freeze of
    (42) keep the estimates bounded. The set speed steps between 7 and 4 m/s every 500 s: a step
    down makes the DSC filter's slope beta_u_dot strongly negative while u_e is still positive,
    so alpha_N u_e, the forcing of (42), is negative for a few seconds and lambda_gu dips (with
    the low surge gain of gains.yaml beta_u_dot dominates alpha_N; here it reaches the widened
    floor, with the default projection it touches lambda(0)/4 and is back above lambda(0)/2
    within 5-12 s); it must recover within 200 s of every step and never exceed 3 lambda(0).
    """
    params = PaperControllerParams.from_dict({"lambda_min_ratio": 1e-3, "lambda_max_ratio": 1e3})
    controller = PaperController(params)
    surge, yaw_rate, heading = 3.0, 0.0, 0.0
    dt = 0.1
    lam_u, lam_r = [], []
    for k in range(72000):
        t = k * dt
        psi_d = 0.5 * math.sin(0.01 * t) + (0.8 if (k // 3000) % 2 else -0.8)
        set_speed = 4.0 if (k // 5000) % 3 else 7.0      # sometimes out of reach
        nav = make_nav(surge=surge, yaw_rate=yaw_rate, heading=heading,
                       apparent_wind_angle=-(70.0 + 10.0 * math.sin(0.05 * t)) * DEG)
        out = controller.step(nav, make_guidance(heading_ref=psi_d, set_speed=set_speed,
                                                  speed_ref=min(set_speed, surge)), dt)
        # surge: drive from the commanded attack angle, quadratic drag, a wave-like disturbance
        drive = 9000.0 * min(out.signals["sail_attack"], 0.6) / 0.6
        surge += dt * (drive - 600.0 * surge * surge + 800.0 * math.sin(0.9 * t)) / 26870.0
        # yaw: rudder moment, strong damping (as on the X&J yacht), disturbance
        yaw_rate += dt * (340000.0 * out.rudder - 760000.0 * yaw_rate
                          + 20000.0 * math.sin(1.1 * t)) / 126410.0
        heading = math.remainder(heading + dt * yaw_rate, 2.0 * math.pi)
        lam_u.append(controller.lambda_gu / params.lambda_gu0)
        lam_r.append(controller.lambda_gr / params.lambda_gr0)
    assert all(math.isfinite(x) for x in lam_u + lam_r)
    assert max(lam_u) < 3.0
    settled = [x for k, x in enumerate(lam_u) if k % 5000 >= 2000]   # 200 s after each step
    assert 0.5 < min(settled)
    assert 0.5 < min(lam_r) and max(lam_r) < 3.0


# ------------------------------------------------------------------------------ lift fit (6)
def test_lift_fit_is_continuous_and_invertible_on_the_prestall_branch():
    fit = LiftFit.from_yaml()
    for breakpoint in fit.sail_breakpoints[1:3]:
        assert fit.sail_lift(breakpoint - 1e-9) == pytest.approx(fit.sail_lift(breakpoint + 1e-9),
                                                                abs=1e-6)
    assert fit.sail_lift(-0.3) == -fit.sail_lift(0.3)       # mirrored for the other tack
    controller = PaperController()
    for lift in (0.1, 0.4, 0.8, 1.1, 1.2):
        assert fit.sail_lift(controller._invert_rising(lift)) == pytest.approx(lift, abs=1e-9)


def test_lift_fit_matches_the_plants_tables():
    fit = LiftFit.from_yaml()
    plant = YachtPlant(load_boat())
    errors = [fit.sail_lift(a * DEG) - plant.sail_table.coefficients(a * DEG)[0]
              for a in range(0, 91)]
    assert math.sqrt(sum(e * e for e in errors) / len(errors)) < 0.03
    rudder = [fit.rudder_eps1 * math.sin(-fit.rudder_eps2 * d * DEG)
              - plant.rudder_table.coefficients(-d * DEG)[0] for d in range(-35, 36)]
    assert max(abs(e) for e in rudder) < 0.1


def test_max_drive_trim_matches_the_plant_drive_optimum():
    """The tabulated trim gives at least 94 % of the best drive the plant's table allows."""
    controller = PaperController()
    table = YachtPlant(load_boat()).sail_table
    for awa_deg in range(30, 181, 5):
        awa = awa_deg * DEG

        def drive(attack):
            cl, cd = table.coefficients(attack)
            return cl * math.sin(awa) - cd * math.cos(awa)

        best = max(drive(awa - b * DEG) for b in range(0, min(awa_deg, 90) + 1))
        assert drive(controller.max_drive_attack(awa)) >= 0.94 * best


# ------------------------------------------------------------------------------ plant loops
PLANT = YachtPlant(load_boat())


def _truth_nav(t, state, plant, env, sheet):
    x, y, phi, psi, u, v, p, r = state
    out = plant.outputs(state, sheet, env)
    return NavState(t, x, y, psi, phi, p, r, u, v, math.hypot(u, v), psi,
                    math.atan2(v * math.cos(phi), u), out.apparent_wind_speed,
                    -out.apparent_wind_angle, env.wind_speed,
                    math.remainder(env.wind_toward + math.pi, 2.0 * math.pi))


def sail_leg(controller, seconds, set_speed=4.0, wind_from_deg=0.0, initial_speed=4.0,
             heading_ref=None, state=None, guidance=None):
    """Sail east along y (path angle 90 deg) with the wind abeam; return (log, state, guidance)."""
    env = EnvSample(8.5, math.remainder(wind_from_deg * DEG + math.pi, 2.0 * math.pi))
    if guidance is None:
        guidance = CompositeILOS(GuidanceParams())
        guidance.set_path([(0.0, 0.0), (0.0, 5000.0)])
    guidance.set_speed(set_speed)
    if state is None:
        state = [0.0, 0.0, 0.0, 90.0 * DEG, initial_speed, 0.0, 0.0, 0.0]
    rudder, sail = rudder_servo(), sail_servo({"initial_deg": 30.0})
    log = []
    dt_control, dt_physics = 0.1, 0.05
    for k in range(int(seconds / dt_control)):
        t = k * dt_control
        nav = _truth_nav(t, state, PLANT, env, sail.angle)
        g = guidance.update(nav, dt_control)
        if heading_ref is not None:
            g = dataclasses.replace(g, heading_ref=heading_ref, heading_ref_rate=0.0)
        out = controller.step(nav, g, dt_control)
        for _ in range(2):
            state = PLANT.step(state, rudder.step(out.rudder, dt_physics),
                               sail.step(out.sheet, dt_physics), env, dt_physics)
        log.append((t, state[4], state[3], out))
    return log, state, guidance


def test_positive_rudder_turns_the_plant_to_starboard():
    state = [0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0]
    for _ in range(40):
        state = PLANT.step(state, 5.0 * DEG, 0.0, EnvSample(0.0, 0.0), 0.05)
    assert state[7] > 0.0 and state[3] > 0.0


@pytest.mark.parametrize("offset_deg", [25.0, -25.0])
def test_rudder_inverse_drives_the_heading_error_to_zero(offset_deg):
    controller = PaperController()
    target = (90.0 + offset_deg) * DEG
    first = controller.step(make_nav(heading=90.0 * DEG), make_guidance(heading_ref=target), 0.1)
    assert math.copysign(1.0, first.rudder) == math.copysign(1.0, offset_deg)   # sign, note 5
    controller.reset()
    log, state, _ = sail_leg(controller, 60.0, heading_ref=target)
    errors = [abs(math.remainder(psi - target, 2.0 * math.pi)) for _, _, psi, _ in log[-100:]]
    assert max(errors) < 2.0 * DEG


def test_max_drive_regime_holds_the_set_speed():
    controller = PaperController()
    log, _, _ = sail_leg(controller, 150.0, set_speed=3.5, initial_speed=3.0)
    speeds = [u for t, u, _, _ in log if t >= 100.0]
    assert abs(sum(speeds) / len(speeds) - 3.5) < 0.1


def test_paper_literal_regime_lets_the_boat_slow_down():
    """Note 7: with u_d = u_d0 of (21), alpha_u tracks u, the lift demand collapses, the boat
    slows although the set speed is above its speed; the max_drive regime holds it."""
    literal = PaperController(PaperControllerParams.from_dict({"speed_regime": "paper_literal"}))
    log, _, _ = sail_leg(literal, 120.0, set_speed=4.0, initial_speed=4.0)
    late = [entry for entry in log if entry[0] >= 90.0]
    assert max(u for _, u, _, _ in late) < 2.0
    assert max(out.signals["u_ds"] for _, _, _, out in late) < 0.4     # commanded lift ~ 0
    drive = PaperController()
    log, _, _ = sail_leg(drive, 120.0, set_speed=4.0, initial_speed=4.0)
    assert min(u for t, u, _, _ in log if t >= 90.0) > 3.5


def test_no_windup_when_the_set_speed_is_out_of_reach():
    controller = PaperController()
    log, state, guidance = sail_leg(controller, 150.0, set_speed=8.0, initial_speed=3.0)
    late = [out for t, _, _, out in log if t >= 60.0]
    assert sum(out.signals["sail_sat"] for out in late) > 0.9 * len(late)   # at maximum drive
    integral = [out.signals["speed_integral"] for out in late]
    assert max(abs(x) for x in integral) < 1e-12                            # never integrated
    assert max(out.signals["lambda_gu"] for out in late) < 1.1 * controller.params.lambda_gu0
    # Then a reachable set speed: the saturated phase must leave no memory, i.e. the controller
    # that sailed it responds like a fresh one started from the same boat and guidance state.
    continued, _, _ = sail_leg(controller, 200.0, set_speed=3.0, state=list(state),
                               guidance=copy.deepcopy(guidance))
    fresh, _, _ = sail_leg(PaperController(), 200.0, set_speed=3.0, state=list(state),
                           guidance=copy.deepcopy(guidance))
    # (filter states differ legitimately: ~0.11 m/s; a wound-up integral of 1 m/s gives 0.65)
    assert max(abs(a[1] - b[1]) for a, b in zip(continued, fresh)) < 0.3
    speeds = [u for _, u, _, _ in continued[-400:]]
    assert abs(sum(speeds) / len(speeds) - 3.0) < 0.2


# ------------------------------------------------------------------------------ sheet mapping
def test_sheet_is_the_magnitude_of_the_intended_boom_angle_on_both_tacks():
    for awa_from in (70.0 * DEG, -70.0 * DEG, 150.0 * DEG, -150.0 * DEG):
        controller = PaperController()
        out = controller.step(make_nav(apparent_wind_angle=awa_from), make_guidance(), 0.1)
        assert out.sheet == pytest.approx(abs(out.sail_angle))
        # boom to leeward: delta_s has the sign of alpha_aw = -(anemometer angle)
        assert math.copysign(1.0, out.sail_angle) == math.copysign(1.0, -awa_from)
        assert out.sheet <= abs(awa_from) + 1e-12       # never past the wind (no backing)


def test_sail_can_only_be_eased_from_maximum_drive():
    controller = PaperController()
    awa = 80.0 * DEG
    limit = controller.max_drive_attack(awa)
    attacks = [controller.sail_attack_command(lift, awa)[0] for lift in
               [x * 0.05 for x in range(-10, 60)]]
    assert max(attacks) == pytest.approx(limit)
    assert all(b >= a - 1e-12 for a, b in zip(attacks, attacks[1:]))       # monotone
    assert min(attacks) == 0.0                                               # fully eased: luffs


# ------------------------------------------------------------------------------ parameters
def test_gains_file_holds_overrides_only_and_is_checked(tmp_path):
    # The shipped gains.yaml overrides nothing: loading it gives the declared defaults.
    for cls in (PaperControllerParams, BaselineControllerParams):
        assert cls.from_yaml() == cls()
    gains = tmp_path / "gains.yaml"
    gains.write_text("paper:\n  k_3: 3.0\n  ell_deg: {value: 5, unit: deg, reason: test}\n"
                     "  FDSC_KR: 2\n", encoding="utf-8")
    params = PaperControllerParams.from_yaml(gains)
    assert (params.k_3, params.k_r) == (3.0, 2.0) and params.ell == pytest.approx(5.0 * DEG)
    assert BaselineControllerParams.from_yaml(gains) == BaselineControllerParams()
    for text, message in (("paper:\n  k_4: 1.0\n", "unknown PaperControllerParams key 'k_4'"),
                          ("paper:\n  k_3: 50\n", r"k_3 \(FDSC_K3\) = 50 1/s is outside"),
                          ("paper:\n  k_3: 1\n  FDSC_K3: 2\n", "given twice"),
                          ("gains:\n  k_3: 1\n", "sections paper, baseline")):
        gains.write_text(text, encoding="utf-8")
        with pytest.raises(ValueError, match=message):
            PaperControllerParams.from_yaml(gains)


def test_from_dict_converts_degrees_and_rejects_unknown_keys():
    params = PaperControllerParams.from_dict({"ell_deg": 5, "k_3": 3})
    assert params.ell == pytest.approx(5.0 * DEG) and params.k_3 == 3.0
    with pytest.raises(ValueError):
        PaperControllerParams.from_dict({"k_4": 1.0})
    with pytest.raises(ValueError):
        PaperControllerParams.from_dict({"speed_regime": "fast"})
    with pytest.raises(ValueError):
        BaselineControllerParams.from_dict({"sail_angle_ideal_deg": 120})


def test_every_field_is_declared_once_with_a_valid_default():
    for cls in (PaperControllerParams, BaselineControllerParams):
        declared = tunables(cls)
        # Every field but the lift fit is a tunable; research switches, model constants and the
        # rudder end stop (the core's SERVO_RUD_MAX) have no ground-station name.
        assert set(declared) == {f.name for f in dataclasses.fields(cls)} - {"lift"}
        unnamed = {name for name, meta in declared.items() if meta.name is None}
        assert "rudder_max" in unnamed
        names = [meta.name for meta in declared.values() if meta.name]
        assert len(set(names)) == len(names)
        for meta in declared.values():
            assert meta.name is None or re.fullmatch(r"[A-Z][A-Z0-9_]{0,15}", meta.name)
            if meta.choices is None and not meta.is_bool:
                assert meta.low <= meta.default <= meta.high, meta
    assert {"speed_regime", "fuzzy_enabled", "fuzzy_layout", "online_gains", "mass_surge",
            "inertia_yaw", "sail_gain_nominal", "rudder_gain_nominal"} <= {
        name for name, meta in tunables(PaperControllerParams).items() if meta.name is None}
    with pytest.raises(ValueError):
        PaperControllerParams.from_dict({"k_3": 50.0})            # outside FDSC_K3's range


# ------------------------------------------------------------------------------ baseline
@pytest.mark.parametrize("awa_deg, expected_deg", [(90.0, 65.0), (-40.0, 15.0), (20.0, 0.0),
                                                    (170.0, 90.0), (-120.0, 90.0)])
def test_baseline_sail_trim_is_apparent_wind_minus_25_degrees(awa_deg, expected_deg):
    controller = BaselineController()
    out = controller.step(make_nav(apparent_wind_angle=awa_deg * DEG, heel=5.0 * DEG),
                          make_guidance(), 0.1)
    assert math.degrees(out.sheet) == pytest.approx(expected_deg, abs=1e-9)


def test_baseline_heel_limiter_only_eases_the_sheet():
    controller = BaselineController()
    calm = controller.step(make_nav(apparent_wind_angle=-60.0 * DEG, heel=5.0 * DEG),
                           make_guidance(), 0.1)
    assert math.degrees(calm.sheet) == pytest.approx(35.0)
    sheets = [controller.step(make_nav(apparent_wind_angle=-60.0 * DEG, heel=25.0 * DEG),
                              make_guidance(), 0.1).sheet for _ in range(50)]
    assert all(s > calm.sheet for s in sheets)
    assert all(b >= a for a, b in zip(sheets, sheets[1:]))     # the integrator keeps easing


def test_baseline_steers_toward_the_reference_with_a_limited_integrator():
    controller = BaselineController()
    params = controller.params
    outputs = [controller.step(make_nav(heading=0.0), make_guidance(heading_ref=0.5), 0.1)
               for _ in range(300)]
    assert all(out.rudder > 0.0 for out in outputs[1:])
    assert max(abs(out.rudder) for out in outputs) <= params.rudder_max + 1e-12
    assert abs(controller.steering.integrator) <= params.steer_rate_imax + 1e-12
    # the desired turn rate is slewed at ATC_STR_ACC_MAX and bounded by ATC_STR_RAT_MAX
    rates = [out.signals["desired_rate"] for out in outputs]
    assert max(abs(b - a) for a, b in zip(rates, rates[1:])) <= params.steer_accel_max * 0.1 + 1e-12
    assert max(rates) == pytest.approx(params.steer_rate_max)


def test_baseline_heading_loop_on_the_plant():
    controller = BaselineController()
    target = 120.0 * DEG
    log, _, _ = sail_leg(controller, 80.0, heading_ref=target)
    errors = [abs(math.remainder(psi - target, 2.0 * math.pi)) for _, _, psi, _ in log[-100:]]
    assert max(errors) < 2.0 * DEG


# ------------------------------------------------------------------------------ shared parameters
def test_k_x_and_the_cones_come_from_the_guidance_parameters():
    names, fields = set(PAPER_PARAMETER_NAMES), set(PAPER_PARAMETER_NAMES.values())
    assert not names & {"FDSC_KX", "FDSC_NOGO_DEG", "FDSC_DRUN_DEG"}
    assert not fields & {"k_x", "theta_max", "vartheta_max"}
    with pytest.raises(ValueError):
        PaperControllerParams.from_dict({"k_x": 0.5})
    # alpha_u = (-k_x x_e + u_d* + integral)/cos(psi_rsat) with the guidance's k_x (Eq. 32)
    nav, guidance = make_nav(), make_guidance(along_track_error=2.0)
    for k_x in (0.1, 0.4):
        shared = GuidanceParams(along_track_gain=k_x)
        controller = PaperController(guidance_params=shared)
        out = controller.step(nav, guidance, 0.1)
        assert out.signals["alpha_u"] == pytest.approx(4.0 - k_x * 2.0, abs=1e-12)
    # (31) with the guidance's cones: beta_ws kept out of a 60 deg no-go cone
    controller = PaperController(guidance_params=GuidanceParams(no_go_angle=60 * DEG))
    out = controller.step(make_nav(apparent_wind_angle=-50 * DEG), make_guidance(), 0.1)
    assert out.signals["beta_ws"] == pytest.approx(60 * DEG)
    assert PaperController().guidance_params == GuidanceParams()


def test_sail_is_at_maximum_drive_well_below_the_set_speed():
    # drive_deficit_full: from half of it to all of it the lift demand blends up to the fit's
    # peak (maximum drive, flagged saturated).
    controller = PaperController()
    full = controller.params.drive_deficit_full
    awa = -90 * DEG
    demands = []
    for deficit in (0.0, 0.5 * full, 0.75 * full, full, 2.0 * full):
        controller.reset()
        out = controller.step(make_nav(surge=4.0 - deficit, sway=0.0, sideslip=0.0,
                                       apparent_wind_angle=awa),
                              make_guidance(set_speed=4.0), 0.1)
        demands.append(out.signals["u_ds"])
        if deficit >= full:
            assert out.signals["sail_sat"] == 1.0
            assert out.signals["sail_attack"] == pytest.approx(
                controller.max_drive_attack(abs(awa)))
    assert all(b >= a for a, b in zip(demands, demands[1:]))


# ------------------------------------------------------------------ (30) online, (42) tracking
def _crosswind_lambda_against_the_plant(wind_speed, seed=4, t_window=(100.0, 300.0)):
    """Closed loop on a beam-reach leg: per control step, the controller's lambda_gu and the
    plant's own 1/g_u of Eq. (30) at the TRUE apparent wind (the boat file's air density and sail
    area, the simulator's apparent wind speed and angle at the sail)."""
    from autopilot.core import AutopilotCore, CoreConfig
    from sitl.simulation import Simulation
    from tools.run import deliver, quantised_command
    from tools.scenario import load_scenario

    sc = load_scenario(os.path.join(MISSIONS, "paper_comparative_crosswind.yaml"), {
        "environment": {"wind": {"speed_mps": wind_speed, "from_deg": 296.57, "gusts": True},
                        "waves": {"enabled": True, "sea_state": 3}},
        "simulation": {"max_time_s": t_window[1]}})
    sim = Simulation(sc.initial_state, sc.home_lat_deg, sc.home_lon_deg, sc.environment,
                     sc.sensors, sc.actuators, seed=seed, physics_dt=sc.physics_dt_s)
    core = AutopilotCore(CoreConfig(sc.home_lat_deg, sc.home_lon_deg, controller="paper"))
    core.set_mission([(n, e, sc.acceptance_radius_m) for n, e in sc.waypoints], sc.set_speed_mps)
    half_rho_area = 0.5 * sim.params.air_density * sim.params.sail_area
    ratios, estimates, truths = [], [], []
    step = 0
    while sim.time_s <= t_window[1]:
        t = sim.time_s
        for m in sim.sample():
            deliver(core, m)
        if step % 2 == 0:
            out = core.step(t).output
            sim.command(*quantised_command(out, t))
            if t >= t_window[0]:
                o = sim.outputs
                g_true = half_rho_area * o.apparent_wind_speed ** 2 * abs(
                    math.sin(o.apparent_wind_angle))
                lam = core.controller.lambda_gu
                ratios.append(lam * g_true)
                estimates.append(lam)
                truths.append(1.0 / g_true)
        sim.advance()
        step += 1
    med = lambda v: sorted(v)[len(v) // 2]      # noqa: E731
    return med(ratios), med(estimates), med(truths)


def test_adaptive_gain_tracks_the_plants_inverse_sail_gain_from_6_to_14_mps():
    # lambda_gu estimates 1/g_u (42); anchored on (30) evaluated online it follows the plant's
    # value as the wind changes (the first version adapted from a constant, and in 12 m/s the
    # estimate rose to 1.0-1.7 of its start while the true 1/g_u fell to 0.55 of it).
    results = {w: _crosswind_lambda_against_the_plant(w) for w in (6.0, 10.0, 14.0)}
    for w, (ratio, _, _) in results.items():
        assert 0.7 <= ratio <= 1.4, (w, ratio)
    # The estimate falls with the wind as the truth does (loop gain held from 6 to 14 m/s).
    est_6, est_14 = results[6.0][1], results[14.0][1]
    true_6, true_14 = results[6.0][2], results[14.0][2]
    assert est_14 < 0.6 * est_6
    assert (est_14 / est_6) == pytest.approx(true_14 / true_6, rel=0.3)


def test_paper_controller_eases_ahead_of_a_bear_away_only_near_the_heel_limit():
    # Close-hauled on port (true wind from -50 deg, apparent -30 deg), asked to bear away 20 deg:
    # near SAIL_HEEL_MAX (18 deg of heel against 20) the boom is set 20 deg further out at once;
    # upright (5 deg) or asked to luff up, the sheet is the same as holding the course.
    def sheet(heel_deg, heading_ref_deg):
        c = PaperController()
        nav = make_nav(apparent_wind_angle=-30.0 * DEG, true_wind_from=-50.0 * DEG,
                       heel=heel_deg * DEG)
        return c.step(nav, make_guidance(heading_ref=heading_ref_deg * DEG), 0.1).sheet

    assert sheet(18.0, 20.0) - sheet(18.0, 0.0) == pytest.approx(20.0 * DEG, abs=1e-9)
    assert sheet(18.0, 60.0) - sheet(18.0, 0.0) == pytest.approx(30.0 * DEG, abs=1e-9)  # at most
    assert sheet(5.0, 20.0) == pytest.approx(sheet(5.0, 0.0), abs=1e-12)
    assert sheet(18.0, -10.0) == pytest.approx(sheet(18.0, 0.0), abs=1e-12)   # luffing up


def test_sail_is_trimmed_for_the_apparent_wind_without_the_rolls_share():
    """The vane's wind carries the rig's roll velocity, p times the height (the model's + p z_s
    of (18)): the boom is set for the wind without it, so it does not sheet in as the boat rolls
    to leeward; with FDSC_AWA_ROLL_H 0 it follows the vane."""
    height = PaperControllerParams().awa_roll_height
    aws, awa_still = 12.0, -35.0 * DEG          # close-hauled, wind from port (vane convention)
    alpha_still = -awa_still                    # model convention, > 0 from port
    for roll_rate in (0.25, -0.25):
        # The vane's reading with the roll: + p z_s = - p h in the model's lateral component.
        lateral = aws * math.sin(alpha_still) - roll_rate * height
        along = aws * math.cos(alpha_still)
        awa_vane = -math.atan2(lateral, along)
        aws_vane = math.hypot(lateral, along)
        nav = dict(apparent_wind_angle=awa_vane, apparent_wind_speed=aws_vane,
                   roll_rate=roll_rate, true_wind_from=-50.0 * DEG)
        # fuzzy basis off: the roll rate then enters the step only through the sail's wind
        for h, expect in ((height, alpha_still), (0.0, -awa_vane)):
            params = dataclasses.replace(PaperControllerParams(), awa_roll_height=h,
                                         fuzzy_enabled=False)
            out = PaperController(params).step(make_nav(**nav), make_guidance(), 0.1)
            attack = out.signals["sail_attack"]
            assert out.sheet + attack == pytest.approx(abs(expect), abs=1e-9)
        assert abs(abs(awa_vane) - abs(awa_still)) > 5.0 * DEG     # the share is not small


def test_rudder_uses_the_servos_full_range_only_while_bearing_away_slowly_or_in_irons():
    """(41)'s bound (26.5 deg, the rudder's maximum lift for water along the hull) holds when
    sailing and building speed; bearing away slowly (the seamanship's partial sheet ease, outside
    a recovery) or in irons, a saturated yaw demand gets the servo's full range: at 1 m/s the
    stern's own swing (r |x_r|) takes 20-30 deg off the rudder's angle of attack
    (docs/seamanship.md#bearing-away-slowly)."""
    params = PaperControllerParams()
    bound = math.pi / (2.0 * params.lift.rudder_eps2)
    assert bound < params.rudder_max
    for ease, recovery, expect in ((0.0, "sailing", bound), (0.5, "sailing", params.rudder_max),
                                   (0.5, "building", bound),
                                   (1.0, "irons", params.rudder_max), (0.0, "building", bound)):
        for sign in (1.0, -1.0):                # bearing away to starboard, and mirrored
            nav = make_nav(surge=1.0, sway=0.0, sog=1.0, heading=0.0,
                           apparent_wind_angle=-sign * 10.0 * DEG, apparent_wind_speed=9.0,
                           true_wind_from=0.0)
            guidance = make_guidance(heading_ref=sign * 80.0 * DEG, sail_ease=ease,
                                     recovery=recovery)
            out = PaperController().step(nav, guidance, 0.1)
            assert out.rudder == pytest.approx(sign * expect, abs=1e-9), (ease, recovery, sign)
