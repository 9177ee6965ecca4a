"""The members of a vehicle :class:`~mavlink_bridge.links.Link` that the autopilot process uses,
passed through to the MAVLink link a board adapter talks over (``nmea_board``, ``ardupilot_board``),
so that an adapter stands where the vehicle link stands and overrides only what it changes."""
from __future__ import annotations


class BoardLink:
    """Pass-through of ``link``'s process-facing members.

    Parameters
    ----------
    link : mavlink_bridge.links.Link
    """

    def __init__(self, link):
        self.link = link

    def fileno(self):
        return self.link.fileno()

    def send(self, item) -> bool:
        return self.link.send(item)

    def send_heartbeat(self, *args, **kwargs) -> bool:
        return self.link.send_heartbeat(*args, **kwargs)

    @property
    def peers(self):
        return self.link.peers

    def peer_alive(self, *args, **kwargs):
        return self.link.peer_alive(*args, **kwargs)

    @property
    def has_peer(self):
        return self.link.has_peer

    @property
    def counters(self):
        return self.link.counters

    @property
    def codec(self):
        return self.link.codec

    def close(self):
        self.link.close()
