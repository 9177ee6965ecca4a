"""What the boat's telemetry says: each ground-station message as a pure function of the
vehicle's state (mode, arming, failsafe, navigation state, guidance and control outputs, home).

The functions return the message (or a list of messages), or None when there are no finite data
for it yet; :class:`VehicleTelemetry` feeds them from the ``vehicle`` object and is mixed into
:class:`autopilot.gcs.GroundStationServer`. The streams and their default rates are tabulated in
docs/ground-station.md.
"""
from __future__ import annotations

import hashlib
import math
from typing import Mapping, Optional

from autopilot.modes import AUTOPILOT_MODES, MANUAL_INPUT_MODES, Mode
from mavlink_bridge.dialect import sailboat as mavlink
from mavlink_bridge.dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV_MODE_FLAG_GUIDED_ENABLED,
    MAV_MODE_FLAG_MANUAL_INPUT_ENABLED, MAV_MODE_FLAG_SAFETY_ARMED, MAV_TYPE_SURFACE_BOAT)
from mavlink_bridge.gcs_encoding import (CONTROL_BITS, FAILSAFE_BITS, SENSOR_BITS, UINT16_MAX,
                                         rudder_to_pwm, sheet_to_pwm)
from navlib.angles import wrap_pi
from navlib.geodesy import ned_to_geodetic

MSG_HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
MSG_SYS_STATUS = mavlink.MAVLINK_MSG_ID_SYS_STATUS
MSG_SYSTEM_TIME = mavlink.MAVLINK_MSG_ID_SYSTEM_TIME
MSG_ATTITUDE = mavlink.MAVLINK_MSG_ID_ATTITUDE
MSG_GLOBAL_POSITION_INT = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
MSG_SERVO_OUTPUT_RAW = mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
MSG_MISSION_CURRENT = mavlink.MAVLINK_MSG_ID_MISSION_CURRENT
MSG_NAV_CONTROLLER_OUTPUT = mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT
MSG_VFR_HUD = mavlink.MAVLINK_MSG_ID_VFR_HUD
MSG_WIND = mavlink.MAVLINK_MSG_ID_WIND
MSG_WIND_COV = mavlink.MAVLINK_MSG_ID_WIND_COV
MSG_HOME_POSITION = mavlink.MAVLINK_MSG_ID_HOME_POSITION
MSG_GPS_RAW_INT = mavlink.MAVLINK_MSG_ID_GPS_RAW_INT

DEFAULT_RATES_HZ = {
    MSG_GLOBAL_POSITION_INT: 4.0,
    MSG_ATTITUDE: 4.0,
    MSG_VFR_HUD: 2.0,
    MSG_SYS_STATUS: 1.0,
    MSG_WIND: 2.0,
    MSG_WIND_COV: 1.0,
    MSG_SERVO_OUTPUT_RAW: 2.0,
    MSG_NAV_CONTROLLER_OUTPUT: 2.0,
    MSG_MISSION_CURRENT: 1.0,
    MSG_SYSTEM_TIME: 1.0,
    MSG_HOME_POSITION: 0.1,
    MSG_GPS_RAW_INT: 1.0,
}
"""Default stream rates per message id, Hz (0 = not streamed unless asked)."""

STREAM_NAMES = {
    MSG_GLOBAL_POSITION_INT: "GLOBAL_POSITION_INT", MSG_ATTITUDE: "ATTITUDE",
    MSG_VFR_HUD: "VFR_HUD", MSG_SYS_STATUS: "SYS_STATUS", MSG_WIND: "WIND",
    MSG_WIND_COV: "WIND_COV", MSG_SERVO_OUTPUT_RAW: "SERVO_OUTPUT_RAW",
    MSG_NAV_CONTROLLER_OUTPUT: "NAV_CONTROLLER_OUTPUT", MSG_MISSION_CURRENT: "MISSION_CURRENT",
    MSG_SYSTEM_TIME: "SYSTEM_TIME", MSG_HOME_POSITION: "HOME_POSITION",
    MSG_GPS_RAW_INT: "GPS_RAW_INT",
}

