"""Parameter overrides of a campaign (the ``overrides`` section, ``docs/campaigns.md``): keys
``guidance.NAME``, ``gains.NAME`` or ``gains.<controller>.NAME``, checked against the parameter
declarations (``autopilot.tunable``) before anything runs."""
from __future__ import annotations

import itertools
import math

from tools.ardupilot import CONTROLLERS as ARDUPILOT_NAMES   # ArduPilot's SITL, tuned or stock
from tools.campaign.validators import SpecError, _check_keys, _values

#: Controller names a campaign may list: those of ``autopilot.core.CONTROLLERS`` and ArduPilot's.
CONTROLLER_NAMES = ("paper", "baseline") + ARDUPILOT_NAMES
OVERRIDE_KEYS = ("grid", "list")


def _guidance_field(key):
    """The GuidanceParams field a guidance key sets (field, field_deg or protocol name), or None."""
    from autopilot.guidance import GuidanceParams
    from autopilot.tunable import resolve

    return resolve(GuidanceParams, key)[0]


def _gains_class(controller):
    from autopilot.baseline import BaselineControllerParams
    from autopilot.controller import PaperControllerParams

    return PaperControllerParams if controller == "paper" else BaselineControllerParams


def _gains_field(controller):
    """The canonical field of a gains key of ``controller`` (None if unknown)."""
    from autopilot.tunable import resolve

    if controller in ARDUPILOT_NAMES:
        return lambda key: None
    cls = _gains_class(controller)
    return lambda key: resolve(cls, key)[0]


def _merge(base, extra, canon):
    """``base`` updated with ``extra``, dropping base keys that set the same field as an extra key
    (so ``TACK_DIST`` in a scenario and ``tack_distance`` in a campaign do not clash)."""
    out = dict(base or {})
    for k, v in extra.items():
        f = canon(k) or k
        for b in list(out):
            if (canon(b) or b) == f:
                del out[b]
        out[k] = v
    return out


def _params_for(controller, override_set):
    """(guidance overrides, gains overrides) of one override set for one controller."""
    guidance, gains = {}, {}
    for key, value in override_set.items():
        parts = key.split(".")
        if parts[0] == "guidance":
            guidance[parts[1]] = value
        elif len(parts) == 2:
            gains[parts[1]] = value
        elif parts[1] == controller:
            gains[parts[2]] = value
    return guidance, gains


def _check_params(_sc_info, controller, guidance, gains):
    """Build the guidance and controller parameters as the core will; raise ValueError."""
    from autopilot.guidance import GuidanceParams

    gp = GuidanceParams.from_dict(guidance)
    if controller in ARDUPILOT_NAMES and gains:
        raise ValueError("ArduPilot's gains are its parameter files (missions/ardupilot/)")
    if controller not in ARDUPILOT_NAMES:
        _gains_class(controller).from_dict(gains)
    return gp


def _scenario_params(sc_info, controller, override_set):
    """The merged guidance and gains dictionaries of a run."""
    g_over, k_over = _params_for(controller, override_set)
    base_gains = sc_info.base.gains if controller == sc_info.base.controller else {}
    guidance = _merge(sc_info.base.guidance, g_over, _guidance_field)
    gains = _merge(base_gains, k_over, _gains_field(controller))
    return guidance, gains


