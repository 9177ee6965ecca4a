# Xiao & Jouffroy 12 m class sailing yacht (IEEE J. Oceanic Eng. 39(2), 2014).
#
# Sources (see Xiao & Jouffroy 2014, docs/paper-notes.md):
#   "X&J Table II"  = the paper's parameter table (taken from Davies, "A real-time yacht simulator",
#                     MS thesis, Univ. Auckland, 1990);
#   "X&J code"      = the authors' public MATLAB/Simulink release of the model (parameter block, f.m);
#   "X&J eq. (n)"   = an equation of the paper;  "derived" = computed from the values above.
# Every entry is {value, unit, source[, note]}. Units are SI except where the name or the unit says
# degrees (the a/b righting fit is per degree, exactly as published; the coefficient tables are
# indexed by angle of attack in degrees). `sitl.boat.load_boat` checks every key and unit.
#
# Added-mass convention: a_ij = -(hydrodynamic derivative), e.g. a11 = -X_udot = 970 kg, so that
# M_A = [[a11,0,0,0],[0,a22,a24,a26],[0,a24,a44,a46],[0,a26,a46,a66]] (X&J eq. 6/12).

# ---------------------------------------------------------------- rigid body (X&J eq. 6, M_RB)
mass:            {value: 25900.0, unit: kg, source: X&J Table II}
inertia_xx:      {value: 133690.0, unit: kg m^2, source: X&J Table II}
inertia_zz:      {value: 24760.0, unit: kg m^2, source: X&J Table II}
inertia_xz:      {value: 2180.0, unit: kg m^2, source: X&J Table II,
                  note: "enters M_RB as -I_xz off the diagonal"}
gravity:         {value: 9.81, unit: m/s^2, source: X&J code}

# ---------------------------------------------------------------- added mass (X&J eq. 6, M_A, C_A eq. 35)
added_mass_surge:        {value: 970.0, unit: kg, source: X&J Table II, note: "a11 = -X_udot (X_udot = -970)"}
added_mass_sway:         {value: 17430.0, unit: kg, source: X&J Table II, note: "a22 = -Y_vdot (Y_vdot = -17430)"}
added_inertia_roll:      {value: 106500.0, unit: kg m^2, source: X&J Table II, note: "a44 = -K_pdot (K_pdot = -106500)"}
added_inertia_yaw:       {value: 101650.0, unit: kg m^2, source: X&J Table II, note: "a66 = -N_rdot (N_rdot = -101650)"}
added_mass_sway_roll:    {value: -13160.0, unit: kg m, source: X&J Table II, note: "a24 = -Y_pdot = -K_vdot (Y_pdot = +13160)"}
added_mass_sway_yaw:     {value: -6190.0, unit: kg m, source: X&J Table II, note: "a26 = -Y_rdot = -N_vdot (Y_rdot = +6190)"}
added_inertia_roll_yaw:  {value: 4730.0, unit: kg m^2, source: X&J Table II, note: "a46 = -K_rdot = -N_pdot (K_rdot = -4730)"}

# ---------------------------------------------------------------- sail (X&J eqs. 17-23, 30)
air_density:     {value: 1.2, unit: kg/m^3, source: X&J Table II}
sail_area:       {value: 170.0, unit: m^2, source: X&J Table II}
sail_coe_x:      {value: 0.0, unit: m, source: X&J Table II, note: "x_s, used in the omega x r term of the apparent wind (eq. 20)"}
sail_coe_y:      {value: 0.0, unit: m, source: X&J Table II, note: "y_s"}
sail_coe_z:      {value: -11.58, unit: m, source: X&J Table II,
                  note: "z_s: the sail height (centre of effort 11.58 m above the CG, z down); lever arm of M_xs (eq. 23)"}
sail_boom_coe_distance: {value: 0.6, unit: m, source: X&J Table II, note: "x_sm, mast to sail CoE along the boom (eq. 23)"}
mast_x:          {value: 0.3, unit: m, source: X&J Table II, note: "x_m, mast position on the body x axis (eq. 23)"}
sail_aspect_ratio: {value: 3.0, unit: "-", source: X&J Table II,
                  note: "listed by the paper but NOT used: the model adds no induced drag on the sail (X&J code; reference quirk 4)"}
