"""The ground-station mission tool (``python -m tools.mission``) and the ``.plan`` reader/writer.

The tool's ``main()`` runs against the loopback vehicle of ``tests/test_mission_protocol.py``
(a MissionServer in a thread on a free UDP port), with shortened protocol timeouts.
"""
from __future__ import annotations

import copy
import io
import json
import math

import pytest

from mavlink_bridge.mission import HomePosition, MissionItem, MissionStore
from tests.test_mission_protocol import VehicleHarness, free_udp_port
from tools import mission as tool
from tools import plan as planfile
from tools import waypoints as wpl

FAST = ["--timeout", "0.4", "--item-timeout", "0.15", "--retries", "3",
        "--heartbeat-timeout", "3"]
HOME = HomePosition.from_degrees(47.3977419, 8.5455938, 488.5)


def run_tool(*argv):
    out, err = io.StringIO(), io.StringIO()
    status = tool.main(list(argv), out=out, err=err)
    return status, out.getvalue(), err.getvalue()


@pytest.fixture
def vehicle():
    # ArduPilot's convention, as the autopilot keeps it: item 0 is home.
    store = MissionStore(home_item=True)
    store.set_home(HOME)
    with VehicleHarness(store=store) as v:
        yield v


def qgc_plan():
    """A plan as QGroundControl writes it, with the keys it writes (plus some it does not)."""
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": 15,
            "firmwareType": 3,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": 5,
            "items": [
                {"autoContinue": True, "command": 178, "doJumpId": 1, "frame": 2,
                 "params": [1, 3.5, -1, 0, 0, 0, 0], "type": "SimpleItem"},
                {"AMSLAltAboveTerrain": None, "Altitude": 0, "AltitudeMode": 1,
                 "autoContinue": True, "command": 16, "doJumpId": 2, "frame": 3,
                 "params": [0, 12.5, 0, None, 47.3985099, 8.5451002, 0], "type": "SimpleItem"},
                {"AMSLAltAboveTerrain": None, "Altitude": 2, "AltitudeMode": 2,
                 "autoContinue": True, "command": 16, "doJumpId": 3, "frame": 0,
                 "params": [5, 0, 0, None, 47.4001234, 8.5501234, 2], "type": "SimpleItem"},
                {"AMSLAltAboveTerrain": None, "Altitude": 0, "AltitudeMode": 1,
                 "autoContinue": False, "command": 17, "doJumpId": 4, "frame": 3,
                 "params": [0, 0, 30, None, 47.4012345, 8.5412345, 0], "type": "SimpleItem"},
                {"autoContinue": True, "command": 20, "doJumpId": 5, "frame": 2,
                 "params": [0, 0, 0, 0, 0, 0, 0], "type": "SimpleItem"},
            ],
            "plannedHomePosition": [47.3977419, 8.5455938, 488.5],
            "vehicleType": 11,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


# =============================================================================================
# .plan files
# =============================================================================================
def test_plan_read_write_round_trip_keeps_every_field(tmp_path):
    doc = qgc_plan()
    doc["customTopLevel"] = {"note": "kept", "list": [1, 2.5, None]}
    doc["mission"]["someFutureKey"] = [1, 2]
    doc["mission"]["items"][1]["someItemKey"] = "kept too"
    doc["mission"]["items"].append({"type": "ComplexItem", "complexItemType": "survey",
                                    "version": 4, "polygon": [[47.0, 8.0], [47.1, 8.1]],
                                    "TransectStyleComplexItem": {"Items": []}})
    doc["geoFence"]["circles"].append({"circle": {"center": [47.0, 8.0], "radius": 50},
                                       "inclusion": True, "version": 1})
    path = tmp_path / "in.plan"
    path.write_text(json.dumps(doc, indent=4))
    read = planfile.read_plan(path)
    assert read == doc
    planfile.write_plan(tmp_path / "out.plan", read)
    written = (tmp_path / "out.plan").read_text()
    assert json.loads(written) == doc
    assert list(json.loads(written)) == list(doc)        # key order kept
    planfile.write_plan(tmp_path / "again.plan", planfile.read_plan(tmp_path / "out.plan"))
    assert (tmp_path / "again.plan").read_text() == written