DATA_STREAM_GROUPS = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: (),
    # ArduPilot sends GPS_RAW_INT in EXTENDED_STATUS.
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (MSG_SYS_STATUS, MSG_MISSION_CURRENT,
                                              MSG_NAV_CONTROLLER_OUTPUT, MSG_GPS_RAW_INT),
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: (MSG_SERVO_OUTPUT_RAW,),
    mavlink.MAV_DATA_STREAM_RAW_CONTROLLER: (),
    mavlink.MAV_DATA_STREAM_POSITION: (MSG_GLOBAL_POSITION_INT,),
    mavlink.MAV_DATA_STREAM_EXTRA1: (MSG_ATTITUDE,),
    mavlink.MAV_DATA_STREAM_EXTRA2: (MSG_VFR_HUD,),
    mavlink.MAV_DATA_STREAM_EXTRA3: (MSG_WIND, MSG_WIND_COV, MSG_SYSTEM_TIME),
}
"""``REQUEST_DATA_STREAM`` groups -> messages, following ArduPilot Rover's stream groups
(``GCS_Mavlink.cpp`` ``STREAM_*``); RAW_SENSORS and RAW_CONTROLLER have no equivalent here and
are accepted with nothing in them."""
DATA_STREAM_GROUPS[mavlink.MAV_DATA_STREAM_ALL] = tuple(
    sorted({m for group in DATA_STREAM_GROUPS.values() for m in group}))


def _finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _deg360(angle_rad: float) -> float:
    return math.degrees(angle_rad) % 360.0


def _int_deg360(angle_rad: float) -> int:
    return int(round(_deg360(angle_rad))) % 360


def _clamp_int(value: float, low: int, high: int) -> int:
    return int(max(low, min(high, round(value))))


def _software_version() -> tuple[int, int, int]:
    """(major, minor, patch) of the installed ``ilos-sailboat`` distribution, (0, 0, 0) if unknown."""
    try:
        from importlib.metadata import PackageNotFoundError, version
        text = version("ilos-sailboat")
    except (ImportError, PackageNotFoundError, ValueError):
        return (0, 0, 0)
    parts = []
    for piece in text.split(".")[:3]:
        digits = "".join(ch for ch in piece if ch.isdigit())
        parts.append(min(255, int(digits)) if digits else 0)
    while len(parts) < 3:
        parts.append(0)
    return tuple(parts)


def time_boot_ms(boot_s: float) -> int:
    """``time_boot_ms`` (uint32, wraps) of a boot time in s; 0 if unknown."""
    return int(boot_s * 1000.0) & 0xFFFFFFFF if _finite(boot_s) and boot_s >= 0.0 else 0


def time_boot_us(boot_s: float) -> int:
    return int(boot_s * 1e6) if _finite(boot_s) and boot_s >= 0.0 else 0


# ---------------------------------------------------------------------------------------------
# The messages
# ---------------------------------------------------------------------------------------------
def heartbeat(mode: int, armed: bool, failsafe) -> object:
    """HEARTBEAT: ``base_mode`` as ArduPilot Rover computes it; ``system_status`` CRITICAL in a
    failsafe, BOOT while INITIALISING, STANDBY when disarmed or in HOLD, ACTIVE otherwise."""
    base_mode = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if mode in MANUAL_INPUT_MODES:
        base_mode |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if mode in AUTOPILOT_MODES:
        base_mode |= MAV_MODE_FLAG_GUIDED_ENABLED
    if armed and mode != Mode.INITIALISING:
        base_mode |= MAV_MODE_FLAG_SAFETY_ARMED
    if failsafe:
        status = mavlink.MAV_STATE_CRITICAL
    elif mode == Mode.INITIALISING:
        status = mavlink.MAV_STATE_BOOT
    elif not armed or mode == Mode.HOLD:
        status = mavlink.MAV_STATE_STANDBY
    else:
        status = mavlink.MAV_STATE_ACTIVE
    return mavlink.MAVLink_heartbeat_message(
        type=MAV_TYPE_SURFACE_BOAT, autopilot=MAV_AUTOPILOT_ARDUPILOTMEGA, base_mode=base_mode,
        custom_mode=mode & 0xFFFFFFFF, system_status=status, mavlink_version=3)


