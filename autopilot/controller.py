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

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

#: libyaml's parser where installed (same documents, a tenth of the time per run).
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

from autopilot.gains_io import (DEFAULT_GAINS_FILE, PACKAGE_DIR, build_params,  # noqa: F401
                                check_ranges, load_section)

DEFAULT_LIFT_FIT_FILE = PACKAGE_DIR / "lift_fit.yaml"
"""Lift fits and maximum-drive trim, generated by ``python -m tools.fit_lift``."""

SPEED_REGIMES = ("max_drive", "paper_literal")
"""Speed regimes of the paper controller (note 7), see the module docstring."""

_PI = math.pi
_HALF_PI = 0.5 * math.pi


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
        return cls.from_dict(load_section(path, "paper"))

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
        check_ranges(self, PAPER_PARAMETERS + PAPER_FIXED)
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
    ("FDSC_GAM_U", "gamma_u", "-", 1.0, 0.0, 100.0),
    ("FDSC_GAM_R", "gamma_r", "-", 1.0, 0.0, 100.0),
    ("FDSC_SIG_U", "sigma_u", "-", 1.0, 0.0, 100.0),
    ("FDSC_SIG_R", "sigma_r", "-", 1.0, 0.0, 100.0),
    ("FDSC_LAM_MIN", "lambda_min_ratio", "-", 1.0, 0.001, 1.0),
    ("FDSC_LAM_MAX", "lambda_max_ratio", "-", 1.0, 1.0, 1000.0),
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
#: Not vehicle parameters, but checked alike: the boat's nominal model of (30), (40) (model
#: constants), the speed regime (a research switch), the rudder end stop (the core's one
#: rudder limit, SERVO_RUD_MAX, is passed in).
PAPER_FIXED: tuple = (
    ("speed_regime", "speed_regime", "enum", 1.0, 0.0, 1.0),
    ("mass_surge", "mass_surge", "kg", 1.0, 100.0, 1e7),
    ("inertia_yaw", "inertia_yaw", "kg m^2", 1.0, 100.0, 1e8),
    ("sail_gain_nominal", "sail_gain_nominal", "N", 1.0, 1.0, 1e7),
    ("rudder_gain_nominal", "rudder_gain_nominal", "N m", 1.0, 1.0, 1e8),
    ("rudder_max", "rudder_max", "deg", _D, 1.0, 90.0),
)
#: Fields that choose a variant of the method for studies (ablations), set in gains files and
#: scenarios, not exposed to the ground station as vehicle parameters.
RESEARCH_SWITCHES = ("fuzzy_enabled", "fuzzy_layout", "online_gains", "speed_regime")
PAPER_PARAMETER_NAMES: dict = {row[0]: (row[1], row[3]) for row in PAPER_PARAMETERS}
"""name -> (field, scale): field value = protocol value * scale."""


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


def _build(cls, values: Mapping[str, Any]):
    return build_params(cls, values, {"lift_fit_file": ("lift", LiftFit.from_yaml)})


def __getattr__(name):
    # The controller itself lives in autopilot/paper_controller.py (which imports this module);
    # it is reachable here too, as it always was.
    if name == "PaperController":
        from autopilot.paper_controller import PaperController
        return PaperController
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