def test_plan_nan_is_written_as_null(tmp_path):
    doc = planfile.plan_document([MissionItem.from_global(0, 16, 47.0, 8.0, param4=math.nan)])
    planfile.write_plan(tmp_path / "x.plan", doc)
    text = (tmp_path / "x.plan").read_text()
    assert "NaN" not in text
    assert json.loads(text)["mission"]["items"][0]["params"][3] is None


def test_plan_items_conversion():
    pairs = planfile.mission_items(qgc_plan(), "p.plan")
    items = [p[0] for p in pairs]
    assert [it.command for it in items] == [178, 16, 16, 17, 20]
    assert [it.seq for it in items] == [0, 1, 2, 3, 4]
    assert (items[1].x, items[1].y, items[1].param2) == (473985099, 85451002, 12.5)
    assert math.isnan(items[1].param4)
    assert items[3].autocontinue == 0 and items[3].param3 == 30
    assert pairs[2][1] == "p.plan: mission.items[2]"


def test_plan_conversion_errors(tmp_path):
    doc = qgc_plan()
    doc["mission"]["items"].insert(1, {"type": "ComplexItem", "complexItemType": "survey"})
    with pytest.raises(planfile.PlanFileError, match=r"mission.items\[1\]: complex item"):
        planfile.mission_items(doc, "p.plan")
    doc = qgc_plan()
    doc["mission"]["items"][2]["params"][4] = None
    with pytest.raises(planfile.PlanFileError, match=r"mission.items\[2\]: latitude"):
        planfile.mission_items(doc, "p.plan")
    bad = tmp_path / "bad.plan"
    bad.write_text('{\n  "fileType": "Plan",\n  "mission": {"items": [}\n}\n')
    with pytest.raises(planfile.PlanFileError, match=r"bad.plan:3:\d+: invalid JSON"):
        planfile.read_plan(bad)
    doc = qgc_plan()
    doc["mission"]["items"][0]["params"] = [1, 2, 3]
    bad.write_text(json.dumps(doc))
    with pytest.raises(planfile.PlanFileError, match=r"mission.items\[0\]: 'params'"):
        planfile.read_plan(bad)


def _float32(value):
    import struct
    return struct.unpack("<f", struct.pack("<f", value))[0]


def test_plan_upload_download_round_trip_via_the_tool(vehicle, tmp_path):
    source = tmp_path / "mission.plan"
    planfile.write_plan(source, qgc_plan())
    status, out, err = run_tool("upload", str(source), "--connect", vehicle.gcs_url, *FAST)
    assert status == 0, err
    # plannedHomePosition is item 0 (the vehicle writes its own home there).
    assert "upload: 6/6 items" in out and "uploaded 6 items" in out
    assert [it.command for it in vehicle.store.items] == [16, 178, 16, 16, 17, 20]
    assert (vehicle.store.items[0].x, vehicle.store.items[0].y) == (HOME.latitude_e7,
                                                                   HOME.longitude_e7)

    target = tmp_path / "back.plan"
    status, out, err = run_tool("download", str(target), "--connect", vehicle.gcs_url, *FAST)
    assert status == 0, err
    assert "downloaded 6 items" in out
    back = planfile.read_plan(target)
    original = qgc_plan()
    assert set(back) >= {"fileType", "version", "groundStation", "mission", "geoFence",
                         "rallyPoints"}
    assert set(back["mission"]) >= {"cruiseSpeed", "firmwareType", "hoverSpeed", "items",
                                    "plannedHomePosition", "vehicleType", "version"}
    assert back["mission"]["plannedHomePosition"] == [HOME.latitude_deg, HOME.longitude_deg,
                                                      HOME.altitude_m]
    assert back["mission"]["vehicleType"] == 11 and back["mission"]["firmwareType"] == 3
    for got, want in zip(back["mission"]["items"], original["mission"]["items"]):
        assert list(got) == list(want)                   # every key QGC writes, same order
        assert {k: v for k, v in got.items() if k != "params"} == \
            {k: v for k, v in want.items() if k != "params"}
        expected_params = [None if p is None else _float32(p) for p in want["params"][:4]] + [
            want["params"][4], want["params"][5], _float32(want["params"][6])]
        assert got["params"] == expected_params
    assert len(back["mission"]["items"]) == len(original["mission"]["items"])