def sys_status(health, failsafe, mode: int, packets_good: int, packets_bad: int):
    """SYS_STATUS: the sensors of ``health`` (name -> (present, healthy)) as MAV_SYS_STATUS bits,
    the failsafe's sensor and the control bits unhealthy during a failsafe."""
    present = enabled = healthy = 0
    for name, bits in SENSOR_BITS.items():
        entry = health.get(name) if isinstance(health, Mapping) else None
        if not (isinstance(entry, tuple) and len(entry) == 2):
            continue
        if entry[0]:
            present |= bits
            enabled |= bits
            if entry[1]:
                healthy |= bits
    present |= CONTROL_BITS
    if mode in AUTOPILOT_MODES:
        enabled |= CONTROL_BITS
    healthy |= CONTROL_BITS
    if failsafe:
        healthy &= ~(FAILSAFE_BITS.get(str(failsafe), 0) | CONTROL_BITS)
    # No geofence (not present, not enabled), so never breached: its health bit is set, as
    # ArduPilot sets it whenever the fence has not failed. MAVProxy's fence module reads a
    # clear bit as "fence breach" (docs/real-clients.md).
    healthy |= mavlink.MAV_SYS_STATUS_GEOFENCE
    good, bad = packets_good, packets_bad
    drop_rate = _clamp_int(10000.0 * bad / (good + bad), 0, 10000) if good + bad else 0
    return mavlink.MAVLink_sys_status_message(
        onboard_control_sensors_present=present, onboard_control_sensors_enabled=enabled,
        onboard_control_sensors_health=healthy, load=0, voltage_battery=UINT16_MAX,
        current_battery=-1, battery_remaining=-1, drop_rate_comm=drop_rate,
        errors_comm=bad & 0xFFFF, errors_count1=0, errors_count2=0, errors_count3=0,
        errors_count4=0)


def system_time(unix_s: float, boot_s: float):
    return mavlink.MAVLink_system_time_message(
        time_unix_usec=max(0, int(unix_s * 1e6)) if _finite(unix_s) else 0,
        time_boot_ms=time_boot_ms(boot_s))


def attitude(nav, boot_s: float):
    """ATTITUDE: roll = heel, yaw = heading, roll and yaw rates; pitch 0."""
    if nav is None or not _finite(nav.heel, nav.heading, nav.roll_rate, nav.yaw_rate):
        return None
    yaw = wrap_pi(nav.heading)
    return mavlink.MAVLink_attitude_message(
        time_boot_ms=time_boot_ms(boot_s), roll=nav.heel, pitch=0.0, yaw=yaw,
        rollspeed=nav.roll_rate, pitchspeed=0.0, yawspeed=nav.yaw_rate)


def global_position_int(nav, home, boot_s: float):
    """GLOBAL_POSITION_INT: lat/lon of nav.north/east about home, vx/vy = SOG along COG."""
    if nav is None or home is None:
        return None
    if not _finite(nav.north, nav.east, nav.sog, nav.cog, nav.heading, home[0], home[1]):
        return None
    lat, lon = ned_to_geodetic(nav.north, nav.east, home[0], home[1])
    if not (_finite(lat, lon) and -90.0 <= lat <= 90.0):
        return None
    return mavlink.MAVLink_global_position_int_message(
        time_boot_ms=time_boot_ms(boot_s), lat=_clamp_int(lat * 1e7, -900000000, 900000000),
        lon=_clamp_int(lon * 1e7, -1800000000, 1800000000), alt=0, relative_alt=0,
        vx=_clamp_int(100.0 * nav.sog * math.cos(nav.cog), -32768, 32767),
        vy=_clamp_int(100.0 * nav.sog * math.sin(nav.cog), -32768, 32767), vz=0,
        hdg=int(round(_deg360(nav.heading) * 100.0)) % 36000)


def gps_raw_int(fix, boot_s: float):
    """GPS_RAW_INT from the last GPS record as received (fix type, position, speed and course
    over ground, satellites, horizontal accuracy ``h_acc``). The receiver reports no dilution
    of precision and no vertical accuracy: ``eph``, ``epv`` are UINT16_MAX ("unknown")."""
    if fix is None or not _finite(fix.lat_deg, fix.lon_deg, fix.sog_mps, fix.cog_rad, fix.eph_m):
        return None
    return mavlink.MAVLink_gps_raw_int_message(
        time_usec=time_boot_us(boot_s), fix_type=int(fix.fix_type),
        lat=_clamp_int(fix.lat_deg * 1e7, -900000000, 900000000),
        lon=_clamp_int(fix.lon_deg * 1e7, -1800000000, 1800000000), alt=0, eph=UINT16_MAX,
        epv=UINT16_MAX, vel=_clamp_int(100.0 * fix.sog_mps, 0, UINT16_MAX - 1),
        cog=int(round(_deg360(fix.cog_rad) * 100.0)) % 36000,
        satellites_visible=_clamp_int(fix.satellites, 0, 254), alt_ellipsoid=0,
        h_acc=_clamp_int(1000.0 * fix.eph_m, 0, 2**32 - 1), v_acc=0, vel_acc=0, hdg_acc=0,
        yaw=0)


