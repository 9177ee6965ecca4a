"""The benchmarks that watch whole processes from /proc: ``soak`` (memory growth of both
processes over a long lockstep run) and ``footprint`` (the autopilot's memory and CPU load on
the real link in real time). Run them through ``python -m tools.bench soak|footprint``; what
they measure and their targets are in ``tools/bench.py``'s docstring.
"""
from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
RECTANGLE = os.path.join(os.path.dirname(HERE), "missions", "paper_rectangle.yaml")


SOAK_LAP = [(0, 0), (0, 600), (1800, 600), (1800, 0)]
#: Conservative lap time used to size the mission so that it outlasts the run, s.
SOAK_LAP_MIN_S = 1000.0
#: Simulated time before the memory baseline is taken: the first lap's first legs, when
#: every code path (tacks, gybes, every zone, log buffers, lazily built tables) has run, s.
#: (The autopilot's resident memory settles at about 640 s: +0.7 MB, then flat for the hour.)
SOAK_WARMUP_S = 900.0


def _status_kb(pid, field):
    """A kB field of /proc/PID/status (``VmRSS``, ``VmHWM``); None once the process is gone."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _rss_kb(pid):
    """Resident set size of a process, kB (``VmRSS`` of /proc/PID/status); None once gone."""
    return _status_kb(pid, "VmRSS")


def _last_time_in_csv(path):
    """The ``t`` (first column) of the last complete row of a CSV being written, or None."""
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - 4096))
            lines = fh.read().split(b"\n")
    except OSError:
        return None
    for line in reversed(lines[:-1]):        # the last piece may be a row still being written
        try:
            return float(line.split(b",", 1)[0])
        except ValueError:
            continue
    return None


def _slope(xs, ys):
    """Least-squares slope of ys over xs (None with fewer than two distinct xs)."""
    if len(xs) < 2:
        return None
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx <= 0.0:
        return None
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx


def bench_soak(hours=4.0, sample_interval_s=0.5, workdir=None, progress=True, warmup_s=None):
    """A long lockstep run over loopback UDP: memory growth and loop timing at start and end.

    The SITL (gusts, sea state 5) and the autopilot sail the rectangle lap after lap for
    ``hours`` of simulated time, both logging to disk (``--truth``, ``--log``), the autopilot
    also streaming telemetry on its GCS link. The resident memory of both processes
    (``VmRSS``) is sampled every ``sample_interval_s`` of wall time.

    Returns
    -------
    dict
        ``soak_rss_growth_mb`` (both processes together, from the end of the warm-up,
        ``warmup_s``, default ``SOAK_WARMUP_S`` or a quarter of the run if shorter, to the
        end; target <= 5),
        ``soak_rss_growth_autopilot_mb``, ``soak_rss_growth_sitl_mb``,
        ``soak_rss_slope_mb_per_h`` (least-squares slope after the warm-up),
        ``soak_rss_start_mb`` / ``soak_rss_end_mb`` (both together), the loop timing at the
        start and the end of the run (``soak_step_p50_ms_start`` ... ``_end``: the
        autopilot's compute time per step; ``soak_latency_p50_ms_start`` ... ``_end``: frame
        end sent -> its command received, at the SITL; ``soak_rtf_start`` / ``_end``: the
        real-time factor over the first and last tenth), ``soak_sim_hours``,
        ``soak_wall_s``, ``soak_missed_frames``, ``soak_waypoints_reached``,
        ``soak_log_mb`` (what went to disk instead of memory), ``soak_rss_trace``.
    """
    import tempfile

    import yaml

    from tools.hil import ManagedProcess, free_udp_port, python_module
    from tools.scenario import load_scenario

    duration = float(hours) * 3600.0
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError("--hours must be positive")
    warmup = min(SOAK_WARMUP_S, 0.25 * duration) if warmup_s is None else float(warmup_s)
    if not 0.0 <= warmup < duration:
        raise ValueError("the warm-up must be shorter than the run")
    laps = int(math.ceil(duration / SOAK_LAP_MIN_S)) + 1
    with tempfile.TemporaryDirectory() as tmp:
        tmp = workdir or tmp
        with open(RECTANGLE, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
        data["name"] = "soak"
        data["waypoints"] = [list(w) for w in SOAK_LAP * laps + SOAK_LAP[:1]]
        data["simulation"]["max_time_s"] = duration
        scenario = os.path.join(tmp, "soak.yaml")
        with open(scenario, "w", encoding="utf-8") as fh:
            yaml.safe_dump(data, fh)
        sc = load_scenario(scenario)
        state = _stored_mission(sc, tmp)
        files = {k: os.path.join(tmp, v) for k, v in (
            ("log", "autopilot.csv"), ("truth", "truth.csv"), ("stats", "ap_stats.json"),
            ("sitl_stats", "sitl_stats.json"))}
        vport = free_udp_port()
        ap = ManagedProcess("autopilot", python_module(
            "autopilot", "--vehicle", f"udpout:127.0.0.1:{vport}", "--gcs",
            f"udpout:127.0.0.1:{free_udp_port()}", "--state-dir", state, "--home",
            f"{sc.home_lat_deg},{sc.home_lon_deg}", "--auto", "--log", files["log"],
            "--stats", files["stats"]), os.path.join(tmp, "autopilot.out"))
        sitl = ManagedProcess("sitl", python_module(
            "sitl", "--scenario", scenario, "--vehicle", f"udpin:127.0.0.1:{vport}",
            "--lockstep", "--max-time", duration, "--truth", files["truth"], "--stats",
            files["sitl_stats"]), os.path.join(tmp, "sitl.out"))
        samples = []                       # (wall s, sim s, autopilot kB, sitl kB)
        wall0 = time.monotonic()
        deadline = wall0 + duration / 10.0 + 300.0     # a real-time factor of 10 at worst
        next_report = wall0 + 30.0
        try:
            while sitl.alive() and time.monotonic() < deadline:
                time.sleep(sample_interval_s)
                rss = (_rss_kb(ap.pid), _rss_kb(sitl.pid))
                sim = _last_time_in_csv(files["truth"])
                if None not in rss and sim is not None:
                    samples.append((time.monotonic() - wall0, sim) + rss)
                if progress and time.monotonic() >= next_report and samples:
                    next_report += 30.0
                    w, t, a, b = samples[-1]
                    print(f"[soak] t = {t / 3600:.2f} h of {hours:g} h, wall {w:.0f} s, RSS "
                          f"autopilot {a / 1024:.1f} MB, SITL {b / 1024:.1f} MB",
                          file=sys.stderr, flush=True)
            finished = not sitl.alive() and sitl.proc.returncode == 0
        finally:
            sitl.stop()
            ap.stop()
        wall = time.monotonic() - wall0
        ap_stats = _read_json(files["stats"])
        sitl_stats = _read_json(files["sitl_stats"])
        reached = sum(1 for line in ap.output().splitlines() if "reached waypoint" in line)
        log_mb = sum(os.path.getsize(files[k]) for k in ("log", "truth")) / 1e6
    if not samples:
        raise RuntimeError("soak: no memory samples (the processes did not run)")
    base = next((s for s in samples if s[1] >= warmup), samples[-1])
    end = samples[-1]
    after = [s for s in samples if s[1] >= warmup]
    mb = 1.0 / 1024.0
    tenth = [s for s in samples if s[1] <= 0.1 * duration]
    last_tenth = [s for s in samples if s[1] >= 0.9 * duration]

    def rtf(window):
        if len(window) < 2 or window[-1][0] <= window[0][0]:
            return None
        return round((window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0]), 1)

    def timing(stats, key, part):
        value = (stats.get(part) or {}).get(key)
        return None if value is None else round(value, 3)

    slope = _slope([s[1] / 3600.0 for s in after], [(s[2] + s[3]) * mb for s in after])
    return {
        "soak_rss_growth_mb": round((end[2] + end[3] - base[2] - base[3]) * mb, 2),
        "soak_rss_growth_autopilot_mb": round((end[2] - base[2]) * mb, 2),
        "soak_rss_growth_sitl_mb": round((end[3] - base[3]) * mb, 2),
        "soak_rss_slope_mb_per_h": None if slope is None else round(slope, 3),
        "soak_rss_start_mb": round((base[2] + base[3]) * mb, 1),
        "soak_rss_end_mb": round((end[2] + end[3]) * mb, 1),
        "soak_rss_peak_mb": round(max(s[2] + s[3] for s in samples) * mb, 1),
        "soak_warmup_s": warmup,
        "soak_step_p50_ms_start": timing(ap_stats, "step_p50_ms", "start"),
        "soak_step_p50_ms_end": timing(ap_stats, "step_p50_ms", "end"),
        "soak_step_p99_ms_start": timing(ap_stats, "step_p99_ms", "start"),
        "soak_step_p99_ms_end": timing(ap_stats, "step_p99_ms", "end"),
        "soak_latency_p50_ms_start": timing(sitl_stats, "latency_p50_ms", "start"),
        "soak_latency_p50_ms_end": timing(sitl_stats, "latency_p50_ms", "end"),
        "soak_latency_p99_ms_start": timing(sitl_stats, "latency_p99_ms", "start"),
        "soak_latency_p99_ms_end": timing(sitl_stats, "latency_p99_ms", "end"),
        "soak_rtf_start": rtf(tenth),
        "soak_rtf_end": rtf(last_tenth),
        "soak_sim_hours": round(end[1] / 3600.0, 3),
        "soak_completed": finished,
        "soak_wall_s": round(wall, 1),
        "soak_missed_frames": sitl_stats.get("missed_frames"),
        "soak_waypoints_reached": reached,
        "soak_log_mb": round(log_mb, 1),
        # About 40 samples of (simulated s, autopilot MB, SITL MB), for a plot of the run.
        "soak_rss_trace": [(round(s[1], 1), round(s[2] * mb, 2), round(s[3] * mb, 2))
                           for s in samples[::max(1, len(samples) // 40)]],
    }


def _stored_mission(sc, tmp):
    """A state directory in ``tmp`` holding the scenario's waypoints as the stored mission (what
    ``python -m autopilot --auto`` sails); returns its path."""
    from mavlink_bridge.mission import MissionStore
    from tools.mission import load_mission_file
    from tools.scenario import export_waypoints

    state = os.path.join(tmp, "state")
    os.makedirs(state, exist_ok=True)
    waypoints = export_waypoints(sc, os.path.join(tmp, f"{sc.name}.waypoints"))
    MissionStore(os.path.join(state, "mission.json")).replace(load_mission_file(waypoints).items, 0)
    return state


def _cpu_ticks(pid):
    """User + system CPU time of a process so far, clock ticks (/proc/PID/stat fields 14, 15)."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()   # the name, in parentheses, may hold spaces
    return int(fields[11]) + int(fields[12])


