"""Typed records passed between the autopilot's stages: navigation -> guidance -> control.

Units are SI, angles in radians. See docs/architecture.md for the conventions.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class NavState:
    """The navigation state estimated from the measurements alone.

    Guidance and control read only this record, never the plant's true state.
    """

    time_s: float
    north: float            # m, local NED about home
    east: float             # m
    heading: float          # psi, rad, (-pi, pi]
    heel: float             # phi, rad, + heeled to starboard
    roll_rate: float        # p, rad/s
    yaw_rate: float         # r, rad/s (body z)
    surge: float            # u, m/s (body x, through the water assumed = over ground)
    sway: float             # v, m/s (body y, heeled frame as in the model)
    sog: float              # speed over ground, m/s
    cog: float              # course over ground, rad
    sideslip: float         # beta_s = atan2(v cos(phi), u), rad (paper Eq. 16)
    apparent_wind_speed: float   # m/s
    apparent_wind_angle: float   # FROM, bow-relative, + starboard, rad
    true_wind_speed: float       # m/s, filtered estimate
    true_wind_from: float        # rad, direction the true wind comes FROM, clockwise from north
    gps_age_s: float = 0.0
    ahrs_age_s: float = 0.0
    wind_age_s: float = 0.0
    valid: bool = True           # every sensor seen and none stale


@dataclass(frozen=True)
class GuidanceOutput:
    """What the guidance law hands to the controllers (paper Eqs. 14-27, 31)."""

    heading_ref: float           # psi_d, rad
    heading_ref_rate: float      # d(psi_d)/dt, rad/s
    zone: str                    # "crosswind" | "upwind" | "downwind"
    cross_track_error: float     # y_e, m, + = boat to starboard of the path direction (Eq. 14)
    along_track_error: float     # x_e, m (Eq. 14)
    path_angle: float            # psi_r, rad
    speed_ref: float             # u_d of Eq. (21), m/s
    set_speed: float             # u_d*, m/s
    leg_index: int
    target_index: int
    distance_to_target: float    # m
    bearing_to_target: float     # rad
    tack_side: int               # zeta of Eqs. (24)/(26): +1/-1 on zigzag legs, 0 on crosswind legs
    true_wind_toward: float      # psi_tw, rad, the direction the wind blows TOWARD (note 1)
    events: tuple = ()           # "tack", "gybe", "waypoint_reached:<i>", "mission_complete",
    #                              "irons", "irons_recovered", "tack_failed"
    mission_complete: bool = False
    sail_ease: float = 0.0       # seamanship: 0 none; (0, 1) take this fraction of the sail's
    #                              attack angle away (bearing away slowly); 1 sheet fully out
    recovery: str = "sailing"    # seamanship state: "sailing" | "irons" | "building"


@dataclass
class ControlOutput:
    """Actuator commands and the controller's internal signals for the log."""

    rudder: float                # delta_r command, rad, + turns to starboard
    sheet: float                 # maximum sail angle command, rad, in [0, pi/2]
    sail_angle: float            # the controller's intended boom angle delta_s, rad
    signals: dict = field(default_factory=dict)
