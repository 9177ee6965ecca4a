"""The autopilot's numerical core: navigation -> mode logic -> guidance -> control, with failsafes.

Pure and deterministic: no sockets, no clocks. The process (``autopilot/process.py``) and the
in-process runner (``tools/run.py``) feed it measurements with their own time stamps and call
:meth:`AutopilotCore.step` once per control period with the current time.

Modes (ArduPilot Rover numbering, ``autopilot.modes.Mode``) and what the core does in each:

- MANUAL: the ground station's rudder and sheet inputs, passed straight through (centred and eased
  when they stop for ``manual_timeout_s``).
- HOLD, and whenever disarmed: sail eased, rudder centred (ArduPilot's sailboat HOLD). The boat
  drifts, the sail luffs.
- AUTO: the mission (``autopilot.mission_plan``) through the composite ILOS guidance.
- RTL: a path from where the boat is to home, tacked or gybed as the guidance decides; LOITER at
  home on arrival.
- LOITER: stay within ``loiter_radius_m`` of the loiter point: inside half the radius the boat holds
  (sail eased, never pointing into the wind), beyond the radius it sails back to the point.
- GUIDED: sail to the point given by the ground station (:meth:`AutopilotCore.set_guided_target`)
  as RTL sails home, then loiter about it (a sailboat cannot stop; ArduPilot's sailboat loiters).
  Entered without a point, it loiters where the boat is.
- At the end of the mission: ``MIS_DONE_BEHAVE`` (ArduPilot Rover's values: 0 HOLD, 1 LOITER at
  the last point, 2 ACRO, which a sailboat does not have, holds, 3 MANUAL; 4 RTL, this
  autopilot's addition).

Failsafe: when the navigation state is not valid (a sensor stale or never seen) in AUTO, RTL or
LOITER, the core commands the safe state (rudder centred, sheet eased) and reports the reason; the
mission resumes where it was when the sensors return.

Anemometer fallback (docs/faults.md): when only the apparent wind is stale, and GPS and AHRS are
fresh, the core keeps sailing on the navigation's last true-wind estimate for as long as that
estimate is at most ``wind_fallback_s`` old: the apparent wind the controllers need is computed
from the held true wind and the current motion (X&J eqs. 17-20, the navigation's equation run
forwards). After that it fails safe ("wind"), as before; the anemometer's return ends either.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from autopilot.baseline import BaselineController, BaselineControllerParams
from autopilot.controller import PaperControllerParams
from autopilot.paper_controller import PaperController
from autopilot.baseline_guidance import BaselineGuidance
from autopilot.guidance import GuidanceParams
from autopilot.ilos import CompositeILOS
from autopilot.mission_plan import WAYPOINT, MissionRunner, PlanItem
from autopilot.modes import Mode
from autopilot.navigation import NavigationEstimator
from autopilot.point_modes import FORWARDED_EVENTS, PointModes
from autopilot.tunable import tunable
from autopilot.types import (MISSION_COMPLETE, ControlOutput, CoreStatus, Event, EventKind,
                             GuidanceOutput, NavState)

#: Controller names accepted by :class:`AutopilotCore` (``--controller`` on the command line).
CONTROLLERS = ("paper", "baseline")

_SAFE_MODES = (Mode.HOLD,)
# The modes and the event kind step() compares with every period, bound once: an enum member
# read from its class costs several times a module global in CPython 3.11.
_MANUAL, _AUTO, _RTL, _GUIDED = Mode.MANUAL, Mode.AUTO, Mode.RTL, Mode.GUIDED
_WAYPOINT_REACHED = EventKind.WAYPOINT_REACHED
#: Speed over ground astern beyond which the helm is reversed in an irons recovery, m/s.
_ASTERN_SPEED = 0.2


def _going_astern(nav) -> bool:
    """True when the GPS velocity points more than 120 deg off the bow at over _ASTERN_SPEED.

    From the raw course over ground, not the navigation's surge: at the speeds of a boat in irons
    (0.2-0.7 m/s) the estimator fades its course-based surge to the speed over ground, which is
    positive whichever way the boat moves."""
    sog, cog = nav.sog, nav.cog
    return (math.isfinite(sog) and math.isfinite(cog) and sog > _ASTERN_SPEED
            and math.cos(cog - nav.heading) < -0.5)
_FORWARDED_EVENTS = FORWARDED_EVENTS
_GUIDED_MODES = (Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.GUIDED)
_MODES = (Mode.MANUAL, Mode.HOLD, Mode.AUTO, Mode.LOITER, Mode.RTL, Mode.GUIDED)
#: MIS_DONE_BEHAVE values (ArduPilot Rover's ``ModeAuto::DoneBehaviour``, and RTL added) -> the
#: mode entered when the mission is complete; ACRO (2) is not a sailboat mode: HOLD.
MISSION_DONE_MODES = {0: Mode.HOLD, 1: Mode.LOITER, 2: Mode.HOLD, 3: Mode.MANUAL, 4: Mode.RTL}


@dataclass
class FailsafeParams:
    """The safe state, commanded when disarmed, in HOLD, and when the sensors go stale."""

    #: Rudder command while safe, rad. Centred: the boat neither turns nor stalls the rudder.
    rudder_rad: float = 0.0
    #: Sheet command while safe, rad (maximum sail angle). 90 deg = fully eased: the sail luffs at
    #: every apparent wind angle forward of the beam, as ArduPilot's sailboat HOLD does.
    sheet_rad: float = math.radians(90.0)


@dataclass
class CoreConfig:
    """Configuration of :class:`AutopilotCore`; the core's own vehicle parameters are its
    ``tunable`` fields (ranges enforced by the parameter store; a direct caller such as
    ``--speed`` is trusted)."""

    home_lat_deg: float
    home_lon_deg: float
    controller: str = "paper"                       # one of CONTROLLERS
    guidance: dict = field(default_factory=dict)    # GuidanceParams.from_dict keys
    gains: dict = field(default_factory=dict)       # controller parameter overrides
    navigation: dict = field(default_factory=dict)  # NavigationEstimator config
    failsafe: FailsafeParams = field(default_factory=FailsafeParams)
    default_speed_mps: float = tunable(
        4.0, "m/s", 0.1, 20.0, name="WP_SPEED",
        doc="set speed u_d* before any DO_CHANGE_SPEED mission item")
    loiter_radius_m: float = tunable(
        30.0, "m", 5.0, 1000.0, name="LOIT_RADIUS",
        doc="LOITER: stay within this distance of the loiter point (hold inside half of it)")
    manual_timeout_s: float = tunable(
        1.0, "s", 0.1, 10.0, name="MANUAL_TIMEOUT",
        doc="MANUAL: inputs older than this are dropped (rudder centred, sail eased)")
    rudder_max_rad: float = tunable(
        35.0, "deg", 5.0, 35.0, name="SERVO_RUD_MAX",
        doc="the rudder limit: both controllers saturate at it, every rudder command is clipped "
            "to +-this; MANUAL full scale. (The vehicle link's normalisation stays at the "
            "contract's 35 deg.)")
    sheet_max_rad: float = tunable(
        90.0, "deg", 10.0, 90.0, name="SERVO_SHEET_MAX",
        doc="sheet limit (fully eased): every sheet command is clipped to [0, this]; MANUAL "
            "full scale")
    #: 60 s: a sea breeze or gradient wind keeps its direction within a few degrees over a
    #: minute, while a frontal shift can turn it by tens of degrees within minutes.
    wind_fallback_s: float = tunable(
        60.0, "s", 0.0, 600.0, name="FS_WIND_HOLD",
        doc="anemometer fallback: sail on the last true-wind estimate while it is at most this "
            "old, then fail safe; 0: fail safe as soon as the apparent wind is stale")
    mission_done_behave: int = tunable(
        0, "-", 0, 4, name="MIS_DONE_BEHAVE",
        doc="after the last mission item: 0 HOLD, 1 LOITER at the last point, 2 ACRO (no "
            "sailboat ACRO: HOLD), 3 MANUAL, as ArduPilot Rover; 4 RTL (this autopilot's)")


class AutopilotCore(PointModes):
    """Navigation, mode logic, guidance and control, stepped on measurement time stamps.

    Parameters
    ----------
    config : CoreConfig
        Home position, controller selection and parameter overrides.
    """

    def __init__(self, config: CoreConfig):
        if config.controller not in CONTROLLERS:
            raise ValueError(
                f"unknown controller {config.controller!r}: choose one of {', '.join(CONTROLLERS)}")
        self.config = config
        self.navigation = NavigationEstimator(config.home_lat_deg, config.home_lon_deg,
                                              config.navigation or None)
        self.guidance, self.controller = self._build(config.guidance, config.gains,
                                                     config.rudder_max_rad)
        self._mode = Mode.HOLD
        self._armed = False
        self._failsafe_reason: str | None = None
        self._failsafe_events = 0
        self._wind_fallback = False           # sailing on the held true-wind estimate
        self._events: list[Event] = []        # what happened in the last step
        self._last_nav: NavState | None = None
        self._last_guidance: GuidanceOutput | None = None
        self._last_output: ControlOutput | None = None
        self._status: CoreStatus | None = None
        self.runner = MissionRunner([], config.default_speed_mps)
        self.segment = None
        self._mission_complete = False
        self.loiter_point = (0.0, 0.0)
        self._loiter_holding = True
        self._guidance_target = None          # what the guidance path currently is for
        self._loiter_radius = None            # of the current loiter, m (None: loiter_radius_m)
        self._guided_target = None            # GUIDED: the point sailed to (north, east), m
        self._guided_arrived = True
        self._next_start = None               # where the next mission path starts (hold, jump)
        self._jumped_at = None                # the step time of the last DO_JUMP
        self._hold_until = None
        self._manual = (0.0, 0.0, -math.inf)  # rudder_norm, sheet_norm, time
        self._speed_override = None           # DO_CHANGE_SPEED command, m/s
        self._last_step_time: float | None = None

    def _build(self, guidance, gains, rudder_max_rad):
        guidance_params = GuidanceParams.from_dict(guidance or {})
        gains = dict(gains or {})
        if "rudder_max" not in gains and "rudder_max_deg" not in gains:
            # One rudder limit (SERVO_RUD_MAX): the controllers saturate where the core clips.
            gains["rudder_max"] = rudder_max_rad
        if self.config.controller == "paper":
            # One source for k_x, theta_max and vartheta_max: the controller reads the guidance's.
            return (CompositeILOS(guidance_params),
                    PaperController(PaperControllerParams.from_dict(gains or {}), guidance_params))
        return (BaselineGuidance(guidance_params),
                BaselineController(BaselineControllerParams.from_dict(gains or {}),
                                   guidance_params))

    def reconfigure(self, guidance=None, gains=None, **core_values):
        """Apply changed parameters now: rebuild the guidance and the controller (the current
        leg is re-entered from its start, the adaptive estimates restart from their nominal
        values) and set the core's own values (``CoreConfig`` field names).

        Raises
        ------
        ValueError
            If the combination is invalid; nothing changes then.
        """
        for key in core_values:
            if not hasattr(self.config, key):
                raise ValueError(f"unknown core setting {key!r}")
        new_guidance, new_controller = self._build(
            guidance, gains, core_values.get("rudder_max_rad", self.config.rudder_max_rad))
        self.config.guidance, self.config.gains = guidance or {}, gains or {}
        for key, value in core_values.items():
            setattr(self.config, key, value)
        self.guidance, self.controller = new_guidance, new_controller
        self.segment = None
        self._guidance_target = None

    # --- measurements -----------------------------------------------------------------------
    def on_gps(self, time_s, lat_deg, lon_deg, sog_mps, cog_rad, fix_ok=True):
        self.navigation.on_gps(time_s, lat_deg, lon_deg, sog_mps, cog_rad, fix_ok)

    def on_ahrs(self, time_s, roll_rad, heading_rad, roll_rate_rps, yaw_rate_rps):
        self.navigation.on_ahrs(time_s, roll_rad, heading_rad, roll_rate_rps, yaw_rate_rps)

    def on_wind(self, time_s, apparent_speed_mps, apparent_angle_rad):
        self.navigation.on_wind(time_s, apparent_speed_mps, apparent_angle_rad)

    def reset_navigation(self):
        """Start the navigation estimate afresh (the vehicle's time base restarted)."""
        self.navigation = NavigationEstimator(self.config.home_lat_deg, self.config.home_lon_deg,
                                              self.config.navigation or None)
        self._last_step_time = None

    # --- anemometer fallback -------------------------------------------------------------------
    def _wind_fallback_state(self, nav: NavState) -> NavState:
        """``nav`` itself, or, when only the apparent wind is stale and the held true-wind
        estimate is young enough (``wind_fallback_s``), ``nav`` made valid with the apparent wind
        computed from that estimate. Sets :attr:`wind_fallback` and the events
        ``wind_fallback`` / ``wind_fallback_end``."""
        use = False
        if not nav.valid and self.config.wind_fallback_s > 0.0:
            cfg = self.navigation.config
            estimate_age = self.navigation.wind_estimate_age_s
            use = (nav.gps_age_s <= cfg.gps_timeout_s and nav.ahrs_age_s <= cfg.ahrs_timeout_s
                   and math.isfinite(nav.wind_age_s) and nav.wind_age_s > cfg.wind_timeout_s
                   and estimate_age <= self.config.wind_fallback_s)
        if use != self._wind_fallback:
            self._wind_fallback = use
            self._events.append(Event(EventKind.WIND_FALLBACK if use else EventKind.WIND_FALLBACK_END))
        if not use:
            return nav
        speed, angle = self._apparent_wind_from_true(nav)
        if not (math.isfinite(speed) and math.isfinite(angle)):
            self._wind_fallback = False
            self._events.append(Event(EventKind.WIND_FALLBACK_END))
            return nav
        return replace(nav, apparent_wind_speed=speed, apparent_wind_angle=angle, valid=True)

    def _apparent_wind_from_true(self, nav: NavState) -> tuple:
        """Apparent wind (speed m/s, angle FROM bow-relative rad, + starboard) at the
        anemometer position from the true-wind estimate and the boat's motion in ``nav``."""
        cfg = self.navigation.config
        heel = min(cfg.max_heel_for_projection_rad, max(-cfg.max_heel_for_projection_rad,
                                                        nav.heel))
        # The model's "toward" angle alpha_tw = FROM + pi (docs/architecture.md conventions).
        relative = nav.true_wind_from + math.pi - nav.heading          # alpha_tw - psi
        # X&J eqs. (17)-(18), components of eq. (20), at the sensor position (x_s, y_s, z_s):
        #   v_awu = v_tw cos(alpha_tw - psi) - u + r y_s
        #   v_awv = v_tw sin(alpha_tw - psi) cos(phi) - v - r x_s + p z_s
        apparent_surge = (nav.true_wind_speed * math.cos(relative) - nav.surge
                          + nav.yaw_rate * cfg.wind_sensor_y_m)
        apparent_sway = (nav.true_wind_speed * math.sin(relative) * math.cos(heel) - nav.sway
                         - nav.yaw_rate * cfg.wind_sensor_x_m + nav.roll_rate * cfg.wind_sensor_z_m)
        # X&J eq. (19): alpha_aw = atan2(v_awv, -v_awu); the anemometer's angle is -alpha_aw
        # (FROM, clockwise positive), wrapped to (-pi, pi].
        angle = math.atan2(-apparent_sway, -apparent_surge)
        if angle == -math.pi:
            angle = math.pi
        return math.hypot(apparent_surge, apparent_sway), angle

    # --- mission and modes ------------------------------------------------------------------
    def set_plan(self, items, current_seq=None):
        """Load a mission as :class:`PlanItem` (local metres about home); keep the mode."""
        self.runner = MissionRunner(items, self.config.default_speed_mps)
        if current_seq is not None:
            self.runner.current_seq = int(current_seq)
        self.segment = None
        self._hold_until = None
        self._next_start = None
        self._guidance_target = None
        self._mission_complete = False

    def set_mission(self, waypoints, set_speed_mps, start_index=0):
        """Convenience: a mission of local waypoints ``(north, east[, radius])`` at one set speed;
        waypoint i gets sequence number i. Arms and switches to AUTO."""
        items = []
        for i, w in enumerate(waypoints):
            radius = float(w[2]) if len(w) > 2 and w[2] else 0.0
            items.append(PlanItem(i, WAYPOINT, float(w[0]), float(w[1]), radius))
        self.config.default_speed_mps = float(set_speed_mps)
        self.set_plan(items, start_index)
        self.arm(True)
        self.set_mode(Mode.AUTO)

    def arm(self, armed: bool) -> None:
        """Arm (the boat sails its mode) or disarm (the safe state, whatever the mode)."""
        self._armed = bool(armed)

    def set_home(self, lat_deg: float, lon_deg: float) -> None:
        """Move home, the origin of the local plane (the navigation re-anchors its fixes)."""
        self.config.home_lat_deg, self.config.home_lon_deg = lat_deg, lon_deg
        self.navigation.set_home(lat_deg, lon_deg)

    def set_current(self, seq):
        """Jump to mission item ``seq`` (MISSION_SET_CURRENT)."""
        self.runner.current_seq = int(seq)
        self.segment = None
        self._guidance_target = None
        self._mission_complete = False
        self._hold_until = None
        self._next_start = None

    def set_mode(self, mode) -> bool:
        """Switch mode; False if the mode is not one this autopilot sails."""
        try:
            mode = Mode(int(mode))
        except ValueError:
            return False
        if mode not in _MODES:
            return False
        nav = self._last_nav
        here = (nav.north, nav.east) if nav is not None else (0.0, 0.0)
        if mode == Mode.LOITER and self._mode != Mode.LOITER:
            self._begin_loiter(here)
        if mode == Mode.GUIDED and self._mode != Mode.GUIDED:
            # ArduPilot's GUIDED without a destination stops where it is: here, loiter.
            self._guided_target, self._guided_arrived = here, True
            self._begin_loiter(here)
        if mode == Mode.RTL and self._mode != Mode.RTL:
            self._guidance_target = None
        if mode == Mode.AUTO and self._mode != Mode.AUTO:
            self.segment = None
            self._guidance_target = None
            self._mission_complete = False
        self._mode = mode
        return True

    def reset_jumps(self) -> None:
        """Forget the DO_JUMPs taken (the mission is started again)."""
        self.runner.reset_jumps()

    def set_speed(self, speed_mps=None):
        """Override the set speed u_d* now (``DO_CHANGE_SPEED`` as a command); None: back to the
        mission's. Returns False for a speed that is not finite and positive."""
        if speed_mps is None:
            self._speed_override = None
        elif not (math.isfinite(speed_mps) and speed_mps > 0):
            return False
        else:
            self._speed_override = float(speed_mps)
        seg_speed = self.segment.set_speed if self.segment is not None else \
            self.config.default_speed_mps
        self.guidance.set_speed(self._speed_override or seg_speed)
        return True

    def manual_input(self, rudder_norm, sheet_norm, time_s):
        """MANUAL mode inputs: rudder in [-1, 1] (+ to starboard), sheet in [0, 1] (1 = eased)."""
        if not (math.isfinite(rudder_norm) and math.isfinite(sheet_norm)):
            return
        self._manual = (min(1.0, max(-1.0, rudder_norm)), min(1.0, max(0.0, sheet_norm)), time_s)

    # --- control -----------------------------------------------------------------------------
    def _safe(self, why):
        fs = self.config.failsafe
        return ControlOutput(fs.rudder_rad, fs.sheet_rad, 0.0, {"safe": why})

    def _stale_reason(self, nav):
        nc = self.navigation.config
        for name, age, limit in (("gps", nav.gps_age_s, nc.gps_timeout_s),
                                 ("ahrs", nav.ahrs_age_s, nc.ahrs_timeout_s),
                                 ("wind", nav.wind_age_s, nc.wind_timeout_s)):
            if not math.isfinite(age) or age > limit:
                return name
        return "navigation"

    def _follow(self, target_key, waypoints, speed, nav, dt, origin=None):
        if self._guidance_target != target_key:
            self.guidance.set_path(waypoints, 0, origin)
            self.guidance.set_speed(self._speed_override or speed)
            self.controller.reset()
            self._guidance_target = target_key
        g = self.guidance.update(nav, dt)
        self._last_guidance = g
        return g

    def _auto(self, nav, dt, t):
        if self._hold_until is not None:
            if t < self._hold_until:
                # A sailboat cannot stop: it loiters about the point (ArduPilot's sailboat).
                return self._loiter(nav, dt, t)
            self._hold_until = None
            nxt = self.runner.next_seq_after(self.segment.end_seq) if self.segment else None
            if self.segment is not None:
                self._next_start = self.segment.loiter_point
            self.segment = None
            if nxt is None:
                self._complete()
                return self._safe("complete")
            self.runner.current_seq = nxt
        if self.segment is None:
            if self.runner.empty:
                return self._safe("no mission")
            self.segment = self.runner.segment_from(self.runner.current_seq, (nav.north, nav.east),
                                                    self._next_start)
            self._next_start = None
            self._guidance_target = None
            if self.segment is None:
                self._complete()
                return self._safe("complete")
        seg = self.segment
        if not seg.waypoints:                     # the mission continues with RTL or LOITER
            return self._end_segment(seg, nav, dt, t)
        g = self._follow(("auto", seg), list(seg.waypoints), seg.set_speed, nav, dt)
        for ev in g.events:
            if ev.kind is _WAYPOINT_REACHED:
                i = ev.seq
                seq = seg.seqs[i] if 0 <= i < len(seg.seqs) else None
                if seq is not None:
                    self._events.append(Event(EventKind.WAYPOINT_REACHED, seq=seq))
                    nxt = self.runner.next_seq_after(seq)
                    self.runner.current_seq = nxt if nxt is not None else seq
            elif ev.kind in _FORWARDED_EVENTS:
                self._events.append(ev)
        if 0 <= g.target_index < len(seg.seqs) and seg.seqs[g.target_index] is not None:
            self.runner.current_seq = seg.seqs[g.target_index]   # MISSION_CURRENT: the target
        if g.mission_complete:
            return self._end_segment(seg, nav, dt, t)
        return self._control(nav, g, dt)

    def _control(self, nav, g, dt):
        """The controller's step on the guidance output, with the helm reversed when the boat
        goes astern during an irons recovery (docs/seamanship.md): the flow then meets the rudder
        from behind and its yaw moment changes sign, as every helmsman knows (and the plant
        reproduces: with the rudder to port at -0.6 m/s the bow swings to starboard)."""
        out = self.controller.step(nav, g, dt)
        if g.recovery != "sailing" and _going_astern(nav):
            out.rudder = -out.rudder
            out.signals["helm_reversed"] = 1.0
        return out

    def _end_segment(self, seg, nav, dt, t):
        if seg.end == "hold":
            self._hold_until = t + seg.hold_s
            self._begin_loiter(seg.loiter_point, True, seg.loiter_radius)
            self._events.append(Event(EventKind.HOLD, hold_s=seg.hold_s))
            return self._loiter(nav, dt, t)
        if seg.end == "jump":
            # The jump is taken (or passed) as the next segment is cut; it starts at the last
            # waypoint of this one.
            self.runner.current_seq = seg.end_seq
            self._next_start = (seg.waypoints[-1][0], seg.waypoints[-1][1])
            self.segment = None
            if self._jumped_at == t:
                return self._safe("jump")     # one jump per step (a loop of zero length)
            self._jumped_at = t
            return self._auto(nav, dt, t)
        if seg.end == "rtl":
            self.set_mode(Mode.RTL)
            self._events.append(Event(EventKind.RTL))
            return self._rtl(nav, dt, t)
        if seg.end == "loiter":
            self._mode = Mode.LOITER
            self._begin_loiter(seg.loiter_point, False)
            self._loiter_start = (nav.north, nav.east)
            self._events.append(Event(EventKind.LOITER))
            return self._loiter(nav, dt, t)
        self._complete()
        return self._safe("complete")

    def _complete(self):
        if not self._mission_complete:
            self._mission_complete = True
            self._events.append(MISSION_COMPLETE)
        done = MISSION_DONE_MODES.get(int(self.config.mission_done_behave), Mode.HOLD)
        if done == Mode.LOITER:
            seg = self.segment
            nav = self._last_nav
            point = seg.loiter_point if seg is not None and seg.waypoints else (
                (nav.north, nav.east) if nav is not None else (0.0, 0.0))
            self._mode = Mode.LOITER
            self._begin_loiter(point)
        elif done == Mode.RTL:
            self.set_mode(Mode.RTL)
        else:
            self._mode = done

    def step(self, time_s: float) -> CoreStatus:
        """Run one control period at time ``time_s`` (s); the record holds the actuator commands
        (``output``), the state after the step and its typed events."""
        # max(0, elapsed) as a comparison: with two arguments the builtins min and max cost ten
        # times as much (CPython 3.11); the hot path compares in their order throughout.
        if self._last_step_time is None:
            dt = 0.0
        else:
            elapsed = time_s - self._last_step_time
            dt = elapsed if elapsed > 0.0 else 0.0
        self._last_step_time = time_s
        self._events = []
        nav = self.navigation.state(time_s)
        if not nav.valid or self._wind_fallback:     # else the fallback has nothing to do
            nav = self._wind_fallback_state(nav)
        self._last_nav = nav
        if dt <= 0.0:
            dt = 1e-3
        out = self._step_mode(nav, dt, time_s)
        if not (math.isfinite(out.rudder) and math.isfinite(out.sheet)):
            # Never let a non-finite command reach the servos: hold the safe state this period.
            out = self._safe("nonfinite")
        c = self.config
        if abs(out.rudder) > c.rudder_max_rad or not 0.0 <= out.sheet <= c.sheet_max_rad:
            # Servo limits (SERVO_RUD_MAX, SERVO_SHEET_MAX): end-stop protection.
            out.rudder = min(c.rudder_max_rad, max(-c.rudder_max_rad, out.rudder))
            out.sheet = min(c.sheet_max_rad, max(0.0, out.sheet))
        self._last_output = out
        self._status = CoreStatus(
            time_s, out, nav, self._last_guidance, self._mode, self._armed,
            self._failsafe_reason, self._wind_fallback, self._mission_complete,
            self.runner.current_seq, tuple(self._events))
        return self._status

    def _step_mode(self, nav, dt, t):
        if self._mode == _MANUAL:
            self._set_failsafe(None)
            rn, sn, tm = self._manual
            if t - tm > self.config.manual_timeout_s:
                return self._safe("manual timeout")
            c = self.config
            return ControlOutput(rn * c.rudder_max_rad, sn * c.sheet_max_rad, 0.0, {"manual": 1.0})
        if not self._armed or self._mode in _SAFE_MODES:
            self._set_failsafe(None if nav.valid else self._stale_reason(nav))
            return self._safe("disarmed" if not self._armed else "hold")
        if not nav.valid:
            self._set_failsafe(self._stale_reason(nav))
            return self._safe("failsafe")
        if self._failsafe_reason is not None:
            self._set_failsafe(None)
        if self._mode == _AUTO:
            return self._auto(nav, dt, t)
        if self._mode == _RTL:
            return self._rtl(nav, dt, t)
        if self._mode == _GUIDED:
            return self._guided(nav, dt, t)
        return self._loiter(nav, dt, t)

    def _set_failsafe(self, reason):
        if reason != self._failsafe_reason:
            if reason is not None:
                self._failsafe_events += 1
                self._events.append(Event(EventKind.FAILSAFE, reason=reason))
            elif self._failsafe_reason is not None:
                self._events.append(Event(EventKind.FAILSAFE_CLEARED))
            self._failsafe_reason = reason

    # --- read-only view (nothing outside the core writes its state) -------------------------
    @property
    def failsafe_active(self) -> bool:
        return self._failsafe_reason is not None

    @property
    def status(self) -> CoreStatus | None:
        """The record the last :meth:`step` returned (None before the first)."""
        return self._status

    @property
    def mode(self) -> Mode:
        return self._mode

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def home(self) -> tuple[float, float]:
        """Home latitude and longitude, deg (the origin of the local plane)."""
        return self.config.home_lat_deg, self.config.home_lon_deg

    @property
    def failsafe_reason(self) -> str | None:
        return self._failsafe_reason

    @property
    def failsafe_events(self) -> int:
        """How many times the core has entered a failsafe."""
        return self._failsafe_events

    @property
    def wind_fallback(self) -> bool:
        """True while the core sails on the held true-wind estimate (anemometer stale)."""
        return self._wind_fallback

    @property
    def events(self) -> tuple:
        """The events of the last step."""
        return tuple(self._events)

    @property
    def last_nav(self) -> NavState | None:
        return self._last_nav

    @property
    def last_guidance(self) -> GuidanceOutput | None:
        return self._last_guidance

    @property
    def last_output(self) -> ControlOutput | None:
        return self._last_output

    @property
    def mission_complete(self) -> bool:
        return self._mission_complete
