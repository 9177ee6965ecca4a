"""Mission model, store and protocol (both ends): pure state-machine tests and UDP loopback tests.

The loopback tests run a small vehicle (:class:`VehicleHarness`: a thread with a
:class:`MissionServer` on a pymavlink ``udpin`` connection) against :class:`MissionClient` and
against raw pymavlink connections that inject duplicates, out-of-order items, abandoned and
concurrent uploads. Ports are picked free on 127.0.0.1 (never 14550); timeouts are shortened.
"""
from __future__ import annotations

import json
import logging
import math
import os
import socket
import threading
import time

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from mavlink_bridge import mission as mission_module  # noqa: E402
from mavlink_bridge.mission import (  # noqa: E402
    MAV_MISSION_ACCEPTED, MAV_MISSION_DENIED, MAV_MISSION_ERROR, MAV_MISSION_INVALID_PARAM1,
    MAV_MISSION_INVALID_PARAM2, MAV_MISSION_INVALID_PARAM3, MAV_MISSION_INVALID_PARAM5_X,
    MAV_MISSION_INVALID_PARAM6_Y, MAV_MISSION_INVALID_SEQUENCE, MAV_MISSION_NO_SPACE,
    MAV_MISSION_OPERATION_CANCELLED, MAV_MISSION_UNSUPPORTED, MAV_MISSION_UNSUPPORTED_FRAME,
    HomePosition, MissionItem, MissionItemError, MissionLimits, MissionStore, decode_item,
    validate_item)
from mavlink_bridge.mission_protocol import (  # noqa: E402
    MissionClient, MissionRefused, MissionServer, MissionTimeout, ProtocolTimeouts)

NAN = math.nan
VEHICLE = (1, 1)
GCS_A = (255, 190)
GCS_B = (254, 190)

# Loopback timeouts: short, but far above loopback latency so that no test depends on luck.
FAST_SERVER = ProtocolTimeouts(default_s=0.3, item_s=0.08, max_retries=3)
FAST_CLIENT = ProtocolTimeouts(default_s=0.4, item_s=0.15, max_retries=3)

MAV_TYPE_SURFACE_BOAT = 11
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_STATE_ACTIVE = 4
MAV_CMD_MISSION_START = 300
MAV_CMD_REQUEST_MESSAGE = 512
MAV_RESULT_ACCEPTED, MAV_RESULT_UNSUPPORTED, MAV_RESULT_FAILED = 0, 3, 4


def sample_items():
    """A mission using every supported command and every global frame."""
    return [
        MissionItem.from_global(0, 16, 47.3985099, 8.5451002, frame=3, param1=5.0,
                                param2=12.5, z=0.0),
        MissionItem(seq=1, frame=2, command=178, param1=1.0, param2=3.5, param3=-1.0),
        MissionItem.from_global(2, 16, 47.4001234, 8.5501234, frame=6),
        MissionItem.from_global(3, 17, 47.4012345, 8.5412345, frame=0, param3=25.0,
                                param4=NAN),
        MissionItem.from_global(4, 16, 47.3900001, 8.5400001, frame=10, z=3.0),
        MissionItem.from_global(5, 16, 47.391, 8.541, frame=5, autocontinue=0),
        MissionItem.from_global(6, 16, 47.392, 8.542, frame=11),
        MissionItem(seq=7, frame=2, command=20),
    ]


def comparable(items):
    """Items as JSON dicts without ``current`` (NaN-safe equality)."""
    result = []
    for it in mission_module.renumber(items):
        d = it.to_json()
        d.pop("current")
        result.append(d)
    return result


def other_mission():
    return [MissionItem.from_global(0, 16, -33.8688197, 151.2092955),
            MissionItem.from_global(1, 16, -33.8700001, 151.2100001, param2=8.0)]


# =============================================================================================
# Model: validation
# =============================================================================================
def _wp(**kw):
    base = dict(seq=0, frame=6, command=16, x=473985099, y=85451002)
    base.update(kw)
    return MissionItem(**base)


@pytest.mark.parametrize("item, result", [
    (_wp(command=22), MAV_MISSION_UNSUPPORTED),                 # NAV_TAKEOFF
    (_wp(mission_type=1), MAV_MISSION_UNSUPPORTED),             # fence
    (_wp(frame=1), MAV_MISSION_UNSUPPORTED_FRAME),              # LOCAL_NED
    (_wp(frame=2), MAV_MISSION_UNSUPPORTED_FRAME),              # MISSION frame with a position
    (_wp(frame=7), MAV_MISSION_UNSUPPORTED_FRAME),              # LOCAL_OFFSET_NED
    (_wp(command=178, frame=8, param1=1, param2=2), MAV_MISSION_UNSUPPORTED_FRAME),
    (_wp(x=900000001), MAV_MISSION_INVALID_PARAM5_X),
    (_wp(x=-950000000), MAV_MISSION_INVALID_PARAM5_X),
    (_wp(y=1800000001), MAV_MISSION_INVALID_PARAM6_Y),
    (_wp(y=-1810000000), MAV_MISSION_INVALID_PARAM6_Y),
    (_wp(command=17, x=910000000), MAV_MISSION_INVALID_PARAM5_X),
    (_wp(param1=NAN), MAV_MISSION_INVALID_PARAM1),              # hold time
    (_wp(param1=-1.0), MAV_MISSION_INVALID_PARAM1),
    (_wp(param2=-0.5), MAV_MISSION_INVALID_PARAM2),             # acceptance radius
    (_wp(param2=math.inf), MAV_MISSION_INVALID_PARAM2),
    (_wp(command=17, param3=NAN), MAV_MISSION_INVALID_PARAM3),  # loiter radius
    (_wp(command=178, frame=2, param1=2, param2=3), MAV_MISSION_INVALID_PARAM1),  # climb speed
    (_wp(command=178, frame=2, param1=NAN, param2=3), MAV_MISSION_INVALID_PARAM1),
    (_wp(command=178, frame=2, param1=1, param2=0), MAV_MISSION_INVALID_PARAM2),
    (_wp(command=178, frame=2, param1=1, param2=25), MAV_MISSION_INVALID_PARAM2),
    (_wp(command=178, frame=2, param1=1, param2=NAN), MAV_MISSION_INVALID_PARAM2),
    (_wp(command=178, frame=2, param1=1, param2=-3), MAV_MISSION_INVALID_PARAM2),
])
def test_validate_item_refuses_with_the_precise_result(item, result):
    with pytest.raises(MissionItemError) as info:
        validate_item(item)
    assert info.value.result == result
    assert info.value.result_name in str(info.value)


