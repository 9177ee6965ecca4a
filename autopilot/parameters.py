"""The autopilot's parameter registry: definitions, validation, change callbacks, persistence.

Every tunable the ground station may read or change over the MAVLink parameter protocol is a
:class:`ParamDef`; a :class:`ParameterStore` holds the current values of a fixed set of them. The
store knows nothing of MAVLink: :class:`mavlink_bridge.param_protocol.ParamServer` serves any
object with its interface (``names``, ``count``, ``index_of``, ``name_at``, ``get``, ``set``).

Rules
-----
- Names: 1-16 characters, ArduPilot style, ``[A-Z][A-Z0-9_]*`` (e.g. ``ILOS_DELTA``,
  ``SAIL_NOGO_DEG``); 16 is the width of MAVLink's ``param_id`` field. Unique in a store.
- Values are floats. Default, minimum and maximum must be finite, ``min <= default <= max``, and
  each must survive the REAL32 round trip of the wire unchanged (its float32 value printed with
  the fewest digits reads back as the same number: ``0.1`` passes, ``1234567.891`` does not), so
  a ground station that reads a value and writes it back changes nothing. Double-precision
  noise (a relative difference below 1e-9, e.g. ``math.degrees(math.pi / 6)`` =
  29.999999999999996) is removed at registration: the definition then holds ``30.0``.
- Integer parameters (``integer=True``) have integral default and bounds within +-2**24 (every
  such integer is exact in float32; noise as above is rounded away). A value set on them is
  rounded to the nearest integer, halves away from zero (``2.5 -> 3``, ``-2.5 -> -3``), before
  the range check.
- A value is accepted only if it is a real number (not bool), finite and, after rounding, inside
  ``[min, max]``. A refused value changes nothing; nothing is clamped.
- Index order (``name_at``, ``index_of``, the protocol's ``param_index``) is the names sorted
  alphabetically: stable for a given set of definitions, whatever order they were collected in.

Persistence
-----------
With a ``path``, every accepted change rewrites a JSON file holding only the values that differ
from their defaults (``{"format": "ilos-sailboat-parameters", "version": 1, "values": {...}}``),
atomically: a temporary file in the same directory, ``fsync``, ``os.replace``, ``fsync`` of the
directory. If the write fails the change is rolled back and ``set`` reports ``storage_error``.
At start the file is loaded: a file that is not valid JSON or not in this format is renamed to
``<path>.corrupt`` (replacing an older one) and the defaults are used; an entry that names an
unknown parameter or holds a value the rules above refuse is skipped and the default kept. Both
are logged as warnings.
"""
from __future__ import annotations

import json
import logging
import math
import os
import re
import struct
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, NamedTuple, Optional, Sequence

from navlib.persistence import atomic_write_text, set_aside

NAME_MAX_CHARS = 16
"""Longest parameter name: the width of MAVLink's ``param_id`` (char[16], no terminator at 16)."""

NAME_PATTERN = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")
"""ArduPilot-style name: an upper-case letter, then upper-case letters, digits, underscores."""

INTEGER_LIMIT = 2 ** 24
"""Largest magnitude of an integer parameter's bounds: every integer up to 2**24 is exact in the
REAL32 (IEEE 754 binary32, 24-bit significand) that carries it on the wire."""

FILE_FORMAT = "ilos-sailboat-parameters"
FILE_VERSION = 1

# Reasons returned by ParameterStore.set (SetResult.reason).
CHANGED = "changed"              # accepted, the value is now different (persisted, callbacks run)
UNCHANGED = "unchanged"          # accepted, the value was already that (nothing written)
UNKNOWN_NAME = "unknown_name"    # no parameter of that name
NOT_A_NUMBER = "not_a_number"    # not an int or float (bool, str, None, ...)
NOT_FINITE = "not_finite"        # NaN or +-inf
OUT_OF_RANGE = "out_of_range"    # outside [min, max] (after rounding, for integer parameters)
STORAGE_ERROR = "storage_error"  # valid, but the file could not be written: rolled back

