"""Which boat the autopilot process talks to (``--board``, docs/real-boat.md): the vehicle link's
own board, NMEA 0183 instruments with a servo board on the vehicle link, or an ArduPilot Rover
board in companion mode. Each is an object with the members of the vehicle ``Link`` that the
process uses, so the rest of the process does not know which it has."""
from __future__ import annotations

import argparse

from mavlink_bridge import links as mlinks


#: ``--board`` kinds: the vehicle link's own board, NMEA instruments (+ a servo board on the
#: vehicle link), an ArduPilot board in companion mode (docs/real-boat.md).
BOARD_KINDS = ("link", "nmea", "ardupilot")


def parse_board(text):
    """``--board`` value -> (kind, URL or None)."""
    kind, _, url = str(text).partition(":")
    kind = kind.lower()
    if kind not in BOARD_KINDS:
        raise argparse.ArgumentTypeError(f"--board {text!r}: expected link, nmea:URL or "
                                         "ardupilot:URL")
    if kind != "link" and not url:
        raise argparse.ArgumentTypeError(f"--board {kind}: needs a URL ({kind}:URL)")
    return kind, (url or None)


def open_board(board, vehicle_url, system_id, say, period_s=0.1, follow_board_clock=False):
    """The vehicle the process talks to: a vehicle-link ``Link``, or a board adapter with the
    same members (``mavlink_bridge.nmea_board``, ``mavlink_bridge.ardupilot_board``)."""
    kind, url = board or ("link", None)
    if kind == "ardupilot":
        from mavlink_bridge.ardupilot_board import ArduPilotBoard
        return ArduPilotBoard(url, say=say, control_period_s=period_s,
                              follow_clock=follow_board_clock)
    link = mlinks.Link(vehicle_url, system_id, mlinks.AUTOPILOT_COMPONENT_ID)
    if kind == "nmea":
        from mavlink_bridge.nmea_board import NmeaBoard
        try:
            return NmeaBoard(url, link)
        except BaseException:
            link.close()
            raise
    return link


def vehicle_filenos(vehicle) -> list:
    """The file descriptors to wait on: a board may have several sources."""
    filenos = getattr(vehicle, "filenos", None)
    return filenos() if filenos is not None else [vehicle.fileno()]


def board_sailing(vehicle, sailing: bool) -> None:
    """Tell a companion-mode board, every step, whether the autopilot is sailing (armed, no
    failsafe, the board heard): when it is not, the board's own control takes over."""
    set_released = getattr(vehicle, "set_released", None)
    if set_released is not None:
        set_released(not sailing)


def markers_stopped(vehicle) -> None:
    """The process left the frame markers' clock: a board holding samples for the next marker
    (``nmea_board``) hands them over on arrival again."""
    if hasattr(vehicle, "follow_markers"):
        vehicle.follow_markers = False
