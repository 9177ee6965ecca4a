"""Seamanship (autopilot/seamanship.py) and the polar it reads (autopilot/polar.py): irons
detection and recovery, tack speed from the polar, failed tacks, first board of a leg; and the
closed loop out of irons with both controllers."""
import math

import pytest

from autopilot.guidance import BaselineGuidance, CompositeILOS, GuidanceParams
from autopilot.polar import SpeedPolar
from autopilot.seamanship import Seamanship
from autopilot.types import NavState, event_names

DEG = math.pi / 180.0


def nav(north, east, heading, speed=3.0, wind_from=0.0, wind_speed=8.5, yaw_rate=0.0):
    """A boat moving along its heading; apparent wind from the motion."""
    vn, ve = speed * math.cos(heading), speed * math.sin(heading)
    toward = wind_from + math.pi
    an, ae = wind_speed * math.cos(toward) - vn, wind_speed * math.sin(toward) - ve
    apparent_from = math.atan2(-ae, -an)
    return NavState(time_s=0.0, north=north, east=east, heading=heading, heel=0.0, roll_rate=0.0,
                    yaw_rate=yaw_rate, surge=speed, sway=0.0, sog=speed, cog=heading, sideslip=0.0,
                    apparent_wind_speed=math.hypot(an, ae),
                    apparent_wind_angle=math.remainder(apparent_from - heading, 2 * math.pi),
                    true_wind_speed=wind_speed, true_wind_from=wind_from)


# ------------------------------------------------------------------------------------ polar
def test_polar_table_loads_and_answers_like_a_sailing_yacht():
    polar = SpeedPolar.from_yaml()
    for tws in (4.0, 8.5, 14.0):
        close = polar.speed(tws, 45 * DEG)
        beam = polar.speed(tws, 90 * DEG)
        assert 0.0 < close < beam
        assert polar.speed(tws, 0.0) == 0.0                      # head to wind: no drive
        angle, speed, vmg = polar.best_vmg(tws, upwind=True)
        assert 35 * DEG <= angle <= 60 * DEG and vmg == pytest.approx(speed * math.cos(angle))
        # A leg dead upwind takes longer than the same leg abeam, and both are finite.
        assert polar.leg_time(1000.0, 0.0, tws) > polar.leg_time(1000.0, math.pi / 2, tws)
        assert polar.leg_time(1000.0, 0.0, tws) == pytest.approx(1000.0 / vmg, rel=0.02)
    # More wind, more speed (up to the table's top), and light air scales down.
    assert polar.speed(4.0, 90 * DEG) < polar.speed(8.5, 90 * DEG) < polar.speed(14.0, 90 * DEG)
    assert polar.speed(2.0, 90 * DEG) == pytest.approx(0.5 * polar.speed(4.0, 90 * DEG))


def test_polar_rejects_a_malformed_table(tmp_path):
    bad = tmp_path / "polar.yaml"
    bad.write_text("wind_speeds_mps: [4, 6]\nangles_deg: [30, 60]\nspeed_mps:\n  - [1, 2]\n")
    with pytest.raises(ValueError, match="shape"):
        SpeedPolar.from_yaml(bad)
    with pytest.raises(FileNotFoundError, match="tools.polar"):
        SpeedPolar.from_yaml(tmp_path / "missing.yaml")


# ------------------------------------------------------------------------------ tack speed
def test_tack_speed_comes_from_the_polar_and_grows_with_the_wind():
    p = GuidanceParams()
    s = Seamanship(p)
    speeds = [s.tack_speed(w) for w in (4.0, 8.5, 14.0)]
    assert speeds == sorted(speeds) and speeds[0] < speeds[-1]
    for w, need in zip((4.0, 8.5, 14.0), speeds):
        board = max(p.no_go_angle, s.polar.best_vmg_angle(w))        # SAIL_VMG_BOARDS
        assert s.upwind_board_angle(w) == pytest.approx(board)
        assert need == pytest.approx(max(p.tack_min_speed,
                                         p.tack_speed_ratio * s.polar.speed(w, board)))
    # Light air: the boards open to the polar's best VMG angle; strong wind: theta_max.
    assert s.upwind_board_angle(4.0) > p.no_go_angle + 5 * DEG
    assert s.upwind_board_angle(14.0) == p.no_go_angle
    assert Seamanship(GuidanceParams(vmg_boards=False)).upwind_board_angle(4.0) == p.no_go_angle
    assert Seamanship(GuidanceParams(tack_speed_ratio=0.0)).tack_speed(14.0) == p.tack_min_speed