@pytest.mark.parametrize("item", [
    *(_wp(frame=f) for f in (0, 3, 5, 6, 10, 11)),              # every global frame alike
    _wp(x=900000000, y=-1800000000),                            # the poles and antimeridian
    _wp(z=NAN, param3=NAN, param4=NAN),                         # altitude, pass radius, yaw unused
    _wp(command=17, param3=-30.0),                              # counter-clockwise loiter
    _wp(command=20, frame=2, x=0, y=0),
    _wp(command=20, frame=3),
    _wp(command=178, frame=2, param1=0, param2=7.0),
    _wp(command=178, frame=0, param1=1, param2=-1),             # no change
    _wp(command=178, frame=2, param1=1, param2=-2),             # back to default
])
def test_validate_item_accepts(item):
    validate_item(item)


def test_speed_limit_is_configurable():
    fast = _wp(command=178, frame=2, param1=1, param2=25.0)
    validate_item(fast, MissionLimits(max_speed_mps=30.0))
    with pytest.raises(ValueError):
        MissionLimits(capacity=0)


def _parsed(msg, src=GCS_A):
    """``msg`` as received: packed by a sender with ids ``src`` and parsed again."""
    sender = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    return mavlink2.MAVLink(None).parse_buffer(msg.pack(sender))[0]


def _legacy(command=16, frame=3, x=47.5, y=8.25, **kw):
    fields_ = dict(target_system=1, target_component=1, seq=0, frame=frame, command=command,
                   current=0, autocontinue=1, param1=0, param2=0, param3=0, param4=0, x=x,
                   y=y, z=0, mission_type=0)
    fields_.update(kw)
    return _parsed(mavlink2.MAVLink_mission_item_message(**fields_))


def test_legacy_mission_item_is_converted():
    item = decode_item(_legacy(x=47.3985099, y=-8.5451002))
    # The float32 wire value of the latitude, scaled: within 1e-7 deg of what was sent.
    assert abs(item.x - 473985099) <= 4 and abs(item.y + 85451002) <= 1
    assert decode_item(_legacy(command=20, frame=2, x=NAN, y=NAN)).x == 0


@pytest.mark.parametrize("msg, result", [
    (lambda: _legacy(x=NAN), MAV_MISSION_INVALID_PARAM5_X),
    (lambda: _legacy(y=NAN), MAV_MISSION_INVALID_PARAM6_Y),
    (lambda: _legacy(x=math.inf), MAV_MISSION_INVALID_PARAM5_X),
    (lambda: _legacy(y=-200.0), MAV_MISSION_INVALID_PARAM6_Y),
    (lambda: _legacy(command=22, x=NAN), MAV_MISSION_UNSUPPORTED),  # the command decides first
    (lambda: _legacy(frame=1, x=NAN), MAV_MISSION_UNSUPPORTED_FRAME),
])
def test_legacy_mission_item_refusals(msg, result):
    with pytest.raises(MissionItemError) as info:
        decode_item(msg())
    assert info.value.result == result


# =============================================================================================
# Model: the store
# =============================================================================================
def test_store_persistence_round_trip(tmp_path):
    path = tmp_path / "state" / "mission.json"
    store = MissionStore(path)
    assert store.items == () and store.current == 0 and store.home is None
    store.replace(sample_items(), current=0)
    store.set_current(3)
    store.set_home(HomePosition.from_degrees(47.397742, 8.545594, 488.0))
    again = MissionStore(path)
    assert comparable(again.items) == comparable(sample_items())
    assert again.current == 3                   # a restarted autopilot resumes at the current item
    assert again.home == HomePosition(473977420, 85455940, 488.0)
    assert json.loads(path.read_text())["format"] == "sailboat-mission"
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize("content", [
    b"",                                                       # empty
    b"\x00\xff garbage",                                       # not text
    b'{"format": "sailboat-mission", "version": 1, "curr',    # truncated
    b'{"format": "other", "version": 1}',                     # wrong document
    b'{"format": "sailboat-mission", "version": 1, "current": 0, "home": null, "items": '
    b'[{"seq": 0, "frame": 3, "command": 22, "current": 0, "autocontinue": 1, "param1": 0, '
    b'"param2": 0, "param3": 0, "param4": 0, "x": 0, "y": 0, "z": 0, "mission_type": 0}]}',
    b'{"format": "sailboat-mission", "version": 1, "current": 5, "home": null, "items": []}',
    b'{"format": "sailboat-mission", "version": 1, "current": 0, "items": [], "home": '
    b'{"latitude_e7": 950000000, "longitude_e7": 0, "altitude_m": 0}}',
])
def test_store_survives_a_corrupt_file(tmp_path, caplog, content):
    path = tmp_path / "mission.json"
    path.write_bytes(content)
    with caplog.at_level(logging.ERROR, logger="mavlink_bridge.mission"):
        store = MissionStore(path)
    assert store.items == () and store.current == 0
    assert (tmp_path / "mission.json.corrupt").read_bytes() == content
    assert not path.exists()
    assert any("unreadable mission file" in r.getMessage() for r in caplog.records)
    assert store.load_error and "mission.json.corrupt" in store.load_error
    store.replace(other_mission())                              # and it works normally after
    assert len(MissionStore(path).items) == 2


