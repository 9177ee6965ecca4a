"""The mission as the autopilot core sails it: items in local metres, sequenced into guidance legs.

The ground-station side stores MAVLink mission items (latitude, longitude); the process converts
them into :class:`PlanItem` in local NED metres about home (``autopilot.process``), and the core
sails them with :class:`MissionRunner`. Rules (docs/ground-station.md, "How a mission is sailed"):

- Consecutive ``NAV_WAYPOINT`` items form one guidance path. The first waypoint of the mission is
  the start of the first leg, as in the paper's scenarios (the boat joins the line W1 -> W2 rather
  than sailing to W1 first). Resuming at a later item, the leg starts at the previous waypoint
  (ArduPilot does the same), and a path of one waypoint starts where the boat is.
- A waypoint's acceptance radius (``param2``; 0: the guidance default) ends its leg.
- A waypoint with a hold time (``param1`` > 0), and ``NAV_LOITER_TIME``, end the path; the boat
  loiters about the point (within the loiter radius: a sailboat cannot stop, as ArduPilot's
  sailboat loiters) for that long, then goes on from the point.
- ``DO_JUMP`` (ArduPilot's semantics): jump to item ``target`` ``repeat`` times (-1: forever),
  then go on with the item after the jump; the path ends at the jump, and the next one starts at
  the last waypoint sailed.
- ``DO_CHANGE_SPEED`` sets the set speed u_d* from where it stands in the mission on.
- ``NAV_RETURN_TO_LAUNCH`` ends the mission with RTL; ``NAV_LOITER_UNLIM`` with LOITER at its
  position; the end of the list with HOLD ("mission complete").
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from navlib.geodesy import geodetic_to_ned

WAYPOINT, SPEED, RTL, LOITER, JUMP = "waypoint", "speed", "rtl", "loiter", "jump"
#: DO_JUMP repeat count meaning "forever" (ArduPilot's AP_MISSION_JUMP_REPEAT_FOREVER).
JUMP_FOREVER = -1


@dataclass(frozen=True)
class PlanItem:
    """One mission item in local coordinates.

    Attributes
    ----------
    seq : int
        The mission item's sequence number (MAVLink ``seq``).
    kind : str
        ``"waypoint"``, ``"speed"``, ``"rtl"``, ``"loiter"`` or ``"jump"``.
    north, east : float
        Position about home, m (waypoint, loiter).
    radius : float
        Acceptance radius, m; 0 uses the guidance default.
    hold_s : float
        Hold time at a waypoint, s.
    speed : float
        Set speed, m/s (speed items).
    loiter_radius : float
        Radius of the loiter during the hold, m; 0 uses the loiter radius (LOIT_RADIUS).
    jump_target : int
        ``DO_JUMP``: the mission seq jumped to.
    repeat : int
        ``DO_JUMP``: how many times the jump is taken (-1 forever).
    """

    seq: int
    kind: str
    north: float = 0.0
    east: float = 0.0
    radius: float = 0.0
    hold_s: float = 0.0
    speed: float = 0.0
    loiter_radius: float = 0.0
    jump_target: int = 0
    repeat: int = 0


@dataclass(frozen=True)
class Segment:
    """What the guidance sails next: a path, and what happens at its end."""

    waypoints: tuple          # ((north, east, radius or None), ...), at least two
    seqs: tuple               # mission seq of each waypoint (None for a start point not in the mission)
    set_speed: float
    end: str                  # "hold", "rtl", "loiter", "jump", "complete"
    end_seq: int              # the item whose action ends the segment
    hold_s: float = 0.0
    loiter_point: tuple = (0.0, 0.0)
    loiter_radius: float = 0.0   # of the hold; 0: LOIT_RADIUS


class MissionRunner:
    """Cuts a plan into guidance segments and keeps the current item.

    Parameters
    ----------
    items : sequence of PlanItem
        In mission order (seq increasing).
    default_speed : float
        Set speed before any ``speed`` item, m/s.
    """

    def __init__(self, items, default_speed):
        self.items = list(items)
        self.default_speed = float(default_speed)
        self.current_seq = self.items[0].seq if self.items else 0
        self.jumps_taken = {}     # DO_JUMP seq -> times taken (reset when the mission restarts)

    def reset_jumps(self):
        """Forget the jumps taken (ArduPilot resets them when the mission starts again)."""
        self.jumps_taken = {}

    def _resolve_jumps(self, i):
        """From index ``i``: past speed items, taking or passing each ``DO_JUMP`` met (and
        counting it), to the first item that moves the boat or ends the mission; an index past
        the end when nothing is left. A loop of jumps with nothing between them (forever jumps
        only) gives up after one pass over the mission."""
        for _ in range(2 * len(self.items) + 2):
            while i < len(self.items) and self.items[i].kind == SPEED:
                i += 1
            if i >= len(self.items) or self.items[i].kind != JUMP:
                return i
            jump = self.items[i]
            taken = self.jumps_taken.get(jump.seq, 0)
            if jump.repeat == JUMP_FOREVER or taken < jump.repeat:
                self.jumps_taken[jump.seq] = taken + 1
                i = self._index_of(jump.jump_target)
            else:
                i += 1
        return len(self.items)

    @property
    def empty(self) -> bool:
        return not any(it.kind in (WAYPOINT, RTL, LOITER) for it in self.items)

    def _index_of(self, seq):
        for i, it in enumerate(self.items):
            if it.seq >= seq:
                return i
        return len(self.items)

    def speed_at(self, index) -> float:
        """The set speed in force at item ``index`` (the last speed item before it)."""
        speed = self.default_speed
        for it in self.items[:index + 1]:
            if it.kind == SPEED and it.speed > 0 and math.isfinite(it.speed):
                speed = it.speed
        return speed

    def segment_from(self, seq, position, start=None):
        """The segment that starts at mission item ``seq`` with the boat at ``position``;
        ``start`` (north, east), when given, is where its first leg starts (the point the boat
        has just sailed to: after a hold or a jump).

        Returns None when nothing is left to sail (past the end).
        """
        i = self._index_of(seq)
        first_wp = next((k for k, it in enumerate(self.items) if it.kind == WAYPOINT), None)
        # Skip to the first item that moves the boat or ends the mission, applying speed items
        # and jumps.
        i = self._resolve_jumps(i)
        if i >= len(self.items):
            return None
        speed = self.speed_at(i)
        it = self.items[i]
        if it.kind in (RTL, LOITER):
            return Segment((), (), speed, it.kind, it.seq, 0.0, (it.north, it.east))
        wps, seqs = [], []
        if start is not None:
            wps.append((start[0], start[1], None))
            seqs.append(None)
        elif i != first_wp:
            prev = next((self.items[k] for k in range(i - 1, -1, -1)
                         if self.items[k].kind == WAYPOINT), None)
            start = (prev.north, prev.east) if prev is not None else tuple(position)
            wps.append((start[0], start[1], None))
            seqs.append(None)
        end, end_seq, hold, hold_radius = "complete", self.items[-1].seq, 0.0, 0.0
        k = i
        while k < len(self.items):
            cur = self.items[k]
            if cur.kind == WAYPOINT:
                wps.append((cur.north, cur.east, cur.radius if cur.radius > 0 else None))
                seqs.append(cur.seq)
                if cur.hold_s > 0:
                    end, end_seq, hold = "hold", cur.seq, cur.hold_s
                    hold_radius = cur.loiter_radius
                    break
            elif cur.kind in (RTL, LOITER, JUMP):
                end, end_seq = cur.kind, cur.seq
                break
            # Speed items inside a path take effect for the whole path (the guidance has one set
            # speed per path); documented in docs/ground-station.md.
            elif cur.kind == SPEED and cur.speed > 0:
                speed = cur.speed
            k += 1
        if len(wps) == 1:
            wps.insert(0, (position[0], position[1], None))
            seqs.insert(0, None)
        last = self.items[k] if k < len(self.items) else None
        loiter = (last.north, last.east) if last is not None and last.kind == LOITER else (
            wps[-1][0], wps[-1][1])
        return Segment(tuple(wps), tuple(seqs), speed, end, end_seq, hold, loiter, hold_radius)

    def next_seq_after(self, seq):
        """The item after ``seq`` (None past the end)."""
        for it in self.items:
            if it.seq > seq:
                return it.seq
        return None


# MAV_CMD numbers (common.xml) of the mission items the core sails.
_CMD_WAYPOINT, _CMD_LOITER_UNLIM, _CMD_LOITER_TIME, _CMD_RTL = 16, 17, 19, 20
_CMD_JUMP, _CMD_CHANGE_SPEED = 177, 178


def plan_from_items(items, home_lat, home_lon):
    """Mission items (``mavlink_bridge.mission.MissionItem``) -> :class:`PlanItem` in local metres
    about home. Items the core does not sail are skipped (the mission protocol refuses them)."""
    plan = []
    for it in items:
        cmd = int(it.command)
        if cmd in (_CMD_WAYPOINT, _CMD_LOITER_UNLIM, _CMD_LOITER_TIME):
            n, e = geodetic_to_ned(it.x / 1e7, it.y / 1e7, home_lat, home_lon)
            if cmd == _CMD_WAYPOINT:
                plan.append(PlanItem(it.seq, WAYPOINT, n, e, max(0.0, float(it.param2)),
                                     max(0.0, float(it.param1))))
            elif cmd == _CMD_LOITER_TIME:
                # A waypoint with a hold: ArduPilot counts the loiter time from the arrival.
                plan.append(PlanItem(it.seq, WAYPOINT, n, e, 0.0, max(0.0, float(it.param1)),
                                     loiter_radius=max(0.0, float(it.param3))))
            else:
                plan.append(PlanItem(it.seq, LOITER, n, e))
        elif cmd == _CMD_JUMP:
            plan.append(PlanItem(it.seq, JUMP, jump_target=int(it.param1),
                                 repeat=int(it.param2)))
        elif cmd == _CMD_RTL:
            plan.append(PlanItem(it.seq, RTL))
        elif cmd == _CMD_CHANGE_SPEED and float(it.param2) > 0:
            plan.append(PlanItem(it.seq, SPEED, speed=float(it.param2)))
    return plan
