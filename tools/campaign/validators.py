"""The small validators of campaign specifications: each raises :class:`SpecError` whose message
starts with the offending key (``wind.speeds_mps[2]: ...``)."""
from __future__ import annotations

import math
import os

RANGE_KEYS = ("start", "stop", "step")
#: Largest number of runs a spec may expand to (a typo such as step 0.001 is refused).
MAX_RUNS = 1_000_000


class SpecError(ValueError):
    """A campaign specification that cannot be run; the message starts with the offending key."""


def _check_keys(d, known, where):
    if not isinstance(d, dict):
        raise SpecError(f"{where}: expected a mapping, got {d!r}")
    for k in d:
        if k not in known:
            prefix = f"{where}.{k}" if where else str(k)
            raise SpecError(f"{prefix}: unknown key; known{' under ' + where if where else ''}: "
                            f"{', '.join(known)}")


def _number(v, where, low=None, high=None, low_open=False, integer=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SpecError(f"{where}: expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise SpecError(f"{where}: must be finite, got {v!r}")
    if integer and not v.is_integer():
        raise SpecError(f"{where}: expected an integer, got {v!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise SpecError(f"{where}: {v:g} is out of range ({'>' if low_open else '>='} {low:g})")
    if high is not None and v > high:
        raise SpecError(f"{where}: {v:g} is out of range (<= {high:g})")
    return int(v) if integer else v


def _values(v, where, item, allow_range=True):
    """A non-empty list of values, a single scalar, or a {start, stop, step} range (inclusive)."""
    if isinstance(v, dict):
        if not allow_range:
            raise SpecError(f"{where}: expected a list, got a mapping")
        _check_keys(v, RANGE_KEYS, where)
        for k in RANGE_KEYS:
            if k not in v:
                raise SpecError(f"{where}.{k}: missing (a range is {{start, stop, step}})")
        start = _number(v["start"], f"{where}.start")
        stop = _number(v["stop"], f"{where}.stop")
        step = _number(v["step"], f"{where}.step", low=0.0, low_open=True)
        if stop < start:
            raise SpecError(f"{where}: stop {stop:g} is below start {start:g} (empty range)")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        if n > MAX_RUNS:
            raise SpecError(f"{where}: {n} values, more than {MAX_RUNS}")
        raw = [round(start + i * step, 9) for i in range(n)]
        return [item(x, f"{where}[{i}]") for i, x in enumerate(raw)]
    if not isinstance(v, list):
        v = [v]
    if not v:
        raise SpecError(f"{where}: empty list (give at least one value)")
    out = []
    for i, x in enumerate(v):
        x = item(x, f"{where}[{i}]")
        if x not in out:
            out.append(x)
    return out


def _resolve_path(p, spec_dir, where):
    if not isinstance(p, str) or not p:
        raise SpecError(f"{where}: expected a scenario file path, got {p!r}")
    candidates = [p] if os.path.isabs(p) else [os.path.join(spec_dir, p), p]
    for c in candidates:
        if os.path.isfile(c):
            return os.path.normpath(c)
    raise SpecError(f"{where}: scenario file {p!r} not found (looked in the spec's folder and in "
                    f"the current directory)")


def _angle_norm(deg):
    x = math.fmod(deg, 360.0)
    if x < 0:
        x += 360.0
    x = round(x, 9)
    return 0.0 if x >= 360.0 else x
