"""Benchmarks: print and write the project's speed and memory numbers.

``python -m tools.bench FAMILY --json FILE`` with FAMILY one of the subcommands below, or ``all``
(every family, all keys in one JSON). Targets (this 2-core machine):

- ``plant``: ``plant_step_us``, the median time of one RK4 physics step with environment (gusts,
  waves) and sensors, over at least 10,000 steps, on the default plant backend
  (``plant_backend``: numba where installed, ``sitl.accel``), and ``plant_step_python_us`` on the
  pure-Python one; target <= 25 us.
- ``control``: ``control_step_us``, the median time of one navigation + guidance + control step,
  target <= 25 us; ``inprocess_rtf``, the in-process real-time factor on the rectangle (target
  >= 800).
- ``hil``: ``hil_rtf`` (lockstep over UDP, target >= 300 and 0.4 of the link floor),
  ``latency_p50_ms`` / ``latency_p99_ms`` (targets 1 and 3 ms), ``rt_jitter_p99_ms`` (real time
  at 20 Hz, target <= 2 ms).
- ``link``: the vehicle link's floor (``tools.perf.link_floor``): the same messages per control
  step, two processes, pymavlink over loopback UDP, nothing computed: ``link_floor_step_us``,
  ``link_floor_rtf``; ``hil`` measures it too and gives ``hil_fraction_of_floor``. Under other
  load the wall-clock factors fall; ``inprocess_cpu_rtf`` and ``hil_cpu_rtf`` (simulated time
  per CPU second, both processes together for the latter) are steadier for comparisons.
- ``profile``: profiles of the in-process and the two-process runs by component, the plain
  ``plant``, ``control``, ``hil_rtf`` and ``campaign`` figures, the link floor and the
  footprint; rewrites ``docs/performance.md`` (not part of ``all``), with a before/after table
  given ``--baseline JSON`` (the same benchmarks' figures on an earlier tree).
- ``soak``: ``soak_rss_growth_mb``, the growth of the resident memory of both processes together
  over a long lockstep run (default 4 simulated hours, ``--hours``) with gusts and waves on
  repeated legs, from the end of the warm-up to the end, target <= 5 MB; and the loop's timing
  at the start and at the end of the run (docs/faults.md).
- ``footprint``: the autopilot process on the real link in real time at 10 Hz:
  ``footprint_autopilot_rss_mb`` (resident memory after start-up, target <= 60) and
  ``footprint_autopilot_cpu_fraction`` (CPU time per wall second over a fixed window, target
  <= 0.2 of one core), from /proc (docs/performance.md#footprint).
- ``ardupilot``: ``ardupilot_rtf``, ArduPilot Rover's SITL flying the yacht through the JSON
  backend (lockstep, tuned parameters, the comparative crosswind leg), target >= 60; the
  backend's own cost per frame (docs/ardupilot.md). Skipped without an ardurover binary.
- ``campaign``: the envelope campaigns of ``tools.campaign`` on one small spec (the 300 m leg of
  ``missions/campaigns/short_leg.yaml``, 16 runs): ``campaign_runs_per_core_minute`` (all local
  workers), ``campaign_speedup`` from 1 worker to all (``campaign_workers``; close to linear only on
  an otherwise idle machine), ``campaign_dask_overhead_pct``, the wall time of ``--dask local`` against the process
  pool on the same spec, LocalCluster start-up included (``campaign_dask_startup_s`` alone).
  About a minute on 2 cores, so ``all`` includes it.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
MISSIONS = os.path.join(os.path.dirname(HERE), "missions")
RECTANGLE = os.path.join(MISSIONS, "paper_rectangle.yaml")


def _median_us(samples_ns):
    return statistics.median(samples_ns) / 1000.0


def bench_plant(steps=20000):
    """Median time of one physics step (environment sample + sensors + servos + RK4), us: with
    the default plant backend (numba where installed, ``sitl.accel``) and with the pure-Python
    one (``plant_step_python_us``)."""
    from sitl import accel

    res = {"plant_backend": accel.resolve_backend()}
    res["plant_step_us"] = _plant_step_us(steps, None)
    res["plant_step_python_us"] = (res["plant_step_us"] if res["plant_backend"] == "python"
                                   else _plant_step_us(steps, "python"))
    res["plant_steps"] = steps
    return res


def _plant_step_us(steps, backend):
    from tools.scenario import load_scenario
    from sitl import accel
    from sitl.simulation import Simulation

    sc = load_scenario(RECTANGLE)
    init = list(sc.initial_state)
    init[4] = 4.0
    init[3] = 1.5708  # beam reach in the scenario's wind
    saved = os.environ.get(accel.BACKEND_VARIABLE)
    if backend is not None:
        os.environ[accel.BACKEND_VARIABLE] = backend
    try:
        sim = Simulation(init, sc.home_lat_deg, sc.home_lon_deg, sc.environment, sc.sensors,
                         seed=1, physics_dt=sc.physics_dt_s)
    finally:
        if saved is None:
            os.environ.pop(accel.BACKEND_VARIABLE, None)
        else:
            os.environ[accel.BACKEND_VARIABLE] = saved
    sim.command(0.0, 0.5)
    clock = time.perf_counter_ns
    for _ in range(500):  # warm-up
        sim.step()
    samples = []
    for _ in range(steps):
        t0 = clock()
        sim.step()
        samples.append(clock() - t0)
    return round(_median_us(samples), 2)


def bench_control(steps=20000, rtf=True):
    """Median time of one autopilot core step (navigation + guidance + control), us, and the
    in-process real-time factor on the rectangle."""
    from tools.run import deliver, run_in_process
    from tools.scenario import load_scenario
    from autopilot.core import AutopilotCore, CoreConfig
    from sitl.simulation import Simulation

    sc = load_scenario(RECTANGLE)
    sim = Simulation(sc.initial_state, sc.home_lat_deg, sc.home_lon_deg, sc.environment,
                     sc.sensors, sc.actuators, seed=1, physics_dt=sc.physics_dt_s)
    core = AutopilotCore(CoreConfig(sc.home_lat_deg, sc.home_lon_deg))
    core.set_mission(sc.waypoints, sc.set_speed_mps)
    per = int(round(1.0 / (sc.control_rate_hz * sc.physics_dt_s)))
    clock = time.perf_counter_ns
    samples = []
    k = 0
    while len(samples) < steps:
        if k % per == 0:
            t0 = clock()
            out = core.step(sim.time_s).output
            samples.append(clock() - t0)
            sim.command(out.rudder, out.sheet)
            if core.last_guidance is not None and core.last_guidance.mission_complete:
                core.set_mission(sc.waypoints, sc.set_speed_mps)
        for m in sim.step():
            deliver(core, m)
        k += 1
    res = {"control_step_us": round(_median_us(samples[200:]), 2), "control_steps": steps}
    if rtf:
        cpu0 = time.process_time()
        run = run_in_process(sc)
        res["inprocess_rtf"] = round(run["real_time_factor"], 1)
        # Simulated time per CPU second: less sensitive to other jobs on the cores.
        res["inprocess_cpu_rtf"] = round(run["sim_time_s"] / (time.process_time() - cpu0), 1)
        res["inprocess_rectangle_complete"] = run["mission_complete"]
    return res


def bench_hil(rt_seconds=60.0):
    """The processes over loopback UDP.

    - ``hil_rtf``: lockstep real-time factor on the rectangle (simulation time over wall time of
      the whole run, mission upload excluded), target >= 100;
    - ``latency_p50_ms``, ``latency_p99_ms``: lockstep, from the SITL sending a frame's last
      message (its end marker) to its receiving the command that answers it, targets 1 and 3 ms;
    - ``rt_jitter_p99_ms``: real time at 20 Hz, |step interval - 50 ms|, 99th percentile, target
      <= 2 ms (also ``rt_rate_hz``).
    """
    import tempfile

    from tools.hil import ManagedProcess, free_udp_port, python_module
    from tools.run import run_processes
    from tools.scenario import load_scenario

    sc = load_scenario(RECTANGLE)
    res = bench_hil_rtf()
    with tempfile.TemporaryDirectory() as tmp:
        # Real time, 20 Hz.
        port = free_udp_port()
        stats = os.path.join(tmp, "rt_stats.json")
        state = os.path.join(tmp, "rt_state")
        ap = ManagedProcess("autopilot", python_module(
            "autopilot", "--vehicle", f"udpout:127.0.0.1:{port}", "--gcs",
            f"udpout:127.0.0.1:{free_udp_port()}", "--state-dir", state, "--rate", 20,
            "--stats", stats, "--home", f"{sc.home_lat_deg},{sc.home_lon_deg}"),
            os.path.join(tmp, "ap.out"))
        sitl = ManagedProcess("sitl", python_module(
            "sitl", "--scenario", RECTANGLE, "--vehicle", f"udpin:127.0.0.1:{port}", "--rate", 20,
            "--max-time", rt_seconds), os.path.join(tmp, "sitl.out"))
        try:
            sitl.wait(rt_seconds + 30)
        finally:
            sitl.stop()
            ap.stop()
        with open(stats, encoding="utf-8") as fh:
            rt = json.load(fh)
        res["rt_jitter_p99_ms"] = round(rt["jitter_p99_ms"], 3)
        res["rt_rate_hz"] = round(rt["rate_hz"], 3)
        res["rt_overruns"] = rt["overruns"]
    return res


def bench_hil_rtf():
    """``hil_rtf`` and the lockstep latencies (see :func:`bench_hil`), with the vehicle link's
    floor measured in the same run (``tools.perf.link_floor``: the link alone, nothing computed)
    and ``hil_fraction_of_floor`` = hil_rtf / link_floor_rtf."""
    import tempfile

    from tools.perf import link_floor
    from tools.run import run_processes
    from tools.scenario import load_scenario

    import resource

    sc = load_scenario(RECTANGLE)
    res = {}

    def children_cpu_s():
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        return usage.ru_utime + usage.ru_stime

    with tempfile.TemporaryDirectory() as tmp:
        cpu0 = children_cpu_s()
        run = run_processes(sc, json_path=os.path.join(tmp, "rect.json"))
        cpu = children_cpu_s() - cpu0
        st = run["processes"].get("sitl_stats", {})
        res["hil_rtf"] = round(st.get("real_time_factor", float("nan")), 1)
        # Simulated time per CPU second of both processes (start-up and mission upload
        # included): less sensitive to other jobs on the cores than hil_rtf.
        res["hil_cpu_rtf"] = round(st.get("sim_time_s", float("nan")) / cpu, 1)
        res["hil_rectangle_complete"] = run["mission_complete"]
        res["latency_p50_ms"] = round(st.get("latency_p50_ms", float("nan")), 3)
        res["latency_p99_ms"] = round(st.get("latency_p99_ms", float("nan")), 3)
        res["hil_missed_frames"] = st.get("missed_frames")
    res.update(link_floor())
    res["hil_fraction_of_floor"] = round(res["hil_rtf"] / res["link_floor_rtf"], 3)
    return res


def bench_profile(baseline_path=None):
    """Profile the in-process and the two-process runs by component, measure the plain figures,
    the link floor and the footprint, and rewrite docs/performance.md (``tools.perf``); with
    ``baseline_path``, a JSON of the same benchmarks on an earlier tree, a before/after table."""
    from tools.perf import profile_all

    baseline = None
    if baseline_path:
        with open(baseline_path, encoding="utf-8") as fh:
            baseline = json.load(fh)
    return profile_all(baseline=baseline)


def bench_link():
    """The vehicle link's floor alone (``tools.perf.link_floor``)."""
    from tools.perf import link_floor

    return link_floor()


