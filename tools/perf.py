"""Where the time goes: a profile of the in-process and the two-process runs by component, the
vehicle link's floor, and ``docs/performance.md`` written from them.

``python -m tools.bench profile`` runs everything here and rewrites ``docs/performance.md``;
``python -m tools.bench link`` measures the link floor alone.

- :func:`profile_in_process`: the rectangle in this process under ``cProfile``, every
  function's own time attributed to a component (:func:`component_of`).
- :func:`profile_processes`: the rectangle through the two processes in lockstep over loopback
  UDP, each process under ``cProfile`` (``python -m tools.perf profiled``), attributed the same
  way; the time a process spends blocked in ``select`` or ``recvfrom`` waiting for the other is
  its own row, and the start-up (imports, tables, the scenario) another.
- :func:`link_floor`: what the vehicle link alone costs per control step: the same messages up
  (GPS_INPUT, ATTITUDE, SAILBOAT_APPARENT_WIND, ACTUATOR_OUTPUT_STATUS and the frame's end
  marker) and one HIL_ACTUATOR_CONTROLS down, packed and parsed by pymavlink, between two
  processes over loopback UDP, nothing computed: the fastest a lockstep pair could run.

Attribution: a function of the project or of pymavlink has its own time counted to its
component; a built-in, a numpy function or a shared ``navlib`` helper has no component of its
own, and its time goes to its callers' components in proportion to the time each call edge
took (``pstats`` keeps the per-caller times). The profiler's own overhead inflates small
functions, so the shares are a guide to where the time goes; the speed figures themselves come
from the un-profiled benchmarks (``tools.bench``).
"""
from __future__ import annotations

import os
import pstats
import socket
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RECTANGLE = os.path.join(ROOT, "missions", "paper_rectangle.yaml")
REPORT = os.path.join(ROOT, "docs", "performance.md")

