"""The simulator's environment: true wind, waves and current seen by the boat.

``Environment(config, seed).sample(t, north, east, heading) -> EnvSample`` (docs/architecture.md).
The configuration is the ``environment`` section of a scenario YAML; every key, unit, range and
default is documented in docs/environment.md and on the dataclasses in ``sitl.wind`` and
``sitl.waves``. Unknown keys are rejected, so a typo cannot silently fall back to a default.

Direction conventions (docs/architecture.md, paper-notes note 1):

- wind and waves are configured by the direction they come FROM (meteorological), in degrees;
  ``from_to_toward`` is the one function that turns such a direction into the "blows/travels
  toward" angle the models use (Xiao & Jouffroy alpha_tw); ``toward_to_from`` is its inverse for
  output;
- the current is configured by the direction it flows TOWARD (oceanographic convention).

Randomness: ``numpy.random.SeedSequence(seed)`` with one independent child stream per random
process (``STREAMS``), so the same seed gives a bit-identical series and switching one process on
or off, or changing its number of components, does not reshuffle the others.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from sitl.types import EnvSample
from sitl.waves import VesselConfig, WaveConfig, WaveModel
from sitl.wind import WindConfig, WindModel, wrap_angle

# EnvSample(...) through tuple.__new__: the same NamedTuple, without the Python-level __new__
# that NamedTuple generates (about 2k instructions less per sample).
_new_tuple = tuple.__new__

# Child streams of SeedSequence(seed), by spawn index. Append new processes at the end only.
STREAMS = ("gusts", "mean_speed", "direction", "waves", "field")


def from_to_toward(from_rad: float) -> float:
    """Direction a wind (or wave) blows TOWARD from the direction it comes FROM, rad in (-pi, pi].

    The only place where the user-facing "from" direction is converted (docs/architecture.md conventions):
    ``toward = wrap(from + pi)``. Wind from the north (0) blows toward pi.
    """
    return wrap_angle(from_rad + math.pi)


def toward_to_from(toward_rad: float) -> float:
    """Inverse of ``from_to_toward``: the direction it comes FROM, rad in (-pi, pi]."""
    return wrap_angle(toward_rad + math.pi)


@dataclasses.dataclass(frozen=True)
class CurrentConfig:
    """The ``current`` section: a uniform, steady water current."""

    speed_mps: float = 0.0    # m/s, >= 0
    # Direction the current flows TOWARD, deg clockwise from north (oceanographic convention).
    toward_deg: float = 0.0

    def __post_init__(self):
        if not self.speed_mps >= 0.0:
            raise ValueError("current.speed_mps must be >= 0")


@dataclasses.dataclass(frozen=True)
class EnvironmentConfig:
    """The whole ``environment`` section. Defaults reproduce the controller paper's Sec. 5 setting:
    8.5 m/s wind toward north (from 180 deg) with NORSOK gusts, JONSWAP sea state 5, no current,
    no wind field."""

    wind: WindConfig = dataclasses.field(default_factory=WindConfig)
    waves: WaveConfig = dataclasses.field(default_factory=WaveConfig)
    current: CurrentConfig = dataclasses.field(default_factory=CurrentConfig)
    vessel: VesselConfig = dataclasses.field(default_factory=VesselConfig)

    @classmethod
    def from_dict(cls, config: Mapping | None) -> "EnvironmentConfig":
        """Build and validate from a (YAML) mapping; missing keys take their defaults."""
        return _build(cls, config, "")


def _coerce(value, default, where: str):
    """Convert a YAML value to the type of the field's default (bool, int, float, tuple)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{where} must be true or false, got {value!r}")
        return value
    if isinstance(default, tuple) or (default is None and isinstance(value, (list, tuple))):
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ValueError(f"{where} must be a list [low, high], got {value!r}")
        return tuple(float(v) for v in value)
    if value is None:
        if default is None:
            return None
        raise ValueError(f"{where} must not be null")
    if isinstance(value, bool):
        raise ValueError(f"{where} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a number, got {value!r}") from None
    if isinstance(default, int):
        if not number.is_integer():
            raise ValueError(f"{where} must be an integer, got {value!r}")
        return int(number)
    return number


def _build(cls, raw, where: str):
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        name = where.rstrip(".") or "section"
        raise ValueError(f"environment {name} must be a mapping, got {raw!r}")
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise ValueError(f"unknown environment key(s) {', '.join(where + k for k in unknown)}; "
                         f"known under '{where or '(top)'}': {', '.join(sorted(known))}")
    values = {}
    for name, value in raw.items():
        spec = known[name]
        default = (spec.default if spec.default is not dataclasses.MISSING
                   else spec.default_factory())
        if dataclasses.is_dataclass(default):
            values[name] = _build(type(default), value, f"{where}{name}.")
        else:
            values[name] = _coerce(value, default, where + name)
    return cls(**values)


