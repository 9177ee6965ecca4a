"""What an ArduPilot Rover board must be for companion control, read from its parameters
(docs/real-boat.md#a-pixhawk-boat-companion-mode).

In MANUAL, Rover steers from its steering input channel (``RCMAP_ROLL``) and sheets the mainsail
from the channel whose ``RCn_OPTION`` is 207 (Mainsail), else from the throttle channel
(``RCMAP_THROTTLE``) (Rover's ``Sailboat::init_rc_in``). Each input turns PWM into a control value
as ``RC_Channel::pwm_to_angle_dz_trim`` does: 0 within ``TRIM +- DZ``, then linear to +-1 at
``MAX`` / ``MIN``, the sign flipped by ``REVERSED``. Steering goes through ``MANUAL_STR_EXPO``
(``input_expo``); the mainsail takes the positive half, 0 (sheeted in, ``SAIL_ANGLE_MIN``) to 100 %
(eased, ``SAIL_ANGLE_MAX``). :class:`CompanionSetup` inverts both, so an RC override gives the
rudder and sheet the autopilot asks for; :func:`check_sailing_setup` refuses a board that cannot
take them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: RCn_OPTION of the mainsail input (RC_Channel::AUX_FUNC::MAINSAIL).
RC_OPTION_MAINSAIL = 207
#: SERVOn_FUNCTION of the steering (ground steering) and mainsail outputs.
SERVO_FUNCTION_STEERING = 26
SERVO_FUNCTION_MAINSAIL = 89
#: RC input channels a board has (RC1 .. RC16).
RC_CHANNELS = 16


class BoardNotReady(ValueError):
    """The board is not set up for sailing under companion control; the message says why and
    which parameter to set."""


def parameter_names() -> list[str]:
    """Every parameter :func:`check_sailing_setup` reads."""
    names = ["SAIL_ENABLE", "SAIL_ANGLE_MIN", "SAIL_ANGLE_MAX", "SYSID_MYGCS", "RCMAP_ROLL",
             "RCMAP_THROTTLE", "MANUAL_STR_EXPO", "PILOT_STEER_TYPE", "RC_OVERRIDE_TIME"]
    names += [f"RC{n}_OPTION" for n in range(1, RC_CHANNELS + 1)]
    names += [f"SERVO{n}_FUNCTION" for n in range(1, RC_CHANNELS + 1)]
    return names


def channel_parameter_names(channel: int) -> list[str]:
    return [f"RC{channel}_{k}" for k in ("MIN", "TRIM", "MAX", "DZ", "REVERSED")]


@dataclass(frozen=True)
class RcInput:
    """One RC input channel's calibration (``RCn_MIN``, ``TRIM``, ``MAX``, ``DZ``, ``REVERSED``)."""

    channel: int
    pwm_min: float
    trim: float
    pwm_max: float
    dead_zone: float
    reversed: bool

    def pwm(self, value: float) -> int:
        """The PWM, us, that the board reads as ``value`` in [-1, 1] (the inverse of
        ``pwm_to_angle_dz_trim``; exactly ``TRIM`` for 0)."""
        value = max(-1.0, min(1.0, float(value)))
        if self.reversed:
            value = -value
        if value > 0.0:
            high = self.trim + self.dead_zone
            pwm = high + value * (self.pwm_max - high)
        elif value < 0.0:
            low = self.trim - self.dead_zone
            pwm = low + value * (low - self.pwm_min)
        else:
            pwm = self.trim
        return int(round(pwm))          # PWM is whole microseconds: within 0.5 us


@dataclass(frozen=True)
class CompanionSetup:
    """The board's mapping from the autopilot's rudder and sheet to RC override PWMs."""

    gcs_system_id: int
    steering: RcInput
    mainsail: RcInput
    steer_expo: float
    sail_angle_min_rad: float
    sail_angle_max_rad: float
    rudder_limit_rad: float
    override_timeout_s: float

    def steering_pwm(self, rudder_rad: float) -> int:
        """PWM of the steering input for a rudder angle (+ turns to starboard, as Rover's
        positive steering)."""
        s = max(-1.0, min(1.0, rudder_rad / self.rudder_limit_rad))
        e = self.steer_expo
        if e != 0.0 and e < 0.95:
            s = s / ((1.0 - e) + e * abs(s))      # inverse of input_expo (Rover: -0.5 to 0.95)
        return self.steering.pwm(s)

    def mainsail_pwm(self, sheet_rad: float) -> int:
        """PWM of the mainsail input for a sheet (maximum boom angle)."""
        span = self.sail_angle_max_rad - self.sail_angle_min_rad
        fraction = (sheet_rad - self.sail_angle_min_rad) / span
        return self.mainsail.pwm(max(0.0, min(1.0, fraction)))


