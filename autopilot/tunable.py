"""One declaration per tunable: a dataclass field that carries its default, unit, range,
ground-station name and description.

Every parameter set of the autopilot (``GuidanceParams``, ``PaperControllerParams``,
``BaselineControllerParams``, ``CoreConfig``, ``NavigationConfig``) declares its fields with
:func:`tunable`. From that one declaration come the range checks (:func:`check`), the builder from
mappings (:func:`from_mapping`: gains files, scenarios, campaign overrides, the parameter store),
the protocol view (:func:`to_protocol`) and, in ``autopilot.tunables``, the ground station's
``ParamDef`` rows and the table of ``docs/parameters.md``.

Values are declared in the unit people read (degrees for angles); the field itself holds SI
(radians). A tunable without a ``name`` is checked and settable in gains files and scenarios but is
not a vehicle parameter (model constants, research switches).
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Callable, Mapping

#: Declared units that hold angles: the field stores radians (rad, rad/s, rad/s^2).
DEGREE_UNITS = frozenset({"deg", "deg/s", "deg/s/s"})
#: Tolerance of a range check, relative to the bound: a value read back from degrees may differ
#: from a decimal bound in its last bits.
_RANGE_TOLERANCE = 1e-9
_METADATA_KEY = "tunable"


@dataclasses.dataclass(frozen=True)
class Tunable:
    """What one field declares.

    Attributes
    ----------
    default : float, bool or str
        Default in ``unit`` (degrees for angle units).
    unit : str
        Unit of ``default``, ``low``, ``high``, ``paper`` and of the ground station's value;
        ``"bool"`` for a switch, ``"-"`` for none.
    low, high : float or None
        Inclusive bounds in ``unit`` (None for a choice).
    name : str or None
        Ground-station parameter name (<= 16 characters), None if not a vehicle parameter.
    doc : str
        One or two lines: what it is, and why its default, citing docs/ for the history.
    paper : float or None
        The value printed in the paper's (52), in ``unit``; None if the paper gives none.
    choices : tuple of str or None
        The allowed values of a choice (a research switch such as the speed regime).
    reboot_required : bool
        Read only at start (``ParamDef.reboot_required``).
    """

    default: Any
    unit: str
    low: float | None
    high: float | None
    name: str | None
    doc: str
    paper: float | None = None
    choices: tuple | None = None
    reboot_required: bool = False

    @property
    def is_angle(self) -> bool:
        return self.unit in DEGREE_UNITS

    @property
    def is_bool(self) -> bool:
        return self.unit == "bool"

    def to_si(self, value: float) -> float:
        """A value in ``unit`` as the field holds it (degrees -> rad)."""
        return math.radians(value) if self.is_angle else float(value)

    def from_si(self, value: float) -> float:
        """A field value in ``unit`` (rad -> degrees; a bool -> 0.0 or 1.0)."""
        return math.degrees(value) if self.is_angle else float(value)


def tunable(default, unit: str, low: float | None = None, high: float | None = None, *,
            name: str | None = None, doc: str, paper: float | None = None,
            choices: tuple | None = None, reboot_required: bool = False):
    """A dataclass field declared with its unit, range, ground-station name and description.

    Parameters
    ----------
    default : float, bool or str
        In ``unit`` (degrees for ``deg``, ``deg/s``, ``deg/s/s``; the field holds radians).
    unit : str
        ``"bool"`` for a switch (then no bounds), any other unit for a number.
    low, high : float, optional
        Inclusive bounds in ``unit``; required for a number.
    name, doc, paper, choices, reboot_required
        See :class:`Tunable`.

    Returns
    -------
    dataclasses.Field
        The field, its default in SI, the :class:`Tunable` in its metadata.
    """
    if unit == "bool":
        if not isinstance(default, bool):
            raise TypeError(f"{name or doc!r}: a bool tunable needs a bool default")
        low, high = 0.0, 1.0
    elif choices is not None:
        if default not in choices:
            raise ValueError(f"{name or doc!r}: default {default!r} not in {choices}")
    elif low is None or high is None or not low <= default <= high:
        raise ValueError(f"{name or doc!r}: need low <= default <= high, got {low}, {default}, "
                         f"{high}")
    meta = Tunable(default, unit, low, high, name, doc, paper, choices, reboot_required)
    value = default if unit == "bool" or choices is not None else meta.to_si(default)
    return dataclasses.field(default=value, metadata={_METADATA_KEY: meta})


@functools.cache
def tunables(cls) -> dict:
    """``{field name: Tunable}`` of a parameter class, in declaration order (do not modify)."""
    return {f.name: f.metadata[_METADATA_KEY] for f in dataclasses.fields(cls)
            if _METADATA_KEY in f.metadata}


def _label(field_name: str, meta: Tunable) -> str:
    return f"{field_name} ({meta.name})" if meta.name else field_name


def check(params) -> None:
    """Raise ``ValueError`` when a tunable field of ``params`` breaks its declaration.

    Numbers must be finite and inside [low, high] (in SI, within a relative 1e-9), switches
    bools, choices one of theirs.
    """
    for field_name, meta in tunables(type(params)).items():
        value = getattr(params, field_name)
        label = _label(field_name, meta)
        if meta.is_bool:
            if not isinstance(value, bool):
                raise ValueError(f"{label} must be a bool, got {value!r}")
        elif meta.choices is not None:
            if value not in meta.choices:
                raise ValueError(f"{label} must be one of {meta.choices}, got {value!r}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise ValueError(f"{label} must be a finite number, got {value!r}")
        else:
            low, high = meta.to_si(meta.low), meta.to_si(meta.high)
            tolerance = _RANGE_TOLERANCE * max(1.0, abs(high))
            if not low - tolerance <= value <= high + tolerance:
                raise ValueError(f"{label} = {meta.from_si(value):g} {meta.unit} is outside "
                                 f"[{meta.low:g}, {meta.high:g}]")


def parameter_names(cls) -> dict:
    """``{ground-station name: field name}`` of a parameter class."""
    return {meta.name: field_name for field_name, meta in tunables(cls).items() if meta.name}


def resolve(cls, key: str) -> tuple:
    """The field a key sets and whether the key's value is in the declared unit.

    A key is the field's name (value in SI), ``<angle field>_deg`` (degrees) or the ground-station
    name (the declared unit). Returns ``(field name, in_declared_unit)``, or ``(None, False)``.
    """
    declared = tunables(cls)
    if key in declared:
        return key, False
    names = parameter_names(cls)
    if key in names:
        return names[key], True
    if key.endswith("_deg") and key[:-4] in declared and declared[key[:-4]].is_angle:
        return key[:-4], True
    return None, False


def _convert(key: str, raw, meta: Tunable, in_declared_unit: bool):
    if meta.is_bool:
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, (int, float)) and raw in (0, 1):
            return bool(raw)
        raise ValueError(f"{key} must be a bool or 0/1, got {raw!r}")
    if meta.choices is not None:
        if raw not in meta.choices:
            raise ValueError(f"{key} must be one of {meta.choices}, got {raw!r}")
        return raw
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ValueError(f"{key} must be a number, got {raw!r}")
    return meta.to_si(raw) if in_declared_unit else float(raw)


def from_mapping(cls, values: Mapping[str, Any] | None,
                 loaders: Mapping[str, tuple[str, Callable]] | None = None) -> dict:
    """Keyword arguments of ``cls`` from a mapping of overrides (see :func:`resolve` for keys).

    Parameters
    ----------
    cls : type
        A dataclass declared with :func:`tunable` fields.
    values : mapping or None
        The overrides; missing fields keep their defaults.
    loaders : mapping, optional
        ``{key: (field, load)}`` for keys naming a file whose ``load(path)`` is the field's value
        (the paper controller's ``lift_fit_file``).

    Raises
    ------
    ValueError
        An unknown key, a field given twice, or a value of the wrong kind. Ranges are checked
        by :func:`check` when the instance is built.
    """
    declared = tunables(cls)
    kwargs: dict = {}
    source: dict = {}
    for key, raw in (values or {}).items():
        if loaders and key in loaders:
            field_name, load = loaders[key]
            value = load(raw)
        else:
            field_name, in_declared_unit = resolve(cls, key)
            if field_name is None:
                raise ValueError(
                    f"unknown {cls.__name__} key {key!r}; known: field names, <angle field>_deg, "
                    f"or {', '.join(sorted(parameter_names(cls))) or 'none'}")
            value = _convert(key, raw, declared[field_name], in_declared_unit)
        if field_name in kwargs:
            raise ValueError(f"{cls.__name__} field {field_name} given twice "
                             f"({source[field_name]!r}, {key!r})")
        kwargs[field_name] = value
        source[field_name] = key
    return kwargs


def to_protocol(params) -> dict:
    """The vehicle parameters of ``params`` as a ground station sees them: name -> float."""
    return {meta.name: meta.from_si(getattr(params, field_name))
            for field_name, meta in tunables(type(params)).items() if meta.name}
