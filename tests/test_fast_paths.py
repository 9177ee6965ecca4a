"""The fast paths of the speed work give exactly what the long ways give.

- ``vehicle_link.quantise`` (wire values without bytes) against ``quantise_wire`` (pack, parse,
  decode), on random and edge-case records of every type;
- the contract-frame decoder of a link against pymavlink's parser, on random, invalid and
  malformed datagrams over real UDP sockets; the autopilot's imports (its footprint);
- the plant's cheap apparent wind against ``YachtPlant.outputs``;
- the simulation's lazily computed outputs against an eager computation;
- the autopilot's records stored at once (``autopilot.types``) against the dataclass ``__init__``
  they replace.
"""
from __future__ import annotations

import dataclasses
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


# ---------------------------------------------------------------------------------------------
# The contract-frame decoder against pymavlink's parser, over real UDP sockets
# ---------------------------------------------------------------------------------------------
def _v1_frame(message, mav):
    """A MAVLink 1 frame of a message (ids below 256), which pymavlink's parser also reads."""
    from mavlink_bridge.dialect import sailboat as mavlink

    payload = message.pack(mav)[10:-2]
    header = bytes((254, len(payload), mav.seq, mav.srcSystem, mav.srcComponent, message.id))
    crc = mavlink.x25crc(header[1:] + payload)
    crc.accumulate(bytes((message.crc_extra,)))
    return header + payload + crc.crc.to_bytes(2, "little")


def _reframe(frame, payload, incompat=0):
    """A MAVLink 2 frame with another payload (and incompat flags), its CRC made good."""
    from mavlink_bridge.dialect import sailboat as mavlink

    msg_id = frame[7] | frame[8] << 8 | frame[9] << 16
    header = bytes((253, len(payload), incompat)) + frame[3:10]
    crc = mavlink.x25crc(header[1:] + payload)
    crc.accumulate(bytes((mavlink.mavlink_map[msg_id].crc_extra,)))
    return header + payload + crc.crc.to_bytes(2, "little")


def _invalid_contract_messages(mavlink):
    nan = float("nan")
    yield mavlink.MAVLink_gps_input_message(1000, 0, 0, 0, 0, 3, 1, 2, 0, 1, 1, nan, 0.0, 0, 0,
                                            1.0, 0, 8, 0)
    yield mavlink.MAVLink_gps_input_message(1000, 0, 0xFF, 0, 0, 3, 1, 2, 0, 1, 1, 0.0, 0.0, 0,
                                            0, 1.0, 0, 8, 0)
    yield mavlink.MAVLink_attitude_message(100, nan, 0.0, 0.1, 0.0, 0.0, 0.0)
    yield mavlink.MAVLink_hil_actuator_controls_message(1000, [3.0] + [0.0] * 15, 0, 1 << 8)
    yield mavlink.MAVLink_actuator_output_status_message(1000, 1, [0.0] * 32)
    yield mavlink.MAVLink_sailboat_apparent_wind_message(1000, -5.0, 0.0)
    yield mavlink.MAVLink_heartbeat_message(11, 0, 0, 0, 4, 3)
    yield mavlink.MAVLink_statustext_message(6, b"not a contract message", 0, 0)


def _datagrams(rng, count):
    """Datagrams of every kind: plain contract frames, frames of invalid content, other
    messages, MAVLink 1, signed-flagged, corrupted, truncated, padded, concatenated, garbage."""
    from mavlink_bridge.dialect import sailboat as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    records = list(_records(rng, 300))
    v1_messages = [vl.encode(r) for r in records
                   if type(r) in (vl.AttitudeRecord, vl.ActuatorCommandRecord)]
    invalid = list(_invalid_contract_messages(mavlink))

    def frame():
        mav.seq = rng.randrange(256)
        mav.srcSystem, mav.srcComponent = rng.choice([(1, 191), (2, 1), (255, 0)])
        if rng.random() < 0.15:
            return vl.pack_message(rng.choice(invalid), mav)
        return vl.pack(rng.choice(records), mav)

    for _ in range(count):
        kind = rng.random()
        f = frame()
        if kind < 0.35:
            yield f
        elif kind < 0.45:
            yield b"".join(frame() for _ in range(rng.randint(2, 5)))
        elif kind < 0.55:                                    # one byte changed
            i = rng.randrange(len(f))
            yield f[:i] + bytes((f[i] ^ rng.randint(1, 255),)) + f[i + 1:]
        elif kind < 0.62:                                    # cut short
            yield f[:rng.randrange(1, len(f))] + (frame() if rng.random() < 0.5 else b"")
        elif kind < 0.68:                                    # garbage before or after
            junk = bytes(rng.randrange(256) for _ in range(rng.randint(1, 20)))
            yield junk + f if rng.random() < 0.5 else f + junk
        elif kind < 0.73:                                    # payload zero-filled or extended
            payload = f[10:-2]
            payload = (payload + bytes(rng.randint(1, 8)) if rng.random() < 0.5
                       else payload + bytes(rng.randrange(256) for _ in range(rng.randint(1, 8))))
            yield _reframe(f, payload)
        elif kind < 0.76:                                    # truncated payload, CRC good
            yield _reframe(f, f[10:10 + rng.randrange(0, len(f) - 12)])
        elif kind < 0.79:                                    # signed flag (no signature)
            yield _reframe(f, f[10:-2], incompat=1)
        elif kind < 0.82:                                    # unknown incompat flag
            yield _reframe(f, f[10:-2], incompat=2)
        elif kind < 0.88:
            mav.seq = rng.randrange(256)
            yield _v1_frame(rng.choice(v1_messages), mav)
        elif kind < 0.94:                                    # stray start markers
            yield bytes((253, rng.randrange(256))) + f
        else:
            yield bytes(rng.randrange(256) for _ in range(rng.randint(1, 80)))


