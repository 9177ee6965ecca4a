"""Speed polar of the simulated yacht: steady boat speed against true wind angle.

For every true wind speed and true wind angle (TWA, the angle between the heading and the direction
the wind comes FROM), the plant (``sitl.plant.YachtPlant``) is sailed in steady wind, no waves, no
current, with the heading held by a proportional rudder law, and the sheet (maximum sail angle) is
searched for the highest steady boat speed: a coarse grid over [0, 90] deg, then successively halved
local grids around the best point. Each trial starts from the steady state of the previous one
(continuation), and a run stops as soon as the boat speed and heel have settled.

The boat sails on port tack (wind from port, the model's alpha_aw > 0); the plant is mirror
symmetric, so the starboard-tack polar is the same.

Outputs in ``--out`` (default ``runs/polar``): ``polar.csv`` (one row per wind speed and angle)
and ``polar.png`` (polar plot). The best beam-reach (TWA 90 deg) speed is printed for each wind
speed.

Example::

    python -m tools.polar --wind-speeds 6 8.5 10 --angles 30 180 5 --out runs/polar
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Sequence

from sitl.boat import load_boat
from sitl.plant import YachtPlant
from sitl.types import EnvSample


@dataclasses.dataclass(frozen=True)
class HeadingHold:
    """Proportional heading-hold rudder law of the tools: rudder = gain * wrap(ref - heading).

    Positive rudder turns the boat to starboard (heading increases), hence the sign.
    """

    gain: float = 1.0  # rad of rudder per rad of heading error, range (0, 5], default 1.0
    limit: float = math.radians(35.0)  # rudder saturation, rad, range (0, pi/2], default 35 deg

    def rudder(self, heading_ref: float, heading: float) -> float:
        """Rudder angle, rad, for a heading reference and the current heading (both rad)."""
        command = self.gain * math.remainder(heading_ref - heading, 2.0 * math.pi)
        return max(-self.limit, min(self.limit, command))


@dataclasses.dataclass(frozen=True)
class SettleSettings:
    """How a steady state is reached and recognised (one trial of the sheet search)."""

    dt: float = 0.05  # physics step, s, range (0, 0.2], default 0.05 (the simulator's)
    block_time: float = 5.0  # s between convergence checks, range [1, 20], default 5
    min_time: float = 10.0  # s simulated at least, range [0, max_time], default 10
    max_time: float = 150.0  # s simulated at most, range [20, 1000], default 150
    speed_tolerance: float = 2e-3  # m/s change of boat speed per block that counts as settled
    heel_tolerance: float = math.radians(0.05)  # rad change of heel per block counted as settled
    average_time: float = 60.0  # s: an unsettled run (limit cycle) reports its mean speed over the
    # last average_time seconds, range [block_time, max_time], default 60


@dataclasses.dataclass(frozen=True)
class SheetSearch:
    """Sheet search: a coarse grid, then local grids of halving step around the best point."""

    coarse_step_deg: float = 10.0  # deg, range [2, 45], default 10
    refinements: int = 3  # halvings of the step after the coarse grid, range [0, 6], default 3
    max_sheet_deg: float = 90.0  # deg, the sheet's physical range is [0, 90]
    heel_max_deg: float | None = None  # deg: only sheets whose steady |heel| is at most this
    # count (the fastest trim a heel limit such as SAIL_HEEL_MAX allows); None: no limit


@dataclasses.dataclass(frozen=True)
class SteadyResult:
    """A settled (or time-limited) state of the boat at one wind, angle and sheet."""

    state: list  # plant state at the end, [x, y, phi, psi, u, v, p, r]
    boat_speed: float  # speed through the water (= over ground: no current), m/s: the final
    # speed once settled; the mean over the last average_time seconds otherwise (limit cycle)
    rudder: float  # rad, last rudder angle of the heading hold
    settled: bool  # converged within the settle settings' tolerances
    sim_time: float  # simulated seconds


def wind_from_north(true_wind_speed: float) -> EnvSample:
    """Steady true wind FROM the north (the model's blows-toward angle pi), no waves or current."""
    return EnvSample(wind_speed=true_wind_speed, wind_toward=math.pi)


def settle(plant: YachtPlant, env: EnvSample, heading: float, sheet: float, start: Sequence[float],
           hold: HeadingHold, settings: SettleSettings) -> SteadyResult:
    """Sail at a fixed heading and sheet until speed and heel settle (or max_time elapses).

    Parameters
    ----------
    plant : YachtPlant
    env : EnvSample
        Steady environment.
    heading : float
        Heading reference, rad.
    sheet : float
        Maximum sail angle, rad.
    start : sequence of 8 float
        Initial plant state.
    hold : HeadingHold
        Rudder law.
    settings : SettleSettings

    Returns
    -------
    SteadyResult
    """
    step = plant.step
    dt = settings.dt
    block_steps = max(1, int(round(settings.block_time / dt)))
    max_blocks = max(1, int(math.ceil(settings.max_time / settings.block_time)))
    min_blocks = int(math.ceil(settings.min_time / settings.block_time))
    state = list(start)
    rudder = 0.0
    last_speed = math.hypot(state[4], state[5])
    last_heel = state[2]
    block_means: list[float] = []
    settled = False
    blocks = 0
    for blocks in range(1, max_blocks + 1):
        speed_sum = 0.0
        for _ in range(block_steps):
            rudder = hold.rudder(heading, state[3])
            state = step(state, rudder, sheet, env, dt)
            speed_sum += math.hypot(state[4], state[5])
        block_means.append(speed_sum / block_steps)
        speed = math.hypot(state[4], state[5])
        if (blocks >= min_blocks and abs(speed - last_speed) < settings.speed_tolerance
                and abs(state[2] - last_heel) < settings.heel_tolerance):
            settled = True
            break
        last_speed, last_heel = speed, state[2]
    if settled:
        boat_speed = speed
    else:
        averaged = block_means[-max(1, int(round(settings.average_time / settings.block_time))):]
        boat_speed = sum(averaged) / len(averaged)
    return SteadyResult(state=state, boat_speed=boat_speed, rudder=rudder,
                        settled=settled, sim_time=blocks * block_steps * dt)


def best_sheet(plant: YachtPlant, env: EnvSample, heading: float, start: Sequence[float],
               hold: HeadingHold, settings: SettleSettings,
               search: SheetSearch) -> tuple[float, SteadyResult, int]:
    """Sheet giving the highest steady boat speed at one heading.

    Returns
    -------
    (sheet, result, trials) : (float rad, SteadyResult, int)
        Best sheet, its steady state, and the number of settle runs spent.
    """
    results: dict[float, SteadyResult] = {}
    current = list(start)

    def trial(sheet_deg: float) -> SteadyResult:
        nonlocal current
        key = round(sheet_deg, 6)
        if key not in results:
            results[key] = settle(plant, env, heading, math.radians(key), current, hold, settings)
            current = results[key].state
        return results[key]

    step_deg = search.coarse_step_deg
    grid = [0.0]
    while grid[-1] + step_deg < search.max_sheet_deg - 1e-9:
        grid.append(grid[-1] + step_deg)
    grid.append(search.max_sheet_deg)
    heel_max = math.inf if search.heel_max_deg is None else math.radians(search.heel_max_deg)

    def rank(key: float) -> tuple:
        # Within the heel limit first (fastest wins); beyond it, the least heel wins: easing
        # the sheet is the only way down to the limit.
        heel = abs(results[key].state[2])
        return (True, results[key].boat_speed) if heel <= heel_max else (False, -heel)

    for sheet_deg in grid:
        trial(sheet_deg)
    best = max(results, key=rank)
    for _ in range(search.refinements):
        step_deg /= 2.0
        current = results[best].state
        for candidate in (best - step_deg, best + step_deg):
            if 0.0 <= candidate <= search.max_sheet_deg:
                trial(candidate)
        best = max(results, key=rank)
    return math.radians(best), results[best], len(results)


@dataclasses.dataclass(frozen=True)
class PolarPoint:
    """One row of the polar."""

    true_wind_speed: float  # m/s
    true_wind_angle_deg: float  # deg, between the heading and the wind's FROM direction
    sheet_deg: float  # best sheet, deg
    boat_speed: float  # m/s
    surge: float  # m/s
    sway: float  # m/s
    heel_deg: float  # deg
    leeway_deg: float  # deg, atan2(v cos(phi), u)
    rudder_deg: float  # deg, steady heading-hold rudder
    apparent_wind_speed: float  # m/s
    apparent_wind_angle_deg: float  # deg, alpha_aw (model convention, > 0 = wind from port)
    vmg: float  # m/s, boat speed * cos(TWA): + toward the wind
    settled: bool
    trials: int


def compute_polar(wind_speeds: Sequence[float], angles_deg: Sequence[float], plant: YachtPlant,
                  hold: HeadingHold = HeadingHold(), settings: SettleSettings = SettleSettings(),
                  search: SheetSearch = SheetSearch(), progress=None,
                  initial_surge: float = 3.0) -> list[PolarPoint]:
    """Best-sheet steady speeds for every wind speed and true wind angle.

    Parameters
    ----------
    wind_speeds : sequence of float
        True wind speeds at sail height, m/s.
    angles_deg : sequence of float
        True wind angles, deg, in [0, 180].
    plant : YachtPlant
    hold, settings, search
        Rudder law, settling and sheet search settings.
    progress : callable, optional
        Called as ``progress(index, total, point)`` after each point.
    initial_surge : float, optional
        Surge speed the boat starts with at every angle, m/s (default 3).

    Returns
    -------
    list of PolarPoint
    """
    points = []
    total = len(wind_speeds) * len(angles_deg)
    index = 0
    for wind_speed in wind_speeds:
        env = wind_from_north(wind_speed)
        for angle_deg in angles_deg:
            heading = math.radians(angle_deg)  # wind from north: heading = TWA, port tack
            # Fresh start at every angle: continuing from the previous angle's state can leave
            # the boat in the slow, rudder-less drift of the no-go zone.
            start = [0.0, 0.0, 0.0, heading, initial_surge, 0.0, 0.0, 0.0]
            sheet, result, trials = best_sheet(plant, env, heading, start, hold, settings, search)
            state = result.state
            out = plant.outputs(state, sheet, env, rudder=result.rudder)
            point = PolarPoint(
                true_wind_speed=wind_speed, true_wind_angle_deg=angle_deg,
                sheet_deg=math.degrees(sheet), boat_speed=result.boat_speed, surge=state[4],
                sway=state[5], heel_deg=math.degrees(state[2]), leeway_deg=math.degrees(out.leeway),
                rudder_deg=math.degrees(result.rudder),
                apparent_wind_speed=out.apparent_wind_speed,
                apparent_wind_angle_deg=math.degrees(out.apparent_wind_angle),
                vmg=result.boat_speed * math.cos(heading), settled=result.settled, trials=trials)
            points.append(point)
            index += 1
            if progress is not None:
                progress(index, total, point)
    return points


def write_csv(points: Sequence[PolarPoint], path: Path) -> None:
    """Write the polar as CSV (one row per point; header = PolarPoint field names with units)."""
    columns = [
        ("true_wind_speed_mps", "true_wind_speed"), ("true_wind_angle_deg", "true_wind_angle_deg"),
        ("sheet_deg", "sheet_deg"), ("boat_speed_mps", "boat_speed"), ("surge_mps", "surge"),
        ("sway_mps", "sway"), ("heel_deg", "heel_deg"), ("leeway_deg", "leeway_deg"),
        ("rudder_deg", "rudder_deg"), ("apparent_wind_speed_mps", "apparent_wind_speed"),
        ("apparent_wind_angle_deg", "apparent_wind_angle_deg"), ("vmg_mps", "vmg"),
        ("settled", "settled"), ("trials", "trials"),
    ]
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow([name for name, _ in columns])
        for point in points:
            row = []
            for _, attribute in columns:
                value = getattr(point, attribute)
                row.append(f"{value:.4f}" if isinstance(value, float) else str(value))
            writer.writerow(row)


def write_autopilot_table(points: Sequence[PolarPoint], path: Path, command: str = "",
                          heel_max_deg: float | None = None) -> None:
    """Write the polar in the format of ``autopilot.polar.SpeedPolar`` (YAML): the wind-speed and
    angle axes and the boat speed on their grid, m/s."""
    wind_speeds = sorted({p.true_wind_speed for p in points})
    angles = sorted({p.true_wind_angle_deg for p in points})
    table = {(p.true_wind_speed, p.true_wind_angle_deg): p.boat_speed for p in points}
    lines = ["# Speed polar of the simulated yacht, read by autopilot.polar.SpeedPolar.",
             "# Generated by: python -m tools.polar " + command,
             "# Steady boat speed (m/s) with the best sheet"
             + ("" if heel_max_deg is None else f" (steady heel at most {heel_max_deg:g} deg)")
             + ", no waves, heading held; rows are true",
             "# wind speeds (m/s), columns true wind angles (deg, off the direction the wind comes",
             "# FROM). On a real boat, replace it with the boat's measured polar.",
             "wind_speeds_mps: [" + ", ".join(f"{w:g}" for w in wind_speeds) + "]",
             "angles_deg: [" + ", ".join(f"{a:g}" for a in angles) + "]",
             "speed_mps:"]
    for w in wind_speeds:
        lines.append("  - [" + ", ".join(f"{table[(w, a)]:.3f}" for a in angles) + "]")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def plot_polar(points: Sequence[PolarPoint], path: Path) -> None:
    """Polar plot: boat speed (radius, m/s) against TWA (0 deg = wind from the top)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(6.5, 7.5))
    axes = figure.add_subplot(projection="polar")
    axes.set_theta_zero_location("N")
    axes.set_theta_direction(-1)
    axes.set_thetamin(0.0)
    axes.set_thetamax(180.0)
    for wind_speed in sorted({p.true_wind_speed for p in points}):
        row = [p for p in points if p.true_wind_speed == wind_speed]
        axes.plot([math.radians(p.true_wind_angle_deg) for p in row], [p.boat_speed for p in row],
                  marker="o", markersize=3, label=f"TWS {wind_speed:g} m/s")
    figure.suptitle("Xiao & Jouffroy 12 m yacht: steady boat speed (m/s) with the best sheet\n"
                    "against the true wind angle (deg), wind from the top", fontsize=10)
    figure.legend(loc="upper left", bbox_to_anchor=(0.02, 0.9), fontsize=8)
    figure.savefig(path, dpi=120)
    plt.close(figure)


def parse_overrides(items: Sequence[str]) -> dict:
    """``NAME=VALUE`` strings to a flat override dict (numbers, true/false, or text)."""
    overrides = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"--set expects NAME=VALUE, got {item!r}")
        name, text = item.split("=", 1)
        lowered = text.strip().lower()
        if lowered in ("true", "false"):
            overrides[name.strip()] = lowered == "true"
            continue
        try:
            overrides[name.strip()] = float(text)
        except ValueError:
            overrides[name.strip()] = text.strip()
    return overrides


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m tools.polar",
        description="Speed polar of the simulated yacht (steady speed vs true wind angle, best "
                    "sheet at each angle); writes polar.csv and polar.png.")
    parser.add_argument("--wind-speeds", type=float, nargs="+", default=None, metavar="MPS",
                        help="true wind speeds at sail height, m/s (default 6 8.5 10; "
                             "--quick: 8.5)")
    parser.add_argument("--angles", type=float, nargs=3, default=None,
                        metavar=("FIRST", "LAST", "STEP"),
                        help="true wind angles, deg (default 30 180 5; --quick: 30 180 30)")
    parser.add_argument("--out", type=Path, default=Path("runs/polar"),
                        help="output directory (default runs/polar)")
    parser.add_argument("--autopilot-table", type=Path, default=None, metavar="YAML",
                        help="also write the table the autopilot reads (autopilot/polar.yaml): "
                             "boat speed on the wind-speed x angle grid")
    parser.add_argument("--heel-max", type=float, default=None, metavar="DEG",
                        help="the best sheet among those whose steady heel is at most DEG (as a "
                             "heel limit such as SAIL_HEEL_MAX sails the boat); default: no limit")
    parser.add_argument("--quick", action="store_true",
                        help="few angles, one wind speed, coarse sheet search (a few seconds)")
    add_plant_arguments(parser)
    return parser


def add_plant_arguments(parser: argparse.ArgumentParser) -> None:
    """The plant options shared by the plant tools (polar, manoeuvres): boat file, parameter
    overrides, righting model, physics step."""
    parser.add_argument("--boat", type=Path, default=None, help="boat YAML (default xj12)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a boat parameter (repeatable), e.g. --set yaw_damping=50000")
    parser.add_argument("--restoring", choices=("ab", "gm"), default=None,
                        help="righting-moment model (default: the boat file's)")
    parser.add_argument("--dt", type=float, default=0.05, help="physics step, s (default 0.05)")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    wind_speeds = args.wind_speeds or ([8.5] if args.quick else [6.0, 8.5, 10.0])
    first, last, step = args.angles or ((30.0, 180.0, 30.0) if args.quick else (30.0, 180.0, 5.0))
    if step <= 0.0 or not 0.0 <= first <= last <= 180.0:
        raise SystemExit("--angles needs 0 <= FIRST <= LAST <= 180 and STEP > 0")
    count = int(math.floor((last - first) / step + 1e-9)) + 1
    angles = [first + i * step for i in range(count)]
    if args.quick:
        settings = SettleSettings(dt=args.dt, max_time=80.0)
        search = SheetSearch(coarse_step_deg=15.0, refinements=2)
    else:
        settings, search = SettleSettings(dt=args.dt), SheetSearch()
    if args.heel_max is not None:
        if not 0.0 < args.heel_max < 90.0:
            raise SystemExit("--heel-max needs 0 < DEG < 90")
        search = dataclasses.replace(search, heel_max_deg=args.heel_max)
    plant = YachtPlant(load_boat(args.boat, parse_overrides(args.set)), restoring=args.restoring)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()

    def progress(index, total, point):
        print(f"[{index:3d}/{total}] TWS {point.true_wind_speed:5.2f} m/s  TWA "
              f"{point.true_wind_angle_deg:5.1f} deg: sheet {point.sheet_deg:5.1f} deg  speed "
              f"{point.boat_speed:5.3f} m/s  heel {point.heel_deg:5.1f} deg"
              f"{'' if point.settled else '  (not settled)'}  "
              f"[{time.perf_counter() - started:5.1f} s]", flush=True)

    points = compute_polar(wind_speeds, angles, plant, settings=settings, search=search,
                           progress=progress)
    csv_path, png_path = args.out / "polar.csv", args.out / "polar.png"
    write_csv(points, csv_path)
    plot_polar(points, png_path)
    print(f"wrote {csv_path} and {png_path} in {time.perf_counter() - started:.1f} s")
    if args.autopilot_table is not None:
        write_autopilot_table(points, args.autopilot_table, " ".join(sys.argv[1:]),
                              heel_max_deg=args.heel_max)
        print(f"wrote {args.autopilot_table}")
    for point in points:
        if abs(point.true_wind_angle_deg - 90.0) < 1e-9:
            print(f"best beam-reach (TWA 90 deg) speed at TWS {point.true_wind_speed:g} m/s: "
                  f"{point.boat_speed:.3f} m/s (sheet {point.sheet_deg:.1f} deg, heel "
                  f"{point.heel_deg:.1f} deg)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
