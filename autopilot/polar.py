"""The yacht's speed polar as the autopilot knows it: steady boat speed against true wind.

The table (``autopilot/polar.yaml``) is generated from the simulated yacht by
``python -m tools.polar --autopilot-table autopilot/polar.yaml`` (steady speed with the best sheet,
no waves), just as ``lift_fit.yaml`` is fitted to the plant's tables: the autopilot does not import
the simulator. On a real boat, replace it with the boat's measured polar (same format).

Used for decisions that depend on what the boat can do in the present wind (docs/seamanship.md):
the speed a tack needs, the speed below which the boat is in irons, and the speed to build after
bearing away.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

#: libyaml's parser where installed (same documents, a tenth of the time per run).
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

DEFAULT_POLAR_FILE = Path(__file__).resolve().parent / "polar.yaml"
_TWO_PI = 2.0 * math.pi
_remainder = math.remainder
_bisect_right = bisect.bisect_right
#: Wind-speed resolution of the best-VMG-angle cache, m/s (the angle is searched at the wind
#: rounded to it).
_VMG_WIND_STEP = 0.05


@dataclass(frozen=True)
class SpeedPolar:
    """Steady boat speed on a grid of true wind speed and true wind angle.

    Attributes
    ----------
    wind_speeds : tuple of float
        True wind speeds, m/s, ascending.
    angles : tuple of float
        True wind angles (between the heading and the direction the wind comes FROM), rad,
        ascending in [0, pi].
    speeds : tuple of tuple of float
        ``speeds[i][j]``: boat speed at ``wind_speeds[i]`` and ``angles[j]``, m/s.
    """

    wind_speeds: tuple
    angles: tuple
    speeds: tuple

    def __post_init__(self) -> None:
        # Derived once (not fields): the grid's cell widths, the same differences speed() would
        # take each call, and the best-VMG-angle caches (rounded wind -> angle) of each side.
        object.__setattr__(self, "_wind_steps",
                           tuple(b - a for a, b in zip(self.wind_speeds, self.wind_speeds[1:])))
        object.__setattr__(self, "_angle_steps",
                           tuple(b - a for a, b in zip(self.angles, self.angles[1:])))
        object.__setattr__(self, "_vmg_upwind", {})
        object.__setattr__(self, "_vmg_downwind", {})
        object.__setattr__(self, "_vmg_pairs", {})      # rounded wind -> (upwind, downwind)
        # The grid's ends, for speed()'s inside-the-table test (read every control step).
        object.__setattr__(self, "_inside", (self.wind_speeds[0], self.wind_speeds[-1],
                                             self.angles[0], self.angles[-1]))

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "SpeedPolar":
        """Load a polar table (default: the packaged one of the simulated 12 m yacht)."""
        file_path = Path(path) if path is not None else DEFAULT_POLAR_FILE
        if not file_path.exists():
            raise FileNotFoundError(
                f"{file_path} not found: run `python -m tools.polar --autopilot-table {file_path}`")
        with open(file_path, encoding="utf-8") as handle:
            doc = yaml.load(handle, Loader=_YAML_LOADER) or {}
        try:
            polar = cls(tuple(float(x) for x in doc["wind_speeds_mps"]),
                        tuple(math.radians(float(x)) for x in doc["angles_deg"]),
                        tuple(tuple(float(x) for x in row) for row in doc["speed_mps"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{file_path}: not a polar table (wind_speeds_mps, angles_deg, "
                             f"speed_mps): {exc}") from exc
        polar.validate()
        return polar

    def validate(self) -> None:
        """Raise ``ValueError`` unless the grid is ascending and the table matches it."""
        if len(self.wind_speeds) < 1 or len(self.angles) < 2:
            raise ValueError("a polar needs at least one wind speed and two angles")
        for name, axis in (("wind speeds", self.wind_speeds), ("angles", self.angles)):
            if any(b <= a for a, b in zip(axis, axis[1:])):
                raise ValueError(f"polar {name} must ascend")
        if len(self.speeds) != len(self.wind_speeds) or any(
                len(row) != len(self.angles) for row in self.speeds):
            raise ValueError("polar table shape does not match its axes")

    def speed(self, true_wind_speed: float, true_wind_angle: float) -> float:
        """Steady boat speed, m/s, bilinear in (TWS, |TWA|).

        Below the lowest tabulated wind speed the speed scales in proportion to the wind (a
        displacement yacht in light air); above the highest it is held.
        """
        twa = abs(_remainder(true_wind_angle, _TWO_PI))
        tws = true_wind_speed if true_wind_speed > 0.0 else 0.0
        ws = self.wind_speeds
        angles = self.angles
        ws_first, ws_last, angle_first, angle_last = self._inside
        if ws_first < tws < ws_last and angle_first < twa < angle_last:
            # Inside the table (the usual case): both rows interpolated at the same column, the
            # operations of _row_speed and of the wind interpolation below, in their order.
            i = _bisect_right(ws, tws) - 1
            j = _bisect_right(angles, twa) - 1
            f = (tws - ws[i]) / self._wind_steps[i]
            g = (twa - angles[j]) / self._angle_steps[j]
            lower, upper = self.speeds[i], self.speeds[i + 1]
            return ((1.0 - f) * ((1.0 - g) * lower[j] + g * lower[j + 1])
                    + f * ((1.0 - g) * upper[j] + g * upper[j + 1]))
        if tws <= ws[0]:
            return self._row_speed(0, twa) * (tws / ws[0] if ws[0] > 0.0 else 1.0)
        if tws >= ws[-1]:
            return self._row_speed(len(ws) - 1, twa)
        i = _bisect_right(ws, tws) - 1
        f = (tws - ws[i]) / (ws[i + 1] - ws[i])
        return (1.0 - f) * self._row_speed(i, twa) + f * self._row_speed(i + 1, twa)

    def _row_speed(self, i: int, twa: float) -> float:
        angles, row = self.angles, self.speeds[i]
        if twa <= angles[0]:
            # Inside the no-go zone the table stops; the speed falls to 0 head to wind.
            return row[0] * (twa / angles[0] if angles[0] > 0.0 else 1.0)
        if twa >= angles[-1]:
            return row[-1]
        j = bisect.bisect_right(angles, twa) - 1
        f = (twa - angles[j]) / (angles[j + 1] - angles[j])
        return (1.0 - f) * row[j] + f * row[j + 1]

    def best_vmg_angle(self, true_wind_speed: float, upwind: bool = True,
                       step: float = math.radians(0.5)) -> float:
        """True wind angle of the best VMG board on a fine grid (continuous in the wind speed,
        unlike the table's 5 deg columns), rad; cached per 0.05 m/s of wind."""
        key = round(true_wind_speed / _VMG_WIND_STEP)
        cache = self._vmg_upwind if upwind else self._vmg_downwind
        best = cache.get(key)
        if best is None:
            tws = key * _VMG_WIND_STEP
            lo, hi = self.angles[0], self.angles[-1]
            best, best_vmg = (lo if upwind else hi), -math.inf
            n = int((hi - lo) / step) + 1
            for i in range(n + 1):
                twa = min(hi, lo + i * step)
                vmg = self.speed(tws, twa) * math.cos(twa) * (1.0 if upwind else -1.0)
                if vmg > best_vmg + 1e-12:
                    best, best_vmg = twa, vmg
            cache[key] = best
        return best

    def best_vmg_angles(self, true_wind_speed: float) -> tuple:
        """(upwind, downwind) :meth:`best_vmg_angle` at once, rad: one rounding of the wind and
        one cache lookup (the guidance asks for both with every new wind estimate)."""
        key = round(true_wind_speed / _VMG_WIND_STEP)
        pair = self._vmg_pairs.get(key)
        if pair is None:
            pair = self._vmg_pairs[key] = (self.best_vmg_angle(true_wind_speed, True),
                                           self.best_vmg_angle(true_wind_speed, False))
        return pair

    def best_vmg(self, true_wind_speed: float, upwind: bool = True) -> tuple:
        """The board of best velocity made good toward (upwind) or away from the wind.

        Returns
        -------
        (angle, speed, vmg) : (float, float, float)
            True wind angle of the best board, rad; boat speed there, m/s; VMG, m/s (>= 0).
        """
        best = (self.angles[0], 0.0, 0.0)
        for twa in self.angles:
            speed = self.speed(true_wind_speed, twa)
            vmg = speed * math.cos(twa) * (1.0 if upwind else -1.0)
            if vmg > best[2]:
                best = (twa, speed, vmg)
        return best

    def leg_time(self, length: float, leg_angle_off_wind: float, true_wind_speed: float) -> float:
        """Time a leg takes at polar speed, s: straight where the polar's VMG on the leg is the
        best the boat can do, else on the best boards (VMG toward the leg's end).

        Parameters
        ----------
        length : float
            Leg length, m.
        leg_angle_off_wind : float
            Angle between the leg's course and the direction the wind comes FROM, rad.
        true_wind_speed : float
            m/s.
        """
        off = abs(math.remainder(leg_angle_off_wind, 2.0 * math.pi))
        # Velocities on every tabulated board, as (along the leg, across it); a leg sailed on two
        # boards, one either side of it, makes good the mix of the two whose cross-track
        # components cancel (the convex hull of the polar). The leg itself is one of the boards
        # when it is sailable.
        left, right = [], []
        for twa in self.angles + (off,):
            speed = self.speed(true_wind_speed, twa)
            for side in (-1.0, 1.0):
                angle = side * twa - off          # board heading relative to the leg
                along, across = speed * math.cos(angle), speed * math.sin(angle)
                (left if across > 1e-9 else right if across < -1e-9 else right).append(
                    (along, across))
        best = max((a for a, c in left + right if abs(c) <= 1e-9), default=0.0)
        for along_a, across_a in left:
            for along_b, across_b in right:
                if across_b >= 0.0:
                    continue
                w = -across_b / (across_a - across_b)
                made_good = w * along_a + (1.0 - w) * along_b
                if made_good > best:
                    best = made_good
        return length / best if best > 0.0 else math.inf
