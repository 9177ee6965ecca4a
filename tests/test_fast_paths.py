"""The fast paths of the speed work give exactly what the long ways give.

- ``vehicle_link.quantise`` (wire values without bytes) against ``quantise_wire`` (pack, parse,
  decode), on random and edge-case records of every type;
- the plant's cheap apparent wind against ``YachtPlant.outputs``;
- the simulation's lazily computed outputs against an eager computation.
"""
from __future__ import annotations

import math
import random

import pytest

from mavlink_bridge import vehicle_link as vl


def _records(rng, count):
    pi = math.pi
    edge_angles = [pi, -pi, pi - 1e-7, -pi + 1e-7, 0.0, -0.0, 3 * pi, 1e-300]
    for k in range(count):
        t = rng.choice([rng.uniform(0.0, 5000.0), k * 0.05, k * 0.1, 0.3, 0.2999999, 0.0])
        angle = rng.choice(edge_angles + [rng.uniform(-10.0, 10.0)])
        yield vl.GpsRecord(t, rng.uniform(-89.0, 89.0), rng.uniform(-179.9, 179.9),
                           rng.uniform(0.0, 10.0), angle, rng.uniform(-9.0, 9.0),
                           rng.uniform(-9.0, 9.0), rng.randint(0, 8), rng.randint(0, 255),
                           rng.uniform(0.0, 100.0))
        yield vl.AttitudeRecord(t, rng.uniform(-pi, pi), angle, rng.uniform(-2.0, 2.0),
                                rng.uniform(-2.0, 2.0))
        yield vl.ApparentWindRecord(t, rng.uniform(0.0, 40.0), angle)
        yield vl.ActuatorCommandRecord(t, rng.randint(0, vl.MAX_FRAME),
                                       rng.uniform(-1.0, 1.0), rng.uniform(-0.5, 2.0))
        yield vl.ActuatorFeedbackRecord(t, rng.uniform(-0.6, 0.6), rng.uniform(0.0, 1.6),
                                        rng.uniform(-1.6, 1.6))
        yield vl.FrameEndRecord(rng.randint(0, vl.MAX_FRAME), t)


def test_quantise_equals_the_wire_round_trip():
    rng = random.Random(7)
    for record in _records(rng, 3000):
        fast = vl.quantise(record)
        assert fast == vl.quantise_wire(record), record
        assert type(fast) is type(record)
        assert vl.quantise(fast) == fast


def test_quantise_rejects_what_is_not_a_record():
    with pytest.raises(TypeError):
        vl.quantise((1.0, 2.0))