# ----------------------------------------------------------------------------------- irons
def run_seamanship(s, heading, speed, seconds, dt=0.1, t0=0.0, heading_ref=None, wind_from=0.0):
    events, out = [], None
    t = t0
    while t < t0 + seconds - 1e-9:
        t += dt
        out = s.update(t, heading, 0.0, speed, wind_from, 8.5,
                       heading if heading_ref is None else heading_ref, events)
    return out, list(event_names(events)), t


def test_irons_detected_only_after_irons_time_slow_in_the_cone():
    p = GuidanceParams()
    s = Seamanship(p)
    # Fast in the cone (the middle of a good tack) and slow outside it: no irons.
    out, events, t = run_seamanship(s, 20 * DEG, 3.0, 3 * p.irons_time)
    assert events == [] and s.state == "sailing" and out[1] == 0.0
    out, events, t = run_seamanship(s, 70 * DEG, 0.3, 3 * p.irons_time, t0=t)
    assert events == [] and s.state == "sailing"
    # Slow with the bow 20 deg off the wind: detected after IRONS_TIME, not before.
    out, events, t = run_seamanship(s, 20 * DEG, 0.3, p.irons_time - 0.5, t0=t)
    assert events == []
    out, events, t = run_seamanship(s, 20 * DEG, 0.3, 1.0, t0=t)
    assert events == ["irons"] and s.state == "irons"
    heading_ref, ease, _ = out
    # Bear away on the side the bow is on (clockwise of the wind: no tack), sheet fully eased.
    assert heading_ref == pytest.approx(p.no_go_angle + p.irons_bear_away)
    assert ease == 1.0


def test_irons_recovery_follows_the_bow_builds_speed_and_hands_back():
    p = GuidanceParams()
    s = Seamanship(p)
    _, events, t = run_seamanship(s, 10 * DEG, 0.2, p.irons_time + 1)
    assert events == ["irons"] and s.side == 1
    # A wave swings the bow through the wind: the side is kept.
    out, events, t = run_seamanship(s, -15 * DEG, 0.2, 1.0, t0=t)
    assert s.side == 1 and out[0] == pytest.approx(p.no_go_angle + p.irons_bear_away)
    assert out[1] == 1.0
    # The bow falls right off on the other side: the sheet comes back in, speed builds there.
    out, events, t = run_seamanship(s, -60 * DEG, 1.0, 2.0, t0=t)
    # Speed is built 15 deg free of the boards, not on the 80 deg of the fall-off.
    build_angle = s.upwind_board_angle(8.5) + 15 * DEG
    assert s.side == -1 and out[0] == pytest.approx(-build_angle)
    assert s.state == "building" and out[1] == 0.0
    target = min(s.tack_speed(8.5), p.irons_build_ratio * s.polar.speed(8.5, build_angle))
    out, events, t = run_seamanship(s, -80 * DEG, target + 0.1, 0.5, t0=t, heading_ref=0.3)
    assert events == ["irons_recovered"] and s.state == "sailing"
    assert out[0] == 0.3 and out[1] == 0.0            # the guidance law's heading again


def test_steering_stall_outside_the_cone_is_irons_too():
    p = GuidanceParams()
    s = Seamanship(p)
    # Bow 50 deg off the wind (outside the cone), slow, asked to turn 60 deg, not turning.
    _, events, _ = run_seamanship(s, 50 * DEG, 0.2, p.irons_time + 1, heading_ref=110 * DEG)
    assert events == ["irons"]