def test_store_write_failure_changes_nothing(tmp_path, monkeypatch):
    path = tmp_path / "mission.json"
    store = MissionStore(path)
    store.replace(other_mission())

    def failing_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(mission_module.os, "replace", failing_replace)
    with pytest.raises(OSError):
        store.replace(sample_items())
    assert comparable(store.items) == comparable(other_mission())
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    monkeypatch.undo()
    assert comparable(MissionStore(path).items) == comparable(other_mission())


def test_store_rejects_invalid_content():
    store = MissionStore(limits=MissionLimits(capacity=3))
    with pytest.raises(MissionItemError):
        store.replace(sample_items())                           # 8 > capacity 3
    with pytest.raises(MissionItemError):
        store.replace([_wp(command=22)])
    with pytest.raises(ValueError):
        store.replace(other_mission(), current=2)
    store.replace(other_mission())
    with pytest.raises(ValueError):
        store.set_current(2)
    assert store.items[1].seq == 1 and len(store.items) == 2


# =============================================================================================
# Server: pure state machine with a fake clock
# =============================================================================================
class PureVehicle:
    """A MissionServer fed directly, time given by hand."""

    def __init__(self, timeouts=ProtocolTimeouts(default_s=1.0, item_s=0.25, max_retries=2),
                 store=None):
        self.out = []
        self.changes = []
        self.currents = []
        self.store = store if store is not None else MissionStore()
        self.server = MissionServer(self.store, self.out.append, *VEHICLE, timeouts,
                                    on_mission_changed=lambda items, cur: self.changes.append(
                                        (len(items), cur)),
                                    on_current_changed=self.currents.append)

    def feed(self, msg, now=0.0, src=GCS_A):
        return self.server.handle_message(_parsed(msg, src), now)

    def count(self, n, now=0.0, src=GCS_A, mission_type=0, target=VEHICLE):
        return self.feed(mavlink2.MAVLink_mission_count_message(*target, n, mission_type), now, src)

    def item(self, item, seq=None, now=0.0, src=GCS_A, target=VEHICLE):
        f = item.message_fields()
        if seq is not None:
            f["seq"] = seq
        return self.feed(mavlink2.MAVLink_mission_item_int_message(*target, **f), now, src)

    def upload(self, items, src=GCS_A, now=0.0):
        self.count(len(items), now, src)
        for i, it in enumerate(items):
            self.item(it, i, now, src)

    def take(self):
        out, self.out[:] = list(self.out), []
        return out


def _summary(msgs):
    result = []
    for m in msgs:
        t = m.get_type()
        if t == "MISSION_REQUEST_INT":
            result.append(("REQ", m.seq, m.target_system))
        elif t == "MISSION_ACK":
            result.append(("ACK", m.type, m.target_system))
        else:
            result.append((t,))
    return result


def test_pure_upload_and_replies_addressed_to_the_sender():
    v = PureVehicle()
    items = sample_items()
    v.count(len(items), src=GCS_B)
    assert _summary(v.take()) == [("REQ", 0, GCS_B[0])]
    for i, it in enumerate(items):
        v.item(it, i, src=GCS_B)
    out = v.take()
    assert _summary(out) == [("REQ", i, GCS_B[0]) for i in range(1, 8)] + [
        ("ACK", MAV_MISSION_ACCEPTED, GCS_B[0])]
    assert all(m.target_component == GCS_B[1] for m in out)
    assert comparable(v.store.items) == comparable(items)
    assert v.changes == [(8, 0)]


def test_pure_duplicate_and_out_of_order_items_are_re_requested():
    v = PureVehicle()
    items = other_mission() + [other_mission()[0]]
    v.count(3)
    v.item(items[0], 0)
    v.item(items[0], 0)               # duplicate
    v.item(items[2], 2)               # out of order (ahead)
    assert _summary(v.take()) == [("REQ", 0, 255), ("REQ", 1, 255), ("REQ", 1, 255),
                                  ("REQ", 1, 255)]
    v.item(items[1], 1)
    v.item(items[2], 2)
    assert _summary(v.take())[-1] == ("ACK", MAV_MISSION_ACCEPTED, 255)
    assert len(v.store.items) == 3


def test_pure_wrong_items_do_not_keep_an_upload_alive():
    v = PureVehicle()             # item timeout 0.25 s, 2 retries
    v.count(2, now=0.0)
    for step in range(1, 13):     # a wrong item every 0.1 s, never the expected one
        v.item(other_mission()[1], 1, now=0.1 * step)
    acks = [s for s in _summary(v.take()) if s[0] == "ACK"]
    # cancelled after 3 item timeouts (>= 0.75 s, seen at the 0.1 s steps); later items find
    # no transfer
    assert acks[0] == ("ACK", MAV_MISSION_OPERATION_CANCELLED, 255)
    assert acks[1:] and set(acks[1:]) == {("ACK", MAV_MISSION_ERROR, 255)}
    assert not v.server.upload_in_progress


def test_pure_item_timeout_retries_then_cancels_keeping_the_old_mission():
    v = PureVehicle()
    v.store.replace(other_mission())
    v.count(3, now=10.0)
    v.item(sample_items()[0], 0, now=10.0)
    v.take()
    v.server.update(10.2)             # before the 0.25 s item timeout: nothing
    assert v.take() == []
    v.server.update(10.25)
    v.server.update(10.5)
    assert _summary(v.take()) == [("REQ", 1, 255), ("REQ", 1, 255)]   # 2 retries
    v.server.update(10.76)
    assert _summary(v.take()) == [("ACK", MAV_MISSION_OPERATION_CANCELLED, 255)]
    assert not v.server.upload_in_progress
    assert comparable(v.store.items) == comparable(other_mission())
    v.item(sample_items()[1], 1, now=11.0)    # a late item of the abandoned upload
    assert _summary(v.take()) == [("ACK", MAV_MISSION_ERROR, 255)]


