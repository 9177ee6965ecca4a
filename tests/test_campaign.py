"""Envelope campaigns (tools.campaign, docs/campaigns.md): engines, resume, failures, spec
validation, report. Real runs of the in-process closed loop on a 300 m leg (about half a second
each); the whole file takes well under a minute on 2 cores."""
from __future__ import annotations

import contextlib
import copy
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

pytest.importorskip("pyarrow")
pytest.importorskip("distributed")

from tools.campaign import (CampaignError, SpecError, auto_sea_state,  # noqa: E402
                            canonical_rows, expand, parse_spec, read_table, run_campaign)
from tools.campaign.__main__ import main as campaign_main  # noqa: E402
from tools.campaign.report import make_report  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHORT = os.path.join(ROOT, "missions", "campaigns", "short_leg.yaml")
LONG = os.path.join(ROOT, "tests", "data", "campaign_long_leg.yaml")

#: 8 runs: both controllers, 2 wind speeds, 2 true-wind angles relative to the leg.
SMALL = {
    "name": "small",
    "scenarios": [SHORT],
    "controllers": ["paper", "baseline"],
    "wind": {"speeds_mps": [7, 10], "directions": {"twa_deg": [60, 120], "leg": 0}},
    "sea_states": [3],
    "gusts": [True],
    "seeds": [1],
}
N_SMALL = 8


def _spec(d=SMALL, **changes):
    d = copy.deepcopy(d)
    d.update(changes)
    return parse_spec(d, path=os.path.join(ROOT, "missions", "campaigns", "test.yaml"))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small spec on the process pool with 2 workers."""
    out = str(tmp_path_factory.mktemp("campaign") / "pool")
    stats = run_campaign(_spec(), out, workers=2)
    assert stats["ran"] == N_SMALL and stats["errors"] == 0
    return out, read_table(out)


def test_expansion_inputs():
    spec = _spec(start_states=["scenario", "port_tack", "starboard_tack", "head_to_wind"],
                 sea_states=["auto"])
    tasks = list(expand(spec))
    assert len(tasks) == N_SMALL * 4
    assert len({t.run_id for t in tasks}) == len(tasks)
    assert [t.index for t in tasks] == list(range(len(tasks)))
    for t in tasks:
        # the leg runs due north, so the wind comes FROM the true-wind angle itself
        assert t.inputs["wind_from_deg"] == t.inputs["wind_dir_deg"]
        assert t.inputs["sea_state"] == auto_sea_state(t.inputs["wind_speed_mps"])
        over = t.scenario[1]
        assert over["environment"]["wind"]["speed_mps"] == t.inputs["wind_speed_mps"]
        ini = over.get("initial_state")
        heading = {"port_tack": 50.0, "starboard_tack": -50.0, "head_to_wind": 0.0}
        if t.inputs["start"] == "scenario":
            assert ini is None
        else:
            want = (t.inputs["wind_from_deg"] + heading[t.inputs["start"]]) % 360.0
            assert ini["heading_deg"] == pytest.approx(want)
            assert ini["surge_mps"] == (0.0 if t.inputs["start"] == "head_to_wind" else 1.0)
    assert (auto_sea_state(0.3), auto_sea_state(8.5), auto_sea_state(12.0)) == (0, 4, 5)
    # the same spec gives the same runs; a parameter set that does not apply to a controller
    # does not duplicate its runs
    assert [t.run_id for t in expand(spec)] == [t.run_id for t in tasks]
    grid = _spec(overrides={"grid": {"gains.paper.k_3": [1.5, 2.5]}})
    ctrl = [t.controller for t in expand(grid)]
    assert ctrl.count("paper") == 8 and ctrl.count("baseline") == 4


def test_pool_and_dask_local_give_identical_tables(reference, tmp_path):
    _, ref = reference
    assert ref.num_rows == N_SMALL
    assert set(ref.column("status").to_pylist()) <= {"completed", "incomplete"}
    assert "leg0_max_abs_xte_m" in ref.column_names and "MAS" in ref.column_names
    out = str(tmp_path / "dask")
    stats = run_campaign(_spec(), out, workers=2, dask="local")
    assert stats["ran"] == N_SMALL
    table = read_table(out)
    assert canonical_rows(table) == canonical_rows(ref)
    # the wall columns are the only ones left out, and they do differ between the two
    assert table.column("wall_time_s").to_pylist() != ref.column("wall_time_s").to_pylist()


def _descendants(pid):
    """The PIDs of a process's children, grandchildren, ... (Linux /proc)."""
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/task/{p}/children", encoding="ascii") as fh:
                kids = [int(k) for k in fh.read().split()]
        except OSError:
            continue
        out.update(kids)
        todo += kids
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="needs Linux /proc")
def test_sigterm_stops_the_campaign_and_its_workers_at_once(tmp_path):
    # Two long runs in flight (the rectangle in light air: minutes of wall time each): SIGTERM
    # must end the campaign and every worker process within seconds, not after the runs.
    spec = dict(SMALL, name="long", scenarios=[os.path.join(ROOT, "missions",
                                                            "paper_rectangle.yaml")],
                controllers=["paper"], wind={"speeds_mps": [4], "directions": {"from_deg": [0]}},
                seeds=[1, 2])
    spec_file = tmp_path / "long.yaml"
    spec_file.write_text(yaml.safe_dump(spec))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT] + sys.path))
    proc = subprocess.Popen([sys.executable, "-m", "tools.campaign", str(spec_file), "--out",
                             str(tmp_path / "out"), "--workers", "2", "--quiet"],
                            cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while len(_descendants(proc.pid)) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.2)
        time.sleep(3.0)                                # the runs are under way
        workers = _descendants(proc.pid)
        assert len(workers) >= 3                       # the forkserver and two workers
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=6) != 0                # within seconds, not after the runs
        deadline = time.monotonic() + 5
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [w for w in workers if _alive(w)], "worker processes outlived the campaign"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for w in _descendants(proc.pid):
            with contextlib.suppress(OSError):
                os.kill(w, signal.SIGKILL)


