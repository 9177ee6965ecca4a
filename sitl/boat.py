"""Boat parameter set: the frozen :class:`BoatParams` record and its YAML loader.

The default boat file is ``sitl/boats/xj12.yaml``, the Xiao & Jouffroy 12 m yacht (IEEE JOE 2014,
Table II and the authors' MATLAB release). Every entry of a boat file is a mapping
``{value: ..., unit: ..., source: ...[, note: ...]}``; :func:`load_boat` checks that every expected
key is present, that no unknown key is given, that each unit is exactly the one declared here, and
that each value has the right type and shape. Units are SI, except the a/b righting fit (per degree,
as published) and the coefficient tables' angle-of-attack columns (degrees, names ending ``_deg``).

Added masses follow the convention a_ij = -(hydrodynamic derivative), e.g. a11 = -X_udot.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import yaml

#: libyaml's parser where installed (same documents, a tenth of the time per run).
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

DEFAULT_BOAT_FILE = Path(__file__).resolve().parent / "boats" / "xj12.yaml"
"""Path of the default boat file (Xiao & Jouffroy 12 m yacht)."""

RESTORING_MODELS = ("ab", "gm")
"""Accepted righting-moment models: the a/b fit of X&J eq. (13) (odd form), or m g GM_t sin cos."""


@dataclasses.dataclass(frozen=True)
class BoatParams:
    """All physical parameters of one yacht (X&J notation in brackets). Immutable.

    Scalars are floats in the unit given; tables are tuples of floats. See ``sitl/boats/xj12.yaml``
    for the value, unit and source of every field.
    """

    # rigid body, X&J eq. (6) M_RB
    mass: float  # m, kg
    inertia_xx: float  # I_xx, kg m^2
    inertia_zz: float  # I_zz, kg m^2
    inertia_xz: float  # I_xz, kg m^2 (enters M_RB as -I_xz)
    gravity: float  # g, m/s^2
    # added mass, X&J eq. (6) M_A and eq. (35) C_A; a_ij = -derivative
    added_mass_surge: float  # a11, kg
    added_mass_sway: float  # a22, kg
    added_inertia_roll: float  # a44, kg m^2
    added_inertia_yaw: float  # a66, kg m^2
    added_mass_sway_roll: float  # a24, kg m
    added_mass_sway_yaw: float  # a26, kg m
    added_inertia_roll_yaw: float  # a46, kg m^2
    # sail, X&J eqs. (17)-(23), (30)
    air_density: float  # rho_a, kg/m^3
    sail_area: float  # A_s, m^2
    sail_coe_x: float  # x_s, m
    sail_coe_y: float  # y_s, m
    sail_coe_z: float  # z_s, m (negative: above the CG); the sail height is -z_s
    sail_boom_coe_distance: float  # x_sm, m
    mast_x: float  # x_m, m
    sail_aspect_ratio: float  # AR_s, - (listed only: no induced drag on the sail in the model)
    wind_roughness_height: float  # h0, m (log wind profile, for the environment's conversion)
    wind_reference_height: float  # h1, m (height of the wind speed given to the plant)
    # rudder, X&J eqs. (15), (16), (22), (24), (25)
    water_density: float  # rho_w, kg/m^3
    rudder_area: float  # A_r, m^2
    rudder_x: float  # x_r, m
    rudder_y: float  # y_r, m
    rudder_z: float  # z_r, m
    rudder_aspect_ratio: float  # AR_r (effective), -
    # keel, X&J eqs. (26), (27)
    keel_area: float  # A_k, m^2
    keel_x: float  # x_k, m
    keel_y: float  # y_k, m
    keel_z: float  # z_k, m
    keel_aspect_ratio: float  # AR_k (effective), -
    # hull, X&J eqs. (28), (29)
    hull_coe_x: float  # x_h, m
    hull_coe_y: float  # y_h, m
    hull_coe_z: float  # z_h, m
    # restoring, X&J eq. (13), and damping, eq. (14)
    restoring_model: str  # "ab" or "gm"
    righting_coeff_a: float  # a, N m/deg^2
    righting_coeff_b: float  # b, N m/deg
    metacentric_height: float  # GM_t, m (restoring_model "gm")
    heel_damping: float  # c, N m s^2
    yaw_damping: float  # d, N m s^2
    # moving mass, X&J eqs. (31)-(33)
    moving_mass_enabled: bool
    moving_mass_weight: float  # m_w, N
    moving_mass_max_offset: float  # y_bmax, m
    moving_mass_x: float  # x_w, m
    # coefficient tables (X&J code; paper Figs 11-14)
    sail_aoa_deg: tuple  # deg, 0..180
    sail_cl: tuple  # -
    sail_cd: tuple  # -
    rudder_aoa_deg: tuple  # deg, 0..90
    rudder_cl: tuple  # -
    rudder_cd: tuple  # -
    keel_aoa_deg: tuple  # deg, 0..90
    keel_cl: tuple  # -
    keel_cd: tuple  # -
    hull_speed: tuple  # m/s, 0..6
    hull_resistance: tuple  # N

    @property
    def sail_height(self) -> float:
        """Height of the sail's centre of effort above the CG, m (= -z_s = 11.58 m)."""
        return -self.sail_coe_z