#: The soak's lap: the paper's rectangle closed on itself (W1 0,0 W2 0,600 W3 1800,600
#: W4 1800,0 m, back to W1): crosswind, downwind, crosswind and upwind legs, about 1,400 s.
from tools.bench_processes import (  # noqa: E402  (soak and footprint)
    bench_footprint, bench_soak)



#: The campaign benchmark's spec: 16 short runs (a 300 m leg, 8 true-wind angles, 2 speeds).
CAMPAIGN_SPEC = {
    "name": "bench",
    "scenarios": [os.path.join(MISSIONS, "campaigns", "short_leg.yaml")],
    "controllers": ["paper"],
    "wind": {"speeds_mps": [7, 10],
             "directions": {"twa_deg": [45, 60, 75, 90, 110, 130, 150, 170], "leg": 0}},
    "sea_states": [3],
    "seeds": [1],
}


def bench_campaign(workers=None):
    """Envelope campaigns (``tools.campaign``) on :data:`CAMPAIGN_SPEC`: the process pool with one
    worker and with every local core, and a Dask LocalCluster with every core.

    Returns
    -------
    dict
        ``campaign_runs``, ``campaign_workers``, ``campaign_wall_1_s``, ``campaign_wall_n_s``,
        ``campaign_runs_per_core_minute`` (all workers: runs / (wall x workers) x 60),
        ``campaign_runs_per_core_minute_1`` (one worker), ``campaign_speedup`` (wall 1 / wall
        all), ``campaign_dask_wall_s`` (LocalCluster start-up included),
        ``campaign_dask_startup_s``, ``campaign_dask_overhead_pct`` (dask wall against the pool
        wall, all workers), ``campaign_dask_run_overhead_pct`` (start-up excluded),
        ``campaign_tables_identical`` (the three tables agree, wall columns aside),
        ``campaign_load_avg_before`` (the 1-minute load average at the start: other work on
        the machine lowers the speed-up).
    """
    import tempfile

    from tools.campaign import canonical_rows, parse_spec, read_table, run_campaign
    from tools.campaign.runner import default_workers

    n = int(workers or default_workers())
    spec = parse_spec(CAMPAIGN_SPEC, path=os.path.join(MISSIONS, "campaigns", "bench.yaml"))
    res = {"campaign_load_avg_before": round(os.getloadavg()[0], 2)}
    with tempfile.TemporaryDirectory() as tmp:
        one = run_campaign(spec, os.path.join(tmp, "one"), workers=1)
        alln = run_campaign(spec, os.path.join(tmp, "all"), workers=n)
        dask = run_campaign(spec, os.path.join(tmp, "dask"), workers=n, dask="local")
        tables = [canonical_rows(read_table(os.path.join(tmp, d))) for d in ("one", "all", "dask")]
    runs = one["ran"]
    res["campaign_runs"] = runs
    res["campaign_workers"] = n
    res["campaign_wall_1_s"] = round(one["wall_s"], 2)
    res["campaign_wall_n_s"] = round(alln["wall_s"], 2)
    res["campaign_runs_per_core_minute_1"] = round(runs / one["wall_s"] * 60.0, 1)
    res["campaign_runs_per_core_minute"] = round(runs / (alln["wall_s"] * n) * 60.0, 1)
    res["campaign_speedup"] = round(one["wall_s"] / alln["wall_s"], 2)
    res["campaign_dask_wall_s"] = round(dask["wall_s"], 2)
    res["campaign_dask_startup_s"] = round(dask["engine_startup_s"], 2)
    res["campaign_dask_overhead_pct"] = round(100.0 * (dask["wall_s"] / alln["wall_s"] - 1.0), 1)
    res["campaign_dask_run_overhead_pct"] = round(
        100.0 * ((dask["wall_s"] - dask["engine_startup_s"]) / alln["wall_s"] - 1.0), 1)
    res["campaign_completed"] = one["completed"]
    res["campaign_tables_identical"] = tables[0] == tables[1] == tables[2]
    return res


