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


def test_apparent_wind_equals_the_plant_outputs():
    from sitl.boat import load_boat
    from sitl.plant import YachtPlant
    from sitl.types import EnvSample

    plant = YachtPlant(load_boat())
    rng = random.Random(3)
    for _ in range(2000):
        state = [rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(-0.6, 0.6),
                 rng.uniform(-4, 4), rng.uniform(-1, 6), rng.uniform(-1, 1),
                 rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)]
        env = EnvSample(rng.uniform(0, 15), rng.uniform(-4, 4), rng.uniform(-1, 1),
                        rng.uniform(-1, 1), 100.0, -50.0, 20.0, 5.0)
        sheet = rng.uniform(0.0, math.pi / 2)
        full = plant.outputs(state, sheet, env, rudder=rng.uniform(-0.6, 0.6))
        assert tuple(plant.apparent_wind(state, sheet, env)) == (
            full.apparent_wind_speed, full.apparent_wind_angle, full.sail_angle)


def test_lazy_outputs_are_those_of_the_sample():
    from sitl.simulation import Simulation

    sim = Simulation([0, 0, 0, 1.5, 4.0, 0, 0, 0], 38.87, 121.53, seed=4)
    sim.command(0.2, 0.6)
    for _ in range(40):
        sim.sample()
        eager = sim.plant.outputs(sim.state, sim.sail.angle, sim.env, rudder=sim.rudder.angle)
        sim.advance()
        assert sim.outputs == eager
        assert sim.apparent_wind.sail_angle == eager.sail_angle


def test_pack_gives_pymavlink_s_bytes():
    from mavlink_bridge.dialect import sailboat as mavlink

    rng = random.Random(11)
    mav = mavlink.MAVLink(None, srcSystem=3, srcComponent=191)
    for k, record in enumerate(_records(rng, 500)):
        mav.seq = k % 256
        message = vl.encode(record)
        assert vl.pack(record, mav) == message.pack(mav), record
    heartbeat = mavlink.MAVLink_heartbeat_message(1, 2, 3, 4, 5, 3)
    assert vl.pack_message(heartbeat, mav) == heartbeat.pack(mav)
    zeros = vl.encode(vl.ActuatorFeedbackRecord(0.0, 0.0, 0.0, 0.0))
    zeros.active = 0
    assert vl.pack_message(zeros, mav) == zeros.pack(mav)      # all-zero payload: one byte kept
    text = mavlink.MAVLink_statustext_message(6, b"hello", 0, 0)
    assert vl.pack_message(text, mav) == text.pack(mav)        # text fields: pymavlink's path
