"""The campaign's results table: one row per run, Parquet part files plus a journal.

Layout of ``DIR/runs/``:

- ``part-<ms>-<n>.parquet``: batches of rows, written to a temporary name and renamed, so a part
  file is either whole or absent;
- ``journal.jsonl``: every row finished since the last part file, one JSON line each, flushed and
  synced to disk as soon as the run finishes. When a batch is full its rows go to a new part file
  and the journal is emptied. A campaign killed at any point loses only the runs in flight: a
  half-written last journal line is ignored, and a row present both in a part file and in the
  journal (killed between the rename and the truncation) is read once.

:func:`read_table` returns every row as one ``pyarrow.Table``, sorted by the run index (then the
run id), one row per run id (the last written wins, which is how ``--retry-failed`` replaces an
error row).
"""
from __future__ import annotations

import glob
import json
import os
import time

import pyarrow as pa
import pyarrow.parquet as pq

RUNS_DIR = "runs"
JOURNAL = "journal.jsonl"

#: Columns that measure the machine, not the run: left out of every comparison of two tables.
WALL_COLUMNS = ("wall_time_s", "real_time_factor", "worker")

#: The input columns, in table order (then the summary, then the per-leg columns).
INPUT_COLUMNS = ("index", "run_id", "scenario", "scenario_sha", "controller", "wind_speed_mps",
                 "wind_dir_mode", "wind_dir_deg", "wind_ref_leg", "wind_from_deg",
                 "sea_state_spec", "sea_state", "waves_enabled", "gusts", "start", "seed",
                 "max_time_s", "overrides", "wall_timeout_s")
SUMMARY_COLUMNS = ("status", "error", "mission_complete", "travel_time_s", "sim_time_s",
                   "n_waypoints", "n_waypoints_reached", "waypoints_reached", "tacks", "gybes",
                   "max_heel_deg", "max_abs_xte_m", "set_speed_mps", "MAS", "MAR", "MAI_rudder",
                   "MAI_sail", "MTV_rudder", "MTV_sail", "u_m", "metrics_start_s",
                   "metrics_end_s", "n_events") + WALL_COLUMNS


def _column_order(name):
    if name in INPUT_COLUMNS:
        return (0, INPUT_COLUMNS.index(name), 0, name)
    if name.startswith("param."):
        return (1, 0, 0, name)
    if name in SUMMARY_COLUMNS:
        return (2, SUMMARY_COLUMNS.index(name), 0, name)
    if name.startswith("leg") and "_" in name and name[3:name.index("_")].isdigit():
        return (3, int(name[3:name.index("_")]), 0, name)
    return (4, 0, 0, name)


def rows_to_table(rows):
    """A pyarrow Table from row dicts that may not all have the same keys."""
    names = []
    seen = set()
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                names.append(k)
    names.sort(key=_column_order)
    return pa.table({k: [r.get(k) for r in rows] for k in names})


class ResultStore:
    """Appends rows as runs finish (see the module docstring).

    Parameters
    ----------
    out_dir : str
        The campaign directory; rows go to ``out_dir/runs/``.
    batch_size : int
        Rows per part file.
    """

    def __init__(self, out_dir, batch_size=50):
        self.dir = os.path.join(out_dir, RUNS_DIR)
        os.makedirs(self.dir, exist_ok=True)
        self.batch_size = max(1, int(batch_size))
        self.pending = _read_journal(os.path.join(self.dir, JOURNAL))
        self._parts = 0
        self._journal = open(os.path.join(self.dir, JOURNAL), "a", encoding="utf-8")

    def add(self, row):
        """Record one finished run (on disk before this returns)."""
        self._journal.write(json.dumps(row, sort_keys=True) + "\n")
        self._journal.flush()
        os.fsync(self._journal.fileno())
        self.pending.append(row)
        if len(self.pending) >= self.batch_size:
            self.flush()

    def flush(self):
        """Move the journal's rows to a new part file."""
        if not self.pending:
            return
        self._parts += 1
        name = f"part-{int(time.time() * 1000):013d}-{os.getpid()}-{self._parts:05d}.parquet"
        tmp = os.path.join(self.dir, "." + name + ".tmp")
        pq.write_table(rows_to_table(self.pending), tmp)
        os.replace(tmp, os.path.join(self.dir, name))
        self._journal.seek(0)
        self._journal.truncate()
        self._journal.flush()
        os.fsync(self._journal.fileno())
        self.pending = []

    def close(self):
        if self._journal is not None:
            self.flush()
            self._journal.close()
            self._journal = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _read_journal(path):
    rows = []
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    rows.append(json.loads(line))
                except ValueError:
                    continue             # a line cut short by a kill
    except FileNotFoundError:
        return []
    return rows


def read_table(out_dir):
    """Every recorded run of a campaign directory as one Table (sorted, one row per run id).

    ``out_dir`` may be the campaign directory or its ``runs/`` folder. An empty campaign gives
    an empty Table.
    """
    d = os.path.join(out_dir, RUNS_DIR)
    if not os.path.isdir(d) and os.path.basename(os.path.normpath(out_dir)) == RUNS_DIR:
        d = out_dir
    tables = [pq.read_table(p) for p in sorted(glob.glob(os.path.join(d, "part-*.parquet")))]
    journal = _read_journal(os.path.join(d, JOURNAL))
    if journal:
        tables.append(rows_to_table(journal))
    tables = [t for t in tables if t.num_rows]
    if not tables:
        return pa.table({})
    table = pa.concat_tables(tables, promote_options="default")
    return _dedupe_sort(table)


def _dedupe_sort(table):
    ids = table.column("run_id").to_pylist()
    last = {rid: i for i, rid in enumerate(ids)}
    keep = sorted(last.values())
    table = table.take(pa.array(keep, type=pa.int64()))
    order = sorted(range(table.num_rows),
                   key=lambda i: (table.column("index")[i].as_py(),
                                  table.column("run_id")[i].as_py()))
    table = table.take(pa.array(order, type=pa.int64()))
    names = sorted(table.column_names, key=_column_order)
    return table.select(names)


def run_ids(out_dir, skip_errors=False):
    """The run ids already in a campaign's table (optionally without the error rows)."""
    t = read_table(out_dir)
    if not t.num_rows:
        return set()
    ids = t.column("run_id").to_pylist()
    if not skip_errors:
        return set(ids)
    status = t.column("status").to_pylist()
    return {i for i, s in zip(ids, status) if s != "error"}


def canonical_rows(table, drop=WALL_COLUMNS):
    """The rows of a table as sorted JSON strings, machine columns left out: two campaigns of the
    same spec give equal lists whatever the engine and the number of workers."""
    cols = [c for c in table.column_names if c not in drop]
    out = []
    for row in table.select(cols).to_pylist():
        out.append(json.dumps({k: v for k, v in row.items() if v is not None},
                              sort_keys=True, default=str))
    return out
