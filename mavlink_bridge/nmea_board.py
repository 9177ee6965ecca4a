"""An NMEA boat as the autopilot's vehicle: ``python -m autopilot --board nmea:URL``
(docs/real-boat.md#an-nmea-0183-boat).

The sensors are NMEA 0183 instruments (:class:`mavlink_bridge.nmea_link.NmeaInput`, decoded into
the vehicle-link records); the actuators are a MAVLink servo board on the normal vehicle link
(``--vehicle``), which takes ``HIL_ACTUATOR_CONTROLS`` as docs/vehicle-link.md defines, as the
SITL does. The board object stands where the vehicle :class:`~mavlink_bridge.links.Link` stands
in the autopilot process, with the same members (``recv``, ``send``, heartbeats, peers,
counters), so the process, the navigation and the control see the same records as ever.

Time stamps: the sentences carry none a receiver can trust, so each record is stamped on
arrival. On the board's own clock (seconds since it opened) when the boat runs in real time; while
the servo board sends lockstep frame markers (a SITL in ``--lockstep`` or ``--speedup``), the
NMEA records received since the previous marker are stamped with the next marker's time and
handed over just before it: the SITL sends a frame's sentences before its marker, so each frame's
samples reach the step they belong to, at most one control period later than sampled.

Measurements arriving on the servo link itself (a SITL sends them there too) are ignored and
counted: in this mode the instruments are the only sensors.
"""
from __future__ import annotations

import time

from . import vehicle_records as vr
from .board_link import BoardLink
from .nmea_link import NmeaInput

_MEASUREMENTS = (vr.GpsRecord, vr.AttitudeRecord, vr.ApparentWindRecord)


class NmeaBoard(BoardLink):
    """NMEA instruments in, a MAVLink servo board out.

    Parameters
    ----------
    nmea_url : str
        Where the sentences come from (``mavlink_bridge.nmea_link``).
    servo_link : mavlink_bridge.links.Link
        The vehicle link to the servo board (actuator commands, its feedback, heartbeats).
    clock : callable
        Wall clock, s (default ``time.monotonic``).
    """

    def __init__(self, nmea_url, servo_link, clock=time.monotonic):
        super().__init__(servo_link)
        self.nmea = NmeaInput(nmea_url)
        self._clock = clock
        self._t0 = clock()
        self._held = []
        #: True while the process steps on the servo board's frame markers: it sets it False
        #: when the markers stop (its SIM_CLOCK_LOSS_S), the first marker sets it True.
        self.follow_markers = False
        self.ignored_link_measurements = 0

    # --- what the process reads -----------------------------------------------------------
    def recv(self) -> list:
        """Records of both sources in the order the process must see them."""
        now = self._clock() - self._t0
        out = []
        link_items = self.link.recv()
        if self.follow_markers:
            self._held.extend(self.nmea.read())
        else:
            out.extend(self.nmea.decode(self.nmea.read(), now))
        for item in link_items:
            if isinstance(item, _MEASUREMENTS):
                self.ignored_link_measurements += 1
                continue
            if isinstance(item, vr.FrameEndRecord):
                self.follow_markers = True
                # The frame's sentences were sent before its marker: they are in the socket
                # now. They are decoded at the frame's time, so that the rates derived from
                # them (roll rate, a yaw rate without ROT) are in simulation time too.
                self._held.extend(self.nmea.read())
                held, self._held = self._held, []
                out.extend(self.nmea.decode(held, item.time_s))
            out.append(item)
        return out

    def filenos(self) -> list:
        return [f for f in (self.link.fileno(), self.nmea.fileno()) if f is not None]

    def stats(self) -> dict:
        """The NMEA counters (sentences, records, bad checksums, ...) for the run statistics."""
        return {"nmea": {"url": self.nmea.url, **self.nmea.stats(),
                         "ignored_link_measurements": self.ignored_link_measurements}}

    def close(self):
        self.nmea.close()
        self.link.close()
