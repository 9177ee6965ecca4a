"""True wind for the simulator: NORSOK mean profile and gust spectrum, slowly varying mean speed and
direction, and an optional slowly varying two-dimensional wind field.

Everything in this module works with the direction the wind blows TOWARD (``toward``, rad,
clockwise from north), the Xiao & Jouffroy ``alpha_tw`` convention. The user-facing "from"
direction of the configuration (``WindConfig.from_deg``) is never read here:
``sitl.environment.from_to_toward`` converts it, once, and hands the toward angle in.

Models (see docs/environment.md for the full derivation and the numbers):

- Mean profile, NORSOK N-003 (NORSOK N-003):
  ``U(z) = U0 [1 + C ln(z / 10 m)]``, ``C = 5.73e-2 sqrt(1 + 0.148 U0)``, U0 = 1-hour mean at 10 m.
- Gusts, NORSOK N-003 spectrum (sec. 7.3), one-sided, m^2/s^2 per Hz:
  ``S(f) = 320 (U0/10)^2 (z/10)^0.45 / (1 + f~^n)^(5/(3n))``,
  ``f~ = 172 f (z/10)^(2/3) (U0/10)^(-3/4)``, ``n = 0.468``,
  synthesised as ``u_g(t) = sum_i sqrt(2 S(f_i) df_i) cos(2 pi f_i t + phi_i)`` on a
  log-spaced band with one seeded frequency per bin and seeded uniform phases.
- Slowly varying mean speed and direction: first-order Gauss-Markov processes
  ``dx/dt = -x / T + w`` (sec. 7.3), discretised exactly on a fixed internal step.
- Wind field (controller paper Fig. 11a): a sum of a few plane waves in (north, east, t) with
  wavelengths of hundreds of metres and periods of minutes, for speed and for direction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field

import numpy as np

# NORSOK N-003 constants (NORSOK N-003).
NORSOK_REFERENCE_HEIGHT_M = 10.0      # m, height of the 1-hour mean U0
NORSOK_PROFILE_C0 = 5.73e-2           # -, C = C0 sqrt(1 + C1 U0)
NORSOK_PROFILE_C1 = 0.148             # s/m
NORSOK_SPECTRUM_LEVEL = 320.0         # m^2/s^2 per Hz, at U0 = 10 m/s and z = 10 m
NORSOK_SPECTRUM_FREQ_SCALE = 172.0    # s, f~ = 172 f (z/10)^(2/3) (U0/10)^(-3/4)
NORSOK_SPECTRUM_N = 0.468             # -, exponent n; the outer exponent is 5/(3n)

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle to (-pi, pi], rad.

    Not :func:`navlib.angles.wrap_pi`: fmod(angle + pi) - pi rounds the angle to the ulp of pi
    (up to 2e-16 rad off the exact remainder), and the plant's wind direction has always been
    wrapped this way; switching changes the full-length runs' summaries at 1e-8 (recorded in
    tests/data/identity.json). Kept until the identity baseline is recorded afresh.
    """
    wrapped = math.fmod(angle + math.pi, _TWO_PI)
    if wrapped <= 0.0:
        wrapped += _TWO_PI
    return wrapped - math.pi


# --------------------------------------------------------------------------------------------
# NORSOK N-003 mean profile and gust spectrum
# --------------------------------------------------------------------------------------------

def norsok_profile_factor(mean_speed_10m: float, height_m: float) -> float:
    """NORSOK N-003 mean-profile factor ``U(z)/U0 = 1 + C ln(z/10)`` (sec. 7.3; docs W1).

    Parameters
    ----------
    mean_speed_10m : float
        U0, the 1-hour mean wind speed at 10 m, m/s (>= 0).
    height_m : float
        Height above the sea surface, m (> 0).

    Returns
    -------
    float
        U(z) / U0, dimensionless.
    """
    coefficient = NORSOK_PROFILE_C0 * math.sqrt(1.0 + NORSOK_PROFILE_C1 * mean_speed_10m)
    return 1.0 + coefficient * math.log(height_m / NORSOK_REFERENCE_HEIGHT_M)


