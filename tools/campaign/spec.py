"""Campaign specifications: read, validate and expand a campaign YAML into its runs
(format: ``docs/campaigns.md``; examples: ``missions/campaigns/``). Everything is checked before
anything runs: a bad key, parameter, list or value raises :class:`SpecError` whose message starts
with the offending key (``wind.speeds_mps[2]: ...``)."""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os

import yaml

from sitl.scenario import ScenarioError, load_scenario
from tools.campaign.overrides import (ARDUPILOT_NAMES, CONTROLLER_NAMES,  # noqa: F401
                                      _check_params, _params_for, _parse_overrides,
                                      _scenario_params)
from tools.campaign.validators import (MAX_RUNS, SpecError, _angle_norm, _check_keys, _number,
                                       _resolve_path, _values)
START_STATES = ("scenario", "head_to_wind", "port_tack", "starboard_tack")  #: or from the wind

TOP_KEYS = ("name", "description", "scenarios", "controllers", "wind", "sea_states", "gusts",
            "seeds", "start_states", "start", "overrides", "max_time_s", "wall_timeout_s")
WIND_KEYS = ("speeds_mps", "directions")
DIRECTION_KEYS = ("from_deg", "twa_deg", "leg")
START_KEYS = ("tack_angle_deg", "surge_mps")

#: Beaufort upper wind-speed limits (m/s) and the Douglas sea state of each Beaufort number's
#: probable wave height in a fully developed sea (WMO): 0 calm ... 12 hurricane.
BEAUFORT_UPPER_MPS = (0.5, 1.5, 3.3, 5.4, 7.9, 10.7, 13.8, 17.1, 20.7, 24.4, 28.4, 32.6)
BEAUFORT_SEA_STATE = (0, 1, 2, 3, 3, 4, 5, 5, 6, 7, 7, 8, 9)


def auto_sea_state(wind_speed_mps: float) -> int:
    """Douglas sea state of a fully developed sea for a true-wind speed (``sea_states: auto``).

    Beaufort number from the wind speed, then the sea state of that number's probable wave
    height (WMO): 8.5 m/s (Beaufort 5, 2 m) -> 4, 12 m/s (Beaufort 6, 3 m) -> 5.
    """
    for bft, upper in enumerate(BEAUFORT_UPPER_MPS):
        if wind_speed_mps <= upper:
            return BEAUFORT_SEA_STATE[bft]
    return BEAUFORT_SEA_STATE[-1]


def rough_sea_state(wind_speed_mps: float) -> int:
    """The roughest sea the autopilot is specified to sail in for a true-wind speed
    (``sea_states: rough``; the envelope of docs/seamanship.md): sea state 3 below 6 m/s, 5 below
    10 m/s, 6 from there (a sea older, or from further away, than the wind that now blows)."""
    if wind_speed_mps < 6.0:
        return 3
    if wind_speed_mps < 10.0:
        return 5
    return 6


SEA_STATE_RULES = {"auto": auto_sea_state, "rough": rough_sea_state}


def _choice(options, what):
    """A value checker for ``_values``: one of ``options``, else a SpecError naming the key."""
    def check(v, where):
        if v not in options:
            raise SpecError(f"{where}: unknown {what} {v!r}; choose from {', '.join(options)}")
        return v
    return check


@dataclasses.dataclass
class ScenarioInfo:
    """One scenario of the campaign: its file, raw YAML and leg geometry."""

    path: str            # as resolved on the machine that expands the spec
    name: str
    sha: str             # sha256 of the file's bytes, 12 hex digits (part of every run key)
    raw: dict
    base: object         # the Scenario as the file gives it
    leg_courses_deg: list
    leg_lengths_m: list