wind_roughness_height: {value: 0.0005, unit: m, source: X&J code,
                  note: "h0 of the log wind profile; for converting a 10 m wind to sail height (U(11.58) = 1.015 U10). The plant itself takes the wind at sail height and applies no profile (the paper has none)."}
wind_reference_height: {value: 11.58, unit: m, source: X&J code,
                  note: "h1, height of the true wind speed fed to the plant (= |z_s|)"}

# ---------------------------------------------------------------- rudder (X&J eqs. 15, 16, 22, 24, 25)
water_density:   {value: 1025.0, unit: kg/m^3, source: X&J Table II}
rudder_area:     {value: 1.17, unit: m^2, source: X&J Table II}
rudder_x:        {value: -8.2, unit: m, source: X&J Table II}
rudder_y:        {value: 0.0, unit: m, source: X&J Table II}
rudder_z:        {value: -0.78, unit: m, source: X&J Table II}
rudder_aspect_ratio: {value: 4.94, unit: "-", source: X&J Table II,
                  note: "effective AR for the induced drag C_L^2/(pi AR) (eq. 22). X&J code: 2 zeta_r d_r^2 / A_r with d_r = 1.9 m, zeta_r = 0.8 gives 4.94, identical."}

# ---------------------------------------------------------------- keel (X&J eqs. 26, 27)
keel_area:       {value: 8.7, unit: m^2, source: X&J Table II}
keel_x:          {value: 0.0, unit: m, source: X&J Table II}
keel_y:          {value: 0.0, unit: m, source: X&J Table II}
keel_z:          {value: -0.58, unit: m, source: X&J Table II}
keel_aspect_ratio: {value: 1.0, unit: "-", source: X&J Table II,
                  note: "X&J code: 2 zeta_k d_k^2 / A_k with d_k = 2.49 m, zeta_k = 0.7 gives 0.998; Table II's 1.0 kept (0.2 % difference in the induced drag)."}

# ---------------------------------------------------------------- hull (X&J eqs. 28, 29)
hull_coe_x:      {value: 0.0, unit: m, source: X&J Table II}
hull_coe_y:      {value: 0.0, unit: m, source: X&J Table II}
hull_coe_z:      {value: -1.18, unit: m, source: X&J Table II}

# ---------------------------------------------------------------- restoring (X&J eq. 13) and damping (eq. 14)
restoring_model: {value: ab, unit: "-", source: X&J eq. (13),
                  note: "ab = a*phi_deg*|phi_deg| + b*phi_deg (odd form of the paper's a*phi^2 + b*phi; the code's a*phi^2 is not odd, reference quirk 2). gm = m g GM_t sin(phi) cos(phi), the controller paper's G(phi)."}
righting_coeff_a: {value: -5.89, unit: N m/deg^2, source: X&J Table II, note: "phi in degrees"}
righting_coeff_b: {value: 8160.0, unit: N m/deg, source: X&J Table II, note: "= 467 530 N m/rad; phi in degrees"}
metacentric_height: {value: 1.84, unit: m, source: derived,
                  note: "transverse GM_t for restoring_model gm: b * 180/pi / (m g) = 467530 / (25900 * 9.81) = 1.84 m (reference section 2)"}
heel_damping:    {value: 120000.0, unit: N m s^2, source: X&J Table II, note: "c in c*phidot*|phidot| (eq. 14), quadratic only"}
yaw_damping:     {value: 20000.0, unit: N m s^2, source: X&J Table II,
                  note: "d in d*psidot*|psidot|*cos(phi) (eq. 14). X&J code uses 50 000. The paper's value is kept because the published regression and Table II belong together; it does not change any steady straight-line state (r = 0), only turning. Override with yaw_damping=50000 to match the code."}

# ---------------------------------------------------------------- moving mass (X&J eqs. 31-33), optional
moving_mass_enabled: {value: false, unit: "-", source: X&J eqs. (31)-(33),
                  note: "off by default: the plant's moving-mass input y_w must then be 0"}
moving_mass_weight: {value: 16000.0, unit: N, source: X&J Table II,
                  note: "m_w (a weight). X&J code: 60 000 N (with the comment 'crew weight 20000'); the paper's value is kept with the paper's y_bmax"}
