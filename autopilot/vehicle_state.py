"""The ``vehicle`` object through which the ground-station side sees and commands the autopilot.

``autopilot/gcs.py`` (:class:`autopilot.gcs.GroundStationServer`) talks to the rest of the
autopilot only through an object with this interface; ``autopilot/process.py`` implements it
(``docs/architecture.md``, "The autopilot process and its ground-station side"). The Protocol is
structural: any object with these members works, a test's small fake included.

MAV_RESULT values returned by the request methods (common.xml): 0 ACCEPTED, 1
TEMPORARILY_REJECTED, 2 DENIED, 3 UNSUPPORTED, 4 FAILED. The ground-station server checks the
arguments before it calls (a mode it cannot decode, NaN or out-of-range parameters are refused
there), so the vehicle sees only well-formed requests.
"""
from __future__ import annotations

from typing import Optional, Protocol, runtime_checkable

from autopilot.types import ControlOutput, GuidanceOutput, NavState
from mavlink_bridge.gcs_encoding import (  # the sensor names of sensor_health()
    SENSOR_AHRS, SENSOR_ANEMOMETER, SENSOR_GPS, SENSOR_NAMES, SENSOR_VEHICLE_LINK)

# Values of failsafe (None when no failsafe is active).
FAILSAFE_REASONS = ("gps", "ahrs", "wind", "vehicle link")


@runtime_checkable
class ActuatorFeedback(Protocol):
    """Actual actuator angles after the servo lag, as the boat reports them (rad).

    ``mavlink_bridge.vehicle_link.ActuatorFeedbackRecord`` is one.
    """

    rudder_rad: float        # actual rudder angle, + turns to starboard
    sheet_rad: float         # actual sheet (largest boom angle the sheet allows)
    sail_angle_rad: float    # measured boom angle delta_s, + boom to starboard


@runtime_checkable
class Vehicle(Protocol):
    """What the ground-station server reads and asks of the autopilot.

    Attributes
    ----------
    system_id : int
        MAVLink system id, 1-255 (1 + instance by default).
    mode : int
        Current mode, ArduPilot Rover numbering (:class:`autopilot.modes.Mode`).
    armed : bool
    nav : NavState or None
        Latest navigation state (None before the first one).
    guidance : GuidanceOutput or None
        Latest guidance output (None outside the guided modes or before the first).
    output : ControlOutput or None
        Latest actuator command.
    feedback : ActuatorFeedback or None
        Latest actuator feedback from the boat.
    home : (float, float) or None
        Home (lat_deg, lon_deg); the origin of ``nav.north``/``nav.east``.
    failsafe : str or None
        None, or the reason of the active failsafe: ``"gps"``, ``"ahrs"``, ``"wind"``,
        ``"vehicle link"``.
    """

    system_id: int
    mode: int
    armed: bool
    nav: Optional[NavState]
    guidance: Optional[GuidanceOutput]
    output: Optional[ControlOutput]
    feedback: Optional[ActuatorFeedback]
    home: Optional[tuple]
    failsafe: Optional[str]

    def sensor_health(self) -> dict:
        """``{name: (present, healthy)}`` for ``"gps"``, ``"ahrs"``, ``"anemometer"`` and
        ``"vehicle link"`` (both bools)."""

    def boot_time_s(self) -> float:
        """Seconds since the autopilot started (``time_boot_ms`` of the telemetry), >= 0."""

    def request_mode(self, mode: int) -> int:
        """Switch to ``mode`` (one of ``autopilot.modes.SUPPORTED_MODES``); return a MAV_RESULT."""

    def request_arm(self, arm: bool, force: bool = False) -> int:
        """Arm (True) or disarm (False); ``force`` skips the checks (``param2 = 21196``).
        Return a MAV_RESULT."""

    def start_mission(self, first: int = 0, last: int = 0) -> int:
        """Start the mission in AUTO at item ``first`` (``last`` 0 = to the end). Return a
        MAV_RESULT."""

    def set_mission_current(self, seq: int) -> bool:
        """Make item ``seq`` the current one in the mission store and the guidance; True on
        success. The ground-station server calls it for ``MISSION_SET_CURRENT`` and
        ``MAV_CMD_DO_SET_MISSION_CURRENT`` with ``0 <= seq < len(mission)`` and broadcasts
        ``MISSION_CURRENT`` itself afterwards."""

    def manual_input(self, rudder_norm: float, sheet_norm: float) -> None:
        """MANUAL-mode inputs: rudder in [-1, 1] (+1 = full starboard rudder, the boat turns to
        starboard), sheet in [0, 1] (0 = sheeted hard in, 1 = fully eased). Always finite."""

    def mission_changed(self) -> None:
        """The mission store was replaced (upload, partial write, clear): reload the guidance.
        Called once per change, after the store was written (and, as
        ``autopilot.gcs.build_ground_station`` wires it, before the ``MISSION_ACK`` is sent)."""


@runtime_checkable
class SpeedSettable(Protocol):
    """Optional extension of :class:`Vehicle`: ``MAV_CMD_DO_CHANGE_SPEED`` as a command.

    Without ``set_speed`` the server answers that command ``MAV_RESULT_UNSUPPORTED``.
    """

    def set_speed(self, speed_mps: Optional[float]) -> int:
        """Set the speed reference u_d* to ``speed_mps`` (m/s, > 0), or back to the default
        when None. Return a MAV_RESULT."""


@runtime_checkable
class Guidable(Protocol):
    """Optional extension of :class:`Vehicle`: the GUIDED inputs (autopilot/gcs_guided.py).

    Without ``guided_goto`` the server answers them FAILED (``MAV_MISSION_ERROR``).
    """

    def guided_goto(self, lat_deg: float, lon_deg: float, change_mode: bool) -> int:
        """GUIDED: sail to the point (WGS-84 deg, finite and in range), then loiter there;
        outside GUIDED switch to it first when ``change_mode``, else refuse. A MAV_RESULT."""


__all__ = [
    "Guidable",
    "ActuatorFeedback",
    "FAILSAFE_REASONS",
    "SENSOR_AHRS",
    "SENSOR_ANEMOMETER",
    "SENSOR_GPS",
    "SENSOR_NAMES",
    "SENSOR_VEHICLE_LINK",
    "SpeedSettable",
    "Vehicle",
]