def vfr_hud(nav, output, sheet_max_rad: float):
    """VFR_HUD: airspeed = surge, groundspeed = SOG, throttle = sheet in % of its range."""
    if nav is None or not _finite(nav.surge, nav.sog, nav.heading):
        return None
    throttle = 0
    if output is not None and _finite(output.sheet):
        throttle = _clamp_int(100.0 * output.sheet / sheet_max_rad, 0, 100)
    return mavlink.MAVLink_vfr_hud_message(
        airspeed=nav.surge, groundspeed=nav.sog, heading=_int_deg360(nav.heading),
        throttle=throttle, alt=0.0, climb=0.0)


def servo_output_raw(output, boot_s: float, rudder_limit_rad: float, sheet_max_rad: float):
    """SERVO_OUTPUT_RAW: servo1 = rudder command, servo3 = sheet command, PWM."""
    if output is None or not _finite(output.rudder, output.sheet):
        return None
    return mavlink.MAVLink_servo_output_raw_message(
        time_usec=time_boot_us(boot_s) & 0xFFFFFFFF, port=0,
        servo1_raw=rudder_to_pwm(output.rudder, rudder_limit_rad), servo2_raw=0,
        servo3_raw=sheet_to_pwm(output.sheet, sheet_max_rad), servo4_raw=0,
        servo5_raw=0, servo6_raw=0, servo7_raw=0, servo8_raw=0)


def nav_controller_output(guidance, nav, mode: int):
    """NAV_CONTROLLER_OUTPUT in AUTO/RTL/LOITER: nav_bearing = psi_d, target bearing and distance,
    cross-track error, aspd_error = u_d - u."""
    if guidance is None or mode not in AUTOPILOT_MODES:
        return None
    if not _finite(guidance.heading_ref, guidance.bearing_to_target,
                   guidance.distance_to_target, guidance.cross_track_error):
        return None
    speed_error = 0.0
    if nav is not None and _finite(guidance.speed_ref, nav.surge):
        speed_error = guidance.speed_ref - nav.surge
    return mavlink.MAVLink_nav_controller_output_message(
        nav_roll=0.0, nav_pitch=0.0, nav_bearing=_int_deg360(guidance.heading_ref),
        target_bearing=_int_deg360(guidance.bearing_to_target),
        wp_dist=_clamp_int(guidance.distance_to_target, 0, UINT16_MAX), alt_error=0.0,
        aspd_error=speed_error, xtrack_error=guidance.cross_track_error)


def wind(nav, boot_s: float):
    """WIND (true wind FROM) and the apparent wind as NAMED_VALUE_FLOAT AppWndSpd / AppWndDir."""
    if nav is None:
        return None
    messages = []
    if _finite(nav.true_wind_from, nav.true_wind_speed):
        messages.append(mavlink.MAVLink_wind_message(
            direction=_deg360(nav.true_wind_from), speed=nav.true_wind_speed, speed_z=0.0))
    if _finite(nav.apparent_wind_speed, nav.apparent_wind_angle):
        boot_ms = time_boot_ms(boot_s)
        angle = wrap_pi(nav.apparent_wind_angle)
        messages.append(mavlink.MAVLink_named_value_float_message(
            boot_ms, b"AppWndSpd", nav.apparent_wind_speed))
        messages.append(mavlink.MAVLink_named_value_float_message(
            boot_ms, b"AppWndDir", math.degrees(angle)))
    return messages


def wind_cov(nav, boot_s: float):
    """WIND_COV: the true wind's velocity north/east, i.e. where it blows TOWARD."""
    if nav is None or not _finite(nav.true_wind_from, nav.true_wind_speed):
        return None
    # Velocity components point where the wind goes: toward = from + pi.
    wind_north = -nav.true_wind_speed * math.cos(nav.true_wind_from)
    wind_east = -nav.true_wind_speed * math.sin(nav.true_wind_from)
    return mavlink.MAVLink_wind_cov_message(
        time_usec=time_boot_us(boot_s), wind_x=wind_north, wind_y=wind_east,
        wind_z=math.nan, var_horiz=math.nan, var_vert=math.nan, wind_alt=math.nan,
        horiz_accuracy=0.0, vert_accuracy=0.0)