def _seed_sequence(seed) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, np.random.Generator):
        return np.random.SeedSequence(int(seed.integers(0, 2 ** 63)))
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer or a SeedSequence, got {seed!r}")
    return np.random.SeedSequence(int(seed))


class Environment:
    """Wind, waves and current for the plant.

    Parameters
    ----------
    config : dict
        The scenario's ``environment`` section (see docs/environment.md); ``{}`` gives the
        paper's defaults.
    seed : int or numpy.random.SeedSequence or numpy.random.Generator
        Master seed. Each random process gets its own child ``SeedSequence`` (``STREAMS``).

    Notes
    -----
    ``sample`` must be called with non-decreasing t: the slowly varying processes advance on
    their own fixed internal step (``wind.slow_process_step_s``) as t grows, so the result at a
    given t does not depend on how often or at which times sample was called before.
    """

    def __init__(self, config: Mapping | None, seed):
        self.config = config if isinstance(config, EnvironmentConfig) else \
            EnvironmentConfig.from_dict(config)
        root = _seed_sequence(seed)
        self.streams = {
            name: np.random.default_rng(np.random.SeedSequence(
                root.entropy, spawn_key=tuple(root.spawn_key) + (index,),
                pool_size=root.pool_size))
            for index, name in enumerate(STREAMS)}
        cfg = self.config
        self.wind_toward_mean = from_to_toward(math.radians(cfg.wind.from_deg))
        waves_from_deg = cfg.waves.from_deg if cfg.waves.from_deg is not None else cfg.wind.from_deg
        self.waves_toward = from_to_toward(math.radians(waves_from_deg))
        self.wind = WindModel(cfg.wind, self.wind_toward_mean, cfg.vessel.sail_height_m,
                              self.streams)
        self.waves = WaveModel(cfg.waves, cfg.vessel, self.waves_toward, self.streams["waves"])
        current_toward = math.radians(cfg.current.toward_deg)
        self.current_north = cfg.current.speed_mps * math.cos(current_toward)
        self.current_east = cfg.current.speed_mps * math.sin(current_toward)
        self._waves_on = not self.waves.calm
        self._last_time = -math.inf

    def sample(self, t: float, north: float, east: float, heading: float) -> EnvSample:
        """The environment at time t and the boat's position and heading.

        Parameters
        ----------
        t : float
            Simulation time, s (non-decreasing between calls).
        north, east : float
            Boat position in the local NED frame, m.
        heading : float
            Boat heading psi, rad (needed to express the wave loads in the body frame).

        Returns
        -------
        EnvSample
            Wind speed at sail height (m/s) and toward-angle (rad), current (m/s, NED), wave
            forces X, Y (N) and moments K, N (N m) in the body frame.
        """
        if t < self._last_time:
            raise ValueError(f"Environment.sample: time went backwards ({t} < {self._last_time})")
        self._last_time = t
        speed, toward = self.wind.sample(t, north, east)
        if self._waves_on:
            surge, sway, roll, yaw = self.waves.loads(t, north, east, heading)
            return _new_tuple(EnvSample, (speed, toward, self.current_north, self.current_east,
                                          surge, sway, roll, yaw))
        return _new_tuple(EnvSample, (speed, toward, self.current_north, self.current_east,
                                      0.0, 0.0, 0.0, 0.0))

    def summary(self) -> dict:
        """Resolved model values (for logs and docs): speeds, spectra, bands, variances."""
        wind, waves = self.wind, self.waves
        gust = wind.gusts
        return {
            "wind_mean_speed_10m_mps": wind.mean_speed_10m,
            "wind_mean_speed_sail_mps": wind.mean_speed_sail,
            "wind_mean_toward_deg": math.degrees(self.wind_toward_mean),
            "gust_band_hz": wind.config.gust_band_hz,
            "gust_variance_m2ps2": gust.variance if gust is not None else 0.0,
            "gust_band_integral_m2ps2": gust.band_integral() if gust is not None else 0.0,
            "mean_speed_std_mps": wind.mean_speed_std,
            "waves_significant_height_m": waves.significant_height_m,
            "waves_peak_period_s": waves.peak_period_s,
            "waves_band_rad_s": waves.band_rad_s,
            "waves_toward_deg": math.degrees(self.waves_toward),
            "wave_elevation_variance_m2": 0.0 if waves.calm else waves.elevation_variance,
            "current_north_mps": self.current_north,
            "current_east_mps": self.current_east,
        }
