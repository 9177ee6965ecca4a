# Controller gains of the autopilot, with unit and reason for every value.
#
# Sections: `paper` (autopilot.controller.PaperControllerParams, the robust fuzzy DSC controller of
# Zhang et al.), `baseline` (autopilot.baseline.BaselineControllerParams, ArduPilot-Rover style).
# Each entry is {value, unit, reason}; keys ending `_deg` are in degrees (deg/s for rates) and are
# converted to rad by `from_dict`. These values are the dataclasses' defaults
# (tests/test_controller.py checks that they agree); scenario files override them under `gains:`.
# "(52)" = the paper's Eq. (52); "note n" = docs/paper-notes.md. Tuning runs and their
# numbers: docs/controller.md.
#
# Model numbers used below (Xiao & Jouffroy yacht, sitl/boats/xj12.yaml):
#   m_u = m + a11 = 25 900 + 970 = 26 870 kg;  m_r = I_zz + a66 = 24 760 + 101 650 = 126 410 kg m^2
#   g_u = 0.5 rho_a A_s U_aw^2 |sin beta_ws| (30) = 0.5 * 1.2 * 170 * U_aw^2 = 102 U_aw^2 N:
#         6 528 N at 8 m/s, 8 262 N at 9 m/s, 10 200 N at 10 m/s (beam reach, |sin| = 1)
#   g_r = 0.5 rho_w A_r U_ar^2 |x_r| (30) = 0.5 * 1025 * 1.17 * 8.2 * U_ar^2 = 4 917 U_ar^2 N m:
#         78 671 N m at U_ar = 4 m/s
#   measured on the plant: 5 deg of rudder at 4 m/s gives a steady yaw rate of 0.042 rad/s with a
#   time constant of about 0.3 s (the rudder's own inflow and the keel damp yaw at ~6 m_r per s).

