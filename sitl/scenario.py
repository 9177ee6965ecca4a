"""Scenario files (``missions/*.yaml``): the simulation set-up and the mission of one run.

A scenario fixes everything a run needs: home position, waypoints in local metres (north, east)
about home, set speed, initial state, environment, sensors, simulation step and rate, the metrics
window. The SITL process reads the simulation part (``python -m sitl --scenario FILE``); the
runner and the mission tools read the rest (``tools/scenario.py``).
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field

import yaml

#: libyaml's parser where installed (same documents, a tenth of the time per run).
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

_TOP_KEYS = {"name", "description", "home", "waypoints", "set_speed_mps", "acceptance_radius_m",
             "initial_state", "environment", "sensors", "simulation", "metrics", "guidance",
             "gains", "controller"}


@dataclass
class Scenario:
    """A validated scenario. Angles in the file are degrees; here they are radians."""

    name: str
    description: str
    home_lat_deg: float
    home_lon_deg: float
    waypoints: list                      # [(north_m, east_m), ...]
    set_speed_mps: float
    acceptance_radius_m: float
    initial_state: list                  # [x, y, phi, psi, u, v, p, r] SI
    environment: dict
    sensors: dict
    physics_dt_s: float = 0.05
    control_rate_hz: float = 10.0
    max_time_s: float = 1500.0
    seed: int = 1
    metrics_start_s: float = 65.0
    metrics_end_s: float | None = None
    guidance: dict = field(default_factory=dict)
    gains: dict = field(default_factory=dict)
    controller: str = "paper"
    path: str = ""
    #: Sheet (maximum boom angle) at the start, deg, [0, 90]; default 90, fully eased, as a boat
    #: comes out of HOLD or disarmed. The paper's scenarios start with it at 0 ("everything else
    #: 0" in Sec. 5).
    initial_sheet_deg: float = 90.0

    @property
    def actuators(self) -> dict:
        """The simulator's ``actuators`` configuration this scenario implies (initial sheet)."""
        return {"sail": {"initial_deg": self.initial_sheet_deg}}


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the key."""


def _num(d, key, default=None, where=""):
    v = d.get(key, default)
    if v is None:
        raise ScenarioError(f"{where}{key}: missing")
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where}{key}: expected a number, got {v!r}") from None
    if not math.isfinite(v):
        raise ScenarioError(f"{where}{key}: must be finite")
    return v


def load_scenario(path, overrides=None) -> Scenario:
    """Read and validate a scenario YAML file.

    Parameters
    ----------
    path : str
        The YAML file.
    overrides : dict, optional
        Top-level keys replacing those in the file (e.g. ``{"simulation": {...}}`` merged shallowly).
    """
    with open(path, encoding="utf-8") as fh:
        raw = yaml.load(fh, Loader=_YAML_LOADER) or {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: top level must be a mapping")
    raw = copy.deepcopy(raw)
    for k, v in (overrides or {}).items():
        if isinstance(v, dict) and isinstance(raw.get(k), dict):
            raw[k].update(v)
        else:
            raw[k] = v
    unknown = set(raw) - _TOP_KEYS
    if unknown:
        raise ScenarioError(f"{path}: unknown keys {sorted(unknown)}; known: {sorted(_TOP_KEYS)}")
    home = raw.get("home") or {}
    wps = raw.get("waypoints") or []
    if len(wps) < 2:
        raise ScenarioError(f"{path}: waypoints: need at least two [north_m, east_m] pairs")
    waypoints = []
    for i, wp in enumerate(wps):
        if not (isinstance(wp, (list, tuple)) and len(wp) == 2):
            raise ScenarioError(f"{path}: waypoints[{i}]: expected [north_m, east_m], got {wp!r}")
        n, e = float(wp[0]), float(wp[1])
        if not (math.isfinite(n) and math.isfinite(e)):
            raise ScenarioError(f"{path}: waypoints[{i}]: must be finite")
        waypoints.append((n, e))
    ini = raw.get("initial_state") or {}
    initial = [
        _num(ini, "north_m", 0.0, "initial_state."), _num(ini, "east_m", 0.0, "initial_state."),
        math.radians(_num(ini, "heel_deg", 0.0, "initial_state.")),
        math.radians(_num(ini, "heading_deg", 0.0, "initial_state.")),
        _num(ini, "surge_mps", 0.0, "initial_state."), _num(ini, "sway_mps", 0.0, "initial_state."),
        math.radians(_num(ini, "roll_rate_dps", 0.0, "initial_state.")),
        math.radians(_num(ini, "yaw_rate_dps", 0.0, "initial_state.")),
    ]
    sim = raw.get("simulation") or {}
    met = raw.get("metrics") or {}
    sc = Scenario(
        name=str(raw.get("name") or os.path.splitext(os.path.basename(path))[0]),
        description=str(raw.get("description", "")),
        home_lat_deg=_num(home, "lat_deg", where="home."),
        home_lon_deg=_num(home, "lon_deg", where="home."),
        waypoints=waypoints,
        set_speed_mps=_num(raw, "set_speed_mps", 4.0),
        acceptance_radius_m=_num(raw, "acceptance_radius_m", 20.0),
        initial_state=initial,
        environment=dict(raw.get("environment") or {}),
        sensors=dict(raw.get("sensors") or {}),
        physics_dt_s=_num(sim, "physics_dt_s", 0.05, "simulation."),
        control_rate_hz=_num(sim, "control_rate_hz", 10.0, "simulation."),
        max_time_s=_num(sim, "max_time_s", 1500.0, "simulation."),
        seed=int(_num(sim, "seed", 1, "simulation.")),
        metrics_start_s=_num(met, "start_s", 65.0, "metrics."),
        metrics_end_s=(None if met.get("end_s") is None else _num(met, "end_s", where="metrics.")),
        guidance=dict(raw.get("guidance") or {}),
        gains=dict(raw.get("gains") or {}),
        controller=str(raw.get("controller", "paper")),
        path=str(path),
        initial_sheet_deg=_num(ini, "sheet_deg", 90.0, "initial_state."),
    )
    if not 0.0 <= sc.initial_sheet_deg <= 90.0:
        raise ScenarioError(f"{path}: initial_state.sheet_deg must be in [0, 90] deg")
    if not -90 <= sc.home_lat_deg <= 90 or not -180 <= sc.home_lon_deg <= 180:
        raise ScenarioError(f"{path}: home: latitude/longitude out of range")
    if sc.physics_dt_s <= 0 or sc.control_rate_hz <= 0 or sc.max_time_s <= 0:
        raise ScenarioError(f"{path}: simulation: step, rate and max time must be positive")
    steps = 1.0 / (sc.control_rate_hz * sc.physics_dt_s)
    if abs(steps - round(steps)) > 1e-6:
        raise ScenarioError(f"{path}: simulation: the control period must be a whole number of "
                            f"physics steps (got {steps:.3f})")
    return sc