def test_interrupted_campaign_resumes_without_repeating_or_losing_runs(reference, tmp_path):
    _, ref = reference
    spec_file = tmp_path / "small.yaml"
    spec_file.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT] + sys.path))
    proc = subprocess.Popen([sys.executable, "-m", "tools.campaign", str(spec_file), "--out",
                             str(out), "--workers", "1", "--batch", "2", "--quiet"],
                            cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if os.path.isdir(out / "runs") and read_table(str(out)).num_rows >= 3:
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.1)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)        # the campaign and its workers, at once
        proc.wait()
    before = read_table(str(out))
    assert 3 <= before.num_rows < N_SMALL
    # a part file was written (batch 2) and the journal holds the rest
    assert any(f.startswith("part-") for f in os.listdir(out / "runs"))
    with pytest.raises(CampaignError, match="--resume"):
        run_campaign(_spec(), str(out), workers=2)
    stats = run_campaign(_spec(), str(out), workers=2, resume=True)
    assert stats["skipped"] == before.num_rows
    assert stats["ran"] == N_SMALL - before.num_rows
    after = read_table(str(out))
    ids = after.column("run_id").to_pylist()
    assert len(ids) == len(set(ids)) == N_SMALL
    # the runs recorded before the kill were kept as they were, not run again
    kept = {r["run_id"]: r["worker"] for r in before.to_pylist()}
    assert all(r["worker"] == kept[r["run_id"]] for r in after.to_pylist() if r["run_id"] in kept)
    # and the table is the uninterrupted campaign's (1 worker then 2 against 2 workers)
    assert canonical_rows(after) == canonical_rows(ref)
    # nothing is left to do
    again = run_campaign(_spec(), str(out), workers=2, resume=True)
    assert again["ran"] == 0 and again["skipped"] == N_SMALL


def test_failing_run_is_recorded_and_the_rest_complete(tmp_path):
    spec = _spec(scenarios=[LONG, SHORT], controllers=["paper"],
                 wind={"speeds_mps": [8.5], "directions": {"twa_deg": [90, 100]}},
                 wall_timeout_s=8.0)
    out = str(tmp_path / "fail")
    stats = run_campaign(spec, out, workers=2)
    assert stats["ran"] == 4 and stats["errors"] == 2
    rows = read_table(out).to_pylist()
    long_rows = [r for r in rows if r["scenario"] == "campaign_long_leg"]
    short_rows = [r for r in rows if r["scenario"] == "short_leg"]
    for r in long_rows:
        assert r["status"] == "error"
        assert r["error"].startswith("TimeoutError: wall time limit of 8 s exceeded")
        assert r["travel_time_s"] is None and r["mission_complete"] is False
    for r in short_rows:
        assert r["status"] == "completed" and r["error"] is None and r["travel_time_s"] > 0
    # the report lists the failures with their inputs
    md = open(make_report(out), encoding="utf-8").read()
    assert "## Failures (2)" in md
    for r in long_rows:
        assert r["run_id"] in md
    assert md.count("TimeoutError: wall time limit") == 2
    # --retry-failed runs them again (and they fail again, replacing their rows)
    again = run_campaign(spec, out, workers=2, resume=True, retry_failed=True)
    assert again["ran"] == 2 and again["skipped"] == 2
    assert read_table(out).num_rows == 4