def test_pure_second_gcs_is_denied_and_same_gcs_restarts():
    v = PureVehicle()
    v.count(2, src=GCS_A)
    v.item(other_mission()[0], 0, src=GCS_A)
    v.take()
    v.count(5, src=GCS_B)
    v.feed(mavlink2.MAVLink_mission_write_partial_list_message(*VEHICLE, 0, 0, 0), src=GCS_B)
    assert _summary(v.take()) == [("ACK", MAV_MISSION_DENIED, 254)] * 2
    assert v.server.upload_partner == GCS_A
    v.count(1, src=GCS_A)                     # the same GCS starts over
    assert _summary(v.take()) == [("REQ", 0, 255)]
    v.item(sample_items()[7], 0, src=GCS_A)
    assert _summary(v.take()) == [("ACK", MAV_MISSION_ACCEPTED, 255)]
    assert [it.command for it in v.store.items] == [20]
    v.count(0, src=GCS_B)                     # idle again: GCS B may upload now
    assert _summary(v.take()) == [("ACK", MAV_MISSION_ACCEPTED, 254)]
    assert v.store.items == ()


def test_pure_addressing():
    v = PureVehicle()
    assert not v.count(1, target=(2, 1))      # another system
    assert not v.count(1, target=(1, 2))      # another component
    assert not v.count(1, src=VEHICLE)        # our own echo
    assert v.out == []
    assert v.count(1, target=(1, 0))          # component 0: every component
    assert _summary(v.take()) == [("REQ", 0, 255)]
    assert v.count(1, target=(0, 0))          # broadcast, as MAVLink routing defines
    assert _summary(v.take()) == [("REQ", 0, 255)]
    assert not v.server.handle_message(_parsed(mavlink2.MAVLink_heartbeat_message(
        6, 8, 0, 0, 4, 3)), 0.0)


def test_pure_other_mission_types_are_unsupported():
    v = PureVehicle()
    v.store.replace(other_mission())
    v.count(3, mission_type=1)
    v.feed(mavlink2.MAVLink_mission_request_list_message(*VEHICLE, 2))
    v.feed(mavlink2.MAVLink_mission_clear_all_message(*VEHICLE, 1))
    v.feed(mavlink2.MAVLink_mission_write_partial_list_message(*VEHICLE, 0, 0, 2))
    out = v.take()
    assert [(m.type, m.mission_type) for m in out] == [
        (MAV_MISSION_UNSUPPORTED, 1), (MAV_MISSION_UNSUPPORTED, 2), (MAV_MISSION_UNSUPPORTED, 1),
        (MAV_MISSION_UNSUPPORTED, 2)]
    assert len(v.store.items) == 2
    v.feed(mavlink2.MAVLink_mission_clear_all_message(*VEHICLE, 255))   # ALL clears the mission
    assert [(m.type, m.mission_type) for m in v.take()] == [(MAV_MISSION_ACCEPTED, 255)]
    assert v.store.items == () and v.changes == [(0, 0)]


def test_pure_fence_item_during_upload_leaves_the_upload_alone():
    v = PureVehicle()
    v.count(1)
    v.take()
    fence = MissionItem.from_global(0, 5001, 47.0, 8.0, mission_type=1)
    v.item(fence, 0)
    assert [(m.type, m.mission_type) for m in v.take()] == [(MAV_MISSION_UNSUPPORTED, 1)]
    v.item(other_mission()[0], 0)
    assert _summary(v.take()) == [("ACK", MAV_MISSION_ACCEPTED, 255)]


def test_pure_repeated_final_item_gets_the_ack_again():
    v = PureVehicle()
    v.upload(other_mission(), now=1.0)
    v.take()
    v.item(other_mission()[1], 1, now=1.5)    # the GCS did not get the ACK and resends
    assert _summary(v.take()) == [("ACK", MAV_MISSION_ACCEPTED, 255)]
    v.item(other_mission()[1], 1, now=9.0)    # long after: no transfer, an error
    assert _summary(v.take()) == [("ACK", MAV_MISSION_ERROR, 255)]
    assert v.changes == [(2, 0)]


def test_pure_repeated_refused_item_gets_the_same_refusal():
    v = PureVehicle()
    v.count(2, now=1.0)
    bad = MissionItem(seq=0, frame=3, command=22)
    v.item(bad, 0, now=1.0)
    v.item(bad, 0, now=1.1)                   # a repeat (the GCS missed the refusal)
    sent = v.take()
    # The refusal is said once, naming the item and the reason (issue 13, point 4).
    assert _summary(sent) == [("REQ", 0, 255), ("STATUSTEXT",),
                              ("ACK", MAV_MISSION_UNSUPPORTED, 255),
                              ("ACK", MAV_MISSION_UNSUPPORTED, 255)]
    assert sent[1].text.startswith("Mission upload refused: item 0: command 22")
    v.item(bad, 1, now=1.2)                   # any other item: no transfer
    assert _summary(v.take()) == [("ACK", MAV_MISSION_ERROR, 255)]


def test_pure_item_past_the_count_is_invalid_sequence():
    v = PureVehicle()
    v.store.replace(other_mission())
    v.count(2)
    v.item(sample_items()[0], 0)
    v.item(sample_items()[1], 2)              # seq 2 of a 2-item upload
    assert _summary(v.take())[-1] == ("ACK", MAV_MISSION_INVALID_SEQUENCE, 255)
    assert not v.server.upload_in_progress
    assert comparable(v.store.items) == comparable(other_mission())


def test_pure_download_snapshot_is_consistent():
    v = PureVehicle()
    v.store.replace(sample_items())
    v.feed(mavlink2.MAVLink_mission_request_list_message(*VEHICLE, 0), src=GCS_A)
    assert v.take()[0].count == 8
    v.upload(other_mission(), src=GCS_B)      # the mission changes during A's download
    v.take()
    v.feed(mavlink2.MAVLink_mission_request_int_message(*VEHICLE, 5, 0), src=GCS_A)
    [reply] = v.take()
    assert reply.get_type() == "MISSION_ITEM_INT" and reply.seq == 5
    assert reply.x == sample_items()[5].x
    v.feed(mavlink2.MAVLink_mission_ack_message(*VEHICLE, 0, 0), src=GCS_A)
    v.feed(mavlink2.MAVLink_mission_request_int_message(*VEHICLE, 5, 0), src=GCS_A)
    assert _summary(v.take()) == [("ACK", MAV_MISSION_INVALID_SEQUENCE, 255)]


