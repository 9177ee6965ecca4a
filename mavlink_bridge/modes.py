"""Mode requests from a ground station, decoded into ArduPilot Rover mode numbers.

A mode request arrives as ``SET_MODE`` (``base_mode``, ``custom_mode``) or as the command
``MAV_CMD_DO_SET_MODE`` (param1 base mode, param2 custom mode, param3 custom sub-mode).
:func:`decode_set_mode` turns either into an ArduPilot Rover mode number (``ROVER_MODE`` of
ardupilotmega.xml, which ``autopilot.modes.Mode`` mirrors):

- ``base_mode`` must carry ``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED`` (1); without it the request is
  refused, as ArduPilot refuses it (there is no mapping from the generic ``MAV_MODE`` values).
- A non-zero custom sub-mode is read as PX4's encoding, as MAVSDK and pymavlink's ``set_mode_px4``
  send it to a PX4 vehicle: param2 is the PX4 main mode, param3 the PX4 sub-mode.
- A ``custom_mode`` of 65536 or more whose low 16 bits are zero is PX4's packed form
  (``union px4_custom_mode``: main mode in bits 16-23, sub-mode in bits 24-31), as a PX4
  ``HEARTBEAT`` or ``SET_MODE`` carries it. This is the only way to ask for PX4 ``MANUAL``, whose
  sub-mode is 0 (the param form would read ``param2 = 1`` as Rover ``ACRO``).
- Otherwise ``custom_mode`` is a Rover mode number.

PX4 modes understood: ``AUTO.MISSION`` -> AUTO, ``AUTO.LOITER`` -> LOITER, ``AUTO.RTL`` -> RTL,
``MANUAL`` -> MANUAL (PX4-Autopilot ``src/modules/commander/px4_custom_mode.h``: main modes
MANUAL 1, ALTCTL 2, POSCTL 3, AUTO 4, ...; AUTO sub-modes READY 1, TAKEOFF 2, LOITER 3,
MISSION 4, RTL 5, LAND 6, ...). Anything else decodes to None.
"""
from __future__ import annotations

import math
from typing import Optional

from .dialect import sailboat as mavlink
from .dialect.sailboat import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED

# PX4-Autopilot src/modules/commander/px4_custom_mode.h.
PX4_MAIN_MODE_MANUAL = 1
PX4_MAIN_MODE_AUTO = 4
PX4_SUB_MODE_AUTO_LOITER = 3
PX4_SUB_MODE_AUTO_MISSION = 4
PX4_SUB_MODE_AUTO_RTL = 5

_PX4_TO_MODE = {
    (PX4_MAIN_MODE_MANUAL, 0): mavlink.ROVER_MODE_MANUAL,
    (PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_MISSION): mavlink.ROVER_MODE_AUTO,
    (PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_LOITER): mavlink.ROVER_MODE_LOITER,
    (PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_RTL): mavlink.ROVER_MODE_RTL,
}

#: The Rover mode numbers ardupilotmega.xml defines.
ROVER_MODES = frozenset(n for n in mavlink.enums["ROVER_MODE"] if n != mavlink.ROVER_MODE_ENUM_END)

UINT32_MAX = 2**32 - 1


def _as_integer(value, low: int, high: int) -> Optional[int]:
    """``value`` as an int if it is a finite integral number in [low, high], else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value if low <= value <= high else None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(number) or number != math.floor(number):
        return None
    integer = int(number)
    return integer if low <= integer <= high else None


def decode_px4_mode(main_mode: int, sub_mode: int) -> Optional[int]:
    """The Rover mode number for a PX4 (main mode, sub-mode) pair, or None if it has no equivalent."""
    return _PX4_TO_MODE.get((main_mode, sub_mode))


def decode_set_mode(base_mode, custom_mode, custom_sub_mode=0, supported=None) -> Optional[int]:
    """Decode a mode request (``SET_MODE`` or ``MAV_CMD_DO_SET_MODE``) into a Rover mode number.

    Parameters
    ----------
    base_mode : int or float
        ``MAV_MODE`` flags (``SET_MODE.base_mode`` or DO_SET_MODE param1), 0-255.
    custom_mode : int or float
        ``SET_MODE.custom_mode`` or DO_SET_MODE param2: a Rover mode number, a PX4 main mode
        (when ``custom_sub_mode`` is non-zero), or a packed PX4 custom mode (see the module
        docstring), 0 to 2**32 - 1.
    custom_sub_mode : int or float
        DO_SET_MODE param3: 0 (or NaN, "unset") for Rover numbering; non-zero for PX4's
        (main, sub) form, 1-255.
    supported : collection of int, optional
        The modes the vehicle may enter (None: every Rover mode).

    Returns
    -------
    int or None
        The mode number, if the request is well formed and names one of ``supported``;
        None otherwise (not a custom mode, a value that is not an integer in range, NaN in
        base or custom mode, an unknown or unsupported mode).
    """
    base = _as_integer(base_mode, 0, 255)
    if base is None or not base & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return None
    custom = _as_integer(custom_mode, 0, UINT32_MAX)
    if custom is None:
        return None
    if isinstance(custom_sub_mode, float) and math.isnan(custom_sub_mode):
        custom_sub_mode = 0  # NaN marks an unset command parameter (common.xml MAV_CMD)
    sub = _as_integer(custom_sub_mode, 0, 255)
    if sub is None:
        return None
    if sub != 0:
        if custom > 255:
            return None  # a packed mode together with a separate sub-mode: ambiguous
        mode = decode_px4_mode(custom, sub)
    elif custom >= 0x10000 and custom & 0xFFFF == 0:
        mode = decode_px4_mode((custom >> 16) & 0xFF, (custom >> 24) & 0xFF)
    else:
        mode = custom if custom in ROVER_MODES else None
    if mode is None or (supported is not None and mode not in supported):
        return None
    return mode

