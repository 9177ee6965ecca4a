"""Tests of navlib, the shared numerics (geodesy is tested in test_navigation and test_sensors)."""
import math
import os

import pytest

from navlib.angles import wrap_pi
from navlib.filters import DirectionLowPass, lowpass, lowpass_gain
from navlib.persistence import atomic_write_text, set_aside


def test_wrap_pi_half_open_and_snap():
    assert wrap_pi(-math.pi) == math.pi and wrap_pi(3 * math.pi) == math.pi
    assert wrap_pi(7.0) == pytest.approx(7.0 - 2 * math.pi)
    assert wrap_pi(-0.5) == -0.5
    assert wrap_pi(math.pi - 1e-7, snap=1e-6) == math.pi
    assert wrap_pi(-math.pi + 1e-7, snap=1e-6) == math.pi
    assert wrap_pi(math.pi - 1e-5, snap=1e-6) == math.pi - 1e-5


def test_lowpass_is_exact_for_a_held_input():
    # Two half steps equal one whole step (exact discretisation, no Euler error).
    half = lowpass(lowpass(0.0, 1.0, 0.5, 2.0), 1.0, 0.5, 2.0)
    assert half == pytest.approx(lowpass(0.0, 1.0, 1.0, 2.0), rel=1e-15)
    assert lowpass_gain(1.0, 1.0) == pytest.approx(1.0 - math.exp(-1.0))


def test_direction_lowpass_crosses_pi_and_ignores_calm():
    f = DirectionLowPass(10.0, min_speed=1.0)
    f.update(math.pi - 0.1, 5.0, 0.1)
    f.update(-math.pi + 0.1, 5.0, 100.0)
    assert abs(abs(f.direction) - math.pi) < 0.1
    held = f.direction
    f.update(0.0, 0.5, 100.0)            # too little wind: ignored
    assert f.direction == held


def test_atomic_write_and_set_aside(tmp_path):
    path = tmp_path / "sub" / "state.json"
    atomic_write_text(path, "one\n")
    atomic_write_text(path, "two\n")
    assert path.read_text() == "two\n"
    assert [p.name for p in path.parent.iterdir()] == ["state.json"]   # no temporary left
    corrupt = set_aside(path)
    assert not path.exists() and open(corrupt).read() == "two\n"
    assert os.path.basename(corrupt) == "state.json.corrupt"


def test_negative_lists_reach_their_option():
    # "--home -33.87,151.21" (a southern latitude) or "--initial -120,40,90,1": argparse reads a
    # value starting with "-" as an option unless it is attached; only the listed options, and
    # only number lists, are attached.
    from navlib.cli import attach_negative_lists
    argv = ["--home", "-33.87,151.21", "--initial", "-1.2e2,40,90,1", "--wind-from", "-5",
            "--other", "-1,2", "--home", "38.87,121.53", "--initial"]
    assert attach_negative_lists(argv, ("--home", "--initial")) == [
        "--home=-33.87,151.21", "--initial=-1.2e2,40,90,1", "--wind-from", "-5", "--other",
        "-1,2", "--home", "38.87,121.53", "--initial"]
    from sitl.process import build_parser
    args = build_parser().parse_args(attach_negative_lists(["--home", "-33.87,151.21"],
                                                           ("--home",)))
    assert args.home == (-33.87, 151.21)
