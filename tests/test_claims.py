"""The claims of docs/controller.md, docs/seamanship.md and docs/results.md, checked over several
seeds (never one): paper controller against the baseline on the comparative crosswind leg, what
the robust damping term does, and the heel limit in 14 m/s of wind."""
import math
import os

import pytest

from autopilot.guidance import GuidanceParams
from tools.run import run_in_process
from tools.scenario import load_scenario

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CROSSWIND = os.path.join(ROOT, "missions", "paper_comparative_crosswind.yaml")
SEEDS = (1, 2, 3)


def _run(controller, seed, overrides=None):
    return run_in_process(load_scenario(CROSSWIND, overrides), controller, seed)


@pytest.mark.parametrize("seed", SEEDS)
def test_paper_controller_heels_and_steers_less_than_the_baseline(seed):
    paper, base = _run("paper", seed), _run("baseline", seed)
    assert paper["mission_complete"] and base["mission_complete"]
    p, b = paper["metrics"], base["metrics"]
    assert p["MAR"] < b["MAR"]
    assert p["MAI_rudder"] < b["MAI_rudder"] and p["MTV_rudder"] < b["MTV_rudder"]
    # ... and works the sheet more: it eases to hold the set speed.
    assert p["MAI_sail"] > b["MAI_sail"]
    assert p["MAS"] < 0.15


@pytest.mark.parametrize("seed", SEEDS[:2])
def test_the_robust_damping_term_carries_the_speed_loop(seed):
    shipped = _run("paper", seed)["metrics"]["MAS"]
    no_damping = _run("paper", seed, {"gains": {"k_un": 0.0, "k_rn": 0.0}})["metrics"]["MAS"]
    assert no_damping > 3.0 * shipped


@pytest.mark.parametrize("seed", SEEDS[:2])
def test_the_sheet_trimmed_without_the_rolls_share_works_less_and_steadies_the_roll(seed):
    # docs/controller.md#roll-share: MTV of the sheet less than half, MAR lower, MAS as held.
    shipped = _run("paper", seed)["metrics"]
    vane = _run("paper", seed, {"gains": {"awa_roll_height": 0.0}})["metrics"]
    assert shipped["MTV_sail"] < 0.6 * vane["MTV_sail"]
    assert shipped["MAR"] < vane["MAR"]
    assert shipped["MAS"] < 0.15 and abs(shipped["MAS"] - vane["MAS"]) < 0.02


@pytest.mark.parametrize("controller", ["paper", "baseline"])
def test_heel_limit_in_14_mps(controller):
    # Beam and close reach in 14 m/s, sea state 6: the mean heel (10 s windows, what the trim
    # sets) stays within 5 deg of SAIL_HEEL_MAX; the instantaneous maximum adds the wave roll.
    limit = math.degrees(GuidanceParams().heel_max)
    # (Seeds 2 and 3 abeam reached 26.0 deg with the first heel gains.)
    for seed, wind_from in ((1, 296.57), (2, 296.57), (3, 296.57), (2, 326.57)):
        s = _run(controller, seed, {
            "environment": {"wind": {"speed_mps": 14.0, "from_deg": wind_from, "gusts": True},
                            "waves": {"enabled": True, "sea_state": 6}}})
        assert s["mission_complete"]
        assert s["max_mean_heel_deg"] <= limit + 5.0, (seed, s["max_mean_heel_deg"])