def test_a_tack_that_does_not_come_through_fails():
    p = GuidanceParams()
    s = Seamanship(p)
    s.tack_started(0.0, -1)             # from the bow-clockwise board onto the other one
    _, events, t = run_seamanship(s, 30 * DEG, 2.0, p.tack_timeout + 1)
    assert "tack_failed" in events
    # A tack that crosses is complete and never fails.
    s = Seamanship(p)
    s.tack_started(0.0, -1)
    _, events, t = run_seamanship(s, -45 * DEG, 2.5, p.tack_timeout + 5)
    assert events == []


def test_a_tack_stalled_past_the_wind_has_not_failed_and_recovers_on_the_new_board():
    p = GuidanceParams()
    # Irons with the bow 15 deg onto the new side: no failure, the recovery on the new board.
    s = Seamanship(p)
    s.tack_started(0.0, -1)
    _, events, t = run_seamanship(s, -15 * DEG, 0.3, p.irons_time + 1)
    assert events == ["irons"] and s.side == -1 and not s.tack_failed
    # A timeout with the bow 12 deg past the wind is not a failure either; 5 deg past it is.
    for bow, failed in ((-12 * DEG, False), (-5 * DEG, True)):
        s = Seamanship(p)
        s.tack_started(0.0, -1)
        _, events, _ = run_seamanship(s, bow, 2.0, p.tack_timeout + 0.5)
        assert ("tack_failed" in events) is failed


def test_irons_head_to_wind_recover_on_the_side_the_guidance_asks_for():
    p = GuidanceParams()
    for bow, asked, side in ((0.5 * DEG, -50 * DEG, -1), (-0.5 * DEG, 50 * DEG, 1),
                             (-15 * DEG, 50 * DEG, -1)):
        s = Seamanship(p)
        _, events, _ = run_seamanship(s, bow, 0.2, p.irons_time + 1, heading_ref=asked)
        # Within 10 deg of head to wind either side is no tack: the side asked for; further
        # off, the side the bow is on.
        assert events == ["irons"] and s.side == side


def test_footing_in_a_seaway_widens_the_boards_when_the_boat_is_slow_for_the_polar():
    p = GuidanceParams()                      # SAIL_FOOT_MAX 8 deg
    assert p.foot_max == pytest.approx(8 * DEG)
    s = Seamanship(p)
    board = s.upwind_board_angle(8.5)
    polar_speed = s.polar.speed(8.5, board)
    # At the polar's speed on the board: no footing.
    run_seamanship(s, board, polar_speed, 300.0)
    assert s.foot_angle() == 0.0
    # At half of it for five minutes (five filter time constants): close to the full 8 deg.
    run_seamanship(s, board, 0.5 * polar_speed, 300.0, t0=300.0)
    assert 7.0 * DEG < s.foot_angle() <= 8 * DEG
    # The boards of the zigzag guidance lie that much further off; the zone cones do not move.
    assert s.upwind_board_angle(8.5) == board
    # Off the board (reaching) or while a tack is watched, the ratio is not updated.
    ratio = s.board_speed_ratio
    run_seamanship(s, 90 * DEG, 0.1, 100.0, t0=600.0)
    s.tack_started(700.0, -1)
    run_seamanship(s, board, 0.1, 5.0, t0=700.0)
    assert s.board_speed_ratio == ratio
    # SAIL_FOOT_MAX 0: never.
    s = Seamanship(GuidanceParams(foot_max=0.0))
    run_seamanship(s, board, 0.2, 300.0)
    assert s.foot_angle() == 0.0


def test_composite_ilos_goes_back_to_the_old_board_after_a_failed_tack():
    p = GuidanceParams(maneuver_lead_time=0.0, tack_radius=0.0, gybe_radius=0.0)   # printed (24)
    g = CompositeILOS(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])       # leg north, wind from north: upwind
    out = g.update(nav(100.0, 20.0, -45 * DEG), 0.1)
    assert out.zone == "upwind" and out.tack_side == 1
    out = g.update(nav(150.0, -45.0, -45 * DEG, speed=3.5), 20.0)   # past d_c1: tack
    assert event_names(out.events) == ("tack",) and out.tack_side == -1
    # The bow hangs at 20 deg, never crosses: after TACK_TIMEOUT the old board (zeta = +1).
    t, out = 0.0, None
    while t < p.tack_timeout + 2:
        out = g.update(nav(150.0, -45.0, -20 * DEG, speed=2.8), 0.5)
        t += 0.5
        if "tack_failed" in event_names(out.events):
            break
    assert "tack_failed" in event_names(out.events)
    out = g.update(nav(150.0, -45.0, -40 * DEG, speed=2.8), 0.5)
    assert out.tack_side == 1


