"""The boat's sensors: GPS, compass/AHRS and masthead anemometer, sampled from the plant.

``SensorSuite.poll(t, state, env, plant_outputs)`` is called once per physics step. It returns the
measurements whose release time (sample instant + latency) has come, in time order. This is what a
real boat's sensor board delivers; the autopilot never sees the plant's state directly.

Sampling
--------
Each sensor samples on its own fixed grid ``t_k = k / rate_hz`` (k integer), so sample instants do
not depend on the caller's step. The first instant is the first grid point at or after the first
``poll`` time. A sample due at ``t_k`` is computed in the first ``poll`` with ``t >= t_k`` from the
state passed to that call: with a caller step finer than or equal to the sensor period the value
is at most one caller step late (exact when the step divides the period); with a coarser step,
every due instant is still sampled (its own noise, its own ``time_s = t_k``) from the latest state.
Comparisons use a tolerance of ``TIME_TOLERANCE_S`` (1 ns) so that a caller accumulating
``t += dt`` hits the grid. Measurements carry ``time_s = t_k`` (the instant they describe); they
are released at ``t_k + latency_s``. The returned list is ordered by release time, ties by sample
time, then GPS, AHRS, anemometer.

Noise
-----
- GPS position: a first-order Gauss-Markov error per axis (exponentially correlated, stationary
  std ``position_drift_m``, correlation time ``position_drift_time_s``), discretised exactly at
  the GPS rate, ``e_{k+1} = a e_k + sigma sqrt(1 - a^2) w_k`` with ``a = exp(-T_s / tau)``, and
  started from its stationary distribution; plus white noise ``position_noise_m``. A receiver's
  error wanders over tens of seconds (satellite geometry, atmosphere, multipath) rather than
  jumping independently at every fix; the white part is the receiver's own jitter. The defaults
  (1.0 m drift over 60 s, 0.3 m jitter, per axis) are typical of a consumer GNSS receiver with
  SBAS (about 1.5 m DRMS).
- Everything else: white Gaussian noise of the configured std, plus a constant compass bias.
- Each sensor has its own ``numpy`` PCG64 stream, a child of the suite's ``SeedSequence``; the
  standard normals are drawn in blocks (``NOISE_BLOCK_SAMPLES`` samples' worth) into a Python
  list, so that the hot path is list indexing, not a numpy call per sample. Every sample draws
  the same count of normals whether or not its noise std is zero and whether or not the sensor is
  enabled, so one sensor's settings or outage never shift another's noise, and the same seed gives
  bit-identical measurements.

Outages
-------
``set_enabled(name, False)`` silences a sensor: it emits nothing (queued, not yet released
measurements are dropped) until re-enabled. It keeps sampling internally, so its grid, its
Gauss-Markov error and its noise stream carry on as if it had never been off.

Conventions
-----------
Angles in rad, wrapped to (-pi, pi]. The anemometer reports the apparent wind direction FROM,
bow-relative, clockwise positive (wind from the starboard bow > 0): ``wrap(-alpha_aw)``, where
``alpha_aw`` is the model's apparent wind angle (> 0 when the wind comes from port). Masthead
effects (wind shear between the sail's centre of effort and the masthead, the mast's motion as
the boat rolls, upwash) are not modelled: the anemometer sees the plant's apparent wind.
"""
from __future__ import annotations

import abc
import math
import operator
from collections import deque
from dataclasses import dataclass, fields
from typing import Any, Mapping, Sequence

import numpy as np

from navlib.angles import wrap_pi as wrap_to_pi
from navlib.geodesy import metres_per_degree, wrap_longitude_deg
from sitl.types import EnvSample

SENSOR_NAMES = ("gps", "ahrs", "anemometer")  # keys of the config dict, order of ties in poll()
TIME_TOLERANCE_S = 1e-9     # s: a grid instant or release time within 1 ns of t counts as due
NOISE_BLOCK_SAMPLES = 1024  # samples' worth of standard normals drawn from numpy at once
_remainder = math.remainder
_TWO_PI = 2.0 * math.pi
_MINUS_PI = -math.pi
SENSOR_STREAM_KEY = 0x53454E53  # spawn_key tag ("SENS") separating the sensors' streams from
#                                 other consumers of the same integer seed (see _sensor_streams)


