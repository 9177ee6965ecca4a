"""The 4-DOF sailing-yacht plant of Xiao & Jouffroy (IEEE J. Oceanic Eng. 39(2), 2014).

State ``[x, y, phi, psi, u, v, p, r]``: north (m), east (m), heel (rad, + = to starboard), heading
(rad, clockwise from north), surge and sway (m/s, body frame, THROUGH THE WATER, see below), roll
and yaw rates (rad/s, body frame). Equation numbers "(n)" are those of Xiao & Jouffroy ("X&J"), as
listed in Xiao & Jouffroy (2014), the paper's ref. [11]; values in ``sitl/boats/xj12.yaml``. The model is

    eta_dot = J(eta) nu_r + [current_north, current_east, 0, 0]      (7)-(10), plus current
    M nu_r_dot + C(nu_r) nu_r + D(nu_r, eta) + g(eta) = tau            (6), (12)

(nu_r: see "Current" below) with M = M_RB + M_A, C = C_RB + C_A (35), D = keel (26)-(27) + hull
(28)-(29) + heel/yaw damping (14), g = restoring (13), tau = sail (23) + rudder (24)-(25) + moving
mass (31)-(33) + waves.

Current (not in X&J, whose code reads a current but never uses it; reference quirk 7). The plant
integrates the water-relative velocity nu_r = nu - nu_c, so ``u`` and ``v`` of the state are speeds
through the water and every hydrodynamic term (rudder, keel, hull, added mass) uses them directly.
For a current that is uniform and constant in NED, M_RB nu_dot + C_RB(nu) nu = M_RB nu_r_dot +
C_RB(nu_r) nu_r holds for this C_RB (it depends on r only): the equations keep their form in nu_r.
The current appears in two places: the kinematics add it in NED (the velocity over ground is
J(eta) nu_r + v_c), and the sail's apparent wind uses the velocity over ground, i.e. the air
velocity relative to the water, v_tw - v_c, rotated into the heeled body frame
(R_x(-phi) R_z(-psi), eq. 20).
A sensor that reports velocity over ground must therefore add ``env.current_*`` (as the
``sitl.sensors`` contract says).

Waves: ``env.wave_x, wave_y, wave_k, wave_n`` (body-frame surge/sway forces and roll/yaw moments)
are added to tau.

Performance: the derivative is a closure over precomputed constants (M^-1 included) written in
scalar ``math``; the foil and hull tables are dense linear tables (``sitl.tables``), the foils'
looked up inline in the derivative (``FoilTable.dense_table``; the same operations as
``FoilTable.lookup_function``, tests/test_plant.py compares them).
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

from sitl import accel
from sitl.boat import BoatParams, RESTORING_MODELS
from sitl.tables import FoilTable, HullResistance
from sitl.types import EnvSample

STATE_NAMES = ("north", "east", "heel", "heading", "surge", "sway", "roll_rate", "yaw_rate")
"""Order and meaning of the plant state vector."""


class ApparentWind(NamedTuple):
    """The apparent wind and the boom at one state: what the sensors and the actuator feedback
    need every step, without the forces of :class:`PlantOutputs` (same names, same values)."""

    apparent_wind_speed: float   # |v_aw|, m/s (eq. 20)
    apparent_wind_angle: float   # alpha_aw, rad, model convention (eq. 20)
    sail_angle: float            # delta_s = sat(alpha_aw, +-sheet), rad (eq. 30)


class PlantOutputs(NamedTuple):
    """Derived quantities of one plant state (for sensors, logs, plots and tools).

    Angles in rad, speeds in m/s, forces in N and moments in N m, body frame, acting ON the boat
    (so keel and hull forces are the negatives of their LHS damping terms D_k, D_h).

    Attributes
    ----------
    apparent_wind_speed : float
        |v_aw| at the sail's centre of effort, m/s (eq. 20).
    apparent_wind_angle : float
        alpha_aw = atan2(v_awv, -v_awu), model convention: 0 for a headwind, > 0 when the wind
        comes from port (eq. 20). The anemometer's "from, clockwise" angle is -alpha_aw.
    sail_angle : float
        Boom angle delta_s = sat(alpha_aw, +-sheet) (eq. 30); > 0 = boom to starboard.
    sail_attack_angle : float
        alpha_s = alpha_aw - delta_s (eq. 21).
    rudder_inflow_angle : float
        alpha_ar, direction of the water flow at the rudder (eq. 24).
    rudder_attack_angle : float
        alpha_r = alpha_ar - delta_r for the rudder angle given to :meth:`YachtPlant.outputs`.
    keel_attack_angle : float
        alpha_k of eq. (26) (the keel's leeway angle).
    leeway : float
        lambda = atan2(v cos(phi), u) (eq. 50).
    hull_water_speed : float
        v_ah of eq. (28), m/s.
    sail_force_x, sail_force_y, sail_moment_x, sail_moment_z : float
        F_xs, F_ys, M_xs, M_zs (eq. 23).
    rudder_force_x, rudder_force_y, rudder_moment_x, rudder_moment_z : float
        F_xr, F_yr, M_xr, M_zr (eq. 25).
    keel_force_x, keel_force_y, keel_moment_x, keel_moment_z : float
        -D_k (eq. 27).
    hull_force_x, hull_force_y, hull_moment_x, hull_moment_z : float
        -D_h (eq. 29).
    hull_resistance : float
        F_rh(v_ah), N (eq. 28).
    righting_moment : float
        g_3 of eq. (13) (on the LHS: it opposes the heel), N m.
    """

    apparent_wind_speed: float
    apparent_wind_angle: float
    sail_angle: float
    sail_attack_angle: float
    rudder_inflow_angle: float
    rudder_attack_angle: float
    keel_attack_angle: float
    leeway: float
    hull_water_speed: float
    sail_force_x: float
    sail_force_y: float
    sail_moment_x: float
    sail_moment_z: float
    rudder_force_x: float
    rudder_force_y: float
    rudder_moment_x: float
    rudder_moment_z: float
    keel_force_x: float
    keel_force_y: float
    keel_moment_x: float
    keel_moment_z: float
    hull_force_x: float
    hull_force_y: float
    hull_moment_x: float
    hull_moment_z: float
    hull_resistance: float
    righting_moment: float


def mass_matrix(params: BoatParams) -> list[list[float]]:
    """M = M_RB + M_A of X&J eq. (6), 4x4 in the order [u, v, p, r].

    M_RB = diag(m, m) (+) [[I_xx, -I_xz], [-I_xz, I_zz]];
    M_A = [[a11, 0, 0, 0], [0, a22, a24, a26], [0, a24, a44, a46], [0, a26, a46, a66]].
    """
    b = params
    return [
        [b.mass + b.added_mass_surge, 0.0, 0.0, 0.0],
        [0.0, b.mass + b.added_mass_sway, b.added_mass_sway_roll, b.added_mass_sway_yaw],
        [0.0, b.added_mass_sway_roll, b.inertia_xx + b.added_inertia_roll,
         -b.inertia_xz + b.added_inertia_roll_yaw],
        [0.0, b.added_mass_sway_yaw, -b.inertia_xz + b.added_inertia_roll_yaw,
         b.inertia_zz + b.added_inertia_yaw],
    ]


def _invert_3x3(m: list[list[float]]) -> list[list[float]]:
    """Inverse of a 3x3 matrix by the adjugate (M's sway-roll-yaw block; done once)."""
    (a, b, c), (d, e, f), (g, h, i) = m
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if abs(det) < 1e-12 * max(abs(a * e * i), 1.0):
        raise ValueError("the mass matrix is singular")
    return [
        [(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det],
        [(f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det],
        [(d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det],
    ]


class YachtPlant:
    """Xiao & Jouffroy 4-DOF yacht: derivatives, RK4 step and derived outputs.

    Parameters
    ----------
    params : BoatParams
        Boat parameters (``sitl.boat.load_boat()``).
    restoring : {"ab", "gm"}, optional
        Righting-moment model of eq. (13); default ``params.restoring_model``.
        ``"ab"``: a phi_deg |phi_deg| + b phi_deg, the odd form of X&J's a phi^2 + b phi (the X&J
        code's a phi^2 is not odd; reference quirk 2). ``"gm"``: m g GM_t sin(phi) cos(phi), the
        controller paper's G(phi), with GM_t = ``params.metacentric_height``.

    Notes
    -----
    Inputs of :meth:`derivatives` and :meth:`step`: ``rudder`` delta_r (rad, > 0 turns the boat to
    starboard), ``sheet`` (the maximum boom angle, rad, in [0, pi/2]; the boom luffs to the
    apparent wind, eq. 30), ``env`` (``sitl.types.EnvSample``, held constant over a step) and
    ``moving_mass`` y_w in [-1, 1] (eq. 31-33; must be 0 unless ``params.moving_mass_enabled``).

    ``backend`` (``"python"``, ``"numba"``, ``"auto"`` or None for ``SITL_PLANT_BACKEND``; see
    ``sitl.accel``) runs :meth:`step` either as the pure-Python closures
    or as the same closures compiled by numba, with bit-identical results; :meth:`derivatives`
    and :meth:`outputs` always run in Python.
    """

    def __init__(self, params: BoatParams, restoring: str | None = None,
                 backend: str | None = None) -> None:
        restoring = params.restoring_model if restoring is None else restoring
        if restoring not in RESTORING_MODELS:
            raise ValueError(f"restoring must be one of {RESTORING_MODELS}, got {restoring!r}")
        self.params = params
        self.restoring = restoring
        self.sail_table = FoilTable(params.sail_aoa_deg, params.sail_cl, params.sail_cd, "sail")
        # Rudder and keel: induced drag C_L^2 / (pi AR) added to the section drag (eq. 22).
        self.rudder_table = FoilTable(params.rudder_aoa_deg, params.rudder_cl, params.rudder_cd,
                                      "rudder", aspect_ratio=params.rudder_aspect_ratio)
        self.keel_table = FoilTable(params.keel_aoa_deg, params.keel_cl, params.keel_cd, "keel",
                                    aspect_ratio=params.keel_aspect_ratio)
        self.hull_table = HullResistance(params.hull_speed, params.hull_resistance)
        self.mass_matrix = mass_matrix(params)
        block = _invert_3x3([row[1:] for row in self.mass_matrix[1:]])
        self.inverse_mass_matrix = [
            [1.0 / self.mass_matrix[0][0], 0.0, 0.0, 0.0],
            [0.0] + block[0], [0.0] + block[1], [0.0] + block[2],
        ]
        self.backend = accel.resolve_backend(backend)
        self._rhs = self._build_rhs()
        self._rhs_detail = self._build_rhs(detail=True)
        if self.backend == "numba":
            # The same closures over NumPy tables, compiled into one function (once per boat and
            # process, and kept in numba's disk cache).
            remainder = accel.inlinable(accel.ieee_remainder)
            hull = accel.inlinable(self.hull_table.lookup_function(arrays=True))
            rhs = accel.inlinable(self._build_rhs(arrays=True, remainder=remainder,
                                                  hull_lookup=hull))
            self._step = accel.jit(_build_rk4(rhs, remainder), ("rk4", params, restoring),
                                   RK4_SIGNATURE)
        else:
            self._step = _build_rk4(self._rhs, math.remainder)
        self._apparent_wind = self._build_apparent_wind()

    # ------------------------------------------------------------------ the model
    def _build_rhs(self, detail=False, arrays=False, remainder=math.remainder, hull_lookup=None):
        """Build the derivative closure with every constant bound in a cell variable.

        ``detail``: return ``(derivative, PlantOutputs)`` instead of the derivative. ``arrays``:
        the tables as NumPy arrays (the same values) and ``remainder`` and ``hull_lookup``
        callable from numba, for ``sitl.accel.jit`` (which drops the ``detail`` branch, a
        constant).
        """
        b = self.params
        sin, cos, atan2, sqrt = math.sin, math.cos, math.atan2, math.sqrt
        pi, two_pi = math.pi, 2.0 * math.pi
        # The foil tables' lookups (sitl.tables.FoilTable.lookup_function) are inlined below, the
        # same operations without a call and a tuple per lookup (12 lookups per RK4 step).
        sail_rows, sail_inv_step, sail_last = self.sail_table.dense_table(arrays)
        rudder_rows, rudder_inv_step, rudder_last = self.rudder_table.dense_table(arrays)
        keel_rows, keel_inv_step, keel_last = self.keel_table.dense_table(arrays)
        # The hull table's dense part is inlined too (HullResistance.dense_table); beyond the
        # table's last speed the closure extrapolates.
        if hull_lookup is None:
            hull_lookup = self.hull_table.lookup_function(arrays)
        hull_base, hull_slope, hull_inv_step, hull_intervals, hull_end = \
            self.hull_table.dense_table(arrays)
        hull_last = hull_intervals - 1
        # M^-1 (constant): row 0 is 1/(m + a11); rows 1..3 couple v, p, r.
        inv = self.inverse_mass_matrix
        inv_surge = inv[0][0]
        i11, i12, i13 = inv[1][1], inv[1][2], inv[1][3]
        i21, i22, i23 = inv[2][1], inv[2][2], inv[2][3]
        i31, i32, i33 = inv[3][1], inv[3][2], inv[3][3]
        mass = b.mass
        a11, a22 = b.added_mass_surge, b.added_mass_sway
        a24, a26 = b.added_mass_sway_roll, b.added_mass_sway_yaw
        # Sail (15), (20), (23)
        sail_q = 0.5 * b.air_density * b.sail_area  # 1/2 rho_a A_s, kg/m
        xs, ys, zs = b.sail_coe_x, b.sail_coe_y, b.sail_coe_z
        sail_lever = abs(zs)  # |z_s| of M_xs (23)
        boom_coe = b.sail_boom_coe_distance  # x_sm
        mast_x = b.mast_x  # x_m
        # Rudder (15), (24), (25)
        rudder_q = 0.5 * b.water_density * b.rudder_area  # 1/2 rho_w A_r, kg/m
        xr, yr, zr = b.rudder_x, b.rudder_y, b.rudder_z
        # Keel (26), (27)
        keel_q = 0.5 * b.water_density * b.keel_area  # 1/2 rho_w A_k, kg/m
        xk, yk, zk = b.keel_x, b.keel_y, b.keel_z
        # Hull (28), (29)
        xh, yh, zh = b.hull_coe_x, b.hull_coe_y, b.hull_coe_z
        # Damping (14) and restoring (13)
        heel_damping, yaw_damping = b.heel_damping, b.yaw_damping
        use_gm = self.restoring == "gm"
        deg = 180.0 / math.pi
        righting_a, righting_b = b.righting_coeff_a, b.righting_coeff_b  # N m/deg^2, N m/deg
        gm_moment = b.mass * b.gravity * b.metacentric_height  # m g GM_t, N m
        # Moving mass (31)-(33)
        moving_enabled = b.moving_mass_enabled
        moving_roll = b.moving_mass_weight * b.moving_mass_max_offset  # m_w y_bmax, N m
        moving_yaw = b.moving_mass_weight * b.moving_mass_x  # m_w x_w, N m

        def rhs(phi, psi, u, v, p, r, rudder, sheet, sin_sheet, cos_sheet, air_north, air_east,
                current_north, current_east, wave_x, wave_y, wave_k, wave_n, moving_mass):
            """State derivative (a tuple) at the state but the position (north and east, on
            which nothing depends); air_* = true wind minus current (NED, m/s); sin_sheet,
            cos_sheet = sin and cos of the sheet, for a boom at +-sheet (held over a step)."""
            cos_phi = cos(phi)
            cos_psi = cos(psi)
            sin_psi = sin(psi)

            # --- sail: apparent wind (17)-(20), air relative to the water in the heeled frame
            awu = air_north * cos_psi + air_east * sin_psi - u + r * ys
            awv = (air_east * cos_psi - air_north * sin_psi) * cos_phi - v - r * xs + p * zs
            wind_speed = sqrt(awu * awu + awv * awv)
            alpha_aw = atan2(awv, -awu)
            # luffing (30): delta_s = sat(alpha_aw, +-sheet); sin and cos of delta_s for (23)
            # (sin is odd and cos even, exactly, in IEEE libm implementations: the identity test
            # holds the -sheet branch to the direct sin(-sheet), cos(-sheet)).
            if alpha_aw > sheet:
                delta_s = sheet
                sin_delta_s = sin_sheet
                cos_delta_s = cos_sheet
            elif alpha_aw < -sheet:
                delta_s = -sheet
                sin_delta_s = -sin_sheet
                cos_delta_s = cos_sheet
            else:
                delta_s = alpha_aw
                sin_delta_s = sin(delta_s)
                cos_delta_s = cos(delta_s)
            # C_L, C_D at the attack angle alpha_s (21): odd and even, the table at |alpha_s|
            attack = alpha_aw - delta_s
            if attack > pi or attack < -pi:
                attack = remainder(attack, two_pi)
            position = (-attack if attack < 0.0 else attack) * sail_inv_step
            index = int(position)
            if index > sail_last:
                index = sail_last
            fraction = position - index
            cl, cl_step, cd, cd_step = sail_rows[index]
            cl += fraction * cl_step
            if attack < 0.0:
                cl = -cl
            cd += fraction * cd_step
            # (15), (23): F_xs = L sin(a_aw) - D cos(a_aw), F_ys = L cos(a_aw) + D sin(a_aw),
            # with L, D = 1/2 rho A V^2 C and sin(a_aw) = awv/V, cos(a_aw) = -awu/V.
            k = sail_q * wind_speed
            fxs = k * (cl * awv + cd * awu)
            fys = k * (cd * awv - cl * awu)
            mxs = fys * sail_lever  # M_xs = F_ys |z_s| (23)
            # M_zs = -F_xs x_sm sin(delta_s) + F_ys (x_m - x_sm cos(delta_s)) (23)
            mzs = -fxs * boom_coe * sin_delta_s + fys * (mast_x - boom_coe * cos_delta_s)

            # --- rudder (24), (25): water at the rudder; attack angle alpha_r = alpha_ar - delta_r
            aru = -u + r * yr
            arv = -v - r * xr + p * zr
            alpha_ar = atan2(arv, -aru)
            attack = alpha_ar - rudder
            if attack > pi or attack < -pi:
                attack = remainder(attack, two_pi)
            position = (-attack if attack < 0.0 else attack) * rudder_inv_step
            index = int(position)
            if index > rudder_last:
                index = rudder_last
            fraction = position - index
            cl, cl_step, cd, cd_step = rudder_rows[index]
            cl += fraction * cl_step
            if attack < 0.0:
                cl = -cl
            cd += fraction * cd_step
            k = rudder_q * sqrt(aru * aru + arv * arv)
            fxr = k * (cl * arv + cd * aru)  # F_xr = L_r sin(a_ar) - D_r cos(a_ar)
            fyr = k * (cd * arv - cl * aru)  # F_yr = L_r cos(a_ar) + D_r sin(a_ar)
            mxr = -zr * fyr  # M_xr, signed r x F (= F_yr |z_r|, z_r < 0) (25)
            mzr = xr * fyr - yr * fxr  # M_zr, signed r x F (= -F_yr |x_r|, x_r < 0) (25)

            # --- keel (26), (27): force on the boat F_k; on the LHS, D_k = -[F_k, r_k x F_k]
            aku = -u + r * yk
            akv = -v - r * xk + p * zk
            alpha_k = atan2(akv, -aku)  # in [-pi, pi]: no wrap
            position = (-alpha_k if alpha_k < 0.0 else alpha_k) * keel_inv_step
            index = int(position)
            if index > keel_last:
                index = keel_last
            fraction = position - index
            cl, cl_step, cd, cd_step = keel_rows[index]
            cl += fraction * cl_step
            if alpha_k < 0.0:
                cl = -cl
            cd += fraction * cd_step
            k = keel_q * sqrt(aku * aku + akv * akv)
            fxk = k * (cl * akv + cd * aku)  # L_k sin(a_k) - D_k cos(a_k)
            fyk = k * (cd * akv - cl * aku)  # L_k cos(a_k) + D_k sin(a_k)
            mxk = -zk * fyk  # signed form of (L cos + D sin)|z_k| with z_k < 0 (27)
            mzk = xk * fyk - yk * fxk  # signed r x F (27); 0 for x_k = y_k = 0

            # --- hull, "extended keel" (28), (29), velocities of the hull CoE as in the paper
            # (the X&J code takes v_ah from the keel velocities; reference quirk 1).
            ahx = -u + r * yh
            ahy = (-v - r * xh + p * zh) / cos_phi
            hull_speed = sqrt(ahx * ahx + ahy * ahy)
            if hull_speed > 0.0:
                if hull_speed < hull_end:  # F_rh(v_ah) from the dense table (28)
                    position = hull_speed * hull_inv_step
                    index = int(position)
                    if index > hull_last:
                        index = hull_last
                    hull_force = hull_base[index] + (position - index) * hull_slope[index]
                else:  # beyond the table: the extrapolation of HullResistance.force
                    hull_force = hull_lookup(hull_speed)
                # cos(a_ah) = -ahx/v_ah, sin(a_ah) = ahy/v_ah; D_h = [F cos, -F sin cos(phi), ..]
                fxh = hull_force * ahx / hull_speed  # -D_h1
                fyh = hull_force * ahy / hull_speed * cos_phi  # -D_h2
            else:
                hull_force = fxh = fyh = 0.0
            mxh = -zh * fyh  # -D_h3 = -(-F sin(a) cos(phi)) |z_h|, signed (29)
            # -D_h4, signed r x F (29). The paper's F sin(a) cos(phi) |x_h| is the same for
            # x_h <= 0 (and 0 for this yacht's x_h = y_h = 0); the signed form holds for x_h > 0.
            mzh = xh * fyh - yh * fxh

            # --- heel and yaw damping (14), with phi_dot = p and psi_dot = r cos(phi)
            psi_dot = r * cos_phi
            roll_damping = heel_damping * p * abs(p)
            yaw_damping_moment = yaw_damping * psi_dot * abs(psi_dot) * cos_phi

            # --- restoring (13)
            if use_gm:
                righting = gm_moment * sin(phi) * cos_phi  # m g GM_t sin(phi) cos(phi)
            else:
                phi_deg = phi * deg
                righting = righting_a * phi_deg * abs(phi_deg) + righting_b * phi_deg

            # --- moving mass (31)-(33): M_xw = y_w m_w y_bmax cos(phi), M_zw = y_w m_w x_w sin(phi)
            if moving_mass != 0.0:
                if not moving_enabled:
                    raise ValueError("moving_mass input given but moving_mass_enabled is false")
                tau_roll_w = moving_mass * moving_roll * cos_phi
                tau_yaw_w = moving_mass * moving_yaw * sin(phi)
            else:
                tau_roll_w = tau_yaw_w = 0.0

            # --- Coriolis (6), (35): C_RB nu = [-m r v, m r u, 0, 0];
            # C_A nu = [-(a22 v + a24 p + a26 r) r, a11 u r, 0, (a22 v + a24 p + a26 r) u - a11 u v]
            sway_momentum = a22 * v + a24 * p + a26 * r
            coriolis_x = -mass * r * v - sway_momentum * r
            coriolis_y = mass * r * u + a11 * u * r
            coriolis_n = sway_momentum * u - a11 * u * v

            # --- M nu_dot = tau - C nu - D - g (12)
            rhs_x = fxs + fxr + fxk + fxh + wave_x - coriolis_x
            rhs_y = fys + fyr + fyk + fyh + wave_y - coriolis_y
            rhs_k = (mxs + mxr + mxk + mxh + wave_k + tau_roll_w - roll_damping - righting)
            rhs_n = (mzs + mzr + mzk + mzh + wave_n + tau_yaw_w - coriolis_n
                     - yaw_damping_moment)
            derivative = (
                u * cos_psi - v * sin_psi * cos_phi + current_north,  # (7) + current
                u * sin_psi + v * cos_psi * cos_phi + current_east,  # (8) + current
                p,  # (9)
                psi_dot,  # (10)
                inv_surge * rhs_x,
                i11 * rhs_y + i12 * rhs_k + i13 * rhs_n,
                i21 * rhs_y + i22 * rhs_k + i23 * rhs_n,
                i31 * rhs_y + i32 * rhs_k + i33 * rhs_n,
            )
            if not detail:
                return derivative
            return derivative, PlantOutputs(
                apparent_wind_speed=wind_speed, apparent_wind_angle=alpha_aw,
                sail_angle=delta_s, sail_attack_angle=alpha_aw - delta_s,
                rudder_inflow_angle=alpha_ar,
                rudder_attack_angle=math.remainder(alpha_ar - rudder, 2.0 * math.pi),
                keel_attack_angle=alpha_k, leeway=atan2(v * cos_phi, u),
                hull_water_speed=hull_speed,
                sail_force_x=fxs, sail_force_y=fys, sail_moment_x=mxs, sail_moment_z=mzs,
                rudder_force_x=fxr, rudder_force_y=fyr, rudder_moment_x=mxr, rudder_moment_z=mzr,
                keel_force_x=fxk, keel_force_y=fyk, keel_moment_x=mxk, keel_moment_z=mzk,
                hull_force_x=fxh, hull_force_y=fyh, hull_moment_x=mxh, hull_moment_z=mzh,
                hull_resistance=hull_force, righting_moment=righting,
            )

        return rhs

    def _build_apparent_wind(self):
        """The sail's apparent wind and boom angle alone, the same expressions as in the
        derivative (17)-(20), (30), so the values are identical to :meth:`outputs`'."""
        b = self.params
        sin, cos, atan2, sqrt = math.sin, math.cos, math.atan2, math.sqrt
        xs, ys, zs = b.sail_coe_x, b.sail_coe_y, b.sail_coe_z
        # ApparentWind(...) through tuple.__new__: the same NamedTuple without its Python-level
        # __new__ (about 1.5k instructions less per call; it runs every physics step).
        new_tuple = tuple.__new__

        def apparent_wind(state, sheet, env):
            _, _, phi, psi, u, v, p, r = state
            wind_speed, wind_toward, current_north, current_east, _, _, _, _ = env
            air_north = wind_speed * cos(wind_toward) - current_north
            air_east = wind_speed * sin(wind_toward) - current_east
            cos_phi = cos(phi)
            cos_psi = cos(psi)
            sin_psi = sin(psi)
            awu = air_north * cos_psi + air_east * sin_psi - u + r * ys
            awv = (air_east * cos_psi - air_north * sin_psi) * cos_phi - v - r * xs + p * zs
            alpha_aw = atan2(awv, -awu)
            if alpha_aw > sheet:
                delta_s = sheet
            elif alpha_aw < -sheet:
                delta_s = -sheet
            else:
                delta_s = alpha_aw
            return new_tuple(ApparentWind, (sqrt(awu * awu + awv * awv), alpha_aw, delta_s))

        return apparent_wind

    # ------------------------------------------------------------------ public API
    def apparent_wind(self, state: Sequence[float], sheet: float,
                      env: EnvSample) -> ApparentWind:
        """Apparent wind speed and angle at the sail and the boom angle (the first fields of
        :meth:`outputs`, with the same values, at a fraction of its cost)."""
        return self._apparent_wind(state, sheet, env)

    def derivatives(self, state: Sequence[float], rudder: float, sheet: float, env: EnvSample,
                    moving_mass: float = 0.0) -> list[float]:
        """Time derivative of the state.

        Parameters
        ----------
        state : sequence of 8 float
            ``[x, y, phi, psi, u, v, p, r]`` (m, m, rad, rad, m/s, m/s, rad/s, rad/s); u, v through
            the water.
        rudder : float
            Rudder angle delta_r, rad (> 0 turns to starboard).
        sheet : float
            Maximum sail angle (sheet), rad, in [0, pi/2].
        env : EnvSample
            True wind at sail height (speed, blows-toward angle), current (NED), wave loads.
        moving_mass : float, optional
            Moving-mass position y_w in [-1, 1] (eqs. 31-33); default 0.

        Returns
        -------
        list of 8 float
            ``[x_dot, y_dot, phi_dot, psi_dot, u_dot, v_dot, p_dot, r_dot]``.
        """
        wind_speed, wind_toward, current_north, current_east, wave_x, wave_y, wave_k, wave_n = env
        _, _, phi, psi, u, v, p, r = state
        return list(self._rhs(phi, psi, u, v, p, r, rudder, sheet, math.sin(sheet),
                              math.cos(sheet),
                              wind_speed * math.cos(wind_toward) - current_north,
                              wind_speed * math.sin(wind_toward) - current_east,
                              current_north, current_east, wave_x, wave_y, wave_k, wave_n,
                              moving_mass))

    def step(self, state: Sequence[float], rudder: float, sheet: float, env: EnvSample,
             dt: float, moving_mass: float = 0.0) -> list[float]:
        """Advance the state by one fixed step of the classical 4th-order Runge-Kutta method.

        The inputs and ``env`` are held constant over the step (zero-order hold). The returned
        heading is wrapped to [-pi, pi].

        Parameters
        ----------
        state, rudder, sheet, env, moving_mass
            As for :meth:`derivatives`.
        dt : float
            Step, s (the simulator's default is 0.05 s).

        Returns
        -------
        list of 8 float
            The state at t + dt.
        """
        x0, x1, x2, x3, x4, x5, x6, x7 = state
        wind_speed, wind_toward, current_north, current_east, wave_x, wave_y, wave_k, wave_n = env
        return list(self._step(x0, x1, x2, x3, x4, x5, x6, x7, rudder, sheet, wind_speed,
                               wind_toward, current_north, current_east, wave_x, wave_y, wave_k,
                               wave_n, moving_mass, dt))

    def outputs(self, state: Sequence[float], sheet: float, env: EnvSample,
                rudder: float = 0.0, moving_mass: float = 0.0) -> PlantOutputs:
        """Apparent wind, sail and foil angles and the force components at one state.

        Parameters
        ----------
        state, sheet, env
            As for :meth:`derivatives`.
        rudder : float, optional
            Rudder angle, rad; only the rudder attack angle and the rudder forces depend on it.
            Default 0 (the contract's three-argument call gives the apparent wind and sail values,
            which do not depend on the rudder).
        moving_mass : float, optional
            y_w; does not change any output field (accepted for symmetry with ``derivatives``).

        Returns
        -------
        PlantOutputs
        """
        wind_speed, wind_toward, current_north, current_east, wave_x, wave_y, wave_k, wave_n = env
        _, _, phi, psi, u, v, p, r = state
        _, outputs = self._rhs_detail(phi, psi, u, v, p, r, rudder, sheet, math.sin(sheet),
                               math.cos(sheet),
                               wind_speed * math.cos(wind_toward) - current_north,
                               wind_speed * math.sin(wind_toward) - current_east,
                               current_north, current_east, wave_x, wave_y, wave_k, wave_n,
                               moving_mass)
        return outputs


RK4_SIGNATURE = "UniTuple(float64, 8)(" + ", ".join(["float64"] * 20) + ")"
"""numba signature of the step built by :func:`_build_rk4`: 20 floats in, the state out."""


def _build_rk4(rhs, remainder):
    """The classical 4th-order Runge-Kutta step over ``rhs`` (a closure, valid numba code).

    ``rk4(x0, .., x7, rudder, sheet, wind_speed, wind_toward, current_north, current_east,
    wave_x, wave_y, wave_k, wave_n, moving_mass, dt)`` returns the state at t + dt as a tuple,
    the heading wrapped to [-pi, pi] by ``remainder`` (``math.remainder`` or, compiled,
    ``sitl.accel.ieee_remainder``, the same exact function).
    """
    sin, cos = math.sin, math.cos
    pi, two_pi = math.pi, 2.0 * math.pi

    def rk4(x0, x1, x2, x3, x4, x5, x6, x7, rudder, sheet, wind_speed, wind_toward,
            current_north, current_east, wave_x, wave_y, wave_k, wave_n, moving_mass, dt):
        air_north = wind_speed * cos(wind_toward) - current_north
        air_east = wind_speed * sin(wind_toward) - current_east
        sin_sheet = sin(sheet)
        cos_sheet = cos(sheet)
        half = 0.5 * dt
        # Nothing depends on the position (x0, x1): the stages pass the other six components,
        # and only the final sums use the position rates a0..d0, a1..d1.
        a0, a1, a2, a3, a4, a5, a6, a7 = rhs(
            x2, x3, x4, x5, x6, x7,
            rudder, sheet, sin_sheet, cos_sheet, air_north, air_east, current_north,
            current_east, wave_x, wave_y, wave_k, wave_n, moving_mass)
        b0, b1, b2, b3, b4, b5, b6, b7 = rhs(
            x2 + half * a2, x3 + half * a3, x4 + half * a4, x5 + half * a5, x6 + half * a6,
            x7 + half * a7,
            rudder, sheet, sin_sheet, cos_sheet, air_north, air_east, current_north,
            current_east, wave_x, wave_y, wave_k, wave_n, moving_mass)
        c0, c1, c2, c3, c4, c5, c6, c7 = rhs(
            x2 + half * b2, x3 + half * b3, x4 + half * b4, x5 + half * b5, x6 + half * b6,
            x7 + half * b7,
            rudder, sheet, sin_sheet, cos_sheet, air_north, air_east, current_north,
            current_east, wave_x, wave_y, wave_k, wave_n, moving_mass)
        d0, d1, d2, d3, d4, d5, d6, d7 = rhs(
            x2 + dt * c2, x3 + dt * c3, x4 + dt * c4, x5 + dt * c5, x6 + dt * c6, x7 + dt * c7,
            rudder, sheet, sin_sheet, cos_sheet, air_north, air_east, current_north,
            current_east, wave_x, wave_y, wave_k, wave_n, moving_mass)
        sixth = dt / 6.0
        heading = x3 + sixth * (a3 + 2.0 * (b3 + c3) + d3)
        if heading > pi or heading < -pi:
            heading = remainder(heading, two_pi)
        return (
            x0 + sixth * (a0 + 2.0 * (b0 + c0) + d0),
            x1 + sixth * (a1 + 2.0 * (b1 + c1) + d1),
            x2 + sixth * (a2 + 2.0 * (b2 + c2) + d2),
            heading,
            x4 + sixth * (a4 + 2.0 * (b4 + c4) + d4),
            x5 + sixth * (a5 + 2.0 * (b5 + c5) + d5),
            x6 + sixth * (a6 + 2.0 * (b6 + c6) + d6),
            x7 + sixth * (a7 + 2.0 * (b7 + c7) + d7),
        )

    return rk4
