"""Autopilot modes, numbered as ArduPilot Rover numbers them.

The ground-station side (``autopilot/gcs.py``) announces the boat as ``MAV_AUTOPILOT_ARDUPILOTMEGA``
with ``MAV_TYPE_SURFACE_BOAT``, so MAVProxy, QGroundControl, MAVSDK and pymavlink's
``mode_mapping()`` name the modes from the Rover table. Only :data:`SUPPORTED_MODES` can be
entered; the other numbers exist so that a heartbeat or a log from a real Rover decodes.

What each supported mode does on this sailboat (``docs/ground-station.md``, "Modes"):

| mode | number | sailboat semantics |
| --- | --- | --- |
| ``MANUAL`` | 0 | ``MANUAL_CONTROL`` / ``RC_CHANNELS_OVERRIDE`` drive rudder and sheet directly; without input for the manual timeout: rudder centred, sheet eased |
| ``HOLD`` | 4 | sail eased (the sheet let fully out, so the sail luffs and drives nothing), rudder centred: the boat drifts, as ArduPilot's sailboat HOLD relaxes the sails |
| ``LOITER`` | 5 | keep within the loiter radius of the loiter point without pointing into the wind (never inside the no-go zone) |
| ``AUTO`` | 10 | sail the uploaded mission (composite ILOS guidance, tacking and gybing as the legs require) |
| ``RTL`` | 11 | sail home, tacking as needed, then loiter there |
| ``GUIDED`` | 15 | sail to the point the ground station gives (``SET_POSITION_TARGET_GLOBAL_INT``, ``DO_REPOSITION``, a mission item with ``current`` 2), tacking as needed, then loiter there |
| ``INITIALISING`` | 16 | reported (never requested) while the autopilot waits for its first navigation state |

A mode request (``SET_MODE``, ``DO_SET_MODE``) is decoded by
:func:`mavlink_bridge.modes.decode_set_mode` into one of these numbers.
"""
from __future__ import annotations

import enum


class Mode(enum.IntEnum):
    """ArduPilot Rover mode numbers (``Rover/mode.h``, ``Mode::Number``)."""

    MANUAL = 0
    ACRO = 1
    STEERING = 3
    HOLD = 4
    LOITER = 5
    FOLLOW = 6
    SIMPLE = 7
    DOCK = 8
    CIRCLE = 9
    AUTO = 10
    RTL = 11
    SMART_RTL = 12
    GUIDED = 15
    INITIALISING = 16


SUPPORTED_MODES = frozenset({Mode.MANUAL, Mode.HOLD, Mode.AUTO, Mode.LOITER, Mode.RTL,
                             Mode.GUIDED})
"""The modes a ground station may request; the others are refused (``MAV_RESULT_DENIED``)."""

AUTOPILOT_MODES = frozenset({Mode.AUTO, Mode.LOITER, Mode.RTL, Mode.GUIDED})
"""Modes in which the guidance steers (ArduPilot's ``is_autopilot_mode()``): the heartbeat sets
``MAV_MODE_FLAG_GUIDED_ENABLED`` and ``NAV_CONTROLLER_OUTPUT`` is streamed in them."""

MANUAL_INPUT_MODES = frozenset({Mode.MANUAL})
"""Modes that take ``MANUAL_CONTROL`` / ``RC_CHANNELS_OVERRIDE`` (ArduPilot's
``has_manual_input()``): the heartbeat sets ``MAV_MODE_FLAG_MANUAL_INPUT_ENABLED`` in them."""


def mode_name(number) -> str:
    """The Rover name of a mode number (``"AUTO"``), or ``"MODE(<n>)"`` for an unknown one."""
    try:
        return Mode(int(number)).name
    except (TypeError, ValueError):
        return f"MODE({number})"


__all__ = [
    "AUTOPILOT_MODES",
    "MANUAL_INPUT_MODES",
    "Mode",
    "SUPPORTED_MODES",
    "mode_name",
]
