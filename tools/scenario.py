"""Scenario files (``missions/*.yaml``): load, validate, and export the mission as ``.waypoints``.

A scenario fixes everything a run needs: home position, waypoints in local metres (north, east)
about home, set speed, initial state, environment, sensors, simulation step and rate, the metrics
window. ``python -m tools.scenario export missions/paper_rectangle.yaml`` writes the QGC WPL 110
file next to it.
"""
from __future__ import annotations

import argparse
import os

from navlib.geodesy import ned_to_geodetic
from sitl.scenario import Scenario, ScenarioError, load_scenario  # noqa: F401  (re-exported)
from tools.waypoints import (MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_WAYPOINT,
                             MAV_FRAME_GLOBAL_RELATIVE_ALT, WaypointItem, write_waypoints)


def mission_waypoint_items(sc: Scenario) -> list[WaypointItem]:
    """The scenario's mission as items: home (item 0, ArduPilot style), speed, then waypoints."""
    items = [WaypointItem(0, 1, 0, MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0,
                          sc.home_lat_deg, sc.home_lon_deg, 0.0, 1),
             # DO_CHANGE_SPEED: param1 speed type 1 = ground speed, param2 = speed in m/s.
             WaypointItem(1, 0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_DO_CHANGE_SPEED,
                          1, sc.set_speed_mps, -1, 0, 0.0, 0.0, 0.0, 1)]
    for i, (n, e) in enumerate(sc.waypoints):
        lat, lon = ned_to_geodetic(n, e, sc.home_lat_deg, sc.home_lon_deg)
        # NAV_WAYPOINT: param1 hold time s, param2 acceptance radius m.
        items.append(WaypointItem(i + 2, 0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT,
                                  0, sc.acceptance_radius_m, 0, 0, lat, lon, 0.0, 1))
    return items


def export_waypoints(sc: Scenario, path=None) -> str:
    """Write the scenario's mission as a QGC WPL 110 file (default: next to the YAML)."""
    path = path or os.path.splitext(sc.path)[0] + ".waypoints"
    write_waypoints(path, mission_waypoint_items(sc))
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tools.scenario", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("export", help="write each scenario's mission as a .waypoints file")
    ex.add_argument("scenarios", nargs="+", help="scenario YAML files")
    chk = sub.add_parser("check", help="validate scenario files and print a summary")
    chk.add_argument("scenarios", nargs="+")
    args = ap.parse_args(argv)
    for p in args.scenarios:
        try:
            sc = load_scenario(p)
        except (OSError, ScenarioError) as exc:
            ap.exit(2, f"error: {exc}\n")
        if args.cmd == "export":
            print(f"{p} -> {export_waypoints(sc)}")
        else:
            print(f"{p}: {sc.name}: {len(sc.waypoints)} waypoints, set speed "
                  f"{sc.set_speed_mps} m/s, max {sc.max_time_s} s")


if __name__ == "__main__":
    main()