#: (path inside the repository or a package, function name or None for any, component); the
#: first match wins. Files not listed, built-ins, numpy and navlib inherit their callers'.
COMPONENT_RULES = (
    ("~", "<built-in method select.select>", "waiting for the other process"),
    ("~", "<method 'recvfrom' of '_socket.socket' objects>", "waiting for the other process"),
    ("<frozen", None, "start-up (imports, tables, scenario)"),
    ("/yaml/", None, "start-up (imports, tables, scenario)"),
    ("/scipy/", None, "start-up (imports, tables, scenario)"),
    ("sitl/boat.py", None, "start-up (imports, tables, scenario)"),
    ("sitl/scenario.py", None, "start-up (imports, tables, scenario)"),
    ("autopilot/gains_io.py", None, "start-up (imports, tables, scenario)"),
    ("sitl/plant.py", None, "plant (RK4, forces)"),
    ("sitl/tables.py", None, "plant (RK4, forces)"),
    ("sitl/waves.py", None, "waves"),
    ("sitl/wind.py", None, "wind"),
    ("sitl/environment.py", None, "wind"),
    ("sitl/sensors.py", None, "sensors"),
    ("sitl/actuators.py", None, "servos"),
    ("sitl/simulation.py", None, "simulation step glue"),
    ("sitl/truth_log.py", None, "logging"),
    ("sitl/process.py", "measurement_to_record", "records (build, validate, encode, decode)"),
    ("sitl/process.py", "feedback_record", "records (build, validate, encode, decode)"),
    ("sitl/process.py", "_wait_readable", "socket I/O"),
    ("sitl/process.py", None, "process loop"),
    ("sitl/ardupilot_json.py", None, "process loop"),
    ("autopilot/navigation.py", None, "navigation"),
    ("autopilot/ilos.py", None, "guidance"),
    ("autopilot/guidance", None, "guidance"),
    ("autopilot/baseline_guidance.py", None, "guidance"),
    ("autopilot/seamanship.py", None, "guidance"),
    ("autopilot/path.py", None, "guidance"),
    ("autopilot/polar.py", None, "guidance"),
    ("autopilot/mission_plan.py", None, "guidance"),
    ("autopilot/paper_controller.py", None, "controller"),
    ("autopilot/controller.py", None, "controller"),
    ("autopilot/fuzzy.py", None, "controller"),
    ("autopilot/baseline.py", None, "controller"),
    ("autopilot/core.py", None, "autopilot core (modes, failsafes)"),
    ("autopilot/types.py", None, "autopilot core (modes, failsafes)"),
    ("autopilot/modes.py", None, "autopilot core (modes, failsafes)"),
    ("autopilot/gcs", None, "ground-station side"),
    ("mavlink_bridge/gcs", None, "ground-station side"),
    ("mavlink_bridge/mission", None, "ground-station side"),
    ("mavlink_bridge/param", None, "ground-station side"),
    ("mavlink_bridge/statustext.py", None, "ground-station side"),
    ("autopilot/process.py", "_after_step", "logging"),
    ("autopilot/process.py", "_wait", "socket I/O"),
    ("autopilot/process.py", None, "process loop"),
    ("autopilot/vehicle_adapter.py", None, "process loop"),
    ("mavlink_bridge/vehicle_link.py", None, "records (build, validate, encode, decode)"),
    ("mavlink_bridge/vehicle_records.py", None, "records (build, validate, encode, decode)"),
    ("tools/run.py", "deliver", "records (build, validate, encode, decode)"),
    ("tools/run.py", "quantised_command", "records (build, validate, encode, decode)"),
    ("tools/run.py", "add", "logging"),
    ("tools/run.py", "run_in_process", "process loop"),
    ("tools/metrics.py", None, "logging"),
    ("mavlink_bridge/contract_frames.py", None, "contract frames parsed (without pymavlink)"),
    ("mavlink_bridge/dialect/", None, "MAVLink pack and parse (pymavlink)"),
    ("pymavlink/", None, "MAVLink pack and parse (pymavlink)"),
    ("mavlink_bridge/transports.py", None, "socket I/O"),
    ("mavlink_bridge/links.py", None, "link layer (framing, peers)"),
    ("mavlink_bridge/signing.py", None, "link layer (framing, peers)"),
)
STARTUP = "start-up (imports, tables, scenario)"
#: The order of the rows in the tables.
COMPONENTS = ("plant (RK4, forces)", "waves", "wind", "sensors", "servos", "simulation step glue",
              "navigation", "guidance", "controller", "autopilot core (modes, failsafes)",
              "records (build, validate, encode, decode)", "MAVLink pack and parse (pymavlink)",
              "contract frames parsed (without pymavlink)",
              "link layer (framing, peers)", "socket I/O", "logging", "ground-station side",
              "process loop", "start-up (imports, tables, scenario)", "other",
              "waiting for the other process")


def component_of(filename: str, function: str):
    """The component of one profiled function, or None when it inherits its callers'."""
    name = filename.replace(os.sep, "/")
    for fragment, func, component in COMPONENT_RULES:
        if fragment in name and (func is None or func == function):
            return component
    if name == "~" or "/numpy/" in name or "/navlib/" in name or name.startswith("<"):
        return None
    return "other"


def attribute(stats: pstats.Stats) -> dict:
    """CPU seconds per component from a ``pstats.Stats`` (see the module docstring)."""
    raw = stats.stats          # func -> (cc, nc, tt, ct, callers{caller: (cc, nc, tt, ct)})
    memo = {}

    def shares(func, depth=0):
        """{component: fraction} that one function's own time goes to."""
        if func in memo:
            return memo[func]
        own = component_of(func[0], func[2])
        if own is not None or depth > 30:
            result = {own or "other": 1.0}
        else:
            callers = raw.get(func, (0, 0, 0.0, 0.0, {}))[4]
            weights = {c: max(edge[2] + edge[3], 1e-12) for c, edge in callers.items()}
            total = sum(weights.values())
            result = {}
            if not total:
                result = {"other": 1.0}
            for caller, weight in weights.items():
                for comp, frac in shares(caller, depth + 1).items():
                    result[comp] = result.get(comp, 0.0) + frac * weight / total
        memo[func] = result
        return result

    seconds = {}
    for func, (_, _, own_time, _, _) in raw.items():
        for comp, frac in shares(func).items():
            seconds[comp] = seconds.get(comp, 0.0) + own_time * frac
    return seconds


