"""Tests of sitl.actuators: servo lag, rate and range limits, command validation, factories."""
from __future__ import annotations

import math

import pytest

from sitl.actuators import (RUDDER_DEFAULTS, SAIL_DEFAULTS, Servo, ServoConfig, rudder_servo,
                            sail_servo)

DEG = math.pi / 180.0


def run_servo(servo: Servo, command: float, dt: float, duration: float) -> list[float]:
    """Angles after each step while holding ``command`` for ``duration`` seconds."""
    steps = round(duration / dt)
    return [servo.step(command, dt) for _ in range(steps)]


def test_step_response_reaches_63_percent_at_the_time_constant():
    # Small step: the largest slope, step / tau = 0.2 rad/s, stays under the 1 rad/s rate limit.
    tau, step = 0.5, 0.1
    servo = Servo(time_constant=tau, rate_limit=1.0, min_angle=-1.0, max_angle=1.0)
    angles = run_servo(servo, step, dt=0.001, duration=tau)
    assert angles[-1] == pytest.approx(step * (1.0 - math.exp(-1.0)), rel=1e-9)
    assert angles[-1] / step == pytest.approx(0.632, abs=0.001)


@pytest.mark.parametrize("dt", [0.001, 0.05, 0.1, 0.25])
def test_lag_is_discretised_exactly_for_any_step(dt):
    tau, step = 0.5, 0.1
    servo = Servo(time_constant=tau, rate_limit=math.inf, min_angle=-1.0, max_angle=1.0)
    angles = run_servo(servo, step, dt=dt, duration=1.0)
    for k, angle in enumerate(angles, start=1):
        assert angle == pytest.approx(step * (1.0 - math.exp(-k * dt / tau)), rel=1e-12)


def test_rate_limit_gives_a_ramp_at_the_configured_slope():
    servo = rudder_servo()  # 0.3 s, 15 deg/s, +-35 deg
    dt = 0.01
    angles = run_servo(servo, 30.0 * DEG, dt=dt, duration=4.0)
    # The lag alone would move (30 deg - angle) (1 - exp(-dt/tau)) per step, more than the
    # 0.15 deg allowed while the remaining error exceeds 4.6 deg: a pure ramp until ~25.4 deg.
    assert angles[99] == pytest.approx(15.0 * DEG, abs=1e-12)   # t = 1.0 s
    slope = (angles[119] - angles[19]) / 1.0                    # t = 0.2 .. 1.2 s
    assert slope == pytest.approx(15.0 * DEG, rel=1e-9)
    # After the ramp the lag takes over: the remaining error decays by exp(-dt/tau) per step.
    ramp_end = next(k for k in range(1, len(angles))
                    if angles[k] - angles[k - 1] < 15.0 * DEG * dt - 1e-12)
    error_now = 30.0 * DEG - angles[ramp_end + 5]
    error_next = 30.0 * DEG - angles[ramp_end + 6]
    assert error_next / error_now == pytest.approx(math.exp(-dt / 0.3), rel=1e-9)
    assert angles[-1] == pytest.approx(30.0 * DEG, abs=0.05 * DEG)


def test_negative_step_mirrors_positive_step():
    up, down = rudder_servo(), rudder_servo()
    for _ in range(200):
        assert down.step(-20.0 * DEG, 0.02) == -up.step(20.0 * DEG, 0.02)


def test_commands_are_clipped_to_the_range():
    rudder = rudder_servo()
    angles = run_servo(rudder, 90.0 * DEG, dt=0.05, duration=10.0)
    assert rudder.command == pytest.approx(35.0 * DEG)
    assert max(angles) <= 35.0 * DEG
    assert angles[-1] == pytest.approx(35.0 * DEG, abs=1e-6)
    sail = sail_servo({"initial_deg": 0.0})   # (the default starts fully eased, 90 deg)
    sail.step(-10.0 * DEG, 0.05)
    assert sail.command == 0.0 and sail.angle == 0.0
    sail_angles = run_servo(sail, 120.0 * DEG, dt=0.05, duration=30.0)
    assert sail.command == pytest.approx(90.0 * DEG)
    assert max(sail_angles) <= 90.0 * DEG