def norsok_speed_10m(speed_mps: float, height_m: float) -> float:
    """Invert the NORSOK profile: the 10 m mean U0 that gives ``speed_mps`` at ``height_m``.

    ``U(z) = U0 [1 + C(U0) ln(z/10)]`` is strictly increasing in U0 for the heights used here
    (1-200 m), so a few Newton iterations from U0 = U(z) converge to machine precision.

    Parameters
    ----------
    speed_mps : float
        Mean wind speed at ``height_m``, m/s (>= 0).
    height_m : float
        Height of that speed, m (> 0).

    Returns
    -------
    float
        U0, m/s.
    """
    if speed_mps <= 0.0:
        return 0.0
    log_height = math.log(height_m / NORSOK_REFERENCE_HEIGHT_M)
    u0 = speed_mps
    for _ in range(50):
        root = math.sqrt(1.0 + NORSOK_PROFILE_C1 * u0)
        residual = u0 * (1.0 + NORSOK_PROFILE_C0 * root * log_height) - speed_mps
        slope = 1.0 + NORSOK_PROFILE_C0 * log_height * (root + 0.5 * NORSOK_PROFILE_C1 * u0 / root)
        step = residual / slope
        u0 -= step
        if abs(step) <= 1e-13 * max(1.0, u0):
            break
    return u0


def norsok_gust_spectrum(frequency_hz, mean_speed_10m: float, height_m: float):
    """NORSOK N-003 one-sided gust spectrum of the longitudinal wind speed (sec. 7.3; docs W2).

    ``S(f) = 320 (U0/10)^2 (z/10)^0.45 / (1 + f~^n)^(5/(3n))`` with
    ``f~ = 172 f (z/10)^(2/3) (U0/10)^(-3/4)`` and ``n = 0.468``.

    Parameters
    ----------
    frequency_hz : float or numpy.ndarray
        Frequency f, Hz (>= 0).
    mean_speed_10m : float
        U0, 1-hour mean wind speed at 10 m, m/s (> 0).
    height_m : float
        Height z, m (> 0).

    Returns
    -------
    float or numpy.ndarray
        S(f), (m/s)^2 per Hz.
    """
    speed_ratio = mean_speed_10m / 10.0
    height_ratio = height_m / 10.0
    reduced = (NORSOK_SPECTRUM_FREQ_SCALE * np.asarray(frequency_hz, dtype=float)
               * height_ratio ** (2.0 / 3.0) * speed_ratio ** -0.75)
    level = NORSOK_SPECTRUM_LEVEL * speed_ratio ** 2 * height_ratio ** 0.45
    n = NORSOK_SPECTRUM_N
    return level / (1.0 + reduced ** n) ** (5.0 / (3.0 * n))


# --------------------------------------------------------------------------------------------
# Configuration records
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MeanSpeedVariationConfig:
    """Slowly varying mean wind speed: a clipped first-order Gauss-Markov deviation (sec. 7.3).

    Its stationary variance adds to the gust variance (docs/environment.md, "variance budget").
    """

    enabled: bool = True
    # Stationary standard deviation of the deviation, m/s, >= 0. None (default): the NORSOK gust
    # variance below the synthesised band, sqrt(int_0^f_low S(f) df), so that the gust band plus
    # this process carry the NORSOK variance up to f_high (0.47 m/s at 8.5 m/s, 11.58 m).
    std_mps: float | None = None
    # Time constant T of dx/dt = -x/T + w, s, > 0; default 300 s (periods of several minutes,
    # below the gust band's lower edge 0.005 Hz: 6.7 % of its variance lies inside the band).
    time_constant_s: float = 300.0
    # Clip limits of the mean speed at sail height, m/s; None: mean -+ 3 std (lower limit >= 0).
    min_mps: float | None = None
    max_mps: float | None = None

    def __post_init__(self):
        if self.std_mps is not None and not self.std_mps >= 0.0:
            raise ValueError("wind.mean_speed_variation.std_mps must be >= 0")
        if not self.time_constant_s > 0.0:
            raise ValueError("wind.mean_speed_variation.time_constant_s must be > 0")


