"""tools.plot: the run figures and the two-run comparison, from real (short) in-process runs."""
import os

import pytest

from tools import plot
from tools import run as run_tool

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CROSSWIND = os.path.join(ROOT, "missions", "paper_comparative_crosswind.yaml")


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plot")
    paths = []
    for seed in (1, 2):
        path = str(folder / f"seed{seed}.json")
        # 40 s do not finish the mission (exit 1); the summary and the series are written.
        assert run_tool.main([CROSSWIND, "--in-process", "--max-time", "40", "--seed", str(seed),
                              "--json", path, "--quiet"]) in (0, 1)
        assert os.path.exists(path) and os.path.exists(path[:-5] + ".csv")
        paths.append(path)
    return folder, paths


def test_compare_writes_the_run_figures_and_the_comparison(two_runs, capsys):
    folder, (first, second) = two_runs
    out = str(folder / "figures")
    assert plot.main([first, "--compare", second, "--window", "10", "30", "--out", out]) == 0
    written = capsys.readouterr().out.split()
    names = {os.path.basename(p) for p in written}
    assert {"trajectory.png", "inputs.png", "compare.png"} <= names
    for path in written:
        assert os.path.getsize(path) > 10_000           # a drawn figure, not an empty file


def test_a_window_needs_t0_before_t1_and_a_second_run(two_runs, capsys):
    _, (first, second) = two_runs
    with pytest.raises(SystemExit) as exc:
        plot.main([first, "--compare", second, "--window", "30", "10"])
    assert exc.value.code == 2 and "T0 < T1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        plot.main([first, "--window", "10", "30"])
    assert exc.value.code == 2 and "--compare" in capsys.readouterr().err