# Expected unit of every key. "-" = dimensionless; kind is float, table, bool or choice.
_SCHEMA: dict[str, tuple[str, str]] = {
    "mass": ("kg", "float"),
    "inertia_xx": ("kg m^2", "float"),
    "inertia_zz": ("kg m^2", "float"),
    "inertia_xz": ("kg m^2", "float"),
    "gravity": ("m/s^2", "float"),
    "added_mass_surge": ("kg", "float"),
    "added_mass_sway": ("kg", "float"),
    "added_inertia_roll": ("kg m^2", "float"),
    "added_inertia_yaw": ("kg m^2", "float"),
    "added_mass_sway_roll": ("kg m", "float"),
    "added_mass_sway_yaw": ("kg m", "float"),
    "added_inertia_roll_yaw": ("kg m^2", "float"),
    "air_density": ("kg/m^3", "float"),
    "sail_area": ("m^2", "float"),
    "sail_coe_x": ("m", "float"),
    "sail_coe_y": ("m", "float"),
    "sail_coe_z": ("m", "float"),
    "sail_boom_coe_distance": ("m", "float"),
    "mast_x": ("m", "float"),
    "sail_aspect_ratio": ("-", "float"),
    "wind_roughness_height": ("m", "float"),
    "wind_reference_height": ("m", "float"),
    "water_density": ("kg/m^3", "float"),
    "rudder_area": ("m^2", "float"),
    "rudder_x": ("m", "float"),
    "rudder_y": ("m", "float"),
    "rudder_z": ("m", "float"),
    "rudder_aspect_ratio": ("-", "float"),
    "keel_area": ("m^2", "float"),
    "keel_x": ("m", "float"),
    "keel_y": ("m", "float"),
    "keel_z": ("m", "float"),
    "keel_aspect_ratio": ("-", "float"),
    "hull_coe_x": ("m", "float"),
    "hull_coe_y": ("m", "float"),
    "hull_coe_z": ("m", "float"),
    "restoring_model": ("-", "choice"),
    "righting_coeff_a": ("N m/deg^2", "float"),
    "righting_coeff_b": ("N m/deg", "float"),
    "metacentric_height": ("m", "float"),
    "heel_damping": ("N m s^2", "float"),
    "yaw_damping": ("N m s^2", "float"),
    "moving_mass_enabled": ("-", "bool"),
    "moving_mass_weight": ("N", "float"),
    "moving_mass_max_offset": ("m", "float"),
    "moving_mass_x": ("m", "float"),
    "sail_aoa_deg": ("deg", "table"),
    "sail_cl": ("-", "table"),
    "sail_cd": ("-", "table"),
    "rudder_aoa_deg": ("deg", "table"),
    "rudder_cl": ("-", "table"),
    "rudder_cd": ("-", "table"),
    "keel_aoa_deg": ("deg", "table"),
    "keel_cl": ("-", "table"),
    "keel_cd": ("-", "table"),
    "hull_speed": ("m/s", "table"),
    "hull_resistance": ("N", "table"),
}

