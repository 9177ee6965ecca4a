"""JONSWAP sea and the wave disturbance loads on the yacht's surge, sway, roll and yaw.

Everything here takes the direction the waves travel TOWARD (rad, clockwise from north); the
user-facing ``from_deg`` of the configuration is converted by ``sitl.environment.from_to_toward``.

Models (derivation, numbers and limits in docs/environment.md):

- Sea state -> significant height: Douglas / WMO sea-state code 3700, the middle of each band
  (``SEA_STATE_SIGNIFICANT_HEIGHT_M``).
- Peak period, when not given: ``Tp = sqrt(Hs) (5.75 - ln gamma) / 1.15``, the Tp/sqrt(Hs) for which
  DNV-RP-C205's gamma rule (Fossen's Handbook / DNV-RP-C205, JONSWAP) returns the configured gamma
  (3.96 sqrt(Hs) for gamma = 3.3).
- Elevation spectrum, JONSWAP in DNV-RP-C205 form (sec. 7.2), rad/s:
  ``S(w) = (1 - 0.287 ln gamma) (5/16) Hs^2 wp^4 w^-5 exp(-1.25 (wp/w)^4)
  gamma^exp(-(w - wp)^2 / (2 sigma^2 wp^2))``, sigma = 0.07 (w <= wp) or 0.09.
- Long-crested sea: ``zeta(t, r) = sum_i a_i cos(w_i t - k_i (r . e_beta) + eps_i)``,
  ``a_i = sqrt(2 S(w_i) dw_i)`` (sec. 7.2, "time series"), deep water ``k_i = w_i^2 / g``, one
  seeded frequency per log-spaced bin, seeded uniform phases. Evaluated at the boat's position, so
  the encounter frequency ``w_e = w - k U cos(mu)`` comes out of the boat's motion.
- Loads: the undisturbed (Froude-Krylov) pressure field of each component integrated over a box
  hull of the yacht's length L, beam B and displaced volume (draft T = volume / (L B)), with
  G. I. Taylor's long-wave diffraction (added-mass) terms, and an effective-wave-slope roll moment
  ``-rho g V GM_t (slope)``. By default (``relative_motion``) surge, sway and yaw carry only the
  diffraction part, the part that moves the boat relative to the water: the plant's keel, rudder
  and hull forces see the velocity relative to still water, and in the long-wave limit the
  Froude-Krylov force rho V a_w is exactly the force that carries the boat along with the water
  particles (rho V = m). The transfer amplitudes depend on the wave number and on the relative
  direction mu = beta - psi; they are tabulated over mu at construction and interpolated linearly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field

import numpy as np

from sitl.wind import log_spaced_bins

GRAVITY = 9.81  # m/s^2 (Xiao & Jouffroy use 9.81)

# Douglas / WMO sea-state code 3700: significant wave height bands (m) and the value used here
# (the middle of the band; code 9 ">14 m" uses 14 m).
SEA_STATE_BANDS_M = {
    0: (0.0, 0.0), 1: (0.0, 0.1), 2: (0.1, 0.5), 3: (0.5, 1.25), 4: (1.25, 2.5),
    5: (2.5, 4.0), 6: (4.0, 6.0), 7: (6.0, 9.0), 8: (9.0, 14.0), 9: (14.0, 14.0),
}
SEA_STATE_SIGNIFICANT_HEIGHT_M = {code: 0.5 * (low + high)
                                  for code, (low, high) in SEA_STATE_BANDS_M.items()}

# JONSWAP (DNV-RP-C205 form, Fossen's Handbook / DNV-RP-C205, JONSWAP)
JONSWAP_SIGMA_BELOW_PEAK = 0.07   # -, spectral width parameter for w <= wp
JONSWAP_SIGMA_ABOVE_PEAK = 0.09   # -, for w > wp
JONSWAP_NORMALISATION = 0.287     # -, A_gamma = 1 - 0.287 ln(gamma)

_TWO_PI = 2.0 * math.pi


def significant_height_from_sea_state(sea_state: int) -> float:
    """Significant wave height Hs (m) for a Douglas / WMO sea-state code 0..9 (band middle)."""
    code = int(sea_state)
    if code not in SEA_STATE_SIGNIFICANT_HEIGHT_M:
        raise ValueError(f"sea state must be an integer 0..9, got {sea_state!r}")
    return SEA_STATE_SIGNIFICANT_HEIGHT_M[code]


def default_peak_period(significant_height_m: float, gamma: float) -> float:
    """Peak period Tp (s) consistent with DNV-RP-C205's gamma rule for the given gamma (W7).

    DNV-RP-C205 (sec. 7.2): gamma = 5 for Tp/sqrt(Hs) <= 3.6, exp(5.75 - 1.15 Tp/sqrt(Hs)) up to 5,
    1 beyond. Inverted: Tp = sqrt(Hs) (5.75 - ln gamma) / 1.15 for 1 <= gamma <= 5
    (3.96 sqrt(Hs) for gamma = 3.3); gamma > 5 uses 3.6 sqrt(Hs), gamma < 1 uses 5 sqrt(Hs).

    Parameters
    ----------
    significant_height_m : float
        Hs, m (> 0).
    gamma : float
        Peak enhancement factor, -.
    """
    ratio = (5.75 - math.log(min(max(gamma, 1.0), 5.0))) / 1.15
    return math.sqrt(significant_height_m) * ratio


def jonswap_spectrum(omega, significant_height_m: float, peak_period_s: float,
                     gamma: float = 3.3):
    """JONSWAP elevation spectrum, DNV-RP-C205 form (Fossen's Handbook / DNV-RP-C205, JONSWAP; W6).

    ``S(w) = (1 - 0.287 ln gamma) (5/16) Hs^2 wp^4 w^-5 exp(-1.25 (wp/w)^4) gamma^r``,
    ``r = exp(-(w - wp)^2 / (2 sigma^2 wp^2))``, ``wp = 2 pi / Tp``.

    Parameters
    ----------
    omega : float or numpy.ndarray
        Angular frequency w, rad/s (> 0).
    significant_height_m : float
        Hs, m.
    peak_period_s : float
        Tp, s.
    gamma : float
        Peak enhancement factor, -, in [1, 7] (3.3 typical).

    Returns
    -------
    float or numpy.ndarray
        S(w), m^2 s / rad.
    """
    omega = np.asarray(omega, dtype=float)
    omega_peak = _TWO_PI / peak_period_s
    sigma = np.where(omega <= omega_peak, JONSWAP_SIGMA_BELOW_PEAK, JONSWAP_SIGMA_ABOVE_PEAK)
    peak_shape = np.exp(-((omega - omega_peak) ** 2) / (2.0 * sigma ** 2 * omega_peak ** 2))
    normalisation = 1.0 - JONSWAP_NORMALISATION * math.log(gamma)
    return (normalisation * (5.0 / 16.0) * significant_height_m ** 2 * omega_peak ** 4
            * omega ** -5.0 * np.exp(-1.25 * (omega_peak / omega) ** 4) * gamma ** peak_shape)


def _sinc(x):
    """sin(x)/x, 1 at x = 0 (unnormalised)."""
    return np.sinc(np.asarray(x) / math.pi)


def _spherical_j1(x):
    """Spherical Bessel function j1(x) = (sin x - x cos x) / x^2; series x/3 - x^3/30 near 0."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-3
    safe = np.where(small, 1.0, x)
    exact = (np.sin(safe) - safe * np.cos(safe)) / safe ** 2
    return np.where(small, x / 3.0 - x ** 3 / 30.0, exact)


# --------------------------------------------------------------------------------------------
# Configuration records
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class VesselConfig:
    """The ``vessel`` section: hull data used by the wave loads (and the sail height for the wind).

    Defaults: Xiao & Jouffroy's 12 m yacht (Xiao & Jouffroy 2014; sitl/boats/xj12.yaml).
    """

    length_m: float = 12.0              # m, > 0: box-hull length L (waterline)
    beam_m: float = 3.6                 # m, > 0: box-hull beam B (paper y_bmax = 1.8 m half beam)
    displacement_kg: float = 25900.0    # kg, > 0: m; displaced volume V = m / rho_w
    water_density_kgpm3: float = 1025.0  # kg/m^3, > 0: rho_w
    metacentric_height_m: float = 1.84  # m, > 0: GM_t, equivalent of the a/b righting fit
    surge_added_mass_kg: float = 970.0   # kg, >= 0: a11 = -X_udot; diffraction load a11 a_w
    sway_added_mass_kg: float = 17430.0  # kg, >= 0: a22 = -Y_vdot; diffraction load a22 a_w
    sail_height_m: float = 11.58        # m, > 0: sail CoE height |z_s|, where the wind is given

    def __post_init__(self):
        for name in ("length_m", "beam_m", "displacement_kg", "water_density_kgpm3",
                     "metacentric_height_m", "sail_height_m"):
            if not float(getattr(self, name)) > 0.0:
                raise ValueError(f"vessel.{name} must be > 0")
        for name in ("surge_added_mass_kg", "sway_added_mass_kg"):
            if not float(getattr(self, name)) >= 0.0:
                raise ValueError(f"vessel.{name} must be >= 0")

    @property
    def displaced_volume_m3(self) -> float:
        """V = m / rho_w, m^3."""
        return self.displacement_kg / self.water_density_kgpm3

    @property
    def box_draft_m(self) -> float:
        """Draft of the box hull with the yacht's displaced volume, V / (L B), m (0.585 m)."""
        return self.displaced_volume_m3 / (self.length_m * self.beam_m)


@dataclass(frozen=True)
class WaveLoadGains:
    """Multipliers on the computed wave loads, -, >= 0 (1 = the model as documented)."""

    surge: float = 1.0
    sway: float = 1.0
    roll: float = 1.0
    yaw: float = 1.0

    def __post_init__(self):
        for name in ("surge", "sway", "roll", "yaw"):
            if not float(getattr(self, name)) >= 0.0:
                raise ValueError(f"waves.load_gains.{name} must be >= 0")


@dataclass(frozen=True)
class WaveConfig:
    """The ``waves`` section of an environment configuration (docs/environment.md)."""

    enabled: bool = True
    sea_state: int = 5                  # Douglas / WMO code 0..9 -> Hs (band middle); default 5
    significant_height_m: float | None = None   # m, >= 0: overrides sea_state when given
    peak_period_s: float | None = None  # s, > 0; default sqrt(Hs) (5.75 - ln gamma) / 1.15
    # Direction the waves come FROM, deg; None: the wind's from_deg. Converted by
    # sitl.environment.from_to_toward.
    from_deg: float | None = None
    gamma: float = 3.3                  # -, [1, 7]: JONSWAP peak enhancement
    components: int = 100               # -, >= 1: cosines, one per log-spaced bin
    band_rad_s: tuple | None = None     # rad/s, [low, high]; None: [0.5, 4.0] * wp
    # True (default): surge, sway and yaw loads are the diffraction (added-mass) part only, the
    # part that drives motion relative to the water, which is what the plant's hydrodynamics
    # see. False: the total Froude-Krylov + diffraction load (a plant that also moves its
    # hydrodynamic reference with the wave orbital velocity would want this). Roll: always the
    # full effective-slope moment.
    relative_motion: bool = True
    load_gains: WaveLoadGains = dataclass_field(default_factory=WaveLoadGains)

    def __post_init__(self):
        significant_height_from_sea_state(self.sea_state)          # validates the code
        if self.significant_height_m is not None and not self.significant_height_m >= 0.0:
            raise ValueError("waves.significant_height_m must be >= 0")
        if self.peak_period_s is not None and not self.peak_period_s > 0.0:
            raise ValueError("waves.peak_period_s must be > 0")
        if not 1.0 <= self.gamma <= 7.0:
            raise ValueError("waves.gamma must be in [1, 7]")
        if int(self.components) < 1:
            raise ValueError("waves.components must be >= 1")
        object.__setattr__(self, "components", int(self.components))
        if self.band_rad_s is not None:
            low, high = (float(v) for v in self.band_rad_s)
            if not 0.0 < low < high:
                raise ValueError("waves.band_rad_s must be [low, high] with 0 < low < high")
            object.__setattr__(self, "band_rad_s", (low, high))

    @property
    def resolved_significant_height_m(self) -> float:
        """Hs used, m: significant_height_m if given, else from the sea-state code."""
        if self.significant_height_m is not None:
            return float(self.significant_height_m)
        return significant_height_from_sea_state(self.sea_state)


# --------------------------------------------------------------------------------------------
# Transfer amplitudes of the wave loads
# --------------------------------------------------------------------------------------------

def wave_load_transfer(wavenumber, amplitude, relative_direction: float, vessel: VesselConfig,
                       relative_motion: bool = True):
    """Load amplitudes of wave components on the box hull, per component, at one relative direction.

    For a component ``zeta = a cos(theta)`` at the hull centre, travelling at mu = beta - psi from
    the bow (mu = 0: following sea, pi/2: from port toward starboard, pi: head sea), with
    ``F = rho g V k a D(k)``, ``D(k) = (1 - e^{-kT}) / (kT)`` (Froude-Krylov depth decay over the
    box draft T), ``s_L = sinc(k L cos mu / 2)``, ``s_B = sinc(k B sin mu / 2)`` (pressure averaged
    over length and beam), and the load factors ``c_x = a11/m``, ``c_y = a22/m`` (relative motion:
    diffraction only) or ``1 + a11/m``, ``1 + a22/m`` (total: Froude-Krylov + diffraction):

    - surge ``X = -c_x F cos(mu) s_L s_B sin(theta)``
    - sway  ``Y = -c_y F sin(mu) s_L s_B sin(theta)``
    - roll  ``K = -GM_t F sin(mu) s_L s_B sin(theta)`` (effective wave slope; heels away from the
      crest, K > 0 heels to starboard)
    - yaw   ``N = F [c_y sin(mu) s_B (L/2) j1(k L cos mu / 2)
      - c_x cos(mu) s_L (B/2) j1(k B sin mu / 2)] cos(theta)``

    (j1 = spherical Bessel function; for long waves X -> -c_x m (w^2 a) cos mu, G. I. Taylor's
    force, and N -> rho g V k^2 a (c_y L^2 - c_x B^2)/12 sin mu cos mu.)

    Parameters
    ----------
    wavenumber, amplitude : numpy.ndarray
        k_i (rad/m) and a_i (m) of the components.
    relative_direction : float
        mu, rad.
    vessel : VesselConfig
    relative_motion : bool
        Diffraction part only in surge, sway and yaw (default), or the total load.

    Returns
    -------
    numpy.ndarray, shape (4, n)
        Rows X, Y, K (N, N, N m; coefficients of sin theta) and N (N m; coefficient of cos theta).
    """
    k = np.asarray(wavenumber, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    length, beam, draft = vessel.length_m, vessel.beam_m, vessel.box_draft_m
    mass = vessel.displacement_kg
    froude_krylov = 0.0 if relative_motion else 1.0
    surge_factor = froude_krylov + vessel.surge_added_mass_kg / mass   # Taylor diffraction a11/m
    sway_factor = froude_krylov + vessel.sway_added_mass_kg / mass
    cos_mu, sin_mu = math.cos(relative_direction), math.sin(relative_direction)
    kt = k * draft
    depth = -np.expm1(-kt) / kt
    force = vessel.water_density_kgpm3 * GRAVITY * vessel.displaced_volume_m3 * k * a * depth
    length_arg = 0.5 * k * length * cos_mu
    beam_arg = 0.5 * k * beam * sin_mu
    along, across = _sinc(length_arg), _sinc(beam_arg)
    averaged = force * along * across
    transfer = np.empty((4, k.size))
    transfer[0] = -surge_factor * cos_mu * averaged                      # (W9)
    transfer[1] = -sway_factor * sin_mu * averaged                       # (W10)
    transfer[2] = -vessel.metacentric_height_m * sin_mu * averaged       # (W11)
    transfer[3] = force * (sway_factor * sin_mu * across * 0.5 * length * _spherical_j1(length_arg)
                           - surge_factor * cos_mu * along * 0.5 * beam * _spherical_j1(beam_arg))
    # (W12): moment of the sway pressure along L and of the surge pressure across B.
    return transfer


# --------------------------------------------------------------------------------------------
# The wave model
# --------------------------------------------------------------------------------------------

class WaveModel:
    """Long-crested JONSWAP sea (docs W8) and its loads on the yacht (body frame, W9-W12).

    Parameters
    ----------
    config : WaveConfig
        The ``waves`` section (its ``from_deg`` is not read here).
    vessel : VesselConfig
    toward_rad : float
        Direction the waves travel toward, rad (from ``sitl.environment.from_to_toward``).
    generator : numpy.random.Generator
        Seeded stream for the component frequencies (drawn first) and phases.
    """

    # Resolution of the relative-direction table of transfer amplitudes, deg (linear
    # interpolation between rows; 1 deg keeps the interpolation error below 0.1 % of the RMS).
    DIRECTION_STEP_DEG = 1.0

    def __init__(self, config: WaveConfig, vessel: VesselConfig, toward_rad: float,
                 generator: np.random.Generator):
        self.config = config
        self.vessel = vessel
        self.toward_rad = float(toward_rad)
        self.significant_height_m = config.resolved_significant_height_m
        self.gamma = float(config.gamma)
        self.calm = (not config.enabled) or self.significant_height_m == 0.0
        hs = self.significant_height_m if self.significant_height_m > 0.0 else 1.0
        self.peak_period_s = (float(config.peak_period_s) if config.peak_period_s is not None
                              else default_peak_period(hs, self.gamma))
        self.peak_frequency = _TWO_PI / self.peak_period_s
        self.band_rad_s = (config.band_rad_s if config.band_rad_s is not None
                           else (0.5 * self.peak_frequency, 4.0 * self.peak_frequency))
        count = config.components
        frequencies, widths = log_spaced_bins(self.band_rad_s[0], self.band_rad_s[1], count,
                                              generator)
        phases = generator.uniform(0.0, _TWO_PI, count)
        spectrum = jonswap_spectrum(frequencies, self.significant_height_m, self.peak_period_s,
                                    self.gamma)
        self.frequencies = frequencies                               # rad/s
        self.wavenumbers = frequencies ** 2 / GRAVITY                # rad/m, deep water
        self.amplitudes = np.sqrt(2.0 * spectrum * widths)          # m
        self.phases = phases
        # Phase theta_i = [t, s, 1] @ rows, s = r . e_beta (distance along the propagation).
        self._phase_rows = np.vstack([frequencies, -self.wavenumbers, phases])
        self._point = np.array([0.0, 0.0, 1.0])
        self._theta = np.empty(count)
        # trig = [sin theta, cos theta]; the table rows multiply it. Its halves, made once.
        self._trig = np.empty(2 * count)
        self._sin_theta = self._trig[:count]
        self._cos_theta = self._trig[count:]
        self._result = np.empty(8)
        self._cos_beta = math.cos(self.toward_rad)
        self._sin_beta = math.sin(self.toward_rad)

        gains = config.load_gains
        gain = np.array([gains.surge, gains.sway, gains.roll, gains.yaw])
        rows = int(round(360.0 / self.DIRECTION_STEP_DEG))
        self._direction_step = _TWO_PI / rows
        table = np.zeros((2 if self.calm else rows + 1, 4, 2 * count))
        for row in range(0 if self.calm else rows + 1):   # a calm sea needs no table
            transfer = wave_load_transfer(self.wavenumbers, self.amplitudes,
                                          row * self._direction_step, vessel,
                                          config.relative_motion) * gain[:, None]
            table[row, :3, :count] = transfer[:3]     # X, Y, K multiply sin theta
            table[row, 3, count:] = transfer[3]       # N multiplies cos theta
        self._table = table
        # Views of rows (j, j + 1) as one (8, 2n) matrix, made once: one matmul per sample.
        self._row_pairs = [table[row:row + 2].reshape(8, 2 * count)
                           for row in range(table.shape[0] - 1)]
        self._last_row = len(self._row_pairs) - 1
        self._gain = gain

    @property
    def elevation_variance(self) -> float:
        """Variance of the synthesised elevation, sum a_i^2 / 2, m^2."""
        return float(0.5 * np.dot(self.amplitudes, self.amplitudes))

    def band_integral(self) -> float:
        """Integral of the JONSWAP spectrum over the synthesised band, m^2 (scipy quad)."""
        from scipy.integrate import quad

        return quad(lambda w: float(jonswap_spectrum(w, self.significant_height_m,
                                                     self.peak_period_s, self.gamma)),
                    self.band_rad_s[0], self.band_rad_s[1], limit=500,
                    points=[self.peak_frequency])[0]

    def elevation(self, t: float, north, east):
        """Sea surface elevation (m, up) at time t (s) and position(s) (north, east) m.

        ``north`` and ``east`` may be arrays of the same shape (e.g. a grid for a plot of the sea
        surface, the controller paper's Fig. 11b); a float is returned for scalar positions.
        """
        along = (np.asarray(north, dtype=float) * self._cos_beta
                 + np.asarray(east, dtype=float) * self._sin_beta)
        if self.calm:
            return 0.0 if along.ndim == 0 else np.zeros(along.shape)
        theta = (self.frequencies * t - np.multiply.outer(along, self.wavenumbers)
                 + self.phases)
        result = np.cos(theta) @ self.amplitudes
        return float(result) if along.ndim == 0 else result

    def elevation_series(self, times, north: float = 0.0, east: float = 0.0) -> np.ndarray:
        """Elevation at many times at one fixed point (tests, plots), m."""
        times = np.asarray(times, dtype=float).ravel()
        out = np.empty(times.shape)
        if self.calm:
            out[:] = 0.0
            return out
        offset = self.phases - self.wavenumbers * (north * self._cos_beta + east * self._sin_beta)
        for start in range(0, times.size, 8192):
            chunk = times[start:start + 8192]
            out[start:start + 8192] = np.cos(np.outer(chunk, self.frequencies) + offset) \
                @ self.amplitudes
        return out

    def loads(self, t: float, north: float, east: float, heading: float):
        """Wave loads in the body frame at time t (s), position (north, east) m, heading psi (rad).

        Returns
        -------
        tuple of 4 float
            X (N), Y (N), K (N m), N (N m): surge, sway, roll, yaw. Exactly 0 for a calm sea.
        """
        if self.calm:
            return 0.0, 0.0, 0.0, 0.0
        point = self._point
        point[0] = t
        point[1] = north * self._cos_beta + east * self._sin_beta
        theta = self._theta
        # ndarray.dot is np.dot (the same PyArray_MatrixProduct2 and BLAS call, so the same
        # bits) without np.dot's __array_function__ dispatch: about 1.5k instructions less per
        # call. Out arrays are given positionally (no keyword parsing).
        point.dot(self._phase_rows, theta)
        np.sin(theta, self._sin_theta)
        np.cos(theta, self._cos_theta)
        relative = (self.toward_rad - heading) % _TWO_PI           # mu in [0, 2 pi)
        position = relative / self._direction_step
        row = int(position)
        if row > self._last_row:
            row = self._last_row
        weight = position - row
        self._row_pairs[row].dot(self._trig, self._result)
        x0, y0, k0, n0, x1, y1, k1, n1 = self._result.tolist()
        keep = 1.0 - weight
        return (keep * x0 + weight * x1, keep * y0 + weight * y1,
                keep * k0 + weight * k1, keep * n0 + weight * n1)

    def load_rms(self, relative_direction: float) -> np.ndarray:
        """RMS of X, Y, K, N (N, N, N m, N m) at a fixed relative direction mu (rad).

        ``sqrt(sum_i H_i(mu)^2 / 2)``; independent of the boat's speed (forward speed changes the
        encounter frequencies, not the component amplitudes). Includes ``load_gains``.
        """
        if self.calm:
            return np.zeros(4)
        transfer = wave_load_transfer(self.wavenumbers, self.amplitudes, relative_direction,
                                      self.vessel, self.config.relative_motion) \
            * self._gain[:, None]
        return np.sqrt(0.5 * np.sum(transfer ** 2, axis=1))
