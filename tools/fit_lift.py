"""Refit the paper's lift-coefficient model (6) to the plant's own sail and rudder tables.

paper-notes note 6 / paper Remark 1: the controller inverts

    C_SL(alpha_s) = a_i alpha_s + b_i       (three linear pieces, Eq. 6)
    C_RL(delta_r) = eps1 sin(-eps2 delta_r) (Eq. 6)

The paper's values (52) were fitted to another data set (their fit peaks at C_L = 1.0 near 24 deg,
while this plant's sail table peaks at 1.3 at 35 deg), so this tool fits both to the tables that
``sitl`` actually simulates and writes the result to ``autopilot/lift_fit.yaml``, with the paper's
(52) values kept beside them for reference. It also tabulates the sail trim of maximum drive that
the paper controller uses below the set speed (paper-notes note 7).

What is fitted
--------------
* Sail, C_SL: a continuous three-piece linear function of the attack angle alpha_s on [0, 90] deg
  (least squares on the PCHIP curve the plant interpolates, sampled every 0.5 deg; the two
  breakpoints are searched on a 0.5 deg grid). The fit is given for alpha_s >= 0; the other tack is
  its mirror image C_SL(-alpha) = -C_SL(alpha) (the table is odd). Continuity makes the inverse on
  the rising (pre-stall) branch unique and continuous.
* Rudder, C_RL: eps1 sin(eps2 alpha_r) least squares against the rudder lift table over the rudder's
  physical range |alpha_r| <= ``--rudder-range-deg`` (35 deg). With the plant's convention
  alpha_r = alpha_ar - delta_r and the wake assumption alpha_ar = 0 of the paper (beta_wr = 0),
  C_RL(delta_r) = C_L(-delta_r) = eps1 sin(-eps2 delta_r): the form of (6) with eps1, eps2 > 0.
  The plant's yaw moment is M_zr = -F_yr |x_r| (X&J eq. 25), so a positive rudder angle gives a
  positive (starboard) yaw moment  -g_r C_RL(delta_r) = g_r eps1 sin(eps2 delta_r); the paper's
  (4) drops that minus and its (41) drops the minus of the inverse, and the two cancel
  (paper-notes note 5). The tool checks the sign on the plant itself and prints it.
* Maximum-drive trim: for every apparent wind angle |alpha_aw| on a 2 deg grid, the boom angle
  delta_s in [0, min(|alpha_aw|, sheet_max)] that maximises the drive force along the boat's x axis,
  F_xs / (q A_s) = C_L(alpha_s) sin|alpha_aw| - C_D(alpha_s) cos|alpha_aw|, alpha_s = |alpha_aw| -
  delta_s (X&J eqs. 21, 23), from the plant's sail table. Where no boom angle gives positive drive
  (head to wind), the sail is sheeted to the centre line (delta_s = 0). The optimal boom angle is
  smoothed over +-10 deg of apparent wind angle so that the trim has no jumps (see
  :func:`max_drive_table`).

Usage
-----
    python -m tools.fit_lift                 # fit, print, write autopilot/lift_fit.yaml
    python -m tools.fit_lift --no-write      # fit and print only
    python -m tools.fit_lift --boat FILE --output FILE --sheet-max-deg 90 --rudder-range-deg 35
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from sitl.boat import load_boat
from sitl.plant import YachtPlant
from sitl.tables import FoilTable
from sitl.types import EnvSample

DEFAULT_OUTPUT = Path(__file__).resolve().parent.parent / "autopilot" / "lift_fit.yaml"
"""Where the fit is written by default (read by ``autopilot.controller.LiftFit.packaged``)."""

# Paper Eq. (52), kept for reference (their sail pieces come without breakpoints).
PAPER_SAIL_A = (2.097, -0.746, -1.744)    # 1/rad
PAPER_SAIL_B = (0.116, -1.759, 1.752)     # -
PAPER_EPS1 = 1.191                        # -
PAPER_EPS2 = 3.678                        # -

SAIL_FIT_RANGE_DEG = (0.0, 90.0)          # attack angles the sail is ever trimmed to
SAIL_FIT_STEP_DEG = 0.5                   # sampling of the PCHIP curve, and breakpoint grid
MAX_DRIVE_STEP_DEG = 2.0                  # grid of the maximum-drive table in |alpha_aw|
MAX_DRIVE_SEARCH_STEP_DEG = 0.1           # boom-angle search step
MAX_DRIVE_SMOOTH_DEG = 10.0               # half-width of the moving average of the optimal boom


def fit_sail(table: FoilTable) -> dict:
    """Continuous three-piece linear least-squares fit of C_SL(alpha_s), alpha_s in [0, 90] deg.

    Parameters
    ----------
    table : sitl.tables.FoilTable
        The plant's sail table.

    Returns
    -------
    dict
        ``breakpoints`` (rad, 4 values: 0, k1, k2, 90 deg), ``a`` (1/rad), ``b`` (-), ``rms`` and
        ``max_error`` (in C_L) of the fit against the sampled curve.
    """
    lo, hi = (math.radians(x) for x in SAIL_FIT_RANGE_DEG)
    alpha = np.radians(np.arange(SAIL_FIT_RANGE_DEG[0], SAIL_FIT_RANGE_DEG[1] + 1e-9,
                                 SAIL_FIT_STEP_DEG))
    lift, _ = table.direct(alpha)
    best = None
    knots = np.radians(np.arange(5.0, 85.0 + 1e-9, SAIL_FIT_STEP_DEG))
    for i, k1 in enumerate(knots):
        for k2 in knots[i + 4:]:   # pieces at least 2 deg long
            # Hinge basis: continuous piecewise linear with knots k1, k2.
            basis = np.column_stack([np.ones_like(alpha), alpha,
                                     np.maximum(alpha - k1, 0.0), np.maximum(alpha - k2, 0.0)])
            coef, *_ = np.linalg.lstsq(basis, lift, rcond=None)
            residual = basis @ coef - lift
            sse = float(residual @ residual)
            if best is None or sse < best[0]:
                best = (sse, float(k1), float(k2), coef, residual)
    _, k1, k2, coef, residual = best
    c0, c1, c2, c3 = (float(c) for c in coef)
    slopes = (c1, c1 + c2, c1 + c2 + c3)
    intercepts = (c0, c0 - c2 * k1, c0 - c2 * k1 - c3 * k2)
    return {
        "breakpoints": (lo, k1, k2, hi),
        "a": slopes,
        "b": intercepts,
        "rms": float(math.sqrt(np.mean(residual ** 2))),
        "max_error": float(np.max(np.abs(residual))),
    }


def fit_rudder(table: FoilTable, range_deg: float) -> dict:
    """Least-squares fit of C_L(alpha_r) = eps1 sin(eps2 alpha_r) on |alpha_r| <= range_deg.

    Parameters
    ----------
    table : sitl.tables.FoilTable
        The plant's rudder table.
    range_deg : float
        Fit range, deg (the rudder's physical limit).

    Returns
    -------
    dict
        ``eps1``, ``eps2`` (positive), ``rms``, ``max_error``.
    """
    from scipy.optimize import least_squares

    alpha = np.radians(np.arange(0.0, range_deg + 1e-9, 0.25))
    lift, _ = table.direct(alpha)

    def residual(x):
        return x[0] * np.sin(x[1] * alpha) - lift

    solution = least_squares(residual, x0=[PAPER_EPS1, PAPER_EPS2], bounds=([0.1, 0.5], [5.0, 20.0]))
    eps1, eps2 = (float(x) for x in solution.x)
    error = residual(solution.x)
    return {"eps1": eps1, "eps2": eps2, "rms": float(math.sqrt(np.mean(error ** 2))),
            "max_error": float(np.max(np.abs(error)))}


def max_drive_table(table: FoilTable, sheet_max: float) -> dict:
    """Boom angle and attack angle of maximum drive along x, per apparent wind angle.

    The exact optimum jumps between branches downwind (the lift peak near 35 deg attack, and
    drag-dominated attack angles of 60-115 deg, whose drive differs by 1-2 %), which would make the
    trim command jump by 15-20 deg for a one-degree wind shift. The boom angle of the optimum is
    therefore smoothed by a centred moving average over +-``MAX_DRIVE_SMOOTH_DEG`` of apparent wind
    angle (clipped to the physical range); the drive lost against the exact optimum is returned
    (at most about 5 % near 122 deg on the X&J table, under 1 % for |awa| < 110 deg).

    Parameters
    ----------
    table : sitl.tables.FoilTable
        The plant's sail table.
    sheet_max : float
        Largest boom angle the sheet allows, rad.

    Returns
    -------
    dict
        ``awa`` (|alpha_aw| grid, rad, 0..pi), ``attack`` (alpha_s of the smoothed trim, rad),
        ``boom`` (delta_s, rad), ``drive`` (C_L sin - C_D cos at that trim, -), ``optimum_boom``
        (rad) and ``optimum_drive`` (-) of the exact optimum.
    """
    awa_grid = np.radians(np.arange(0.0, 180.0 + 1e-9, MAX_DRIVE_STEP_DEG))
    optimum_boom, optimum_drive = [], []
    for awa in awa_grid:
        top = min(awa, sheet_max)
        booms = np.linspace(0.0, top, max(2, int(math.degrees(top) / MAX_DRIVE_SEARCH_STEP_DEG) + 1))
        lift, drag = table.direct(awa - booms)
        force = lift * math.sin(awa) - drag * math.cos(awa)
        best = int(np.argmax(force))
        if force[best] <= 0.0:
            best = 0  # no boom angle drives the boat (head to wind): sheet to the centre line
        optimum_boom.append(float(booms[best]))
        optimum_drive.append(float(force[best]))
    half = int(round(MAX_DRIVE_SMOOTH_DEG / MAX_DRIVE_STEP_DEG))
    raw = np.asarray(optimum_boom)
    smooth = np.array([raw[max(0, i - half):i + half + 1].mean() for i in range(len(raw))])
    smooth = np.clip(smooth, 0.0, np.minimum(awa_grid, sheet_max))
    lift, drag = table.direct(awa_grid - smooth)
    drive = lift * np.sin(awa_grid) - drag * np.cos(awa_grid)
    return {"awa": [float(a) for a in awa_grid], "attack": [float(a) for a in awa_grid - smooth],
            "boom": [float(b) for b in smooth], "drive": [float(f) for f in drive],
            "optimum_boom": optimum_boom, "optimum_drive": optimum_drive}


def rudder_sign_check(plant: YachtPlant, rudder_deg: float = 5.0, speed: float = 4.0) -> dict:
    """Yaw moment of the plant's rudder at +rudder_deg, straight ahead in calm water.

    Returns
    -------
    dict
        ``moment`` (M_zr, N m), ``yaw_acceleration`` (r_dot, rad/s^2), ``gain`` g_r of Eq. (30) at
        that speed, and ``model_moment`` = -g_r C_RL(delta_r) with the table's lift (N m).
    """
    state = [0.0, 0.0, 0.0, 0.0, speed, 0.0, 0.0, 0.0]
    rudder = math.radians(rudder_deg)
    outputs = plant.outputs(state, 0.0, EnvSample(0.0, 0.0), rudder=rudder)
    derivative = plant.derivatives(state, rudder, 0.0, EnvSample(0.0, 0.0))
    b = plant.params
    gain = 0.5 * b.water_density * b.rudder_area * speed ** 2 * abs(b.rudder_x)   # Eq. (30)
    lift, _ = plant.rudder_table.coefficients(-rudder)       # C_RL(delta_r) = C_L(-delta_r)
    return {"moment": float(outputs.rudder_moment_z), "yaw_acceleration": float(derivative[7]),
            "gain": gain, "model_moment": -gain * lift}


def _fmt(values, digits=4) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values) + "]"


def drive_loss(drive: dict) -> tuple:
    """Largest relative drive loss of the smoothed trim against the optimum, and where (deg)."""
    worst, where = 0.0, 0.0
    for awa, got, best in zip(drive["awa"], drive["drive"], drive["optimum_drive"]):
        if best > 0.2 and (best - got) / best > worst:
            worst, where = (best - got) / best, math.degrees(awa)
    return worst, where


def render_yaml(sail: dict, rudder: dict, drive: dict, boat_file: str, sheet_max: float,
                rudder_range_deg: float, sign: dict) -> str:
    """The lift_fit.yaml document (hand-formatted so that it stays readable and commented)."""
    max_loss, max_loss_awa = drive_loss(drive)
    lines = [
        "# Lift-coefficient fits (paper Eq. 6) refitted to the plant's own tables (paper-notes note 6)",
        "# and the maximum-drive sail trim (note 7). GENERATED by `python -m tools.fit_lift`; do not",
        "# edit by hand, rerun the tool when the boat's tables change.",
        f"# boat file: {boat_file}",
        "",
        "sail:",
        "  # C_SL(alpha_s) = a_i alpha_s + b_i on breakpoints[i] <= alpha_s <= breakpoints[i+1]",
        "  # (alpha_s >= 0; the other tack is the mirror image, C_SL(-alpha) = -C_SL(alpha)).",
        f"  breakpoints_deg: {_fmt([math.degrees(x) for x in sail['breakpoints']], 6)}",
        f"  a: {_fmt(sail['a'], 8)}          # 1/rad",
        f"  b: {_fmt(sail['b'], 8)}          # -",
        f"  rms_error: {sail['rms']:.4f}        # in C_L, against the plant's PCHIP curve on 0..90 deg",
        f"  max_error: {sail['max_error']:.4f}",
        "  paper_52:                # the paper's values, for reference only (no breakpoints given)",
        f"    a: {_fmt(PAPER_SAIL_A, 3)}",
        f"    b: {_fmt(PAPER_SAIL_B, 3)}",
        "",
        "rudder:",
        "  # C_RL(delta_r) = eps1 sin(-eps2 delta_r); yaw moment = -g_r C_RL = g_r eps1 sin(eps2 delta_r)",
        f"  eps1: {rudder['eps1']:.8f}",
        f"  eps2: {rudder['eps2']:.8f}",
        f"  fit_range_deg: {rudder_range_deg:g}",
        f"  rms_error: {rudder['rms']:.4f}",
        f"  max_error: {rudder['max_error']:.4f}",
        f"  # plant sign check at +5 deg, 4 m/s: M_zr = {sign['moment']:.1f} N m "
        f"(-g_r C_RL = {sign['model_moment']:.1f} N m), r_dot = {sign['yaw_acceleration']:.4f} rad/s^2",
        "  paper_52:",
        f"    eps1: {PAPER_EPS1}",
        f"    eps2: {PAPER_EPS2}",
        "",
        "max_drive:",
        "  # Per |apparent wind angle|: attack angle alpha_s and boom angle delta_s = |awa| - alpha_s",
        "  # of maximum drive C_L(alpha_s) sin|awa| - C_D(alpha_s) cos|awa| (X&J eq. 23), the optimal",
        f"  # boom angle smoothed over +-{MAX_DRIVE_SMOOTH_DEG:g} deg of awa (largest drive loss "
        f"{100.0 * max_loss:.1f} % at {max_loss_awa:.0f} deg).",
        f"  sheet_max_deg: {math.degrees(sheet_max):g}",
        f"  awa_deg: {_fmt([math.degrees(x) for x in drive['awa']], 1)}",
        f"  attack_deg: {_fmt([math.degrees(x) for x in drive['attack']], 2)}",
        f"  boom_deg: {_fmt([math.degrees(x) for x in drive['boom']], 2)}",
        f"  drive_coefficient: {_fmt(drive['drive'], 4)}",
        "  # exact (unsmoothed) optimum, for reference:",
        f"  optimum_boom_deg: {_fmt([math.degrees(x) for x in drive['optimum_boom']], 2)}",
        f"  optimum_drive_coefficient: {_fmt(drive['optimum_drive'], 4)}",
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tools.fit_lift",
        description="Fit the paper's lift model (6) to the plant's sail and rudder tables, "
                    "tabulate the maximum-drive sail trim, and write autopilot/lift_fit.yaml.")
    parser.add_argument("--boat", default=None, help="boat YAML file (default sitl/boats/xj12.yaml)")
    parser.add_argument("--output", default=str(DEFAULT_OUTPUT),
                        help="where to write the fit (default autopilot/lift_fit.yaml)")
    parser.add_argument("--no-write", action="store_true", help="print only, write nothing")
    parser.add_argument("--sheet-max-deg", type=float, default=90.0,
                        help="largest boom angle the sheet allows, deg (default 90)")
    parser.add_argument("--rudder-range-deg", type=float, default=35.0,
                        help="rudder fit range = physical rudder limit, deg (default 35)")
    args = parser.parse_args(argv)

    boat = load_boat(args.boat)
    plant = YachtPlant(boat)
    sail = fit_sail(plant.sail_table)
    rudder = fit_rudder(plant.rudder_table, args.rudder_range_deg)
    sheet_max = math.radians(args.sheet_max_deg)
    drive = max_drive_table(plant.sail_table, sheet_max)
    sign = rudder_sign_check(plant)

    print("Sail C_SL(alpha_s) = a_i alpha_s + b_i (alpha_s in rad):")
    for i in range(3):
        lo, hi = sail["breakpoints"][i], sail["breakpoints"][i + 1]
        print(f"  piece {i + 1}: {math.degrees(lo):5.1f}..{math.degrees(hi):5.1f} deg  "
              f"a = {sail['a'][i]:+.4f}  b = {sail['b'][i]:+.4f}   "
              f"(paper: a = {PAPER_SAIL_A[i]:+.3f}, b = {PAPER_SAIL_B[i]:+.3f})")
    print(f"  rms error {sail['rms']:.4f}, max error {sail['max_error']:.4f} (C_L)")
    print(f"Rudder C_RL = eps1 sin(-eps2 delta_r): eps1 = {rudder['eps1']:.4f}, "
          f"eps2 = {rudder['eps2']:.4f} (paper 1.191, 3.678); rms {rudder['rms']:.4f}, "
          f"max {rudder['max_error']:.4f} over +-{args.rudder_range_deg:g} deg")
    print(f"  inverse range |delta_r| <= pi/(2 eps2) = {math.degrees(math.pi / 2 / rudder['eps2']):.1f} deg")
    print(f"Rudder sign on the plant: +5 deg at 4 m/s gives M_zr = {sign['moment']:+.1f} N m, "
          f"r_dot = {sign['yaw_acceleration']:+.4f} rad/s^2 (> 0: turns to starboard); "
          f"-g_r C_RL = {sign['model_moment']:+.1f} N m")
    print("Maximum-drive trim (|awa| deg: attack deg, boom deg, drive coefficient):")
    for awa, attack, boom, force in zip(drive["awa"], drive["attack"], drive["boom"], drive["drive"]):
        if abs(math.degrees(awa) % 20.0) < 1e-6:
            print(f"  {math.degrees(awa):5.0f}: {math.degrees(attack):6.2f} {math.degrees(boom):6.2f} "
                  f"{force:+.3f}")
    loss, loss_awa = drive_loss(drive)
    print(f"  smoothed trim: largest drive loss {100.0 * loss:.1f} % (at |awa| = {loss_awa:.0f} deg)")
    if sign["moment"] <= 0.0:
        print("ERROR: a positive rudder angle does not give a positive yaw moment on this plant",
              file=sys.stderr)
        return 1
    if not args.no_write:
        text = render_yaml(sail, rudder, drive, args.boat or "sitl/boats/xj12.yaml", sheet_max,
                           args.rudder_range_deg, sign)
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