# --------------------------------------------------------------------------------------------
# Measurement records. Plain slotted dataclasses, not frozen: construction is about 0.2 us
# instead of 1.1 us for a frozen one, and one is built per sample in the physics loop. Treat
# them as values.
# --------------------------------------------------------------------------------------------
@dataclass(slots=True)
class GpsMeasurement:
    """One GPS fix.

    Attributes
    ----------
    time_s : float
        Sample instant (simulation time the fix describes), s.
    lat_deg, lon_deg : float
        WGS-84 latitude and longitude, deg (``navlib.geodesy.ned_to_geodetic`` of the noisy position).
    sog_mps : float
        Speed over ground, m/s (magnitude of the noisy velocity).
    cog_rad : float
        Course over ground, clockwise from north, rad, in (-pi, pi] (meaningless near sog = 0).
    vel_north_mps, vel_east_mps : float
        Velocity over ground in NED, m/s.
    fix_type : int
        MAVLink ``GPS_FIX_TYPE`` (3 = 3-D fix).
    satellites : int
        Satellites used.
    eph_m : float
        Horizontal position uncertainty (1-sigma DRMS of the configured error model), m.
    """

    time_s: float
    lat_deg: float
    lon_deg: float
    sog_mps: float
    cog_rad: float
    vel_north_mps: float
    vel_east_mps: float
    fix_type: int
    satellites: int
    eph_m: float


@dataclass(slots=True)
class AhrsMeasurement:
    """One compass/AHRS sample.

    Attributes
    ----------
    time_s : float
        Sample instant, s.
    roll_rad : float
        Heel phi, rad, + = heeled to starboard, in (-pi, pi].
    heading_rad : float
        Heading psi (with the compass bias), clockwise from north, rad, in (-pi, pi].
    roll_rate_rps : float
        Body roll rate p, rad/s.
    yaw_rate_rps : float
        Body yaw rate r (body z, not d(psi)/dt = r cos(phi)), rad/s.
    """

    time_s: float
    roll_rad: float
    heading_rad: float
    roll_rate_rps: float
    yaw_rate_rps: float


@dataclass(slots=True)
class AnemometerMeasurement:
    """One masthead anemometer sample.

    Attributes
    ----------
    time_s : float
        Sample instant, s.
    apparent_speed_mps : float
        Apparent wind speed, m/s, >= 0.
    apparent_angle_rad : float
        Direction the apparent wind comes FROM, relative to the bow, clockwise positive (from the
        starboard bow > 0), rad, in (-pi, pi]; ``= wrap(-alpha_aw)`` of the model.
    """

    time_s: float
    apparent_speed_mps: float
    apparent_angle_rad: float


