"""Issue 13, point 1: RTL, LOITER and every mission waypoint finish on the point whatever the zone
(docs/guidance.md#finish-on-the-point).

In process (plant, sensors, the autopilot core; no sockets), on the rectangle scenario's weather
(8.5 m/s from the south, gusts, sea state 5): the boat starts 500 m from home, and RTL must end
within the loiter radius (30 m) of home, from downwind of home (a beat, the case of the issue:
the zigzag passed home 42 m abeam and kept beating) and from upwind (a run, gybing).
"""
from __future__ import annotations

import math
import os

import pytest

from autopilot.core import AutopilotCore, CoreConfig
from autopilot.mission_plan import WAYPOINT, PlanItem
from autopilot.modes import Mode
from autopilot.types import EventKind

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECT_YAML = os.path.join(ROOT, "missions", "paper_rectangle.yaml")


def _sail(start_north, start_east, heading_deg, setup, until, max_time_s, seed=1, wind=None):
    """Sail from (start_north, start_east) with ``setup(core)`` done at t = 0, until
    ``until(core, status)`` is true or ``max_time_s``; the track [(t, north, east), ...] and
    the core."""
    from sitl.simulation import Simulation
    from tools.run import deliver, quantised_command
    from tools.scenario import load_scenario

    sc = load_scenario(RECT_YAML, None if wind is None else {"environment": wind})
    initial = [start_north, start_east, 0.0, math.radians(heading_deg), 2.0, 0.0, 0.0, 0.0]
    sim = Simulation(initial, sc.home_lat_deg, sc.home_lon_deg, sc.environment, sc.sensors,
                     sc.actuators, seed=seed, physics_dt=sc.physics_dt_s)
    core = AutopilotCore(CoreConfig(sc.home_lat_deg, sc.home_lon_deg, controller="paper"))
    setup(core)
    track, step, status = [], 0, None
    per_control = int(round(1.0 / (sc.control_rate_hz * sc.physics_dt_s)))
    while sim.time_s <= max_time_s:
        for m in sim.sample():
            deliver(core, m)
        if step % per_control == 0:
            status = core.step(sim.time_s)
            sim.command(*quantised_command(status.output, sim.time_s))
            track.append((sim.time_s, sim.state[0], sim.state[1], status.events))
            if until(core, status):
                break
        sim.advance()
        step += 1
    return track, core


def _rtl(core):
    core.arm(True)
    core.set_mode(Mode.RTL)


def _home_reached(core, status):
    return any(ev.kind is EventKind.HOME_REACHED for ev in status.events)


#: 12 m/s from the south, sea state 5: from (300, 30) m the beat back to home crossed the
#: perpendicular through home 29-42 m off (the radius is judged on the estimate) and the boat
#: kept beating on the leg's extension, 1.6 km past home after 900 s (before the fix).
STRONG_WIND = {"wind": {"speed_mps": 12.0, "from_deg": 180, "gusts": True},
               "waves": {"enabled": True, "sea_state": 5}}


@pytest.mark.parametrize("start_north,heading_deg,zone", [(300.0, 150.0, "upwind"),
                                                          (-300.0, 20.0, "downwind")])
def test_rtl_ends_within_the_loiter_radius_of_home(start_north, heading_deg, zone):
    # The wind comes from the south: from north of home the boat beats back (home upwind of
    # it), from south of home it runs and gybes. 30 m east, so that it does not start on the
    # wind axis through home. The core decides on its estimate; the true position is within the
    # GPS noise (a few metres) of it.
    track, core = _sail(start_north, 30.0, heading_deg, _rtl, _home_reached, 600.0,
                        wind=STRONG_WIND)
    assert core.mode == Mode.LOITER, (zone, track[-1][:3])
    t, north, east, _ = track[-1]
    assert math.hypot(north, east) < core.config.loiter_radius_m + 3.0, (zone, t, north, east)
    # It got there by sailing the leg: never much further from home than it started.
    assert max(math.hypot(n, e) for _, n, e, _ in track) < math.hypot(start_north, 30.0) + 60.0


def test_loiter_point_is_regained_from_upwind_and_downwind():
    # LOITER at (0, 0) with the boat 200 m downwind of it: it beats back and holds inside
    # half the loiter radius, whatever the zigzag corridor (40 m) says.
    def setup(core):
        core.arm(True)
        core.set_plan([PlanItem(1, WAYPOINT, -200.0, 20.0), PlanItem(2, "loiter", 0.0, 0.0)], 1)
        core.set_mode(Mode.AUTO)

    def holding(core, status):
        return core.mode == Mode.LOITER and core.last_output.signals.get("safe") == "loiter"

    track, core = _sail(-220.0, 20.0, 150.0, setup, holding, 600.0)
    t, north, east, _ = track[-1]
    assert holding(core, None), (t, north, east)
    assert math.hypot(north, east) < 0.5 * core.config.loiter_radius_m + 5.0, (t, north, east)


def test_last_mission_waypoint_upwind_is_passed_within_its_radius():
    # A mission whose last leg is a beat: the leg ends (mission complete) at the waypoint, not
    # where the zigzag crosses its perpendicular up to d_c = 40 m off.
    def setup(core):
        core.arm(True)
        core.set_plan([PlanItem(1, WAYPOINT, -400.0, 0.0), PlanItem(2, WAYPOINT, 0.0, 0.0, 20.0)],
                      1)
        core.set_mode(Mode.AUTO)

    track, core = _sail(-420.0, 10.0, 150.0, setup, lambda c, s: c.mission_complete, 700.0)
    t, north, east, _ = track[-1]
    assert core.mission_complete, (t, north, east)
    assert math.hypot(north, east) < 20.0 + 5.0, (t, north, east)
