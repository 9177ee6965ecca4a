"""Angle wrapping. Pure scalar ``math``."""
from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi
_PI = math.pi
_MINUS_PI = -math.pi
_remainder = math.remainder


def wrap_pi(angle: float, snap: float = 0.0) -> float:
    """The same direction in (-pi, pi], rad.

    ``snap`` (rad, >= 0): values within it of +-pi come back as +pi (a wire format whose float32
    rounding can land just past either end uses it). ``math.remainder`` is exact, so a wrapped
    angle keeps every bit of its offset from the nearest multiple of 2 pi.
    """
    wrapped = _remainder(angle, TWO_PI)   # in [-pi, pi]
    if snap:
        if wrapped > _PI - snap or wrapped <= snap - _PI:
            return _PI
    elif wrapped <= _MINUS_PI:            # no snap: only -pi itself moves (to +pi)
        return _PI
    return wrapped
