"""Running a campaign: one in-process closed loop per run, on a process pool or a Dask cluster.

Each run is :func:`tools.run.run_in_process` (the closed loop of ``tools.run --in-process``, the
same summary), turned into one flat row by :func:`summary_row`. A run that raises, or that takes
longer than the spec's ``wall_timeout_s``, gives a row with ``status: error`` and the error
string; it never stops the campaign.

Engines: :func:`run_pool` (``concurrent.futures.ProcessPoolExecutor``, the default) and
:func:`run_dask` (``dask.distributed``: an existing scheduler, or a ``LocalCluster``). Both keep a
bounded number of runs in flight and hand every finished row to the caller at once, which writes
it to the table before anything else happens.
"""
from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import socket
import sys
import time
import traceback

from tools.campaign.spec import ARDUPILOT_NAMES as ARDUPILOT_CONTROLLERS, build_scenario

#: Per-leg figures copied from the summary's ``legs`` (row column ``leg<i>_<name>``).
LEG_FIELDS = (("duration_s", "duration_s"), ("xte_rms_m", "xte_rms_m"),
              ("xte_rms_crosswind_m", "xte_rms_crosswind_m"),
              ("max_abs_xte_m", "xte_max_m"), ("max_abs_xte_whole_m", "xte_max_whole_leg_m"),
              ("tacks", "tacks"), ("gybes", "gybes"), ("polar_time_s", "polar_time_s"),
              ("time_ratio", "time_ratio"))


def default_workers():
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:               # not on Linux
        return os.cpu_count() or 1


def _f(v):
    return None if v is None else float(v)


def summary_row(summary, n_legs):
    """The scalar fields of a run summary, per-leg figures flattened (``leg0_max_abs_xte_m``)."""
    m = summary["metrics"]
    legs = {leg["from"]: leg for leg in summary["legs"]}
    xtes = [leg["xte_max_m"] for leg in summary["legs"] if not math.isnan(leg["xte_max_m"])]
    reached = summary["waypoints_reached"]
    row = {
        "status": "completed" if summary["mission_complete"] else "incomplete",
        "error": None,
        "mission_complete": bool(summary["mission_complete"]),
        "travel_time_s": _f(summary["travel_time_s"]),
        "sim_time_s": float(summary["sim_time_s"]),
        "wall_time_s": float(summary["wall_time_s"]),
        "real_time_factor": float(summary["real_time_factor"]),
        "n_waypoints": n_legs + 1,
        "n_waypoints_reached": len(reached),
        "waypoints_reached": ",".join(str(i) for i in reached),
        "tacks": int(summary["tacks"]), "gybes": int(summary["gybes"]),
        "max_heel_deg": float(summary["max_heel_deg"]),
        "max_mean_heel_deg": _f(summary.get("max_mean_heel_deg")),
        "theta_norm_min": _f(summary.get("theta_norm_min")),
        "theta_norm_max": _f(summary.get("theta_norm_max")),
        "max_abs_xte_m": max(xtes) if xtes else math.nan,
        "set_speed_mps": float(summary["set_speed_mps"]),
        "metrics_start_s": float(m["window_s"][0]),
        "metrics_end_s": _f(m["window_s"][1]),
        "n_events": len(summary["events"]),
    }
    for k in ("MAS", "MAR", "MAI_rudder", "MAI_sail", "MTV_rudder", "MTV_sail", "u_m"):
        row[k] = float(m[k])
    times = dict(zip(reached, summary["waypoint_times_s"]))
    for i in range(n_legs):
        leg = legs.get(i)
        for col, key in LEG_FIELDS:
            v = None if leg is None else leg.get(key)
            row[f"leg{i}_{col}"] = (None if v is None else
                                    (int(v) if key in ("tacks", "gybes") else float(v)))
        if leg is None:
            zone = None
        else:
            zone = max(leg["mode_fraction"], key=leg["mode_fraction"].get)
        row[f"leg{i}_zone"] = zone
        for z in ("crosswind", "upwind", "downwind"):
            row[f"leg{i}_frac_{z}"] = None if leg is None else float(leg["mode_fraction"][z])
        row[f"leg{i}_reached_s"] = _f(times.get(i + 1))
    return row


