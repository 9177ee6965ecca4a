"""Issue 13, point 5: ArduPilot-format parameter metadata (apm.pdef.xml) from the registry.

The file is written by ``python -m autopilot.tunables --write-pdef`` and read back with MAVProxy's
own parser (``MAVProxy.modules.lib.param_help.ParamHelp``, what ``param help`` runs), from the
place MAVProxy looks for Rover metadata (``~/.mavproxy/Rover.xml``).
"""
import importlib.util
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from autopilot.param_metadata import pdef_xml
from autopilot.tunables import parameter_definitions

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_every_parameter_is_in_the_metadata_with_its_range_and_unit():
    root = ET.fromstring(pdef_xml(parameter_definitions()))
    params = {p.get("name").split(":")[-1]: p for p in root.iter("param")}
    defs = parameter_definitions()
    assert set(params) == {d.name for d in defs}
    speed = params["WP_SPEED"]
    assert root.find("vehicles/parameters").get("name") == "Rover"
    assert speed.get("name") == "Rover:WP_SPEED"
    fields = {f.get("name"): f.text for f in speed.iter("field")}
    assert fields == {"Range": "0.1 20", "Units": "m/s"}
    assert params["ILOS_DELTA"].get("documentation")
    assert [v.get("code") for v in params["ARMING_CHECK"].iter("value")] == ["0", "1"]
    assert {f.get("name"): f.text for f in params["LOG_TLOG"].iter("field")} == {
        "RebootRequired": "True"}


def test_mavproxy_param_help_reads_the_written_file(tmp_path):
    if importlib.util.find_spec("MAVProxy") is None or importlib.util.find_spec("lxml") is None:
        pytest.skip("MAVProxy (with lxml) is not installed (see docs/real-clients.md)")
    target = tmp_path / ".mavproxy" / "Rover.xml"
    target.parent.mkdir()
    run = subprocess.run([sys.executable, "-m", "autopilot.tunables", "--write-pdef",
                          str(target)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    code = ("from MAVProxy.modules.lib.param_help import ParamHelp\n"
            "h = ParamHelp(); h.vehicle_name = 'APMrover2'\n"   # what MAVProxy sets for a boat
            "h.param_help(['LOIT_RADIUS', 'ILOS_DELTA'])\n")
    shown = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=120, env=dict(os.environ, HOME=str(tmp_path)))
    print(shown.stdout)
    assert shown.returncode == 0, shown.stderr
    assert "LOIT_RADIUS: Stay within this distance of the loiter point" in shown.stdout
    assert "Range : 5 1000" in shown.stdout and "Units : m" in shown.stdout
    assert "ILOS_DELTA:" in shown.stdout
