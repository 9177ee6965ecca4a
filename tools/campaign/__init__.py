"""Envelope campaigns: many runs of the in-process closed loop over winds, seas, seeds, start
states and parameters, on all local cores or on a Dask cluster (``docs/campaigns.md``).

``python -m tools.campaign SPEC.yaml --out DIR`` runs a campaign, ``python -m tools.campaign
report DIR`` draws its maps and writes ``DIR/report.md``. From Python::

    from tools.campaign import load_spec, run_campaign, read_table
    spec = load_spec("missions/campaigns/envelope.yaml")
    stats = run_campaign(spec, "runs/envelope", workers=8)
    table = read_table("runs/envelope")        # pyarrow.Table, one row per run
"""
from __future__ import annotations

import json
import os
import sys
import time

from tools.campaign.spec import (CampaignSpec, RunTask, SpecError, auto_sea_state,  # noqa: F401
                                 count_runs, expand, load_spec, parse_spec, run_key)
from tools.campaign.store import (WALL_COLUMNS, ResultStore, canonical_rows,  # noqa: F401
                                  read_table, run_ids)

META_FILE = "campaign.json"
SPEC_COPY = "spec.yaml"


class CampaignError(RuntimeError):
    """A campaign that cannot start (e.g. an output directory that already holds runs)."""


def _relative_to_spec(path, spec_path):
    """``path`` relative to the folder of the spec file (as is, without a spec file)."""
    if not spec_path or not path:
        return path
    return os.path.relpath(os.path.abspath(path), os.path.dirname(os.path.abspath(spec_path)))


def _write_meta(spec, out_dir, engine, n_total):
    meta = {
        "name": spec.name, "description": spec.description, "spec": spec.path,
        "spec_sha": spec.sha, "runs": n_total, "engine": engine,
        "direction_mode": spec.dir_mode, "reference_leg": spec.ref_leg,
        # Scenario files as the spec names them, relative to its folder: no machine's path.
        "scenarios": [{"name": s.name, "file": _relative_to_spec(s.path, spec.path), "sha": s.sha,
                       "leg_courses_deg": s.leg_courses_deg, "leg_lengths_m": s.leg_lengths_m}
                      for s in spec.scenarios],
        "controllers": spec.controllers, "override_keys": spec.override_keys,
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    with open(os.path.join(out_dir, META_FILE), "w", encoding="utf-8") as fh:
        json.dump(meta, fh, indent=2)
    with open(os.path.join(out_dir, SPEC_COPY), "w", encoding="utf-8") as fh:
        fh.write(spec.text)


def run_campaign(spec: CampaignSpec, out_dir, workers=None, dask=None, resume=False,
                 retry_failed=False, progress=False, batch_size=50, limit=None):
    """Run every run of ``spec`` not yet in ``out_dir``'s table.

    Parameters
    ----------
    spec : CampaignSpec
    out_dir : str
        The campaign directory (``runs/`` table, ``spec.yaml``, ``campaign.json``).
    workers : int or None
        Local worker processes (default: every core). With ``dask="local"`` the LocalCluster's
        workers; ignored with a scheduler address.
    dask : str or None
        None: the local process pool; ``"local"``: a Dask LocalCluster; else a Dask scheduler
        address (``tcp://host:8786``).
    resume : bool
        Continue a campaign: runs whose input hash is already in the table are skipped.
        Without it, a directory that already holds runs is refused.
    retry_failed : bool
        With ``resume``: run again the runs recorded with ``status: error``.
    progress : bool
        Show a tqdm progress bar on stderr.
    batch_size : int
        Rows per Parquet part file.
    limit : int or None
        Run at most this many of the remaining runs (the rest stay for ``--resume``).

    Returns
    -------
    dict
        ``total`` (runs in the spec), ``skipped`` (already in the table), ``ran``, ``completed``,
        ``incomplete``, ``errors``, ``wall_s`` (whole call), ``engine_startup_s``, ``engine``.
    """
    from tools.campaign.runner import default_workers, describe_engine, run_dask, run_pool

    wall0 = time.perf_counter()
    workers = int(workers or default_workers())
    if workers < 1:
        raise CampaignError("--workers must be at least 1")
    os.makedirs(out_dir, exist_ok=True)
    tasks = list(expand(spec))
    done_ids = run_ids(out_dir, skip_errors=retry_failed)
    if done_ids and not resume:
        raise CampaignError(f"{out_dir} already holds {len(done_ids)} run(s) of a campaign: "
                            f"add --resume to continue it, or choose another --out")
    todo = [t for t in tasks if t.run_id not in done_ids]
    skipped = len(tasks) - len(todo)
    if limit is not None:
        todo = todo[:max(0, int(limit))]
    engine = describe_engine(dask, workers)
    _write_meta(spec, out_dir, engine, len(tasks))
    counts = {"completed": 0, "incomplete": 0, "error": 0}
    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="run", desc=spec.name, file=sys.stderr,
                   dynamic_ncols=True, smoothing=0.1)
    info = {}
    with ResultStore(out_dir, batch_size=batch_size) as store:
        def on_row(row):
            store.add(row)
            counts[row["status"]] = counts.get(row["status"], 0) + 1
            if bar is not None:
                bar.set_postfix(done=counts["completed"] + counts["incomplete"],
                                failed=counts["error"], incomplete=counts["incomplete"],
                                refresh=False)
                bar.update(1)

        try:
            if todo:
                n = min(workers, len(todo))
                if dask is None:
                    t0 = time.perf_counter()
                    run_pool(todo, n, on_row)
                    info["startup_s"] = 0.0
                    info["run_s"] = time.perf_counter() - t0
                else:
                    t0 = time.perf_counter()
                    run_dask(todo, dask, n, on_row, info=info)
                    info["run_s"] = time.perf_counter() - t0 - info.get("startup_s", 0.0)
        finally:
            if bar is not None:
                bar.close()
    return {"total": len(tasks), "skipped": skipped, "ran": sum(counts.values()),
            "completed": counts["completed"], "incomplete": counts["incomplete"],
            "errors": counts["error"], "wall_s": time.perf_counter() - wall0,
            "engine_startup_s": info.get("startup_s", 0.0), "run_s": info.get("run_s", 0.0),
            "engine": engine, "dashboard": info.get("dashboard")}