@dataclasses.dataclass
class CampaignSpec:
    """A validated campaign specification."""

    name: str
    description: str
    path: str
    text: str
    scenarios: list                 # [ScenarioInfo]
    controllers: list
    speeds: list | None             # None: each scenario's own
    dir_mode: str                   # "from" (absolute), "twa" (relative to leg `ref_leg`), "scenario"
    directions: list | None
    ref_leg: int
    sea_states: list | None         # ints, "auto" and "rough"; None: each scenario's own
    gusts: list | None
    seeds: list | None
    start_states: list
    tack_angle_deg: float
    start_surge_mps: float
    override_form: str              # "none", "grid" or "list"
    override_sets: list             # [{key: value}], applied keys per combination
    override_keys: list             # every override key, in order
    max_time_s: float | None
    wall_timeout_s: float | None

    @property
    def sha(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()[:12]


@dataclasses.dataclass
class RunTask:
    """One run: its inputs (hashed into ``run_id``) and the scenario it sails."""

    index: int
    run_id: str
    inputs: dict
    scenario: object                # sitl.scenario.Scenario with every override applied
    controller: str
    seed: int
    max_time_s: float
    wall_timeout_s: float | None
    n_legs: int
    leg_courses_deg: list


# ------------------------------------------------------------------------------------------
# the spec
# ------------------------------------------------------------------------------------------
def _scenario_info(path, where):
    try:
        base = load_scenario(path)
    except (OSError, ScenarioError) as exc:
        raise SpecError(f"{where}: {exc}") from None
    with open(path, "rb") as fh:
        data = fh.read()
    raw = yaml.safe_load(data) or {}
    courses, lengths = [], []
    for (n0, e0), (n1, e1) in zip(base.waypoints[:-1], base.waypoints[1:]):
        courses.append(_angle_norm(math.degrees(math.atan2(e1 - e0, n1 - n0))))
        lengths.append(math.hypot(n1 - n0, e1 - e0))
    return ScenarioInfo(path, base.name, hashlib.sha256(data).hexdigest()[:12], raw, base,
                        courses, lengths)


def load_spec(path) -> CampaignSpec:
    """Read and validate a campaign YAML file (and every scenario it names)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise SpecError(f"{path}: {exc.strerror or exc}") from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SpecError(f"{path}: not valid YAML: {exc}") from None
    return parse_spec(raw, path=str(path), text=text)


def parse_spec(raw, path="<spec>", text=None) -> CampaignSpec:
    """Validate a campaign specification given as a mapping (see :func:`load_spec`)."""
    if text is None:
        text = yaml.safe_dump(raw, sort_keys=True)
    if not isinstance(raw, dict):
        raise SpecError(f"(top level): expected a mapping of campaign keys, got {raw!r}")
    _check_keys(raw, TOP_KEYS, "")
    spec_dir = os.path.dirname(os.path.abspath(path)) if path != "<spec>" else os.getcwd()

    scen = raw.get("scenarios")
    if scen is None:
        raise SpecError("scenarios: missing (list the scenario YAML files)")
    if isinstance(scen, str):
        scen = [scen]
    if not isinstance(scen, list) or not scen:
        raise SpecError("scenarios: expected a non-empty list of scenario files")
    infos = []
    for i, p in enumerate(scen):
        where = f"scenarios[{i}]"
        info = _scenario_info(_resolve_path(p, spec_dir, where), where)
        if any(x.name == info.name for x in infos):
            raise SpecError(f"{where}: scenario name {info.name!r} appears twice")
        infos.append(info)

    controllers = _values(raw.get("controllers", ["paper"]), "controllers",
                          _choice(CONTROLLER_NAMES, "controller"), allow_range=False)

    wind = raw.get("wind") or {}
    _check_keys(wind, WIND_KEYS, "wind")
    speeds = None
    if "speeds_mps" in wind:
        speeds = _values(wind["speeds_mps"], "wind.speeds_mps",
                         lambda v, w: _number(v, w, low=0.0, high=40.0, low_open=True))
    dir_mode, directions, ref_leg = "scenario", None, 0
    if "directions" in wind:
        d = wind["directions"]
        _check_keys(d, DIRECTION_KEYS, "wind.directions")
        has_from, has_twa = "from_deg" in d, "twa_deg" in d
        if has_from == has_twa:
            raise SpecError("wind.directions: give exactly one of from_deg (absolute) or twa_deg "
                            "(true-wind angle relative to a leg's course)")
        if has_from and "leg" in d:
            raise SpecError("wind.directions.leg: only with twa_deg (relative directions)")
        key = "from_deg" if has_from else "twa_deg"
        directions = _values(d[key], f"wind.directions.{key}",
                             lambda v, w: _angle_norm(_number(v, w)))
        dir_mode = "from" if has_from else "twa"
        if has_twa:
            ref_leg = _number(d.get("leg", 0), "wind.directions.leg", low=0, integer=True)
            for info in infos:
                if ref_leg >= len(info.leg_courses_deg):
                    raise SpecError(f"wind.directions.leg: {ref_leg} is out of range: scenario "
                                    f"{info.name!r} has {len(info.leg_courses_deg)} leg(s) "
                                    f"(0..{len(info.leg_courses_deg) - 1})")

    def sea(v, where):
        if v in SEA_STATE_RULES:
            return v
        return _number(v, where, low=0, high=9, integer=True)

    sea_states = None
    if "sea_states" in raw:
        sea_states = _values(raw["sea_states"], "sea_states", sea, allow_range=False)

    def boolean(v, where):
        if not isinstance(v, bool):
            raise SpecError(f"{where}: expected true or false, got {v!r}")
        return v

    gusts = None
    if "gusts" in raw:
        gusts = _values(raw["gusts"], "gusts", boolean, allow_range=False)
    seeds = None
    if "seeds" in raw:
        seeds = _values(raw["seeds"], "seeds",
                        lambda v, w: _number(v, w, low=0, high=2 ** 63 - 1, integer=True))

    starts = _values(raw.get("start_states", ["scenario"]), "start_states",
                     _choice(START_STATES, "start state"), allow_range=False)
    start = raw.get("start") or {}
    _check_keys(start, START_KEYS, "start")
    tack_angle = _number(start.get("tack_angle_deg", 50.0), "start.tack_angle_deg", low=30.0,
                         high=90.0)
    surge = _number(start.get("surge_mps", 1.0), "start.surge_mps", low=0.0, high=5.0)

    form, sets, keys = _parse_overrides(raw.get("overrides"), controllers)
    max_time = None
    if raw.get("max_time_s") is not None:
        max_time = _number(raw["max_time_s"], "max_time_s", low=0.0, high=1e6, low_open=True)
    wall = None
    if raw.get("wall_timeout_s") is not None:
        wall = _number(raw["wall_timeout_s"], "wall_timeout_s", low=0.0, high=1e6,
                       low_open=True)

    name = raw.get("name") or os.path.splitext(os.path.basename(path))[0]
    spec = CampaignSpec(
        name=str(name), description=str(raw.get("description", "") or ""), path=str(path),
        text=text, scenarios=infos, controllers=controllers, speeds=speeds, dir_mode=dir_mode,
        directions=directions, ref_leg=ref_leg, sea_states=sea_states, gusts=gusts, seeds=seeds,
        start_states=starts, tack_angle_deg=tack_angle, start_surge_mps=surge,
        override_form=form, override_sets=sets, override_keys=keys, max_time_s=max_time,
        wall_timeout_s=wall)
    _validate_combinations(spec)
    n = count_runs(spec)
    if n > MAX_RUNS:
        raise SpecError(f"(top level): the spec expands to {n} runs, more than {MAX_RUNS}")
    return spec


def _validate_combinations(spec: CampaignSpec) -> None:
    """Every parameter value and combination, every environment, for every scenario."""
    from sitl.environment import EnvironmentConfig

    form = spec.override_form
    for info in spec.scenarios:
        for c in spec.controllers:
            # single values first, so that the message names the key
            for i, s in enumerate(spec.override_sets):
                for key, value in s.items():
                    g, k = _params_for(c, {key: value})
                    if not g and not k:
                        continue
                    try:
                        _check_params(info, c, _scenario_params(info, c, {key: value})[0],
                                      _scenario_params(info, c, {key: value})[1])
                    except (ValueError, TypeError) as exc:
                        where = (f"overrides.grid.{key}" if form == "grid"
                                 else f"overrides.list[{i}].{key}")
                        raise SpecError(f"{where}: {value!r} refused for scenario {info.name!r}, "
                                        f"controller {c!r}: {exc}") from None
            for i, s in enumerate(spec.override_sets):
                g, k = _scenario_params(info, c, s)
                try:
                    _check_params(info, c, g, k)
                except (ValueError, TypeError) as exc:
                    where = "overrides.grid" if form == "grid" else f"overrides.list[{i}]"
                    what = "scenario's guidance/gains" if form == "none" else f"combination {s}"
                    raise SpecError(f"{where if form != 'none' else 'controllers'}: {what} "
                                    f"refused for scenario {info.name!r}, controller {c!r}: "
                                    f"{exc}") from None
        for speed, sea, gust in itertools.product(
                spec.speeds or [None], spec.sea_states or [None], spec.gusts or [None]):
            env = _environment(info, speed, 0.0, sea, gust)[0]
            try:
                EnvironmentConfig.from_dict(env)
            except (ValueError, TypeError) as exc:
                raise SpecError(f"scenarios: {info.name!r} with wind {speed}, sea state {sea}, "
                                f"gusts {gust}: {exc}") from None


def count_runs(spec: CampaignSpec) -> int:
    """Number of combinations before duplicates are removed."""
    n = len(spec.scenarios) * len(spec.controllers) * len(spec.override_sets)
    for axis in (spec.speeds, spec.directions, spec.sea_states, spec.gusts, spec.seeds):
        n *= len(axis) if axis else 1
    return n * len(spec.start_states)


# ------------------------------------------------------------------------------------------
# expansion
# ------------------------------------------------------------------------------------------
def _environment(info, speed, wind_from, sea, gusts):
    """(environment dict, resolved sea state, waves enabled) for one run."""
    env = copy.deepcopy(info.base.environment)
    wind = dict(env.get("wind") or {})
    waves = dict(env.get("waves") or {})
    if speed is not None:
        wind["speed_mps"] = float(speed)
    if wind_from is not None:
        wind["from_deg"] = float(wind_from)
    if gusts is not None:
        wind["gusts"] = bool(gusts)
    if sea is not None:
        speed_now = float(wind.get("speed_mps", 8.5))
        state = SEA_STATE_RULES[sea](speed_now) if sea in SEA_STATE_RULES else int(sea)
        waves["sea_state"] = state
        waves["enabled"] = state > 0
        # the sea state sets the height and period, and the waves come with the wind
        for k in ("significant_height_m", "peak_period_s", "from_deg"):
            waves.pop(k, None)
    env["wind"], env["waves"] = wind, waves
    return env, int(waves.get("sea_state", 5)), bool(waves.get("enabled", True))


def _initial_state(info, start, wind_from, tack_angle, surge):
    ini = dict(info.raw.get("initial_state") or {})
    if start == "scenario":
        return None
    heading = {"head_to_wind": wind_from, "port_tack": wind_from + tack_angle,
               "starboard_tack": wind_from - tack_angle}[start]
    return {"north_m": float(ini.get("north_m", 0.0)), "east_m": float(ini.get("east_m", 0.0)),
            "heading_deg": _angle_norm(heading),
            "surge_mps": 0.0 if start == "head_to_wind" else float(surge)}


def run_key(inputs: dict) -> str:
    """The hash of a run's inputs (16 hex digits): what ``--resume`` compares."""
    blob = json.dumps(inputs, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def expand(spec: CampaignSpec):
    """The runs of a campaign, in a fixed order, duplicates (same inputs) removed.

    Yields :class:`RunTask`. The order (and so ``index``) depends on the spec alone.
    """
    seen = set()
    index = 0
    for info in spec.scenarios:
        base = info.base
        wind0 = (base.environment.get("wind") or {})
        speeds = spec.speeds or [float(wind0.get("speed_mps", 8.5))]
        if spec.dir_mode == "scenario":
            dir_values = [_angle_norm(float(wind0.get("from_deg", 180.0)))]
        else:
            dir_values = spec.directions
        for controller in spec.controllers:
            for oset in spec.override_sets:
                applied = {k: v for k, v in oset.items()
                           if _params_for(controller, {k: v}) != ({}, {})}
                guidance, gains = _scenario_params(info, controller, oset)
                for speed, dval, sea, gust, start, seed in itertools.product(
                        speeds, dir_values, spec.sea_states or [None], spec.gusts or [None],
                        spec.start_states, spec.seeds or [base.seed]):
                    if spec.dir_mode == "twa":
                        wind_from = _angle_norm(info.leg_courses_deg[spec.ref_leg] + dval)
                    else:
                        wind_from = dval
                    env, sea_state, waves_on = _environment(info, speed, wind_from, sea, gust)
                    ini = _initial_state(info, start, wind_from, spec.tack_angle_deg,
                                         spec.start_surge_mps)
                    max_time = spec.max_time_s if spec.max_time_s is not None else base.max_time_s
                    inputs = {
                        "scenario": info.name, "scenario_sha": info.sha,
                        "controller": controller, "wind_speed_mps": float(speed),
                        "wind_dir_mode": spec.dir_mode, "wind_dir_deg": float(dval),
                        "wind_ref_leg": spec.ref_leg if spec.dir_mode == "twa" else -1,
                        "wind_from_deg": float(wind_from),
                        "sea_state_spec": "scenario" if sea is None else str(sea),
                        "sea_state": sea_state, "waves_enabled": waves_on,
                        "gusts": bool(env["wind"].get("gusts", True)),
                        "start": start, "seed": int(seed), "max_time_s": float(max_time),
                        "overrides": json.dumps(applied, sort_keys=True),
                    }
                    rid = run_key(inputs)
                    if rid in seen:
                        continue
                    seen.add(rid)
                    over = {"environment": env, "simulation": {
                        **(info.raw.get("simulation") or {}), "max_time_s": float(max_time)}}
                    if ini is not None:
                        over["initial_state"] = ini
                    yield RunTask(index, rid, inputs, (info.path, over, guidance, gains),
                                  controller, int(seed), float(max_time), spec.wall_timeout_s,
                                  len(info.leg_courses_deg), list(info.leg_courses_deg))
                    index += 1


def build_scenario(task: RunTask):
    """The Scenario object of a task (on the machine that expands the spec)."""
    path, over, guidance, gains = task.scenario
    sc = load_scenario(path, overrides=over)
    return dataclasses.replace(sc, guidance=dict(guidance), gains=dict(gains))