def _run_profiled(out_path, module, argv):
    """``python -m tools.perf profiled OUT MODULE ARGS...``: run a module as ``__main__`` under
    cProfile with a CPU-time clock and write the statistics at its exit (a SIGTERM that the
    module handles ends it normally)."""
    import cProfile
    import runpy

    profiler = cProfile.Profile()
    sys.argv = [module] + list(argv)
    code = 0
    profiler.enable()
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 0
    finally:
        profiler.disable()
        profiler.dump_stats(out_path)
    return code


def profile_in_process(max_time_s=600.0):
    """The rectangle's first ``max_time_s`` s in process under cProfile: CPU seconds per component,
    the control steps, and the run's real-time factor under the profiler."""
    import cProfile

    from tools.run import run_in_process
    from tools.scenario import load_scenario

    sc = load_scenario(RECTANGLE)
    profiler = cProfile.Profile()
    profiler.enable()
    run = run_in_process(sc, max_time_s=max_time_s)
    profiler.disable()
    seconds = attribute(pstats.Stats(profiler))
    return {"seconds": seconds, "sim_time_s": run["sim_time_s"],
            "steps": int(round(run["sim_time_s"] * sc.control_rate_hz)),
            "profiled_rtf": run["real_time_factor"]}


def profile_processes(max_time_s=300.0):
    """The rectangle's first ``max_time_s`` s through the two processes (lockstep UDP), each under
    cProfile: per process, CPU seconds per component and its wall and CPU time."""
    import tools.hil
    from tools.run import run_processes
    from tools.scenario import load_scenario

    sc = load_scenario(RECTANGLE)
    original = tools.hil.python_module
    with tempfile.TemporaryDirectory() as tmp:
        def profiled_module(module, *args):
            return [sys.executable, "-m", "tools.perf", "profiled",
                    os.path.join(tmp, f"{module}.prof"), module, *[str(a) for a in args]]

        tools.hil.python_module = profiled_module
        try:
            run = run_processes(sc, json_path=os.path.join(tmp, "rect.json"),
                                max_time_s=max_time_s)
        finally:
            tools.hil.python_module = original
        out = {"sim_time_s": run["sim_time_s"],
               "steps": int(round(run["sim_time_s"] * sc.control_rate_hz))}
        sitl_stats = run["processes"].get("sitl_stats", {})
        out["profiled_rtf"] = sitl_stats.get("real_time_factor")
        out["wall_s"] = sitl_stats.get("wall_time_s")
        for name in ("sitl", "autopilot"):
            path = os.path.join(tmp, f"{name}.prof")
            if os.path.exists(path):
                stats = pstats.Stats(path)
                out[name] = {"seconds": attribute(stats), "cpu_s": stats.total_tt}
    return out


# ------------------------------------------------------------------------------ the link floor
def _floor_messages(mav):
    """The messages of one lockstep frame, up (SITL -> autopilot) and down."""
    from mavlink_bridge.dialect import sailboat as mavlink

    up = [mavlink.MAVLink_gps_input_message(
              123456789, 0, 0, 0, 0, 3, 388700000, 1215300000, 0.0, 65535.0, 65535.0, 3.1, 2.2,
              0.0, 0.0, 2.1, 0.0, 12, 0),
          mavlink.MAVLink_attitude_message(123456, 0.1, 0.0, 1.2, 0.01, 0.0, 0.02),
          mavlink.MAVLink_sailboat_apparent_wind_message(123456789, 9.5, 0.7),
          mavlink.MAVLink_actuator_output_status_message(123456789, 0x19, [0.1] * 32),
          mavlink.MAVLink_sailboat_frame_end_message(123456789, 1234)]
    down = mavlink.MAVLink_hil_actuator_controls_message(123456789, [0.2] * 16, 0, 1234 << 32)
    return up, down