def test_pure_set_current_and_failure_statustext():
    v = PureVehicle()
    v.store.replace(sample_items())
    v.feed(mavlink2.MAVLink_mission_set_current_message(*VEHICLE, 4))
    [current] = v.take()
    assert current.get_type() == "MISSION_CURRENT" and current.seq == 4 and current.total == 8
    assert v.store.current == 4 and v.currents == [4]
    v.feed(mavlink2.MAVLink_mission_set_current_message(*VEHICLE, 8))
    [text] = v.take()
    assert text.get_type() == "STATUSTEXT" and "no item 8" in text.text
    assert v.store.current == 4
    assert v.server.set_current(0) and v.store.current == 0


def test_pure_partial_write_ranges():
    v = PureVehicle(store=MissionStore(limits=MissionLimits(capacity=4)))
    v.store.replace(other_mission())

    def partial(start, end):
        v.feed(mavlink2.MAVLink_mission_write_partial_list_message(*VEHICLE, start, end, 0))
        return _summary(v.take())

    assert partial(3, 3) == [("ACK", MAV_MISSION_INVALID_SEQUENCE, 255)]   # gap after item 1
    assert partial(1, 0) == [("ACK", MAV_MISSION_INVALID_SEQUENCE, 255)]   # end < start
    assert partial(-1, 0) == [("ACK", MAV_MISSION_INVALID_SEQUENCE, 255)]
    assert partial(2, 4) == [("ACK", MAV_MISSION_NO_SPACE, 255)]           # 5 > capacity 4
    assert partial(2, 3) == [("REQ", 2, 255)]                              # append two
    v.item(sample_items()[1], 1)                                           # below the range
    assert _summary(v.take()) == [("ACK", MAV_MISSION_INVALID_SEQUENCE, 255)]
    assert len(v.store.items) == 2


def test_pure_store_failure_answers_error_and_keeps_the_mission(tmp_path, monkeypatch):
    v = PureVehicle(store=MissionStore(tmp_path / "m.json"))
    v.store.replace(other_mission())

    def failing_replace(src, dst):
        raise OSError("read-only file system")

    monkeypatch.setattr(mission_module.os, "replace", failing_replace)
    v.upload(sample_items()[:1])
    assert _summary(v.take())[-1] == ("ACK", MAV_MISSION_ERROR, 255)
    assert comparable(v.store.items) == comparable(other_mission())
    assert v.changes == []


def test_pure_home_position_message():
    v = PureVehicle()
    assert v.server.home_position_message() is None
    v.store.set_home(HomePosition.from_degrees(47.5, 8.25, 12.345))
    msg = v.server.home_position_message()
    assert (msg.latitude, msg.longitude, msg.altitude) == (475000000, 82500000, 12345)
    cur = v.server.mission_current_message()
    assert (cur.seq, cur.total, cur.mission_state) == (0, 0, 1)   # MISSION_STATE_NO_MISSION


# =============================================================================================
# Loopback harness
# =============================================================================================
def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class VehicleHarness:
    """A vehicle in a thread: a MissionServer on a pymavlink connection, heartbeats at 5 Hz, and
    the two commands the mission tool sends (MISSION_START, REQUEST_MESSAGE HOME_POSITION).

    Parameters
    ----------
    url : str, optional
        The vehicle's end; default ``udpin`` on a free loopback port (:attr:`gcs_url` is then
        the GCS's ``udpout`` URL to it).
    """

    def __init__(self, store=None, url=None, timeouts=FAST_SERVER,
                 start_result=MAV_RESULT_ACCEPTED):
        self.port = free_udp_port() if url is None else None
        self.url = url or f"udpin:127.0.0.1:{self.port}"
        self.store = store if store is not None else MissionStore()
        self.conn = mavutil.mavlink_connection(self.url, source_system=VEHICLE[0],
                                               source_component=VEHICLE[1],
                                               dialect="ardupilotmega")
        self.lock = threading.Lock()
        self.sent = []
        self.changes = []
        self.start_commands = []
        self.start_result = start_result
        self.server = MissionServer(
            self.store, self._send, *VEHICLE, timeouts,
            on_mission_changed=lambda items, cur: self.changes.append(len(items)))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="vehicle-harness", daemon=True)

    @property
    def gcs_url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.conn.close()

    def sent_of(self, mtype):
        with self.lock:
            return [m for m in self.sent if m.get_type() == mtype]

    def _send(self, msg):
        self.conn.mav.send(msg)
        with self.lock:
            self.sent.append(msg)

    def _run(self):
        next_heartbeat = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_heartbeat:
                self.conn.mav.heartbeat_send(MAV_TYPE_SURFACE_BOAT, MAV_AUTOPILOT_ARDUPILOTMEGA,
                                             0, 0, MAV_STATE_ACTIVE)
                next_heartbeat = now + 0.2
            msg = self.conn.recv_match(blocking=True, timeout=0.01)
            if msg is not None and msg.get_type() != "BAD_DATA":
                if not self.server.handle_message(msg, time.monotonic()) \
                        and msg.get_type() == "COMMAND_LONG":
                    self._command(msg)
            self.server.update(time.monotonic())

    def _command(self, msg):
        if msg.target_system not in (0, VEHICLE[0]):
            return
        reply_to = dict(target_system=msg.get_srcSystem(), target_component=msg.get_srcComponent())
        result = MAV_RESULT_UNSUPPORTED
        if msg.command == MAV_CMD_MISSION_START:
            self.start_commands.append((msg.param1, msg.param2))
            result = self.start_result
        elif msg.command == MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 242:
            home = self.server.home_position_message()
            if home is None:
                result = MAV_RESULT_FAILED
            else:
                self._send(home)
                result = MAV_RESULT_ACCEPTED
        self._send(mavlink2.MAVLink_command_ack_message(command=msg.command, result=result,
                                                        progress=0, result_param2=0, **reply_to))


