"""Fuzzy logic basis of the robust fuzzy damping controller (paper Eqs. 8-13, 37-39).

The paper (Zhang et al., Nonlinear Dynamics) approximates the unknown surge and yaw nonlinearities
f_u(v), f_r(v) by fuzzy logic systems h(zeta) = omega*^T theta(zeta) (Eq. 12) with singleton
outputs, product inference and centre-average defuzzification (Eq. 8), Gaussian memberships
(Eq. 10) and normalised fuzzy basis functions theta_l (Eq. 9). The robust fuzzy damping technique
never learns the weights omega*: the control law uses only the 2-norm ||theta(v)||_2 of the basis
inside the damping function phi_i = 1 + ||xi_i(v)||_2 + ||theta_i(v)||_2 (Eq. 39).

Rule layout (paper-notes note 14)
---------------------------------
The paper gives N = 21 rules and says the centres are "spaced" over
u in [-5, 15] m/s, v in [-2.5, 2.5] m/s, p in [-1.5, 1.5] rad/s, r in [-0.8, 0.8] rad/s.
21 rules cannot form a grid over four inputs (21 is not a fourth power), so the rules are placed
along the main diagonal of that box: rule l (l = 0..20) has its centre at
``lower_i + l * (upper_i - lower_i) / 20`` in every input i. Each Gaussian has the width
``z_i = width_in_spacings * (upper_i - lower_i) / 20``, i.e. a fixed number of rule spacings in
every input (default 2.0: u 2.0 m/s, v 0.5 m/s, p 0.3 rad/s, r 0.16 rad/s). With that choice two
neighbouring rules overlap strongly (the membership of one at its neighbour's centre is
exp(-1/8) = 0.88 per input), so theta(v) and its 2-norm vary smoothly with the state, and no state
inside the box sits in a gap between rules; a narrower width (< 1 spacing) makes ||theta||_2 jump
between 1/sqrt(2) and 1 as the state moves along the diagonal, which feeds chatter into the damping
term. Because the widths are proportional to the spacings, the basis depends on the state only
through the mean of the normalised coordinates (a property of any diagonal layout with
proportional widths; stated here so nobody mistakes it for a bug).

Numerics: the exponents are shifted by their maximum before exponentiation (log-sum-exp), which
leaves the normalised theta of Eq. (9) unchanged mathematically and keeps it finite for any finite
input, however far outside the box (the plain form underflows to 0/0 there).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# Paper Section 5: ranges over which the rule centres are spread, in the order of v = [u, v, p, r].
PAPER_LOWER = (-5.0, -2.5, -1.5, -0.8)   # m/s, m/s, rad/s, rad/s
PAPER_UPPER = (15.0, 2.5, 1.5, 0.8)      # m/s, m/s, rad/s, rad/s
PAPER_N_RULES = 21                       # paper Section 5, "N = 21" for both f_u and f_r


#: The sailing envelope of the 12 m yacht over which the "envelope" layout spreads the rules, in
#: the order of v = [u, v, p, r]: surge from slightly astern (irons) to above the top speed,
#: sway within the leeway and the wave-driven drift, roll and yaw rates of a seaway and a tack
#: (closed-loop campaigns: |p| < 0.4 rad/s at sea state 6, |r| < 0.2 rad/s in tacks).
ENVELOPE_LOWER = (-1.0, -1.5, -0.5, -0.3)   # m/s, m/s, rad/s, rad/s
ENVELOPE_UPPER = (7.0, 1.5, 0.5, 0.3)       # m/s, m/s, rad/s, rad/s
LAYOUTS = ("diagonal", "envelope")


def _radical_inverse(index: int, base: int) -> float:
    """Van der Corput radical inverse of ``index`` in ``base``, in [0, 1)."""
    value, scale = 0.0, 1.0 / base
    while index > 0:
        index, digit = divmod(index, base)
        value += digit * scale
        scale /= base
    return value


def envelope_centres(n_rules: int, lower, upper) -> tuple:
    """Rule centres spread through the box [lower, upper] of the four inputs: the first
    ``n_rules`` points of the Halton sequence in bases 2, 3, 5, 7 (index 1 on), shifted by half a
    cell so that the box's centre region is covered as well as its faces."""
    bases = (2, 3, 5, 7)
    centres = []
    for k in range(1, n_rules + 1):
        point = []
        for base, lo, hi in zip(bases, lower, upper):
            fraction = (_radical_inverse(k, base) + 0.5 / n_rules) % 1.0
            point.append(lo + fraction * (hi - lo))
        centres.append(tuple(point))
    return tuple(centres)


