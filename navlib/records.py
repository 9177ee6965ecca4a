"""Frozen dataclass records built cheaply. Pure Python.

The ``__init__`` a frozen dataclass is generated with sets each field through
``object.__setattr__``: about 1,500 machine instructions a field in CPython 3.11 (30,000 for the
autopilot's 20-field navigation state), paid by every record built in a control step or per
vehicle-link message. :func:`stored_at_once` gives such a class an ``__init__`` of the same
signature (the fields in order, their defaults) that stores the fields more directly:

- a class with an instance dictionary gets it in one assignment (about 12,000 instructions for
  those 20 fields);
- a class with ``__slots__`` has each field set through its slot's descriptor (about half the
  cost of ``object.__setattr__``).

``__post_init__``, if defined, runs after the fields are stored, as in the generated
``__init__``. The class stays a frozen dataclass: assignment raises, equality, hashing,
``dataclasses.replace`` and ``dataclasses.fields`` are unchanged.
"""
from __future__ import annotations

from dataclasses import MISSING, fields


def stored_at_once(cls):
    """Class decorator (applied over ``@dataclass(frozen=True[, slots=True])``): replace the
    generated ``__init__`` as described in the module docstring.

    Raises
    ------
    TypeError
        For fields with ``init=False`` or a default factory (not supported).
    """
    record_fields = fields(cls)
    if any(not f.init or f.default_factory is not MISSING for f in record_fields):
        raise TypeError(f"{cls.__name__}: only plain fields can be stored at once")
    namespace = {f"_default_{f.name}": f.default for f in record_fields
                 if f.default is not MISSING}
    parameters = ", ".join(f.name if f.default is MISSING else f"{f.name}=_default_{f.name}"
                           for f in record_fields)
    if "__slots__" in cls.__dict__:
        # One slot descriptor's setter per field.
        namespace.update({f"_set_{f.name}": cls.__dict__[f.name].__set__ for f in record_fields})
        body = [f"    _set_{f.name}(self, {f.name})" for f in record_fields]
    else:
        namespace["_set"] = object.__setattr__
        items = ", ".join(f"{f.name!r}: {f.name}" for f in record_fields)
        body = [f"    _set(self, '__dict__', {{{items}}})"]
    if hasattr(cls, "__post_init__"):
        body.append("    self.__post_init__()")
    exec("\n".join([f"def __init__(self, {parameters}):"] + body) + "\n", namespace)
    init = namespace["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    init.__doc__ = cls.__init__.__doc__
    cls.__init__ = init
    return cls