def test_first_board_of_a_leg_is_the_one_the_boat_is_on():
    # Far off the line (y_e = +60 m, where sgn(y_e) would pick zeta = +1) the boat sailing on the
    # other board keeps it; it tacks only once fast enough.
    g = CompositeILOS(GuidanceParams())
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    out = g.update(nav(100.0, 60.0, 45 * DEG, speed=0.5), 0.1)
    assert out.tack_side == -1 and event_names(out.events) == ()
    out = g.update(nav(100.0, 60.0, 45 * DEG, speed=4.0), 1.0)
    assert event_names(out.events) == ("tack",) and out.tack_side == 1


@pytest.mark.parametrize("guidance_class", [CompositeILOS, BaselineGuidance])
def test_guidance_reports_irons_and_eases_the_sheet(guidance_class):
    p = GuidanceParams()
    g = guidance_class(p)
    g.set_path([(0.0, 0.0), (10000.0, 0.0)])
    out = None
    seen = []
    for _ in range(int((p.irons_time + 2) / 0.1)):
        out = g.update(nav(100.0, 0.0, 10 * DEG, speed=0.1), 0.1)
        seen += list(event_names(out.events))
    assert "irons" in seen and out.recovery == "irons" and out.sail_ease == 1.0
    assert out.heading_ref == pytest.approx(p.no_go_angle + p.irons_bear_away)


# ------------------------------------------------------------------------------ closed loop
@pytest.mark.parametrize("controller", ["paper", "baseline"])
def test_closed_loop_out_of_irons_from_head_to_wind_at_rest(controller):
    from tools.run import run_in_process
    from tools.scenario import load_scenario
    # Head to wind at rest (wind from the north, bow north, 0 m/s), a 400 m leg to the east.
    sc = load_scenario("missions/paper_comparative_crosswind.yaml", {
        "waypoints": [[0, 0], [0, 400]],
        "initial_state": {"north_m": 0, "east_m": -30, "heading_deg": 0, "surge_mps": 0.0},
        "environment": {"wind": {"speed_mps": 9.0, "from_deg": 0.0, "gusts": True},
                        "waves": {"enabled": True, "sea_state": 4}},
        "simulation": {"max_time_s": 600}})
    summary = run_in_process(sc, controller, 3)
    names = [e["event"] for e in summary["events"]]
    assert "irons" in names and "irons_recovered" in names
    assert names.index("irons") < names.index("irons_recovered")
    assert summary["mission_complete"], names


@pytest.mark.parametrize("wind, sea_state", [(4.0, 3), (6.5, 5)])
def test_bearing_away_from_head_to_wind_at_1_mps_is_faster_with_the_servos_full_rudder(wind,
                                                                                       sea_state):
    """Open loop (tools.irons_trials): from head to wind with 1 m/s ahead and the sheet at 30 deg,
    the rudder hard over at 35 deg gets the bow 60 deg off the wind in at most 0.6 of the time it
    takes at (41)'s 26.5 deg, seeds 1-3 (docs/seamanship.md#bearing-away-slowly)."""
    from tools.irons_trials import trial
    times = {rudder: [trial(wind, sea_state, seed, 0.5, 30.0, 400.0, surge=1.0,
                            rudder_ahead_deg=rudder) for seed in (1, 2, 3)]
             for rudder in (26.5, 35.0)}
    assert all(t is not None for ts in times.values() for t in ts), times
    assert sum(times[35.0]) <= 0.6 * sum(times[26.5]), times