# =============================================================================================
# .waypoints files
# =============================================================================================
WAYPOINTS = (
    "QGC WPL 110\n"
    "0\t1\t0\t16\t0\t0\t0\t0\t47.3977419\t8.5455938\t488.5\t1\n"
    "1\t0\t3\t16\t0\t5\t0\t0\t47.3985099\t8.5451002\t0\t1\n"
    "\n"
    "2\t0\t2\t178\t1\t3.5\t-1\t0\t0\t0\t0\t1\n"
    "3\t0\t6\t16\t2.5\t0\t0\t0\t-47.4001234\t-8.5501234\t0\t1\n"
    "4\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1\n"
)


def test_waypoints_upload_and_download_via_the_tool(vehicle, tmp_path):
    source = tmp_path / "mission.waypoints"
    source.write_text(WAYPOINTS)
    status, out, err = run_tool("upload", str(source), "--connect", vehicle.gcs_url, *FAST)
    assert status == 0, err
    assert "mission.waypoints:2: line 0 is home (item 0" in out
    items = vehicle.store.items
    assert [it.command for it in items] == [16, 16, 178, 16, 20]
    assert (items[0].x, items[0].y) == (HOME.latitude_e7, HOME.longitude_e7)   # the vehicle's
    assert (items[1].x, items[1].y, items[1].param2) == (473985099, 85451002, 5.0)
    assert (items[3].x, items[3].y, items[3].param1) == (-474001234, -85501234, 2.5)

    target = tmp_path / "back.waypoints"
    status, out, err = run_tool("download", str(target), "--connect", vehicle.gcs_url, *FAST)
    assert status == 0, err
    rows = wpl.read_waypoints(target)
    assert (rows[0].seq, rows[0].command, rows[0].frame) == (0, 16, 0)     # home as line 0
    assert (rows[0].x, rows[0].y, rows[0].z) == (47.3977419, 8.5455938, 488.5)
    written = wpl.read_waypoints(source)
    assert len(rows) == len(written)
    for got, want in zip(rows[1:], written[1:]):
        assert got.seq == want.seq
        assert (got.frame, got.command, got.autocontinue) == \
            (want.frame, want.command, want.autocontinue)
        assert (got.param1, got.param2, got.param3, got.param4) == \
            (want.param1, want.param2, want.param3, want.param4)
        assert (got.x, got.y, got.z) == (want.x, want.y, want.z)
    assert rows[1].current == 1 and all(r.current == 0 for r in rows[2:])   # item 1 current
    # ... and reading it back for upload gives the same mission
    again = tool.load_mission_file(target)
    assert [it.message_fields() for it in again.items[1:]] == \
        [dict(it.message_fields(), current=0) for it in items[1:]]


def test_waypoints_without_home_line(vehicle, tmp_path):
    source = tmp_path / "plain.waypoints"
    source.write_text("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\t47.1\t8.1\t0\t1\n"
                      "1\t0\t3\t16\t0\t0\t0\t0\t47.2\t8.2\t0\t1\n")
    status, out, err = run_tool("upload", str(source), "--no-home-line", "--connect",
                                vehicle.gcs_url, *FAST)
    assert status == 0, err
    assert [it.x for it in vehicle.store.items] == [HOME.latitude_e7, 471000000, 472000000]


def test_download_without_home_uses_the_first_waypoint(tmp_path):
    store = MissionStore()
    store.replace([MissionItem(seq=0, frame=2, command=178, param1=1, param2=2),
                   MissionItem(seq=1, frame=2, command=178, param1=1, param2=2),
                   MissionItem.from_global(2, 16, 10.5, 20.25)])
    with VehicleHarness(store=store) as v:
        target = tmp_path / "x.waypoints"
        status, out, err = run_tool("download", str(target), "--connect", v.gcs_url, *FAST)
    assert status == 0, err
    assert "no home position" in err
    rows = wpl.read_waypoints(target)
    assert (rows[0].x, rows[0].y) == (10.5, 20.25) and len(rows) == 3


