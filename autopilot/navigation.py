"""Navigation state estimator: position, body velocity, attitude and true wind from the sensors alone.

Inputs are the three measurement streams of the vehicle link (docs/vehicle-link.md), each with its
own time stamp: GPS (position, speed and course over ground), compass/AHRS (heel, heading, roll and
yaw rate) and the masthead anemometer (apparent wind speed and the bow-relative direction it comes
FROM). ``state(time_s)`` returns an ``autopilot.types.NavState`` for guidance and control, which
never see the plant's true state.

Summary of the estimator (details, equations and the failsafe rules in docs/navigation.md):

* Position: the last GPS fix on the local tangent plane about home (``navlib.geodesy``), dead
  reckoned to the requested time with the last measured velocity over ground, over at most
  ``position_prediction_horizon_s``. GPS latency is compensated only when ``gps_latency_s`` is set.
* Attitude: heel and heading from the AHRS, propagated to the requested time with the measured rates
  by the kinematics phi_dot = p, psi_dot = r cos(phi) (Xiao & Jouffroy eqs. 9-10) over at most
  ``attitude_prediction_horizon_s``.
* Body velocity: from SOG/COG and the heading at the fix time, u = sog cos(cog - psi) and
  v cos(phi) = sog sin(cog - psi) (the inverse of the kinematics, X&J eqs. 7-8), faded to u = sog,
  v = 0 at low speed where the COG is meaningless; light first-order filtering in the body frame.
* True wind: the apparent-wind equation of X&J eqs. (17)-(20) solved for the true wind, with the
  anemometer at the sail centre of effort (x_s, y_s, z_s); the NED true-wind vector is low-passed with
  an exact exponential discretisation on the measurement time stamps.

Everything is pure and deterministic (no clocks, no globals), scalar ``math`` only. Non-finite
measurements are discarded and counted, never stored.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from navlib.angles import TWO_PI as _TWO_PI
from navlib.angles import wrap_pi as wrap_angle
from navlib.filters import lowpass_gain
from navlib.geodesy import tangent_plane_scales, wrap_longitude_deg
from autopilot.tunable import check, from_mapping, tunable
from autopilot.types import NavState

SENSORS = ("gps", "ahrs", "wind")


@dataclass(frozen=True)
class NavigationConfig:
    """Tunable parameters of the navigation estimator (SI), each a ``tunable``; the three
    staleness timeouts are vehicle parameters (read at start), the rest set in scenarios."""

    # --- staleness (failsafe-relevant, see docs/navigation.md) ---
    gps_timeout_s: float = tunable(1.0, "s", 0.1, 60.0, name="FS_GPS_TIMEOUT",
                                   reboot_required=True,
                                   doc="failsafe when the GPS fix is older than this")
    ahrs_timeout_s: float = tunable(0.5, "s", 0.1, 60.0, name="FS_AHRS_TIMEOUT",
                                    reboot_required=True,
                                    doc="failsafe when the attitude is older than this")
    wind_timeout_s: float = tunable(
        2.0, "s", 0.1, 60.0, name="FS_WIND_TIMEOUT", reboot_required=True,
        doc="the apparent wind is stale when older than this (then the wind fallback, "
            "FS_WIND_HOLD)")
    # --- position ---
    position_prediction_horizon_s: float = tunable(
        2.0, "s", 0.0, 30.0, doc="longest dead-reckoning span of the last fix")
    gps_latency_s: float = tunable(
        0.0, "s", 0.0, 2.0,
        doc="a fix describes time_s - this; 0 = no compensation (the SITL stamps the sample "
            "instant; only for receivers stamping the reception time)")
    # --- attitude ---
    attitude_prediction_horizon_s: float = tunable(
        0.2, "s", 0.0, 2.0,
        doc="longest propagation of heel and heading with the measured rates (0 = hold)")
    # --- body velocity ---
    velocity_time_constant_s: float = tunable(
        0.5, "s", 0.0, 10.0,
        doc="first-order filter on (u, v cos phi) at the GPS rate; 0 = none")
    cog_min_speed_mps: float = tunable(
        0.3, "m/s", 0.0, 5.0, doc="below this SOG the COG is ignored: u = sog, v = 0")
    cog_full_speed_mps: float = tunable(
        0.8, "m/s", 0.0, 10.0,
        doc="above this SOG (> cog_min_speed_mps) the COG is used fully; linear fade in between")
    # --- true wind ---
    true_wind_time_constant_s: float = tunable(
        6.0, "s", 0.0, 120.0, doc="low-pass of the NED true-wind vector; 0 = none")
    wind_sensor_x_m: float = tunable(
        0.0, "m", -30.0, 30.0,
        doc="x_s of the anemometer, the sail's centre of effort (X&J Table II), where the SITL "
            "reports the apparent wind")
    wind_sensor_y_m: float = tunable(0.0, "m", -10.0, 10.0, doc="y_s of the anemometer")
    wind_sensor_z_m: float = tunable(-11.58, "m", -60.0, 0.0,
                                     doc="z_s of the anemometer, above the CG (z down)")
    max_heel_for_projection_rad: float = tunable(
        math.pi / 3.0, "rad", 0.01, 1.4,
        doc="the heel used in the divisions by cos(phi) is clamped to +- this")

    def __post_init__(self) -> None:
        check(self)
        if self.cog_full_speed_mps <= self.cog_min_speed_mps:
            raise ValueError("navigation config cog_full_speed_mps must exceed cog_min_speed_mps")

    @classmethod
    def from_mapping(cls, mapping: dict) -> "NavigationConfig":
        """Build from a dict (e.g. a YAML section); unknown keys are an error."""
        return cls(**from_mapping(cls, mapping))


def _as_config(config) -> NavigationConfig:
    if config is None:
        return NavigationConfig()
    if isinstance(config, NavigationConfig):
        return config
    if isinstance(config, dict):
        return NavigationConfig.from_mapping(config)
    raise TypeError(f"navigation config must be None, a dict or NavigationConfig, not {type(config)!r}")


def _all_finite(*values: float) -> bool:
    isfinite = math.isfinite
    for value in values:
        if not isfinite(value):
            return False
    return True


# The measurement paths test finiteness on the sum of a sample's values first: it is finite when
# every value is (inf and NaN carry through a sum), so only a non-finite sum, or one that
# overflowed, needs the values checked one by one (_all_finite).
_isfinite = math.isfinite
_remainder = math.remainder
_PI = math.pi


class NavigationEstimator:
    """Estimate the navigation state of the sailboat from its time-stamped measurements.

    Parameters
    ----------
    home_lat_deg, home_lon_deg : float
        Home (origin of the local NED plane), deg.
    config : NavigationConfig, dict or None
        Tunables (see ``NavigationConfig``); None for the defaults.

    Attributes
    ----------
    rejected : dict[str, int]
        Per sensor ("gps", "ahrs", "wind"): measurements discarded because a value was NaN/inf or
        physically impossible (negative speed, |latitude| > 90 deg). Never stored.
    out_of_order : dict[str, int]
        Per sensor: measurements discarded because their time stamp was older than the last one
        accepted from that sensor.
    gps_no_fix_count : int
        GPS messages received with ``fix_ok`` False (ignored; the fix ages and goes stale).
    true_wind_skipped : int
        Anemometer samples that updated the apparent wind but not the true wind, because the GPS or
        the AHRS was missing or stale at that time (the last true-wind estimate is kept).
    instant_true_wind_speed, instant_true_wind_from, instant_true_wind_time_s : float
        The unfiltered true wind of the latest converted anemometer sample (m/s, FROM rad, s), for
        logs; NaN before the first.
    wind_estimate_age_s : float
        Age of the filtered true-wind estimate at the last ``state()`` call, s (inf before the first
        estimate). It keeps growing while the anemometer is stale: the estimate is held, not zeroed.
    """

    def __init__(self, home_lat_deg: float, home_lon_deg: float, config=None) -> None:
        self.config = _as_config(config)
        cfg = self.config
        # Copies of the config as plain attributes: the hot paths avoid repeated attribute chains.
        self._gps_timeout = cfg.gps_timeout_s
        self._ahrs_timeout = cfg.ahrs_timeout_s
        self._wind_timeout = cfg.wind_timeout_s
        self._position_horizon = cfg.position_prediction_horizon_s
        self._gps_latency = cfg.gps_latency_s
        self._attitude_horizon = cfg.attitude_prediction_horizon_s
        self._velocity_tau = cfg.velocity_time_constant_s
        self._cog_min_speed = cfg.cog_min_speed_mps
        self._cog_fade_width = cfg.cog_full_speed_mps - cfg.cog_min_speed_mps
        self._wind_tau = cfg.true_wind_time_constant_s
        self._sensor_x = cfg.wind_sensor_x_m
        self._sensor_y = cfg.wind_sensor_y_m
        self._sensor_z = cfg.wind_sensor_z_m
        self._max_heel = cfg.max_heel_for_projection_rad

        self.rejected = {name: 0 for name in SENSORS}
        self.out_of_order = {name: 0 for name in SENSORS}
        self.gps_no_fix_count = 0
        self.true_wind_skipped = 0
        self.instant_true_wind_speed = math.nan
        self.instant_true_wind_from = math.nan
        self.instant_true_wind_time_s = math.nan
        self.wind_estimate_age_s = math.inf

        # GPS: time of validity of the last fix (None = never), position, raw SOG/COG, NED velocity.
        self._gps_time = None
        self._fix_lat_deg = 0.0
        self._fix_lon_deg = 0.0
        self._fix_north = 0.0
        self._fix_east = 0.0
        self._sog = 0.0
        self._cog = 0.0
        self._vel_north = 0.0
        self._vel_east = 0.0
        # Filtered body velocity: surge u and horizontal sway v cos(phi), m/s.
        self._surge = 0.0
        self._sway_horizontal = 0.0
        # AHRS (None = never).
        self._ahrs_time = None
        self._heel = 0.0
        self._heading = 0.0
        self._roll_rate = 0.0
        self._yaw_rate = 0.0
        # Anemometer (None = never) and the filtered NED true-wind vector (toward, m/s).
        self._wind_time = None
        self._apparent_speed = 0.0
        self._apparent_angle = 0.0
        self._true_wind_time = None
        self._true_wind_north = 0.0
        self._true_wind_east = 0.0

        self._home_lat_deg = 0.0
        self._home_lon_deg = 0.0
        self._north_scale = 0.0
        self._east_scale = 0.0
        self.set_home(home_lat_deg, home_lon_deg)

    # ------------------------------------------------------------------ home

    def set_home(self, lat: float, lon: float) -> None:
        """Move the origin of the local NED plane; the last fix is re-expressed about the new home.

        Parameters
        ----------
        lat, lon : float
            New home latitude and longitude, deg.
        """
        if not _all_finite(lat, lon):
            raise ValueError(f"home ({lat!r}, {lon!r}) is not finite")
        self._north_scale, self._east_scale = tangent_plane_scales(lat)
        self._home_lat_deg = float(lat)
        self._home_lon_deg = float(lon)
        if self._gps_time is not None:
            self._fix_north, self._fix_east = self._to_plane(self._fix_lat_deg, self._fix_lon_deg)

    @property
    def home(self) -> tuple[float, float]:
        """Home latitude and longitude, deg."""
        return self._home_lat_deg, self._home_lon_deg

    def _to_plane(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        # Same tangent plane as navlib.geodesy.geodetic_to_ned, with the scales cached at home.
        north = math.radians(lat_deg - self._home_lat_deg) * self._north_scale
        east = math.radians(wrap_longitude_deg(lon_deg - self._home_lon_deg)) * self._east_scale
        return north, east

    # ------------------------------------------------------------------ measurements

    def on_gps(self, time_s: float, lat_deg: float, lon_deg: float, sog_mps: float, cog_rad: float,
               fix_ok: bool = True) -> None:
        """Accept a GPS fix.

        Parameters
        ----------
        time_s : float
            Measurement time stamp, s. With ``gps_latency_s`` configured, the fix is taken to
            describe ``time_s - gps_latency_s``.
        lat_deg, lon_deg : float
            Position, deg.
        sog_mps : float
            Speed over ground, m/s (>= 0).
        cog_rad : float
            Course over ground, rad, clockwise from north.
        fix_ok : bool
            False for a message without a valid fix: it is counted in ``gps_no_fix_count`` and
            otherwise ignored.
        """
        if not fix_ok:
            self.gps_no_fix_count += 1
            return
        if (not (_isfinite(time_s + lat_deg + lon_deg + sog_mps + cog_rad)
                 or _all_finite(time_s, lat_deg, lon_deg, sog_mps, cog_rad))
                or sog_mps < 0.0 or abs(lat_deg) > 90.0):
            self.rejected["gps"] += 1
            return
        fix_time = time_s - self._gps_latency
        previous_time = self._gps_time
        if previous_time is not None and fix_time < previous_time:
            self.out_of_order["gps"] += 1
            return

        self._fix_lat_deg = lat_deg
        self._fix_lon_deg = lon_deg
        self._fix_north, self._fix_east = self._to_plane(lat_deg, lon_deg)
        course = wrap_angle(cog_rad)
        self._sog = sog_mps
        self._cog = course
        self._vel_north = sog_mps * math.cos(course)
        self._vel_east = sog_mps * math.sin(course)

        # Body velocity by inverting the kinematics (X&J eqs. 7-8): the over-ground velocity seen
        # from the heading at the fix time is (u, v cos(phi)) = sog (cos, sin)(cog - psi). Without an
        # AHRS yet, the course stands in for the heading (u = sog, v = 0).
        if self._ahrs_time is not None:
            heading = self._heading_at(fix_time)
        else:
            heading = course
        course_minus_heading = course - heading
        # Low-speed fade: below cog_min_speed the COG is noise; weight 0 -> u = sog, v = 0.
        cog_weight = (sog_mps - self._cog_min_speed) / self._cog_fade_width
        if cog_weight <= 0.0:
            cog_weight = 0.0
        elif cog_weight > 1.0:
            cog_weight = 1.0
        surge = sog_mps * (cog_weight * math.cos(course_minus_heading) + (1.0 - cog_weight))
        sway_horizontal = cog_weight * sog_mps * math.sin(course_minus_heading)

        # First-order low-pass in the body frame, exact discretisation on the fix time stamps:
        # x += (1 - exp(-dt/tau)) (x_meas - x). Body components are constant in a steady turn, so
        # the filter adds no turn lag (an NED-frame filter would lag the course).
        if previous_time is None or self._velocity_tau == 0.0:
            self._surge = surge
            self._sway_horizontal = sway_horizontal
        else:
            gain = lowpass_gain(fix_time - previous_time, self._velocity_tau)
            self._surge += gain * (surge - self._surge)
            self._sway_horizontal += gain * (sway_horizontal - self._sway_horizontal)
        self._gps_time = fix_time

    def on_ahrs(self, time_s: float, roll_rad: float, heading_rad: float, roll_rate_rps: float,
                yaw_rate_rps: float) -> None:
        """Accept a compass/AHRS sample.

        Parameters
        ----------
        time_s : float
            Measurement time stamp, s.
        roll_rad : float
            Heel phi, rad, + heeled to starboard.
        heading_rad : float
            Heading psi, rad, clockwise from north (wrapped here to (-pi, pi]).
        roll_rate_rps : float
            Roll rate p, rad/s.
        yaw_rate_rps : float
            Body yaw rate r, rad/s (psi_dot = r cos(phi), X&J eq. 10).
        """
        if not (_isfinite(time_s + roll_rad + heading_rad + roll_rate_rps + yaw_rate_rps)
                or _all_finite(time_s, roll_rad, heading_rad, roll_rate_rps, yaw_rate_rps)):
            self.rejected["ahrs"] += 1
            return
        if self._ahrs_time is not None and time_s < self._ahrs_time:
            self.out_of_order["ahrs"] += 1
            return
        self._heel = roll_rad
        self._heading = wrap_angle(heading_rad)
        self._roll_rate = roll_rate_rps
        self._yaw_rate = yaw_rate_rps
        self._ahrs_time = time_s

    def on_wind(self, time_s: float, apparent_speed_mps: float, apparent_angle_rad: float) -> None:
        """Accept a masthead anemometer sample and update the true-wind estimate.

        Parameters
        ----------
        time_s : float
            Measurement time stamp, s.
        apparent_speed_mps : float
            Apparent wind speed, m/s (>= 0).
        apparent_angle_rad : float
            Direction the apparent wind comes FROM, relative to the bow, clockwise positive (from
            the starboard bow > 0), rad; equal to -alpha_aw of the model.

        Notes
        -----
        The true wind is updated only when the GPS and the AHRS are both fresh at ``time_s``
        (otherwise ``true_wind_skipped`` counts the sample and the last estimate is kept).
        """
        if (not (_isfinite(time_s + apparent_speed_mps + apparent_angle_rad)
                 or _all_finite(time_s, apparent_speed_mps, apparent_angle_rad))
                or apparent_speed_mps < 0.0):
            self.rejected["wind"] += 1
            return
        if self._wind_time is not None and time_s < self._wind_time:
            self.out_of_order["wind"] += 1
            return
        apparent_angle = wrap_angle(apparent_angle_rad)
        self._apparent_speed = apparent_speed_mps
        self._apparent_angle = apparent_angle
        self._wind_time = time_s

        gps_time = self._gps_time
        ahrs_time = self._ahrs_time
        if (gps_time is None or ahrs_time is None
                or time_s - gps_time > self._gps_timeout or time_s - ahrs_time > self._ahrs_timeout):
            self.true_wind_skipped += 1
            return

        heel, heading = self._attitude_at(time_s)
        max_heel = self._max_heel
        if heel > max_heel:
            heel = max_heel
        elif heel < -max_heel:
            heel = -max_heel
        cos_heel = math.cos(heel)
        roll_rate = self._roll_rate
        yaw_rate = self._yaw_rate

        # Apparent wind velocity relative to the boat in the heeled body frame. The model's angle
        # alpha_aw = atan2(v_awv, -v_awu) (X&J eq. 19) with alpha_aw = -apparent_angle, so the air
        # moves opposite to where it comes from: v_awu = -V cos(a), v_awv = -V sin(a).
        apparent_surge = -apparent_speed_mps * math.cos(apparent_angle)
        apparent_sway = -apparent_speed_mps * math.sin(apparent_angle)
        surge = self._surge
        sway = self._sway_horizontal / cos_heel            # v in the heeled frame: v cos(phi) = v_h
        # X&J eq. (17)-(18), components of eq. (20):
        #   v_awu = v_tw cos(alpha_tw - psi) - u + r y_s
        #   v_awv = v_tw sin(alpha_tw - psi) cos(phi) - v - r x_s + p z_s
        # solved for the true wind seen from the heading (toward-frame, horizontal):
        wind_along = apparent_surge + surge - yaw_rate * self._sensor_y
        wind_across = (apparent_sway + sway + yaw_rate * self._sensor_x
                       - roll_rate * self._sensor_z) / cos_heel
        # Rotate by psi to NED: alpha_tw = psi + atan2(wind_across, wind_along).
        cos_heading = math.cos(heading)
        sin_heading = math.sin(heading)
        wind_north = wind_along * cos_heading - wind_across * sin_heading
        wind_east = wind_along * sin_heading + wind_across * cos_heading

        self.instant_true_wind_speed = math.hypot(wind_north, wind_east)
        # FROM = wrap(toward + pi), the one toward -> from conversion of the estimator.
        self.instant_true_wind_from = wrap_angle(math.atan2(wind_east, wind_north) + math.pi)
        self.instant_true_wind_time_s = time_s

        # Low-pass of the NED vector (not of speed and angle: no wrap problem, no bias at +-pi),
        # exact exponential discretisation on the measurement time stamps.
        previous_time = self._true_wind_time
        if previous_time is None or self._wind_tau == 0.0:
            self._true_wind_north = wind_north
            self._true_wind_east = wind_east
        else:
            gain = lowpass_gain(time_s - previous_time, self._wind_tau)
            self._true_wind_north += gain * (wind_north - self._true_wind_north)
            self._true_wind_east += gain * (wind_east - self._true_wind_east)
        self._true_wind_time = time_s

    # ------------------------------------------------------------------ propagation

    def _attitude_step(self, time_s: float) -> float:
        step = time_s - self._ahrs_time
        horizon = self._attitude_horizon
        if step > horizon:
            return horizon
        if step < -horizon:
            return -horizon
        return step

    def _heading_at(self, time_s: float) -> float:
        # psi_dot = r cos(phi) (X&J eq. 10), rates held over at most the attitude horizon.
        return wrap_angle(self._heading
                          + self._yaw_rate * math.cos(self._heel) * self._attitude_step(time_s))

    def _attitude_at(self, time_s: float) -> tuple[float, float]:
        """(heel, heading) at ``time_s``, propagated with the rates held (heading as
        _heading_at). Run every control step (state()) and anemometer sample: _attitude_step
        and wrap_angle inline."""
        step = time_s - self._ahrs_time
        horizon = self._attitude_horizon
        if step > horizon:
            step = horizon
        elif step < -horizon:
            step = -horizon
        heel = self._heel
        # phi_dot = p, psi_dot = r cos(phi) (X&J eqs. 9-10).
        heading = _remainder(self._heading + self._yaw_rate * math.cos(heel) * step, _TWO_PI)
        return heel + self._roll_rate * step, (_PI if heading <= -_PI else heading)

    # ------------------------------------------------------------------ output

    def state(self, time_s: float) -> NavState:
        """The navigation state at ``time_s``.

        Parameters
        ----------
        time_s : float
            Requested time, s, on the measurements' clock.

        Returns
        -------
        NavState
            Every field filled. Before a sensor is first seen its quantities are 0 (position: home)
            and its age is inf; ``valid`` is False then, and whenever a sensor is older than its
            timeout or no true-wind estimate exists yet.
        """
        if not math.isfinite(time_s):
            raise ValueError(f"state time {time_s!r} is not finite")

        gps_time = self._gps_time
        if gps_time is None:
            north = 0.0
            east = 0.0
            gps_age = math.inf
        else:
            gps_age = time_s - gps_time
            if gps_age < 0.0:
                gps_age = 0.0
            # Dead reckoning with the last velocity over ground, bounded horizon.
            span = gps_age if gps_age < self._position_horizon else self._position_horizon
            north = self._fix_north + self._vel_north * span
            east = self._fix_east + self._vel_east * span

        ahrs_time = self._ahrs_time
        if ahrs_time is None:
            heading = self._cog
            heel = 0.0
            ahrs_age = math.inf
        else:
            heel, heading = self._attitude_at(time_s)
            ahrs_age = time_s - ahrs_time
            if ahrs_age < 0.0:
                ahrs_age = 0.0

        projection_heel = heel
        if projection_heel > self._max_heel:
            projection_heel = self._max_heel
        elif projection_heel < -self._max_heel:
            projection_heel = -self._max_heel
        surge = self._surge
        sway_horizontal = self._sway_horizontal
        sway = sway_horizontal / math.cos(projection_heel)   # v cos(phi) = horizontal sway
        sideslip = math.atan2(sway_horizontal, surge)          # beta_s = atan2(v cos phi, u), Eq. (16)

        wind_time = self._wind_time
        if wind_time is None:
            wind_age = math.inf
        else:
            wind_age = time_s - wind_time
            if wind_age < 0.0:
                wind_age = 0.0

        true_wind_time = self._true_wind_time
        if true_wind_time is None:
            true_wind_speed = 0.0
            true_wind_from = 0.0
            estimate_age = math.inf
        else:
            wind_north = self._true_wind_north
            wind_east = self._true_wind_east
            true_wind_speed = math.hypot(wind_north, wind_east)
            true_wind_from = _remainder(math.atan2(wind_east, wind_north) + _PI, _TWO_PI)
            if true_wind_from <= -_PI:                       # wrap_angle, inline
                true_wind_from = _PI
            estimate_age = time_s - true_wind_time
            if estimate_age < 0.0:
                estimate_age = 0.0
        self.wind_estimate_age_s = estimate_age

        valid = (gps_age <= self._gps_timeout and ahrs_age <= self._ahrs_timeout
                 and wind_age <= self._wind_timeout and true_wind_time is not None)

        # By position, in the fields' order (the names as comments where the value's differs):
        # a call with 20 keywords costs as much again as building the record (CPython 3.11).
        return NavState(
            time_s, north, east, heading, heel,
            self._roll_rate,            # roll_rate
            self._yaw_rate,             # yaw_rate
            surge, sway,
            self._sog,                  # sog
            self._cog,                  # cog
            sideslip,
            self._apparent_speed,       # apparent_wind_speed
            self._apparent_angle,       # apparent_wind_angle
            true_wind_speed, true_wind_from,
            gps_age,                    # gps_age_s
            ahrs_age,                   # ahrs_age_s
            wind_age,                   # wind_age_s
            valid,
        )