paper:
  speed_regime: {value: max_drive, unit: "-", reason: "note 7: below u_d* the sail is trimmed for maximum drive and eased from there; paper_literal runs the printed speed law (the boat slows down)"}
  # --- virtual controls (32), (35)
  # k_x of (21)/(32) is the guidance's ILOS_KX (GuidanceParams.along_track_gain), passed to the
  # controller's constructor: one parameter, no copy here.
  k_r: {value: 1.0, unit: 1/s, reason: "(52) prints 0.6; with the weak inner loop below, a larger outer gain keeps the heading stiffness k_3 k_r without a high-gain yaw-rate loop (tuned, docs/controller.md)"}
  ell_deg: {value: 10.0, unit: deg, reason: "not given by the paper; |psi_rsat| <= 80 deg, 1/cos <= 5.8 (alpha_u is bounded anyway, note 10)"}
  alpha_u_margin: {value: 1.0, unit: m/s, reason: "note 10: alpha_u <= u_d* + 1 m/s, so a 90 deg corner cannot ask for an absurd surge speed"}
  speed_integral_gain: {value: 0.1, unit: 1/s, reason: "note 7: supplies the steady surge error (~0.8 m/s) the proportional law needs to hold the lift, i.e. removes its speed deficit; integrates u_d* - U cos(psi - psi_r + beta_s) (not the k_x x_e part of (21), whose mean is positive in a seaway); frozen at max drive. 0.05-0.15 give the same MAS; 0.02 is too slow to converge within the 65-200 s window (MAS 0.13)"}
  speed_integral_max: {value: 1.0, unit: m/s, reason: "bound of the set-speed integral (equals alpha_u_margin)"}
  drive_deficit_full: {value: 2.0, unit: m/s, reason: "note 7: with the low surge gain the demand alone reaches maximum drive only ~3.5 m/s below the set speed; from 1 to 2 m/s of along-track deficit the demand is blended up to maximum drive (saturated: integral and (42) frozen), so the sail is at maximum drive well below the set speed and nothing winds up when u_d* is out of reach. Not smaller: at 1.0 the set-speed integral stayed frozen during the close-hauled approach of the comparative leg and had to build up from zero after it (MAS 0.123 against 0.099, seeds 1-6)"}
  yaw_rate_max_deg: {value: 20.0, unit: deg/s, reason: "bound on alpha_r; above what the yacht reaches (about 10-13 deg/s at full rudder and 4 m/s), so the rudder limit, not this bound, sets the turn rate"}
  heel_limit_deg: {value: 60.0, unit: deg, reason: "Remark 5: 1/cos(phi) evaluated with |phi| <= 60 deg (factor <= 2)"}
  # --- DSC filters (33)
  tau_u: {value: 2.0, unit: s, reason: "(52) prints 0.02 s, shorter than the 0.1 s control step; the exact discretisation handles any tau, but with tau << dt beta_u_dot is the raw difference of alpha_u, which carries the GPS noise of x_e (0.3 m) straight to the sheet (commands jumping 25-60 deg at 5 Hz); 2 s smooths it and stays below the surge time constant"}
  tau_r: {value: 1.0, unit: s, reason: "(52) 0.02 s; 1 s filters the sideslip noise in psi_d (+-5 deg at the GPS rate) and the wave-frequency part of beta_r_dot"}
  # --- control laws (41), per unit mass (note 8: multiplied by m_u, m_r in the code)
  k_2: {value: 0.05, unit: 1/s, reason: "(52) prints 0.5, read per unit mass (the form (40) requires). With k_un below the surge gain is k_2 + k_un phi_u^2/4 ~ 0.11 1/s. At the printed 0.5 + 0.2 (~0.6 1/s) the speed loop (sail servo 1 s lag and 10 deg/s, surge time constant ~20 s) limit-cycles at a 15-17 s period, the sheet swinging 25-60 deg between max drive and luffing: comparative crosswind MAS 0.18-0.21 m/s on seeds 1-5; at ~0.11 1/s the sail holds a steady trim and MAS is 0.08-0.11 (docs/controller.md)"}
  k_3: {value: 2.0, unit: 1/s, reason: "(52) 0.7 turns at 1.5 deg/s on this yacht (yaw damping ~6 m_r/s); 5-20 tracks well but chases the waves (rudder bang-bang at sea state 5); 2.0 with k_r = 1 is the compromise (docs/controller.md)"}
  k_un: {value: 0.1, unit: 1/s, reason: "(52) 0.2; phi_u^2/4 ~ 0.6, so it adds ~0.06 1/s, half of the surge gain (the robust damping term keeps its share of the loop; only the sum k_2 + k_un phi_u^2/4 matters on the plant: 0.05/0.1, 0.08/0.05 and 0.02/0.15 give the same MAS)"}
  k_rn: {value: 0.05, unit: 1/s, reason: "(52) 0.3; phi_r^2 = (1 + u^2/4 + v^2 + ||theta||)^2 ~ 30 at 4 m/s, so 0.3 alone adds 2.3 1/s of wave-chasing rate gain; 0.05 adds 0.4"}
  along_track_weight: {value: 1.0, unit: N/m, reason: "(41): -x_e cos(psi - psi_r) with the weight 1 that V (43) gives x_e; negligible against m_u k_2 u_e (as the proof intends)"}
  heading_weight: {value: 1.0, unit: N m/rad, reason: "(41): -psi_e cos(phi), weight 1 as in V (43)"}
  mass_surge: {value: 26870.0, unit: kg, reason: "m_u = m + a11 of the X&J yacht (note 8)"}
  inertia_yaw: {value: 126410.0, unit: kg m^2, reason: "m_r = I_zz + a66 of the X&J yacht (note 8)"}
  # --- adaptive laws (42) (Gamma, sigma as printed, in the mass-normalised variables)
  sail_gain_nominal: {value: 8262.0, unit: N, reason: "g_u (30) at U_aw = 9 m/s, |sin beta_ws| = 1; lambda_gu(0) = 1/g_u = 1.2104e-4 1/N (the paper gives no lambda(0))"}
  rudder_gain_nominal: {value: 78670.8, unit: N m, reason: "g_r (30) at U_ar = 4 m/s; lambda_gr(0) = 1/g_r = 1.2711e-5 1/(N m)"}
  gamma_u: {value: 1.02, unit: "-", reason: "(52); adaptation gain of m_u lambda_gu against alpha_N/m_u"}
  gamma_r: {value: 1.03, unit: "-", reason: "(52); faster adaptation (5-30) sharpens the corners but inflates lambda_gr in waves and stalls more starts (docs/controller.md)"}
  sigma_u: {value: 0.3, unit: "-", reason: "(52) prints 0.05. The forcing alpha_N u_e of (42) is never negative here (alpha_N carries k_2 u_e and the speed loop holds a steady u_e), so only sigma pulls the estimate back to the online 1/g_u of (30): at 0.05 lambda_gu settled 1.24, 1.51 and 1.80 times the plant's 1/g_u at 6, 10 and 14 m/s; at 0.3, 1.04, 1.14 and 1.26 (tests/test_controller.py); the nominal (30) itself is within 1 % of the plant's"}
  sigma_r: {value: 0.03, unit: "-", reason: "(52); leakage 0.031 1/s (32 s)"}
  lambda_min_ratio: {value: 0.25, unit: "-", reason: "projection: lambda >= lambda(0)/4 > 0 (the inverse gain never changes sign)"}
  lambda_max_ratio: {value: 4.0, unit: "-", reason: "projection: lambda <= 4 lambda(0) (g falls by 4 between 9 and 4.5 m/s of apparent wind)"}
  # --- (31) cones: theta_max, vartheta_max are the guidance's SAIL_NOGO_DEG, SAIL_DEADRUN_DEG
  # (GuidanceParams.no_go_angle, dead_run_angle), passed to the constructor: no copy here.
  # --- actuators and sail inverse
  rudder_max_deg: {value: 35.0, unit: deg, reason: "rudder end stop of the sitl rudder servo; the inverse (41) itself stops at pi/(2 eps2) = 26.5 deg"}
  sheet_max_deg: {value: 90.0, unit: deg, reason: "sheet range of the sitl sail servo (0..90 deg)"}
  lift_blend: {value: 0.15, unit: "-", reason: "note 7: over the top 0.15 of C_L below the fit's peak the attack angle blends continuously to the maximum-drive angle (downwind that lies on the drag branch)"}
  # --- heel limit (not in the paper; the limit is SAIL_HEEL_MAX, shared with the baseline)
  heel_p: {value: 8.0, unit: 1/rad, reason: "5 deg over the limit takes 70 % of the attack angle away at once; at 3/rad the largest 10 s mean heel in 14 m/s and sea state 6 was 22.7-26.0 deg (limit 20), at 8/rad 23.3-24.1 (crosswind leg, seeds 1-3)"}
  heel_i: {value: 3.0, unit: 1/(rad s), reason: "a steady 5 deg excess is trimmed away in about 4 s, faster than a gust builds, slower than the waves roll"}
  heel_filter_tau: {value: 2.0, unit: s, reason: "the limit acts on the mean heel, not on the wave roll (+-8 deg at sea state 5) that no sheet winch can follow; 2 s answers a gust within a few seconds"}
  # --- measurement conditioning (not in the paper)
  awa_filter_tau: {value: 0.0, unit: s, reason: "off. The masthead rolls with the waves and the apparent wind angle swings 30-70 deg on a beam reach at sea state 5; the sheet is |awa| - attack, and with a 2 s filter the boom lagged the real wind: in every dip of the apparent wind angle the sail luffed (the eased trim has only ~12 deg of attack) and lost drive. Following the raw 10 Hz vane (as ArduPilot's trim does) lowered the comparative MAS from 0.113 to 0.099 (seeds 1-6) at the same sheet activity (MTV_sail ~7 deg)"}
  surge_filter_tau: {value: 0.5, unit: s, reason: "on top of the navigation estimator's 0.5 s; with the low surge gain above the wave-frequency surge barely moves the sail, and less lag helps the loop (MAS 0.101 -> 0.099 against 1.5 s)"}
  yaw_rate_filter_tau: {value: 0.0, unit: s, reason: "off: filtering r adds phase lag in the rate loop and made the rudder busier, not calmer"}
  fuzzy_width_spacings: {value: 0.3, unit: rule spacings, reason: "note 14: the 21 rules are spread through the sailing envelope (fuzzy_layout envelope); widths of 0.3 mean spacings make ||theta|| range over 0.4-1.0 as the state moves (at 2 spacings on the paper's diagonal it was a constant 0.531)"}
  fuzzy_enabled: {value: true, unit: bool, reason: "research switch for the ablation (docs/controller.md): false sets ||theta|| = 0 in the damping functions (39)"}
  fuzzy_layout: {value: envelope, unit: "-", reason: "research switch: envelope (Halton centres through u [-1, 7] m/s, v [-1.5, 1.5] m/s, p [-0.5, 0.5] rad/s, r [-0.3, 0.3] rad/s) or diagonal (the first version on the paper's box)"}
  gain_filter_tau: {value: 10.0, unit: s, reason: "the online g_u, g_r of (30) follow the wind and the boat speed, not the wave-period swing of the vane and the log (unfiltered, MTV of the sheet doubled on the comparative leg)"}
  online_gains: {value: true, unit: bool, reason: "Eq. (30) evaluated each step from the measured apparent wind speed, beta_ws of (31) and the boat speed; the adaptive laws (42) anchor on its inverse"}

