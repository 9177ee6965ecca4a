"""Exact first-order low-pass filters for an input held over the step. Pure scalar ``math``."""
from __future__ import annotations

import math

_exp = math.exp


def lowpass_gain(dt: float, tau: float) -> float:
    """Fraction of the way to the input that a first-order lag of time constant ``tau`` (s)
    covers in ``dt`` (s): 1 - exp(-dt / tau), exact for any dt / tau."""
    return 1.0 - _exp(-dt / tau)


def lowpass(value: float, target: float, dt: float, tau: float) -> float:
    """One exact step of ``tau dx/dt = target - x`` over ``dt`` with ``target`` held."""
    return value + (1.0 - _exp(-dt / tau)) * (target - value)     # lowpass_gain, inline


class DirectionLowPass:
    """First-order low-pass of a direction, on its unit vector (no wrap problem at +-pi).

    Samples with a speed below ``min_speed`` (or non-finite) are ignored, so the filter holds the
    last trusted direction; ``time_constant`` 0 passes the input through.
    """

    def __init__(self, time_constant: float, min_speed: float) -> None:
        self._tau = time_constant
        self._min_speed = min_speed
        self.reset()

    def reset(self) -> None:
        self.valid = False
        self._c = 1.0
        self._s = 0.0
        self.direction = 0.0

    def update(self, direction: float, speed: float, dt: float) -> None:
        if not (math.isfinite(direction) and math.isfinite(speed)) or speed < self._min_speed:
            return
        c, s = math.cos(direction), math.sin(direction)
        if not self.valid or self._tau <= 0.0:
            self._c, self._s = c, s
            self.valid = True
        elif dt > 0.0:
            gain = 1.0 - _exp(-dt / self._tau)                       # lowpass_gain, inline
            self._c += gain * (c - self._c)
            self._s += gain * (s - self._s)
        self.direction = math.atan2(self._s, self._c)
