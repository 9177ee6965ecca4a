"""The autopilot process as the ground station's ``vehicle`` (:class:`autopilot.vehicle_state.Vehicle`):
what each request does to the core and the stores, and what the state reads are. A mixin of
:class:`autopilot.process.AutopilotProcess` (which owns ``core``, ``vehicle``, ``mission_store``,
``home``, ``vehicle_lost``, ``say`` and the state persistence).

Arming (docs/ground-station.md#arming): every arming path runs the pre-arm checks of
:mod:`autopilot.arming` (unless forced, or ``ARMING_CHECK`` 0), reports each failure as
``PreArm: ...`` and refuses with ``MAV_RESULT_FAILED``; arming sets home from the current fix
unless home was given (``--home``, ``DO_SET_HOME``), as ArduPilot does.
"""
from __future__ import annotations

import math
import time

from autopilot.arming import prearm_failures, parameter_failure
from autopilot.modes import Mode
from navlib.geodesy import geodetic_to_ned
from autopilot.tunables import core_configuration
from mavlink_bridge import vehicle_link as vl
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_FAILED, MAV_RESULT_TEMPORARILY_REJECTED,
    MAV_SEVERITY_CRITICAL, MAV_SEVERITY_WARNING, MISSION_STATE_ACTIVE, MISSION_STATE_COMPLETE,
    MISSION_STATE_NO_MISSION, MISSION_STATE_NOT_STARTED, MISSION_STATE_PAUSED)
from mavlink_bridge.gcs_encoding import SENSOR_PREARM

#: The modes a restart may resume (BOOT_RESUME): GUIDED's point is not kept, so not GUIDED.
RESUMABLE_MODES = (Mode.AUTO, Mode.RTL, Mode.LOITER)
#: MISSION_CURRENT.mission_mode: 1 in a mode that runs the mission (AUTO), 2 suspended.
_MISSION_MODE_IN, _MISSION_MODE_SUSPENDED = 1, 2


