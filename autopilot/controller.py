"""Robust fuzzy DSC speed regulator and heading controller (paper Eqs. 8-13, 29-42).

Zhang, Li, Liu, Zhang, "A robust fuzzy speed regulator for unmanned sailboat robot via the
composite ILOS guidance", Nonlinear Dynamics. Equation numbers "(n)" are the paper's; "note n" is
``docs/paper-notes.md``. The control law, per step (``PaperController.step``):

0. measurement conditioning: low-pass filters on the apparent wind angle and the surge speed
   (not in the paper; a seaway moves the masthead vane by several degrees at the wave period);
1. apparent wind in the model convention alpha_aw = -(anemometer angle) and the saturated angle
   beta_ws of (31) (note 4). (31) exists to keep g_u of (30) > 0 (Remark 4); here lambda_gu is
   adapted from the constant lambda(0) = 1/g_u at a nominal operating point, so g_u is never
   evaluated online and beta_ws is only logged;
2. virtual controls (32) with psi_rsat of (35): alpha_u (surge), alpha_r (yaw rate), bounded
   (note 10 and below);
3. DSC first-order filters (33), discretised exactly for a piecewise-constant input (note 8);
4. robust fuzzy damping functions phi_u, phi_r (39) from the fuzzy basis (8)-(12)
   (``autopilot.fuzzy``);
5. control laws (41) in the mass-carrying form of (40) (note 8), lift demands u_ds, u_dr;
6. inverse of the refitted lift model (6) (note 6): sail attack angle and boom angle -> sheet,
   rudder angle (note 5);
7. adaptive laws (42) for lambda_gu ~ 1/g_u and lambda_gr ~ 1/g_r, integrated exactly for a
   piecewise-constant forcing, with projection and no wind-up on saturation (note 13).

Decisions where the printed paper cannot be taken literally (each also marked where it is coded):

* Speed regime (note 7). With u_d = u_d0 in (21), (32) gives alpha_u = u - v cos(phi) tan(psi -
  psi_r): the surge error carries no set-speed term and the commanded lift collapses. Default
  regime ``"max_drive"``: alpha_u is built from the set speed u_d* instead of u_d, and the sail
  can only be eased from the maximum-drive trim (a table of the attack angle of maximum drive
  along x against |apparent wind angle|, computed from the plant's sail table by
  ``tools.fit_lift``). Well below the set speed (an along-track deficit of ``drive_deficit_full``,
  blended in from half of it) the demand is raised to maximum drive, the sail sits there and
  neither the adaptive law nor the set-speed integral grows.
  Above the set speed x_e grows (the boat runs ahead of the virtual target, which moves at u_d*),
  alpha_u drops below u_d* and the regulator eases the sail. A small set-speed integral of
  u_d* - U cos(psi - psi_r + beta_s) (the along-track speed deficit, (21) without k_x x_e)
  removes the steady deficit of the proportional law (see ``PaperController.step``).
  ``"paper_literal"``: alpha_u from the guidance's u_d of (21) and the sail inverse bounded only
  by the physical range, as printed; the boat then slows down (shown in tests/test_controller.py
  and docs/controller.md).
* Masses (note 8). (41) drops the masses that (40) carries. The law is implemented in the form
  (40) requires: alpha_N = m_u (k_2 u_e + beta_u_dot + k_un phi_u^2 u_e / 4) - x_e cos(psi -
  psi_r), in N, and alpha_M likewise with m_r, in N m; lambda_gu and lambda_gr then estimate
  1/g_u (1/N) and 1/g_r (1/(N m)) as the paper defines them. The gains k_2, k_3, k_un, k_rn are
  per unit mass (1/s). The adaptive laws are integrated in the mass-normalised variables
  lambda' = m lambda (exactly the printed (42) with alpha' = alpha / m), so Gamma and sigma have
  the paper's meaning and the leakage rate Gamma sigma (1/s) is the paper's.
* Sail inverse (note 6). C_SL is the three-piece fit of the plant's table (``lift_fit.yaml``),
  mirrored for the other tack (the controller works with |alpha_aw| and the tack's sign); the
  inverse uses the rising (pre-stall) branch only; the attack angle is limited to [0, |alpha_aw|]
  (a sail cannot push against the wind) and the boom to the sheet's range. The boom angle uses
  the measured apparent wind angle, not the saturated beta_ws of (31): the boom physically sits
  at sat(alpha_aw, +-sheet), so only the measured angle gives the intended attack angle; (31)
  serves its stated purpose, g_u > 0 (Remark 4), in the nominal gain.
* Rudder (note 5). u_dr is the demanded coefficient of the positive (starboard) yaw moment,
  -C_RL = eps1 sin(eps2 delta_r) with the plant's M_zr = -F_yr |x_r|; the printed inverse
  delta_r = arcsin(u_dr / eps1) / eps2 of (41) is then exact: the slips of (4) and (41) cancel.
  Verified against the plant in tests/test_controller.py. |u_dr| <= eps1 and |delta_r| <=
  rudder_max.
* Surface errors u_e = beta_u - u, r_e = beta_r - r against the filtered virtual controls, as
  (36) implies (the text of Step 1 writes alpha - u; the two agree as tau -> 0).
* Bounds not in the paper: alpha_u in [0, u_d* + alpha_u_margin] (note 10), alpha_r in
  [-yaw_rate_max, yaw_rate_max] (set above the yacht's turn rate, so that the rudder limit, not
  the bound, sets the turn rate, while a 90 deg step of psi_d cannot ask for an absurd rate),
  1/cos(phi) with |phi| <= heel_limit (Remark 5).
* Gains: see ``autopilot/gains.yaml`` and ``docs/controller.md`` (note 8).
* Shared parameters: k_x of (21)/(32) and the cones theta_max, vartheta_max of (31) are the
  guidance's (``GuidanceParams``: ILOS_KX, SAIL_NOGO_DEG, SAIL_DEADRUN_DEG), passed to the
  constructor; the controller has no copy of its own that could disagree.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

#: libyaml's parser where installed (same documents, a tenth of the time per run).
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

from autopilot.fuzzy import ENVELOPE_LOWER, ENVELOPE_UPPER, FuzzyBasis, FuzzyBasisParams
# Eq. (31) as intended (note 4) and psi_rsat of Eq. (35), shared with the guidance.
from autopilot.guidance import (GuidanceParams, saturate_apparent_wind_angle,
                                saturated_heading_error)
from autopilot.types import ControlOutput, GuidanceOutput, NavState

PACKAGE_DIR = Path(__file__).resolve().parent
DEFAULT_GAINS_FILE = PACKAGE_DIR / "gains.yaml"
"""Controller gains with their reasons (sections ``paper`` and ``baseline``)."""
DEFAULT_LIFT_FIT_FILE = PACKAGE_DIR / "lift_fit.yaml"
"""Lift fits and maximum-drive trim, generated by ``python -m tools.fit_lift``."""

SPEED_REGIMES = ("max_drive", "paper_literal")
"""Speed regimes of the paper controller (note 7), see the module docstring."""

_PI = math.pi
_HALF_PI = 0.5 * math.pi
# Eq. (30) online: reference points of sail_gain_nominal / rudder_gain_nominal, and the least
# apparent wind and boat speed used in it (below them the nominal gain is held: 1/g would blow up
# in a calm or at rest, where no sheet or rudder angle can produce force anyway).
_GAIN_REF_AWS = 9.0        # m/s, U_aw of sail_gain_nominal
_GAIN_REF_SPEED = 4.0      # m/s, U_ar of rudder_gain_nominal
_GAIN_MIN_AWS = 2.0        # m/s
_GAIN_MIN_SPEED = 1.0      # m/s
_TWO_PI = 2.0 * math.pi


def dsc_filter_step(beta: float, alpha: float, dt: float, tau: float) -> tuple:
    """One exact step of the DSC filter (33), tau beta_dot + beta = alpha (note 8).

    For alpha held constant over [t, t + dt] the solution is
    beta(t + dt) = alpha + (beta(t) - alpha) exp(-dt / tau), for any dt / tau (no explicit Euler,
    stable for tau < dt). The derivative returned is the mean of the exact beta_dot over the step,
    (beta(t + dt) - beta(t)) / dt: it tends to (alpha - beta)/tau as dt/tau -> 0 and to the
    backward difference of alpha as dt/tau -> infinity.

    Parameters
    ----------
    beta : float
        Filter state at t.
    alpha : float
        Virtual control held over the step.
    dt, tau : float
        Step and time constant, s (> 0).

    Returns
    -------
    (beta_next, beta_dot) : (float, float)
        Filter state at t + dt, and the mean slope over the step (unit of alpha per s).
    """
    beta_next = alpha + (beta - alpha) * math.exp(-dt / tau)
    return beta_next, (beta_next - beta) / dt


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LiftFit:
    """The refitted lift model (6) and the maximum-drive sail trim (notes 6 and 7).

    Produced by ``python -m tools.fit_lift`` from the plant's own tables and stored in
    ``autopilot/lift_fit.yaml`` (the autopilot does not import ``sitl``).

    Attributes
    ----------
    sail_breakpoints : tuple of 4 float
        Attack angles bounding the three linear pieces of C_SL, rad, ascending from 0.
    sail_slopes, sail_intercepts : tuple of 3 float
        a_i (1/rad) and b_i (-) of C_SL(alpha_s) = a_i alpha_s + b_i for alpha_s >= 0.
    rudder_eps1, rudder_eps2 : float
        eps1 (-) and eps2 (-) of C_RL(delta_r) = eps1 sin(-eps2 delta_r).
    max_drive_awa : tuple of float
        Uniform grid of |apparent wind angle|, rad, from 0 to pi.
    max_drive_attack : tuple of float
        Attack angle alpha_s of maximum drive along x at each grid angle, rad.
    """

    sail_breakpoints: tuple
    sail_slopes: tuple
    sail_intercepts: tuple
    rudder_eps1: float
    rudder_eps2: float
    max_drive_awa: tuple
    max_drive_attack: tuple

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "LiftFit":
        """Load ``lift_fit.yaml`` (default: the packaged one, fitted to sitl/boats/xj12.yaml)."""
        file_path = Path(path) if path is not None else DEFAULT_LIFT_FIT_FILE
        if not file_path.exists():
            raise FileNotFoundError(f"{file_path} not found: run `python -m tools.fit_lift`")
        with open(file_path, encoding="utf-8") as handle:
            document = yaml.load(handle, Loader=_YAML_LOADER)
        sail, rudder, drive = document["sail"], document["rudder"], document["max_drive"]
        fit = cls(
            sail_breakpoints=tuple(math.radians(float(x)) for x in sail["breakpoints_deg"]),
            sail_slopes=tuple(float(x) for x in sail["a"]),
            sail_intercepts=tuple(float(x) for x in sail["b"]),
            rudder_eps1=float(rudder["eps1"]),
            rudder_eps2=float(rudder["eps2"]),
            max_drive_awa=tuple(math.radians(float(x)) for x in drive["awa_deg"]),
            max_drive_attack=tuple(math.radians(float(x)) for x in drive["attack_deg"]),
        )
        fit.validate()
        return fit

    def validate(self) -> None:
        """Raise ``ValueError`` if the fit cannot be inverted as the controller needs."""
        if len(self.sail_breakpoints) != 4 or len(self.sail_slopes) != 3 \
                or len(self.sail_intercepts) != 3:
            raise ValueError("the sail fit needs 4 breakpoints and 3 (a_i, b_i) pieces")
        if any(b <= a for a, b in zip(self.sail_breakpoints, self.sail_breakpoints[1:])):
            raise ValueError("sail breakpoints must increase")
        if self.sail_slopes[0] <= 0.0:
            raise ValueError("the first sail piece must rise (pre-stall branch)")
        if not (self.rudder_eps1 > 0.0 and self.rudder_eps2 > 0.0):
            raise ValueError("eps1 and eps2 must be positive")
        n = len(self.max_drive_awa)
        if n < 2 or len(self.max_drive_attack) != n:
            raise ValueError("the maximum-drive table needs matching awa and attack columns")
        if abs(self.max_drive_awa[0]) > 1e-9 or abs(self.max_drive_awa[-1] - _PI) > 1e-6:
            raise ValueError("the maximum-drive table must span |awa| = 0..180 deg")
        step = self.max_drive_awa[1] - self.max_drive_awa[0]
        if any(abs((b - a) - step) > 1e-6 for a, b in zip(self.max_drive_awa, self.max_drive_awa[1:])):
            raise ValueError("the maximum-drive table must be on a uniform grid")

    def sail_lift(self, attack: float) -> float:
        """Fitted C_SL(alpha_s) of Eq. (6), mirrored for alpha_s < 0 (odd), rad -> -."""
        magnitude = abs(attack)
        bp, a, b = self.sail_breakpoints, self.sail_slopes, self.sail_intercepts
        piece = 0 if magnitude <= bp[1] else (1 if magnitude <= bp[2] else 2)
        value = a[piece] * magnitude + b[piece]
        return -value if attack < 0.0 else value


def _packaged_lift_fit() -> LiftFit:
    return LiftFit.from_yaml()


def _deg(x: float) -> float:
    return math.radians(x)


@dataclass(frozen=True)
class PaperControllerParams:
    """Parameters of :class:`PaperController`. SI units inside, angles in rad.

    Every field: unit, range, default and reason. "(52)" = the paper's value. The gains finally
    used and their reasons are also recorded in ``autopilot/gains.yaml`` (which must agree with
    these defaults) and ``docs/controller.md``. :data:`PAPER_PARAMETERS` gives each tunable's
    MAVLink parameter name, protocol unit and bounds (checked by ``validate``).
    """

    # --- speed regime (note 7)
    speed_regime: str = "max_drive"   # "max_drive" | "paper_literal", see module docstring
    # --- virtual controls (32), (35)
    k_r: float = 1.0                  # 1/s, [0.01, 5]; heading gain of (32). Tuned (52: 0.6)
    ell: float = _deg(10.0)           # rad, [1, 80] deg; margin of psi_rsat (35). Paper: not given
    alpha_u_margin: float = 1.0       # m/s, [0, 10]; alpha_u <= u_d* + margin (note 10)
    speed_integral_gain: float = 0.1  # 1/s, [0, 5]; k_iu of the set-speed integral (note 7)
    speed_integral_max: float = 1.0   # m/s, [0, 5]; bound on k_iu * integral (note 7)
    drive_deficit_full: float = 2.0   # m/s, [0, 5]; speed deficit at which the sail is at max
    #                                   drive (blended in from half of it; 0 = off), note 7
    yaw_rate_max: float = _deg(20.0)  # rad/s, [0.5, 60] deg/s; |alpha_r| bound, above the yacht's turn rate
    heel_limit: float = _deg(60.0)    # rad, [10, 85] deg; |phi| used in 1/cos(phi) (Remark 5)
    # --- DSC filters (33)
    tau_u: float = 2.0                # s, [0.01, 10]; surge filter. (52): 0.02, see gains.yaml
    tau_r: float = 1.0                # s, [0.01, 10]; yaw-rate filter. (52): 0.02, see gains.yaml
    # --- control laws (41), per unit mass (note 8)
    k_2: float = 0.05                 # 1/s, [0.001, 20]; surge error gain. Tuned (52: 0.5)
    k_3: float = 2.0                  # 1/s, [0.001, 20]; yaw-rate error gain. Tuned (52: 0.7)
    k_un: float = 0.1                 # 1/s, [0, 20]; surge robust damping gain. Tuned (52: 0.2)
    k_rn: float = 0.05                # 1/s, [0, 20]; yaw robust damping gain. Tuned (52: 0.3)
    along_track_weight: float = 1.0   # N/m, [0, 1e6]; weight of -x_e cos(psi - psi_r) in alpha_N
    heading_weight: float = 1.0       # N m/rad, [0, 1e7]; weight of -psi_e cos(phi) in alpha_M
    mass_surge: float = 26870.0       # kg, [100, 1e7]; m_u = m + a11 of the X&J yacht
    inertia_yaw: float = 126410.0     # kg m^2, [100, 1e8]; m_r = I_zz + a66 of the X&J yacht
    # --- adaptive laws (42), mass-normalised (see module docstring)
    sail_gain_nominal: float = 8262.0     # N, [1, 1e7]; g_u (30) at U_aw = 9 m/s, beta_ws = 90 deg
    rudder_gain_nominal: float = 78670.8  # N m, [1, 1e8]; g_r (30) at U_ar = 4 m/s; lambda(0) = 1/g
    gain_filter_tau: float = 10.0     # s, [0, 120]; low-pass of the online g_u, g_r of (30)
    online_gains: bool = True         # research switch: Eq. (30) online from the measured
    #                                   apparent wind (31) and boat speed (False: the constants)
    gamma_u: float = 1.02             # -, [0, 100]; Gamma_gu, (52)
    gamma_r: float = 1.03             # -, [0, 100]; Gamma_gr, (52)
    sigma_u: float = 0.3              # -, [0, 100]; sigma_u. (52): 0.05, see gains.yaml
    sigma_r: float = 0.03             # -, [0, 100]; sigma_r, (52)
    lambda_min_ratio: float = 0.25    # -, [0.001, 1]; projection: lambda >= ratio * lambda(0)
    lambda_max_ratio: float = 4.0     # -, [1, 1000]; projection: lambda <= ratio * lambda(0)
    # --- actuators
    rudder_max: float = _deg(35.0)    # rad, [1, 90] deg; rudder end stop (sitl rudder servo)
    sheet_max: float = _deg(90.0)     # rad, [1, 90] deg; largest sheet (sitl sail servo)
    lift_blend: float = 0.15          # -, [0, 1]; C_L width of the blend to max drive (note 7)
    # --- heel limit (not in the paper; the limit itself is SAIL_HEEL_MAX, shared)
    heel_p: float = 8.0               # 1/rad, [0, 20]; attack fraction cut per rad over the limit
    heel_i: float = 3.0               # 1/(rad s), [0, 20]; its integral rate
    heel_filter_tau: float = 2.0      # s, [0, 30]; low-pass of the heel the limit acts on
    # --- measurement conditioning (not in the paper; exact first-order low-pass filters)
    awa_filter_tau: float = 0.0       # s, [0, 30]; apparent wind angle for the sail (0 = none)
    surge_filter_tau: float = 0.5     # s, [0, 30]; surge speed in u_e (0 = none)
    yaw_rate_filter_tau: float = 0.0  # s, [0, 10]; yaw rate in r_e (0 = none)
    # --- fuzzy basis (8)-(12), note 14
    fuzzy_width_spacings: float = 0.3  # rule spacings, [0.25, 10]; Gaussian width z_i
    fuzzy_enabled: bool = True        # research switch: False sets ||theta|| = 0 in (39)
    fuzzy_layout: str = "envelope"    # research switch: "envelope" (rules spread through the
    #                                   sailing envelope) or "diagonal" (the first version)
    # --- lift fits (6) and maximum-drive trim, from tools.fit_lift
    lift: LiftFit = field(default_factory=_packaged_lift_fit)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | None) -> "PaperControllerParams":
        """Build from ``{field: value}``; keys ending ``_deg`` are converted to rad.

        Angles may be given as ``<field>_deg`` in degrees (e.g. ``ell_deg: 10``), or in rad under
        the field's own name. ``lift_fit_file`` (path) loads another ``lift_fit.yaml``. Unknown
        keys raise ``ValueError``; missing keys keep their defaults.
        """
        return _build(cls, values or {})

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "PaperControllerParams":
        """Load the ``paper`` section of a gains file (default ``autopilot/gains.yaml``)."""
        return cls.from_dict(_load_section(path, "paper"))

    @property
    def lambda_gu0(self) -> float:
        """lambda_gu(0) = 1/g_u at the nominal operating point, 1/N (note 8)."""
        return 1.0 / self.sail_gain_nominal

    @property
    def lambda_gr0(self) -> float:
        """lambda_gr(0) = 1/g_r at the nominal operating point, 1/(N m) (note 8)."""
        return 1.0 / self.rudder_gain_nominal

    def validate(self) -> None:
        """Raise ``ValueError`` when a value is outside its documented range."""
        _check_ranges(self, PAPER_PARAMETERS)
        if self.fuzzy_layout not in ("envelope", "diagonal"):
            raise ValueError(f"fuzzy_layout must be 'envelope' or 'diagonal', got "
                             f"{self.fuzzy_layout!r}")
        if self.speed_regime not in SPEED_REGIMES:
            raise ValueError(f"speed_regime must be one of {SPEED_REGIMES}, got {self.speed_regime!r}")
        self.lift.validate()


# MAVLink parameter-protocol view of the tunables (names <= 16 characters, ArduPilot style):
# (name, field, protocol unit, scale = field value per protocol value, minimum, maximum), bounds in
# the protocol unit. ``validate`` checks every field against these bounds; ``speed_regime`` is an
# enumeration (0 = max_drive, 1 = paper_literal).
_D = math.pi / 180.0
PAPER_PARAMETERS: tuple = (
    ("FDSC_SPD_MODE", "speed_regime", "enum", 1.0, 0.0, 1.0),
    ("FDSC_KR", "k_r", "1/s", 1.0, 0.01, 5.0),
    ("FDSC_ELL_DEG", "ell", "deg", _D, 1.0, 80.0),
    ("FDSC_AU_MARGIN", "alpha_u_margin", "m/s", 1.0, 0.0, 10.0),
    ("FDSC_KIU", "speed_integral_gain", "1/s", 1.0, 0.0, 5.0),
    ("FDSC_IU_MAX", "speed_integral_max", "m/s", 1.0, 0.0, 5.0),
    ("FDSC_DEFICIT", "drive_deficit_full", "m/s", 1.0, 0.0, 5.0),
    ("FDSC_RATE_MAX", "yaw_rate_max", "deg/s", _D, 0.5, 60.0),
    ("FDSC_HEEL_LIM", "heel_limit", "deg", _D, 10.0, 85.0),
    ("FDSC_TAU_U", "tau_u", "s", 1.0, 0.01, 10.0),
    ("FDSC_TAU_R", "tau_r", "s", 1.0, 0.01, 10.0),
    ("FDSC_K2", "k_2", "1/s", 1.0, 0.001, 20.0),
    ("FDSC_K3", "k_3", "1/s", 1.0, 0.001, 20.0),
    ("FDSC_KUN", "k_un", "1/s", 1.0, 0.0, 20.0),
    ("FDSC_KRN", "k_rn", "1/s", 1.0, 0.0, 20.0),
    ("FDSC_XE_W", "along_track_weight", "N/m", 1.0, 0.0, 1e6),
    ("FDSC_PSIE_W", "heading_weight", "N m/rad", 1.0, 0.0, 1e7),
    ("FDSC_MASS_U", "mass_surge", "kg", 1.0, 100.0, 1e7),
    ("FDSC_MASS_R", "inertia_yaw", "kg m^2", 1.0, 100.0, 1e8),
    ("FDSC_GU0", "sail_gain_nominal", "N", 1.0, 1.0, 1e7),
    ("FDSC_GR0", "rudder_gain_nominal", "N m", 1.0, 1.0, 1e8),
    ("FDSC_GAM_U", "gamma_u", "-", 1.0, 0.0, 100.0),
    ("FDSC_GAM_R", "gamma_r", "-", 1.0, 0.0, 100.0),
    ("FDSC_SIG_U", "sigma_u", "-", 1.0, 0.0, 100.0),
    ("FDSC_SIG_R", "sigma_r", "-", 1.0, 0.0, 100.0),
    ("FDSC_LAM_MIN", "lambda_min_ratio", "-", 1.0, 0.001, 1.0),
    ("FDSC_LAM_MAX", "lambda_max_ratio", "-", 1.0, 1.0, 1000.0),
    ("FDSC_RUD_MAX", "rudder_max", "deg", _D, 1.0, 90.0),
    ("FDSC_SHEET_MAX", "sheet_max", "deg", _D, 1.0, 90.0),
    ("FDSC_LIFT_BLND", "lift_blend", "-", 1.0, 0.0, 1.0),
    ("FDSC_G_TAU", "gain_filter_tau", "s", 1.0, 0.0, 120.0),
    ("FDSC_HEEL_P", "heel_p", "1/rad", 1.0, 0.0, 20.0),
    ("FDSC_HEEL_I", "heel_i", "1/(rad s)", 1.0, 0.0, 20.0),
    ("FDSC_HEEL_TAU", "heel_filter_tau", "s", 1.0, 0.0, 30.0),
    ("FDSC_FZ_WIDTH", "fuzzy_width_spacings", "spacings", 1.0, 0.25, 10.0),
    ("FDSC_AWA_TAU", "awa_filter_tau", "s", 1.0, 0.0, 30.0),
    ("FDSC_U_TAU", "surge_filter_tau", "s", 1.0, 0.0, 30.0),
    ("FDSC_R_TAU", "yaw_rate_filter_tau", "s", 1.0, 0.0, 10.0),
)
#: Fields that choose a variant of the method for studies (ablations), set in gains files and
#: scenarios, not exposed to the ground station as vehicle parameters.
RESEARCH_SWITCHES = ("fuzzy_enabled", "fuzzy_layout", "online_gains")
PAPER_PARAMETER_NAMES: dict = {row[0]: (row[1], row[3]) for row in PAPER_PARAMETERS}
"""name -> (field, scale): field value = protocol value * scale."""


def _check_ranges(params, table) -> None:
    """Check every numeric field named in ``table`` against its protocol bounds."""
    for name, field_name, unit, scale, low, high in table:
        value = getattr(params, field_name)
        if unit == "enum" or isinstance(value, bool):
            continue
        if isinstance(value, str) or not math.isfinite(value):
            raise ValueError(f"{field_name} ({name}) must be a finite number, got {value!r}")
        shown = value / scale
        tolerance = 1e-9 * max(1.0, abs(high))
        if not (low - tolerance <= shown <= high + tolerance):
            raise ValueError(f"{field_name} ({name}) = {shown:g} {unit} is outside "
                             f"[{low:g}, {high:g}]")


def parameter_table(params, table) -> list:
    """Rows for a parameter registry: name, field, unit, default (protocol unit), min, max, integer.

    Parameters
    ----------
    params : PaperControllerParams or BaselineControllerParams
        Whose values are the defaults.
    table : tuple
        :data:`PAPER_PARAMETERS` or ``autopilot.baseline.BASELINE_PARAMETERS``.
    """
    rows = []
    for name, field_name, unit, scale, low, high in table:
        value = getattr(params, field_name)
        if field_name == "speed_regime":
            default, integer = float(SPEED_REGIMES.index(value)), True
        elif isinstance(value, bool):
            default, integer = float(value), True
        else:
            default, integer = value / scale, False
        rows.append({"name": name, "field": field_name, "unit": unit, "default": default,
                     "min": low, "max": high, "integer": integer, "scale": scale})
    return rows


def _load_section(path: str | Path | None, section: str) -> dict:
    """Read one section of a gains YAML file; each entry is ``{value: ..., unit, reason}`` or a
    plain value."""
    file_path = Path(path) if path is not None else DEFAULT_GAINS_FILE
    with open(file_path, encoding="utf-8") as handle:
        document = yaml.load(handle, Loader=_YAML_LOADER) or {}
    if section not in document:
        raise ValueError(f"{file_path}: no '{section}' section")
    raw = document[section] or {}
    values = {}
    for key, entry in raw.items():
        values[key] = entry["value"] if isinstance(entry, dict) and "value" in entry else entry
    return values


def _build(cls, values: Mapping[str, Any]):
    """Shared ``from_dict``: ``_deg`` keys to rad, unknown keys rejected, then ``validate``."""
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key == "lift_fit_file" and "lift" in names:
            kwargs["lift"] = LiftFit.from_yaml(value)
            continue
        if key.endswith("_deg") and key[:-4] in names:
            kwargs[key[:-4]] = math.radians(float(value))
            continue
        if key not in names:
            raise ValueError(f"unknown {cls.__name__} key {key!r}; valid: {sorted(names)}")
        if names[key].type in ("float", float) and isinstance(value, int) \
                and not isinstance(value, bool):
            value = float(value)
        kwargs[key] = value
    params = cls(**kwargs)
    params.validate()
    return params


# ------------------------------------------------------------------------------------------------
class PaperController:
    """Robust fuzzy DSC speed regulator and heading controller of the paper.

    Parameters
    ----------
    params : PaperControllerParams, optional
        Gains and fits; default ``PaperControllerParams()`` (= ``autopilot/gains.yaml``).
    guidance_params : autopilot.guidance.GuidanceParams, optional
        The guidance's parameters, the one source of k_x (``along_track_gain``, Eqs. 21, 32),
        theta_max (``no_go_angle``) and vartheta_max (``dead_run_angle``, both Eq. 31); default
        ``GuidanceParams()``. Pass the instance the guidance law uses.

    Notes
    -----
    ``step`` returns the rudder command (rad, + turns to starboard), the sheet command (rad, the
    maximum boom angle the plant takes) and the intended boom angle delta_s (rad, + = boom to
    starboard). Sheet mapping: sheet = |delta_s| clipped to [0, sheet_max]; the boom then sits at
    sat(alpha_aw, +-sheet) (X&J eq. 30). When |alpha_aw| is smaller than the sheet, the boom swings
    out to the wind, the sail luffs (attack angle 0) and drive is lost: that is how easing works.
    """

    #: Note 12 (metrics of Eq. 53): MAS is taken about the set speed for a controller that
    #: regulates speed (this one, in both regimes), about the run's mean speed otherwise.
    REGULATES_SPEED = True

    def __init__(self, params: PaperControllerParams | None = None,
                 guidance_params: GuidanceParams | None = None):
        self.params = params or PaperControllerParams()
        self.params.validate()
        p = self.params
        # One parameter each, owned by the guidance (GuidanceParams): k_x of (21)/(32)
        # (ILOS_KX), theta_max and vartheta_max of (31) (SAIL_NOGO_DEG, SAIL_DEADRUN_DEG). The
        # core passes the guidance's own instance; without it the guidance defaults apply.
        shared = guidance_params if guidance_params is not None else GuidanceParams()
        self.guidance_params = shared
        self._k_x = shared.along_track_gain
        self._theta_max = shared.no_go_angle
        self._vartheta_max = shared.dead_run_angle
        self._heel_max = shared.heel_max                     # SAIL_HEEL_MAX, both controllers
        if p.fuzzy_layout == "envelope":
            # The rules spread through the yacht's sailing envelope (the paper's box,
            # u in [-5, 15] m/s etc., is 3-5 times wider than anything this yacht does, and along
            # its diagonal ||theta|| was a constant 0.531 over every campaign).
            basis_params = FuzzyBasisParams(lower=ENVELOPE_LOWER, upper=ENVELOPE_UPPER,
                                            width_in_spacings=p.fuzzy_width_spacings,
                                            layout="envelope")
        else:
            basis_params = FuzzyBasisParams(width_in_spacings=p.fuzzy_width_spacings)
        self.basis = FuzzyBasis(basis_params)
        lift = p.lift
        # Pre-stall branch of the fit (6): the rising pieces from alpha_s = 0 up to the peak.
        rising = []
        for i in range(3):
            if lift.sail_slopes[i] > 0.0:
                rising.append((lift.sail_breakpoints[i], lift.sail_breakpoints[i + 1],
                               lift.sail_slopes[i], lift.sail_intercepts[i]))
            else:
                break
        self._rising = tuple(rising)
        self._peak_attack = rising[-1][1]
        self._peak_lift = rising[-1][2] * rising[-1][1] + rising[-1][3]
        self._zero_lift = rising[0][3]   # C_SL(0+)
        knee_lift = max(self._zero_lift, self._peak_lift - p.lift_blend)
        self._knee_lift = knee_lift
        self._knee_attack = self._invert_rising(knee_lift)
        self._drive_step = lift.max_drive_awa[1] - lift.max_drive_awa[0]
        self._drive_attack = lift.max_drive_attack
        self._drive_last = len(lift.max_drive_attack) - 1
        self._literal = p.speed_regime == "paper_literal"
        self.reset()

    # -------------------------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget the filters and restart the adaptive parameters from lambda(0)."""
        p = self.params
        self.lambda_gu = p.lambda_gu0      # 1/N, estimate of 1/g_u
        self.lambda_gr = p.lambda_gr0      # 1/(N m), estimate of 1/g_r
        self.gain_ratio_u = 1.0            # lambda_gu / (1/g_u nominal of (30)), adapted by (42)
        self.gain_ratio_r = 1.0            # lambda_gr / (1/g_r nominal of (30))
        self.nominal_gu = p.sail_gain_nominal     # g_u of (30) this step, N
        self.nominal_gr = p.rudder_gain_nominal   # g_r of (30) this step, N m
        self.beta_u = None                 # DSC filter states (33), m/s and rad/s
        self.beta_r = None
        self._last_side = 1.0              # tack of the last valid apparent wind (+ = from port)
        self.awa_cos = None                # filtered unit vector of alpha_aw (conditioning)
        self.awa_sin = 0.0
        self.surge_filtered = None         # m/s
        self.yaw_rate_filtered = None      # rad/s
        self.speed_integral = 0.0          # k_iu * int (u_d* - U cos(.)) dt, m/s (note 7)
        self._speed_deficit = 0.0          # u_d* - U cos(psi - psi_r + beta_s), m/s (note 7)
        self._sail_at_max_drive = False    # last step's sail saturation (for the integral)
        self._heel_integral = 0.0          # I part of the heel limit, fraction of attack
        self._heel_filtered = None         # low-passed heel for the limit, rad
        self._sail_luffing = False
        self._last_output = ControlOutput(0.0, 0.0, 0.0, {})

    # ------------------------------------------------------------------------------ helpers
    def _invert_rising(self, lift: float) -> float:
        """Attack angle on the pre-stall branch of C_SL for a lift demand, rad (clipped)."""
        if lift <= self._zero_lift:
            return 0.0
        for lo, hi, a, b in self._rising:
            if lift <= a * hi + b:
                attack = (lift - b) / a
                return lo if attack < lo else attack
        return self._peak_attack

    def max_drive_attack(self, abs_awa: float) -> float:
        """Attack angle of maximum drive at |apparent wind angle| ``abs_awa`` (rad), rad."""
        position = abs_awa / self._drive_step
        index = int(position)
        if index >= self._drive_last:
            return self._drive_attack[self._drive_last]
        if index < 0:
            return self._drive_attack[0]
        fraction = position - index
        a0 = self._drive_attack[index]
        return a0 + fraction * (self._drive_attack[index + 1] - a0)

    def sail_attack_command(self, lift_demand: float, abs_awa: float) -> tuple:
        """Attack angle for a lift demand, with the speed regime's bounds (note 7).

        Returns
        -------
        (attack, saturated_high, saturated_low) : (float, bool, bool)
            Commanded attack angle alpha_s >= 0 (rad); whether the demand exceeded what the sail can
            give (maximum drive, or the fit's peak in ``paper_literal``); whether it was below zero
            lift (sail luffing, can do no less).
        """
        if self._literal:
            # (41) as printed on the pre-stall branch, bounded by the physical range only.
            attack = self._invert_rising(lift_demand)
            high = lift_demand >= self._peak_lift
            if attack > abs_awa:
                attack = abs_awa
                high = True
            return attack, high, lift_demand <= self._zero_lift
        limit = self.max_drive_attack(abs_awa)
        if lift_demand <= self._knee_lift:
            attack = self._invert_rising(lift_demand)
        else:
            # Continuous, monotone blend from the pre-stall branch to the maximum-drive attack
            # angle (which downwind lies beyond the lift peak, on the drag branch).
            top = limit if limit > self._knee_attack else self._knee_attack
            span = self._peak_lift - self._knee_lift
            fraction = 1.0 if span <= 0.0 else min(1.0, (lift_demand - self._knee_lift) / span)
            attack = self._knee_attack + fraction * (top - self._knee_attack)
        high = lift_demand >= self._peak_lift
        if attack >= limit:
            attack = limit
            high = True
        if attack > abs_awa:
            # Sheeted hard in (boom on the centreline, |awa| below the maximum-drive attack
            # angle): the sail can give no more either, so this is saturation too (the
            # set-speed integral and (42) must not wind up on it).
            attack = abs_awa
            high = True
        return attack, high, lift_demand <= self._zero_lift

    # --------------------------------------------------------------------------------- step
    def step(self, nav: NavState, guidance: GuidanceOutput, dt: float) -> ControlOutput:
        """One control period: virtual controls, DSC filters, control and adaptive laws.

        Parameters
        ----------
        nav : NavState
            Navigation estimate (SI, rad).
        guidance : GuidanceOutput
            psi_d, its rate, x_e, psi_r, u_d of (21) and u_d*.
        dt : float
            Control period, s (> 0; values <= 0 are treated as 1 ms).

        Returns
        -------
        ControlOutput
            Rudder (rad), sheet (rad), intended boom angle (rad) and the internal signals.
        """
        p = self.params
        u = nav.surge
        v = nav.sway
        roll_rate = nav.roll_rate
        r = nav.yaw_rate
        phi = nav.heel
        psi = nav.heading
        awa_from = nav.apparent_wind_angle
        psi_d = guidance.heading_ref
        psi_d_rate = guidance.heading_ref_rate
        psi_r = guidance.path_angle
        x_e = guidance.along_track_error
        set_speed = guidance.set_speed
        inputs = (u, v, roll_rate, r, phi, psi, awa_from, nav.apparent_wind_speed, nav.sideslip,
                  psi_d, psi_d_rate, psi_r, x_e, set_speed, guidance.speed_ref, dt)
        for value in inputs:
            if not math.isfinite(value):
                # Non-finite input: keep the last command and do not touch the filters.
                last = self._last_output
                return ControlOutput(last.rudder, last.sheet, last.sail_angle,
                                     dict(last.signals, nonfinite_input=1.0))
        if dt <= 0.0:
            dt = 1e-3
        cos = math.cos
        exp = math.exp

        # Measurement conditioning (not in the paper). In a seaway the masthead swings with the
        # heel (+-8 deg at sea state 5 on this yacht), which moves the measured apparent wind by
        # several degrees at the wave period, and the surge and yaw rate oscillate with the waves;
        # the sheet winch (10 deg/s) and the rudder should not chase that. First-order low-pass
        # filters, exact for inputs held over the step; the apparent wind angle is filtered as a
        # unit vector so that it passes smoothly through the bow and the stern (tack, gybe).
        alpha_measured = -awa_from
        if self.awa_cos is None or p.awa_filter_tau <= 0.0:
            self.awa_cos = cos(alpha_measured)
            self.awa_sin = math.sin(alpha_measured)
        else:
            gain = 1.0 - exp(-dt / p.awa_filter_tau)
            self.awa_cos += gain * (cos(alpha_measured) - self.awa_cos)
            self.awa_sin += gain * (math.sin(alpha_measured) - self.awa_sin)
        if self.surge_filtered is None or p.surge_filter_tau <= 0.0:
            self.surge_filtered = u
        else:
            self.surge_filtered += (1.0 - exp(-dt / p.surge_filter_tau)) * (u - self.surge_filtered)
        if self.yaw_rate_filtered is None or p.yaw_rate_filter_tau <= 0.0:
            self.yaw_rate_filtered = r
        else:
            self.yaw_rate_filtered += (1.0 - exp(-dt / p.yaw_rate_filter_tau)) * (r - self.yaw_rate_filtered)
        surge_used = self.surge_filtered
        yaw_rate_used = self.yaw_rate_filtered

        # (31) and (30): model-convention apparent wind alpha_aw (> 0 from port) = -anemometer.
        alpha_aw = math.atan2(self.awa_sin, self.awa_cos)
        beta_ws = saturate_apparent_wind_angle(alpha_aw, self._theta_max, self._vartheta_max)
        abs_awa = abs(alpha_aw)
        if alpha_aw > 0.0:
            self._last_side = 1.0
        elif alpha_aw < 0.0:
            self._last_side = -1.0
        side = self._last_side

        # (32) with (35): virtual surge speed, bounded (note 10); note 7 picks the speed reference.
        first_step = self.beta_u is None
        heading_offset = math.remainder(psi - psi_r, _TWO_PI)
        psi_rsat = saturated_heading_error(psi, psi_r, p.ell)
        if self._literal:
            speed_reference = guidance.speed_ref
        else:
            # Set-speed integral (not in the paper; note 7): below the set speed the printed law
            # is proportional only, so the steady lift it must hold needs a steady surge error
            # (about 0.8 m/s at the k_2, k_un used here). The integral supplies it: it is taken
            # of u_d* - U cos(psi - psi_r + beta_s), the along-track speed through the water of
            # (21) WITHOUT the k_x x_e term. Deviation from the first version, which integrated
            # u_d0 of (21) including k_x x_e: x_e grows only while the boat is faster than u_d*
            # (u_d saturated) and decays at k_x otherwise, so in a seaway its mean is positive
            # (+2-3 m) and that integral settled with the boat k_x mean(x_e) below the set
            # speed (a 0.05 m/s deficit at k_x = 0.02-0.1). Conditional integration: it does not
            # grow while the sail is already at maximum drive (set speed out of reach: no
            # wind-up), nor fall while the sail already luffs.
            speed_over_water = math.hypot(u, v * cos(phi))
            along_track_speed = speed_over_water * cos(heading_offset + nav.sideslip)
            speed_error = set_speed - along_track_speed
            self._speed_deficit = speed_error
            # (Not on the first step either: the sail's saturation is not known yet.)
            if not (first_step or (self._sail_at_max_drive and speed_error > 0.0)
                    or (self._sail_luffing and speed_error < 0.0)):
                self.speed_integral += p.speed_integral_gain * speed_error * dt
                if self.speed_integral > p.speed_integral_max:
                    self.speed_integral = p.speed_integral_max
                elif self.speed_integral < -p.speed_integral_max:
                    self.speed_integral = -p.speed_integral_max
            speed_reference = set_speed + self.speed_integral
        alpha_u = (-self._k_x * x_e + speed_reference) / cos(psi_rsat)
        alpha_u_max = (set_speed if set_speed > 0.0 else 0.0) + p.alpha_u_margin
        if alpha_u > alpha_u_max:
            alpha_u = alpha_u_max
        elif alpha_u < 0.0:
            alpha_u = 0.0
        # (32): virtual yaw rate, 1/cos(phi) with |phi| <= heel_limit (Remark 5), bounded rate.
        heading_error = math.remainder(psi - psi_d, _TWO_PI)      # psi_e of (28)
        cos_phi = cos(phi)
        cos_phi_min = cos(p.heel_limit)
        cos_phi_used = cos_phi if cos_phi > cos_phi_min else cos_phi_min
        alpha_r = (-p.k_r * heading_error + psi_d_rate) / cos_phi_used
        if alpha_r > p.yaw_rate_max:
            alpha_r = p.yaw_rate_max
        elif alpha_r < -p.yaw_rate_max:
            alpha_r = -p.yaw_rate_max

        # (33): tau beta_dot + beta = alpha, beta(0) = alpha(0), stepped exactly (note 8), see
        # dsc_filter_step.
        if self.beta_u is None:
            self.beta_u = alpha_u
            self.beta_r = alpha_r
        beta_u = self.beta_u
        beta_r = self.beta_r
        q_u = beta_u - alpha_u                                # surface errors of (33)
        q_r = beta_r - alpha_r
        beta_u_next, beta_u_dot = dsc_filter_step(beta_u, alpha_u, dt, p.tau_u)
        beta_r_next, beta_r_dot = dsc_filter_step(beta_r, alpha_r, dt, p.tau_r)
        self.beta_u = beta_u_next
        self.beta_r = beta_r_next

        # Surface errors. Deviation from the text of Step 1 (u_e = alpha_u - u): (36) gives
        # u_e_dot = beta_u_dot - u_dot, i.e. u_e = beta_u - u (likewise r_e = beta_r - r), the
        # usual DSC error against the filtered virtual control; the two agree as tau -> 0. With
        # beta the filter (33) does its job: GPS noise in x_e and sideslip noise in psi_d reach
        # the sail and the rudder only through the filter. beta at the end of the step is used,
        # consistent with beta_dot (the mean slope over the step).
        u_e = beta_u_next - surge_used
        r_e = beta_r_next - yaw_rate_used

        # (39): robust fuzzy damping functions; ||xi||_2 of a scalar is its magnitude.
        theta_norm = self.basis.norm(u, v, roll_rate, r) if p.fuzzy_enabled else 0.0
        xi_u = 0.25 * v * v + r * r
        xi_r = 0.25 * u * u + v * v
        phi_u = 1.0 + xi_u + theta_norm
        phi_r = 1.0 + xi_r + theta_norm

        # (30) online with (31): the nominal gains from the measured apparent wind speed, the
        # saturated apparent wind angle beta_ws (which keeps g_u > 0, Remark 4) and the boat
        # speed (U_ar ~ U, no wake: beta_wr = 0 as the paper takes it). Their inverses are the
        # anchors of the adaptive laws (42): lambda = ratio / g(t), ratio adapted.
        if p.online_gains:
            aws = nav.apparent_wind_speed
            aws = aws if aws > _GAIN_MIN_AWS else _GAIN_MIN_AWS
            boat_speed = math.hypot(u, v)
            boat_speed = boat_speed if boat_speed > _GAIN_MIN_SPEED else _GAIN_MIN_SPEED
            g_u_now = p.sail_gain_nominal * (aws / _GAIN_REF_AWS) ** 2 * abs(math.sin(beta_ws))
            g_r_now = p.rudder_gain_nominal * (boat_speed / _GAIN_REF_SPEED) ** 2
            # Low-passed over gain_filter_tau: the loop gain should follow the wind and the
            # boat's speed, not the wave-period swing of the masthead vane and log (unfiltered,
            # the sheet's MTV doubled on the comparative leg).
            if first_step or p.gain_filter_tau <= 0.0:
                self.nominal_gu, self.nominal_gr = g_u_now, g_r_now
            else:
                k = 1.0 - exp(-dt / p.gain_filter_tau)
                self.nominal_gu += k * (g_u_now - self.nominal_gu)
                self.nominal_gr += k * (g_r_now - self.nominal_gr)
        self.lambda_gu = self.gain_ratio_u / self.nominal_gu
        self.lambda_gr = self.gain_ratio_r / self.nominal_gr

        # (41) in the mass-carrying form of (40) (note 8): alpha_N in N, alpha_M in N m.
        m_u = p.mass_surge
        m_r = p.inertia_yaw
        alpha_n = (m_u * (p.k_2 * u_e + beta_u_dot + 0.25 * p.k_un * phi_u * phi_u * u_e)
                   - p.along_track_weight * x_e * cos(heading_offset))
        alpha_m = (m_r * (p.k_3 * r_e + beta_r_dot + 0.25 * p.k_rn * phi_r * phi_r * r_e)
                   - p.heading_weight * heading_error * cos_phi)
        lift_demand = self.lambda_gu * alpha_n      # u_ds = C_SL demand (41)
        # Max-drive override of the speed regime (note 7; not in the paper): the surge gain is
        # low (k_2, k_un) so that the sail does not chase the seaway, which means the demand
        # alone reaches maximum drive only ~3.5 m/s below the set speed. Below the set speed the
        # sail belongs at maximum drive: as the along-track deficit grows from half of
        # drive_deficit_full to drive_deficit_full the demand is blended up to the fit's peak
        # (= maximum drive, flagged saturated: the set-speed integral and (42) then freeze, no
        # wind-up when the set speed is out of reach).
        if not self._literal and p.drive_deficit_full > 0.0 and lift_demand < self._peak_lift:
            start = 0.5 * p.drive_deficit_full
            weight = (self._speed_deficit - start) / (p.drive_deficit_full - start)
            if weight >= 1.0:
                lift_demand = self._peak_lift
            elif weight > 0.0:
                lift_demand += weight * (self._peak_lift - lift_demand)
        yaw_demand = self.lambda_gr * alpha_m       # u_dr = -C_RL demand (41), note 5

        # (41), sail: pre-stall inverse of the refitted (6), bounds of the speed regime (note 7).
        attack, sail_high, sail_low = self.sail_attack_command(lift_demand, abs_awa)
        # Heel limit (SAIL_HEEL_MAX, not in the paper): a PI on |phi| - heel_max takes a fraction
        # of the attack angle away (easing only). The speed regulator then sees a saturated sail
        # (no integral or adaptive wind-up while the heel, not the law, sets the trim).
        heel_cut = self._heel_cut(phi, dt)
        if heel_cut > 0.0:
            reduced = attack * (1.0 - heel_cut)
            if reduced < attack:
                attack = reduced
                sail_high = True
        ease = guidance.sail_ease
        if 0.0 < ease < 1.0:
            # Seamanship (bearing away slowly, autopilot.seamanship): a fraction of the attack
            # angle goes, to take the sail's weather helm off the rudder.
            attack *= 1.0 - ease
            sail_high = True
        self._sail_at_max_drive = sail_high
        self._sail_luffing = sail_low
        boom = abs_awa - attack
        if boom < 0.0:
            boom = 0.0
        sheet = boom if boom < p.sheet_max else p.sheet_max
        if ease >= 1.0:
            # Seamanship (irons): the sheet fully eased.
            sheet = p.sheet_max
        sail_angle = side * (sheet if sheet < abs_awa else abs_awa)

        # (41), rudder: |u_dr| <= eps1, delta_r = arcsin(u_dr / eps1) / eps2, |delta_r| <= max.
        eps1 = p.lift.rudder_eps1
        ratio = yaw_demand / eps1
        rudder_saturated = False
        if ratio >= 1.0:
            ratio = 1.0
            rudder_saturated = True
        elif ratio <= -1.0:
            ratio = -1.0
            rudder_saturated = True
        rudder = math.asin(ratio) / p.lift.rudder_eps2
        if rudder > p.rudder_max:
            rudder = p.rudder_max
            rudder_saturated = True
        elif rudder < -p.rudder_max:
            rudder = -p.rudder_max
            rudder_saturated = True

        # (42) in lambda' = m lambda: d(lambda')/dt = Gamma (alpha' e - sigma (lambda' - lambda'0)),
        # alpha' = alpha / m. Exact for the forcing held over the step (exponential integrator),
        # no adaptation while the actuator is saturated in the direction the forcing pushes
        # (no wind-up, note 7), then projection onto [min_ratio, max_ratio] * lambda(0).
        forcing_u = alpha_n * u_e / m_u
        if forcing_u > 0.0 and (sail_high or sail_low):
            forcing_u = 0.0
        forcing_r = alpha_m * r_e / m_r
        if forcing_r > 0.0 and rudder_saturated:
            forcing_r = 0.0
        if guidance.recovery != "sailing":
            # Irons recovery: the sheet is eased and the boat may go astern (the helm is then
            # reversed by the core); nothing here measures g_u or g_r, so (42) holds still.
            forcing_u = forcing_r = 0.0
        # Anchored on this step's nominal 1/g of (30): sigma pulls lambda toward it (so the
        # estimate falls when the wind rises, and rises when it falls), the printed forcing
        # alpha e pushes it up where the loop lags; projection on the ratio.
        lam0_u = 1.0 / self.nominal_gu
        lam0_r = 1.0 / self.nominal_gr
        self.lambda_gu = self._adapt(self.lambda_gu, lam0_u, m_u, p.gamma_u, p.sigma_u,
                                     forcing_u, dt, p.lambda_min_ratio, p.lambda_max_ratio)
        self.lambda_gr = self._adapt(self.lambda_gr, lam0_r, m_r, p.gamma_r, p.sigma_r,
                                     forcing_r, dt, p.lambda_min_ratio, p.lambda_max_ratio)
        self.gain_ratio_u = self.lambda_gu * self.nominal_gu
        self.gain_ratio_r = self.lambda_gr * self.nominal_gr

        signals = {
            "alpha_u": alpha_u, "alpha_r": alpha_r, "beta_u": beta_u_next, "beta_r": beta_r_next,
            "beta_u_dot": beta_u_dot, "beta_r_dot": beta_r_dot, "q_u": q_u, "q_r": q_r,
            "u_e": u_e, "r_e": r_e, "psi_e": heading_error, "psi_rsat": psi_rsat,
            "speed_integral": self.speed_integral,
            "beta_ws": beta_ws, "theta_norm": theta_norm, "phi_u": phi_u, "phi_r": phi_r,
            "alpha_N": alpha_n, "alpha_M": alpha_m, "u_ds": lift_demand, "u_dr": yaw_demand,
            "u_dr_applied": ratio * eps1, "lambda_gu": self.lambda_gu, "lambda_gr": self.lambda_gr,
            "g_u_nominal": self.nominal_gu, "g_r_nominal": self.nominal_gr,
            "gain_ratio_u": self.gain_ratio_u, "gain_ratio_r": self.gain_ratio_r,
            "sail_attack": attack, "sail_sat": 1.0 if (sail_high or sail_low) else 0.0,
            "rudder_sat": 1.0 if rudder_saturated else 0.0,
        }
        out = ControlOutput(rudder, sheet, sail_angle, signals)
        self._last_output = out
        return out

    def _heel_cut(self, heel: float, dt: float) -> float:
        """Fraction of the attack angle the heel limit takes away, in [0, 1].

        PI on e = |phi| - heel_max (rad): cut = heel_p e + I, I += heel_i e dt kept in [0, 1];
        only positive cuts (the limiter never sheets in).
        """
        p = self.params
        # The mean heel, not the wave roll (+-8 deg at sea state 5, +-13 at 6, which no sheet can
        # follow): low-passed over heel_filter_tau.
        if self._heel_filtered is None or p.heel_filter_tau <= 0.0:
            self._heel_filtered = heel
        else:
            self._heel_filtered += (1.0 - math.exp(-dt / p.heel_filter_tau)) * (
                heel - self._heel_filtered)
        error = abs(self._heel_filtered) - self._heel_max
        self._heel_integral += p.heel_i * error * dt
        if self._heel_integral < 0.0:
            self._heel_integral = 0.0
        elif self._heel_integral > 1.0:
            self._heel_integral = 1.0
        cut = p.heel_p * error + self._heel_integral
        return 0.0 if cut < 0.0 else (1.0 if cut > 1.0 else cut)

    @staticmethod
    def _adapt(lam: float, lam0: float, mass: float, gamma: float, sigma: float,
               forcing: float, dt: float, min_ratio: float, max_ratio: float) -> float:
        """One exact step of (42) in lambda' = m lambda, then projection. Returns lambda.

        Projection onto [min_ratio, max_ratio] * lambda(0) keeps lambda > 0 (the inverse gain
        never changes sign) and bounded whatever the forcing.
        """
        scaled = mass * lam
        scaled0 = mass * lam0
        leak = gamma * sigma                     # 1/s
        if leak > 0.0:
            decay = math.exp(-leak * dt)
            scaled = scaled0 + (scaled - scaled0) * decay + gamma * forcing * (1.0 - decay) / leak
        else:
            scaled += gamma * forcing * dt
        lam = scaled / mass
        if lam < min_ratio * lam0:
            return min_ratio * lam0
        if lam > max_ratio * lam0:
            return max_ratio * lam0
        return lam
