"""The autopilot process as the ground station's ``vehicle`` (:class:`autopilot.vehicle_state.Vehicle`):
what each request does to the core and the stores, and what the state reads are. A mixin of
:class:`autopilot.process.AutopilotProcess` (which owns ``core``, ``vehicle``, ``mission_store``,
``home``, ``vehicle_lost``, ``say`` and the state persistence)."""
from __future__ import annotations

import math
import time

from autopilot.modes import Mode
from mavlink_bridge import vehicle_link as vl
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_FAILED, MAV_RESULT_TEMPORARILY_REJECTED)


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
        if nav is None:
            return {k: (False, False) for k in ("gps", "ahrs", "anemometer", "vehicle link")}
        return {"gps": h(nav.gps_age_s, vl.GPS_STALE_S), "ahrs": h(nav.ahrs_age_s, vl.ATTITUDE_STALE_S),
                "anemometer": h(nav.wind_age_s, vl.WIND_STALE_S),
                "vehicle link": (self.vehicle.has_peer,
                                 self.vehicle_lost is None)}

    def request_mode(self, mode):
        if not self.core.set_mode(mode):
            return MAV_RESULT_FAILED  # an unsupported mode: ArduPilot answers FAILED
        self._save_state()
        self.say(f"mode {Mode(self.core.mode).name}")
        return MAV_RESULT_ACCEPTED

    def request_arm(self, arm, force=False):
        if arm and self.home is None and not force:
            return MAV_RESULT_TEMPORARILY_REJECTED  # until home (first GPS fix) is known
        self.core.arm(bool(arm))
        self._save_state()
        self.say("armed" if arm else "disarmed")
        return MAV_RESULT_ACCEPTED

    def start_mission(self, first=0, last=0):
        if not self.mission_store.items:
            return MAV_RESULT_DENIED  # no mission
        if first:
            self.set_mission_current(first)
        self.core.arm(True)
        self.core.set_mode(Mode.AUTO)
        self._save_state()
        self.say("mission started")
        return MAV_RESULT_ACCEPTED

    def set_mission_current(self, seq):
        try:
            self.mission_store.set_current(int(seq))
        except ValueError:
            return False
        self.core.set_current(int(seq))
        return True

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
        self._load_mission()