def _override_key(key, where, controllers):
    if not isinstance(key, str):
        raise SpecError(f"{where}: parameter names are strings, got {key!r}")
    parts = key.split(".")
    if parts[0] == "guidance" and len(parts) == 2 and parts[1]:
        if _guidance_field(parts[1]) is None:
            from autopilot.guidance import PARAMETER_NAMES
            raise SpecError(f"{where}.{key}: unknown guidance parameter {parts[1]!r}; known: "
                            f"GuidanceParams field names, <angle field>_deg, or "
                            f"{', '.join(sorted(PARAMETER_NAMES))}")
        return
    if parts[0] == "gains" and len(parts) == 2 and parts[1]:
        for c in controllers:
            try:
                _check_params(None, c, {}, {parts[1]: _probe_value(c, parts[1])})
            except ValueError as exc:
                raise SpecError(f"{where}.{key}: not a gain of controller {c!r} ({exc}); "
                                f"'gains.<controller>.{parts[1]}' applies a gain to one "
                                f"controller only") from None
        return
    if parts[0] == "gains" and len(parts) == 3 and parts[1] in CONTROLLER_NAMES and parts[2]:
        if parts[1] not in controllers:
            raise SpecError(f"{where}.{key}: controller {parts[1]!r} is not in controllers "
                            f"{controllers}")
        try:
            _check_params(None, parts[1], {}, {parts[2]: _probe_value(parts[1], parts[2])})
        except ValueError as exc:
            raise SpecError(f"{where}.{key}: unknown gain of controller {parts[1]!r} "
                            f"({exc})") from None
        return
    raise SpecError(f"{where}.{key}: a parameter key is 'guidance.NAME', 'gains.NAME' or "
                    f"'gains.<paper|baseline>.NAME'")


def _probe_value(controller, key):
    """The default value of a gain in the key's unit (to check that its name exists)."""
    from autopilot.tunable import resolve, tunables

    cls = _gains_class(controller)
    field, in_declared_unit = resolve(cls, key)
    if field is None:
        return 0.0                        # from_dict raises "unknown key" on the name
    value = getattr(cls(), field)
    return tunables(cls)[field].from_si(value) if in_declared_unit else value


def _override_value(v, where):
    if isinstance(v, bool) or isinstance(v, str):
        return v
    if isinstance(v, (int, float)) and math.isfinite(float(v)):
        return float(v) if not isinstance(v, bool) else v
    raise SpecError(f"{where}: expected a number, true/false or a name, got {v!r}")


def _parse_overrides(raw, controllers):
    """(form, [override set], [keys]) from the ``overrides`` section."""
    if raw is None:
        return "none", [{}], []
    _check_keys(raw, OVERRIDE_KEYS, "overrides")
    if "grid" in raw and "list" in raw:
        raise SpecError("overrides: give either 'grid' or 'list', not both")
    if not raw:
        raise SpecError("overrides: empty (give 'grid' or 'list', or leave overrides out)")
    if "grid" in raw:
        grid = raw["grid"]
        if not isinstance(grid, dict):
            raise SpecError(f"overrides.grid: expected a mapping of parameter -> values, got "
                            f"{grid!r}")
        if not grid:
            raise SpecError("overrides.grid: empty grid (give at least one parameter and its "
                            "values)")
        keys, axes = [], []
        for key, values in grid.items():
            where = f"overrides.grid.{key}"
            _override_key(key, "overrides.grid", controllers)
            vals = _values(values, where, _override_value, allow_range=True)
            keys.append(key)
            axes.append(vals)
        sets = [dict(zip(keys, combo)) for combo in itertools.product(*axes)]
        return "grid", sets, keys
    lst = raw["list"]
    if not isinstance(lst, list):
        raise SpecError(f"overrides.list: expected a list of mappings, got {lst!r}")
    if not lst:
        raise SpecError("overrides.list: empty list (give at least one mapping; {} = no "
                        "override)")
    sets, keys = [], []
    for i, item in enumerate(lst):
        where = f"overrides.list[{i}]"
        if item is None:
            item = {}
        if not isinstance(item, dict):
            raise SpecError(f"{where}: expected a mapping of parameter -> value, got {item!r}")
        s = {}
        for key, value in item.items():
            _override_key(key, where, controllers)
            if isinstance(value, (list, dict)):
                raise SpecError(f"{where}.{key}: one value per entry in a list (use 'grid' for "
                                f"several)")
            s[key] = _override_value(value, f"{where}.{key}")
            if key not in keys:
                keys.append(key)
        sets.append(s)
    return "list", sets, keys