def _echo(port):
    """``python -m tools.perf echo PORT``: the autopilot's side of the floor. Parses every
    datagram and answers each frame-end marker with one actuator message; exits after 5 s of
    silence."""
    from mavlink_bridge.dialect import sailboat as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    _, down = _floor_messages(mav)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", int(port)))
    sock.settimeout(5.0)
    frame_end = mavlink.MAVLINK_MSG_ID_SAILBOAT_FRAME_END
    while True:
        try:
            data, addr = sock.recvfrom(2048)
        except socket.timeout:
            return 0
        if data == b"stop":
            return 0
        for message in mav.parse_buffer(data) or ():
            if message.get_msgId() == frame_end:
                sock.sendto(down.pack(mav), addr)
                mav.seq = (mav.seq + 1) % 256


def link_floor(frames=3000, control_period_s=0.1):
    """The vehicle link's cost per control step with nothing computed (see the module docstring).

    Returns
    -------
    dict
        ``link_floor_step_us`` (median wall time of one frame: five messages packed and sent,
        the answer received and parsed, over two processes), ``link_floor_rtf`` (the real-time
        factor a lockstep pair could reach at ``control_period_s`` per frame),
        ``link_floor_frames``.
    """
    from mavlink_bridge.dialect import sailboat as mavlink
    from tools.hil import free_udp_port

    port = free_udp_port()
    child = subprocess.Popen([sys.executable, "-m", "tools.perf", "echo", str(port)], cwd=ROOT)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(5.0)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    up, _ = _floor_messages(mav)
    target = ("127.0.0.1", port)
    clock = time.perf_counter_ns
    samples = []
    try:
        deadline = time.monotonic() + 20.0
        while True:                     # wait for the child's socket: first answer
            sock.sendto(up[-1].pack(mav), target)
            try:
                sock.recvfrom(2048)
                break
            except socket.timeout:
                if time.monotonic() > deadline:
                    raise RuntimeError("link floor: the echo process did not answer") from None
        for _ in range(frames):
            t0 = clock()
            for message in up:
                sock.sendto(message.pack(mav), target)
                mav.seq = (mav.seq + 1) % 256
            data, _ = sock.recvfrom(2048)
            mav.parse_buffer(data)
            samples.append(clock() - t0)
        sock.sendto(b"stop", target)
    finally:
        sock.close()
        try:
            child.wait(10)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
    step_us = statistics.median(samples[100:]) / 1000.0
    return {"link_floor_step_us": round(step_us, 1),
            "link_floor_rtf": round(control_period_s * 1e6 / step_us, 1),
            "link_floor_frames": frames}


# ------------------------------------------------------------------------------ the report
def _table(rows, total_s, steps, title):
    lines = [f"| {title} | CPU share | us per control step |", "| --- | --- | --- |"]
    for comp in COMPONENTS:
        s = rows.get(comp, 0.0)
        if s <= 0.0:
            continue
        lines.append(f"| {comp} | {100.0 * s / total_s:.1f} % | {1e6 * s / steps:.1f} |")
    lines.append(f"| **total** | 100 % | **{1e6 * total_s / steps:.1f}** |")
    return lines