# Values that must be strictly positive (masses, inertias, densities, areas, aspect ratios, ...).
_POSITIVE = (
    "mass", "inertia_xx", "inertia_zz", "gravity", "air_density", "sail_area", "water_density",
    "rudder_area", "rudder_aspect_ratio", "keel_area", "keel_aspect_ratio", "metacentric_height",
    "wind_roughness_height", "wind_reference_height", "sail_aspect_ratio",
)
# Values that must not be negative.
_NON_NEGATIVE = ("heel_damping", "yaw_damping", "moving_mass_weight", "moving_mass_max_offset",
                 "added_mass_surge", "added_mass_sway", "added_inertia_roll", "added_inertia_yaw")
# (angle column, lift column, drag column, required last angle in deg)
_FOIL_TABLES = (
    ("sail_aoa_deg", "sail_cl", "sail_cd", 180.0),
    ("rudder_aoa_deg", "rudder_cl", "rudder_cd", 90.0),
    ("keel_aoa_deg", "keel_cl", "keel_cd", 90.0),
)

if set(_SCHEMA) != {field.name for field in dataclasses.fields(BoatParams)}:
    raise RuntimeError("sitl.boat: _SCHEMA and BoatParams disagree")  # a programming error


class BoatFileError(ValueError):
    """A boat file or an override is malformed; the message names the offending key."""


def _convert(key: str, kind: str, raw: Any, where: str) -> Any:
    """Check the type of one value and convert it to the dataclass field type."""
    if kind == "float":
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise BoatFileError(f"{where}: '{key}' must be a number, got {raw!r}")
        value = float(raw)
        if not math.isfinite(value):
            raise BoatFileError(f"{where}: '{key}' must be finite, got {raw!r}")
        return value
    if kind == "table":
        if isinstance(raw, (str, bytes)) or not hasattr(raw, "__iter__"):
            raise BoatFileError(f"{where}: '{key}' must be a list of numbers, got {raw!r}")
        items = list(raw)
        out = []
        for i, item in enumerate(items):
            if (isinstance(item, bool) or not isinstance(item, (int, float))
                    or not math.isfinite(item)):
                raise BoatFileError(f"{where}: '{key}'[{i}] must be a finite number, got {item!r}")
            out.append(float(item))
        return tuple(out)
    if kind == "bool":
        if not isinstance(raw, bool):
            raise BoatFileError(f"{where}: '{key}' must be true or false, got {raw!r}")
        return raw
    if kind == "choice":
        if raw not in RESTORING_MODELS:
            raise BoatFileError(f"{where}: '{key}' must be one of {RESTORING_MODELS}, got {raw!r}")
        return raw
    raise AssertionError(kind)