class RawGcs:
    """A raw pymavlink GCS for injecting messages."""

    def __init__(self, vehicle: VehicleHarness, ids=GCS_A):
        self.ids = ids
        self.conn = mavutil.mavlink_connection(vehicle.gcs_url, source_system=ids[0],
                                               source_component=ids[1], dialect="ardupilotmega")
        self.mav = self.conn.mav

    def close(self):
        self.conn.close()

    def expect(self, types, timeout=1.0, cond=lambda m: True):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.conn.recv_match(type=types, blocking=True,
                                     timeout=max(0.0, deadline - time.monotonic()))
            if m is None:
                continue
            if getattr(m, "target_system", self.ids[0]) != self.ids[0]:
                continue
            if cond(m):
                return m
        raise AssertionError(f"no {types} within {timeout} s")

    def send_item(self, item, seq=None):
        f = item.message_fields()
        f["seq"] = item.seq if seq is None else seq
        self.mav.send(mavlink2.MAVLink_mission_item_int_message(*VEHICLE, **f))

    def send_count(self, n):
        self.mav.mission_count_send(*VEHICLE, n, 0)


@pytest.fixture
def vehicle():
    with VehicleHarness() as v:
        yield v


@pytest.fixture
def client_factory(vehicle):
    conns = []

    def make(ids=GCS_A, target_component=1, timeouts=FAST_CLIENT, progress=None):
        conn = mavutil.mavlink_connection(vehicle.gcs_url, source_system=ids[0],
                                          source_component=ids[1], dialect="ardupilotmega")
        conns.append(conn)
        return MissionClient(conn, VEHICLE[0], target_component, timeouts, progress=progress)

    yield make
    for c in conns:
        c.close()


@pytest.fixture
def raw_factory(vehicle):
    raws = []

    def make(ids=GCS_A):
        raw = RawGcs(vehicle, ids)
        raws.append(raw)
        return raw

    yield make
    for r in raws:
        r.close()


# =============================================================================================
# Loopback tests
# =============================================================================================
def test_upload_download_round_trip(vehicle, client_factory):
    progress = []
    client = client_factory(progress=lambda op, done, total: progress.append((op, done, total)))
    client.upload(sample_items())
    assert comparable(vehicle.store.items) == comparable(sample_items())
    downloaded = client.download()
    assert comparable(downloaded) == comparable(sample_items())
    assert [it.current for it in downloaded] == [1, 0, 0, 0, 0, 0, 0, 0]
    assert progress[:8] == [("upload", i, 8) for i in range(1, 9)]
    assert progress[8:] == [("download", i, 8) for i in range(1, 9)]
    assert vehicle.changes == [8]


def test_target_component_zero(vehicle, client_factory):
    client = client_factory(target_component=0)
    client.upload(other_mission())
    assert comparable(client.download()) == comparable(other_mission())


def test_clear(vehicle, client_factory):
    client = client_factory()
    client.upload(sample_items())
    client.clear()
    assert vehicle.store.items == ()
    assert client.download() == []


def test_set_current(vehicle, client_factory):
    client = client_factory()
    client.upload(sample_items())
    client.set_current(5)
    assert vehicle.store.current == 5
    assert [it.current for it in client.download()].index(1) == 5
    slow = client_factory(timeouts=ProtocolTimeouts(0.3, 0.3, 1))
    with pytest.raises(MissionTimeout, match="no item 9"):
        slow.set_current(9)
    assert vehicle.store.current == 5


def test_count_zero_empties_the_mission(vehicle, client_factory):
    client = client_factory()
    client.upload(sample_items())
    client.upload([])
    assert vehicle.store.items == () and vehicle.changes == [8, 0]


def test_count_65535_is_no_space(vehicle, client_factory, raw_factory):
    client = client_factory()
    client.upload(other_mission())
    raw = raw_factory()
    raw.send_count(65535)
    ack = raw.expect("MISSION_ACK")
    assert ack.type == MAV_MISSION_NO_SPACE
    with pytest.raises(MissionRefused) as info:
        client.upload([other_mission()[0]] * 1001)          # capacity 1000
    assert info.value.result_name == "MAV_MISSION_NO_SPACE" and info.value.seq is None
    assert comparable(vehicle.store.items) == comparable(other_mission())


@pytest.mark.parametrize("bad, result", [
    (MissionItem(seq=1, frame=3, command=22, z=10.0), "MAV_MISSION_UNSUPPORTED"),   # TAKEOFF
    (MissionItem(seq=1, frame=1, command=16, x=10, y=10), "MAV_MISSION_UNSUPPORTED_FRAME"),
    (MissionItem.from_global(1, 16, 90.5, 8.0), "MAV_MISSION_INVALID_PARAM5_X"),
    (MissionItem.from_global(1, 16, 47.0, -180.5), "MAV_MISSION_INVALID_PARAM6_Y"),
    (MissionItem.from_global(1, 16, 47.0, 8.0, param1=NAN), "MAV_MISSION_INVALID_PARAM1"),
    (MissionItem.from_global(1, 16, 47.0, 8.0, param2=-1.0), "MAV_MISSION_INVALID_PARAM2"),
])
def test_refused_item_keeps_the_previous_mission(vehicle, client_factory, bad, result):
    client = client_factory()
    client.upload(other_mission())
    with pytest.raises(MissionRefused) as info:
        client.upload([sample_items()[0], bad, sample_items()[2]])
    assert info.value.result_name == result and info.value.seq == 1
    assert result in str(info.value) and "item 1" in str(info.value)
    assert comparable(vehicle.store.items) == comparable(other_mission())
    assert comparable(client.download()) == comparable(other_mission())


