"""The campaign report: maps and a Markdown summary drawn from the results table.

``make_report(DIR)`` reads ``DIR/runs/`` (or takes a ``pyarrow.Table``) and writes, in
``DIR/figures/``:

- ``success_<scenario>_<controller>.png``: polar maps, wind direction around (0 at the top,
  clockwise; the absolute FROM direction, or the true-wind angle to the reference leg), wind
  speed outward; one column per sea-state setting; rows: share of runs completed (green) /
  not (red), mean travel time of the completed runs, mean of the largest cross-track error;
- ``heatmaps_<scenario>_<controller>.png``: MAS (Eq. 53) and max heel over direction x speed;
- ``compare_<scenario>.png`` (two controllers or more): the success and cross-track maps side by
  side, one column per controller;

and ``DIR/report.md``: runs and success rate per controller and per scenario, the failed runs
with their inputs, the worst cases. Every cell of a map is the mean over the runs that share its
direction and speed (seeds, gusts, start states, parameter sets).
"""
from __future__ import annotations

import math
import os
import re

import numpy as np

STATUS_TEXT = {"completed": "completed", "incomplete": "not completed in max_time_s",
               "error": "error"}


def _slug(text):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text)).strip("_") or "x"


def _nanmean(values):
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return float(np.mean(vals)) if vals else math.nan


def _rows(table_or_dir):
    if isinstance(table_or_dir, (str, os.PathLike)):
        from tools.campaign.store import read_table
        table = read_table(table_or_dir)
    else:
        table = table_or_dir
    if not table.num_rows:
        raise ValueError("the campaign table is empty: no runs recorded yet")
    return table.to_pylist()


def _dir_label(rows):
    mode = rows[0].get("wind_dir_mode")
    if mode == "twa":
        return f"true-wind angle to leg {rows[0].get('wind_ref_leg', 0)}, deg"
    return "true wind from, deg"


def _cells(rows, value):
    """{(direction, speed): mean of value(row)} over the rows."""
    acc = {}
    for r in rows:
        acc.setdefault((r["wind_dir_deg"], r["wind_speed_mps"]), []).append(value(r))
    return {k: _nanmean(v) for k, v in acc.items()}


def _polar(ax, cells, dirs, speeds, cmap, vmin, vmax, title):
    import matplotlib.pyplot as plt

    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    speeds = sorted(speeds)
    dirs = sorted(dirs)
    width = 2 * math.pi / max(len(dirs), 1) if len(dirs) > 1 else 2 * math.pi
    if len(dirs) > 1:
        gaps = np.diff(np.radians(dirs + [dirs[0] + 360.0]))
        width = float(min(gaps))
    edges = [0.0]
    for i, s in enumerate(speeds):
        nxt = speeds[i + 1] if i + 1 < len(speeds) else s + (s - edges[-1] if i else max(s, 1.0))
        edges.append(0.5 * (s + nxt) if i + 1 < len(speeds) else nxt)
    norm = plt.Normalize(vmin, vmax)
    cm = plt.get_cmap(cmap)
    for (d, s), v in cells.items():
        i = speeds.index(s)
        colour = "#dddddd" if math.isnan(v) else cm(norm(v))
        ax.bar(math.radians(d), edges[i + 1] - edges[i], width=width * 0.96, bottom=edges[i],
               color=colour, edgecolor="white", linewidth=0.5)
    ax.set_rlim(0, edges[-1])
    ax.set_rticks(speeds)
    ax.set_yticklabels([f"{s:g}" for s in speeds], fontsize=7)
    ax.tick_params(axis="x", labelsize=7)
    ax.set_title(title, fontsize=9)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cm)
    return sm


def _range(values, default=(0.0, 1.0)):
    vals = [v for v in values if not math.isnan(v)]
    if not vals:
        return default
    lo, hi = min(vals), max(vals)
    return (lo, hi if hi > lo else lo + 1.0)


def _groups(rows, key):
    out = {}
    for r in rows:
        out.setdefault(r[key], []).append(r)
    return out


def _sea_label(value):
    return "sea state: scenario's" if value == "scenario" else (
        "sea state auto (from wind)" if value == "auto" else f"sea state {value}")


def _success(r):
    return 1.0 if r["status"] == "completed" else 0.0


def _travel(r):
    return r.get("travel_time_s") if r["status"] == "completed" else None


def _xte(r):
    return r.get("max_abs_xte_m") if r["status"] != "error" else None


def _criteria(r):
    """1 when the run meets every envelope criterion (``envelope_faults``), else 0."""
    return 0.0 if envelope_faults(r) else 1.0


