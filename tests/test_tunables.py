"""The autopilot's parameter set: complete, consistent, documented, and applied to the core."""
import math
import os
import re

import pytest

from autopilot.core import AutopilotCore, CoreConfig
from autopilot.parameters import ParameterStore, markdown_table
from autopilot.tunables import core_configuration, parameter_definitions

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_names_unique_and_valid():
    defs = parameter_definitions()
    names = [d.name for d in defs]
    assert len(names) == len(set(names))
    assert all(len(n) <= 16 for n in names)
    for required in ("ILOS_DELTA", "SAIL_NOGO_DEG", "SAIL_DEADRUN_DEG", "WP_SPEED",
                     "FS_GPS_TIMEOUT", "SERVO_RUD_MAX"):
        assert required in names


def test_docs_table_is_current():
    text = open(os.path.join(ROOT, "docs", "parameters.md"), encoding="utf-8").read()
    m = re.search(r"<!-- BEGIN PARAMETER TABLE -->\n(.*)\n<!-- END PARAMETER TABLE -->", text, re.S)
    assert m, "docs/parameters.md lost its generated table"
    assert m.group(1).strip() == markdown_table(parameter_definitions()).strip(), \
        "regenerate: python -m autopilot.tunables --write docs/parameters.md"


@pytest.mark.parametrize("controller", ["paper", "baseline"])
def test_defaults_build_the_core_and_changes_apply(controller, tmp_path):
    store = ParameterStore(parameter_definitions(), str(tmp_path / "p.json"))
    sec = core_configuration(store.values())
    core = AutopilotCore(CoreConfig(38.0, 121.0, controller=controller, guidance=sec["guidance"],
                                    gains=sec[controller]))
    assert store.set("ILOS_DELTA", 25.0).ok
    sec = core_configuration(store.values())
    assert store.set("LOIT_RADIUS", 50.0).ok and store.set("SERVO_RUD_MAX", 30.0).ok
    sec = core_configuration(store.values())
    core.reconfigure(sec["guidance"], sec[controller], **sec["core"])
    assert core.guidance.params.lookahead_distance == pytest.approx(25.0)
    assert core.config.loiter_radius_m == 50.0
    assert core.controller.params.rudder_max == core.config.rudder_max_rad == math.radians(30.0)


def test_invalid_combination_is_refused_and_nothing_changes():
    core = AutopilotCore(CoreConfig(38.0, 121.0))
    before = (core.guidance, core.controller)
    with pytest.raises(ValueError):
        core.reconfigure({"SAIL_NOGO_DEG": 100.0, "SAIL_DEADRUN_DEG": 90.0}, {})
    assert (core.guidance, core.controller) == before