def input_row(task):
    """The input columns of a run (the hashed inputs, the index, each override parameter)."""
    import json

    row = {"index": task.index, "run_id": task.run_id, **task.inputs,
           "wall_timeout_s": task.wall_timeout_s}
    for key, value in json.loads(task.inputs["overrides"]).items():
        row["param." + key] = value if isinstance(value, (bool, str)) else float(value)
    for i, course in enumerate(task.leg_courses_deg):
        twa = (task.inputs["wind_from_deg"] - course) % 360.0
        row[f"leg{i}_twa_deg"] = twa - 360.0 if twa > 180.0 else twa
    return row


def _run_ardupilot(scenario, controller, seed, max_time, wall_timeout):
    """One run of ArduPilot Rover's SITL (tools/ardupilot.py; ardurover from $ARDUPILOT_SITL),
    its logs in a temporary directory removed afterwards."""
    import shutil
    import tempfile

    from tools.ardupilot import run_ardupilot
    workdir = tempfile.mkdtemp(prefix="campaign-ardupilot-")
    try:
        return run_ardupilot(scenario, controller, seed, max_time_s=max_time, workdir=workdir,
                             wall_timeout_s=wall_timeout)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def execute(payload):
    """Sail one run (on a worker). ``payload`` = (input row, Scenario, controller, seed, max time,
    wall timeout, number of legs). Returns the whole row; never raises."""
    from tools.run import run_in_process

    inputs, scenario, controller, seed, max_time, wall_timeout, n_legs = payload
    t0 = time.perf_counter()
    try:
        if controller in ARDUPILOT_CONTROLLERS:
            summary = _run_ardupilot(scenario, controller, seed, max_time, wall_timeout)
        else:
            summary = run_in_process(scenario, controller, seed, max_time_s=max_time,
                                     wall_timeout_s=wall_timeout)
        row = {**inputs, **summary_row(summary, n_legs)}
    except Exception as exc:   # noqa: BLE001  (a failed run is a result, never a crash)
        row = {**inputs, **error_fields(exc, time.perf_counter() - t0)}
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def error_fields(exc, wall=None):
    """The summary fields of a run that raised."""
    text = f"{type(exc).__name__}: {exc}"
    tb = traceback.extract_tb(exc.__traceback__)
    if tb:
        last = tb[-1]
        text += f" (at {os.path.basename(last.filename)}:{last.lineno})"
    return {"status": "error", "error": text, "mission_complete": False,
            "wall_time_s": None if wall is None else float(wall)}


def payload(task):
    """What a worker needs for a task: the Scenario object itself, so a worker on another machine
    needs the installed project, not the mission files."""
    return (input_row(task), build_scenario(task), task.controller, task.seed, task.max_time_s,
            task.wall_timeout_s, task.n_legs)


# ------------------------------------------------------------------------------------------
# engines
# ------------------------------------------------------------------------------------------
def run_pool(tasks, workers, on_row, window=None):
    """Run tasks on a local process pool of ``workers`` processes; ``on_row(row)`` per run.

    A worker process that dies (killed, out of memory) breaks the pool: the pool is restarted
    and the runs that were in flight are tried once more, then recorded as errors. A pool that
    breaks three times in a row without finishing a run (the workers cannot start) raises
    ``RuntimeError``: that is not a failed run but a broken installation.
    """
    tasks = iter(tasks)
    window = window or 2 * workers
    ctx = _mp_context()
    retries = {}
    pending = {}
    queue = []                                      # tasks to resubmit after a broken pool
    breaks = 0

    def next_task():
        if queue:
            return queue.pop(0)
        return next(tasks, None)

    def make_pool():
        return cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)

    pool = make_pool()
    try:
        while True:
            broken = None
            while len(pending) < window:
                task = next_task()
                if task is None:
                    break
                try:
                    pending[pool.submit(execute, payload(task))] = task
                except cf.process.BrokenProcessPool as exc:
                    queue.insert(0, task)
                    broken = exc
                    break
            if not pending and broken is None:
                break
            if broken is None:
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    task = pending.pop(fut)
                    try:
                        row = fut.result()
                    except cf.process.BrokenProcessPool as exc:
                        broken = exc
                        retries[task.run_id] = retries.get(task.run_id, 0) + 1
                        if retries[task.run_id] > 1:
                            on_row({**input_row(task), **error_fields(
                                RuntimeError(f"worker process died ({exc})"))})
                        else:
                            queue.append(task)
                        continue
                    breaks = 0
                    on_row(row)
            if broken is not None:
                breaks += 1
                if breaks >= 3:
                    raise RuntimeError(f"the worker processes keep dying before finishing a run "
                                       f"({broken}); see the messages above")
                queue.extend(pending.values())
                pending.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = make_pool()
    except BaseException:
        # Interrupted (Ctrl-C, SIGTERM) or failed: the runs in flight are abandoned at once (a
        # shutdown that waited for them kept the campaign, or its workers, running for minutes).
        _stop_workers(pool)
        raise
    pool.shutdown(wait=True, cancel_futures=True)