@pytest.mark.parametrize("field, result", [("x", MAV_MISSION_INVALID_PARAM5_X),
                                           ("y", MAV_MISSION_INVALID_PARAM6_Y)])
def test_nan_coordinates_in_legacy_items(vehicle, client_factory, raw_factory, field, result):
    client_factory().upload(other_mission())
    raw = raw_factory()
    raw.send_count(1)
    raw.expect("MISSION_REQUEST_INT", cond=lambda m: m.seq == 0)
    coords = {"x": 47.0, "y": 8.0, field: NAN}
    raw.mav.mission_item_send(*VEHICLE, 0, 3, 16, 0, 1, 0, 0, 0, 0, coords["x"], coords["y"],
                              0, 0)
    assert raw.expect("MISSION_ACK").type == result
    assert comparable(vehicle.store.items) == comparable(other_mission())


def test_legacy_item_upload_and_legacy_request(vehicle, raw_factory):
    raw = raw_factory()
    raw.send_count(1)
    raw.expect("MISSION_REQUEST_INT", cond=lambda m: m.seq == 0)
    raw.mav.mission_item_send(*VEHICLE, 0, 3, 16, 0, 1, 2.0, 0, 0, 0, 47.25, 8.5, 0, 0)
    assert raw.expect("MISSION_ACK").type == MAV_MISSION_ACCEPTED
    assert (vehicle.store.items[0].x, vehicle.store.items[0].y) == (472500000, 85000000)
    raw.mav.mission_request_send(*VEHICLE, 0, 0)           # deprecated request: answered INT
    item = raw.expect("MISSION_ITEM_INT")
    assert (item.seq, item.x, item.param1) == (0, 472500000, 2.0)


def test_duplicate_and_out_of_order_items_transfer_completes(vehicle, raw_factory):
    raw = raw_factory()
    items = sample_items()
    raw.send_count(len(items))
    raw.expect("MISSION_REQUEST_INT", cond=lambda m: m.seq == 0)
    raw.send_item(items[0])
    raw.expect("MISSION_REQUEST_INT", cond=lambda m: m.seq == 1)
    raw.send_item(items[0])                                  # duplicate
    raw.send_item(items[3])                                  # ahead of order
    raw.send_item(items[2])
    assert raw.expect("MISSION_REQUEST_INT").seq == 1         # the expected one, again
    for it in items[1:]:
        raw.send_item(it)
        raw.send_item(it)                                    # every item twice
    assert raw.expect("MISSION_ACK").type == MAV_MISSION_ACCEPTED
    assert comparable(vehicle.store.items) == comparable(items)


def test_item_seq_past_the_count(vehicle, client_factory, raw_factory):
    client_factory().upload(other_mission())
    raw = raw_factory()
    raw.send_count(2)
    raw.expect("MISSION_REQUEST_INT", cond=lambda m: m.seq == 0)
    raw.send_item(sample_items()[0], seq=2)
    assert raw.expect("MISSION_ACK").type == MAV_MISSION_INVALID_SEQUENCE
    assert comparable(vehicle.store.items) == comparable(other_mission())


def test_abandoned_upload_times_out_and_keeps_the_previous_mission(vehicle, client_factory,
                                                                    raw_factory):
    client_factory().upload(other_mission())
    raw = raw_factory()
    raw.send_count(5)
    raw.expect("MISSION_REQUEST_INT", cond=lambda m: m.seq == 0)
    raw.send_item(sample_items()[0])
    raw.send_item(sample_items()[1], seq=1)
    started = time.monotonic()
    ack = raw.expect("MISSION_ACK", timeout=2.0)
    waited = time.monotonic() - started
    assert ack.type == MAV_MISSION_OPERATION_CANCELLED
    # item 2 requested once, then re-requested max_retries times, item_s apart
    assert len([m for m in vehicle.sent_of("MISSION_REQUEST_INT") if m.seq == 2]) \
        == FAST_SERVER.max_retries + 1
    assert waited >= FAST_SERVER.item_s * FAST_SERVER.max_retries
    assert not vehicle.server.upload_in_progress
    assert comparable(vehicle.store.items) == comparable(other_mission())
    assert vehicle.changes == [2]


def test_two_gcs_one_denied_other_succeeds(vehicle, client_factory, raw_factory):
    raw_a = raw_factory(GCS_A)
    raw_a.send_count(2)
    raw_a.expect("MISSION_REQUEST_INT", cond=lambda m: m.seq == 0)
    client_b = client_factory(GCS_B)
    with pytest.raises(MissionRefused) as info:
        client_b.upload(sample_items())
    assert info.value.result_name == "MAV_MISSION_DENIED"
    for it in other_mission():
        raw_a.send_item(it)
    assert raw_a.expect("MISSION_ACK").type == MAV_MISSION_ACCEPTED
    assert comparable(vehicle.store.items) == comparable(other_mission())
    client_b.upload(sample_items())                          # B's turn once A is done
    assert comparable(vehicle.store.items) == comparable(sample_items())


def test_two_gcs_uploading_at_once():
    missions = {GCS_A: sample_items(), GCS_B: other_mission() * 20}
    finished = {ids: threading.Event() for ids in missions}
    outcome = {}
    barrier = threading.Barrier(2)

    def hold_until_other_finished(ids):
        # The first GCS to get going waits (after its first item) for the other's answer, so
        # the two uploads overlap however the threads are scheduled.
        other = next(o for o in missions if o != ids)
        return lambda op, done, total: done == 1 and finished[other].wait(3.0)

    # Server timeouts long enough for the held upload to survive the wait.
    with VehicleHarness(timeouts=ProtocolTimeouts(1.0, 0.5, 8)) as v:
        conns = {ids: mavutil.mavlink_connection(v.gcs_url, source_system=ids[0],
                                                 source_component=ids[1],
                                                 dialect="ardupilotmega") for ids in missions}
        clients = {ids: MissionClient(conns[ids], 1, 1, ProtocolTimeouts(1.0, 0.5, 8),
                                      progress=hold_until_other_finished(ids))
                   for ids in missions}

        def run(ids):
            barrier.wait()
            try:
                clients[ids].upload(missions[ids])
                outcome[ids] = "ok"
            except MissionRefused as exc:
                outcome[ids] = exc.result_name
            finally:
                finished[ids].set()

        threads = [threading.Thread(target=run, args=(ids,)) for ids in missions]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=10)
        for c in conns.values():
            c.close()
    assert sorted(outcome.values()) == ["MAV_MISSION_DENIED", "ok"]
    winner = next(ids for ids, r in outcome.items() if r == "ok")
    assert comparable(v.store.items) == comparable(missions[winner])
    assert v.changes == [len(missions[winner])]


