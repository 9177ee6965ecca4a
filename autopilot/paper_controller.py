"""The paper's robust fuzzy DSC speed regulator and heading controller (Zhang et al., Eqs. 28-42),
as :class:`PaperController`; its parameters, lift fit and tables are in ``autopilot/controller.py``
and the design decisions in docs/controller.md."""
from __future__ import annotations

import math

from autopilot.controller import PaperControllerParams, dsc_filter_step
from autopilot.fuzzy import ENVELOPE_LOWER, ENVELOPE_UPPER, FuzzyBasis, FuzzyBasisParams
# Eq. (31) as intended (note 4) and psi_rsat of Eq. (35), shared with the guidance.
from autopilot.guidance import (GuidanceParams, saturate_apparent_wind_angle,
                                saturated_heading_error)
from autopilot.types import ControlOutput, GuidanceOutput, NavState, SignalNames, Signals
from navlib.filters import lowpass, lowpass_gain

# Eq. (30) online: reference points of sail_gain_nominal / rudder_gain_nominal, and the least
# apparent wind and boat speed used in it (below them the nominal gain is held: 1/g would blow up
# in a calm or at rest, where no sheet or rudder angle can produce force anyway).
_GAIN_REF_AWS = 9.0        # m/s, U_aw of sail_gain_nominal
_GAIN_REF_SPEED = 4.0      # m/s, U_ar of rudder_gain_nominal
_GAIN_MIN_AWS = 2.0        # m/s
_GAIN_MIN_SPEED = 1.0      # m/s
_TWO_PI = 2.0 * math.pi
# Easing ahead of a bear-away (not in the paper; docs/controller.md#ease-ahead): while the heading
# asked for is further off the true wind than the bow and the mean heel is within _EASE_AHEAD_HEEL
# of SAIL_HEEL_MAX, the boom is set for the apparent wind that much further aft (at most
# _EASE_AHEAD_MAX), so the winch, which moves at its own rate, starts out before the turn.
_EASE_AHEAD_HEEL = math.radians(5.0)
_EASE_AHEAD_MAX = math.radians(30.0)
#: The internal signals of a step (ControlOutput.signals), in the order step() gives them.
_SIGNALS = SignalNames(
    "alpha_u", "alpha_r", "beta_u", "beta_r",
    "beta_u_dot", "beta_r_dot", "q_u", "q_r",
    "u_e", "r_e", "psi_e", "psi_rsat",
    "speed_integral",
    "beta_ws", "theta_norm", "phi_u", "phi_r",
    "alpha_N", "alpha_M", "u_ds", "u_dr",
    "u_dr_applied", "lambda_gu", "lambda_gr",
    "g_u_nominal", "g_r_nominal",
    "gain_ratio_u", "gain_ratio_r",
    "sail_attack", "sail_sat",
    "rudder_sat",
)


