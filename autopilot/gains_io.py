"""Controller parameter sets from ``autopilot/gains.yaml`` and dicts: one builder and one range
check for the paper's and the baseline controller."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import yaml

_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
PACKAGE_DIR = Path(__file__).resolve().parent
DEFAULT_GAINS_FILE = PACKAGE_DIR / "gains.yaml"
"""Controller gains with their reasons (sections ``paper`` and ``baseline``)."""


def check_ranges(params, table) -> None:
    """Check every numeric field named in ``table`` against its protocol bounds."""
    for name, field_name, unit, scale, low, high in table:
        value = getattr(params, field_name)
        if unit == "enum" or isinstance(value, bool):
            continue
        if isinstance(value, str) or not math.isfinite(value):
            raise ValueError(f"{field_name} ({name}) must be a finite number, got {value!r}")
        shown = value / scale
        tolerance = 1e-9 * max(1.0, abs(high))
        if not (low - tolerance <= shown <= high + tolerance):
            raise ValueError(f"{field_name} ({name}) = {shown:g} {unit} is outside "
                             f"[{low:g}, {high:g}]")


def load_section(path: str | Path | None, section: str) -> dict:
    """Read one section of a gains YAML file; each entry is ``{value: ..., unit, reason}`` or a
    plain value."""
    file_path = Path(path) if path is not None else DEFAULT_GAINS_FILE
    with open(file_path, encoding="utf-8") as handle:
        document = yaml.load(handle, Loader=_YAML_LOADER) or {}
    if section not in document:
        raise ValueError(f"{file_path}: no '{section}' section")
    raw = document[section] or {}
    values = {}
    for key, entry in raw.items():
        values[key] = entry["value"] if isinstance(entry, dict) and "value" in entry else entry
    return values


def build_params(cls, values: Mapping[str, Any], loaders: Mapping[str, tuple] = None):
    """Shared ``from_dict``: ``_deg`` keys to rad, unknown keys rejected, then ``validate``.

    ``loaders``: ``{key: (field, load)}`` for keys that name a file whose ``load(path)`` is the
    field's value (the controller's ``lift_fit_file``)."""
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key in (loaders or {}) and loaders[key][0] in names:
            kwargs[loaders[key][0]] = loaders[key][1](value)
            continue
        if key.endswith("_deg") and key[:-4] in names:
            kwargs[key[:-4]] = math.radians(float(value))
            continue
        if key not in names:
            raise ValueError(f"unknown {cls.__name__} key {key!r}; valid: {sorted(names)}")
        if names[key].type in ("float", float) and isinstance(value, int) \
                and not isinstance(value, bool):
            value = float(value)
        kwargs[key] = value
    params = cls(**kwargs)
    params.validate()
    return params