def test_partial_write(vehicle, client_factory, raw_factory):
    client = client_factory()
    client.upload(sample_items())
    client.set_current(6)
    raw = raw_factory()
    replacement = [MissionItem.from_global(2, 16, 47.41, 8.56),
                   MissionItem.from_global(3, 16, 47.42, 8.57)]
    raw.mav.mission_write_partial_list_send(*VEHICLE, 2, 3, 0)
    for it in replacement:
        req = raw.expect("MISSION_REQUEST_INT")
        assert req.seq == it.seq
        raw.send_item(it)
    assert raw.expect("MISSION_ACK").type == MAV_MISSION_ACCEPTED
    expected = sample_items()[:2] + replacement + sample_items()[4:]
    assert comparable(client.download()) == comparable(expected)
    assert vehicle.store.current == 6                        # kept by a partial write
    raw.mav.mission_write_partial_list_send(*VEHICLE, 9, 9, 0)   # past the end + 1
    assert raw.expect("MISSION_ACK").type == MAV_MISSION_INVALID_SEQUENCE


def test_unsupported_mission_type_over_the_link(vehicle, raw_factory):
    raw = raw_factory()
    raw.mav.mission_count_send(*VEHICLE, 3, 1)               # fence
    ack = raw.expect("MISSION_ACK")
    assert (ack.type, ack.mission_type) == (MAV_MISSION_UNSUPPORTED, 1)


class LossyProxy:
    """A UDP relay between one GCS and the vehicle that drops a fraction of the datagrams in
    each direction (seeded pseudo-random choice)."""

    def __init__(self, vehicle_port: int, drop_fraction: float, seed: int):
        import random
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.port = self.sock.getsockname()[1]
        self.vehicle_addr = ("127.0.0.1", vehicle_port)
        self.gcs_addr = None
        self.drop_fraction = drop_fraction
        self.rng = random.Random(seed)
        self.dropped = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()

    def _run(self):
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            if addr == self.vehicle_addr:
                dest = self.gcs_addr
            else:
                self.gcs_addr, dest = addr, self.vehicle_addr
            if dest is None:
                continue
            if self.rng.random() < self.drop_fraction:
                self.dropped += 1
                continue
            self.sock.sendto(data, dest)


def test_transfer_survives_packet_loss():
    items = [MissionItem.from_global(i, 16, 47.0 + i * 1e-3, 8.0 + i * 1e-3, param2=float(i))
             for i in range(25)]
    with VehicleHarness(timeouts=ProtocolTimeouts(0.2, 0.05, 12)) as v, \
            LossyProxy(v.port, drop_fraction=0.2, seed=5) as proxy:
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{proxy.port}", source_system=255,
                                          source_component=190, dialect="ardupilotmega")
        try:
            client = MissionClient(conn, 1, 1, ProtocolTimeouts(0.2, 0.05, 12))
            client.upload(items)
            assert comparable(v.store.items) == comparable(items)
            assert comparable(client.download()) == comparable(items)
        finally:
            conn.close()
    assert proxy.dropped > 10                                  # the link really was lossy


def test_persistence_across_a_restart(tmp_path):
    path = tmp_path / "mission.json"
    with VehicleHarness(store=MissionStore(path)) as first:
        conn = mavutil.mavlink_connection(first.gcs_url, source_system=255, source_component=190,
                                          dialect="ardupilotmega")
        client = MissionClient(conn, 1, 1, FAST_CLIENT)
        client.upload(sample_items())
        client.set_current(3)
        conn.close()
    with VehicleHarness(store=MissionStore(path)) as second:
        conn = mavutil.mavlink_connection(second.gcs_url, source_system=255,
                                          source_component=190, dialect="ardupilotmega")
        downloaded = MissionClient(conn, 1, 1, FAST_CLIENT).download()
        conn.close()
    assert comparable(downloaded) == comparable(sample_items())
    assert [it.current for it in downloaded].index(1) == 3


def test_corrupt_store_starts_empty_over_the_link(tmp_path, caplog):
    path = tmp_path / "mission.json"
    path.write_text('{"format": "sailboat-mission", "items": [')
    with caplog.at_level(logging.ERROR):
        store = MissionStore(path)
    with VehicleHarness(store=store) as v:
        conn = mavutil.mavlink_connection(v.gcs_url, source_system=255, source_component=190,
                                          dialect="ardupilotmega")
        client = MissionClient(conn, 1, 1, FAST_CLIENT)
        assert client.download() == []
        client.upload(other_mission())
        conn.close()
    assert (tmp_path / "mission.json.corrupt").exists()
    assert len(MissionStore(path).items) == 2


def test_client_times_out_without_a_vehicle():
    port = free_udp_port()
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                      source_component=190, dialect="ardupilotmega")
    try:
        client = MissionClient(conn, 1, 1, ProtocolTimeouts(0.05, 0.05, 2))
        started = time.monotonic()
        with pytest.raises(MissionTimeout, match="upload: no request for item 0 after 3 attempts"):
            client.upload(other_mission())
        assert time.monotonic() - started >= 0.15
        with pytest.raises(MissionTimeout, match="download"):
            client.download()
    finally:
        conn.close()
