"""Paper-style figures of a run: ``python -m tools.plot runs/rect.json [--out DIR]``.

Reads the summary JSON written by ``tools.run`` and the time-series CSV next to it, and writes PNGs
like the paper's Figs. 6-9 and 12-16:

- ``trajectory.png``: the path sailed, the waypoints, the reference path and a wind arrow (Figs. 6, 12);
- ``speed.png``: surge speed u against the set speed u_d* (Figs. 8, 14);
- ``heading.png``: heading psi against the desired heading psi_d, and the cross-track error (Fig. 15);
- ``heel.png``: heel phi (Figs. 8, 14);
- ``inputs.png``: commanded and actual rudder and sail angles (Figs. 7, 13);
- ``adaptive.png``: the adaptive parameters lambda_gu, lambda_gr (Figs. 9, 16).

``--compare OTHER.json`` adds ``compare.png``: the sheet command, the heel, the surge speed and the
rudder command of both runs on one time axis (``--window T0 T1`` s to zoom in), e.g. one scenario
sailed with two parameter sets.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys

import numpy as np


def load_run(json_path):
    """Return (summary dict, dict of numpy columns) for a run JSON written by tools.run."""
    with open(json_path, encoding="utf-8") as fh:
        summary = json.load(fh)
    csv_path = os.path.join(os.path.dirname(os.path.abspath(json_path)),
                            summary.get("timeseries") or
                            os.path.splitext(os.path.basename(json_path))[0] + ".csv")
    with open(csv_path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    cols = {}
    for j, name in enumerate(header):
        vals = [r[j] for r in body]
        try:
            cols[name] = np.array([float(v) for v in vals])
        except ValueError:
            cols[name] = np.array(vals)
    return summary, cols


def _wrap_deg(a):
    return (np.degrees(a) + 180.0) % 360.0 - 180.0


def _pyplot():
    """matplotlib's pyplot on the file-only backend (imported only when figures are drawn)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _figure_dir(json_path, out_dir):
    """The output folder (default: <run>_figures next to the run), created."""
    out_dir = out_dir or os.path.splitext(os.path.abspath(json_path))[0] + "_figures"
    os.makedirs(out_dir, exist_ok=True)
    return out_dir


def make_figures(json_path, out_dir=None, scenario_path=None):
    """Write the PNG figures of a run; return the list of files written."""
    plt = _pyplot()
    summary, c = load_run(json_path)
    out_dir = _figure_dir(json_path, out_dir)
    t = c["t"]
    title = f"{summary['scenario']} - {summary['controller']} controller"
    files = []

    def save(fig, name):
        path = os.path.join(out_dir, name)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)

    # Trajectory (x north up, y east right, as the paper plots y horizontally).
    fig, ax = plt.subplots(figsize=(7, 6))
    wps = [leg["from_ne"] for leg in summary["legs"]]
    if summary["legs"]:
        wps.append(summary["legs"][-1]["to_ne"])
    if wps:
        w = np.array(wps)
        ax.plot(w[:, 1], w[:, 0], "g-", lw=1.5, label="reference path")
        ax.plot(w[:, 1], w[:, 0], "ks", ms=6, label="waypoints")
        for i, (n, e) in enumerate(wps):
            ax.annotate(f"W{i + 1}", (e, n), textcoords="offset points", xytext=(5, 5))
    ax.plot(c["east"], c["north"], "r-", lw=1.2, label="boat")
    wind_from = math.atan2(np.mean(np.sin(c["wind_from"])), np.mean(np.cos(c["wind_from"])))  # circular mean
    span = max(np.ptp(c["north"]), np.ptp(c["east"]), 100.0)
    cx, cy = np.min(c["east"]) + 0.1 * span, np.max(c["north"]) - 0.1 * span
    # Arrow points where the wind blows TOWARD; label says where it comes from.
    ax.annotate("", xy=(cx - 0.12 * span * math.sin(wind_from), cy - 0.12 * span * math.cos(wind_from)),
                xytext=(cx, cy), arrowprops=dict(arrowstyle="->", color="b", lw=2))
    ax.text(cx, cy, f" wind from {math.degrees(wind_from) % 360:.0f} deg\n {np.mean(c['wind_speed']):.1f} m/s",
            color="b", fontsize=8, va="bottom")
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    save(fig, "trajectory.png")

    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, c["surge"], "r-", lw=1, label="u")
    ax.plot(t, c["set_speed"], "k--", lw=1, label="set speed u_d*")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("m/s")
    ax.legend(fontsize=8)
    ax.set_title(title + ": surge speed")
    save(fig, "speed.png")

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    a1.plot(t, _wrap_deg(c["heading"]), "r-", lw=1, label="psi")
    a1.plot(t, _wrap_deg(c["heading_ref"]), "b--", lw=1, label="psi_d")
    a1.set_ylabel("deg")
    a1.legend(fontsize=8)
    a2.plot(t, c["xte_true"], "r-", lw=1, label="cross-track error y_e (true)")
    a2.set_ylabel("m")
    a2.set_xlabel("t (s)")
    a2.legend(fontsize=8)
    a1.set_title(title + ": heading and cross-track error")
    save(fig, "heading.png")

    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, np.degrees(c["heel"]), "r-", lw=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("heel phi (deg)")
    ax.set_title(title + ": heel")
    save(fig, "heel.png")

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    a1.plot(t, np.degrees(c["rudder_cmd"]), "r-", lw=1, label="delta_r command")
    a1.plot(t, np.degrees(c["rudder"]), "g--", lw=1, label="delta_ra actual")
    a1.set_ylabel("rudder (deg)")
    a1.legend(fontsize=8)
    a2.plot(t, np.degrees(c["sail_angle_cmd"]), "r-", lw=1, label="delta_s command")
    a2.plot(t, np.degrees(c["sail_angle"]), "g--", lw=1, label="delta_sa actual (boom)")
    a2.plot(t, np.degrees(c["sheet"]), "c:", lw=1, label="sheet (max sail angle)")
    a2.set_ylabel("sail (deg)")
    a2.set_xlabel("t (s)")
    a2.legend(fontsize=8)
    a1.set_title(title + ": control inputs")
    save(fig, "inputs.png")

    if np.isfinite(c["lambda_gu"]).any():
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        a1.plot(t, c["lambda_gu"], "r-", lw=1)
        a1.set_ylabel("lambda_gu")
        a2.plot(t, c["lambda_gr"], "b-", lw=1)
        a2.set_ylabel("lambda_gr")
        a2.set_xlabel("t (s)")
        a1.set_title(title + ": adaptive parameters")
        save(fig, "adaptive.png")
    return files


