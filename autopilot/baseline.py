"""Baseline controller that sails the way ArduPilot Rover does, for side-by-side comparison.

Learnt from the logic of ArduPilot's ``Rover/sailboat.cpp`` and ``AR_AttitudeControl`` (read, not
copied), scaled to the 25.9 t Xiao & Jouffroy yacht:

Sail (``Sailboat::get_throttle_and_mainsail_out``): the sheet is set to the apparent wind angle
minus the ideal angle of attack, ``sheet = clip(|awa| - SAIL_ANGLE_IDEAL, SAIL_ANGLE_MIN,
SAIL_ANGLE_MAX)``, mapped linearly to 0..100 % of the sheet range, plus the output of the heel
controller (``get_sail_out_from_heel``): a PID on ``SAIL_HEEL_MAX - |heel|`` whose P and I parts are
kept <= 0 (it only eases the sheet, never pulls it in), as a percentage of the range. There is no
speed regulation: Rover sails as fast as the trim allows.

Rudder (``get_turn_rate_from_heading`` + ``get_steering_out_rate``): heading error -> desired turn
rate ``ATC_STR_ANG_P * error`` limited to ``ATC_STR_RAT_MAX`` and slewed at ``ATC_STR_ACC_MAX``;
then a rate PID with feed-forward, ``out = FF r_d + P (r_d - r) + I + D``, normalised to [-1, 1] of
the rudder range, the integrator limited to ``ATC_STR_RAT_IMAX`` and not integrated further while the
output is saturated in the same direction. ArduPilot's steering output is positive to the right,
like this project's rudder (positive turns to starboard).

The tacking logic (no-go angle 45 deg, tack at a cross-track error of 10 m) is in
``autopilot.guidance.BaselineGuidance``; this module only follows its heading reference.

"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from autopilot.gains_io import build_params, load_section
from autopilot.guidance import GuidanceParams
from autopilot.tunable import check, parameter_names, tunable
from autopilot.types import ControlOutput, GuidanceOutput, NavState

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class BaselineControllerParams:
    """ArduPilot-style parameters of :class:`BaselineController`. SI units inside (rad, rad/s).

    Each field is a ``tunable``, its ground-station name ArduPilot's own where the meaning is the
    same; sail trim and heel limiter at ArduPilot's defaults, the steering chosen for this yacht
    (reasons in ``docs/controller.md#gains``).
    """

    # --- sail trim (Sailboat parameters, ArduPilot defaults)
    sail_angle_min: float = tunable(0.0, "deg", 0.0, 90.0, name="SAIL_ANGLE_MIN",
                                    doc="sheet with the sail fully in (ArduPilot default)")
    sail_angle_max: float = tunable(90.0, "deg", 0.0, 90.0, name="SAIL_ANGLE_MAX",
                                    doc="sheet fully eased: the sail servo's range (ArduPilot default)")
    sail_angle_ideal: float = tunable(
        25.0, "deg", 0.0, 90.0, name="SAIL_ANGLE_IDEAL",
        doc="ideal angle of attack: sheet = |awa| - this (ArduPilot default)")
    # --- heel limiter (SAIL_HEEL_MAX and ATC_SAIL_*; ArduPilot defaults)
    heel_control: bool = tunable(True, "bool", name="SAIL_HEEL_CTRL",
                                 doc="run the heel limiter (ArduPilot always does when sailing)")
    heel_p: float = tunable(1.0, "1/rad", 0.0, 10.0, name="ATC_SAIL_P",
                            doc="heel limiter P: fraction of the sheet range per rad over the limit")
    heel_i: float = tunable(0.1, "1/(rad s)", 0.0, 10.0, name="ATC_SAIL_I", doc="heel limiter I")
    heel_d: float = tunable(0.0, "s/rad", 0.0, 10.0, name="ATC_SAIL_D", doc="heel limiter D")
    heel_imax: float = tunable(1.0, "-", 0.0, 1.0, name="ATC_SAIL_IMAX",
                               doc="heel limiter integrator bound, fraction of the sheet range")
    # --- steering (ATC_STR_*), chosen for this yacht
    steer_angle_p: float = tunable(0.5, "1/s", 0.01, 10.0, name="ATC_STR_ANG_P",
                                   doc="heading error -> desired turn rate")
    steer_rate_max: float = tunable(
        10.0, "deg/s", 0.5, 60.0, name="ATC_STR_RAT_MAX",
        doc="desired turn rate bound; slower, the yacht lost its way in tacks")
    steer_accel_max: float = tunable(5.0, "deg/s/s", 0.0, 600.0, name="ATC_STR_ACC_MAX",
                                     doc="slew limit of the desired turn rate; 0 = none")
    steer_rate_ff: float = tunable(3.0, "s/rad", 0.0, 50.0, name="ATC_STR_RAT_FF",
                                   doc="turn-rate feed-forward, normalised output per rad/s")
    steer_rate_p: float = tunable(3.0, "s/rad", 0.0, 50.0, name="ATC_STR_RAT_P", doc="turn-rate P")
    steer_rate_i: float = tunable(2.0, "1/rad", 0.0, 50.0, name="ATC_STR_RAT_I",
                                  doc="turn-rate I: removes the weather-helm offset")
    steer_rate_imax: float = tunable(0.3, "-", 0.0, 1.0, name="ATC_STR_RAT_IMAX",
                                     doc="turn-rate integrator bound, fraction of the rudder range")
    steer_rate_d: float = tunable(0.0, "s^2/rad", 0.0, 10.0, name="ATC_STR_RAT_D",
                                  doc="turn-rate D")
    rudder_max: float = tunable(
        35.0, "deg", 1.0, 90.0,
        doc="rudder end stop (output 1.0); the core passes its one rudder limit SERVO_RUD_MAX in")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | None) -> "BaselineControllerParams":
        """Build from overrides (field names, ``<angle field>_deg``, ground-station names).
        Unknown keys raise."""
        return build_params(cls, values or {})

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "BaselineControllerParams":
        """The defaults with the ``baseline`` overrides of a gains file (default
        ``autopilot/gains.yaml``, which holds none)."""
        return cls.from_dict(load_section(path, "baseline"))

    def validate(self) -> None:
        """Raise ``ValueError`` when a value breaks its declaration."""
        check(self)
        if self.sail_angle_min >= self.sail_angle_max:
            raise ValueError("sail_angle_min must be below sail_angle_max")


#: Ground-station name -> field name of the baseline controller's vehicle parameters.
BASELINE_PARAMETER_NAMES: dict = parameter_names(BaselineControllerParams)


class _HeadingRateSteering:
    """Heading -> rate-limited turn rate -> rate PID -> rudder, as ArduPilot's AR_AttitudeControl."""

    def __init__(self, params: BaselineControllerParams):
        self.params = params
        self.reset()

    def reset(self) -> None:
        self.desired_rate = None   # slewed desired turn rate, rad/s
        self.integrator = 0.0      # normalised output units
        self.last_error = None     # rate error of the last step, rad/s (for D)
        self.limit_positive = False
        self.limit_negative = False

    def step(self, heading: float, heading_ref: float, yaw_rate: float, dt: float) -> tuple:
        """Return (rudder rad, desired rate rad/s, heading error rad, normalised output)."""
        p = self.params
        heading_error = math.remainder(heading_ref - heading, _TWO_PI)
        target = p.steer_angle_p * heading_error
        if target > p.steer_rate_max:
            target = p.steer_rate_max
        elif target < -p.steer_rate_max:
            target = -p.steer_rate_max
        if self.desired_rate is None:
            self.desired_rate = yaw_rate
        if p.steer_accel_max > 0.0:
            change = p.steer_accel_max * dt
            delta = target - self.desired_rate
            if delta > change:
                delta = change
            elif delta < -change:
                delta = -change
            self.desired_rate += delta
        else:
            self.desired_rate = target
        rate_error = self.desired_rate - yaw_rate
        # Integrate unless the output is saturated in the direction the error pushes it.
        if not ((rate_error > 0.0 and self.limit_positive) or (rate_error < 0.0 and self.limit_negative)):
            self.integrator += p.steer_rate_i * rate_error * dt
        imax = p.steer_rate_imax
        if self.integrator > imax:
            self.integrator = imax
        elif self.integrator < -imax:
            self.integrator = -imax
        derivative = 0.0 if self.last_error is None else (rate_error - self.last_error) / dt
        self.last_error = rate_error
        output = (p.steer_rate_ff * self.desired_rate + p.steer_rate_p * rate_error
                  + self.integrator + p.steer_rate_d * derivative)
        self.limit_positive = output >= 1.0
        self.limit_negative = output <= -1.0
        if output > 1.0:
            output = 1.0
        elif output < -1.0:
            output = -1.0
        return output * p.rudder_max, self.desired_rate, heading_error, output


class BaselineController:
    """ArduPilot-Rover-style sail trim and heading control (see the module docstring).

    Parameters
    ----------
    params : BaselineControllerParams, optional
        Default ``BaselineControllerParams()``, the declared defaults.
    """

    #: Note 12: ArduPilot's sail trim does not regulate speed, so MAS (Eq. 53) is taken about the
    #: run's mean speed for this controller.
    REGULATES_SPEED = False

    def __init__(self, params: BaselineControllerParams | None = None, guidance_params=None):
        self.params = params or BaselineControllerParams()
        self.params.validate()
        # SAIL_HEEL_MAX is shared by both controllers and owned by the guidance's parameters
        # (autopilot.guidance.GuidanceParams.heel_max), as the no-go angle is.
        if guidance_params is None:
            guidance_params = GuidanceParams()
        self.heel_max = guidance_params.heel_max
        self.steering = _HeadingRateSteering(self.params)
        self.reset()

    def reset(self) -> None:
        """Clear the integrators and filters."""
        self.steering.reset()
        self.heel_integrator = 0.0     # fraction of the sheet range, <= 0
        self.last_heel_error = None
        self._last_output = ControlOutput(0.0, self.params.sail_angle_max, 0.0, {})

    def sail_trim(self, apparent_wind_angle: float, heel: float, dt: float) -> tuple:
        """Sheet from the apparent wind (SAIL_ANGLE_IDEAL rule) plus the heel limiter.

        Parameters
        ----------
        apparent_wind_angle : float
            Anemometer angle (from, bow-relative, + starboard), rad.
        heel : float
            Heel angle, rad.
        dt : float
            Step, s.

        Returns
        -------
        (sheet, base_fraction, heel_fraction) : tuple of float
            Sheet command (rad), the trim rule's fraction of the range and the heel controller's
            added fraction (>= 0, easing only).
        """
        p = self.params
        magnitude = abs(math.remainder(apparent_wind_angle, _TWO_PI))
        angle = magnitude - p.sail_angle_ideal
        if angle < p.sail_angle_min:
            angle = p.sail_angle_min
        elif angle > p.sail_angle_max:
            angle = p.sail_angle_max
        span = p.sail_angle_max - p.sail_angle_min
        base = (angle - p.sail_angle_min) / span
        offset = 0.0
        if p.heel_control:
            # PID on (heel_max - |heel|): P and I kept <= 0, output negated -> only eases.
            error = self.heel_max - abs(heel)
            self.heel_integrator += p.heel_i * error * dt
            if self.heel_integrator > 0.0:
                self.heel_integrator = 0.0
            elif self.heel_integrator < -p.heel_imax:
                self.heel_integrator = -p.heel_imax
            proportional = p.heel_p * error
            if proportional > 0.0:
                proportional = 0.0
            derivative = 0.0 if self.last_heel_error is None else (error - self.last_heel_error) / dt
            self.last_heel_error = error
            offset = -(proportional + self.heel_integrator + p.heel_d * derivative)
            if offset < 0.0:
                offset = 0.0
        fraction = base + offset
        if fraction > 1.0:
            fraction = 1.0
        elif fraction < 0.0:
            fraction = 0.0
        return p.sail_angle_min + fraction * span, base, offset

    def step(self, nav: NavState, guidance: GuidanceOutput, dt: float) -> ControlOutput:
        """One control period.

        Parameters
        ----------
        nav : NavState
        guidance : GuidanceOutput
            Only ``heading_ref`` and ``sail_ease`` are used.
        dt : float
            Control period, s (values <= 0 are treated as 1 ms).

        Returns
        -------
        ControlOutput
            Rudder (rad), sheet (rad), the boom angle the sheet gives (rad, + to starboard).
        """
        values = (nav.heading, nav.yaw_rate, nav.heel, nav.apparent_wind_angle,
                  guidance.heading_ref, dt)
        if not all(math.isfinite(x) for x in values):
            last = self._last_output
            return ControlOutput(last.rudder, last.sheet, last.sail_angle,
                                 dict(last.signals, nonfinite_input=1.0))
        if dt <= 0.0:
            dt = 1e-3
        rudder, desired_rate, heading_error, steer = self.steering.step(
            nav.heading, guidance.heading_ref, nav.yaw_rate, dt)
        sheet, base, heel_offset = self.sail_trim(nav.apparent_wind_angle, nav.heel, dt)
        ease = guidance.sail_ease
        if ease >= 1.0:
            # Seamanship (irons, autopilot.seamanship): the sheet fully eased.
            sheet = self.params.sail_angle_max
        elif ease > 0.0:
            # Seamanship (bearing away slowly): the boom a fraction of the way to the wind, that
            # fraction of the attack angle gone.
            wind_angle = abs(math.remainder(nav.apparent_wind_angle, _TWO_PI))
            if sheet < wind_angle:
                sheet += ease * (wind_angle - sheet)
        alpha_aw = -math.remainder(nav.apparent_wind_angle, _TWO_PI)   # model convention
        boom = min(sheet, abs(alpha_aw))
        sail_angle = boom if alpha_aw >= 0.0 else -boom
        signals = {"desired_rate": desired_rate, "psi_e": -heading_error, "steer_out": steer,
                   "steer_i": self.steering.integrator, "sail_base": base,
                   "heel_offset": heel_offset}
        out = ControlOutput(rudder, sheet, sail_angle, signals)
        self._last_output = out
        return out
