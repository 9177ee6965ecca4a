"""Rudder and sail actuators: first-order servo lag with rate and range limits.

The paper (Zhang et al., Sect. 5.2) shows the commanded inputs delta_r, delta_s next to the actual
ones delta_ra, delta_sa after "the servo system", without giving the servo model; paper-notes note
14 lists the servo time constants and rates among the values we must choose. This module models
each actuator as

    d(angle)/dt = (command - angle) / time_constant,   |d(angle)/dt| <= rate_limit,
    min_angle <= angle <= max_angle,

which is the usual model of a position-controlled drive (a first-order closed position loop whose
motor saturates in speed). One step of length ``dt`` is computed as

1. clip the command to [min_angle, max_angle] (the drive's end stops);
2. advance the first-order lag EXACTLY (zero-order-hold solution, valid for any dt, no explicit
   Euler):  lagged = command + (angle - command) * exp(-dt / time_constant);
3. clip the change to the rate limit:  |lagged - angle| <= rate_limit * dt;
4. clip the result to the range (a no-op for a clipped command, kept against round-off).

Splitting the rate limit from the lag this way is exact in both limits (rate limit far away: pure
first-order response; rate limit binding: a ramp at exactly ``rate_limit``) and is within one
step of the continuous saturated system in between.

Angles are in radians inside the code; the factory functions take a configuration dictionary
in human units (keys ending ``_deg``, ``_dps``, ``_s``), as in the YAML files.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping


class Servo:
    """A position servo: first-order lag toward the command, with rate and range limits.

    Parameters
    ----------
    time_constant : float
        First-order lag time constant, s. Range [0, inf); 0 gives a pure rate-limited drive.
    rate_limit : float
        Maximum angular speed of the output, rad/s. Range (0, inf]; ``math.inf`` disables it.
    min_angle, max_angle : float
        End stops of the output, rad, ``min_angle < max_angle``.
    initial : float, optional
        Initial output angle and initial command, rad (clipped to the range). Default 0.0.

    Attributes
    ----------
    command : float
        The last accepted command after range clipping, rad.
    angle : float
        The actual output angle, rad.
    rejected_commands : int
        How many non-finite commands (NaN, +-inf) were ignored. A rejected command leaves the
        previous good command in force, so the servo keeps moving toward it.
    """

    __slots__ = ("time_constant", "rate_limit", "min_angle", "max_angle", "command", "angle",
                 "rejected_commands", "_cached_dt", "_cached_gain", "_cached_max_change")

    def __init__(self, time_constant: float, rate_limit: float, min_angle: float,
                 max_angle: float, initial: float = 0.0) -> None:
        if not (math.isfinite(time_constant) and time_constant >= 0.0):
            raise ValueError(f"time_constant must be finite and >= 0 s, got {time_constant!r}")
        if not (rate_limit > 0.0):  # also rejects NaN
            raise ValueError(f"rate_limit must be > 0 rad/s (inf allowed), got {rate_limit!r}")
        if not (math.isfinite(min_angle) and math.isfinite(max_angle) and min_angle < max_angle):
            raise ValueError(f"need finite min_angle < max_angle, got {min_angle!r}, {max_angle!r}")
        if not math.isfinite(initial):
            raise ValueError(f"initial angle must be finite, got {initial!r}")
        self.time_constant = float(time_constant)
        self.rate_limit = float(rate_limit)
        self.min_angle = float(min_angle)
        self.max_angle = float(max_angle)
        start = min(max(float(initial), self.min_angle), self.max_angle)
        self.command = start
        self.angle = start
        self.rejected_commands = 0
        # 1 - exp(-dt/tau) and rate_limit*dt for the last dt seen: the physics step is fixed, so
        # the exponential is evaluated once per run rather than once per step.
        self._cached_dt = -1.0
        self._cached_gain = 1.0
        self._cached_max_change = 0.0

    def step(self, command: float, dt: float) -> float:
        """Accept a command and advance the output by ``dt``.

        Parameters
        ----------
        command : float
            Commanded angle, rad. Clipped to [min_angle, max_angle]; a non-finite value is
            ignored (the previous command stays in force) and counted in ``rejected_commands``.
        dt : float
            Time step, s, finite and >= 0 (0 only updates the command).

        Returns
        -------
        float
            The new actual angle, rad.
        """
        if command - command == 0.0:  # finite (NaN and +-inf give NaN here); cheaper than isfinite
            if command < self.min_angle:
                command = self.min_angle
            elif command > self.max_angle:
                command = self.max_angle
            self.command = command
        else:
            self.rejected_commands += 1
            command = self.command
        if dt != self._cached_dt:
            if not (dt >= 0.0 and math.isfinite(dt)):
                raise ValueError(f"dt must be finite and >= 0 s, got {dt!r}")
            self._cached_dt = dt
            # Exact zero-order-hold solution of the first-order lag over dt (step 2 above):
            # lagged - angle = (command - angle) * (1 - exp(-dt/tau)); expm1 keeps it accurate
            # when dt << tau.
            self._cached_gain = (-math.expm1(-dt / self.time_constant)
                                 if self.time_constant > 0.0 else 1.0)
            # dt = 0 moves nothing (and avoids inf * 0 with an unlimited rate).
            self._cached_max_change = self.rate_limit * dt if dt > 0.0 else 0.0
        angle = self.angle
        change = (command - angle) * self._cached_gain  # lagged - angle (step 2)
        max_change = self._cached_max_change
        if change > max_change:  # rate limit (step 3)
            change = max_change
        elif change < -max_change:
            change = -max_change
        angle += change
        if angle < self.min_angle:  # range (step 4)
            angle = self.min_angle
        elif angle > self.max_angle:
            angle = self.max_angle
        self.angle = angle
        return angle

    def reset(self, angle: float = 0.0) -> None:
        """Put the output and the command at ``angle`` (rad, clipped); keep the rejection count."""
        if not math.isfinite(angle):
            raise ValueError(f"angle must be finite, got {angle!r}")
        start = min(max(float(angle), self.min_angle), self.max_angle)
        self.command = start
        self.angle = start

    def __repr__(self) -> str:
        return (f"Servo(time_constant={self.time_constant!r}, rate_limit={self.rate_limit!r}, "
                f"min_angle={self.min_angle!r}, max_angle={self.max_angle!r}, "
                f"command={self.command!r}, angle={self.angle!r})")


@dataclass(frozen=True)
class ServoConfig:
    """Human-unit servo settings, as written in the YAML configuration.

    Every field: unit, allowed range; the defaults below are the generic ones, the two factory
    functions override them with the rudder's and the sheet winch's own defaults.
    """

    time_constant_s: float = 0.3    # first-order lag time constant, s, [0, 60]
    rate_limit_dps: float = 15.0    # maximum output speed, deg/s, (0, inf]; inf = no limit
    min_angle_deg: float = -35.0    # lower end stop, deg, [-180, 180), < max_angle_deg
    max_angle_deg: float = 35.0     # upper end stop, deg, (-180, 180], > min_angle_deg
    initial_deg: float = 0.0        # initial angle and command, deg (clipped to the range)

    @classmethod
    def from_dict(cls, config: Mapping[str, Any] | None, defaults: "ServoConfig") -> "ServoConfig":
        """Overlay ``config`` on ``defaults``; unknown keys raise ``ValueError``."""
        if config is None:
            return defaults
        if not isinstance(config, Mapping):
            raise TypeError(f"servo config must be a mapping, got {type(config).__name__}")
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(config) - set(known))
        if unknown:
            raise ValueError(f"unknown servo config key(s) {unknown}; valid keys: {known}")
        values = {name: float(config.get(name, getattr(defaults, name))) for name in known}
        result = cls(**values)
        result.validate()
        return result

    def validate(self) -> None:
        """Raise ``ValueError`` when a field is outside its documented range."""
        if not (0.0 <= self.time_constant_s <= 60.0):
            raise ValueError(f"time_constant_s must be in [0, 60] s, got {self.time_constant_s}")
        if not (self.rate_limit_dps > 0.0):
            raise ValueError(f"rate_limit_dps must be > 0 deg/s, got {self.rate_limit_dps}")
        if not (-180.0 <= self.min_angle_deg < self.max_angle_deg <= 180.0):
            raise ValueError("need -180 <= min_angle_deg < max_angle_deg <= 180, got "
                             f"{self.min_angle_deg}, {self.max_angle_deg}")
        if not math.isfinite(self.initial_deg):
            raise ValueError(f"initial_deg must be finite, got {self.initial_deg}")

    def build(self) -> Servo:
        """The ``Servo`` these settings describe (SI units)."""
        return Servo(time_constant=self.time_constant_s,
                     rate_limit=math.radians(self.rate_limit_dps),
                     min_angle=math.radians(self.min_angle_deg),
                     max_angle=math.radians(self.max_angle_deg),
                     initial=math.radians(self.initial_deg))


RUDDER_DEFAULTS = ServoConfig(
    # Rudder drive of a 12 m, 26 t cruising/racing yacht: a hydraulic linear ram (the usual
    # autopilot drive at this size) moves hard over to hard over, 70 deg, in about 4-5 s, i.e.
    # 15 deg/s; its position loop settles with a time constant of a few tenths of a second
    # (0.3 s, bandwidth about 0.5 Hz). Both are much faster than the yacht's yaw response
    # (several seconds), slower than the 10-20 Hz control loop, so the lag is visible in the
    # commanded-vs-actual plots (paper Sect. 5.2) without dominating the heading loop.
    time_constant_s=0.3,
    rate_limit_dps=15.0,
    min_angle_deg=-35.0,   # +-35 deg: the usual mechanical rudder stop (issue 2)
    max_angle_deg=35.0,
    initial_deg=0.0,
)

SAIL_DEFAULTS = ServoConfig(
    # Sheet winch setting the maximum sail (boom) angle ``sheet`` in [0, 90] deg (the boom then
    # luffs to the apparent wind inside +-sheet, Xiao & Jouffroy eq. 30). An electric sheet winch
    # on a 12 m yacht moves the boom about 10 deg/s (a 0.5 m/s sheet speed on a ~3 m lever) and
    # is slower to settle than the rudder: 1.0 s. The same speed is used for trimming and easing
    # (a real winch eases faster); the paper does not distinguish either.
    time_constant_s=1.0,
    rate_limit_dps=10.0,
    min_angle_deg=0.0,
    max_angle_deg=90.0,
    # Starts fully eased: a boat is handed to the autopilot from HOLD or disarmed, where the sheet
    # is out (the safe state). Sheeted in at the start, 14 m/s abeam knocked the yacht down to 41
    # deg of heel in 2 s, before any controller could act.
    initial_deg=90.0,
)


def rudder_servo(config: Mapping[str, Any] | None = None) -> Servo:
    """The rudder servo, from the ``ServoConfig`` keys in ``config`` over ``RUDDER_DEFAULTS``.

    Parameters
    ----------
    config : mapping, optional
        Any of ``time_constant_s``, ``rate_limit_dps``, ``min_angle_deg``, ``max_angle_deg``,
        ``initial_deg`` (see ``ServoConfig``). Defaults: 0.3 s, 15 deg/s, +-35 deg, 0 deg.

    Returns
    -------
    Servo
        Output angle ``delta_r`` in rad, positive turns the boat to starboard.
    """
    return ServoConfig.from_dict(config, RUDDER_DEFAULTS).build()


def sail_servo(config: Mapping[str, Any] | None = None) -> Servo:
    """The sheet (maximum sail angle) servo, from ``config`` over ``SAIL_DEFAULTS``.

    Parameters
    ----------
    config : mapping, optional
        Same keys as ``rudder_servo``. Defaults: 1.0 s, 10 deg/s, 0..90 deg, 0 deg.

    Returns
    -------
    Servo
        Output ``sheet`` in rad, in [0, pi/2] with the defaults.
    """
    return ServoConfig.from_dict(config, SAIL_DEFAULTS).build()