@dataclass(frozen=True)
class WindFieldConfig:
    """Slowly varying two-dimensional wind field over the sailing area (controller paper Fig. 11a).

    Speed and direction perturbations, each a sum of ``modes`` plane waves
    ``A cos(k . r - Omega t + phase)`` with seeded directions, wavelengths and periods.
    """

    enabled: bool = False
    speed_std_mps: float = 1.0          # m/s, >= 0: standard deviation of the speed perturbation
    direction_std_deg: float = 10.0     # deg, >= 0: standard deviation of the direction change
    wavelength_range_m: tuple = (300.0, 2000.0)   # m, 0 < min <= max: log-uniform wavelengths
    period_range_s: tuple = (120.0, 900.0)        # s, 0 < min <= max: log-uniform periods
    modes: int = 8                      # -, >= 1: plane waves per quantity

    def __post_init__(self):
        for name in ("wavelength_range_m", "period_range_s"):
            low, high = (float(v) for v in getattr(self, name))
            if not 0.0 < low <= high:
                raise ValueError(f"wind.field.{name} must be [min, max] with 0 < min <= max")
            object.__setattr__(self, name, (low, high))
        if self.speed_std_mps < 0.0 or self.direction_std_deg < 0.0:
            raise ValueError("wind.field standard deviations must be >= 0")
        if int(self.modes) < 1:
            raise ValueError("wind.field.modes must be >= 1")
        object.__setattr__(self, "modes", int(self.modes))


@dataclass(frozen=True)
class WindConfig:
    """The ``wind`` section of an environment configuration (docs/environment.md)."""

    # Mean wind speed at reference_height_m, m/s, >= 0. 0 means calm: every wind process is off
    # and the speed is exactly 0. Default 8.5 m/s (controller paper Sec. 5).
    speed_mps: float = 8.5
    # Direction the wind comes FROM, deg clockwise from north (meteorological). Default 180 deg:
    # the paper's psi_tw = 0 is the direction it blows toward (paper-notes note 1). Converted to
    # the toward angle by sitl.environment.from_to_toward only; this module never reads it.
    from_deg: float = 180.0
    # Height of speed_mps above the sea, m, in [1, 200]; default = sail CoE height 11.58 m
    # (Xiao & Jouffroy z_s). Converted to sail height with the NORSOK profile.
    reference_height_m: float = 11.58
    gusts: bool = True                  # NORSOK gusts on/off
    gust_band_hz: tuple = (0.005, 1.0)  # Hz, 0 < low < high: synthesised gust band
    gust_components: int = 100          # -, >= 1: cosines, one per log-spaced bin
    # Slowly varying direction: Gauss-Markov deviation of the toward angle, stationary std, deg
    # (>= 0, default 5 deg), and time constant, s (> 0, default 300 s).
    direction_std_deg: float = 5.0
    direction_time_constant_s: float = 300.0
    # Fixed internal step of the Gauss-Markov processes, s, in (0, 10]; results do not depend on
    # how often Environment.sample is called (docs/environment.md, "time").
    slow_process_step_s: float = 0.1
    mean_speed_variation: MeanSpeedVariationConfig = dataclass_field(
        default_factory=MeanSpeedVariationConfig)
    field: WindFieldConfig = dataclass_field(default_factory=WindFieldConfig)

    def __post_init__(self):
        object.__setattr__(self, "speed_mps", float(self.speed_mps))
        object.__setattr__(self, "from_deg", float(self.from_deg))
        if not self.speed_mps >= 0.0:
            raise ValueError("wind.speed_mps must be >= 0")
        if not 1.0 <= float(self.reference_height_m) <= 200.0:
            raise ValueError("wind.reference_height_m must be in [1, 200] m")
        low, high = (float(v) for v in self.gust_band_hz)
        if not 0.0 < low < high:
            raise ValueError("wind.gust_band_hz must be [low, high] with 0 < low < high")
        object.__setattr__(self, "gust_band_hz", (low, high))
        if int(self.gust_components) < 1:
            raise ValueError("wind.gust_components must be >= 1")
        object.__setattr__(self, "gust_components", int(self.gust_components))
        if not self.direction_std_deg >= 0.0 or not self.direction_time_constant_s > 0.0:
            raise ValueError("wind.direction_std_deg must be >= 0 and "
                             "wind.direction_time_constant_s > 0")
        if not 0.0 < self.slow_process_step_s <= 10.0:
            raise ValueError("wind.slow_process_step_s must be in (0, 10] s")


