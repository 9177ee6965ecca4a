"""The SITL's truth log: the true state at every frame boundary, one CSV row per frame, written by
the SITL process and by the ArduPilot JSON backend (the scoring in ``tools/run.py`` reads it)."""
from __future__ import annotations

import csv
import os

from sitl.environment import toward_to_from

TRUTH_COLUMNS = ("t", "north", "east", "heel", "heading", "surge", "sway", "roll_rate", "yaw_rate",
                 "rudder", "sheet", "sail_angle", "rudder_cmd", "sheet_cmd", "wind_speed",
                 "wind_from", "frame")


def open_truth_log(path):
    """``(file, csv writer)`` of a new truth CSV with its header row; ``(None, None)`` for no
    path."""
    if not path:
        return None, None
    os.makedirs(os.path.dirname(os.path.abspath(path)) or ".", exist_ok=True)
    fh = open(path, "w", newline="", encoding="utf-8")
    writer = csv.writer(fh)
    writer.writerow(TRUTH_COLUMNS)
    return fh, writer


def truth_row(sim, frame: int) -> list:
    """One row of the truth CSV (``TRUTH_COLUMNS``) at the simulation's current time (also
    written by the ArduPilot JSON backend, ``sitl/ardupilot_json.py``)."""
    s = sim.state
    return [f"{v:.9g}" for v in (
        sim.time_s, s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], sim.rudder.angle,
        sim.sail.angle, sim.apparent_wind.sail_angle, sim.rudder.command, sim.sail.command,
        sim.env.wind_speed, toward_to_from(sim.env.wind_toward))] + [frame]
