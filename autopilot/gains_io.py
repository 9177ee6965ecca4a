"""Controller parameter sets from gains files and dicts: one builder for the paper's and the
baseline controller, on the declarations of ``autopilot.tunable``.

A gains file holds overrides only (``autopilot/gains.yaml``, empty by default): the defaults, their
units, ranges and reasons are the dataclass declarations and ``docs/controller.md``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml

from autopilot.tunable import from_mapping

_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
PACKAGE_DIR = Path(__file__).resolve().parent
DEFAULT_GAINS_FILE = PACKAGE_DIR / "gains.yaml"
"""Overrides of the controller gains (sections ``paper`` and ``baseline``), empty by default."""
GAINS_SECTIONS = ("paper", "baseline")


def load_section(path: str | Path | None, section: str) -> dict:
    """The overrides of one section of a gains file, ``{key: value}``.

    Parameters
    ----------
    path : str, Path or None
        The gains file; None: ``autopilot/gains.yaml``.
    section : str
        ``"paper"`` or ``"baseline"``.

    Returns
    -------
    dict
        Each entry a plain value, or the ``value`` of a ``{value: ..., unit, reason}`` entry; an
        absent or empty section gives ``{}`` (no overrides). Names and ranges are checked when the
        parameters are built (``build_params``).

    Raises
    ------
    ValueError
        If the file is not a mapping of the known sections.
    """
    file_path = Path(path) if path is not None else DEFAULT_GAINS_FILE
    with open(file_path, encoding="utf-8") as handle:
        document = yaml.load(handle, Loader=_YAML_LOADER) or {}
    if not isinstance(document, dict) or set(document) - set(GAINS_SECTIONS):
        raise ValueError(f"{file_path}: a gains file is a mapping with the sections "
                         f"{', '.join(GAINS_SECTIONS)}")
    raw = document.get(section) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"{file_path}: section '{section}' must be a mapping of overrides")
    return {key: entry["value"] if isinstance(entry, dict) and "value" in entry else entry
            for key, entry in raw.items()}


def build_params(cls, values: Mapping[str, Any], loaders: Mapping[str, tuple] = None):
    """Shared ``from_dict``: ``autopilot.tunable.from_mapping`` of the overrides, then ``validate``.

    ``loaders``: ``{key: (field, load)}`` for keys that name a file whose ``load(path)`` is the
    field's value (the controller's ``lift_fit_file``)."""
    params = cls(**from_mapping(cls, values, loaders))
    params.validate()
    return params
