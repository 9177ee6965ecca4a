"""Tests of the private MAVLink dialect: reproducible generation, free ids, use through mavutil."""
from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from mavlink_bridge import dialect
from mavlink_bridge.dialect import sailboat
from mavlink_bridge.links import Link
from mavlink_bridge.vehicle_link import ApparentWindRecord, FrameEndRecord
from tools import gen_dialect


def message_ids(xml_path: Path) -> dict[int, str]:
    """Message id -> name declared directly in one MAVLink XML file (not its includes)."""
    text = xml_path.read_text(encoding="utf-8")
    return {int(number): name for number, name in re.findall(r'<message id="(\d+)" name="(\w+)"', text)}


def test_regenerated_module_is_identical_to_the_committed_one(tmp_path):
    fresh = gen_dialect.generate(tmp_path / "sailboat.py")
    committed = gen_dialect.DIALECT_MODULE
    recorded = gen_dialect.recorded_pymavlink_version(committed)
    assert recorded is not None, "committed module lacks the generator header"
    if recorded == gen_dialect.pymavlink_version():
        assert fresh.read_bytes() == committed.read_bytes(), \
            "mavlink_bridge/dialect/sailboat.py is out of date: run python -m tools.gen_dialect"
        return
    # Another pymavlink generated the committed file: the text may differ, the wire must not.
    namespace: dict = {}
    exec(compile(fresh.read_text(encoding="utf-8"), str(fresh), "exec"), namespace)
    for name in ("MAVLink_sailboat_apparent_wind_message", "MAVLink_sailboat_frame_end_message",
                 "MAVLink_gps_input_message", "MAVLink_attitude_message",
                 "MAVLink_hil_actuator_controls_message", "MAVLink_actuator_output_status_message"):
        fresh_class, committed_class = namespace[name], getattr(sailboat, name)
        assert (fresh_class.id, fresh_class.crc_extra, fresh_class.unpacker.format) == \
            (committed_class.id, committed_class.crc_extra, committed_class.unpacker.format)
    pytest.skip(f"byte comparison needs pymavlink {recorded} (installed {gen_dialect.pymavlink_version()}); "
                "wire layout checked equal")


def test_generation_is_deterministic(tmp_path):
    first = gen_dialect.generate(tmp_path / "first.py")
    second = gen_dialect.generate(tmp_path / "second.py")
    assert first.read_bytes() == second.read_bytes()
    text = first.read_text(encoding="utf-8")
    assert str(tmp_path) not in text and str(gen_dialect.REPOSITORY_ROOT) not in text


def test_check_mode_and_failure_reporting(tmp_path, capsys):
    assert gen_dialect.main(["--check"]) == 0
    stale = tmp_path / "sailboat.py"
    stale.write_text("# stale\n", encoding="utf-8")
    assert gen_dialect.main(["--check", "--output", str(stale)]) == 1
    broken = tmp_path / "broken.xml"
    broken.write_text(gen_dialect.DIALECT_XML.read_text(encoding="utf-8").replace(
        'id="58701"', 'id="30"'), encoding="utf-8")  # collides with ATTITUDE
    with pytest.raises(RuntimeError, match="mavgen failed"):
        gen_dialect.generate(tmp_path / "broken.py", broken)


def test_dialect_message_ids_collide_with_no_shipped_dialect():
    ours = message_ids(gen_dialect.DIALECT_XML)
    assert ours == {58700: "SAILBOAT_APPARENT_WIND", 58701: "SAILBOAT_FRAME_END"}
    assert set(ours) <= set(dialect.RESERVED_MSG_IDS)
    definitions = sorted(gen_dialect.pymavlink_definitions_dir().glob("*.xml"))
    assert len(definitions) > 10
    for xml_path in definitions:
        used = message_ids(xml_path)
        assert not set(used) & set(dialect.RESERVED_MSG_IDS), f"{xml_path.name} uses our ids"
        assert not {name for name in used.values()} & set(ours.values()), f"{xml_path.name} uses our names"


