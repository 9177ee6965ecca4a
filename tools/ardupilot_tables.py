"""The comparison tables of docs/ardupilot.md (``python -m tools.ardupilot table``): campaign
rows of the project's controllers and of ArduPilot, as markdown."""
from __future__ import annotations

import math


def _stat(values, digits):
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not vals:
        return "-"
    mean = sum(vals) / len(vals)
    if len(vals) == 1:
        return f"{mean:.{digits}f}"
    sd = math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1))
    return f"{mean:.{digits}f} +- {sd:.{digits}f}"


def comparison_markdown(rows, order=("paper", "baseline", "ardupilot", "ardupilot-stock")):
    """Markdown tables of a campaign's rows (``tools.campaign.read_table(...).to_pylist()``):
    per scenario and controller, the mean +- standard deviation over the runs of the Eq. (53)
    metrics, travel time, tacks, gybes, maximum heel and real-time factor, then the cross-track
    RMS and maximum of every leg."""
    lines = []
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        srows = [r for r in rows if r["scenario"] == scenario]
        ctrls = [c for c in order if any(r["controller"] == c for r in srows)]
        ctrls += [c for c in dict.fromkeys(r["controller"] for r in srows) if c not in ctrls]
        seeds = sorted({int(r["seed"]) for r in srows})
        lines += [f"### {scenario} (seeds {', '.join(map(str, seeds))})", "",
                  "| controller | completed | travel time s | MAS m/s | MAR deg | MAI rudder / sail"
                  " deg | MTV rudder / sail deg | tacks | gybes | max heel deg | real-time factor |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for c in ctrls:
            cr = [r for r in srows if r["controller"] == c]
            col = lambda k: [r.get(k) for r in cr]  # noqa: E731
            done = sum(1 for r in cr if r.get("mission_complete"))
            lines.append(
                f"| {c} | {done}/{len(cr)} | {_stat(col('travel_time_s'), 1)} | "
                f"{_stat(col('MAS'), 3)} | {_stat(col('MAR'), 2)} | "
                f"{_stat(col('MAI_rudder'), 2)} / {_stat(col('MAI_sail'), 1)} | "
                f"{_stat(col('MTV_rudder'), 2)} / {_stat(col('MTV_sail'), 2)} | "
                f"{_stat(col('tacks'), 1)} | {_stat(col('gybes'), 1)} | "
                f"{_stat(col('max_heel_deg'), 1)} | {_stat(col('real_time_factor'), 0)} |")
        n_legs = max(int(r.get("n_waypoints") or 2) - 1 for r in srows)
        head = " | ".join(f"leg {i}->{i + 1} ({srows[0].get(f'leg{i}_zone') or '-'}) xte RMS / max m"
                          for i in range(n_legs))
        lines += ["", f"| controller | {head} |", "| --- |" + " --- |" * n_legs]
        for c in ctrls:
            cr = [r for r in srows if r["controller"] == c]
            cells = [f"{_stat([r.get(f'leg{i}_xte_rms_m') for r in cr], 2)} / "
                     f"{_stat([r.get(f'leg{i}_max_abs_xte_m') for r in cr], 1)}"
                     for i in range(n_legs)]
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