def write_report(results, path=REPORT):
    """``docs/performance.md`` from :func:`profile_all`'s results."""
    ip, pp, bench = results["in_process"], results["processes"], results["bench"]
    seconds_ip = dict(ip["seconds"])
    startup_ip = seconds_ip.pop(STARTUP, 0.0)
    total_ip = sum(seconds_ip.values())
    lines = [
        "# Performance: where the time goes",
        "",
        "Written by `python -m tools.bench profile` (`tools/perf.py`); do not edit by hand. The",
        "profiles run under `cProfile`, so small functions are inflated by",
        "the profiler's own cost: read the shares as where the time goes, and take the speeds from",
        "the un-profiled figures at the end. Built-ins, numpy and `navlib` helpers count to the",
        "component that called them.",
        "",
        f"Profiled tree: {results.get('commit', 'unknown')}.",
        "",
        f"Machine: {os.cpu_count()} cores, 1-minute load average {results['load_avg']:.1f} at the",
        "start (other jobs on the cores lower every figure; compare figures of one run).",
        "",
        f"## In process (`tools.run --in-process`), the rectangle's first {ip['sim_time_s']:.0f} s",
        "",
        f"{ip['steps']} control steps (10 Hz; two physics steps each), profiled real-time factor "
        f"{ip['profiled_rtf']:.0f}.",
        "",
        *_table(seconds_ip, total_ip, ip["steps"], "component"),
        "",
        f"Not in the table: start-up (the simulation's tables) {startup_ip:.1f} s.",
        "",
        f"## Two processes in lockstep over loopback UDP, the rectangle's first "
        f"{pp['sim_time_s']:.0f} s",
        "",
        f"{pp['steps']} frames; profiled real-time factor {pp['profiled_rtf'] or 0:.0f}.",
        "",
    ]
    for name in ("sitl", "autopilot"):
        part = pp.get(name)
        if not part:
            lines += [f"({name}: no profile written)", ""]
            continue
        seconds = dict(part["seconds"])
        waiting = seconds.pop("waiting for the other process", 0.0)
        startup = seconds.pop(STARTUP, 0.0)
        total = sum(seconds.values())
        lines += [f"### {name} process", "",
                  *_table(seconds, total, pp["steps"], "component"), "",
                  f"Not in the table: waiting for the other process (in `select` and `recvfrom`) "
                  f"{waiting:.1f} s, start-up (imports, tables, scenario) {startup:.1f} s, of the "
                  f"profiled {waiting + startup + total:.1f} s.", ""]
    lines += [
        "## The un-profiled figures of the same run (`tools.bench`)",
        "",
        "| figure | value |",
        "| --- | --- |",
        *[f"| `{k}` | {v} |" for k, v in bench.items()],
        "",
        "`link_floor_*`: the vehicle link alone (five messages up per frame: GPS_INPUT, ATTITUDE,",
        "SAILBOAT_APPARENT_WIND, ACTUATOR_OUTPUT_STATUS and the frame-end marker, one",
        "HIL_ACTUATOR_CONTROLS down, pymavlink over loopback UDP between two processes, nothing",
        "computed); `hil_fraction_of_floor` = `hil_rtf` / `link_floor_rtf`.",
        "",
        f"The simulator's physics step ran on the `{bench.get('plant_backend', '?')}` backend "
        "(`sitl.accel`: numba compiles the plant's own derivative and RK4 closures when the",
        "`fast` extra is installed; `SITL_PLANT_BACKEND=python` runs the closures as Python).",
        "The two give the same states to the last bit (tests/test_plant.py compares them over",
        "3000 random states); `plant_step_python_us` is the pure-Python step of the same run.",
        "",
    ]
    lines += _footprint_section(results.get("footprint"))
    lines += _comparison_section(results.get("baseline"), {**bench, **(results.get("footprint") or {})})
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines))
    return path


