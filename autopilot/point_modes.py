"""The point modes of the core: RTL, GUIDED and LOITER, sailing to a point and keeping near it.

A mixin of :class:`autopilot.core.AutopilotCore` (which owns the state these methods use: the
mode, the guidance and controller, the loiter point, the configuration). RTL sails home and
loiters there; GUIDED sails to the ground station's point and loiters there; LOITER keeps within
the loiter radius of its point (drift with the sail eased inside it, sail back through the point
when outside). Every leg to a point finishes on it (docs/guidance.md#finish-on-the-point).
"""
from __future__ import annotations

import math

from autopilot.modes import Mode
from autopilot.types import Event, EventKind

#: Guidance events the core passes on as they are (the process says each by STATUSTEXT).
FORWARDED_EVENTS = frozenset({EventKind.TACK, EventKind.GYBE, EventKind.IRONS,
                              EventKind.IRONS_RECOVERED, EventKind.TACK_FAILED})


class PointModes:
    """RTL, GUIDED and LOITER steering (mixed into the core)."""

    def set_guided_target(self, north, east) -> bool:
        """GUIDED: sail to (north, east), m about home, from where the boat is, then loiter
        there. False (nothing changes) for a non-finite point."""
        if not (math.isfinite(north) and math.isfinite(east)):
            return False
        self._guided_target = (float(north), float(east))
        self._guided_arrived = False
        if self._guidance_target is not None and self._guidance_target[0] == "guided":
            self._guidance_target = None          # a new leg from here
        return True

    def _begin_loiter(self, point, holding=True, radius=None):
        self.loiter_point = point
        self._loiter_holding = holding
        self._loiter_radius = radius if radius else None

    def _rtl(self, nav, dt, t):
        if math.hypot(nav.north, nav.east) < self.config.loiter_radius_m:
            self._mode = Mode.LOITER
            self._begin_loiter((0.0, 0.0))
            self._events.append(Event(EventKind.HOME_REACHED))
            return self._safe("loiter")
        return self._sail_to("rtl", (0.0, 0.0), nav, dt)

    def _sail_to(self, kind, point, nav, dt):
        """A leg from where the boat was when it set off to ``point``, ending within the
        loiter radius of it (RTL, GUIDED)."""
        if self._guidance_target is None or self._guidance_target[0] != kind:
            self._sail_start = (nav.north, nav.east)
        r = self.config.loiter_radius_m
        key = (kind, self._sail_start) if kind == "rtl" else (kind, self._sail_start, point)
        g = self._follow(key, [self._sail_start, (point[0], point[1], r)],
                         self.config.default_speed_mps, nav, dt)
        for ev in g.events:
            if ev.kind in FORWARDED_EVENTS:
                self._events.append(ev)
        if g.mission_complete:
            # The point passed outside the radius (docs/guidance.md#finish-on-the-point): a new
            # leg from here, never the old leg's extension.
            self._guidance_target = None
        return self._control(nav, g, dt)

    def _guided(self, nav, dt, t):
        if self._guided_arrived:
            return self._loiter(nav, dt, t)
        tn, te = self._guided_target
        if math.hypot(nav.north - tn, nav.east - te) < self.config.loiter_radius_m:
            self._guided_arrived = True
            self._begin_loiter((tn, te))
            self._events.append(Event(EventKind.GUIDED_REACHED))
            return self._safe("loiter")
        return self._sail_to("guided", (tn, te), nav, dt)

    def _loiter(self, nav, dt, t):
        pn, pe = self.loiter_point
        dist = math.hypot(nav.north - pn, nav.east - pe)
        r = self._loiter_radius or self.config.loiter_radius_m
        if self._loiter_holding and dist > r:
            self._loiter_holding = False
            self._loiter_start = (nav.north, nav.east)
        elif not self._loiter_holding and dist < 0.5 * r:
            self._loiter_holding = True
        if self._loiter_holding:
            return self._safe("loiter")
        g = self._follow(("loiter", self._loiter_start, self.loiter_point),
                         [self._loiter_start, (pn, pe, 0.5 * r)], self.config.default_speed_mps,
                         nav, dt)
        if g.mission_complete:
            # The point passed outside half the radius (docs/guidance.md#finish-on-the-point):
            # sail back to it on a new leg from here.
            self._loiter_start = (nav.north, nav.east)
        return self._control(nav, g, dt)

    @property
    def guided_target(self):
        """GUIDED: the point sailed to or loitered about, (north, east) m, or None."""
        return self._guided_target