moving_mass_max_offset: {value: 1.8, unit: m, source: X&J Table II, note: "y_bmax, half beam. X&J code: 3.6 m"}
moving_mass_x:   {value: -8.0, unit: m, source: X&J Table II, note: "x_w"}

# ---------------------------------------------------------------- coefficient tables (X&J code f.m; paper Figs 11-14)
# Sail: 0..180 deg; the full circle is C_L odd, C_D even. Rudder/keel: 0..90 deg; then
# C_L(180-a) = -C_L(a), C_D(180-a) = C_D(a), then odd/even over the full circle (sitl.tables.FoilTable).
sail_aoa_deg:
  value: [0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 85, 90,
          95, 100, 105, 110, 115, 120, 125, 130, 135, 140, 145, 150, 155, 160, 165, 170, 175, 180]
  unit: deg
  source: X&J code
sail_cl:
  value: [0, 0.15, 0.32, 0.48, 0.7, 0.94, 1.15, 1.3, 1.28, 1.15, 1.1, 1.05, 1, 0.9, 0.82, 0.72, 0.68, 0.56, 0.48,
          0.32, 0.21, 0.08, -0.06, -0.18, -0.3, -0.4, -0.53, -0.64, -0.72, -0.84, -0.95, -1.04, -1.1, -1.14, -1.08, -0.76, 0]
  unit: "-"
  source: X&J code
  note: "paper Fig. 11"
sail_cd:
  value: [0.1, 0.12, 0.14, 0.16, 0.19, 0.26, 0.35, 0.46, 0.54, 0.62, 0.7, 0.78, 0.9, 0.98, 1.04, 1.08, 1.16, 1.2, 1.24,
          1.26, 1.28, 1.34, 1.36, 1.37, 1.33, 1.31, 1.28, 1.26, 1.25, 1.2, 1.1, 1.04, 0.88, 0.8, 0.64, 0.38, 0.1]
  unit: "-"
  source: X&J code
  note: "paper Fig. 11"
rudder_aoa_deg:
  value: [0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 85, 90]
  unit: deg
  source: X&J code
rudder_cl:
  value: [0, 0.42, 0.73, 0.95, 1.1, 1.165, 1.18, 1.155, 1.12, 1.065, 1, 0.92, 0.83, 0.72, 0.62, 0.48, 0.33, 0.16, 0]
  unit: "-"
  source: X&J code
  note: "paper Fig. 12"
rudder_cd:
  value: [0, 0.03, 0.06, 0.1, 0.17, 0.3, 0.48, 0.74, 0.98, 1.18, 1.34, 1.5, 1.65, 1.76, 1.89, 1.97, 2.01, 2.05, 2.08]
  unit: "-"
  source: X&J code
  note: "2-D section drag; the induced drag C_L^2/(pi AR_r) is added by the plant (eq. 22)"
keel_aoa_deg:
  value: [0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 85, 90]
  unit: deg
  source: X&J code
keel_cl:
  value: [0, 0.425, 0.74, 0.94, 1.1, 1.17, 1.19, 1.16, 1.12, 1.07, 0.99, 0.92, 0.84, 0.74, 0.63, 0.49, 0.345, 0.185, 0]
  unit: "-"
  source: X&J code
  note: "paper Fig. 13"
keel_cd:
  value: [0, 0.04, 0.07, 0.1, 0.17, 0.3, 0.49, 0.76, 0.98, 1.19, 1.34, 1.5, 1.65, 1.77, 1.88, 1.96, 2.01, 2.05, 2.09]
  unit: "-"
  source: X&J code
  note: "2-D section drag; the induced drag C_L^2/(pi AR_k) is added by the plant (eq. 22)"
hull_speed:
  value: [0, 0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5, 5, 5.5, 6]
  unit: m/s
  source: X&J code
hull_resistance:
  value: [0, 150, 350, 500, 675, 825, 1175, 1400, 2000, 4850, 9850, 18460, 27500]
  unit: N
  source: X&J code
  note: "F_rh(v_ah), paper Fig. 14; PCHIP, extrapolated above 6 m/s (sitl.tables.HullResistance)"