def success_figure(rows, path, title):
    """Polar success / travel-time / cross-track maps of one scenario and controller."""
    import matplotlib.pyplot as plt

    seas = sorted(_groups(rows, "sea_state_spec"), key=str)
    dirs = sorted({r["wind_dir_deg"] for r in rows})
    speeds = sorted({r["wind_speed_mps"] for r in rows})
    maps = (("completed share", _success, "RdYlGn", (0.0, 1.0)),
            ("envelope criteria met", _criteria, "RdYlGn", (0.0, 1.0)),
            ("mean travel time, s (completed)", _travel, "viridis", None),
            ("mean max |xte|, m", _xte, "magma_r", None))
    fig, axes = plt.subplots(len(maps), len(seas), subplot_kw={"projection": "polar"},
                             figsize=(4.2 * len(seas) + 0.8, 15.0), squeeze=False)
    for j, sea in enumerate(seas):
        sub = [r for r in rows if r["sea_state_spec"] == sea]
        for i, (name, fn, cmap, rng) in enumerate(maps):
            cells = _cells(sub, fn)
            lo, hi = rng or _range(_cells(rows, fn).values())
            sm = _polar(axes[i][j], cells, dirs, speeds, cmap, lo, hi,
                        f"{name}\n{_sea_label(sea)}")
            fig.colorbar(sm, ax=axes[i][j], shrink=0.7, pad=0.1)
    fig.suptitle(f"{title}\naround: {_dir_label(rows)}; outward: true-wind speed, m/s",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def heatmap_figure(rows, path, title):
    """MAS and max heel over direction x speed, one column per sea-state setting."""
    import matplotlib.pyplot as plt

    seas = sorted(_groups(rows, "sea_state_spec"), key=str)
    dirs = sorted({r["wind_dir_deg"] for r in rows})
    speeds = sorted({r["wind_speed_mps"] for r in rows})
    maps = (("MAS, m/s", "MAS", "viridis"), ("max heel, deg", "max_heel_deg", "inferno"))
    fig, axes = plt.subplots(len(maps), len(seas), figsize=(0.45 * len(dirs) * len(seas) + 3,
                                                             2.0 + 0.45 * len(speeds) * 2 + 2),
                             squeeze=False)
    for i, (name, key, cmap) in enumerate(maps):
        allv = _cells(rows, lambda r: r.get(key) if r["status"] != "error" else None)
        lo, hi = _range(allv.values())
        for j, sea in enumerate(seas):
            sub = [r for r in rows if r["sea_state_spec"] == sea]
            cells = _cells(sub, lambda r: r.get(key) if r["status"] != "error" else None)
            grid = np.full((len(speeds), len(dirs)), np.nan)
            for (d, s), v in cells.items():
                grid[speeds.index(s), dirs.index(d)] = v
            ax = axes[i][j]
            im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap,
                           vmin=lo, vmax=hi)
            ax.set_xticks(range(len(dirs)))
            ax.set_xticklabels([f"{d:g}" for d in dirs], fontsize=7, rotation=90)
            ax.set_yticks(range(len(speeds)))
            ax.set_yticklabels([f"{s:g}" for s in speeds], fontsize=7)
            ax.set_xlabel(_dir_label(rows), fontsize=8)
            ax.set_ylabel("true-wind speed, m/s", fontsize=8)
            ax.set_title(f"{name}, {_sea_label(sea)}", fontsize=9)
            fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def compare_figure(rows, controllers, path, title):
    """Success and cross-track maps of every controller side by side (all sea states)."""
    import matplotlib.pyplot as plt

    dirs = sorted({r["wind_dir_deg"] for r in rows})
    speeds = sorted({r["wind_speed_mps"] for r in rows})
    maps = (("completed share", _success, "RdYlGn", (0.0, 1.0)),
            ("envelope criteria met", _criteria, "RdYlGn", (0.0, 1.0)),
            ("mean max |xte|, m", _xte, "magma_r", None))
    fig, axes = plt.subplots(len(maps), len(controllers), subplot_kw={"projection": "polar"},
                             figsize=(4.2 * len(controllers) + 0.8, 11.5), squeeze=False)
    for i, (name, fn, cmap, rng) in enumerate(maps):
        lo, hi = rng or _range(_cells(rows, fn).values())
        for j, c in enumerate(controllers):
            sub = [r for r in rows if r["controller"] == c]
            sm = _polar(axes[i][j], _cells(sub, fn), dirs, speeds, cmap, lo, hi, f"{c}: {name}")
            fig.colorbar(sm, ax=axes[i][j], shrink=0.7, pad=0.1)
    fig.suptitle(f"{title}\naround: {_dir_label(rows)}; outward: true-wind speed, m/s",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


# ------------------------------------------------------------------------------------------
def _fmt(v, nd=1):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.{nd}f}"
    return str(v)