def _received_as_values(items):
    """Records as they are; pymavlink messages as (type, source ids, fields)."""
    return [(item.get_type(), item.get_srcSystem(), item.get_srcComponent(), item.to_dict())
            if hasattr(item, "get_type") else item for item in items]


def test_contract_frames_decode_as_pymavlink_s_parser():
    """Every datagram gives the same records, messages, counters, rejections and peers through
    the contract-frame decoder as through pymavlink's parser alone."""
    import socket

    from mavlink_bridge.links import Link

    rng = random.Random(23)
    fast = Link("udpin:127.0.0.1:0", 1, 1, clock=lambda: 0.0)
    reference = Link("udpin:127.0.0.1:0", 1, 1, clock=lambda: 0.0, fast_decode=False)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert fast._frames is not None and reference._frames is None
        sent = 0
        for datagram in _datagrams(rng, 2500):
            sent += len(datagram)
            got = []
            for link in (fast, reference):
                sender.sendto(datagram, link.local_address)
                items = []
                while link.counters.bytes_received < sent:
                    items += link.recv(timeout_s=2.0)
                    assert link.counters.bytes_received <= sent
                got.append(_received_as_values(items + link.recv()))
            assert got[0] == got[1], datagram.hex()
        for name in ("counters", "peers", "last_bad_reason"):
            assert getattr(fast, name) == getattr(reference, name), name
        assert fast.codec.rejected == reference.codec.rejected
        assert fast.codec.last_rejection == reference.codec.last_rejection
        # The mix exercised every path: records, rejections, bad packets, other messages.
        counters = fast.counters
        assert counters.records_received > 1000 and counters.discarded > 30
        assert counters.bad_packets > 300 and counters.packets_received > counters.records_received
        # ... and most records came through the contract-frame decoder, not pymavlink's parser.
        assert (reference._parser.total_packets_received - fast._parser.total_packets_received
                > 0.5 * counters.records_received)
    finally:
        sender.close()
        fast.close()
        reference.close()


def test_the_autopilot_imports_no_numpy_and_no_mavutil():
    """The autopilot's footprint (docs/performance.md#footprint): its process module and a real
    UDP link load neither numpy, scipy, matplotlib nor pymavlink's mavutil (two more dialects)."""
    import subprocess
    import sys

    code = ("import sys; import autopilot.process, autopilot.__main__; "
            "from mavlink_bridge.links import Link; Link('udpout:127.0.0.1:9', 1, 1).close(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'matplotlib', 'pymavlink.mavutil') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr



def _stored_records():
    from autopilot import types

    # (class, valid field values): the autopilot's records, then one of each vehicle-link record.
    for cls in (types.NavState, types.GuidanceOutput, types.CoreStatus):
        yield cls, tuple(float(i) for i in range(len(dataclasses.fields(cls))))
    for record in list(_records(random.Random(3), 1)):
        yield type(record), dataclasses.astuple(record)


@pytest.mark.parametrize("cls, values", list(_stored_records()),
                         ids=lambda x: x.__name__ if isinstance(x, type) else "")
def test_records_stored_at_once_are_the_dataclass_records(cls, values):
    """navlib.records.stored_at_once: the same signature, fields, equality, hashing,
    ``replace`` and frozenness as the dataclass ``__init__`` it replaces (slots kept)."""
    import inspect

    record_fields = dataclasses.fields(cls)
    # The signature the dataclass would have generated: the fields in order, their defaults.
    expected = [(f.name, inspect.Parameter.empty if f.default is dataclasses.MISSING
                 else f.default) for f in record_fields]
    parameters = list(inspect.signature(cls.__init__).parameters.values())[1:]
    assert [(q.name, q.default) for q in parameters] == expected
    named = {f.name: value for f, value in zip(record_fields, values)}
    positional = cls(*values)
    keyword = cls(**named)
    assert dataclasses.astuple(positional) == dataclasses.astuple(keyword) == tuple(values)
    assert positional == keyword and hash(positional) == hash(keyword)
    changed = "time_s" if "time_s" in named else record_fields[0].name
    assert dataclasses.replace(positional, **{changed: 0.5}) != positional
    assert hasattr(positional, "__dict__") != ("__slots__" in cls.__dict__)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(positional, record_fields[0].name, 2.0)
    with pytest.raises(TypeError):
        cls(*values, 0.0)


def test_records_built_by_position_have_the_field_order_their_builders_assume():
    """navigation.state and the guidance output build NavState and GuidanceOutput by position
    (a call with 18-20 keywords costs as much again as the record): a reordered or inserted
    field must fail here, not silently swap two values."""
    from autopilot.types import GuidanceOutput, NavState
    assert [f.name for f in dataclasses.fields(NavState)] == [
        "time_s", "north", "east", "heading", "heel", "roll_rate", "yaw_rate", "surge", "sway",
        "sog", "cog", "sideslip", "apparent_wind_speed", "apparent_wind_angle",
        "true_wind_speed", "true_wind_from", "gps_age_s", "ahrs_age_s", "wind_age_s", "valid"]
    assert [f.name for f in dataclasses.fields(GuidanceOutput)] == [
        "heading_ref", "heading_ref_rate", "zone", "cross_track_error", "along_track_error",
        "path_angle", "speed_ref", "set_speed", "leg_index", "target_index",
        "distance_to_target", "bearing_to_target", "tack_side", "true_wind_toward", "events",
        "mission_complete", "sail_ease", "recovery"]