def bench_ardupilot(max_time_s=600.0, frames=5000):
    """ArduPilot Rover's SITL flying the yacht through the JSON backend (tools/ardupilot.py).

    ``ardupilot_rtf``: simulation time / wall time of the sailing (from the release to the end,
    arming excluded) on the comparative crosswind leg with the tuned parameters, its first
    ``max_time_s`` s; target >= 60. ``ardupilot_cpu_s``: CPU seconds of ardurover, the backend
    and this runner over the whole run; ``ardupilot_load_avg_before``: the machine's 1-minute
    load average (the lockstep alternates three processes, so other load lowers the factor).
    ``ardupilot_cpu_rtf``: simulation time / CPU time of ardurover and the backend together
    while sailing (``ardupilot_sail_cpu_s``, ``ardupilot_cpu_ms_per_sim_s`` per process), the
    figure to compare on a shared machine. ``ardupilot_frame_us``: the backend's own cost of one
    50 Hz frame without the sockets (the
    plant's physics step included every 2.5 frames), and ``ardupilot_backend_rtf`` the factor that
    cost alone would allow. Skipped (``ardupilot_skipped``) without an ardurover binary
    (``$ARDUPILOT_SITL``).
    """
    import tempfile

    from sitl.ardupilot_json import DEFAULT_PARM, JsonBackend, ServoMap, read_parm, servo_packet
    from sitl.simulation import Simulation
    from tools.ardupilot import ArduPilotNotFound, find_ardurover, run_ardupilot
    from tools.scenario import load_scenario

    sc = load_scenario(os.path.join(MISSIONS, "paper_comparative_crosswind.yaml"))

    def make():
        return Simulation(sc.initial_state, sc.home_lat_deg, sc.home_lon_deg, sc.environment,
                          sc.sensors, sc.actuators, seed=1, physics_dt=sc.physics_dt_s)

    backend = JsonBackend(make, ServoMap(read_parm(DEFAULT_PARM)), port=0)
    packets = [servo_packet(k, (1500, 0, 0, 1400)) for k in range(1, frames + 1)]
    t0 = time.perf_counter()
    for p in packets:
        backend.handle(p)
    wall = time.perf_counter() - t0
    res = {"ardupilot_frame_us": round(wall / frames * 1e6, 1),
           "ardupilot_backend_rtf": round(backend.sim.time_s / wall, 1)}
    backend.close()
    try:
        find_ardurover()
    except ArduPilotNotFound as exc:
        res["ardupilot_skipped"] = str(exc)
        return res
    res["ardupilot_load_avg_before"] = round(os.getloadavg()[0], 2)
    with tempfile.TemporaryDirectory() as tmp:
        # A generous wall limit: on a loaded machine the lockstep slows down but still finishes.
        run = run_ardupilot(sc, "ardupilot", max_time_s=max_time_s, workdir=tmp,
                            wall_timeout_s=max_time_s)
    res["ardupilot_rtf"] = round(run["real_time_factor"], 1)
    res["ardupilot_sim_s"] = round(run["sim_time_s"], 1)
    res["ardupilot_wall_s"] = round(run["wall_time_s"], 2)
    res["ardupilot_cpu_s"] = {k: (None if v is None else round(v, 2))
                              for k, v in run["cpu_s"].items()}
    sail = run["sail_cpu_s"]
    if None not in sail.values():
        # Simulated time per CPU second of both processes while sailing: steadier than the
        # wall-clock factor on a machine shared with other jobs.
        res["ardupilot_sail_cpu_s"] = {k: round(v, 2) for k, v in sail.items()}
        res["ardupilot_cpu_rtf"] = round(run["sim_time_s"] / sum(sail.values()), 1)
        res["ardupilot_cpu_ms_per_sim_s"] = {
            k: round(1000.0 * v / run["sim_time_s"], 2) for k, v in sail.items()}
    return res