_FLOAT32_MAX = 3.4028234663852886e38


class SetResult(NamedTuple):
    """Outcome of :meth:`ParameterStore.set`: ``ok`` and one of the reason constants.

    ``ok`` is True for :data:`CHANGED` and :data:`UNCHANGED`; for every other reason nothing
    changed. Unpacks as ``ok, reason = store.set(name, value)``.
    """

    ok: bool
    reason: str


def _to_float32(value: float) -> float:
    """``value`` rounded to IEEE 754 binary32 (what a REAL32 ``param_value`` can carry)."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _real32_decimal(value: float) -> Optional[float]:
    """``value`` as a ground station sees it: float32, printed with the fewest significant
    digits that read back as the same float32. None beyond the float32 range."""
    if not abs(value) <= _FLOAT32_MAX:
        return None
    single = _to_float32(value)
    for digits in range(1, 10):  # 9 significant digits always identify a binary32
        shortest = float(f"{single:.{digits}g}")
        if _to_float32(shortest) == single:
            return shortest
    return single


# Relative difference below which a registered value is double-precision noise of a shorter
# decimal (e.g. math.degrees(math.pi / 6) = 29.999999999999996 for 30) and is replaced by it.
_NOISE = 1e-9


def _is_noise(value: float, canonical: float) -> bool:
    return abs(canonical - value) <= _NOISE * max(1.0, abs(value))


def round_half_away(value: float) -> float:
    """Round to the nearest integer, halves away from zero (``2.5 -> 3.0``, ``-2.5 -> -3.0``)."""
    return math.copysign(math.floor(abs(value) + 0.5), value)


@dataclass(frozen=True)
class ParamDef:
    """Definition of one parameter.

    Parameters
    ----------
    name : str
        1-16 characters, ``[A-Z][A-Z0-9_]*`` (see the module docstring).
    default : float
        Value used until changed, in ``unit``.
    min, max : float
        Inclusive bounds of an accepted value, in ``unit``.
    unit : str
        Unit as shown to users (``"m"``, ``"deg"``, ``"s"``, ``"m/s"``, ``""`` for none).
    description : str
        One sentence for the parameter table and ground stations.
    group : str
        Which part of the autopilot uses it (``"guidance"``, ``"controller"``, ``"failsafe"``,
        ``"servo"``, ...), for the generated table.
    reboot_required : bool
        The autopilot reads it only at start: a change is stored and persisted but takes effect
        at the next start (see :meth:`ParameterStore.pending_reboot`).
    integer : bool
        Integral values only (counts, enumerations, booleans as 0/1); set values are rounded.

    Raises
    ------
    ValueError
        If the name breaks the naming rule or a value breaks the rules of the module docstring.
    """

    name: str
    default: float
    min: float
    max: float
    unit: str
    description: str
    group: str
    reboot_required: bool = False
    integer: bool = False

    def __post_init__(self):
        if not isinstance(self.name, str) or not NAME_PATTERN.match(self.name):
            raise ValueError(
                f"parameter name {self.name!r} must be 1-{NAME_MAX_CHARS} characters, an "
                "upper-case letter followed by upper-case letters, digits or underscores")
        for field_name in ("default", "min", "max"):
            value = getattr(self, field_name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{self.name}: {field_name} must be a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{self.name}: {field_name} must be finite, got {value}")
            canonical = round_half_away(value) if self.integer else _real32_decimal(value)
            if canonical is None or not _is_noise(value, canonical):
                kind = ("an integer" if self.integer
                        else "a value that survives the REAL32 round trip")
                raise ValueError(f"{self.name}: {field_name} {value!r} is not {kind}")
            if self.integer and abs(canonical) > INTEGER_LIMIT:
                raise ValueError(f"{self.name}: integer parameter's {field_name} {value} is "
                                 f"beyond +-{INTEGER_LIMIT}")
            object.__setattr__(self, field_name, canonical)
        if not self.min <= self.default <= self.max:
            raise ValueError(f"{self.name}: need min <= default <= max, got "
                             f"{self.min} <= {self.default} <= {self.max}")
        for field_name in ("unit", "description", "group"):
            if not isinstance(getattr(self, field_name), str):
                raise ValueError(f"{self.name}: {field_name} must be a string")

    def check(self, value) -> tuple[Optional[float], str]:
        """Validate a candidate value.

        Returns
        -------
        (float or None, str)
            The value as it would be stored (rounded for integer parameters) and ``""``, or
            ``None`` and the reason (:data:`NOT_A_NUMBER`, :data:`NOT_FINITE`,
            :data:`OUT_OF_RANGE`).
        """
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None, NOT_A_NUMBER
        try:
            value = float(value)
        except OverflowError:  # an int too large for a float
            return None, OUT_OF_RANGE
        if not math.isfinite(value):
            return None, NOT_FINITE
        if self.integer:
            value = round_half_away(value)
        if not self.min <= value <= self.max:
            return None, OUT_OF_RANGE
        return value, ""


ChangeCallback = Callable[[str, float, float], None]


class ParameterStore:
    """Current values of a fixed set of parameters, validated, observable and persisted.

    Parameters
    ----------
    defs : iterable of ParamDef
        The parameters; names must be unique. Index order is the names sorted alphabetically.
    path : str or Path, optional
        JSON file of the changed values; loaded now, rewritten at every change. None keeps the
        values in memory only.
    logger : logging.Logger, optional

    Raises
    ------
    ValueError
        If a definition is not a :class:`ParamDef` or a name is defined twice.

    Notes
    -----
    Thread-safe: values are read and changed under a lock; ``on_change`` callbacks run after
    it is released, in the thread that made the change, in registration order.
    """

    def __init__(self, defs: Iterable[ParamDef], path: str | os.PathLike | None = None,
                 logger: Optional[logging.Logger] = None):
        definitions: dict[str, ParamDef] = {}
        for definition in defs:
            if not isinstance(definition, ParamDef):
                raise ValueError(f"not a ParamDef: {definition!r}")
            if definition.name in definitions:
                raise ValueError(f"parameter {definition.name} is defined twice")
            definitions[definition.name] = definition
        self._names = tuple(sorted(definitions))
        self._defs = {name: definitions[name] for name in self._names}
        self._index = {name: index for index, name in enumerate(self._names)}
        self._values = {name: d.default for name, d in self._defs.items()}
        self._startup: dict[str, float] = {}
        self._callbacks: list[ChangeCallback] = []
        self._lock = threading.RLock()
        self._log = logger or logging.getLogger(__name__)
        self.path = Path(path) if path is not None else None
        self.load_warnings: list[str] = []
        """What loading the file skipped or set aside (also logged), for diagnostics."""
        if self.path is not None:
            self._load()
        self._startup = dict(self._values)

    # -- the interface ParamServer uses -------------------------------------------------------
    def names(self) -> tuple[str, ...]:
        """Every parameter name, in index order."""
        return self._names

    def count(self) -> int:
        """Number of parameters."""
        return len(self._names)

    def index_of(self, name: str) -> Optional[int]:
        """Index of ``name`` (0 .. count-1), or None if there is no such parameter."""
        return self._index.get(name)

    def name_at(self, index: int) -> str:
        """Name of the parameter at ``index``; raises IndexError outside 0 .. count-1."""
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(self._names):
            raise IndexError(f"no parameter at index {index!r} ({len(self._names)} parameters)")
        return self._names[index]

    def get(self, name: str) -> float:
        """Current value of ``name``, in its unit; raises KeyError for an unknown name."""
        with self._lock:
            return self._values[name]

    def set(self, name: str, value) -> SetResult:
        """Change a parameter if ``value`` is valid (see the module docstring).

        On :data:`CHANGED` the new value is persisted first (if the store has a path), then the
        ``on_change`` callbacks run once each. Any other result leaves everything as it was.

        Returns
        -------
        SetResult
            ``(ok, reason)``: ``(True, "changed")``, ``(True, "unchanged")`` or ``(False, r)``
            with ``r`` one of ``unknown_name``, ``not_a_number``, ``not_finite``,
            ``out_of_range``, ``storage_error``.
        """
        definition = self._defs.get(name) if isinstance(name, str) else None
        if definition is None:
            return SetResult(False, UNKNOWN_NAME)
        checked, reason = definition.check(value)
        if checked is None:
            return SetResult(False, reason)
        with self._lock:
            old = self._values[name]
            if checked == old:
                return SetResult(True, UNCHANGED)
            self._values[name] = checked
            if self.path is not None:
                try:
                    self._save()
                except OSError as exc:
                    self._values[name] = old
                    self._log.error("parameter %s not changed: cannot write %s: %s", name,
                                    self.path, exc)
                    return SetResult(False, STORAGE_ERROR)
            callbacks = tuple(self._callbacks)
        self._log.info("parameter %s changed from %r to %r", name, old, checked)
        self._notify(callbacks, name, old, checked)
        return SetResult(True, CHANGED)

    # -- more ---------------------------------------------------------------------------------
    def definition(self, name: str) -> ParamDef:
        """The :class:`ParamDef` of ``name``; raises KeyError for an unknown name."""
        return self._defs[name]

    def definitions(self) -> tuple[ParamDef, ...]:
        """Every definition, in index order."""
        return tuple(self._defs.values())

    def values(self) -> dict[str, float]:
        """A snapshot of every current value, in index order."""
        with self._lock:
            return dict(self._values)

    def changed(self) -> dict[str, float]:
        """The values that differ from their defaults (what the file holds), in index order."""
        with self._lock:
            return {name: value for name, value in self._values.items()
                    if value != self._defs[name].default}

    def pending_reboot(self) -> tuple[str, ...]:
        """Names of ``reboot_required`` parameters whose value differs from the one at start."""
        with self._lock:
            return tuple(name for name, d in self._defs.items()
                         if d.reboot_required and self._values[name] != self._startup[name])

    def reset(self, name: Optional[str] = None) -> list[str]:
        """Return one parameter (or, with None, every parameter) to its default.

        Persisted and notified like :meth:`set`, in one file write.

        Returns
        -------
        list of str
            The names whose value changed.

        Raises
        ------
        KeyError
            For an unknown name.
        OSError
            If the file cannot be written (nothing changes then).
        """
        if name is not None and name not in self._defs:
            raise KeyError(name)
        targets = self._names if name is None else (name,)
        with self._lock:
            old = {n: self._values[n] for n in targets if self._values[n] != self._defs[n].default}
            if not old:
                return []
            for n in old:
                self._values[n] = self._defs[n].default
            if self.path is not None:
                try:
                    self._save()
                except OSError:
                    self._values.update(old)
                    raise
            callbacks = tuple(self._callbacks)
        for n, previous in old.items():
            self._log.info("parameter %s reset from %r to its default %r", n, previous,
                           self._defs[n].default)
            self._notify(callbacks, n, previous, self._defs[n].default)
        return list(old)

    def on_change(self, callback: ChangeCallback) -> Callable[[], None]:
        """Call ``callback(name, old_value, new_value)`` after every real change.

        Not called when a set leaves the value as it was, nor for a refused value. An exception
        raised by a callback is logged; the change stands and the other callbacks still run.

        Returns
        -------
        callable
            Call it (no arguments) to remove the callback.
        """
        with self._lock:
            self._callbacks.append(callback)

        def remove() -> None:
            with self._lock:
                if callback in self._callbacks:
                    self._callbacks.remove(callback)

        return remove

    def _notify(self, callbacks: Sequence[ChangeCallback], name: str, old: float, new: float):
        for callback in callbacks:
            try:
                callback(name, old, new)
            except Exception:  # a broken listener must not undo or block a stored change
                self._log.exception("on_change callback %r failed for %s", callback, name)

    # -- persistence ---------------------------------------------------------------------------
    def _save(self) -> None:
        """Write the changed values atomically (temp file, fsync, replace, fsync directory)."""
        document = {"format": FILE_FORMAT, "version": FILE_VERSION, "values": self.changed()}
        text = json.dumps(document, indent=2, sort_keys=True, allow_nan=False) + "\n"
        atomic_write_text(self.path, text)

    def _warn(self, text: str) -> None:
        self.load_warnings.append(text)
        self._log.warning("%s", text)

    def _load(self) -> None:
        try:
            raw = self.path.read_bytes()
        except FileNotFoundError:
            return
        except OSError as exc:
            self._warn(f"cannot read parameter file {self.path}: {exc}; using defaults")
            return
        try:
            document = json.loads(raw.decode("utf-8"))
            if not isinstance(document, dict) or document.get("format") != FILE_FORMAT:
                raise ValueError(f"not a {FILE_FORMAT} file")
            if document.get("version") != FILE_VERSION:
                raise ValueError(f"unsupported version {document.get('version')!r}")
            entries = document.get("values")
            if not isinstance(entries, dict):
                raise ValueError("'values' is not an object")
        except ValueError as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
            self._set_aside(str(exc))
            return
        for name, value in entries.items():
            definition = self._defs.get(name)
            if definition is None:
                self._warn(f"parameter file {self.path}: unknown parameter {name!r} ignored")
                continue
            checked, reason = definition.check(value)
            if checked is None:
                self._warn(f"parameter file {self.path}: {name} = {value!r} refused "
                           f"({reason}); default {definition.default!r} kept")
                continue
            self._values[name] = checked

    def _set_aside(self, problem: str) -> None:
        try:
            corrupt = set_aside(self.path)
        except OSError as exc:
            self._warn(f"parameter file {self.path} is corrupt ({problem}) and cannot be moved "
                       f"aside ({exc}); using defaults")
            return
        self._warn(f"parameter file {self.path} is corrupt ({problem}); kept as {corrupt}, "
                   "using defaults")



# ---------------------------------------------------------------------------------------------
# Documentation
# ---------------------------------------------------------------------------------------------
def format_value(value: float, integer: bool = False) -> str:
    """A parameter value as shown in tables: integers without a decimal point, floats with up
    to 9 significant digits (``0.1``, ``35``, ``1e-05``)."""
    if integer:
        return str(int(value))
    return f"{value:.9g}"


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def markdown_table(defs: Iterable[ParamDef]) -> str:
    """Render parameter definitions as a Markdown table, sorted by group, then name.

    Columns: name, group, default, range, unit, type (``float`` or ``int``), whether a restart is
    needed, description. ``|`` in text is escaped and line breaks are folded.

    Returns
    -------
    str
        The table, ending with a newline.
    """
    rows = sorted(defs, key=lambda d: (d.group, d.name))
    lines = ["| Name | Group | Default | Range | Unit | Type | Restart | Description |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for d in rows:
        value_range = f"{format_value(d.min, d.integer)} .. {format_value(d.max, d.integer)}"
        lines.append("| " + " | ".join((
            f"`{d.name}`", _cell(d.group), format_value(d.default, d.integer), value_range,
            _cell(d.unit) or "-", "int" if d.integer else "float",
            "yes" if d.reboot_required else "no", _cell(d.description))) + " |")
    return "\n".join(lines) + "\n"


__all__ = [
    "CHANGED", "FILE_FORMAT", "FILE_VERSION", "INTEGER_LIMIT", "NAME_MAX_CHARS", "NAME_PATTERN",
    "NOT_A_NUMBER", "NOT_FINITE", "OUT_OF_RANGE", "STORAGE_ERROR", "UNCHANGED", "UNKNOWN_NAME",
    "ParamDef", "ParameterStore", "SetResult", "format_value", "markdown_table",
    "round_half_away",
]