# --------------------------------------------------------------------------------------------
# Building blocks
# --------------------------------------------------------------------------------------------

class GaussMarkovProcess:
    """First-order Gauss-Markov process on a fixed time grid, exact discretisation, clipped (W4).

    ``dx/dt = -x / T + w`` with white noise w scaled to a stationary standard deviation sigma
    (NORSOK N-003). Exactly discretised on the grid ``t_j = j h``
    (deviation from Fossen's Euler form, which depends on the step):
    ``x_{j+1} = e^{-h/T} x_j + sigma sqrt(1 - e^{-2h/T}) n_j``, ``n_j ~ N(0, 1)``, then clipped
    to [lower, upper]. Between grid points the value is interpolated linearly, so ``value(t)``
    is a pure function of t and the seed, whatever the sequence of calls. Starts at x_0 = 0.

    Parameters
    ----------
    std : float
        Stationary standard deviation sigma (unit of x), >= 0.
    time_constant_s : float
        T, s, > 0.
    step_s : float
        Grid step h, s, > 0.
    generator : numpy.random.Generator
        Source of the n_j (drawn in fixed blocks, so the sequence is fixed by the seed).
    lower, upper : float
        Clip limits of x.
    """

    _BLOCK = 4096  # normals drawn per refill

    def __init__(self, std: float, time_constant_s: float, step_s: float,
                 generator: np.random.Generator, lower: float = -math.inf,
                 upper: float = math.inf):
        self.step_s = float(step_s)
        self.decay = math.exp(-self.step_s / time_constant_s)
        self.noise_gain = std * math.sqrt(-math.expm1(-2.0 * self.step_s / time_constant_s))
        self.lower = float(lower)
        self.upper = float(upper)
        self._generator = generator
        self._normals: list[float] = []   # a block of n_j as Python floats (the same values)
        self._next_normal = 0
        self._index = 0            # grid index j of _value_now
        self._value_now = 0.0      # x_j
        self._value_next = self._advance(0.0)   # x_{j+1}
        self._last_time = 0.0

    def _advance(self, value: float) -> float:
        if self._next_normal >= len(self._normals):
            self._normals = self._generator.standard_normal(self._BLOCK).tolist()
            self._next_normal = 0
        normal = self._normals[self._next_normal]
        self._next_normal += 1
        value = self.decay * value + self.noise_gain * normal
        # Clip to [lower, upper]: the comparisons of min(max(value, lower), upper).
        if self.lower > value:
            value = self.lower
        if self.upper < value:
            value = self.upper
        return value

    def value(self, t: float) -> float:
        """The process at time t, s (t >= 0 and non-decreasing between calls)."""
        if t < self._last_time:
            raise ValueError(f"time went backwards: {t} < {self._last_time}")
        self._last_time = t
        position = t / self.step_s
        while position >= self._index + 1:
            self._index += 1
            self._value_now = self._value_next
            self._value_next = self._advance(self._value_next)
        fraction = position - self._index
        return self._value_now + fraction * (self._value_next - self._value_now)