def test_generated_module_covers_vehicle_and_gcs_links():
    assert sailboat.WIRE_PROTOCOL_VERSION == "2.0"
    assert dialect.APPARENT_WIND_MSG_ID == 58700 and dialect.FRAME_END_MSG_ID == 58701
    # Standard vehicle-link messages, and what the GCS side needs later (ardupilotmega's WIND).
    for name in ("GPS_INPUT", "ATTITUDE", "HIL_ACTUATOR_CONTROLS", "ACTUATOR_OUTPUT_STATUS", "HEARTBEAT",
                 "WIND", "MISSION_REQUEST_INT", "PARAM_VALUE", "NAV_CONTROLLER_OUTPUT"):
        assert hasattr(sailboat, f"MAVLINK_MSG_ID_{name}"), name
    first_line = gen_dialect.DIALECT_MODULE.read_text(encoding="utf-8").splitlines()[0]
    assert first_line.startswith(gen_dialect.HEADER_PREFIX)


def test_mavutil_can_load_the_dialect_after_registration():
    from pymavlink import mavutil

    previous = mavutil.current_dialect
    listener = None
    sender = None
    try:
        dialect.register_with_mavutil()
        listener = mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect=dialect.DIALECT_NAME,
                                              source_system=200, source_component=190)
        assert mavutil.mavlink is sailboat
        port = listener.port.getsockname()[1]
        sender = Link(f"udpout:127.0.0.1:{port}", 1, 158)
        sender.send(ApparentWindRecord(1.5, 6.25, -0.5))
        sender.send(FrameEndRecord(12, 0.6))
        received = []
        deadline = time.monotonic() + 2.0
        while len(received) < 2 and time.monotonic() < deadline:
            message = listener.recv_match(blocking=True, timeout=0.1)
            if message is not None:
                received.append(message)
        assert [message.get_type() for message in received] == ["SAILBOAT_APPARENT_WIND", "SAILBOAT_FRAME_END"]
        assert (received[0].speed, received[0].angle, received[0].time_usec) == (6.25, -0.5, 1_500_000)
        assert received[1].frame == 12
        assert received[0].get_srcSystem() == 1 and received[0].get_srcComponent() == 158
    finally:
        if sender is not None:
            sender.close()
        if listener is not None:
            listener.close()
        mavutil.set_dialect(previous)


def test_dialect_xml_is_valid_against_pymavlink_schema(tmp_path):
    # generate() validates with mavgen's XSD (lxml); an invalid field type must be refused.
    broken = tmp_path / "invalid.xml"
    broken.write_text(gen_dialect.DIALECT_XML.read_text(encoding="utf-8").replace(
        'type="float" name="speed"', 'type="real" name="speed"'), encoding="utf-8")
    with pytest.raises(RuntimeError):
        gen_dialect.generate(tmp_path / "invalid.py", broken)


def test_vehicle_mode_numbers_are_the_dialects_rover_modes():
    from autopilot.modes import Mode
    from mavlink_bridge.modes import ROVER_MODES

    assert {int(m) for m in Mode} == set(ROVER_MODES)
    for m in Mode:
        name = "INITIALIZING" if m.name == "INITIALISING" else m.name
        assert getattr(sailboat, f"ROVER_MODE_{name}") == m


def test_pymavlink_pin_is_the_version_the_dialect_was_generated_with():
    pyproject = (gen_dialect.REPOSITORY_ROOT / "pyproject.toml").read_text(encoding="utf-8")
    pin = re.search(r'"pymavlink==([^"]+)"', pyproject)
    assert pin, "pyproject.toml must pin pymavlink exactly"
    assert pin.group(1) == gen_dialect.recorded_pymavlink_version(gen_dialect.DIALECT_MODULE)
    attributes = (gen_dialect.REPOSITORY_ROOT / ".gitattributes").read_text(encoding="utf-8")
    assert "mavlink_bridge/dialect/sailboat.py linguist-generated=true" in attributes