def home_position(home, boot_s: float):
    if home is None or not _finite(home[0], home[1]) or not -90.0 <= home[0] <= 90.0:
        return None
    return [mavlink.MAVLink_home_position_message(
        latitude=_clamp_int(home[0] * 1e7, -900000000, 900000000),
        longitude=_clamp_int(home[1] * 1e7, -1800000000, 1800000000), altitude=0,
        x=0.0, y=0.0, z=0.0, q=[1.0, 0.0, 0.0, 0.0], approach_x=0.0, approach_y=0.0,
        approach_z=0.0, time_usec=time_boot_us(boot_s))]


def autopilot_version(capabilities: int, flight_sw_version: int, uid: int):
    return mavlink.MAVLink_autopilot_version_message(
        capabilities=capabilities, flight_sw_version=flight_sw_version,
        middleware_sw_version=0, os_sw_version=0, board_version=0,
        flight_custom_version=[0] * 8, middleware_custom_version=[0] * 8,
        os_custom_version=[0] * 8, vendor_id=0, product_id=0, uid=uid)


# ---------------------------------------------------------------------------------------------
# Fed from the vehicle
# ---------------------------------------------------------------------------------------------
class VehicleTelemetry:
    """The message builders of the ground-station server, reading the ``vehicle`` object."""

    DEFAULT_RATES_HZ = DEFAULT_RATES_HZ
    STREAM_NAMES = STREAM_NAMES
    DATA_STREAM_GROUPS = DATA_STREAM_GROUPS

    def _init_telemetry(self) -> None:
        major, minor, patch = _software_version()
        self._flight_sw_version = ((major << 24) | (minor << 16) | (patch << 8)
                                   | mavlink.FIRMWARE_VERSION_TYPE_DEV)
        self._uid = int.from_bytes(hashlib.sha256(
            f"ilos-sailboat autopilot system {self.system_id}".encode()).digest()[:8], "little")
        self._builders.update({
            MSG_SYS_STATUS: self._build_sys_status,
            MSG_SYSTEM_TIME: lambda: system_time(self._unix_clock(), self.vehicle.boot_time_s()),
            MSG_ATTITUDE: lambda: attitude(self.vehicle.nav, self.vehicle.boot_time_s()),
            MSG_GLOBAL_POSITION_INT: lambda: global_position_int(
                self.vehicle.nav, self.vehicle.home, self.vehicle.boot_time_s()),
            MSG_SERVO_OUTPUT_RAW: lambda: servo_output_raw(
                self.vehicle.output, self.vehicle.boot_time_s(), self.config.rudder_limit_rad,
                self.config.sheet_max_rad),
            MSG_MISSION_CURRENT: lambda: self.mission_server.mission_current_message(),
            MSG_NAV_CONTROLLER_OUTPUT: lambda: nav_controller_output(
                self.vehicle.guidance, self.vehicle.nav, self._vehicle_mode()),
            MSG_VFR_HUD: lambda: vfr_hud(self.vehicle.nav, self.vehicle.output,
                                         self.config.sheet_max_rad),
            MSG_WIND: lambda: wind(self.vehicle.nav, self.vehicle.boot_time_s()),
            MSG_WIND_COV: lambda: wind_cov(self.vehicle.nav, self.vehicle.boot_time_s()),
            MSG_HOME_POSITION: self._build_home_position,
            MSG_GPS_RAW_INT: lambda: gps_raw_int(getattr(self.vehicle, "gps_fix", None),
                                                 self.vehicle.boot_time_s()),
        })

    def heartbeat_message(self):
        """The HEARTBEAT for the vehicle's current mode, arming and failsafe state."""
        mode = self._vehicle_mode()
        return heartbeat(mode, bool(self.vehicle.armed), self.vehicle.failsafe)

    def autopilot_version_message(self):
        """AUTOPILOT_VERSION: capabilities, this package's version (DEV type), a stable uid."""
        return autopilot_version(self.capabilities(), self._flight_sw_version, self._uid)

    def _build_sys_status(self):
        try:
            health = self.vehicle.sensor_health()
        except Exception:
            self._log.exception("vehicle.sensor_health() failed")
            health = {}
        failsafe = self.vehicle.failsafe
        good = sum(s.link.counters.packets_received for s in self._links)
        bad = sum(s.link.counters.bad_packets for s in self._links)
        return sys_status(health, failsafe, self._vehicle_mode(), good, bad)

    def _build_home_position(self):
        return home_position(self.vehicle.home, self.vehicle.boot_time_s())