def _inputs(r):
    over = r.get("overrides") or "{}"
    return (f"{r['scenario']} | {r['controller']} | {r['wind_speed_mps']:g} | "
            f"{r['wind_dir_deg']:g} ({r['wind_from_deg']:g}) | {r['sea_state']} | "
            f"{_fmt(r['gusts'])} | {r['start']} | {r['seed']} | "
            f"{'-' if over == '{}' else over.replace('|', '/')}")


INPUT_HEADER = ("scenario | controller | wind m/s | dir deg (from) | sea | gusts | start | seed | "
                "overrides")


def _rate(rows):
    n = len(rows)
    ok = sum(1 for r in rows if r["status"] == "completed")
    inc = sum(1 for r in rows if r["status"] == "incomplete")
    err = sum(1 for r in rows if r["status"] == "error")
    return n, ok, inc, err, (100.0 * ok / n if n else math.nan)


#: The envelope criteria (docs/seamanship.md): a tacking or gybing leg stays within its zigzag
#: distance + CORRIDOR_MARGIN_M of the line once joined; a crosswind leg's cross-track RMS is at
#: most CROSSWIND_RMS_M; no leg takes more than TIME_RATIO_MAX times its polar time.
CORRIDOR_MARGIN_M = 15.0
CROSSWIND_RMS_M = 3.0
TIME_RATIO_MAX = 2.0
#: A leg counts as sailed partly in a zone when the guidance held it there for more than this
#: share of the leg's time (a few seconds of zone change at its ends do not count).
ZONE_SHARE_MIN = 0.05


def envelope_faults(r):
    """The envelope criteria a run misses (empty: it passes): ``incomplete`` (or ``error``),
    ``corridor leg<i>``, ``rms leg<i>``, ``time leg<i>``."""
    if r["status"] != "completed":
        return [r["status"]]
    from autopilot.guidance import GuidanceParams
    overrides = {k[len("param.guidance."):]: v for k, v in r.items()
                 if k.startswith("param.guidance.") and v is not None}
    try:
        g = GuidanceParams.from_dict(overrides)
    except ValueError:
        g = GuidanceParams()
    faults = []
    for i in range(int(r.get("n_waypoints") or 1) - 1):
        zone = r.get(f"leg{i}_zone")
        if zone is None:
            continue
        xte = r.get(f"leg{i}_max_abs_xte_m")
        frac = {z: r.get(f"leg{i}_frac_{z}") or 0.0 for z in ("crosswind", "upwind", "downwind")}
        rms = r.get(f"leg{i}_xte_rms_crosswind_m", r.get(f"leg{i}_xte_rms_m"))
        if r.get(f"leg{i}_xte_rms_crosswind_m") is None and zone != "crosswind":
            rms = None                    # older tables: the leg RMS only for crosswind legs
        # A leg is judged by what the guidance sailed on it (the wind's direction wanders by
        # +-15 deg, so a leg near a cone edge may be sailed partly each way): the corridor over
        # the whole joined leg where any of it was zigzagged; the RMS over its crosswind part
        # where most of it was sailed along the line (on a mostly zigzagged leg the short
        # crosswind stretches are the approaches between boards, off the line by design).
        zigzag = frac["upwind"] + frac["downwind"]
        if zone in ("upwind", "downwind") or zigzag > ZONE_SHARE_MIN:
            tacking = frac["upwind"] >= frac["downwind"]
            limit = (g.tack_distance if tacking else g.gybe_distance) + CORRIDOR_MARGIN_M
            if xte is not None and not math.isnan(xte) and xte > limit:
                faults.append(f"corridor leg{i}")
        if zone == "crosswind" and rms is not None and not math.isnan(rms) \
                and rms > CROSSWIND_RMS_M:
            faults.append(f"rms leg{i}")
        ratio = r.get(f"leg{i}_time_ratio")
        if ratio is not None and not math.isnan(ratio) and ratio > TIME_RATIO_MAX:
            faults.append(f"time leg{i}")
    return faults