#: Footprint: the longest wall time allowed for the processes to start and the autopilot to arm
#: (imports, first fixes, pre-arm checks), s.
FOOTPRINT_START_TIMEOUT_S = 90.0
#: Footprint: wall time sailed after arming before the autopilot is measured (the first leg's
#: tables built, telemetry streaming), s.
FOOTPRINT_SETTLE_S = 10.0
#: Footprint: the real-time window over which the autopilot's CPU time is measured, s.
FOOTPRINT_WINDOW_S = 30.0


def bench_footprint(rate_hz=10.0, settle_s=FOOTPRINT_SETTLE_S, window_s=FOOTPRINT_WINDOW_S):
    """The autopilot's footprint on the real link, in real time: memory and CPU load.

    The SITL sails the rectangle in real time at ``rate_hz`` over loopback UDP; the autopilot
    (its stored mission, ``--auto``, a GCS link streaming telemetry) flies it. From
    ``settle_s`` of wall time after it armed, its CPU time (``/proc/PID/stat``, user + system) is
    taken over ``window_s`` of wall time, and its resident memory (/proc/PID/status) at the end.

    Returns
    -------
    dict
        ``footprint_autopilot_rss_mb`` (``VmRSS`` after the window; target <= 60),
        ``footprint_autopilot_rss_peak_mb`` (``VmHWM``), ``footprint_autopilot_cpu_fraction``
        (CPU s per wall s of the window; target <= 0.2 of one core),
        ``footprint_sitl_rss_mb``, ``footprint_sitl_cpu_fraction``, ``footprint_rate_hz``,
        ``footprint_window_s``, ``footprint_dialect_compiled`` (the generated dialect's
        bytecode was already cached; it is compiled here otherwise, as an installation does:
        importing its 2 MB of source costs the process about 80 MB more).
    """
    import compileall
    import importlib.util
    import tempfile

    from tools.hil import ManagedProcess, free_udp_port, python_module, wait_for
    from tools.scenario import load_scenario

    spec = importlib.util.find_spec("mavlink_bridge.dialect.sailboat")
    cached = os.path.exists(importlib.util.cache_from_source(spec.origin))
    if not cached:
        compileall.compile_file(spec.origin, quiet=1)
    sc = load_scenario(RECTANGLE)
    tick = os.sysconf("SC_CLK_TCK")
    with tempfile.TemporaryDirectory() as tmp:
        state = _stored_mission(sc, tmp)
        port = free_udp_port()
        ap = ManagedProcess("autopilot", python_module(
            "autopilot", "--vehicle", f"udpout:127.0.0.1:{port}", "--gcs",
            f"udpout:127.0.0.1:{free_udp_port()}", "--state-dir", state, "--rate", rate_hz,
            "--home", f"{sc.home_lat_deg},{sc.home_lon_deg}", "--auto"),
            os.path.join(tmp, "ap.out"))
        sitl = ManagedProcess("sitl", python_module(
            "sitl", "--scenario", RECTANGLE, "--vehicle", f"udpin:127.0.0.1:{port}", "--rate",
            rate_hz, "--max-time", settle_s + window_s + 60.0), os.path.join(tmp, "sitl.out"))
        try:
            armed = wait_for(lambda: "autopilot: armed" in ap.output() or not sitl.alive(),
                             FOOTPRINT_START_TIMEOUT_S, interval=0.2)
            time.sleep(settle_s)
            if not (armed and ap.alive() and sitl.alive()):
                raise RuntimeError("footprint: the autopilot did not arm and sail:\n"
                                   + ap.output() + sitl.output())
            ticks0 = _cpu_ticks(ap.pid), _cpu_ticks(sitl.pid)
            wall0 = time.monotonic()
            time.sleep(window_s)
            ticks1 = _cpu_ticks(ap.pid), _cpu_ticks(sitl.pid)
            wall = time.monotonic() - wall0
            rss = _rss_kb(ap.pid), _rss_kb(sitl.pid)
            peak = _status_kb(ap.pid, "VmHWM")
        finally:
            sitl.stop()
            ap.stop()
    mb = 1.0 / 1024.0
    return {
        "footprint_autopilot_rss_mb": round(rss[0] * mb, 1),
        "footprint_autopilot_rss_peak_mb": round(peak * mb, 1),
        "footprint_autopilot_cpu_fraction": round((ticks1[0] - ticks0[0]) / tick / wall, 3),
        "footprint_sitl_rss_mb": round(rss[1] * mb, 1),
        "footprint_sitl_cpu_fraction": round((ticks1[1] - ticks0[1]) / tick / wall, 3),
        "footprint_rate_hz": rate_hz,
        "footprint_window_s": round(wall, 1),
        "footprint_dialect_compiled": cached,
    }


def _read_json(path):
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return {}