BAD_SPECS = [
    ({"colour": "red"}, "colour"),
    ({"wind": {"speed": [5]}}, "wind.speed"),
    ({"wind": {"speeds_mps": [5, -1]}}, "wind.speeds_mps[1]"),
    ({"wind": {"speeds_mps": {"start": 4, "stop": 10, "step": 0}}}, "wind.speeds_mps.step"),
    ({"wind": {"directions": {"from_deg": [0], "twa_deg": [0]}}}, "wind.directions"),
    ({"wind": {"directions": {"twa_deg": [0, 90], "leg": 3}}}, "wind.directions.leg"),
    ({"wind": {"directions": {"twa_deg": []}}}, "wind.directions.twa_deg"),
    ({"sea_states": [3, 12]}, "sea_states[1]"),
    ({"sea_states": ["rougher"]}, "sea_states[0]"),
    ({"gusts": ["yes"]}, "gusts[0]"),
    ({"seeds": []}, "seeds"),
    ({"seeds": [1.5]}, "seeds[0]"),
    ({"controllers": ["px4"]}, "controllers[0]"),
    ({"scenarios": ["no_such_scenario.yaml"]}, "scenarios[0]"),
    ({"scenarios": []}, "scenarios"),
    ({"start_states": ["drifting"]}, "start_states[0]"),
    ({"start": {"tack_angle_deg": 10}}, "start.tack_angle_deg"),
    ({"max_time_s": -5}, "max_time_s"),
    ({"wall_timeout_s": 0}, "wall_timeout_s"),
    ({"overrides": {"grid": {}}}, "overrides.grid"),
    ({"overrides": {"list": []}}, "overrides.list"),
    ({"overrides": {"grid": {"guidance.TACK_DIST": []}}}, "overrides.grid.guidance.TACK_DIST"),
    ({"overrides": {"grid": {"guidance.NO_SUCH": [1]}}}, "overrides.grid.guidance.NO_SUCH"),
    ({"overrides": {"grid": {"gains.paper.no_such": [1]}}}, "overrides.grid.gains.paper.no_such"),
    ({"overrides": {"grid": {"gains.k_3": [1.0]}}}, "overrides.grid.gains.k_3"),
    ({"overrides": {"grid": {"speed.k_3": [1.0]}}}, "overrides.grid.speed.k_3"),
    ({"overrides": {"grid": {"guidance.TACK_DIST": [40, 5000]}}},
     "overrides.grid.guidance.TACK_DIST"),
    ({"overrides": {"grid": {"gains.paper.k_3": [2.0, 100.0]}}}, "overrides.grid.gains.paper.k_3"),
    ({"overrides": {"list": [{}, {"guidance.NO_SUCH": 1}]}}, "overrides.list[1].guidance.NO_SUCH"),
    ({"overrides": {"grid": {"guidance.TACK_DIST": [40]}, "list": [{}]}}, "overrides"),
    ({"overrides": {"grid": {"guidance.SAIL_NOGO_DEG": [85], "guidance.SAIL_DEADRUN_DEG": [85]}}},
     "overrides.grid"),
]


@pytest.mark.parametrize("change,key", BAD_SPECS, ids=[k for _, k in BAD_SPECS])
def test_malformed_spec_is_refused_naming_the_key(change, key):
    with pytest.raises(SpecError) as err:
        _spec(**change)
    message = str(err.value)
    assert message.startswith(key + ":") or message.startswith(key + "."), message
    assert len(message) > len(key) + 10          # says what is wrong, not just where


def test_cli_refuses_a_bad_spec_before_running(tmp_path, capsys):
    bad = copy.deepcopy(SMALL)
    bad["overrides"] = {"grid": {"guidance.NO_SUCH": [1, 2]}}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    out = tmp_path / "out"
    assert campaign_main([str(path), "--out", str(out)]) == 2
    assert "overrides.grid.guidance.NO_SUCH" in capsys.readouterr().err
    assert not out.exists()
    for argv in (["--help"], ["run", "--help"], ["report", "--help"], ["check", "--help"]):
        with pytest.raises(SystemExit) as ex:
            campaign_main(argv) if argv != ["--help"] else sys.exit(campaign_main(argv))
        assert ex.value.code == 0
    assert "usage" in capsys.readouterr().out
    assert campaign_main(["check", os.path.join(ROOT, "missions", "campaigns", "smoke.yaml")]) == 0


def test_report_draws_its_figures_from_a_table(reference, tmp_path):
    _, table = reference
    out = tmp_path / "report"
    path = make_report(table, str(out))
    md = open(path, encoding="utf-8").read()
    expected = ["success_short_leg_paper.png", "success_short_leg_baseline.png",
                "heatmaps_short_leg_paper.png", "heatmaps_short_leg_baseline.png",
                "compare_short_leg.png"]
    assert sorted(os.listdir(out / "figures")) == sorted(expected)
    for name in expected:
        data = (out / "figures" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
        assert f"(figures/{name})" in md
    rows = table.to_pylist()
    for c in ("paper", "baseline"):
        sub = [r for r in rows if r["controller"] == c]
        ok = sum(r["status"] == "completed" for r in sub)
        assert f"| {c} | {len(sub)} | {ok} |" in md
    assert "## Worst cases" in md
    worst = max((r for r in rows if r["status"] == "completed"), key=lambda r: r["max_abs_xte_m"])
    assert worst["run_id"] in md.split("### largest max abs cross-track error, m")[1]
    with pytest.raises(ValueError, match="empty"):
        make_report(table.slice(0, 0), str(out))