@dataclass(frozen=True)
class FuzzyBasisParams:
    """Layout of the fuzzy rule base (paper-notes note 14).

    Attributes
    ----------
    n_rules : int
        Number of rules N (paper: 21). Range 2..200.
    lower, upper : tuple of 4 floats
        Box over which the centres are spread, for [u (m/s), v (m/s), p (rad/s), r (rad/s)]
        (paper Section 5).
    width_in_spacings : float
        Gaussian width z_i of Eq. (10) in units of the rule spacing (upper_i - lower_i)/(N - 1).
        Range 0.25..10, default 2.0 (smooth overlap, see the module docstring).
    """

    n_rules: int = PAPER_N_RULES
    lower: tuple = PAPER_LOWER
    upper: tuple = PAPER_UPPER
    width_in_spacings: float = 2.0
    #: "diagonal": centres along the box's main diagonal (the first version, the paper's box);
    #: "envelope": centres spread through the box by a Halton sequence, widths
    #: ``width_in_spacings`` times range / N^(1/4) (the mean spacing of N points in 4-D).
    layout: str = "diagonal"


class FuzzyBasis:
    """Normalised Gaussian fuzzy basis theta(v) over v = [u, v, p, r] (Eqs. 9-11).

    Parameters
    ----------
    params : FuzzyBasisParams, optional
        Rule layout; the paper's ranges and N = 21 by default.
    """

    def __init__(self, params: FuzzyBasisParams | None = None):
        self.params = params or FuzzyBasisParams()
        n = int(self.params.n_rules)
        if n < 2:
            raise ValueError("the fuzzy basis needs at least two rules")
        if len(self.params.lower) != 4 or len(self.params.upper) != 4:
            raise ValueError("the fuzzy basis takes four inputs [u, v, p, r]")
        if self.params.width_in_spacings <= 0.0:
            raise ValueError("width_in_spacings must be positive")
        if self.params.layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {LAYOUTS}, got {self.params.layout!r}")
        spacing = [(hi - lo) / (n - 1) for lo, hi in zip(self.params.lower, self.params.upper)]
        if min(spacing) <= 0.0:
            raise ValueError("every upper bound must exceed its lower bound")
        # Eq. (10): centres varpi_i^l and widths z_i^l (the same width for every rule of input i).
        if self.params.layout == "envelope":
            self.centres = envelope_centres(n, self.params.lower, self.params.upper)
            spacing = [(hi - lo) / n ** 0.25
                       for lo, hi in zip(self.params.lower, self.params.upper)]
        else:
            self.centres = tuple(
                tuple(lo + l * s for lo, s in zip(self.params.lower, spacing)) for l in range(n)
            )
        self.widths = tuple(self.params.width_in_spacings * s for s in spacing)
        # 1 / (2 z_i^2) of Eq. (10), precomputed for the hot loop.
        self._half_inv_var = tuple(1.0 / (2.0 * z * z) for z in self.widths)

    def _squared_distances(self, u: float, v: float, p: float, r: float) -> list:
        """Minus the exponents of the rule firing strengths prod_i mu(zeta_i), Eqs. (8), (10):
        sum_i (zeta_i - varpi_i^l)^2 / (2 z_i^2) for each rule l."""
        hu, hv, hp, hr = self._half_inv_var
        distances = []
        append = distances.append
        for cu, cv, cp, cr in self.centres:
            du = u - cu
            dv = v - cv
            dp = p - cp
            dr = r - cr
            append(du * du * hu + dv * dv * hv + dp * dp * hp + dr * dr * hr)
        return distances

    def _weights(self, u: float, v: float, p: float, r: float) -> list:
        """Rule firing strengths prod_i mu(zeta_i) of Eq. (8), scaled by exp(-max exponent).

        The shift: exponent - max exponent = nearest - distance (negation is exact), so the
        weights are exp(nearest - distance), the largest exactly 1.
        """
        distances = self._squared_distances(u, v, p, r)
        nearest = min(distances)
        exp = math.exp
        return [exp(nearest - d) for d in distances]

    def evaluate(self, u: float, v: float, p: float, r: float) -> tuple:
        """Normalised basis theta(v) of Eq. (9) and its 2-norm.

        Parameters
        ----------
        u, v : float
            Surge and sway speed, m/s.
        p, r : float
            Roll and yaw rate, rad/s.

        Returns
        -------
        theta : list of float
            The N normalised basis functions; they are >= 0 and sum to 1.
        norm : float
            ||theta(v)||_2, in [1/sqrt(N), 1].
        """
        weights = self._weights(u, v, p, r)
        total = math.fsum(weights)   # >= 1: the largest weight is exp(0) = 1
        theta = [w / total for w in weights]
        return theta, math.sqrt(sum(t * t for t in theta))

    def norm(self, u: float, v: float, p: float, r: float) -> float:
        """||theta(v)||_2 only (the quantity Eq. 39 uses), without building theta.

        Parameters and units as in :meth:`evaluate`. Non-finite inputs are the caller's to guard.
        """
        distances = self._squared_distances(u, v, p, r)
        nearest = min(distances)
        exp = math.exp
        total = 0.0
        squares = 0.0
        for d in distances:
            w = exp(nearest - d)      # the weights of _weights, summed as they are made
            total += w
            squares += w * w
        return math.sqrt(squares) / total
