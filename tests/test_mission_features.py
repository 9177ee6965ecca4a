"""Issue 13, point 5 in process (plant, sensors, the autopilot core; no sockets): GUIDED to a
point upwind, DO_JUMP repeat counts, the waypoint hold and NAV_LOITER_TIME loitering about the
point, and MIS_DONE_BEHAVE. The real-client versions are in tests/test_real_clients_guided.py.
"""
from __future__ import annotations

import math

from autopilot.mission_plan import JUMP, WAYPOINT, MissionRunner, PlanItem
from autopilot.modes import Mode
from autopilot.types import EventKind
from tests.test_finish import _sail


#: How far LOITER's pattern (autopilot/core.py: drift with the sail eased inside the radius, sail
#: back through the point when outside) takes the boat from its point, in loiter radii: it
#: arrives at speed and coasts, and sails past the point on the way back; up to 3.3 radii (99 m)
#: was seen in these runs (8.5 m/s, sea state 5).
LOITER_BOUND = 4.0


def _auto(items, done_behave=0):
    """A ``_sail`` setup: arm, load ``items`` from item 1, AUTO."""
    def setup(core):
        core.config.mission_done_behave = done_behave
        core.arm(True)
        core.set_plan(items, 1)
        core.set_mode(Mode.AUTO)
    return setup


def _reached(track):
    return [ev.seq for *_, events in track for ev in events
            if ev.kind is EventKind.WAYPOINT_REACHED]


def test_guided_reaches_a_point_upwind_and_loiters_there():
    # The wind comes from the south; the point is 400 m south of the boat: a beat.
    target = (-450.0, 40.0)

    def setup(core):
        core.arm(True)
        assert core.set_mode(Mode.GUIDED)
        assert core.set_guided_target(*target)

    track, core = _sail(-50.0, 30.0, 150.0, setup, lambda c, s: False, 500.0)
    reached = [t for t, _, _, events in track
               if any(ev.kind is EventKind.GUIDED_REACHED for ev in events)]
    assert reached, track[-1]
    tacks = sum(1 for *_, events in track for ev in events if ev.kind is EventKind.TACK)
    assert tacks >= 1                     # it beat up to the point
    # After arriving it stays in GUIDED, loitering about the point: LOITER's pattern (drift
    # while inside the radius, sail back through the point when outside; LOITER_BOUND).
    after = [math.hypot(n - target[0], e - target[1]) for t, n, e, _ in track
             if t > reached[0] + 20.0]
    assert core.mode == Mode.GUIDED
    assert after and max(after) < LOITER_BOUND * core.config.loiter_radius_m, max(after)
    assert min(after) < 0.5 * core.config.loiter_radius_m


def test_guided_without_a_point_loiters_where_it_is():
    def setup(core):
        core.arm(True)

    def guided_after_start(core, status):
        if status.time_s > 5.0 and core.mode != Mode.GUIDED:
            core.set_mode(Mode.GUIDED)
        return False

    track, core = _sail(-100.0, 30.0, 90.0, setup, guided_after_start, 200.0)
    n0, e0 = core.guided_target
    assert core.mode == Mode.GUIDED
    assert max(math.hypot(n - n0, e - e0) for t, n, e, _ in track if t > 10.0) < \
        LOITER_BOUND * core.config.loiter_radius_m


def test_do_jump_repeats_a_loop_the_set_number_of_times():
    # A triangle crosswind/downwind (W1 -> W2 -> W3 -> back via the jump), repeated twice: the
    # loop is sailed three times (the first pass and two jumps), ArduPilot's semantics.
    items = [PlanItem(1, WAYPOINT, -100.0, 0.0), PlanItem(2, WAYPOINT, -100.0, 250.0, 20.0),
             PlanItem(3, WAYPOINT, 50.0, 125.0, 20.0), PlanItem(4, JUMP, jump_target=2, repeat=2),
             PlanItem(5, WAYPOINT, 150.0, 0.0, 20.0)]

    track, core = _sail(-100.0, -20.0, 90.0, _auto(items), lambda c, s: c.mission_complete,
                        2500.0)
    assert core.mission_complete, track[-1][:3]
    seqs = _reached(track)
    assert seqs.count(2) == 3 and seqs.count(3) == 3, seqs
    assert seqs[-1] == 5, seqs


def test_jump_counts_and_forever():
    items = [PlanItem(1, WAYPOINT, 0.0, 0.0), PlanItem(2, WAYPOINT, 0.0, 100.0),
             PlanItem(3, JUMP, jump_target=1, repeat=-1)]
    runner = MissionRunner(items, 4.0)
    for _ in range(5):                            # forever: always back to item 1
        seg = runner.segment_from(3, (0.0, 100.0), start=(0.0, 100.0))
        assert seg.seqs == (None, 1, 2) and seg.end == "jump"
    once = MissionRunner(items[:2] + [PlanItem(3, JUMP, jump_target=1, repeat=1)], 4.0)
    assert once.segment_from(3, (0.0, 0.0), start=(0.0, 100.0)).seqs == (None, 1, 2)
    assert once.segment_from(3, (0.0, 0.0), start=(0.0, 100.0)) is None   # taken once: done
    once.reset_jumps()
    assert once.segment_from(3, (0.0, 0.0), start=(0.0, 100.0)) is not None


def test_waypoint_hold_loiters_about_the_point_then_goes_on():
    # A hold of 120 s at W2: the boat loiters within the loiter radius (it cannot stop), then
    # sails on to W3.
    items = [PlanItem(1, WAYPOINT, -100.0, 0.0), PlanItem(2, WAYPOINT, -100.0, 200.0, 20.0, 120.0),
             PlanItem(3, WAYPOINT, 50.0, 200.0, 20.0)]

    track, core = _sail(-100.0, -20.0, 90.0, _auto(items), lambda c, s: c.mission_complete,
                        900.0)
    assert core.mission_complete
    held = [t for t, _, _, events in track if any(ev.kind is EventKind.HOLD for ev in events)]
    assert held
    during = [(n, e) for t, n, e, _ in track if held[0] < t < held[0] + 120.0]
    assert max(math.hypot(n + 100.0, e - 200.0) for n, e in during) < \
        LOITER_BOUND * core.config.loiter_radius_m
    done = next(t for t, _, _, events in track
                if any(ev.kind is EventKind.WAYPOINT_REACHED and ev.seq == 3 for ev in events))
    assert done > held[0] + 120.0


def test_mission_done_behave_rtl_and_loiter():
    items = [PlanItem(1, WAYPOINT, -100.0, 0.0), PlanItem(2, WAYPOINT, -100.0, 150.0, 20.0)]
    for behave, mode in ((1, Mode.LOITER), (4, Mode.RTL), (0, Mode.HOLD), (2, Mode.HOLD)):
        track, core = _sail(-100.0, -20.0, 90.0, _auto(items, behave),
                            lambda c, s: c.mission_complete, 400.0)
        assert core.mission_complete and core.mode == mode, (behave, core.mode)
        if mode == Mode.LOITER:
            assert core.loiter_point == (-100.0, 150.0)
