"""Open-loop irons trials: how the simulated yacht gets out of irons for a fixed sheet.

The plant (``sitl.simulation.Simulation``, with its servos, gusts and waves) starts at rest (or
with ``--surge`` ahead) with its bow a few degrees off the wind, the sheet held at one setting and
the rudder hard over in the sense that turns the bow away from the wind for the way the boat is
actually moving (ahead: the usual sense, ``--rudder-ahead`` degrees; astern: reversed, the
servo's 35 degrees). That is the best any helm can do with that sheet. A trial ends when
the bow is 60 deg off the wind (out) or after ``--duration``. Printed per sheet setting: trials
out and their mean time. docs/seamanship.md#irons quotes these numbers.

Example::

    python -m tools.irons_trials --wind 4 --sea-state 3 --seeds 3 --sheets 90 20 0
    python -m tools.irons_trials --wind 6.5 --sea-state 5 --surge 1 --starts 0.5 --sheets 30 \
        --rudder-ahead 26.5
"""
from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Sequence

from sitl.simulation import Simulation

OUT_ANGLE = math.radians(60.0)     # bow this far off the wind: out of irons
RUDDER = math.radians(35.0)        # hard over (the servo's range)
HOME = (38.87, 121.53)             # any origin: the trial does not depend on it


def trial(wind_speed: float, sea_state: int, seed: int, start_off_deg: float, sheet_deg: float,
          duration: float, surge: float = 0.0,
          rudder_ahead_deg: float = math.degrees(RUDDER)) -> float | None:
    """Seconds until the bow is OUT_ANGLE off the wind, or None if not within ``duration``.

    Parameters
    ----------
    wind_speed : float
        True wind, m/s, from the north, gusts on.
    sea_state : int
        0: flat water.
    seed : int
        Environment seed.
    start_off_deg : float
        Initial heading, deg off the wind (> 0: clockwise); the bow is turned further that way.
    sheet_deg : float
        Sheet (maximum boom angle), deg, held for the whole trial.
    duration : float
        s.
    surge : float, optional
        Initial speed ahead, m/s (default 0: at rest).
    rudder_ahead_deg : float, optional
        Rudder angle while the boat moves ahead, deg (default 35, the servo's range; the paper
        controller's Eq. (41) stops at 26.5); going astern it is always 35.
    """
    env = {"wind": {"speed_mps": wind_speed, "from_deg": 0.0, "gusts": True},
           "waves": {"enabled": sea_state > 0, "sea_state": sea_state}}
    side = 1.0 if start_off_deg >= 0.0 else -1.0
    sim = Simulation([0.0, 0.0, 0.0, math.radians(start_off_deg), surge, 0.0, 0.0, 0.0],
                     *HOME, environment=env, seed=seed)
    sheet = math.radians(sheet_deg)
    ahead = math.radians(rudder_ahead_deg)
    for _ in range(int(round(duration / sim.dt))):
        state = sim.state
        if side * math.remainder(state[3], 2.0 * math.pi) > OUT_ANGLE:
            return sim.time_s
        # > 0 rudder turns the bow clockwise going ahead, the other way going astern.
        sim.command(side * (ahead if state[4] >= 0.0 else -RUDDER), sheet)
        sim.step()
    return None


def _trial(args):
    return trial(*args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m tools.irons_trials",
        description="Open-loop irons trials of the simulated yacht: from rest near head to wind, "
                    "with a fixed sheet and the best-sense hard-over rudder, how many trials get "
                    "the bow 60 deg off the wind and how fast.")
    parser.add_argument("--wind", type=float, default=4.0, help="true wind, m/s (default 4)")
    parser.add_argument("--sea-state", type=int, default=3, help="sea state, 0 = flat (default 3)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 1..N (default 3)")
    parser.add_argument("--sheets", type=float, nargs="+", default=[90.0, 20.0, 0.0],
                        metavar="DEG", help="sheet settings, deg (default 90 20 0)")
    parser.add_argument("--starts", type=float, nargs="+", default=[5.0, -15.0], metavar="DEG",
                        help="initial bow angles off the wind, deg (default 5 -15)")
    parser.add_argument("--duration", type=float, default=400.0, help="s per trial (default 400)")
    parser.add_argument("--surge", type=float, default=0.0,
                        help="initial speed ahead, m/s (default 0: from rest)")
    parser.add_argument("--rudder-ahead", type=float, default=35.0, metavar="DEG",
                        help="rudder angle going ahead, deg (default 35, the servo's range; "
                             "astern always 35)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.seeds < 1 or args.duration <= 0.0 or args.workers < 1:
        raise SystemExit("--seeds, --duration and --workers must be positive")
    if not 0.0 < args.rudder_ahead <= 35.0 or args.surge < 0.0:
        raise SystemExit("--rudder-ahead must be in (0, 35] deg and --surge at least 0")
    jobs = [(args.wind, args.sea_state, seed, start, sheet, args.duration, args.surge,
             args.rudder_ahead)
            for sheet in args.sheets for seed in range(1, args.seeds + 1) for start in args.starts]
    print(f"{len(jobs)} trials: wind {args.wind:g} m/s, sea state {args.sea_state}, "
          f"{args.surge:g} m/s ahead at the start, rudder {args.rudder_ahead:g} deg going ahead, "
          f"{args.duration:g} s each", flush=True)
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_trial, jobs))
    per_sheet = len(jobs) // len(args.sheets)
    for i, sheet in enumerate(args.sheets):
        chunk = results[i * per_sheet:(i + 1) * per_sheet]
        out = [t for t in chunk if t is not None]
        mean = f"{sum(out) / len(out):.0f} s" if out else "-"
        print(f"sheet {sheet:5.1f} deg: out {len(out)} of {len(chunk)}, mean time {mean}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