def test_initial_angle_is_clipped():
    servo = Servo(0.3, 1.0, -0.5, 0.5, initial=2.0)
    assert servo.angle == 0.5 and servo.command == 0.5


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_is_ignored_and_counted(bad):
    servo = rudder_servo()
    reference = rudder_servo()
    servo.step(10.0 * DEG, 0.05)
    reference.step(10.0 * DEG, 0.05)
    for _ in range(3):
        angle = servo.step(bad, 0.05)
        assert angle == reference.step(10.0 * DEG, 0.05)  # keeps moving toward the last command
    assert servo.command == pytest.approx(10.0 * DEG)
    assert servo.rejected_commands == 3
    assert math.isfinite(servo.angle)


def test_zero_step_updates_the_command_only():
    servo = Servo(0.0, math.inf, -1.0, 1.0)
    assert servo.step(0.7, 0.0) == 0.0
    assert servo.command == 0.7
    assert servo.step(0.7, 0.1) == 0.7  # tau = 0 and no rate limit: follows at once


def test_zero_time_constant_is_a_pure_rate_limiter():
    servo = Servo(time_constant=0.0, rate_limit=0.5, min_angle=-1.0, max_angle=1.0)
    angles = run_servo(servo, 0.3, dt=0.1, duration=1.0)
    assert angles[:6] == pytest.approx([0.05, 0.1, 0.15, 0.2, 0.25, 0.3], abs=1e-12)
    assert angles[-1] == pytest.approx(0.3, abs=1e-12)


def test_invalid_arguments_raise():
    with pytest.raises(ValueError):
        Servo(-0.1, 1.0, -1.0, 1.0)
    with pytest.raises(ValueError):
        Servo(0.1, 0.0, -1.0, 1.0)
    with pytest.raises(ValueError):
        Servo(0.1, 1.0, 1.0, -1.0)
    with pytest.raises(ValueError):
        Servo(0.1, 1.0, -1.0, 1.0).step(0.0, -0.01)
    with pytest.raises(ValueError):
        Servo(0.1, 1.0, -1.0, 1.0).step(0.0, math.nan)


def test_factory_defaults():
    rudder = rudder_servo()
    assert (rudder.time_constant, rudder.rate_limit) == pytest.approx((0.3, 15.0 * DEG))
    assert (rudder.min_angle, rudder.max_angle) == pytest.approx((-35.0 * DEG, 35.0 * DEG))
    sail = sail_servo()
    assert (sail.time_constant, sail.rate_limit) == pytest.approx((1.0, 10.0 * DEG))
    assert (sail.min_angle, sail.max_angle) == pytest.approx((0.0, 90.0 * DEG))
    assert RUDDER_DEFAULTS.max_angle_deg == 35.0 and SAIL_DEFAULTS.max_angle_deg == 90.0


def test_factory_overrides_and_unknown_keys():
    rudder = rudder_servo({"time_constant_s": 0.5, "rate_limit_dps": 5.0, "max_angle_deg": 30.0})
    assert rudder.time_constant == 0.5
    assert rudder.rate_limit == pytest.approx(5.0 * DEG)
    assert rudder.max_angle == pytest.approx(30.0 * DEG)
    assert rudder.min_angle == pytest.approx(-35.0 * DEG)
    with pytest.raises(ValueError, match="rate_limit_deg"):
        rudder_servo({"rate_limit_deg": 5.0})
    with pytest.raises(ValueError):
        sail_servo({"min_angle_deg": 50.0, "max_angle_deg": 40.0})
    with pytest.raises(ValueError):
        rudder_servo({"time_constant_s": -1.0})
    with pytest.raises(TypeError):
        ServoConfig.from_dict([("time_constant_s", 1.0)], RUDDER_DEFAULTS)
