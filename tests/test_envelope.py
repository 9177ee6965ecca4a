"""The reduced wind envelope in the test suite: a 500 m leg through 8 wind directions x 3 wind
speeds in the roughest sea specified for each (missions/campaigns/ci_envelope.yaml), both
controllers, run by the campaign tool in a worker process beside the rest of the suite (which
takes the other core).

Every run must complete its mission. The envelope criteria of docs/seamanship.md (corridor,
crosswind RMS, time against the polar) must hold for every run except the ones listed in
KNOWN_MISSES, each with the criterion it misses and why: a change that breaks a wind that passes
today fails this test, and one that mends a known miss is reported so the list can shrink.
"""
import os

import pytest

from tools.campaign import load_spec, read_table, run_campaign
from tools.campaign.report import envelope_faults

# The 48 runs take about 3 minutes of one core.
pytestmark = pytest.mark.timeout(900)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEC = os.path.join(ROOT, "missions", "campaigns", "ci_envelope.yaml")

#: (controller, wind speed m/s, wind FROM deg) -> the envelope criteria the run misses today.
KNOWN_MISSES = {
    # The paper controller's three known misses (dead upwind and 45 deg off it in 13.5 m/s and
    # a sea state 6: 2.05-2.06 times the polar's time and a 74 m board; a 4.5 m/s first board
    # 1 m outside the corridor) went with footing in a seaway and tacks that go on once past
    # the wind (docs/seamanship.md#footing).
    # The baseline sails ArduPilot's fixed 45 deg no-go boards; upwind (and with its 10 m tack
    # corridor) it needs 2.0-2.1 times the polar's time on the best boards. (In 4.5 m/s it met
    # the time once the irons recovery sheeted in early in light air: docs/seamanship.md#irons.)
    ("baseline", 9.0, 0.0): {"time leg0"},
    # The paper controller's last known miss (45 deg off the wind in 13.5 m/s and a sea state 6,
    # 2.07 times the polar's time after a tack stalled past the wind) went with the sheet trimmed
    # for the wind without the roll's share (docs/controller.md#roll-share).
}


@pytest.fixture(scope="module")
def envelope(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("ci_envelope"))
    # One campaign worker: the suite runs on two xdist workers, and the other one carries the
    # real-time tests (GCS loss, sensor outages), whose timing windows a third busy process broke.
    stats = run_campaign(load_spec(SPEC), out, workers=1)
    return stats, read_table(out).to_pylist()


def test_every_run_of_the_reduced_envelope_completes(envelope):
    stats, rows = envelope
    assert stats["ran"] == len(rows) == 48 and stats["errors"] == 0
    incomplete = [(r["controller"], r["wind_speed_mps"], r["wind_from_deg"]) for r in rows
                  if r["status"] != "completed"]
    assert incomplete == []


def test_envelope_criteria_hold_except_the_known_misses(envelope):
    _, rows = envelope
    found = {}
    for r in rows:
        faults = set(envelope_faults(r))
        if faults:
            found[(r["controller"], r["wind_speed_mps"], r["wind_from_deg"])] = faults
    new = {k: v - KNOWN_MISSES.get(k, set()) for k, v in found.items()}
    new = {k: v for k, v in new.items() if v}
    assert new == {}, f"runs that miss an envelope criterion they met before: {new}"
    mended = sorted(set(KNOWN_MISSES) - set(found))
    if mended:
        pytest.fail(f"known misses now pass, take them off KNOWN_MISSES: {mended}")


def test_both_controllers_tack_upwind_and_the_paper_gybes_downwind(envelope):
    _, rows = envelope
    for r in rows:
        # (In 4.5 m/s the baseline beats the whole 500 m leg on one board: it never has the tack
        # speed with ArduPilot's 45 deg boards.)
        if r["leg0_zone"] == "upwind" and r["wind_from_deg"] == 0.0 and (
                r["controller"] == "paper" or r["wind_speed_mps"] >= 9.0):
            assert r["tacks"] >= 1, (r["controller"], r["wind_speed_mps"])
    assert any(r["leg0_zone"] == "downwind" for r in rows if r["controller"] == "paper")