def log_spaced_bins(low: float, high: float, count: int, generator: np.random.Generator):
    """Split [low, high] into ``count`` log-spaced bins and draw one frequency in each.

    A seeded frequency uniform within each bin (instead of the bin centre) keeps the sum of
    cosines from repeating with the period of a common frequency step.

    Returns
    -------
    frequencies, widths : numpy.ndarray
        One frequency per bin and the bin widths (same unit as low, high).
    """
    edges = np.geomspace(low, high, count + 1)
    widths = np.diff(edges)
    frequencies = edges[:-1] + generator.random(count) * widths
    return frequencies, widths


class GustSeries:
    """NORSOK gust speed at sail height as a sum of cosines (sec. 7.3; docs W3).

    ``u_g(t) = sum_i a_i cos(2 pi f_i t + phi_i)``, ``a_i = sqrt(2 S(f_i) df_i)``,
    f_i one seeded frequency per log-spaced bin of [f_low, f_high], phi_i ~ U[0, 2 pi).
    Its variance is ``sum_i S(f_i) df_i``, a stratified estimate of the integral of S over the band.

    Parameters
    ----------
    mean_speed_10m : float
        U0 for the spectrum, m/s (> 0).
    height_m : float
        Height at which the gusts are wanted (sail CoE), m.
    band_hz : (float, float)
        Synthesised band, Hz.
    components : int
        Number of cosines.
    generator : numpy.random.Generator
        Seeded stream for the frequencies (drawn first) and phases.
    """

    def __init__(self, mean_speed_10m: float, height_m: float, band_hz, components: int,
                 generator: np.random.Generator):
        self.mean_speed_10m = float(mean_speed_10m)
        self.height_m = float(height_m)
        self.band_hz = (float(band_hz[0]), float(band_hz[1]))
        frequencies, widths = log_spaced_bins(self.band_hz[0], self.band_hz[1], components,
                                              generator)
        phases = generator.uniform(0.0, _TWO_PI, components)
        spectrum = norsok_gust_spectrum(frequencies, self.mean_speed_10m, self.height_m)
        self.frequencies_hz = frequencies
        self.amplitudes = np.sqrt(2.0 * spectrum * widths)       # m/s
        self.angular_frequencies = _TWO_PI * frequencies         # rad/s
        self.phases = phases
        # Phase = [t, 1] @ rows, one column per cosine (one numpy call).
        self._phase_rows = np.vstack([self.angular_frequencies, phases])
        self._point = np.array([0.0, 1.0])
        self._work = np.empty(components)

    @property
    def variance(self) -> float:
        """Variance of the synthesised series, sum a_i^2 / 2, (m/s)^2."""
        return float(0.5 * np.dot(self.amplitudes, self.amplitudes))

    def band_integral(self) -> float:
        """Integral of the NORSOK spectrum over the synthesised band, (m/s)^2 (scipy quad)."""
        from scipy.integrate import quad

        return quad(lambda f: float(norsok_gust_spectrum(f, self.mean_speed_10m, self.height_m)),
                    self.band_hz[0], self.band_hz[1], limit=500)[0]

    def value(self, t: float) -> float:
        """Gust speed at time t, m/s (one numpy call per stage, no allocation)."""
        work = self._work
        self._point[0] = t
        # ndarray.dot is np.dot (the same PyArray_MatrixProduct2 and BLAS call, so the same
        # bits) without np.dot's __array_function__ dispatch; out given positionally (no
        # keyword parsing).
        self._point.dot(self._phase_rows, work)
        np.cos(work, work)
        return float(self.amplitudes.dot(work))

    def series(self, times) -> np.ndarray:
        """Gust speed at many times at once (for tests and plots), m/s."""
        times = np.asarray(times, dtype=float)
        out = np.empty(times.shape)
        for start in range(0, times.size, 8192):
            chunk = times.ravel()[start:start + 8192]
            out.ravel()[start:start + 8192] = np.cos(
                np.outer(chunk, self.angular_frequencies) + self.phases) @ self.amplitudes
        return out