# =============================================================================================
# Errors
# =============================================================================================
def test_bad_waypoints_file_names_the_line(tmp_path):
    bad = tmp_path / "bad.waypoints"
    lines = WAYPOINTS.splitlines()
    lines[4] = "2\t0\t2\t178\t1\t3.5\t-1"                     # too few fields on line 5
    bad.write_text("\n".join(lines) + "\n")
    status, out, err = run_tool("upload", str(bad), "--connect", "udpout:127.0.0.1:9", *FAST)
    assert status == 2
    assert "bad.waypoints:5" in err and "12 fields" in err


@pytest.mark.parametrize("row, needle", [
    ("3\t0\t6\t16\t0\t0\t0\t0\t95.0\t8.5\t0\t1", "MAV_MISSION_INVALID_PARAM5_X"),
    ("3\t0\t6\t16\t0\t0\t0\t0\t45.0\t-190\t0\t1", "MAV_MISSION_INVALID_PARAM6_Y"),
    ("3\t0\t6\t16\t0\t-3\t0\t0\t45.0\t8.5\t0\t1", "MAV_MISSION_INVALID_PARAM2"),
    ("3\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1", "MAV_MISSION_UNSUPPORTED"),
    ("3\t0\t1\t16\t0\t0\t0\t0\t5\t5\t0\t1", "MAV_MISSION_UNSUPPORTED_FRAME"),
])
def test_invalid_item_is_reported_before_connecting(tmp_path, row, needle):
    lines = WAYPOINTS.splitlines()
    lines[5] = row                       # line 6: seq 3 in the file, mission item 3
    bad = tmp_path / "bad.waypoints"
    bad.write_text("\n".join(lines) + "\n")
    status, out, err = run_tool("upload", str(bad), "--connect", "udpout:127.0.0.1:9", *FAST)
    assert status == 2
    assert "bad.waypoints:6: item 3: " in err and needle in err


def test_bad_plan_file_names_the_place(tmp_path):
    bad = tmp_path / "bad.plan"
    bad.write_text('{\n "fileType": "Plan",\n "mission": {"items": [1,]}\n}\n')
    status, out, err = run_tool("upload", str(bad), "--connect", "udpout:127.0.0.1:9", *FAST)
    assert status == 2 and "bad.plan:3:" in err and "invalid JSON" in err
    doc = qgc_plan()
    doc["mission"]["items"][3]["params"][5] = 200.0
    bad.write_text(json.dumps(doc))
    status, out, err = run_tool("upload", str(bad), "--connect", "udpout:127.0.0.1:9", *FAST)
    assert status == 2
    assert "mission.items[3]: item 4" in err and "MAV_MISSION_INVALID_PARAM6_Y" in err


def test_refused_item_names_result_seq_and_line(vehicle, tmp_path):
    vehicle.store.replace([MissionItem.from_global(0, 16, 1.0, 2.0),
                           MissionItem.from_global(1, 16, 1.0, 2.0)])
    lines = WAYPOINTS.splitlines()
    lines[5] = "3\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1"          # NAV_TAKEOFF, not checked locally
    source = tmp_path / "takeoff.waypoints"
    source.write_text("\n".join(lines) + "\n")
    status, out, err = run_tool("upload", str(source), "--no-check", "--connect",
                                vehicle.gcs_url, *FAST)
    assert status == 1
    assert "refused item 3" in err and "takeoff.waypoints:6" in err
    assert "MAV_MISSION_UNSUPPORTED" in err
    assert [it.x for it in vehicle.store.items] == [HOME.latitude_e7, 10000000]   # kept


def test_no_vehicle():
    port = free_udp_port()
    status, out, err = run_tool("clear", "--connect", f"udpout:127.0.0.1:{port}",
                                "--heartbeat-timeout", "0.3")
    assert status == 1 and "no HEARTBEAT" in err
    status, out, err = run_tool("clear", "--connect", "udpin:127.0.0.1")   # no port
    assert status == 1 and "cannot open udpin:127.0.0.1" in err


