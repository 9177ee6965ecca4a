"""The parameters the ground station sees, collected from the declarations of the modules that own
them.

Each parameter set declares its tunables as ``autopilot.tunable.tunable`` fields next to its code
(:class:`~autopilot.guidance.GuidanceParams`, the two controllers' parameters,
:class:`~autopilot.core.CoreConfig`, :class:`~autopilot.navigation.NavigationConfig`); the named
ones are vehicle parameters. This module only turns them into
:class:`autopilot.parameters.ParamDef` rows and maps a store's values back to the configuration
the core is built from. ``python -m autopilot.tunables`` prints the table of
``docs/parameters.md``; ``--write-pdef FILE`` writes ArduPilot-format metadata
(``autopilot/param_metadata.py``).
"""
from __future__ import annotations

import sys

from autopilot.arming import ArmingConfig
from autopilot.baseline import BaselineControllerParams
from autopilot.controller import PaperControllerParams
from autopilot.core import CoreConfig
from autopilot.guidance import GuidanceParams
from autopilot.log_config import OnboardLogConfig
from autopilot.navigation import NavigationConfig
from autopilot.parameters import ParamDef, markdown_table
from autopilot.tunable import from_mapping, parameter_names, tunables

#: (section of :func:`core_configuration`, table group, parameter class).
SECTIONS = (
    ("guidance", "guidance", GuidanceParams),
    ("paper", "paper controller", PaperControllerParams),
    ("baseline", "baseline controller", BaselineControllerParams),
    ("core", "autopilot", CoreConfig),
    ("navigation", "autopilot", NavigationConfig),
    ("arming", "autopilot", ArmingConfig),
    ("log", "autopilot", OnboardLogConfig),
)


def parameter_definitions() -> list:
    """Every vehicle parameter of the autopilot (guidance, both controllers, core), as ParamDefs."""
    defs = []
    for _section, group, cls in SECTIONS:
        for meta in tunables(cls).values():
            if meta.name is None:
                continue
            defs.append(ParamDef(meta.name, float(meta.default), meta.low, meta.high, meta.unit,
                                 meta.doc, group, reboot_required=meta.reboot_required,
                                 integer=meta.is_bool))
    return defs


def core_configuration(values: dict) -> dict:
    """Store values (name -> value in the declared unit) -> the core's configuration.

    Returns
    -------
    dict
        One entry per section of :data:`SECTIONS`, each ``{field name: SI value}``: ``guidance``
        (``GuidanceParams.from_dict``), ``paper`` and ``baseline`` (the controllers'
        ``from_dict``), ``core`` (``CoreConfig`` keywords) and ``navigation``
        (``NavigationConfig`` keywords).
    """
    sections = {}
    for section, _group, cls in SECTIONS:
        names = parameter_names(cls)
        sections[section] = from_mapping(cls, {k: v for k, v in values.items() if k in names})
    return sections


BEGIN_TABLE = "<!-- BEGIN PARAMETER TABLE -->"
END_TABLE = "<!-- END PARAMETER TABLE -->"


def main(argv=None):
    import argparse
    parser = argparse.ArgumentParser(
        prog="python -m autopilot.tunables",
        description="Print the markdown table of every vehicle parameter, or write it between "
                    f"the {BEGIN_TABLE} / {END_TABLE} markers of a page.")
    parser.add_argument("--write", metavar="PAGE",
                        help="replace the table in PAGE (e.g. docs/parameters.md)")
    parser.add_argument("--write-pdef", metavar="FILE",
                        help="write ArduPilot-format parameter metadata (apm.pdef.xml) to FILE, "
                             "e.g. ~/.mavproxy/Rover.xml for MAVProxy's param help")
    args = parser.parse_args(argv)
    if args.write_pdef is not None:
        from autopilot.param_metadata import pdef_xml
        try:
            with open(args.write_pdef, "w", encoding="utf-8") as f:
                f.write(pdef_xml(parameter_definitions()))
        except OSError as exc:
            parser.error(f"cannot write {args.write_pdef}: {exc}")
        print(f"wrote the metadata of {len(parameter_definitions())} parameters to "
              f"{args.write_pdef}")
        if args.write is None:
            return 0
    table = markdown_table(parameter_definitions()).strip()
    if args.write is None:
        print(table)
        return 0
    with open(args.write, encoding="utf-8") as f:
        text = f.read()
    start, end = text.find(BEGIN_TABLE), text.find(END_TABLE)
    if start < 0 or end < start:
        parser.error(f"{args.write} has no {BEGIN_TABLE} ... {END_TABLE} markers")
    text = text[:start + len(BEGIN_TABLE)] + "\n" + table + "\n" + text[end:]
    with open(args.write, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"wrote the table of {len(parameter_definitions())} parameters to {args.write}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