baseline:
  # Sail trim: ArduPilot Rover's defaults
  sail_angle_min_deg: {value: 0.0, unit: deg, reason: "SAIL_ANGLE_MIN default"}
  sail_angle_max_deg: {value: 90.0, unit: deg, reason: "SAIL_ANGLE_MAX default; also the sheet range of the sitl winch"}
  sail_angle_ideal_deg: {value: 25.0, unit: deg, reason: "SAIL_ANGLE_IDEAL default: sheet = |awa| - 25 deg"}
  heel_control: {value: true, unit: bool, reason: "ArduPilot always runs the heel limiter when sailing"}
  heel_p: {value: 1.0, unit: 1/rad, reason: "ATC_SAIL_P default (AR_ATTCONTROL_HEEL_SAIL_P)"}
  heel_i: {value: 0.1, unit: 1/(rad s), reason: "ATC_SAIL_I default"}
  heel_d: {value: 0.0, unit: s/rad, reason: "ATC_SAIL_D default"}
  heel_imax: {value: 1.0, unit: "-", reason: "ATC_SAIL_IMAX default"}
  # Steering: ArduPilot's structure, gains chosen for this 25.9 t yacht
  steer_angle_p: {value: 0.5, unit: 1/s, reason: "ATC_STR_ANG_P: 10 deg of heading error asks 5 deg/s; ArduPilot's 2.5 is for small rovers"}
  steer_rate_max_deg: {value: 10.0, unit: deg/s, reason: "ATC_STR_RAT_MAX: the yacht turns at 8-10 deg/s at 3-4 m/s with 20-25 deg of rudder. At 6 deg/s a 90 deg tack took over 15 s, the boat lost its way in every tack of the 10 m corridor and ended in irons on the rectangle's upwind leg (seeds 1-3); at 10 deg/s it completes the rectangle (1494-1518 s) and the comparative MAS does not change"}
  steer_accel_max_deg: {value: 5.0, unit: deg/s^2, reason: "ATC_STR_ACC_MAX: ramps the rate demand to its maximum in 2 s, which also smooths tacks"}
  steer_rate_ff: {value: 3.0, unit: s/rad, reason: "ATC_STR_RAT_FF: steady yaw rate 0.48 rad/s per rad of rudder at 4 m/s -> 1/(0.48 * 0.61 rad) = 3.4 per rad/s of output range"}
  steer_rate_p: {value: 3.0, unit: s/rad, reason: "ATC_STR_RAT_P: 0.1 rad/s of rate error -> 10 deg of rudder"}
  steer_rate_i: {value: 2.0, unit: 1/rad, reason: "ATC_STR_RAT_I: removes the weather-helm offset in a few seconds"}
  steer_rate_imax: {value: 0.3, unit: "-", reason: "ATC_STR_RAT_IMAX: 30 % of the rudder range, 10.5 deg"}
  steer_rate_d: {value: 0.0, unit: s^2/rad, reason: "ATC_STR_RAT_D default 0"}
  rudder_max_deg: {value: 35.0, unit: deg, reason: "rudder end stop (normalised output 1.0)"}