class PaperController:
    """Robust fuzzy DSC speed regulator and heading controller of the paper.

    Parameters
    ----------
    params : PaperControllerParams, optional
        Gains and fits; default ``PaperControllerParams()``, the declared defaults.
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
        self._cos_heel_limit = math.cos(p.heel_limit)        # the floor of cos(phi) in (32)
        if p.fuzzy_layout == "envelope":
            # The rules spread through the yacht's sailing envelope: the paper's box is 3-5 times
            # wider than anything this yacht does (note 14, docs/controller.md).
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
        apparent_wind_speed = nav.apparent_wind_speed
        sideslip = nav.sideslip
        speed_ref = guidance.speed_ref
        # Non-finite input: keep the last command and do not touch the filters. The sum of the
        # inputs is finite when every one is (inf and NaN carry through a sum); only a
        # non-finite sum, or one that overflowed, needs them checked one by one.
        if not (math.isfinite(u + v + roll_rate + r + phi + psi + awa_from + apparent_wind_speed
                              + sideslip + psi_d + psi_d_rate + psi_r + x_e + set_speed
                              + speed_ref + dt)
                or all(map(math.isfinite, (u, v, roll_rate, r, phi, psi, awa_from,
                                           apparent_wind_speed, sideslip, psi_d, psi_d_rate,
                                           psi_r, x_e, set_speed, speed_ref, dt)))):
            last = self._last_output
            return ControlOutput(last.rudder, last.sheet, last.sail_angle,
                                 dict(last.signals, nonfinite_input=1.0))
        if dt <= 0.0:
            dt = 1e-3
        # (31) and (30): model-convention apparent wind alpha_aw (> 0 from port) = -anemometer.
        u_used, r_used, alpha_aw = self._condition(u, r, awa_from, apparent_wind_speed,
                                                   roll_rate, dt)
        beta_ws = saturate_apparent_wind_angle(alpha_aw, self._theta_max, self._vartheta_max)
        abs_awa = abs(alpha_aw)
        if alpha_aw > 0.0:
            self._last_side = 1.0
        elif alpha_aw < 0.0:
            self._last_side = -1.0
        side = self._last_side

        first_step = self.beta_u is None
        alpha_u, alpha_r, heading_offset, psi_rsat, heading_error, cos_phi = \
            self._virtual_controls(nav, guidance, dt, first_step)
        beta_u_next, beta_u_dot, beta_r_next, beta_r_dot, q_u, q_r = \
            self._dsc_filters(alpha_u, alpha_r, dt)

        # Surface errors. Deviation from the text of Step 1 (u_e = alpha_u - u): (36) gives
        # u_e_dot = beta_u_dot - u_dot, i.e. u_e = beta_u - u (likewise r_e = beta_r - r), the
        # usual DSC error against the filtered virtual control; the two agree as tau -> 0. With
        # beta the filter (33) does its job: GPS noise in x_e and sideslip noise in psi_d reach
        # the sail and the rudder only through the filter. beta at the end of the step is used,
        # consistent with beta_dot (the mean slope over the step).
        u_e = beta_u_next - u_used
        r_e = beta_r_next - r_used

        # (39): robust fuzzy damping functions; ||xi||_2 of a scalar is its magnitude.
        theta_norm = self.basis.norm(u, v, roll_rate, r) if p.fuzzy_enabled else 0.0
        xi_u = 0.25 * v * v + r * r
        xi_r = 0.25 * u * u + v * v
        phi_u = 1.0 + xi_u + theta_norm
        phi_r = 1.0 + xi_r + theta_norm

        self._online_gains(nav, beta_ws, dt, first_step)

        # (41) in the mass-carrying form of (40) (note 8): alpha_N in N, alpha_M in N m.
        m_u = p.mass_surge
        m_r = p.inertia_yaw
        alpha_n = (m_u * (p.k_2 * u_e + beta_u_dot + 0.25 * p.k_un * phi_u * phi_u * u_e)
                   - p.along_track_weight * x_e * math.cos(heading_offset))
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

        bear_away = 0.0
        if math.isfinite(nav.true_wind_from):
            # Also through a tack (the bow nearer the wind than the new board): restricting it to
            # bearing away on the bow's side, from close-hauled or freer, met every criterion in
            # 4 fewer envelope runs and left a 10 s mean heel of 25.7 deg
            # (docs/controller.md#ease-ahead).
            bear_away = (abs(math.remainder(psi_d - nav.true_wind_from, _TWO_PI))
                         - abs(math.remainder(psi - nav.true_wind_from, _TWO_PI)))
        attack, sheet, sail_angle, sail_high, sail_low = self._sail_command(
            lift_demand, abs_awa, side, phi, guidance.sail_ease, dt, bear_away)
        rudder, ratio, eps1, rudder_saturated = self._rudder_command(yaw_demand)
        if rudder_saturated and (guidance.recovery == "irons" or (
                guidance.recovery == "sailing" and 0.0 < guidance.sail_ease < 1.0)):
            # Irons recovery (docs/seamanship.md#irons): the full servo range, not (41)'s bound at
            # the rudder's maximum lift. Going astern at 0.2-0.3 m/s the flow meets the rudder
            # from behind, where (41)'s lift curve does not hold; from rest head to wind in
            # 4 m/s and a sea state 3 the bow got out of the cone in 1 of 8 winds within 1500 s
            # at 26.5 deg, in 6 of 8 at 35 deg.
            # Bearing away slowly (docs/seamanship.md#bearing-away-slowly): (41)'s bound is for
            # water along the hull; at 1 m/s a 3.5 deg/s turn swings the stern (x_r = -8.2 m)
            # sideways at 0.5 m/s, which takes about 30 deg off the rudder's angle of attack.
            rudder = p.rudder_max if rudder > 0.0 else -p.rudder_max
        self._adapt_gains(alpha_n, alpha_m, u_e, r_e, sail_high or sail_low, rudder_saturated,
                          guidance.recovery, dt)

        signals = Signals(_SIGNALS, (
            alpha_u, alpha_r, beta_u_next, beta_r_next,
            beta_u_dot, beta_r_dot, q_u, q_r,
            u_e, r_e, heading_error, psi_rsat,
            self.speed_integral,
            beta_ws, theta_norm, phi_u, phi_r,
            alpha_n, alpha_m, lift_demand, yaw_demand,
            ratio * eps1, self.lambda_gu, self.lambda_gr,
            self.nominal_gu, self.nominal_gr,
            self.gain_ratio_u, self.gain_ratio_r,
            attack, 1.0 if (sail_high or sail_low) else 0.0,
            1.0 if rudder_saturated else 0.0,
        ))
        out = ControlOutput(rudder, sheet, sail_angle, signals)
        self._last_output = out
        return out

    # -- the named steps of step() -------------------------------------------------------------
    def _condition(self, u: float, r: float, awa_from: float, aws: float, roll_rate: float,
                   dt: float) -> tuple:
        """Measurement conditioning: the filtered surge, yaw rate and apparent wind angle."""
        p = self.params
        cos = math.cos
        alpha_measured = -awa_from
        if p.awa_roll_height > 0.0:
            # The roll's share taken out (not in the paper; docs/controller.md#roll-share): the
            # model's apparent wind (17)-(20) carries + p z_s in its lateral part, so the sail
            # sees the wind swing with every roll. A boom that follows that swing sheets in as
            # the boat rolls to leeward and out as it comes up, which cancels the sail's own roll
            # damping (the attack angle falling as the rig moves to leeward) and, with a winch
            # too slow to keep up, pumps the heel. Trimmed for the wind without it, the
            # attack angle swings about its set value and damps the roll. (beta_ws of (31)
            # takes this angle too; the speed of (30) stays the vane's.)
            lateral = aws * math.sin(alpha_measured) + roll_rate * p.awa_roll_height
            alpha_measured = math.atan2(lateral, aws * cos(alpha_measured))
        # Measurement conditioning (not in the paper). In a seaway the masthead swings with the
        # heel (+-8 deg at sea state 5 on this yacht), which moves the measured apparent wind by
        # several degrees at the wave period, and the surge and yaw rate oscillate with the waves;
        # the sheet winch (10 deg/s) and the rudder should not chase that. First-order low-pass
        # filters, exact for inputs held over the step; the apparent wind angle is filtered as a
        # unit vector so that it passes smoothly through the bow and the stern (tack, gybe).
        if self.awa_cos is None or p.awa_filter_tau <= 0.0:
            self.awa_cos = cos(alpha_measured)
            self.awa_sin = math.sin(alpha_measured)
        else:
            gain = lowpass_gain(dt, p.awa_filter_tau)
            self.awa_cos += gain * (cos(alpha_measured) - self.awa_cos)
            self.awa_sin += gain * (math.sin(alpha_measured) - self.awa_sin)
        if self.surge_filtered is None or p.surge_filter_tau <= 0.0:
            self.surge_filtered = u
        else:
            self.surge_filtered = lowpass(self.surge_filtered, u, dt, p.surge_filter_tau)
        if self.yaw_rate_filtered is None or p.yaw_rate_filter_tau <= 0.0:
            self.yaw_rate_filtered = r
        else:
            self.yaw_rate_filtered = lowpass(self.yaw_rate_filtered, r, dt, p.yaw_rate_filter_tau)
        return self.surge_filtered, self.yaw_rate_filtered, math.atan2(self.awa_sin, self.awa_cos)

    def _virtual_controls(self, nav: NavState, guidance: GuidanceOutput, dt: float,
                          first_step: bool) -> tuple:
        """(32): the virtual surge speed alpha_u and yaw rate alpha_r, bounded."""
        p = self.params
        cos = math.cos
        u, v, phi, psi = nav.surge, nav.sway, nav.heel, nav.heading
        psi_d, psi_d_rate = guidance.heading_ref, guidance.heading_ref_rate
        psi_r, x_e, set_speed = guidance.path_angle, guidance.along_track_error, guidance.set_speed
        # (32) with (35): virtual surge speed, bounded (note 10); note 7 picks the speed reference.
        heading_offset = math.remainder(psi - psi_r, _TWO_PI)
        psi_rsat = saturated_heading_error(psi, psi_r, p.ell)
        if self._literal:
            speed_reference = guidance.speed_ref
        else:
            # Set-speed integral (not in the paper; note 7, docs/controller.md#speed-regime-note-7):
            # it supplies the steady surge error the proportional law needs to hold the lift, of
            # u_d* - U cos(psi - psi_r + beta_s), (21) without k_x x_e (whose mean is positive in a
            # seaway). It neither grows at maximum drive (no wind-up) nor falls while the sail luffs.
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
        cos_phi_min = self._cos_heel_limit
        cos_phi_used = cos_phi if cos_phi > cos_phi_min else cos_phi_min
        alpha_r = (-p.k_r * heading_error + psi_d_rate) / cos_phi_used
        if alpha_r > p.yaw_rate_max:
            alpha_r = p.yaw_rate_max
        elif alpha_r < -p.yaw_rate_max:
            alpha_r = -p.yaw_rate_max
        return alpha_u, alpha_r, heading_offset, psi_rsat, heading_error, cos_phi

    def _dsc_filters(self, alpha_u: float, alpha_r: float, dt: float) -> tuple:
        """(33): the DSC filters, stepped; their outputs, slopes and surface errors."""
        p = self.params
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
        return beta_u_next, beta_u_dot, beta_r_next, beta_r_dot, q_u, q_r

    def _online_gains(self, nav: NavState, beta_ws: float, dt: float, first_step: bool) -> None:
        """(30) online with (31): the nominal gains and the lambdas anchored on them."""
        p = self.params
        u, v = nav.surge, nav.sway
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
                k = lowpass_gain(dt, p.gain_filter_tau)
                self.nominal_gu += k * (g_u_now - self.nominal_gu)
                self.nominal_gr += k * (g_r_now - self.nominal_gr)
        self.lambda_gu = self.gain_ratio_u / self.nominal_gu
        self.lambda_gr = self.gain_ratio_r / self.nominal_gr

    def _sail_command(self, lift_demand: float, abs_awa: float, side: float, phi: float,
                      ease: float, dt: float, bear_away: float = 0.0) -> tuple:
        """(41), sail: attack angle, sheet and boom angle, with the heel limit and seamanship.

        ``bear_away``: how much further off the true wind the heading asked for is than the
        bow, rad (> 0 while bearing away): the sheet is eased ahead of the turn near the heel
        limit (_EASE_AHEAD_HEEL).
        """
        p = self.params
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
        if 0.0 < ease < 1.0:
            # Seamanship (bearing away slowly, autopilot.seamanship): a fraction of the attack
            # angle goes, to take the sail's weather helm off the rudder.
            attack *= 1.0 - ease
            sail_high = True
        self._sail_at_max_drive = sail_high
        self._sail_luffing = sail_low
        boom = abs_awa - attack
        if (bear_away > 0.0 and self._heel_filtered is not None
                and abs(self._heel_filtered) > self._heel_max - _EASE_AHEAD_HEEL):
            # Ease ahead of the bear-away: a 25.9 t yacht bearing away 75 deg in a 16 m/s gust
            # heeled to 44 deg with the boom near the centreline while the winch caught up.
            boom += bear_away if bear_away < _EASE_AHEAD_MAX else _EASE_AHEAD_MAX
        if boom < 0.0:
            boom = 0.0
        sheet = boom if boom < p.sheet_max else p.sheet_max
        if ease >= 1.0:
            # Seamanship (irons): the sheet fully eased.
            sheet = p.sheet_max
        sail_angle = side * (sheet if sheet < abs_awa else abs_awa)
        return attack, sheet, sail_angle, sail_high, sail_low

    def _rudder_command(self, yaw_demand: float) -> tuple:
        """(41), rudder: the demand through arcsin, bounded."""
        p = self.params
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
        return rudder, ratio, eps1, rudder_saturated

    def _adapt_gains(self, alpha_n: float, alpha_m: float, u_e: float, r_e: float,
                     sail_saturated: bool, rudder_saturated: bool, recovery: str,
                     dt: float) -> None:
        """(42): the adaptive laws of lambda_gu, lambda_gr (no wind-up, projection)."""
        p = self.params
        m_u = p.mass_surge
        m_r = p.inertia_yaw
        # (42) in lambda' = m lambda: d(lambda')/dt = Gamma (alpha' e - sigma (lambda' - lambda'0)),
        # alpha' = alpha / m. Exact for the forcing held over the step (exponential integrator),
        # no adaptation while the actuator is saturated in the direction the forcing pushes
        # (no wind-up, note 7), then projection onto [min_ratio, max_ratio] * lambda(0).
        forcing_u = alpha_n * u_e / m_u
        if forcing_u > 0.0 and sail_saturated:
            forcing_u = 0.0
        forcing_r = alpha_m * r_e / m_r
        if forcing_r > 0.0 and rudder_saturated:
            forcing_r = 0.0
        if recovery != "sailing":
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
            self._heel_filtered = lowpass(self._heel_filtered, heel, dt, p.heel_filter_tau)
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