# --------------------------------------------------------------------------------------------
# Configuration: one dataclass per sensor; every key with unit, range and default.
# --------------------------------------------------------------------------------------------
class _ConfigBase:
    """Shared ``from_dict`` / validation for the sensor config dataclasses."""

    # (field name) -> (low, high, low_inclusive); set per subclass.
    _RANGES: dict[str, tuple[float, float, bool]] = {}
    _INTEGER_FIELDS: tuple[str, ...] = ()
    SENSOR = ""

    @classmethod
    def from_dict(cls, config: Mapping[str, Any] | None):
        """Overlay ``config`` on the defaults; raise ``ValueError`` on unknown keys or ranges."""
        if config is None:
            config = {}
        if not isinstance(config, Mapping):
            raise TypeError(f"sensors.{cls.SENSOR} config must be a mapping, "
                            f"got {type(config).__name__}")
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(config) - set(known))
        if unknown:
            raise ValueError(f"unknown key(s) {unknown} in sensors.{cls.SENSOR}; "
                             f"valid keys: {known}")
        result = cls(**dict(config))
        result.validate()
        return result

    def validate(self) -> None:
        """Raise ``ValueError`` when a value has the wrong type or is out of its range."""
        for name, (low, high, low_inclusive) in self._RANGES.items():
            value = getattr(self, name)
            if name in self._INTEGER_FIELDS:
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise ValueError(f"sensors.{self.SENSOR}.{name} must be an integer, "
                                     f"got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                    np.integer)):
                raise ValueError(f"sensors.{self.SENSOR}.{name} must be a number, got {value!r}")
            above_low = value >= low if low_inclusive else value > low
            if not (above_low and value <= high):
                bracket = "[" if low_inclusive else "("
                raise ValueError(f"sensors.{self.SENSOR}.{name} = {value!r} is outside "
                                 f"{bracket}{low}, {high}]")
        if not isinstance(getattr(self, "enabled"), bool):
            raise ValueError(f"sensors.{self.SENSOR}.enabled must be true or false")


@dataclass(frozen=True)
class GpsConfig(_ConfigBase):
    """``sensors.gps`` keys."""

    rate_hz: float = 5.0                 # fix rate, Hz, (0, 100]
    position_noise_m: float = 0.3        # white position noise std per axis, m, [0, 100]
    position_drift_m: float = 1.0        # Gauss-Markov position error std per axis, m, [0, 100]
    position_drift_time_s: float = 60.0  # Gauss-Markov correlation time, s, (0, 1e5]
    velocity_noise_mps: float = 0.05     # white velocity noise std per axis, m/s, [0, 10]
    latency_s: float = 0.1               # delay from sample to release, s, [0, 10]
    fix_type: int = 3                    # reported MAVLink GPS_FIX_TYPE, [0, 8]
    satellites: int = 12                 # reported satellites used, [0, 255]
    enabled: bool = True                 # emits at start (see SensorSuite.set_enabled)

    SENSOR = "gps"
    _RANGES = {"rate_hz": (0.0, 100.0, False), "position_noise_m": (0.0, 100.0, True),
               "position_drift_m": (0.0, 100.0, True),
               "position_drift_time_s": (0.0, 1e5, False),
               "velocity_noise_mps": (0.0, 10.0, True), "latency_s": (0.0, 10.0, True),
               "fix_type": (0, 8, True), "satellites": (0, 255, True)}
    _INTEGER_FIELDS = ("fix_type", "satellites")


@dataclass(frozen=True)
class AhrsConfig(_ConfigBase):
    """``sensors.ahrs`` keys (compass heading, roll from the IMU, gyro rates)."""

    rate_hz: float = 20.0           # sample rate, Hz, (0, 1000]
    heading_noise_deg: float = 0.5  # heading noise std, deg, [0, 180] (MEMS compass, ~0.5 deg)
    roll_noise_deg: float = 0.2     # roll noise std, deg, [0, 90]
    rate_noise_dps: float = 0.1     # roll-rate and yaw-rate noise std, deg/s, [0, 100]
    heading_bias_deg: float = 0.0   # constant compass bias added to the heading, deg, [-180, 180]
    latency_s: float = 0.02         # delay from sample to release, s, [0, 10]
    enabled: bool = True            # emits at start

    SENSOR = "ahrs"
    _RANGES = {"rate_hz": (0.0, 1000.0, False), "heading_noise_deg": (0.0, 180.0, True),
               "roll_noise_deg": (0.0, 90.0, True), "rate_noise_dps": (0.0, 100.0, True),
               "heading_bias_deg": (-180.0, 180.0, True), "latency_s": (0.0, 10.0, True)}


@dataclass(frozen=True)
class AnemometerConfig(_ConfigBase):
    """``sensors.anemometer`` keys (masthead apparent wind)."""

    rate_hz: float = 10.0         # sample rate, Hz, (0, 1000]
    speed_noise_mps: float = 0.2  # apparent speed noise std, m/s, [0, 10]
    angle_noise_deg: float = 2.0  # apparent angle noise std, deg, [0, 180] (vane + mast motion)
    latency_s: float = 0.05       # delay from sample to release, s, [0, 10]
    enabled: bool = True          # emits at start

    SENSOR = "anemometer"
    _RANGES = {"rate_hz": (0.0, 1000.0, False), "speed_noise_mps": (0.0, 10.0, True),
               "angle_noise_deg": (0.0, 180.0, True), "latency_s": (0.0, 10.0, True)}


@dataclass(frozen=True)
class SensorConfig:
    """The whole ``sensors`` config: ``{gps: {...}, ahrs: {...}, anemometer: {...}}``."""

    gps: GpsConfig = GpsConfig()
    ahrs: AhrsConfig = AhrsConfig()
    anemometer: AnemometerConfig = AnemometerConfig()

    @classmethod
    def from_dict(cls, config: Mapping[str, Any] | None) -> "SensorConfig":
        """Parse the nested dict; any missing sensor or key takes its default."""
        if config is None:
            config = {}
        if not isinstance(config, Mapping):
            raise TypeError(f"sensors config must be a mapping, got {type(config).__name__}")
        unknown = sorted(set(config) - set(SENSOR_NAMES))
        if unknown:
            raise ValueError(f"unknown sensor(s) {unknown} in sensors config; "
                             f"valid: {list(SENSOR_NAMES)}")
        return cls(gps=GpsConfig.from_dict(config.get("gps")),
                   ahrs=AhrsConfig.from_dict(config.get("ahrs")),
                   anemometer=AnemometerConfig.from_dict(config.get("anemometer")))


# --------------------------------------------------------------------------------------------
# Channels: one per sensor, holding its grid, latency queue and noise stream.
# --------------------------------------------------------------------------------------------
class _Channel(abc.ABC):
    """Sample grid, latency queue and block-drawn standard normals of one sensor."""

    NORMALS_PER_SAMPLE = 0  # standard normals consumed by every sample; set per subclass
    ORDER = 0               # tie-break position in poll()

    def __init__(self, rate_hz: float, latency_s: float, enabled: bool,
                 generator: np.random.Generator) -> None:
        self.rate_hz = float(rate_hz)
        self.latency_s = float(latency_s)
        self.enabled = enabled
        self.next_index = 0
        self.next_sample_time = math.inf  # set by start()
        # min(next_sample_time, release time of the queue's head), s: kept by start(), advance()
        # and SensorSuite.set_enabled, so that poll() needs one comparison per channel.
        self.next_event = math.inf
        # FIFO of (release_time, sample_time, ORDER, measurement): released as they are.
        self.queue: deque = deque()
        self._generator = generator
        self._block_size = NOISE_BLOCK_SAMPLES * max(self.NORMALS_PER_SAMPLE, 1)
        self._normals: list[float] = []
        self._normal_index = 0

    def _take_normals(self, count: int) -> int:
        """Reserve ``count`` standard normals; return the index of the first in ``_normals``."""
        index = self._normal_index
        if index + count > len(self._normals):
            # The leftover tail of the block is discarded: deterministic, and keeps the hot path
            # a single comparison.
            self._normals = self._generator.standard_normal(self._block_size).tolist()
            index = 0
        self._normal_index = index + count
        return index

    def start(self, t: float) -> None:
        """Put the first sample on the first grid instant at or after ``t``."""
        self.next_index = math.ceil((t - TIME_TOLERANCE_S) * self.rate_hz)
        self.next_sample_time = self.next_index / self.rate_hz
        self.next_event = self.next_event_time()

    def advance(self, horizon: float, state: Sequence[float], env: EnvSample,
                plant_outputs: Any, released: list) -> float:
        """Release queued measurements and take every sample due up to ``horizon``.

        Returns
        -------
        float
            The channel's next event time afterwards (also stored in ``next_event``), s.
        """
        queue = self.queue
        while queue and queue[0][0] <= horizon:
            released.append(queue.popleft())
        sample_time = self.next_sample_time
        while sample_time <= horizon:
            measurement = self.measure(sample_time, state, env, plant_outputs)
            if self.enabled:
                release_time = sample_time + self.latency_s
                entry = (release_time, sample_time, self.ORDER, measurement)
                if release_time <= horizon:
                    released.append(entry)
                else:
                    queue.append(entry)
            self.next_index += 1
            sample_time = self.next_sample_time = self.next_index / self.rate_hz
        # next_event_time(), inlined
        next_event = queue[0][0] if queue and queue[0][0] < sample_time else sample_time
        self.next_event = next_event
        return next_event

    def next_event_time(self) -> float:
        """The earliest time at which this channel samples or releases something, s."""
        if self.queue and self.queue[0][0] < self.next_sample_time:
            return self.queue[0][0]
        return self.next_sample_time

    @abc.abstractmethod
    def measure(self, sample_time: float, state: Sequence[float], env: EnvSample,
                plant_outputs: Any):
        """Take one sample at ``sample_time`` (consuming ``NORMALS_PER_SAMPLE`` normals)."""


class _GpsChannel(_Channel):
    NORMALS_PER_SAMPLE = 6  # drift N, drift E, white N, white E, velocity N, velocity E
    ORDER = 0

    def __init__(self, config: GpsConfig, home_lat_deg: float, home_lon_deg: float,
                 generator: np.random.Generator) -> None:
        super().__init__(config.rate_hz, config.latency_s, config.enabled, generator)
        self.home_lat_deg = float(home_lat_deg)
        self.home_lon_deg = float(home_lon_deg)
        self.north_m_per_deg, self.east_m_per_deg = metres_per_degree(home_lat_deg)
        self.position_noise = config.position_noise_m
        self.drift_std = config.position_drift_m
        # Exact discretisation of the first-order Gauss-Markov process at the fix interval:
        # e_{k+1} = a e_k + sigma sqrt(1 - a^2) w_k, a = exp(-T_s / tau) (stationary std sigma).
        self.drift_decay = math.exp(-1.0 / (config.rate_hz * config.position_drift_time_s))
        self.drift_innovation = config.position_drift_m * math.sqrt(
            -math.expm1(-2.0 / (config.rate_hz * config.position_drift_time_s)))
        self.velocity_noise = config.velocity_noise_mps
        self.fix_type = int(config.fix_type)
        self.satellites = int(config.satellites)
        # 1-sigma horizontal (DRMS) uncertainty of the error model: two axes, each with the
        # Gauss-Markov and the white variance.
        self.eph_m = math.sqrt(2.0 * (config.position_drift_m ** 2
                                      + config.position_noise_m ** 2))
        self.drift_north = 0.0
        self.drift_east = 0.0

    def start(self, t: float) -> None:
        super().start(t)
        # Start the Gauss-Markov error from its stationary distribution (no warm-up transient).
        index = self._take_normals(2)
        self.drift_north = self.drift_std * self._normals[index]
        self.drift_east = self.drift_std * self._normals[index + 1]

    def measure(self, sample_time, state, env, plant_outputs) -> GpsMeasurement:
        index = self._take_normals(6)
        normals = self._normals
        decay = self.drift_decay
        innovation = self.drift_innovation
        self.drift_north = decay * self.drift_north + innovation * normals[index]
        self.drift_east = decay * self.drift_east + innovation * normals[index + 1]
        north = state[0] + self.drift_north + self.position_noise * normals[index + 2]
        east = state[1] + self.drift_east + self.position_noise * normals[index + 3]
        heel = state[2]
        heading = state[3]
        surge = state[4]
        sway_horizontal = state[5] * math.cos(heel)
        cos_heading = math.cos(heading)
        sin_heading = math.sin(heading)
        # Kinematics, Xiao & Jouffroy eqs (7)-(8) (paper eq. (1)): velocity through the water in
        # NED, plus the current, gives the velocity over ground that a GPS measures.
        vel_north = (surge * cos_heading - sway_horizontal * sin_heading + env.current_north
                     + self.velocity_noise * normals[index + 4])
        vel_east = (surge * sin_heading + sway_horizontal * cos_heading + env.current_east
                    + self.velocity_noise * normals[index + 5])
        course = math.atan2(vel_east, vel_north)
        if course <= -math.pi:  # atan2 returns -pi for (-0.0, negative)
            course = math.pi
        # navlib.geodesy.ned_to_geodetic, inlined with the home radii precomputed (same expressions).
        return GpsMeasurement(sample_time,
                              self.home_lat_deg + north / self.north_m_per_deg,
                              wrap_longitude_deg(self.home_lon_deg + east / self.east_m_per_deg),
                              math.hypot(vel_north, vel_east), course, vel_north, vel_east,
                              self.fix_type, self.satellites, self.eph_m)


class _AhrsChannel(_Channel):
    NORMALS_PER_SAMPLE = 4  # roll, heading, roll rate, yaw rate
    ORDER = 1

    def __init__(self, config: AhrsConfig, generator: np.random.Generator) -> None:
        super().__init__(config.rate_hz, config.latency_s, config.enabled, generator)
        self.heading_noise = math.radians(config.heading_noise_deg)
        self.roll_noise = math.radians(config.roll_noise_deg)
        self.rate_noise = math.radians(config.rate_noise_dps)
        self.heading_bias = math.radians(config.heading_bias_deg)

    def measure(self, sample_time, state, env, plant_outputs) -> AhrsMeasurement:
        index = self._take_normals(4)
        normals = self._normals
        # navlib.angles.wrap_pi inlined (the same expressions; this runs every 20 Hz sample).
        roll = _remainder(state[2] + self.roll_noise * normals[index], _TWO_PI)
        if roll <= _MINUS_PI:
            roll = math.pi
        heading = _remainder(state[3] + self.heading_bias + self.heading_noise
                             * normals[index + 1], _TWO_PI)
        if heading <= _MINUS_PI:
            heading = math.pi
        return AhrsMeasurement(sample_time, roll, heading,
                               state[6] + self.rate_noise * normals[index + 2],
                               state[7] + self.rate_noise * normals[index + 3])


class _AnemometerChannel(_Channel):
    NORMALS_PER_SAMPLE = 2  # speed, angle
    ORDER = 2

    def __init__(self, config: AnemometerConfig, generator: np.random.Generator) -> None:
        super().__init__(config.rate_hz, config.latency_s, config.enabled, generator)
        self.speed_noise = config.speed_noise_mps
        self.angle_noise = math.radians(config.angle_noise_deg)

    def measure(self, sample_time, state, env, plant_outputs) -> AnemometerMeasurement:
        index = self._take_normals(2)
        normals = self._normals
        speed = plant_outputs.apparent_wind_speed + self.speed_noise * normals[index]
        if speed < 0.0:  # a cup or ultrasonic anemometer never reports a negative speed
            speed = 0.0
        # Model alpha_aw (> 0 from port) -> FROM, bow-relative, clockwise (> 0 from starboard).
        angle = wrap_to_pi(-plant_outputs.apparent_wind_angle
                           + self.angle_noise * normals[index + 1])
        return AnemometerMeasurement(sample_time, speed, angle)


def _sensor_streams(seed) -> tuple[list[np.random.Generator], tuple]:
    """One PCG64 generator per sensor (GPS, AHRS, anemometer), children of one SeedSequence.

    An integer seed (or None) becomes ``SeedSequence(seed, spawn_key=(SENSOR_STREAM_KEY,))``: the
    tag keeps the sensors' streams apart from, e.g., ``Environment(config, seed)`` given the same
    integer, whose plain ``SeedSequence(seed).spawn(n)`` children have spawn keys (0,), (1,), ...
    A ``SeedSequence`` is used as given (the caller has made it distinct) and is not mutated.
    A ``Generator`` is asked to ``spawn`` three children.
    Returns the generators and the root's ``(entropy, spawn_key)`` for reproducing the run.
    """
    if isinstance(seed, np.random.Generator):
        return list(seed.spawn(len(SENSOR_NAMES))), ("generator", None)
    if isinstance(seed, np.random.SeedSequence):
        root = seed
    elif seed is None or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)
                          and seed >= 0):
        root = np.random.SeedSequence(seed, spawn_key=(SENSOR_STREAM_KEY,))
    else:
        raise ValueError(f"seed must be a non-negative int, None, a SeedSequence or a Generator, "
                         f"got {seed!r}")
    children = [np.random.SeedSequence(root.entropy, spawn_key=tuple(root.spawn_key) + (i,),
                                       pool_size=root.pool_size)
                for i in range(len(SENSOR_NAMES))]
    return ([np.random.Generator(np.random.PCG64(child)) for child in children],
            (root.entropy, tuple(root.spawn_key)))