class VehicleAdapter:
    """The ``vehicle`` interface used by autopilot/gcs.py (docs/architecture.md)."""

    @property
    def mode(self):
        return int(self.core.mode)

    @property
    def armed(self):
        return self.core.armed

    @property
    def nav(self):
        return self.core.last_nav

    @property
    def guidance(self):
        return self.core.last_guidance

    @property
    def output(self):
        return self.core.last_output

    @property
    def gps_fix(self):
        """The last GPS record from the boat (GPS_RAW_INT), or None."""
        return self.last_fix

    @property
    def failsafe(self):
        if self.vehicle_lost is not None:
            return "vehicle link"
        return self.core.failsafe_reason

    def boot_time_s(self):
        return time.monotonic() - self.t0

    def sensor_health(self):
        nav = self.core.last_nav
        def h(age, limit):
            return (math.isfinite(age), math.isfinite(age) and age <= limit)
        prearm = (True, self.core.armed or not self.prearm_failures())
        if nav is None:
            out = {k: (False, False) for k in ("gps", "ahrs", "anemometer", "vehicle link")}
            out[SENSOR_PREARM] = prearm
            return out
        return {"gps": h(nav.gps_age_s, vl.GPS_STALE_S), "ahrs": h(nav.ahrs_age_s, vl.ATTITUDE_STALE_S),
                "anemometer": h(nav.wind_age_s, vl.WIND_STALE_S),
                "vehicle link": (self.vehicle.has_peer,
                                 self.vehicle_lost is None), SENSOR_PREARM: prearm}

    # --- arming ---------------------------------------------------------------------------
    def _param(self, name):
        return self.parameter_store.get(name)

    def prearm_failures(self, for_mission=False):
        """The failing pre-arm checks as ``PreArm: ...`` texts (autopilot/arming.py)."""
        values = self.parameter_store.values()
        nc = self.core.navigation.config
        link = None
        if not self.vehicle.has_peer:
            link = "no heartbeat from the boat"
        elif self.vehicle_lost is not None:
            link = "lost"
        mission = None
        if for_mission and self._nothing_to_sail():
            mission = "no waypoints to sail (item 0 is home)"
        return prearm_failures(
            fix=self.last_fix, nav=self.core.last_nav,
            timeouts=(nc.gps_timeout_s, nc.ahrs_timeout_s, nc.wind_timeout_s),
            eph_max_m=self._param("ARM_GPS_EPH"), min_fix_type=vl.GPS_MIN_FIX_TYPE,
            vehicle_link=link, mission=mission,
            parameters=parameter_failure(values, core_configuration(values)["guidance"]))

    def _arming_refused(self, force, for_mission=False):
        """None if the boat may arm, else MAV_RESULT_FAILED after saying every failure."""
        if force or not self._param("ARMING_CHECK"):
            return None
        failures = self.prearm_failures(for_mission)
        for text in failures:
            self.say(text, MAV_SEVERITY_CRITICAL)
        return MAV_RESULT_FAILED if failures else None

    def _arm_now(self, forced=False):
        """Arm: home from the current fix unless it was given (ArduPilot sets home at arming)."""
        fix = self.last_fix
        if not self.home_locked and fix is not None and fix.fix_type >= vl.GPS_MIN_FIX_TYPE:
            self._set_home(fix.lat_deg, fix.lon_deg)
        self.core.arm(True)
        self._save_state()
        self.say("armed" + (" (forced: pre-arm checks skipped)" if forced else ""))

    def run_prearm_checks(self):
        """MAV_CMD_RUN_PREARM_CHECKS: say every failure (ArduPilot: refused while armed)."""
        if self.core.armed:
            return MAV_RESULT_TEMPORARILY_REJECTED
        failures = self.prearm_failures()
        for text in failures:
            self.say(text, MAV_SEVERITY_CRITICAL)
        if not failures:
            self.say("PreArm checks passed")
        return MAV_RESULT_ACCEPTED

    def request_mode(self, mode):
        if mode == Mode.AUTO and self.core.armed and self._nothing_to_sail():
            self.say("Mode AUTO refused: no waypoints to sail", MAV_SEVERITY_WARNING)
            return MAV_RESULT_FAILED
        if not self.core.set_mode(mode):
            return MAV_RESULT_FAILED  # an unsupported mode: ArduPilot answers FAILED
        if int(mode) == Mode.AUTO:
            self.mission_started = True
        self._save_state()
        self.say(f"mode {Mode(self.core.mode).name}")
        return MAV_RESULT_ACCEPTED

    def request_arm(self, arm, force=False):
        if not arm:
            self.core.arm(False)
            self._save_state()
            self.say("disarmed")
            return MAV_RESULT_ACCEPTED
        if self.core.armed:
            return MAV_RESULT_ACCEPTED
        refused = self._arming_refused(force, for_mission=self.core.mode == Mode.AUTO)
        if refused is not None:
            return refused
        self._arm_now(forced=force)
        return MAV_RESULT_ACCEPTED

    def _nothing_to_sail(self):
        """No waypoint after home (item 0) in the stored mission."""
        return len(self.mission_store.items) <= 1 or (self.home is not None
                                                      and self.core.runner.empty)

    def start_mission(self, first=0, last=0):
        if self._nothing_to_sail():
            self.say("Mission: no waypoints to sail (item 0 is home)", MAV_SEVERITY_WARNING)
            return MAV_RESULT_DENIED  # no mission
        if not self.core.armed:
            refused = self._arming_refused(False, for_mission=True)
            if refused is not None:
                return refused
        self.set_mission_current(max(1, int(first)))
        self.core.reset_jumps()          # the mission starts again: every DO_JUMP afresh
        if not self.core.armed:
            self._arm_now()
        self.core.set_mode(Mode.AUTO)
        self.mission_started = True
        self._save_state()
        self.say("mission started")
        return MAV_RESULT_ACCEPTED

    # --- home and mission ---------------------------------------------------------------------
    def set_home(self, lat_deg=None, lon_deg=None):
        """MAV_CMD_DO_SET_HOME: the current position (None) or the given one; home is then
        kept at arming (ArduPilot locks a home set this way)."""
        if lat_deg is None:
            fix = self.last_fix
            if fix is None or fix.fix_type < vl.GPS_MIN_FIX_TYPE:
                return MAV_RESULT_TEMPORARILY_REJECTED
            lat_deg, lon_deg = fix.lat_deg, fix.lon_deg
        self.home_locked = True
        self._set_home(lat_deg, lon_deg)
        return MAV_RESULT_ACCEPTED

    def mission_state(self):
        """(MISSION_STATE, mission mode) for MISSION_CURRENT."""
        auto = self.core.mode == Mode.AUTO
        mode = _MISSION_MODE_IN if auto else _MISSION_MODE_SUSPENDED
        if self._nothing_to_sail():
            return MISSION_STATE_NO_MISSION, mode
        if self.core.mission_complete:
            return MISSION_STATE_COMPLETE, mode
        if auto and self.core.armed:
            return MISSION_STATE_ACTIVE, mode
        if self.mission_started:
            return MISSION_STATE_PAUSED, mode
        return MISSION_STATE_NOT_STARTED, mode

    def set_mission_current(self, seq):
        seq = int(seq)
        if seq == 0 and len(self.mission_store.items) > 1:
            seq = 1          # item 0 is home, never a target: the mission starts at 1
        try:
            self.mission_store.set_current(seq)
        except ValueError:
            return False
        self.core.set_current(seq)
        return True

    def guided_goto(self, lat_deg, lon_deg, change_mode=True):
        """GUIDED: sail to (lat_deg, lon_deg), then loiter there (DO_REPOSITION,
        SET_POSITION_TARGET_GLOBAL_INT, a mission item with current 2). Outside GUIDED the mode
        changes first when ``change_mode`` (DO_REPOSITION's flag), else DENIED, as ArduPilot."""
        if self.home is None:
            self.say("Guided: no home yet (no fix)", MAV_SEVERITY_WARNING)
            return MAV_RESULT_TEMPORARILY_REJECTED
        if self.core.mode != Mode.GUIDED:
            if not change_mode:
                return MAV_RESULT_DENIED
            result = self.request_mode(Mode.GUIDED)
            if result != MAV_RESULT_ACCEPTED:
                return result
        north, east = geodetic_to_ned(lat_deg, lon_deg, *self.home)
        old = self.core.guided_target
        if old is not None and math.hypot(north - old[0], east - old[1]) < 0.5:
            return MAV_RESULT_ACCEPTED     # the same point again (a streamed target): no new leg
        if not self.core.set_guided_target(north, east):
            return MAV_RESULT_DENIED
        self.say(f"guided to {lat_deg:.7f}, {lon_deg:.7f} ({math.hypot(north, east):.0f} m "
                 f"from home)")
        return MAV_RESULT_ACCEPTED

    def set_speed(self, speed_mps=None):
        """DO_CHANGE_SPEED as a command: the set speed now (None: back to the mission's)."""
        if not self.core.set_speed(speed_mps):
            return MAV_RESULT_DENIED
        self.say(f"set speed {speed_mps:.2f} m/s" if speed_mps is not None else
                 "set speed: the mission's")
        return MAV_RESULT_ACCEPTED

    def manual_input(self, rudder_norm, sheet_norm):
        self.core.manual_input(rudder_norm, sheet_norm, self._core_time())

    def mission_changed(self, *args):
        self.mission_started = False
        self._load_mission()

    # --- restart --------------------------------------------------------------------------
    def _check_resume(self):
        """A pending resume (BOOT_RESUME, --auto): refused from another launch site, done once
        the pre-arm checks pass (docs/ground-station.md#restart-and-home)."""
        mode = self.resume_pending
        fix = self.last_fix
        if mode is None or fix is None or fix.fix_type < vl.GPS_MIN_FIX_TYPE:
            return
        if self.resume_home is not None:
            north, east = geodetic_to_ned(fix.lat_deg, fix.lon_deg, *self.resume_home)
            distance, limit = math.hypot(north, east), self._param("BOOT_RESUME_DIST")
            if distance > limit:
                self.resume_pending = None
                self.say(f"Resume refused: {distance:.0f} m from the stored home (BOOT_RESUME_DIST "
                         f"{limit:g} m); disarmed in HOLD", MAV_SEVERITY_WARNING)
                return
        if self._param("ARMING_CHECK") and self.prearm_failures(mode == Mode.AUTO):
            return          # waits for the sensors; said once they pass, or at an ARM attempt
        self.resume_pending = None
        if mode == Mode.AUTO and self.mission_store.current == 0:
            self.set_mission_current(1)          # item 0 is home
        self._arm_now()
        self.core.set_mode(mode)
        self.mission_started = mode == Mode.AUTO
        self._save_state()
        self.say(f"resumed {Mode(mode).name} at mission item {self.mission_store.current}")

    def _plan_resume(self, stored):
        """At start: what to resume (nothing by default: boot disarmed in HOLD)."""
        mode = int(stored.get("mode", Mode.HOLD)) if stored else Mode.HOLD
        if self.args.auto and self.mission_store.items:
            self.resume_pending = Mode.AUTO
        elif (self._param("BOOT_RESUME") and stored and stored.get("armed")
              and mode in RESUMABLE_MODES):
            self.resume_pending = Mode(mode)
        store_home = self.mission_store.home
        self.resume_home = ((store_home.latitude_deg, store_home.longitude_deg)
                            if store_home is not None else self.home)
        if self.resume_pending is not None:
            self.say(f"will resume {self.resume_pending.name} once the pre-arm checks pass")
