"""Closed-loop runs in process (plant + environment + sensors + servos + autopilot core).

The issue-3 acceptance checks: the rectangle with gusts and sea state 5, the comparative crosswind
leg, paper controller against the ArduPilot-style baseline.
"""
import math
import os

import pytest

from autopilot.guidance import GuidanceParams

from tools.run import run_in_process
from tools.scenario import load_scenario

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MISSIONS = os.path.join(ROOT, "missions")


@pytest.fixture(scope="module")
def rectangle():
    sc = load_scenario(os.path.join(MISSIONS, "paper_rectangle.yaml"))
    return sc, run_in_process(sc)


def _leg(res, i):
    return next(leg for leg in res["legs"] if leg["from"] == i)


def _event_times(res, leg, name):
    return [e["t"] for e in res["events"] if e["leg"] == leg and e["event"] == name]


def test_rectangle_reaches_all_waypoints_in_order(rectangle):
    sc, res = rectangle
    print({k: res[k] for k in ("travel_time_s", "tacks", "gybes", "waypoints_reached")})
    assert res["mission_complete"]
    # Leg 0 starts at W1 (index 0): the boat reaches W2..W5 in order.
    assert [w for w in res["waypoints_reached"] if w >= 1] == [1, 2, 3, 4]


def test_rectangle_leg_zones(rectangle):
    _, res = rectangle
    expected = {0: "crosswind", 1: "downwind", 2: "crosswind", 3: "upwind"}
    for i, zone in expected.items():
        frac = _leg(res, i)["mode_fraction"]
        assert frac[zone] > 0.95, (i, frac)


@pytest.mark.parametrize("leg_index, kind, dc_key, cone_deg, dc", [
    (3, "tack", "tacks", 45.0, 40.0),     # upwind W4->W5: theta_max = pi/4, d_c1 = 40 m
    (1, "gybe", "gybes", 30.0, 25.0),     # downwind W2->W3: vartheta_max = pi/6, d_c2 = 25 m
])
def test_rectangle_zigzag_geometry(rectangle, leg_index, kind, dc_key, cone_deg, dc):
    sc, res = rectangle
    leg = _leg(res, leg_index)
    a, b = sc.waypoints[leg_index], sc.waypoints[leg_index + 1]
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    per_board = 2.0 * dc / math.tan(math.radians(cone_deg))
    expected = length / per_board
    n = leg[dc_key]
    times = _event_times(res, leg_index, kind)
    gaps = [t2 - t1 for t1, t2 in zip(times, times[1:])]
    print(f"leg {leg_index}: {n} {dc_key} (geometry {expected:.1f}), min gap "
          f"{min(gaps) if gaps else float('nan'):.1f} s, max |y_e| {leg['xte_max_whole_leg_m']:.1f} m")
    assert 0.5 * expected <= n <= 1.5 * expected
    assert leg["xte_max_whole_leg_m"] <= dc + 10.0
    assert min(gaps) >= GuidanceParams().min_maneuver_interval - 1e-9     # no chatter


@pytest.mark.parametrize("leg_index", [0, 2])
def test_rectangle_crosswind_tracking(rectangle, leg_index):
    _, res = rectangle
    leg = _leg(res, leg_index)
    print(f"leg {leg_index}: xte rms {leg['xte_rms_m']:.2f} m, max {leg['xte_max_m']:.2f} m")
    assert leg["xte_rms_m"] <= 3.0


def test_comparative_crosswind_speed_regulation():
    sc = load_scenario(os.path.join(MISSIONS, "paper_comparative_crosswind.yaml"))
    paper = run_in_process(sc, "paper", max_time_s=260)
    base = run_in_process(sc, "baseline", max_time_s=260)
    mp, mb = paper["metrics"], base["metrics"]
    print(f"paper MAS {mp['MAS']:.3f} (u_m {mp['u_m']:.2f}); baseline MAS {mb['MAS']:.3f} "
          f"(u_m {mb['u_m']:.2f})")
    assert mp["MAS"] <= 0.25
    assert mp["MAS"] < mb["MAS"]