class WindField:
    """Slowly varying 2-D perturbation of wind speed and direction (paper Fig. 11a; docs W5).

    ``dU(r, t) = sum_j A_U cos(k_j . r - Omega_j t + phi_j)``, ``A_U = sigma_U sqrt(2 / J)``, and
    the same with independent draws for the direction. Each k_j has a uniform random direction and
    a log-uniform wavelength, each Omega_j a log-uniform period; the variance at any point is
    sigma^2 (sum of J equal-amplitude cosines with independent phases).

    Parameters
    ----------
    config : WindFieldConfig
    generator : numpy.random.Generator
    """

    def __init__(self, config: WindFieldConfig, generator: np.random.Generator):
        modes = config.modes
        quantities = 2                                   # speed, direction
        count = quantities * modes
        headings = generator.uniform(0.0, _TWO_PI, count)
        wavelengths = np.exp(generator.uniform(*np.log(config.wavelength_range_m), count))
        periods = np.exp(generator.uniform(*np.log(config.period_range_s), count))
        phases = generator.uniform(0.0, _TWO_PI, count)
        wavenumbers = _TWO_PI / wavelengths
        # Phase = [north, east, t, 1] @ coefficients, one column per plane wave.
        self._coefficients = np.vstack([wavenumbers * np.cos(headings),
                                        wavenumbers * np.sin(headings),
                                        -_TWO_PI / periods,
                                        phases])
        amplitude_speed = config.speed_std_mps * math.sqrt(2.0 / modes)
        amplitude_direction = math.radians(config.direction_std_deg) * math.sqrt(2.0 / modes)
        self._amplitudes = np.zeros((2, count))
        self._amplitudes[0, :modes] = amplitude_speed
        self._amplitudes[1, modes:] = amplitude_direction
        self._point = np.empty(4)
        self._point[3] = 1.0
        self._work = np.empty(count)
        self._result = np.empty(2)

    def perturbation(self, t: float, north: float, east: float) -> tuple[float, float]:
        """Speed (m/s) and direction (rad) perturbation at (north, east) m and time t s."""
        point = self._point
        point[0] = north
        point[1] = east
        point[2] = t
        work = self._work
        point.dot(self._coefficients, work)      # as np.dot, without its dispatch (GustSeries)
        np.cos(work, work)
        self._amplitudes.dot(work, self._result)
        return float(self._result[0]), float(self._result[1])

    def perturbation_grid(self, t: float, north, east):
        """Speed (m/s) and direction (rad) perturbations on arrays of positions (north, east) m,
        e.g. a grid for a map of the field (controller paper Fig. 11a)."""
        north = np.asarray(north, dtype=float)
        east = np.asarray(east, dtype=float)
        coefficients = self._coefficients
        phase = (np.multiply.outer(north, coefficients[0])
                 + np.multiply.outer(east, coefficients[1])
                 + (coefficients[2] * t + coefficients[3]))
        values = np.cos(phase) @ self._amplitudes.T
        return values[..., 0], values[..., 1]


# --------------------------------------------------------------------------------------------
# The wind model
# --------------------------------------------------------------------------------------------

