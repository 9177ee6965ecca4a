"""Shared numerics of the SITL, the autopilot and the MAVLink bridge.

A leaf package: it imports nothing else of the project (an import-linter contract in
``pyproject.toml`` holds it to that). One implementation of each helper:

- :mod:`navlib.angles`: angle wrapping;
- :mod:`navlib.geodesy`: the local tangent plane about home on WGS-84, both directions;
- :mod:`navlib.filters`: exact first-order low-pass steps;
- :mod:`navlib.persistence`: atomic file replacement;
- :mod:`navlib.records`: frozen dataclass records built cheaply.
"""