def check_sailing_setup(params: dict, gcs_system_id: int, rudder_limit_rad: float):
    """Check the board's parameters and build the override mapping.

    Parameters
    ----------
    params : dict
        Name -> value, every name of :func:`parameter_names` and the ``channel_parameter_names``
        of the steering and mainsail channels (missing ones are reported).
    gcs_system_id : int
        The system id the companion sends from; Rover takes RC overrides from ``SYSID_MYGCS``
        only.
    rudder_limit_rad : float
        Rudder angle at full steering, rad.

    Returns
    -------
    (CompanionSetup, list of str)
        The mapping and warnings (to say, not fatal).

    Raises
    ------
    BoardNotReady
        With every reason the board cannot be sailed from the companion.
    """
    problems, warnings = [], []

    def get(name, default=None):
        value = params.get(name, default)
        if value is None:
            problems.append(f"parameter {name} not read from the board")
        return value

    if get("SAIL_ENABLE", 0) != 1:
        problems.append("SAIL_ENABLE is not 1 (the board is not set up as a sailboat)")
    functions = {int(params.get(f"SERVO{n}_FUNCTION", 0) or 0) for n in range(1, 17)}
    if SERVO_FUNCTION_STEERING not in functions:
        problems.append("no steering output: no SERVOn_FUNCTION is 26 (ground steering)")
    if SERVO_FUNCTION_MAINSAIL not in functions:
        problems.append("no mainsail output: no SERVOn_FUNCTION is 89 (mainsail sheet)")
    mygcs = get("SYSID_MYGCS", gcs_system_id)
    if mygcs is not None and int(mygcs) != gcs_system_id:
        problems.append(f"SYSID_MYGCS is {int(mygcs)}: Rover takes RC overrides only from that "
                        f"system id; set it to {gcs_system_id}")
    if int(params.get("PILOT_STEER_TYPE", 0) or 0) != 0:
        problems.append("PILOT_STEER_TYPE is not 0 (default steering input)")
    override_s = params.get("RC_OVERRIDE_TIME", 3.0)
    if override_s is not None and override_s < 0:
        problems.append("RC_OVERRIDE_TIME is negative: overrides would never time out if the "
                        "companion stopped; set it to a few seconds (3)")
    steer_ch = int(params.get("RCMAP_ROLL", 1) or 1)
    options = {n: int(params.get(f"RC{n}_OPTION", 0) or 0) for n in range(1, 17)}
    sail_chs = [n for n, opt in options.items() if opt == RC_OPTION_MAINSAIL]
    sail_ch = sail_chs[0] if sail_chs else int(params.get("RCMAP_THROTTLE", 3) or 3)
    if sail_ch == steer_ch:
        problems.append(f"steering and mainsail inputs are both RC{steer_ch}")
    inputs = []
    for ch in (steer_ch, sail_ch):
        vals = [params.get(n) for n in channel_parameter_names(ch)]
        if any(v is None for v in vals):
            problems.append(f"RC{ch} calibration not read from the board")
            inputs.append(None)
            continue
        lo, trim, hi, dz, rev = vals
        if not lo < trim - dz and trim + dz < hi:
            problems.append(f"RC{ch}: need MIN < TRIM - DZ and TRIM + DZ < MAX, got {lo:g}, "
                            f"{trim:g} +- {dz:g}, {hi:g}")
        inputs.append(RcInput(ch, float(lo), float(trim), float(hi), float(dz), bool(rev)))
    amin = math.radians(params.get("SAIL_ANGLE_MIN", 0.0) or 0.0)
    amax = math.radians(params.get("SAIL_ANGLE_MAX", 90.0) or 90.0)
    if not amax > amin:
        problems.append("SAIL_ANGLE_MAX must exceed SAIL_ANGLE_MIN")
    if problems:
        raise BoardNotReady("the ArduPilot board is not set up for companion sailing: "
                            + "; ".join(problems))
    expo = float(params.get("MANUAL_STR_EXPO", 0.0) or 0.0)
    if expo >= 0.95:
        warnings.append("MANUAL_STR_EXPO >= 0.95 is ignored by Rover")
    return CompanionSetup(gcs_system_id, inputs[0], inputs[1], expo, amin, amax,
                          rudder_limit_rad, float(override_s)), warnings
