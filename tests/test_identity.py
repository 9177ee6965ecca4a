"""Same seed, same summaries: the shipped scenarios sail exactly as recorded.

``tests/data/identity.json`` holds the summaries of the shipped scenarios (both controllers, in
process, and one lockstep run of the two processes), recorded before a refactoring. A change that
is meant to move code, not behaviour, must leave every number within 1e-9.

Record afresh (only when a change of behaviour is intended, and say so in the commit):
``python -m tests.test_identity --record`` (``--full`` adds the full-length runs, which
``IDENTITY_FULL=1`` then also checks).
"""
from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from pathlib import Path

import pytest

DATA = Path(__file__).with_name("data") / "identity.json"
REPOSITORY = Path(__file__).resolve().parent.parent
SCENARIOS = ("paper_rectangle", "paper_comparative", "paper_comparative_crosswind")
CONTROLLERS = ("paper", "baseline")
SHORT_S = 300.0
PROCESS_S = 150.0
#: Keys that measure the machine, not the run.
VOLATILE = ("wall_time_s", "real_time_factor", "timeseries", "logs", "processes")
TOLERANCE = 1e-9


def cases(full=False):
    out = [(f"{s}/{c}/{SHORT_S:g}", s, c, SHORT_S, "in-process")
           for s in SCENARIOS for c in CONTROLLERS]
    out.append((f"paper_rectangle/paper/{PROCESS_S:g}/lockstep", "paper_rectangle", "paper",
                PROCESS_S, "lockstep"))
    if full:
        out += [(f"{s}/{c}/full", s, c, None, "in-process") for s in SCENARIOS for c in CONTROLLERS]
    return out


def summary(scenario, controller, max_time_s, how):
    from tools import run
    from tools.scenario import load_scenario

    sc = load_scenario(str(REPOSITORY / "missions" / f"{scenario}.yaml"))
    if how == "in-process":
        res = run.run_in_process(sc, controller, max_time_s=max_time_s)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            res = run.run_processes(sc, controller, None, os.path.join(tmp, "run.json"),
                                    "lockstep", 10.0, progress=False, max_time_s=max_time_s)
        # The first event (no GPS yet) is stamped by the autopilot's own clock, before the SITL's
        # first frame, off the frame grid: its time is the machine's, not the run's.
        res["events"] = [e for e in res["events"] if abs(e["t"] * 20 - round(e["t"] * 20)) < 1e-6]
    return {k: v for k, v in res.items() if k not in VOLATILE}


def differences(recorded, actual, where=""):
    """Paths at which two JSON-like values differ by more than TOLERANCE."""
    if isinstance(recorded, dict) and isinstance(actual, dict):
        out = []
        for key in sorted(set(recorded) | set(actual)):
            if key not in recorded or key not in actual:
                out.append(f"{where}/{key}: only in one")
            else:
                out += differences(recorded[key], actual[key], f"{where}/{key}")
        return out
    if isinstance(recorded, list) and isinstance(actual, list):
        if len(recorded) != len(actual):
            return [f"{where}: {len(recorded)} items recorded, {len(actual)} now"]
        return [d for i, (a, b) in enumerate(zip(recorded, actual))
                for d in differences(a, b, f"{where}[{i}]")]
    if isinstance(recorded, (int, float)) and isinstance(actual, (int, float)) \
            and not isinstance(recorded, bool) and not isinstance(actual, bool):
        if math.isclose(recorded, actual, rel_tol=TOLERANCE, abs_tol=TOLERANCE) \
                or (math.isnan(recorded) and math.isnan(actual)):
            return []
        return [f"{where}: {recorded!r} recorded, {actual!r} now"]
    return [] if recorded == actual else [f"{where}: {recorded!r} recorded, {actual!r} now"]


def _recorded():
    return json.loads(DATA.read_text(encoding="utf-8"))


@pytest.mark.parametrize("key,scenario,controller,max_time_s,how",
                         cases(full=os.environ.get("IDENTITY_FULL") == "1"),
                         ids=lambda v: v if isinstance(v, str) and "/" in v else None)
def test_summary_is_as_recorded(key, scenario, controller, max_time_s, how):
    recorded = _recorded()
    assert key in recorded, f"{key} not recorded: python -m tests.test_identity --record"
    diff = differences(recorded[key], summary(scenario, controller, max_time_s, how))
    assert not diff, "\n".join(diff[:20])


def main(argv):
    if "--record" not in argv:
        print(__doc__)
        return 2
    data = _recorded() if DATA.exists() else {}
    for key, scenario, controller, max_time_s, how in cases(full="--full" in argv):
        data[key] = summary(scenario, controller, max_time_s, how)
        print(key, data[key].get("waypoints_reached"), file=sys.stderr)
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