FAMILIES = {"plant": bench_plant, "control": bench_control, "hil": bench_hil, "soak": bench_soak,
            "footprint": bench_footprint,
            "campaign": bench_campaign, "ardupilot": bench_ardupilot, "link": bench_link,
            "profile": bench_profile}
#: Families that ``all`` leaves out: ``profile`` reruns the others and rewrites a document.
NOT_IN_ALL = ("profile",)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tools.bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("family", choices=sorted(FAMILIES) + ["all"], help="benchmark family")
    ap.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    ap.add_argument("--hours", type=float, default=4.0,
                    help="soak: simulated hours of the run (default 4)")
    ap.add_argument("--baseline", default=None, metavar="JSON",
                    help="profile: figures of the same benchmarks on an earlier tree (its "
                         "'tree' key names it), for the report's before/after table")
    ap.add_argument("--workers", type=int, default=None,
                    help="campaign: local workers of the 'all workers' runs (default: every core)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.hours) and args.hours > 0):
        ap.error("--hours must be positive")
    names = ([n for n in sorted(FAMILIES) if n not in NOT_IN_ALL] if args.family == "all"
             else [args.family])
    results = {}
    for name in names:
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        if name == "soak":
            r = bench_soak(args.hours)
        elif name == "campaign":
            r = bench_campaign(args.workers)
        elif name == "profile":
            r = bench_profile(args.baseline)
        else:
            r = FAMILIES[name]()
        for k, v in r.items():
            print(f"{k}: {v}")
        results.update(r)
    if args.json:
        d = os.path.dirname(os.path.abspath(args.json))
        os.makedirs(d, exist_ok=True)
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