def envelope_section(rows):
    """Markdown lines: the envelope criteria per scenario and controller, and the runs that miss
    them with the criteria they miss."""
    lines = ["## Envelope criteria", "",
             f"Completed; tacking/gybing legs within d_c + {CORRIDOR_MARGIN_M:g} m once joined; "
             f"crosswind cross-track RMS <= {CROSSWIND_RMS_M:g} m; every leg within "
             f"{TIME_RATIO_MAX:g} x its polar time (docs/seamanship.md).", "",
             "| scenario | controller | runs | completed | corridor ok | crosswind RMS ok | "
             "time ok | all criteria |", "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    missing = []
    for (sc, c), sub in sorted(_groups_2(rows).items()):
        counts = {"completed": 0, "corridor": 0, "rms": 0, "time": 0, "all": 0}
        for r in sub:
            f = envelope_faults(r)
            if r["status"] == "completed":
                counts["completed"] += 1
                for k in ("corridor", "rms", "time"):
                    counts[k] += not any(x.startswith(k) for x in f)
            counts["all"] += not f
            if f:
                missing.append((r, f))
        lines.append(f"| {sc} | {c} | {len(sub)} | {counts['completed']} | {counts['corridor']} | "
                     f"{counts['rms']} | {counts['time']} | {counts['all']} "
                     f"({100.0 * counts['all'] / len(sub):.0f} %) |")
    lines += ["", f"### Runs missing a criterion ({len(missing)})", ""]
    if not missing:
        lines.append("None.")
    else:
        lines += [f"| run | {INPUT_HEADER} | misses |", "| --- |" + " --- |" * 9 + " --- |"]
        for r, f in missing:
            lines.append(f"| {r['run_id']} | {_inputs(r)} | {', '.join(f)} |")
    return lines + [""]


METRIC_COLUMNS = ("MAS", "MAR", "MAI_rudder", "MAI_sail", "MTV_rudder", "MTV_sail",
                  "travel_time_s")


def parameter_set_section(rows):
    """Markdown lines: for each scenario, controller and parameter set, the Eq. (53) metrics and
    the travel time over the seeds (and winds) of the campaign, mean +- standard deviation (an
    ablation table when the spec lists variants). Empty when every group has a single run."""
    groups = {}
    for r in rows:
        if r["status"] == "error":
            continue
        groups.setdefault((r["scenario"], r["controller"], r.get("overrides") or "{}"),
                          []).append(r)
    if all(len(g) < 2 for g in groups.values()):
        return []
    head = " | ".join(METRIC_COLUMNS)
    lines = ["## Per parameter set (mean +- sd over the runs)", "",
             f"| scenario | controller | overrides | runs | completed | {head} |",
             "| --- | --- | --- | ---: | ---: |" + " ---: |" * len(METRIC_COLUMNS)]
    for (sc, c, over), sub in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1],
                                                                      kv[1][0]["index"])):
        cells = []
        for k in METRIC_COLUMNS:
            v = [r[k] for r in sub if r.get(k) is not None and not math.isnan(r[k])]
            nd = 1 if k == "travel_time_s" else 3
            cells.append(f"{np.mean(v):.{nd}f} +- {np.std(v):.{nd}f}" if v else "-")
        done = sum(1 for r in sub if r["status"] == "completed")
        lines.append(f"| {sc} | {c} | `{over}` | {len(sub)} | {done} | " + " | ".join(cells) + " |")
    return lines + [""]