def compare_figure(json_path, other_path, out_dir=None, window=None):
    """Write ``compare.png``: sheet command, heel, surge and rudder command of two runs, over
    ``window`` (t0, t1) s or the whole of both; return its path."""
    plt = _pyplot()
    runs = [(os.path.splitext(os.path.basename(path))[0],) + load_run(path)
            for path in (json_path, other_path)]
    out_dir = _figure_dir(json_path, out_dir)
    panels = (("sheet_cmd", "sheet command (deg)", True), ("heel", "heel (deg)", True),
              ("surge", "surge u (m/s)", False), ("rudder_cmd", "rudder command (deg)", True))
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 8), sharex=True)
    for (label, summary, c), style in zip(runs, ("b-", "r-")):
        t = c["t"]
        keep = np.ones(len(t), bool) if window is None else (t >= window[0]) & (t <= window[1])
        for ax, (column, ylabel, degrees) in zip(axes, panels):
            values = c[column][keep]
            ax.plot(t[keep], np.degrees(values) if degrees else values, style, lw=0.9,
                    label=label)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"{runs[0][1]['scenario']}: {runs[0][0]} (blue) and {runs[1][0]} (red)")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    path = os.path.join(out_dir, "compare.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tools.plot", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", help="run summary JSON written by `python -m tools.run ... --json`")
    ap.add_argument("--out", default=None, help="output folder (default: <run>_figures)")
    ap.add_argument("--compare", metavar="OTHER", default=None,
                    help="a second run JSON: also write compare.png (sheet, heel, speed, rudder)")
    ap.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"), default=None,
                    help="time window of compare.png, s (default: the whole runs)")
    args = ap.parse_args(argv)
    if args.window is not None and not args.window[0] < args.window[1]:
        ap.error(f"--window needs T0 < T1, got {args.window[0]:g} {args.window[1]:g}")
    if args.window is not None and args.compare is None:
        ap.error("--window applies to --compare's figure: give --compare OTHER.json too")
    try:
        files = make_figures(args.run, args.out)
        if args.compare is not None:
            files.append(compare_figure(args.run, args.compare, args.out, args.window))
    except (OSError, KeyError, ValueError) as exc:
        ap.exit(2, f"error: cannot plot {args.run}: {exc}\n")
    for f in files:
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
