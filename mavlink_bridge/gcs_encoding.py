"""How the ground-station link encodes the boat: sensor health bits of ``SYS_STATUS`` and the
PWM of ``SERVO_OUTPUT_RAW`` / ``RC_CHANNELS_OVERRIDE``. Shared by the autopilot's ground-station
side and the clients in ``tools/`` (docs/ground-station.md)."""
from __future__ import annotations

from .dialect import sailboat as mavlink

#: ``sensor_health()`` names (the vehicle's sensors as the ground station sees them).
SENSOR_GPS = "gps"
SENSOR_AHRS = "ahrs"
SENSOR_ANEMOMETER = "anemometer"
SENSOR_VEHICLE_LINK = "vehicle link"
SENSOR_PREARM = "prearm"   # not a sensor: the pre-arm checks' result (MAVSDK's is_armable)
SENSOR_NAMES = (SENSOR_GPS, SENSOR_AHRS, SENSOR_ANEMOMETER, SENSOR_VEHICLE_LINK)

UINT16_MAX = 65535

# ---------------------------------------------------------------------------------------------
# SYS_STATUS sensor bits
# ---------------------------------------------------------------------------------------------
SENSOR_BITS = {
    SENSOR_GPS: mavlink.MAV_SYS_STATUS_SENSOR_GPS,
    SENSOR_AHRS: (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                  | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_AHRS),
    # No MAV_SYS_STATUS_SENSOR bit names a wind sensor. The masthead anemometer measures the
    # relative air flow, as an aircraft's airspeed sensor (differential pressure) does.
    SENSOR_ANEMOMETER: mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE,
    # The vehicle link carries the servo commands: without it the outputs do not reach the boat.
    SENSOR_VEHICLE_LINK: mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS,
    # Present and enabled always; healthy when armed or when no pre-arm check fails (common.xml:
    # "Always healthy when armed"). ArduPilot reports it so; MAVSDK's is_armable reads it.
    SENSOR_PREARM: mavlink.MAV_SYS_STATUS_PREARM_CHECK,
}
"""``sensor_health()`` name -> ``MAV_SYS_STATUS_SENSOR`` bits reported in ``SYS_STATUS``."""

CONTROL_BITS = (mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
                | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL)
"""Heading and path control: present always, enabled in AUTO/RTL/LOITER, unhealthy in a failsafe."""

FAILSAFE_BITS = {
    "gps": SENSOR_BITS[SENSOR_GPS],
    "ahrs": SENSOR_BITS[SENSOR_AHRS],
    "wind": SENSOR_BITS[SENSOR_ANEMOMETER],
    "vehicle link": SENSOR_BITS[SENSOR_VEHICLE_LINK],
}
"""``vehicle.failsafe`` reason -> the bits shown unhealthy while it lasts (plus CONTROL_BITS)."""

# ---------------------------------------------------------------------------------------------
# PWM maps (SERVO_OUTPUT_RAW and RC_CHANNELS_OVERRIDE)
# ---------------------------------------------------------------------------------------------
PWM_MIN_US = 1100      # full port rudder / sheet hard in, us
PWM_CENTRE_US = 1500   # rudder centred, us
PWM_MAX_US = 1900      # full starboard rudder / sheet fully eased, us
RC_PWM_VALID = (1000, 2000)   # RC_CHANNELS_OVERRIDE values accepted (clamped to 1100-1900), us
RC_RELEASE = 0                # RC_CHANNELS_OVERRIDE: release the channel
RC_IGNORE = UINT16_MAX        # RC_CHANNELS_OVERRIDE: leave the channel as it is
RUDDER_NEUTRAL = 0.0          # rudder_norm when released or timed out (centred)
SHEET_NEUTRAL = 1.0           # sheet_norm when released or timed out (eased)


def rudder_to_pwm(rudder_rad: float, rudder_limit_rad: float) -> int:
    """Rudder angle -> PWM: 1500 + 400 * rudder / limit, clamped to 1100-1900 us (+ = starboard)."""
    fraction = max(-1.0, min(1.0, rudder_rad / rudder_limit_rad))
    return int(round(PWM_CENTRE_US + (PWM_MAX_US - PWM_CENTRE_US) * fraction))


def sheet_to_pwm(sheet_rad: float, sheet_max_rad: float) -> int:
    """Sheet angle -> PWM: 1100 (hard in, 0 rad) + 800 * sheet / sheet_max, to 1900 (eased)."""
    fraction = max(0.0, min(1.0, sheet_rad / sheet_max_rad))
    return int(round(PWM_MIN_US + (PWM_MAX_US - PWM_MIN_US) * fraction))


def pwm_to_rudder_norm(pwm_us: float) -> float:
    """RC PWM -> rudder_norm in [-1, 1]: (PWM - 1500) / 400, clamped."""
    return max(-1.0, min(1.0, (pwm_us - PWM_CENTRE_US) / (PWM_MAX_US - PWM_CENTRE_US)))


def pwm_to_sheet_norm(pwm_us: float) -> float:
    """RC PWM -> sheet_norm in [0, 1]: (PWM - 1100) / 800, clamped (0 hard in, 1 eased)."""
    return max(0.0, min(1.0, (pwm_us - PWM_MIN_US) / (PWM_MAX_US - PWM_MIN_US)))