def markdown(rows, figures, title, max_failures=200, worst=10):
    lines = [f"# Campaign report: {title}", ""]
    n, ok, inc, err, pct = _rate(rows)
    lines += [f"{n} runs: {ok} completed, {inc} not completed within max_time_s, {err} "
              f"error(s) (raised or wall timeout). Directions: {_dir_label(rows)}.", ""]
    lines += ["## Success rate per controller", "",
              "| controller | runs | completed | not completed | errors | success rate |",
              "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for c, sub in _groups(rows, "controller").items():
        n, ok, inc, err, pct = _rate(sub)
        lines.append(f"| {c} | {n} | {ok} | {inc} | {err} | {pct:.1f} % |")
    lines += ["", "## Per scenario and controller", "",
              "| scenario | controller | runs | success rate | median travel time s | "
              "median max abs xte m | worst max abs xte m | median MAS m/s | worst max heel deg |",
              "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for (s, c), sub in sorted(_groups_2(rows).items()):
        n, ok, inc, err, pct = _rate(sub)
        tt = [r["travel_time_s"] for r in sub if r["status"] == "completed"]
        xs = [r["max_abs_xte_m"] for r in sub if r["status"] != "error"
              and r.get("max_abs_xte_m") is not None and not math.isnan(r["max_abs_xte_m"])]
        mas = [r["MAS"] for r in sub if r["status"] != "error" and r.get("MAS") is not None
               and not math.isnan(r["MAS"])]
        heel = [r["max_heel_deg"] for r in sub if r["status"] != "error"
                and r.get("max_heel_deg") is not None]
        med = lambda v: float(np.median(v)) if v else None  # noqa: E731
        lines.append(f"| {s} | {c} | {n} | {pct:.1f} % | {_fmt(med(tt))} | {_fmt(med(xs))} | "
                     f"{_fmt(max(xs) if xs else None)} | {_fmt(med(mas), 3)} | "
                     f"{_fmt(max(heel) if heel else None)} |")
    lines += [""] + envelope_section(rows) + parameter_set_section(rows)
    lines += ["## Figures", ""]
    for f in figures:
        lines.append(f"![{os.path.basename(f)}]({f})")
    failed = [r for r in rows if r["status"] != "completed"]
    lines += ["", f"## Failures ({len(failed)})", ""]
    if not failed:
        lines.append("None: every run completed its mission.")
    else:
        lines += [f"| run | {INPUT_HEADER} | status | waypoints reached | error |",
                  "| --- |" + " --- |" * 9 + " --- | --- | --- |"]
        for r in failed[:max_failures]:
            err = (r.get("error") or "").replace("|", "/")
            lines.append(f"| {r['run_id']} | {_inputs(r)} | {STATUS_TEXT[r['status']]} | "
                         f"{r.get('n_waypoints_reached') if r.get('n_waypoints_reached') is not None else '-'}"
                         f"/{r.get('n_waypoints') or '-'} | {err or '-'} |")
        if len(failed) > max_failures:
            lines.append(f"\n... and {len(failed) - max_failures} more (all are in the table, "
                         f"status != completed).")
    lines += ["", "## Worst cases (completed runs)", ""]
    done = [r for r in rows if r["status"] == "completed"]
    for name, key, nd in (("largest max abs cross-track error, m", "max_abs_xte_m", 1),
                          ("longest travel time, s", "travel_time_s", 1),
                          ("largest max heel, deg", "max_heel_deg", 1),
                          ("largest MAS, m/s", "MAS", 3)):
        vals = [r for r in done if r.get(key) is not None and not math.isnan(r[key])]
        vals.sort(key=lambda r: (-r[key], r["index"]))
        lines += [f"### {name}", ""]
        if not vals:
            lines += ["(no completed run)", ""]
            continue
        lines += [f"| {key} | run | {INPUT_HEADER} |", "| ---: | --- |" + " --- |" * 9]
        for r in vals[:worst]:
            lines.append(f"| {_fmt(r[key], nd)} | {r['run_id']} | {_inputs(r)} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def _groups_2(rows):
    out = {}
    for r in rows:
        out.setdefault((r["scenario"], r["controller"]), []).append(r)
    return out


def make_report(table_or_dir, out_dir=None, max_failures=200, title=None):
    """Draw the figures and write ``report.md``; returns the path of ``report.md``.

    Parameters
    ----------
    table_or_dir : str or pyarrow.Table
        A campaign directory, or a results table.
    out_dir : str or None
        Where ``report.md`` and ``figures/`` go (default: the campaign directory).
    """
    import matplotlib
    matplotlib.use("Agg")

    rows = _rows(table_or_dir)
    if out_dir is None:
        if not isinstance(table_or_dir, (str, os.PathLike)):
            raise ValueError("out_dir is needed when the report is drawn from a table")
        out_dir = table_or_dir
    if title is None:
        title = os.path.basename(os.path.normpath(str(out_dir)))
        meta = os.path.join(str(out_dir), "campaign.json")
        if os.path.isfile(meta):
            import json
            with open(meta, encoding="utf-8") as fh:
                title = json.load(fh).get("name", title)
    fig_dir = os.path.join(out_dir, "figures")
    os.makedirs(fig_dir, exist_ok=True)
    figures = []
    by_scenario = _groups(rows, "scenario")
    for s, srows in by_scenario.items():
        controllers = list(dict.fromkeys(r["controller"] for r in srows))
        for c in controllers:
            crows = [r for r in srows if r["controller"] == c]
            name = f"success_{_slug(s)}_{_slug(c)}.png"
            success_figure(crows, os.path.join(fig_dir, name), f"{s}, {c}")
            figures.append("figures/" + name)
            name = f"heatmaps_{_slug(s)}_{_slug(c)}.png"
            heatmap_figure(crows, os.path.join(fig_dir, name), f"{s}, {c}")
            figures.append("figures/" + name)
        if len(controllers) >= 2:
            name = f"compare_{_slug(s)}.png"
            compare_figure(srows, controllers, os.path.join(fig_dir, name),
                           f"{s}: {' vs '.join(controllers)}")
            figures.append("figures/" + name)
    path = os.path.join(out_dir, "report.md")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(markdown(rows, figures, title, max_failures=max_failures))
    return path