class WindModel:
    """True wind at sail height: NORSOK mean + gusts + slowly varying mean and direction + field.

    ``speed(t, r) = max(0, U_s + dU_gm(t) + u_g(t) + dU_field(r, t))`` and
    ``toward(t, r) = wrap(alpha_0 + dpsi_gm(t) + dpsi_field(r, t))``, where U_s is the mean at sail
    height from the NORSOK profile.

    Parameters
    ----------
    config : WindConfig
        The ``wind`` section (its ``from_deg`` is not read here).
    mean_toward_rad : float
        Mean direction the wind blows TOWARD, rad (from ``sitl.environment.from_to_toward``).
    sail_height_m : float
        Height at which the wind is wanted (sail CoE |z_s|), m.
    streams : dict of str -> numpy.random.Generator
        Independent seeded streams ``"gusts"``, ``"mean_speed"``, ``"direction"``, ``"field"``.
    """

    def __init__(self, config: WindConfig, mean_toward_rad: float, sail_height_m: float,
                 streams: dict):
        self.config = config
        self.mean_toward_rad = wrap_angle(mean_toward_rad)
        self.sail_height_m = float(sail_height_m)
        self.calm = config.speed_mps == 0.0
        # NORSOK profile (sec. 7.3): reference-height speed -> U0 at 10 m -> mean at sail height.
        self.mean_speed_10m = norsok_speed_10m(config.speed_mps, config.reference_height_m)
        self.mean_speed_sail = self.mean_speed_10m * norsok_profile_factor(self.mean_speed_10m,
                                                                           self.sail_height_m)
        if self.calm:
            self.mean_speed_sail = 0.0
        step = config.slow_process_step_s

        self.gusts = None
        if config.gusts and not self.calm:
            self.gusts = GustSeries(self.mean_speed_10m, self.sail_height_m, config.gust_band_hz,
                                    config.gust_components, streams["gusts"])

        variation = config.mean_speed_variation
        self.mean_speed_process = None
        self.mean_speed_std = 0.0
        if variation.enabled and not self.calm:
            std = variation.std_mps
            if std is None:
                std = math.sqrt(self.norsok_variance_below_band())
            self.mean_speed_std = std
            lower = variation.min_mps
            upper = variation.max_mps
            lower = max(0.0, self.mean_speed_sail - 3.0 * std) if lower is None else lower
            upper = self.mean_speed_sail + 3.0 * std if upper is None else upper
            if not lower <= self.mean_speed_sail <= upper:
                raise ValueError("wind.mean_speed_variation: min_mps <= mean <= max_mps required")
            if std > 0.0:
                # The process is the deviation from the mean; clip limits shifted accordingly.
                self.mean_speed_process = GaussMarkovProcess(
                    std, variation.time_constant_s, step, streams["mean_speed"],
                    lower - self.mean_speed_sail, upper - self.mean_speed_sail)

        self.direction_process = None
        if config.direction_std_deg > 0.0 and not self.calm:
            self.direction_process = GaussMarkovProcess(
                math.radians(config.direction_std_deg), config.direction_time_constant_s, step,
                streams["direction"])

        self.field = None
        if config.field.enabled and not self.calm:
            self.field = WindField(config.field, streams["field"])

    def norsok_variance_below_band(self) -> float:
        """Integral of the NORSOK spectrum from 0 to the gust band's lower edge, (m/s)^2."""
        if self.mean_speed_10m <= 0.0:
            return 0.0
        from scipy.integrate import quad

        return quad(lambda f: float(norsok_gust_spectrum(f, self.mean_speed_10m,
                                                         self.sail_height_m)),
                    0.0, self.config.gust_band_hz[0], limit=500)[0]

    def sample(self, t: float, north: float, east: float) -> tuple[float, float]:
        """Wind at time t (s, non-decreasing) and position (north, east) m.

        Returns
        -------
        speed : float
            True wind speed at sail height, m/s (>= 0).
        toward : float
            Direction the wind blows toward, rad, in (-pi, pi].
        """
        if self.calm:
            return 0.0, self.mean_toward_rad
        speed = self.mean_speed_sail
        toward = self.mean_toward_rad
        if self.mean_speed_process is not None:
            speed += self.mean_speed_process.value(t)
        if self.gusts is not None:
            speed += self.gusts.value(t)
        if self.direction_process is not None:
            toward += self.direction_process.value(t)
        if self.field is not None:
            field_speed, field_direction = self.field.perturbation(t, north, east)
            speed += field_speed
            toward += field_direction
        return max(speed, 0.0), wrap_angle(toward)
