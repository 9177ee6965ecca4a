"""Optional compiled backend of the plant's hot path: numba, when it is installed.

The plant's derivative and RK4 step (``sitl.plant``) are closures in scalar ``math`` whose
constants are cell variables. The same closures, with their tables given as NumPy arrays instead
of lists of tuples, are valid numba ``nopython`` code: :func:`jit` compiles them (numba freezes the
cell variables as compile-time constants). The pure-Python closures stay the reference;
tests/test_plant.py checks that both give bit-identical states.

Why the results are the same bits: numba compiles without ``fastmath``, so LLVM neither
reassociates nor contracts (no FMA) the floating-point operations, which keep Python's order;
``sqrt`` is the correctly rounded instruction, ``sin``, ``cos`` and ``atan2`` are the C library's
(the functions Python's ``math`` calls), and :func:`ieee_remainder` is CPython's exact algorithm of
``math.remainder`` (which numba lacks).

Backend choice: ``backend`` argument, else the environment variable ``SITL_PLANT_BACKEND``
(``python``, ``numba`` or ``auto``, the default: numba where it can be imported).
"""
from __future__ import annotations

import math
import os
import warnings

BACKENDS = ("auto", "python", "numba")
"""Accepted backend names."""

BACKEND_VARIABLE = "SITL_PLANT_BACKEND"
"""Environment variable giving the default backend."""

_numba = None          # the numba module once imported, False when it cannot be
_compiled: dict = {}   # key -> compiled function, so each boat compiles once per process
_registered: dict = {}  # id -> function made callable from numba code by inlinable()


def numba_available() -> bool:
    """Whether numba can be imported (imported on the first call only)."""
    global _numba
    if _numba is None:
        try:
            import numba
        except ImportError:
            _numba = False
        else:
            _numba = numba
    return _numba is not False


def resolve_backend(backend: str | None = None) -> str:
    """The backend to use: ``"python"`` or ``"numba"``.

    Parameters
    ----------
    backend : {"auto", "python", "numba"} or None
        None reads ``SITL_PLANT_BACKEND`` (default ``"auto"``); ``"auto"`` is numba where it can be
        imported, else Python.

    Raises
    ------
    ValueError
        For an unknown name, or ``"numba"`` asked for where numba cannot be imported.
    """
    if backend is None:
        backend = os.environ.get(BACKEND_VARIABLE, "auto") or "auto"
    if backend not in BACKENDS:
        raise ValueError(f"plant backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "numba" if numba_available() else "python"
    if backend == "numba" and not numba_available():
        raise ValueError("plant backend 'numba' asked for, but numba cannot be imported")
    return backend


def jit(function, key, signature=None):
    """``numba.njit(function, cache=True)``, compiled once per ``key`` in this process.

    Parameters
    ----------
    function : callable
        A closure in numba's nopython subset; its cell variables become constants. Functions it
        calls must be made callable by :func:`inlinable` (not jitted themselves: a jitted cell
        variable would change numba's on-disk cache key from one process to the next).
    key : hashable
        Identifies the constants (e.g. the boat parameters): a later call with an equal key
        returns the function compiled first, whatever ``function`` is given.
    signature : str, optional
        numba signature: compile (or load from the cache) now rather than at the first call.
        numba's pedantic IR warnings of the inlining (NumbaIRAssumptionWarning) are silenced.
    """
    compiled = _compiled.get(key)
    if compiled is None:
        numba_available()
        # cache=True: the machine code is kept on disk (numba's cache, keyed by the byte code and
        # the cell variables' values), so a new process loads it instead of compiling again.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _numba.errors.NumbaIRAssumptionWarning)
            if signature is None:
                compiled = _numba.njit(cache=True)(function)
            else:
                compiled = _numba.njit(signature, cache=True)(function)
        _compiled[key] = compiled
    return compiled


def inlinable(function):
    """``function`` itself, made callable from numba code (``numba.extending.register_jitable``):
    inlined into its callers, and still a plain Python function."""
    numba_available()
    if id(function) not in _registered:
        # inline="always": inlined in numba's IR, so no symbol of its own. Closures of one
        # source share their symbol names, and a cached caller linked in a process that has
        # compiled another closure of that source (another boat, the other restoring model)
        # would otherwise call that one.
        _numba.extending.register_jitable(inline="always")(function)
        _registered[id(function)] = function   # kept alive, so the id stays its own
    return function


def ieee_remainder(x: float, y: float) -> float:
    """IEEE 754 remainder x - n y, n the integer nearest x / y (ties to even): ``math.remainder``
    for finite x and finite non-zero y, written so that numba compiles it (numba has no
    ``math.remainder``).

    The algorithm of CPython's ``math.remainder``: every step is exact (``fmod`` is exact, and so
    are the differences below), so the result is the same bits as ``math.remainder``'s.
    Finite x and y != 0 only (the plant's wraps).
    """
    absx = abs(x)
    absy = abs(y)
    m = absx % absy   # = fmod(|x|, |y|): both operands positive (numba has no math.fmod)
    c = absy - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:
        # Half-way: n = 2 floor(|x| / (2 |y|)) + 1 or that minus 1, whichever is even.
        r = m - 2.0 * ((0.5 * (absx - m)) % absy)
    return math.copysign(1.0, x) * r
