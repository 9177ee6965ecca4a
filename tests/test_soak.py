"""Soak and memory (issue 6; docs/faults.md): the CI version of ``python -m tools.bench soak``
(20 simulated minutes instead of 4 hours) and the fixed-memory timing statistics it relies on."""
import math
import random
import sys

from autopilot.process import LoopStats
from sitl.process import LatencyStats
from tools.bench import bench_soak

#: Simulated length of the CI run, min (the benchmark's default is 4 h), and its warm-up, s: the
#: autopilot's memory settles in the first ~640 s (0.7 MB), which a 300 s warm-up extrapolated
#: to 4 hours as 4.4-5.8 MB; after it the slope is flat (0.006 MB/h over an hour).
SOAK_MINUTES = 30
WARMUP_S = 900.0
#: The issue's memory target for the 4-hour run, MB.
TARGET_MB = 5.0
#: The benchmark's run length the target applies to, h.
TARGET_HOURS = 4.0


def test_soak_30_simulated_minutes_memory_and_timing_bounded():
    """30 simulated minutes in lockstep with gusts and waves: both processes' resident memory
    grows by at most the 4-hour target, and its slope after the warm-up, extrapolated to 4
    hours, stays within it too; every frame answered; the loop's timing at the end close to
    that at the start."""
    r = bench_soak(hours=SOAK_MINUTES / 60.0, sample_interval_s=0.2, progress=False,
                   warmup_s=WARMUP_S)
    projected = r["soak_rss_slope_mb_per_h"] * (TARGET_HOURS - r["soak_warmup_s"] / 3600.0)
    print(f"soak {SOAK_MINUTES} min simulated in {r['soak_wall_s']:.0f} s: RSS growth "
          f"{r['soak_rss_growth_mb']:.2f} MB (autopilot {r['soak_rss_growth_autopilot_mb']:.2f}, "
          f"SITL {r['soak_rss_growth_sitl_mb']:.2f}) after a {r['soak_warmup_s']:.0f} s warm-up, "
          f"slope {r['soak_rss_slope_mb_per_h']:.3f} MB/h -> {projected:.2f} MB in 4 h; step "
          f"p50 {r['soak_step_p50_ms_start']:.3f} -> {r['soak_step_p50_ms_end']:.3f} ms, "
          f"latency p50 {r['soak_latency_p50_ms_start']:.3f} -> "
          f"{r['soak_latency_p50_ms_end']:.3f} ms; RTF {r['soak_rtf_start']} -> "
          f"{r['soak_rtf_end']}; {r['soak_waypoints_reached']} waypoints; "
          f"{r['soak_log_mb']:.1f} MB of logs on disk", file=sys.stderr)
    assert r["soak_completed"] and r["soak_missed_frames"] == 0
    assert abs(r["soak_sim_hours"] - SOAK_MINUTES / 60.0) < 0.01
    assert r["soak_waypoints_reached"] >= 2
    assert r["soak_rss_growth_mb"] <= TARGET_MB
    assert projected <= TARGET_MB
    # Loose: the timing must not degrade with the run's length (a list growing per step would).
    assert r["soak_step_p50_ms_end"] <= 3.0 * r["soak_step_p50_ms_start"] + 0.5
    assert r["soak_latency_p50_ms_end"] <= 3.0 * r["soak_latency_p50_ms_start"] + 0.5


def test_loop_stats_memory_is_fixed_and_summaries_are_right():
    """After 50,000 steps the autopilot's loop statistics hold 2 x 3,000 samples per series;
    the whole-run rate and maximum jitter are exact, the windows are the first and last."""
    stats = LoopStats()
    period = 0.1
    t = 0.0
    for k in range(50_000):
        duration = 0.001 if k < 25_000 else 0.002
        stats.record(t, t + duration, period)
        t += period + (0.004 if k == 30_000 else 0.0)
    s = stats.summary(period)
    assert len(stats.intervals) == len(stats.durations) == stats.window == 3000
    assert len(stats.first_intervals) == len(stats.first_durations) == 3000
    assert s["steps"] == 50_000 and s["overruns"] == 0
    assert math.isclose(s["rate_hz"], 49_999 / (49_999 * period + 0.004), rel_tol=1e-9)
    assert math.isclose(s["jitter_max_ms"], 4.0, rel_tol=1e-6)
    assert math.isclose(s["start"]["step_p50_ms"], 1.0, rel_tol=1e-6)
    assert math.isclose(s["end"]["step_p50_ms"], 2.0, rel_tol=1e-6)


def test_latency_stats_memory_is_fixed_and_percentiles_within_one_percent():
    """The SITL's lockstep latency statistics: fixed-size histogram and windows; whole-run
    percentiles within the 1 % bin width of the exact ones."""
    rng = random.Random(6)
    values = [rng.lognormvariate(math.log(5e-4), 0.5) for _ in range(40_000)]
    stats = LatencyStats()
    bins = len(stats.bins)
    for v in values:
        stats.add(v)
    exact = sorted(values)
    s = stats.summary()
    assert len(stats.bins) == bins and len(stats.first) == len(stats.recent) == 3000
    assert math.isclose(s["latency_p50_ms"], 1000 * exact[20_000], rel_tol=0.01)
    assert math.isclose(s["latency_p99_ms"], 1000 * exact[39_600], rel_tol=0.01)
    assert s["latency_max_ms"] == 1000 * exact[-1]
    assert s["start"]["frames"] == s["end"]["frames"] == 3000
    assert s["end"]["latency_max_ms"] == 1000 * max(values[-3000:])
