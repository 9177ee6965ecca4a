"""ArduPilot-format parameter metadata (``apm.pdef.xml``) from the parameter registry.

Ground stations show a parameter's description, unit and range from this file: MAVProxy's
``param help NAME`` reads ``~/.mavproxy/Rover.xml`` (the vehicle is ArduPilot Rover to it: the
heartbeat says ArduPilot and surface boat; ``param set_xml_filepath FILE`` or
``--xml-filepath`` points it elsewhere), and QGroundControl loads ArduPilot metadata of this
format (docs/ground-station.md#parameter-metadata says where). The layout follows ArduPilot's
``apm.pdef.xml``: ``paramfile / vehicles / parameters name="Rover" / param`` for the
autopilot's own parameters, named ``Rover:NAME``, and ``paramfile / libraries / parameters``
groups (guidance, the controllers) whose params carry the plain name; each ``param`` has
``humanName``, ``documentation`` and ``field``s ``Range`` (``low high``), ``Units``,
``RebootRequired``, and ``values`` for a switch.

``python -m autopilot.tunables --write-pdef FILE`` writes it.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

#: The vehicle name ArduPilot and MAVProxy use for Rover metadata.
VEHICLE = "Rover"
#: Parameter groups that are the vehicle's own (the others become libraries).
VEHICLE_GROUPS = ("autopilot",)


def _human_name(description: str) -> str:
    """A short title from the description: its first clause ("LOITER: stay within ..." gives
    "Stay within ...", the mode name being a label)."""
    head, _, tail = description.partition(":")
    text = tail if tail and head.strip().isupper() and " " not in head.strip() else head
    first = text.split(";")[0].split(" (")[0].strip()
    return (first[:1].upper() + first[1:])[:60] or "Parameter"


def _param(parent, name: str, definition) -> None:
    element = ET.SubElement(parent, "param", humanName=_human_name(definition.description),
                            name=name, documentation=definition.description, user="Standard")
    is_switch = definition.unit == "bool"
    if not is_switch:
        ET.SubElement(element, "field", name="Range").text = \
            f"{definition.min:g} {definition.max:g}"
        if definition.unit and definition.unit != "-":
            ET.SubElement(element, "field", name="Units").text = definition.unit
    if definition.reboot_required:
        ET.SubElement(element, "field", name="RebootRequired").text = "True"
    if is_switch:
        values = ET.SubElement(element, "values")
        ET.SubElement(values, "value", code="0").text = "Disabled"
        ET.SubElement(values, "value", code="1").text = "Enabled"


def pdef_xml(definitions) -> str:
    """The ``apm.pdef.xml`` text of ``definitions`` (:class:`autopilot.parameters.ParamDef`)."""
    root = ET.Element("paramfile")
    vehicles = ET.SubElement(ET.SubElement(root, "vehicles"), "parameters", name=VEHICLE)
    libraries = ET.SubElement(root, "libraries")
    groups = {}
    for definition in definitions:
        if definition.group in VEHICLE_GROUPS:
            _param(vehicles, f"{VEHICLE}:{definition.name}", definition)
            continue
        if definition.group not in groups:
            groups[definition.group] = ET.SubElement(libraries, "parameters",
                                                     name=definition.group.upper())
        _param(groups[definition.group], definition.name, definition)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") \
        + "\n"