def _stop_workers(pool):
    """Terminate a process pool's workers and shut it down without waiting for their runs."""
    # concurrent.futures has no public call for this; its worker processes are in _processes.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join(timeout=5.0)


#: One BLAS/OpenMP thread per worker process: each run is a scalar loop with small numpy arrays
#: (the wave components), and with one BLAS thread pool per worker the pools of two workers
#: fought over two cores: the 48 runs of missions/campaigns/ci_envelope.yaml took 282 s of
#: worker time with the default, 191 s with one thread each (same table).
_SINGLE_THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_workers():
    """Set the thread-count variables (unless the user set them) before workers start; they
    inherit them (process pool, forkserver, Dask LocalCluster)."""
    for name in _SINGLE_THREAD_ENV:
        os.environ.setdefault(name, "1")


def _mp_context():
    """forkserver where there is one (no fork of a process with threads), preloaded with this
    module so that each worker starts without importing the project again. A main program that
    is not a file (``python - < script``) cannot be re-imported by a fresh worker: fork then."""
    single_threaded_workers()
    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    methods = multiprocessing.get_all_start_methods()
    if main_file is not None and not os.path.isfile(main_file) and "fork" in methods:
        return multiprocessing.get_context("fork")
    if "forkserver" in methods:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["tools.campaign.runner", "tools.run"])
        return ctx
    return multiprocessing.get_context("spawn")


def run_dask(tasks, address, workers, on_row, window=None, info=None):
    """Run tasks on a Dask distributed cluster; ``address`` = a scheduler address, or ``"local"``
    (a ``LocalCluster`` of ``workers`` single-threaded worker processes on this machine).

    Dask schedules the runs, retries those of a worker that is lost, and its dashboard shows the
    progress. ``info`` (a dict) receives ``startup_s`` and ``dashboard``.
    """
    import importlib.util
    import logging

    single_threaded_workers()
    from distributed import Client, LocalCluster, as_completed

    info = info if info is not None else {}
    t0 = time.perf_counter()
    cluster = None
    if address == "local":
        dashboard = ":0" if importlib.util.find_spec("bokeh") else None
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=dashboard, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(address, timeout=30)
    try:
        nthreads = sum(client.nthreads().values()) or 1
        info["startup_s"] = time.perf_counter() - t0
        info["dashboard"] = client.dashboard_link if cluster is None or dashboard else None
        info["workers"] = nthreads
        window = window or 2 * nthreads
        tasks = iter(tasks)
        by_key = {}
        ac = as_completed()

        def submit():
            task = next(tasks, None)
            if task is None:
                return False
            fut = client.submit(execute, payload(task), key=f"run-{task.run_id}", pure=False)
            by_key[fut.key] = task
            ac.add(fut)
            return True

        for _ in range(window):
            if not submit():
                break
        for fut in ac:
            task = by_key.pop(fut.key)
            try:
                row = fut.result()
            except Exception as exc:   # noqa: BLE001  (e.g. KilledWorker after retries)
                row = {**input_row(task), **error_fields(exc)}
            fut.release()
            on_row(row)
            submit()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def describe_engine(dask, workers):
    if dask is None:
        return f"process pool, {workers} worker(s)"
    if dask == "local":
        return f"Dask LocalCluster, {workers} worker(s)"
    return f"Dask cluster at {dask}"


def print_error(msg):
    sys.stderr.write(msg + "\n")