class SensorSuite:
    """GPS, compass/AHRS and anemometer sampling the plant on their own clocks.

    Parameters
    ----------
    config : dict or None
        ``{gps: {...}, ahrs: {...}, anemometer: {...}}`` with the keys of ``GpsConfig``,
        ``AhrsConfig``, ``AnemometerConfig`` (units, ranges and defaults documented there);
        anything missing takes its default, unknown sensors or keys raise ``ValueError``.
    home_lat_deg, home_lon_deg : float
        Origin of the local NED frame, deg (WGS-84); |lat| < 89.9 deg.
    seed : int, None, numpy.random.SeedSequence or numpy.random.Generator
        Root of the sensors' random streams (see ``_sensor_streams``); None draws fresh entropy
        (``seed_entropy`` then tells how to reproduce the run).

    Attributes
    ----------
    config : SensorConfig
        The parsed configuration.
    seed_entropy : tuple
        ``(entropy, spawn_key)`` of the root SeedSequence.
    """

    def __init__(self, config: Mapping[str, Any] | None, home_lat_deg: float,
                 home_lon_deg: float, seed=None) -> None:
        self.config = SensorConfig.from_dict(config)
        if not math.isfinite(home_lon_deg):
            raise ValueError(f"home longitude must be finite, got {home_lon_deg!r}")
        generators, self.seed_entropy = _sensor_streams(seed)
        self._channels = {
            "gps": _GpsChannel(self.config.gps, home_lat_deg, home_lon_deg, generators[0]),
            "ahrs": _AhrsChannel(self.config.ahrs, generators[1]),
            "anemometer": _AnemometerChannel(self.config.anemometer, generators[2]),
        }
        self._channel_list = [self._channels[name] for name in SENSOR_NAMES]
        self._started = False
        self._last_time = -math.inf
        # poll() returns at once while t < _quiet_until (= next event - tolerance); -inf forces
        # the first call through the full path, which starts the grids.
        self._quiet_until = -math.inf

    def poll(self, t: float, state: Sequence[float], env: EnvSample,
             plant_outputs: Any) -> list:
        """Sample what is due and return the measurements released by time ``t``.

        Parameters
        ----------
        t : float
            Simulation time, s, non-decreasing from call to call.
        state : sequence of 8 floats
            Plant state ``[x (north, m), y (east, m), phi, psi, u, v, p, r]`` at time ``t``.
        env : sitl.types.EnvSample
            Environment at time ``t`` (``current_north``, ``current_east`` used, m/s).
        plant_outputs : object
            Has ``apparent_wind_speed`` (m/s) and ``apparent_wind_angle`` (alpha_aw, rad, model
            convention, > 0 when the wind comes from port); read only when the anemometer samples.

        Returns
        -------
        list of GpsMeasurement, AhrsMeasurement, AnemometerMeasurement
            Released measurements, ordered by release time (ties: sample time, then GPS, AHRS,
            anemometer). Empty when nothing is due.

        Raises
        ------
        ValueError
            If ``t`` is not finite, or earlier than a previous call that sampled or released.
        """
        if t < self._quiet_until and t >= self._last_time:
            return []
        if not math.isfinite(t):
            raise ValueError(f"poll time must be finite, got {t!r}")
        if t < self._last_time:
            raise ValueError(f"poll time went backwards: {t!r} after {self._last_time!r}")
        self._last_time = t
        if not self._started:
            for channel in self._channel_list:
                channel.start(t)
            self._started = True
        horizon = t + TIME_TOLERANCE_S
        released: list = []
        quiet = math.inf
        for channel in self._channel_list:
            # A channel with nothing due is skipped (its advance would do nothing); the next
            # event of each gives the quiet interval.
            next_event = channel.next_event
            if next_event <= horizon:
                next_event = channel.advance(horizon, state, env, plant_outputs, released)
            if next_event < quiet:
                quiet = next_event
        self._quiet_until = quiet - TIME_TOLERANCE_S
        count = len(released)
        if count == 1:  # the usual case at a 20 Hz AHRS: no sort, no comprehension
            return [released[0][3]]
        if count > 1:
            released.sort(key=_release_order)
        return [entry[3] for entry in released]

    def set_enabled(self, sensor_name: str, enabled: bool) -> None:
        """Switch a sensor on or off (outage); off drops its queued measurements at once.

        Parameters
        ----------
        sensor_name : str
            ``"gps"``, ``"ahrs"`` or ``"anemometer"``.
        enabled : bool
            False: the sensor emits nothing until switched on again (it keeps sampling
            internally, so its noise and drift carry on unperturbed).
        """
        channel = self._channel(sensor_name)
        channel.enabled = bool(enabled)
        if not channel.enabled:
            channel.queue.clear()
            channel.next_event = channel.next_event_time()
        if self._started:
            self._quiet_until = min(c.next_event_time()
                                    for c in self._channel_list) - TIME_TOLERANCE_S

    def is_enabled(self, sensor_name: str) -> bool:
        """Whether ``sensor_name`` currently emits measurements."""
        return self._channel(sensor_name).enabled

    def _channel(self, sensor_name: str) -> _Channel:
        try:
            return self._channels[sensor_name]
        except KeyError:
            raise ValueError(f"unknown sensor {sensor_name!r}; "
                             f"valid: {list(SENSOR_NAMES)}") from None


_release_order = operator.itemgetter(0, 1, 2)
"""Sort key of a released entry (release_time, sample_time, order, measurement)."""