def _check_consistency(values: Mapping[str, Any], where: str) -> None:
    """Physical sanity checks across keys (signs, table shapes and monotonic angle columns)."""
    for key in _POSITIVE:
        if values[key] <= 0.0:
            raise BoatFileError(f"{where}: '{key}' must be > 0, got {values[key]}")
    for key in _NON_NEGATIVE:
        if values[key] < 0.0:
            raise BoatFileError(f"{where}: '{key}' must be >= 0, got {values[key]}")
    if values["sail_coe_z"] >= 0.0:
        raise BoatFileError(f"{where}: 'sail_coe_z' must be < 0 (above the CG, z down), "
                            f"got {values['sail_coe_z']}")
    for angle_key, cl_key, cd_key, last in _FOIL_TABLES:
        angles, cl, cd = values[angle_key], values[cl_key], values[cd_key]
        if len(cl) != len(angles) or len(cd) != len(angles):
            raise BoatFileError(f"{where}: '{cl_key}' and '{cd_key}' must have as many entries as "
                                f"'{angle_key}' ({len(angles)}), got {len(cl)} and {len(cd)}")
        if len(angles) < 3 or angles[0] != 0.0 or angles[-1] != last:
            raise BoatFileError(f"{where}: '{angle_key}' must run from 0 to {last:g} deg")
        if any(b <= a for a, b in zip(angles, angles[1:])):
            raise BoatFileError(f"{where}: '{angle_key}' must be strictly increasing")
        if cl[0] != 0.0:
            raise BoatFileError(f"{where}: '{cl_key}' must be 0 at 0 deg (odd extension)")
        if last == 90.0 and cl[-1] != 0.0:
            raise BoatFileError(f"{where}: '{cl_key}' must be 0 at 90 deg "
                                "(C_L(180-a) = -C_L(a) extension)")
        if last == 180.0 and cl[-1] != 0.0:
            raise BoatFileError(f"{where}: '{cl_key}' must be 0 at 180 deg (odd extension)")
        if any(c < 0.0 for c in cd):
            raise BoatFileError(f"{where}: '{cd_key}' must be >= 0")
    speeds, forces = values["hull_speed"], values["hull_resistance"]
    if len(forces) != len(speeds) or len(speeds) < 3:
        raise BoatFileError(f"{where}: 'hull_resistance' must have as many entries as 'hull_speed' "
                            f"(at least 3), got {len(forces)} and {len(speeds)}")
    if speeds[0] != 0.0 or any(b <= a for a, b in zip(speeds, speeds[1:])):
        raise BoatFileError(f"{where}: 'hull_speed' must start at 0 and be strictly increasing")
    if forces[0] != 0.0 or any(b < a for a, b in zip(forces, forces[1:])):
        raise BoatFileError(f"{where}: 'hull_resistance' must start at 0 and not decrease")


def load_boat(path: str | Path | None = None,
              overrides: Mapping[str, Any] | None = None) -> BoatParams:
    """Load and validate a boat file.

    Parameters
    ----------
    path : str or Path, optional
        YAML boat file; default ``sitl/boats/xj12.yaml`` (Xiao & Jouffroy 12 m yacht).
    overrides : mapping, optional
        Flat ``{name: value}`` replacing file values, in the unit the file declares for that key
        (e.g. ``{"yaw_damping": 50000.0, "restoring_model": "gm"}``). Unknown names are an error.

    Returns
    -------
    BoatParams

    Raises
    ------
    BoatFileError
        Missing or unknown key, wrong unit, wrong type, or a physically inconsistent value; the
        message names the key.
    FileNotFoundError
        The file does not exist.
    """
    file_path = Path(path) if path is not None else DEFAULT_BOAT_FILE
    where = str(file_path)
    with open(file_path, encoding="utf-8") as handle:
        document = yaml.load(handle, Loader=_YAML_LOADER)
    if not isinstance(document, dict):
        raise BoatFileError(f"{where}: the boat file must be a mapping of parameter names")
    unknown = sorted(set(document) - set(_SCHEMA))
    if unknown:
        raise BoatFileError(f"{where}: unknown key(s) {unknown}")
    missing = sorted(set(_SCHEMA) - set(document))
    if missing:
        raise BoatFileError(f"{where}: missing key(s) {missing}")

    values: dict[str, Any] = {}
    for key, (unit, kind) in _SCHEMA.items():
        entry = document[key]
        if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry \
                or "source" not in entry:
            raise BoatFileError(f"{where}: '{key}' must be a mapping with value, unit and source")
        extra = sorted(set(entry) - {"value", "unit", "source", "note"})
        if extra:
            raise BoatFileError(f"{where}: '{key}' has unexpected field(s) {extra}")
        if str(entry["unit"]) != unit:
            raise BoatFileError(f"{where}: '{key}' must be given in '{unit}', "
                                f"got '{entry['unit']}'")
        if not str(entry["source"]).strip():
            raise BoatFileError(f"{where}: '{key}' needs a non-empty source")
        values[key] = _convert(key, kind, entry["value"], where)

    if overrides:
        for key, raw in overrides.items():
            if key not in _SCHEMA:
                raise BoatFileError(f"override: unknown boat parameter '{key}'")
            values[key] = _convert(key, _SCHEMA[key][1], raw, "override")
    _check_consistency(values, where if not overrides else f"{where} (with overrides)")
    return BoatParams(**values)