def _footprint_section(figures):
    """The autopilot's footprint (``tools.bench footprint``), anchor ``footprint``."""
    lines = ["## Footprint", ""]
    if not figures:
        return lines + ["(not measured in this run: `python -m tools.bench footprint`)", ""]
    return lines + [
        f"The autopilot process on the real link (loopback UDP, the SITL in real time at "
        f"{figures['footprint_rate_hz']:g} Hz, a GCS link streaming telemetry), sailing the "
        "rectangle: resident memory from /proc/PID/status after start-up, CPU time from "
        f"/proc/PID/stat over {figures['footprint_window_s']:g} s of wall time "
        "(`python -m tools.bench footprint`). Targets: at most 60 MB and 0.2 of one core.",
        "",
        "| figure | value |",
        "| --- | --- |",
        *[f"| `{k}` | {v} |" for k, v in figures.items()],
        "",
        "What the autopilot does not load: `pymavlink.mavutil` (its UDP links are plain sockets,",
        "`mavlink_bridge/transports.py`; mavutil is imported only for TCP and pyserial links),",
        "and with it numpy and pymavlink's two complete \"all\" dialects, about 40 MB; nor scipy",
        "or matplotlib (tests/test_fast_paths.py checks the imports). The generated dialect is",
        "loaded once, from its bytecode: `make venv` compiles it, as an installation does;",
        "compiled at every start (no cached bytecode, `PYTHONDONTWRITEBYTECODE`) its 2 MB of",
        "source cost the process about 80 MB more.",
        "",
    ]


#: Figures of the before/after table, with how to read them (higher or lower is better).
COMPARED = (("plant_step_us", "lower"), ("plant_step_python_us", "lower"),
            ("control_step_us", "lower"),
            ("inprocess_cpu_rtf", "higher"), ("inprocess_rtf", "higher"),
            ("hil_cpu_rtf", "higher"), ("hil_rtf", "higher"), ("link_floor_rtf", "higher"),
            ("hil_fraction_of_floor", "higher"), ("footprint_autopilot_rss_mb", "lower"),
            ("footprint_autopilot_cpu_fraction", "lower"),
            ("campaign_runs_per_core_minute_1", "higher"),
            ("campaign_runs_per_core_minute", "higher"))


def _comparison_section(baseline, now):
    """Before/after table: ``baseline`` holds the same benchmarks run on the tree before the
    speed work, on this machine in the same session (``--baseline FILE``)."""
    if not baseline:
        return []
    lines = ["## Before and after", "",
             f"Before: {baseline.get('tree', 'the tree before the speed work')}, measured on "
             "this machine with the same commands as the figures above (other jobs",
             "on the cores in both). The CPU-time figures (`*_cpu_rtf`: simulated s per CPU s)",
             "are the ones to compare; the wall-clock ones and the per-step medians move with",
             "the machine's load.", "",
             "| figure | before | after | better when |", "| --- | --- | --- | --- |"]
    for key, better in COMPARED:
        if key in baseline and key in now:
            lines.append(f"| `{key}` | {baseline[key]} | {now[key]} | {better} |")
    return lines + [""]


def _commit():
    """The profiled tree's commit (``+ changes`` when the work tree differs), or "unknown"."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                              capture_output=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, text=True,
                               capture_output=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (head + (" + changes" if dirty else "")) if head else "unknown"


def profile_all(in_process_s=600.0, processes_s=300.0, path=REPORT, baseline=None):
    """Profile both runs, measure the plain figures and the footprint, write
    ``docs/performance.md``; returns the plain figures. ``baseline``: the same figures of an
    earlier tree (a dict, ``tree`` naming it), for the before/after table."""
    from tools import bench

    results = {"load_avg": os.getloadavg()[0], "commit": _commit(), "baseline": baseline}
    results["in_process"] = profile_in_process(in_process_s)
    results["processes"] = profile_processes(processes_s)
    figures = {}
    figures.update(bench.bench_plant())
    figures.update(bench.bench_control())
    figures.update(bench.bench_hil_rtf())
    figures.update(bench.bench_campaign())
    results["bench"] = figures
    results["footprint"] = bench.bench_footprint()
    write_report(results, path)
    figures["performance_report"] = os.path.relpath(path, ROOT)
    return figures


def main(argv):
    if len(argv) >= 2 and argv[0] == "echo":
        return _echo(argv[1])
    if len(argv) >= 3 and argv[0] == "profiled":
        return _run_profiled(argv[1], argv[2], argv[3:])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