# =============================================================================================
# clear, set-current, start; the tool listening (udpin, its default kind of link)
# =============================================================================================
def test_clear_set_current_start(vehicle):
    vehicle.store.replace([MissionItem.from_global(i, 16, 1.0 + i, 2.0) for i in range(4)])
    status, out, err = run_tool("set-current", "2", "--connect", vehicle.gcs_url, *FAST)
    assert status == 0, err
    assert vehicle.store.current == 2 and "current item is 2" in out
    status, out, err = run_tool("start", "--connect", vehicle.gcs_url, *FAST)
    assert status == 0, err
    assert vehicle.start_commands == [(0.0, 0.0)] and "mission started" in out
    status, out, err = run_tool("clear", "--connect", vehicle.gcs_url, *FAST)
    assert status == 0, err
    # A cleared mission keeps home as item 0 (ArduPilot's), nothing to sail to.
    assert len(vehicle.store.items) == 1 and "mission cleared" in out
    assert (vehicle.store.items[0].x, vehicle.store.items[0].y) == (HOME.latitude_e7,
                                                                   HOME.longitude_e7)


def test_start_refused():
    with VehicleHarness(start_result=2) as v:                   # MAV_RESULT_DENIED
        status, out, err = run_tool("start", "--connect", v.gcs_url, *FAST)
    assert status == 1 and "MAV_RESULT_DENIED" in err


def test_tool_listening_with_udpin(tmp_path):
    port = free_udp_port()
    store = MissionStore()
    with VehicleHarness(store=store, url=f"udpout:127.0.0.1:{port}"):
        source = tmp_path / "m.plan"
        planfile.write_plan(source, qgc_plan())
        status, out, err = run_tool("upload", str(source), "--connect",
                                    f"udpin:127.0.0.1:{port}", *FAST)
    assert status == 0, err
    assert len(store.items) == 6                       # plannedHomePosition as item 0
    assert "vehicle: system 1 component 1" in out


def test_load_mission_file_reports_the_home_line(tmp_path):
    source = tmp_path / "m.waypoints"
    source.write_text(WAYPOINTS)
    loaded = tool.load_mission_file(source)
    assert len(loaded.items) == 5                      # line 0 (home) is item 0
    assert loaded.locations == [f"{source}:{line}" for line in (2, 3, 5, 6, 7)]
    assert any("line 0 is home" in n for n in loaded.notes)
    # --no-home-line: every line is a mission item, a home item goes in front.
    kept = tool.load_mission_file(source, home_line=False)
    assert len(kept.items) == 6 and kept.items[1].x == 473977419
    assert kept.locations[1] == f"{source}:2 (file seq 0)"
    doc = copy.deepcopy(qgc_plan())
    planfile.write_plan(tmp_path / "m.plan", doc)
    assert len(tool.load_mission_file(tmp_path / "m.plan").items) == 6


def test_empty_file_is_refused_unless_allowed(tmp_path):
    # Point 6 of issue 13: an empty file would clear the vehicle's mission without a word.
    source = tmp_path / "empty.waypoints"
    source.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t0\t1\n")
    status, out, err = run_tool("upload", str(source), "--connect", "udpout:127.0.0.1:9", *FAST)
    assert status == 2 and "no mission items after home" in err and "--allow-empty" in err
    assert len(tool.load_mission_file(source, allow_empty=True).items) == 1


@pytest.mark.parametrize("url, needle", [("udpin:0.0.0.0:abc", "port 'abc' is not a number"),
                                         ("udp:localhost:99999", "outside 0-65535"),
                                         ("tcp:x", "expected tcp:HOST:PORT")])
def test_watch_and_mission_name_a_bad_url(url, needle):
    # Issue 13, point 6: a bad URL is named with what is wrong, not a bare int() error.
    from tools import watch

    out, err = io.StringIO(), io.StringIO()
    assert watch.main(["--connect", url, "--once", "--timeout", "0.5"], out=out, err=err) == 2
    assert f"cannot open {url}" in err.getvalue() and needle in err.getvalue()
    assert "invalid literal" not in err.getvalue()
    status, _, tool_err = run_tool("clear", "--connect", url)
    assert status == 1 and needle in tool_err
