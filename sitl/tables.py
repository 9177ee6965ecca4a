"""Lift, drag and hull-resistance tables of the Xiao & Jouffroy yacht, precomputed for the hot path.

The published tables (X&J code f.m, paper Figs 11-14) are interpolated with monotone piecewise cubic
Hermite interpolation (PCHIP; MATLAB ``interp1(..., 'pchip')``, scipy ``PchipInterpolator``) over
the full circle on the original 5 deg grid. The physics step must not call scipy, so at construction
the PCHIP curves are sampled on a dense uniform grid and a lookup is a wrap, an index and a linear
blend in plain ``math``. The dense grid's step (0.05 deg) keeps the blend within about 1e-5 of
direct PCHIP in C_L and C_D (measured 1.0e-5 worst case, sail C_L; tests/test_plant.py checks 2e-5).

Full-circle extension (reference section 4):

* sail, given on 0..180 deg: C_L odd, C_D even in the angle of attack;
* rudder and keel, given on 0..90 deg: first C_L(180 - a) = -C_L(a), C_D(180 - a) = C_D(a) to cover
  0..180 deg, then C_L odd and C_D even over the full circle.

Because the full-circle data are exactly odd/even and PCHIP's slope estimates are local and
symmetric, the interpolant is itself odd/even; the dense table therefore stores only 0..180 deg and
a lookup applies the symmetry, which makes port/starboard mirror runs bit-exact.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np
from scipy.interpolate import PchipInterpolator

FOIL_KINDS = ("sail", "rudder", "keel")
"""``sail``: table given on 0..180 deg; ``rudder``/``keel``: table given on 0..90 deg."""

DEFAULT_FOIL_STEP_DEG = 0.05
"""Dense-grid step of the foil tables, deg (range 0.01..1; 3600 intervals over 0..180 deg)."""

DEFAULT_HULL_STEP = 0.005
"""Dense-grid step of the hull resistance table, m/s (range 0.001..0.1)."""

HULL_CUBIC_EXTRAPOLATION_FACTOR = 2.0
"""Beyond the last tabulated speed v_end, the last PCHIP piece is extrapolated (as MATLAB's pchip
and the X&J code do) up to this multiple of v_end; beyond that, the force continues linearly with
the slope it has there. For the X&J hull (v_end = 6 m/s) the extrapolated cubic is nearly linear
(about 18.5 kN per m/s) and increasing up to about 25 m/s, so the switch at 12 m/s only guards
against a cubic turning over at speeds the yacht never reaches."""


class FoilTable:
    """Full-circle lift and drag coefficients of a sail, rudder or keel.

    Parameters
    ----------
    aoa_deg : sequence of float
        Angles of attack of the published table, deg: 0..180 for ``kind="sail"``, 0..90 for
        ``kind="rudder"`` or ``"keel"``; strictly increasing, starting at 0.
    cl, cd : sequence of float
        Lift and drag coefficients at ``aoa_deg`` (C_L(0) = 0; C_L(90) = 0 for rudder and keel).
    kind : {"sail", "rudder", "keel"}
        Which extension applies (see the module docstring).
    aspect_ratio : float, optional
        Effective aspect ratio AR. When given, the induced drag C_L^2 / (pi AR) of X&J eq. (22) is
        added to C_D (the X&J code does so for the rudder and keel, not for the sail). Default none.
    step_deg : float, optional
        Dense-grid step, deg; default :data:`DEFAULT_FOIL_STEP_DEG`.

    Attributes
    ----------
    full_aoa_deg, full_cl, full_cd : numpy.ndarray
        The full-circle data (-180..180 deg) the PCHIP curves pass through (without induced drag).
    """

    def __init__(self, aoa_deg: Sequence[float], cl: Sequence[float], cd: Sequence[float],
                 kind: str, aspect_ratio: float | None = None,
                 step_deg: float = DEFAULT_FOIL_STEP_DEG) -> None:
        if kind not in FOIL_KINDS:
            raise ValueError(f"kind must be one of {FOIL_KINDS}, got {kind!r}")
        angles = np.asarray(aoa_deg, dtype=float)
        lift = np.asarray(cl, dtype=float)
        drag = np.asarray(cd, dtype=float)
        if angles.ndim != 1 or lift.shape != angles.shape or drag.shape != angles.shape:
            raise ValueError("aoa_deg, cl and cd must be 1-D sequences of equal length")
        last = 180.0 if kind == "sail" else 90.0
        if angles[0] != 0.0 or angles[-1] != last or np.any(np.diff(angles) <= 0.0):
            raise ValueError(f"{kind} table angles must increase strictly from 0 to {last:g} deg")
        if lift[0] != 0.0:
            raise ValueError("C_L(0) must be 0 for the odd extension")
        if kind != "sail":
            if lift[-1] != 0.0:
                raise ValueError("rudder/keel C_L(90 deg) must be 0 for C_L(180 - a) = -C_L(a)")
            # C_L(180 - a) = -C_L(a), C_D(180 - a) = C_D(a)  (reference section 4)
            angles = np.concatenate([angles, 180.0 - angles[-2::-1]])
            lift = np.concatenate([lift, -lift[-2::-1]])
            drag = np.concatenate([drag, drag[-2::-1]])
        if not 0.01 <= step_deg <= 1.0:
            raise ValueError(f"step_deg must lie in [0.01, 1], got {step_deg}")
        if aspect_ratio is not None and not aspect_ratio > 0.0:
            raise ValueError(f"aspect_ratio must be > 0, got {aspect_ratio}")
        # Full circle: C_L odd, C_D even.
        self.kind = kind
        self.full_aoa_deg = np.concatenate([-angles[:0:-1], angles])
        self.full_cl = np.concatenate([-lift[:0:-1], lift])
        self.full_cd = np.concatenate([drag[:0:-1], drag])
        self.aspect_ratio = aspect_ratio
        self._induced_factor = 0.0 if aspect_ratio is None else 1.0 / (math.pi * aspect_ratio)
        full_rad = np.radians(self.full_aoa_deg)
        self._pchip_cl = PchipInterpolator(full_rad, self.full_cl, extrapolate=False)
        self._pchip_cd = PchipInterpolator(full_rad, self.full_cd, extrapolate=False)

        # Dense grid on [0, pi]; the symmetry supplies [-pi, 0].
        intervals = int(round(180.0 / step_deg))
        grid = np.linspace(0.0, math.pi, intervals + 1)
        dense_cl = self._pchip_cl(grid)
        dense_cl[0] = 0.0  # exactly odd and 2*pi periodic: C_L(0) = C_L(+-pi) = 0
        dense_cl[-1] = 0.0
        dense_cd = self._pchip_cd(grid) + self._induced_factor * dense_cl * dense_cl
        self.step = math.pi / intervals  # rad
        self._intervals = intervals
        self._inv_step = intervals / math.pi
        # One row per interval i of the dense grid: (C_L, dC_L, C_D, dC_D), the values at its
        # start and the increments to its end (one index and one unpack per lookup).
        self._rows = list(zip(dense_cl[:-1].tolist(), np.diff(dense_cl).tolist(),
                              dense_cd[:-1].tolist(), np.diff(dense_cd).tolist()))
        self._lookup = self.lookup_function()

    def direct(self, alpha: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """C_L, C_D by direct PCHIP evaluation (slow; for tests and plots).

        Parameters
        ----------
        alpha : float or array
            Angle of attack, rad (any value; wrapped to [-pi, pi]).
        """
        wrapped = np.remainder(np.asarray(alpha, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
        lift = self._pchip_cl(wrapped)
        return lift, self._pchip_cd(wrapped) + self._induced_factor * lift * lift

    def coefficients(self, alpha: float) -> tuple[float, float]:
        """Lift and drag coefficients at one angle of attack, from the dense table.

        Parameters
        ----------
        alpha : float
            Angle of attack, rad (any value; wrapped to [-pi, pi]).

        Returns
        -------
        (cl, cd) : tuple of float
            C_L (odd in alpha) and C_D (even, including the induced drag if an aspect ratio is set).
        """
        return self._lookup(alpha)

    def dense_table(self, arrays: bool = False) -> tuple[list | np.ndarray, float, int]:
        """The dense table over [0, pi] for a lookup inlined in a hot path (``sitl.plant``):
        ``(rows, 1 / step, last)``, rows[i] = (C_L, dC_L, C_D, dC_D) of interval i, last = the
        index of the last interval. A lookup is exactly that of :meth:`lookup_function`.
        ``arrays``: rows as an (n, 4) float array of the same values (for numba code)."""
        rows = np.array(self._rows, dtype=float) if arrays else self._rows
        return rows, self._inv_step, self._intervals - 1

    def lookup_function(self) -> Callable[[float], tuple[float, float]]:
        """A closure ``f(alpha) -> (cl, cd)`` equal to :meth:`coefficients`, for the hot path.

        The closure holds the tables in cell variables, so a call costs no attribute lookups.
        C_L is odd and C_D even in alpha (the module docstring): the table's half at |alpha|.
        """
        pi = math.pi
        two_pi = 2.0 * math.pi
        remainder = math.remainder
        rows, inv_step, last = self.dense_table()

        def lookup(alpha: float) -> tuple[float, float]:
            if alpha > pi or alpha < -pi:
                alpha = remainder(alpha, two_pi)
            position = (-alpha if alpha < 0.0 else alpha) * inv_step
            index = int(position)
            if index > last:
                index = last
            fraction = position - index
            cl, cl_step, cd, cd_step = rows[index]
            cl += fraction * cl_step
            return (-cl if alpha < 0.0 else cl), cd + fraction * cd_step

        return lookup


class HullResistance:
    """Hull resistance F_rh(v_ah) of the "extended keel" hull model (X&J eqs. 28-29, Fig. 14).

    PCHIP through the published points, sampled on a dense uniform grid up to the last tabulated
    speed v_end. Above v_end the last PCHIP piece is extrapolated, as the reference (MATLAB pchip)
    does, evaluated exactly from its polynomial coefficients; beyond
    ``HULL_CUBIC_EXTRAPOLATION_FACTOR * v_end`` the force continues linearly with the slope there.

    Parameters
    ----------
    speeds : sequence of float
        Water speeds, m/s, strictly increasing from 0.
    forces : sequence of float
        Resistance at those speeds, N (0 at 0, non-decreasing).
    step : float, optional
        Dense-grid step, m/s; default :data:`DEFAULT_HULL_STEP`.
    """

    def __init__(self, speeds: Sequence[float], forces: Sequence[float],
                 step: float = DEFAULT_HULL_STEP) -> None:
        speed_points = np.asarray(speeds, dtype=float)
        force_points = np.asarray(forces, dtype=float)
        if (speed_points.ndim != 1 or force_points.shape != speed_points.shape
                or len(speed_points) < 3):
            raise ValueError("speeds and forces must be 1-D sequences of equal length >= 3")
        if speed_points[0] != 0.0 or np.any(np.diff(speed_points) <= 0.0):
            raise ValueError("speeds must increase strictly from 0")
        if not 0.001 <= step <= 0.1:
            raise ValueError(f"step must lie in [0.001, 0.1] m/s, got {step}")
        self._pchip = PchipInterpolator(speed_points, force_points, extrapolate=True)
        self.table_end = float(speed_points[-1])  # v_end, m/s
        intervals = int(math.ceil(self.table_end / step))
        grid = np.linspace(0.0, self.table_end, intervals + 1)
        dense = self._pchip(grid)
        self._intervals = intervals
        self._inv_step = intervals / self.table_end
        self._base = [float(f) for f in dense[:-1]]
        self._slope = [float(f) for f in np.diff(dense)]
        self._end_force = float(dense[-1])
        # Last PCHIP piece p(s) = c0 s^3 + c1 s^2 + c2 s + c3, s = v - v_knot (scipy PPoly layout).
        coefficients = self._pchip.c[:, -1]
        self._cubic = tuple(float(c) for c in coefficients)
        self._cubic_knot = float(self._pchip.x[-2])
        self.cubic_end = HULL_CUBIC_EXTRAPOLATION_FACTOR * self.table_end  # m/s
        s_end = self.cubic_end - self._cubic_knot
        c0, c1, c2, c3 = self._cubic
        self._cubic_end_force = ((c0 * s_end + c1) * s_end + c2) * s_end + c3
        self._linear_slope = (3.0 * c0 * s_end + 2.0 * c1) * s_end + c2
        if self._linear_slope <= 0.0:
            raise ValueError("the extrapolated hull resistance decreases below "
                             f"{self.cubic_end:g} m/s; extend the table")
        self._lookup = self.lookup_function()

    def direct(self, speed: float | np.ndarray) -> np.ndarray:
        """F_rh by direct PCHIP evaluation with PCHIP extrapolation (slow; tests and plots), N."""
        return self._pchip(np.asarray(speed, dtype=float))

    def force(self, speed: float) -> float:
        """Hull resistance at one water speed.

        Parameters
        ----------
        speed : float
            Speed of the water past the hull v_ah, m/s (a magnitude; values <= 0 give 0).

        Returns
        -------
        float
            F_rh, N.
        """
        return self._lookup(speed)

    def dense_table(self, arrays: bool = False) -> tuple:
        """The dense part for a lookup inlined in a hot path (``sitl.plant``): ``(base, slope,
        1 / step, intervals, v_end)``; for 0 < speed < v_end the force is ``base[i] + (speed /
        step - i) * slope[i]``, i = min(int(speed / step), intervals - 1), exactly as in
        :meth:`lookup_function` (which also covers speed >= v_end). ``arrays``: base and slope
        as float arrays of the same values (for numba code)."""
        base, slope = ((np.array(self._base), np.array(self._slope)) if arrays
                       else (self._base, self._slope))
        return base, slope, self._inv_step, self._intervals, self.table_end

    def lookup_function(self, arrays: bool = False) -> Callable[[float], float]:
        """A closure ``f(speed) -> force`` equal to :meth:`force`, for the physics hot path
        (``arrays``: over float arrays, a closure numba can compile, see :meth:`dense_table`)."""
        inv_step = self._inv_step
        intervals = self._intervals
        table_end = self.table_end
        base, slope = self.dense_table(arrays)[:2]
        knot = self._cubic_knot
        c0, c1, c2, c3 = self._cubic
        cubic_end = self.cubic_end
        cubic_end_force = self._cubic_end_force
        linear_slope = self._linear_slope

        def lookup(speed: float) -> float:
            if speed <= 0.0:
                return 0.0
            if speed < table_end:
                position = speed * inv_step
                index = int(position)
                if index >= intervals:
                    index = intervals - 1
                return base[index] + (position - index) * slope[index]
            if speed <= cubic_end:
                s = speed - knot
                return ((c0 * s + c1) * s + c2) * s + c3
            return cubic_end_force + linear_slope * (speed - cubic_end)

        return lookup
