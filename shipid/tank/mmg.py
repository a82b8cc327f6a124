"""The MMG standard equations of motion (Yasukawa & Yoshimura 2015), 3 DOF, midship origin.

State ``(u, v, r, psi, x, y)``: surge ``u`` and sway ``v`` (m/s) at midship in the body frame,
yaw rate ``r`` (rad/s), heading ``psi`` (rad, clockwise from north), position ``x`` north, ``y``
east (m) of midship. Rudder ``delta`` (rad, positive turns to starboard), propeller revolutions
``n`` (1/s). The equations (Y&Y 2015, Eq. 4):

    (m + m_x) u' - (m + m_y) v r - x_G m r^2 = X_H + X_R + X_P
    (m + m_y) v' + (m + m_x) u r + x_G m r'  = Y_H + Y_R
    (I_zG + x_G^2 m + J_z) r' + x_G m (v' + u r) = N_H + N_R

Hull (v'-r' polynomials, U = sqrt(u^2 + v^2), v' = v/U, r' = r L/U):

    X_H = 0.5 rho L d U^2 (-R'_0 + X'_vv v'^2 + X'_vr v' r' + X'_rr r'^2 + X'_vvvv v'^4)
    Y_H = 0.5 rho L d U^2 (Y'_v v' + Y'_r r' + Y'_vvv v'^3 + Y'_vvr v'^2 r' + Y'_vrr v' r'^2 + Y'_rrr r'^3)
    N_H = 0.5 rho L^2 d U^2 (N'_v v' + ... same terms ...)

Propeller: ``X_P = (1 - t_P) rho n^2 D_P^4 K_T(J_P)``, ``J_P = u (1 - w_P) / (n D_P)``, with
``(1 - w_P) / (1 - w_P0) = 1 + (1 - exp(-C_1 |beta_P|)) (C_2 - 1)``, ``beta_P = beta - x'_P r'``,
``beta = atan(-v/u)``.

Rudder: ``F_N = 0.5 rho A_R U_R^2 f_alpha sin(alpha_R)``, ``alpha_R = delta - atan(v_R / u_R)``,
``v_R = U gamma_R beta_R``, ``beta_R = beta - l'_R r'``,
``u_R = epsilon u_P sqrt(eta (1 + kappa (sqrt(1 + 8 K_T / (pi J_P^2)) - 1))^2 + 1 - eta)``,
``u_P = (1 - w_P) u``; ``X_R = -(1 - t_R) F_N sin(delta)``, ``Y_R = -(1 + a_H) F_N cos(delta)``,
``N_R = -(x_R + a_H x_H) F_N cos(delta)``.

References
----------
Yasukawa, H. & Yoshimura, Y. (2015). Introduction of MMG standard method for ship maneuvering
predictions. J. Mar. Sci. Technol. 20, 37-52.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from shipid.tank.parameters import MMGParameters

__all__ = ["Forces", "forces", "make_derivative", "mass_matrix"]

#: Below this speed (m/s per m of length, i.e. U / L) the non-dimensional hull forces are frozen.
_MIN_SPEED_PER_LENGTH = 1e-3


@dataclass(frozen=True)
class Forces:
    """Force components (N, N m) at one state, for inspection and tests.

    Attributes
    ----------
    hull : tuple of 3 floats
        X_H, Y_H, N_H.
    propeller : float
        X_P.
    rudder : tuple of 3 floats
        X_R, Y_R, N_R.
    rudder_normal_force : float
        F_N, N.
    wake_fraction : float
        w_P at the propeller, -.
    advance_ratio : float
        J_P, -.
    """

    hull: tuple
    propeller: float
    rudder: tuple
    rudder_normal_force: float
    wake_fraction: float
    advance_ratio: float

    @property
    def total(self) -> tuple:
        """(X, Y, N) summed over hull, propeller and rudder."""
        return (
            self.hull[0] + self.propeller + self.rudder[0],
            self.hull[1] + self.rudder[1],
            self.hull[2] + self.rudder[2],
        )


def forces(ship: MMGParameters, u: float, v: float, r: float, delta: float, n: float) -> Forces:
    """Hull, propeller and rudder forces of the MMG model at one state.

    Parameters
    ----------
    ship : MMGParameters
    u, v : float
        Surge and sway speed at midship, m/s.
    r : float
        Yaw rate, rad/s.
    delta : float
        Rudder angle, rad (positive to starboard).
    n : float
        Propeller revolutions, 1/s (positive).

    Returns
    -------
    Forces
    """
    p = ship
    L, d, rho = p.lpp, p.draft, p.rho
    speed = math.hypot(u, v)
    U = max(speed, _MIN_SPEED_PER_LENGTH * L)
    vn = v / U
    rn = r * L / U
    q_force = 0.5 * rho * L * d * U * U
    xh = q_force * (-p.r0 + p.x_vv * vn * vn + p.x_vr * vn * rn + p.x_rr * rn * rn + p.x_vvvv * vn**4)
    yh = q_force * (p.y_v * vn + p.y_r * rn + p.y_vvv * vn**3 + p.y_vvr * vn * vn * rn
                    + p.y_vrr * vn * rn * rn + p.y_rrr * rn**3)
    nh = q_force * L * (p.n_v * vn + p.n_r * rn + p.n_vvv * vn**3 + p.n_vvr * vn * vn * rn
                        + p.n_vrr * vn * rn * rn + p.n_rrr * rn**3)
    beta = math.atan2(-v, u) if speed > 0 else 0.0
    beta_p = beta - p.x_p * rn
    c2 = p.c2_pos if beta_p > 0 else p.c2_neg
    one_minus_wp = (1.0 - p.w_p0) * (1.0 + (1.0 - math.exp(-p.c1 * abs(beta_p))) * (c2 - 1.0))
    u_p = one_minus_wp * u
    j_p = u_p / (n * p.d_p)
    k0, k1, k2 = p.k_t
    kt = k0 + k1 * j_p + k2 * j_p * j_p
    xp = (1.0 - p.t_p) * rho * n * n * p.d_p**4 * kt
    # u_P sqrt(1 + 8 K_T / (pi J^2)) written without the division by J.
    race = math.sqrt(max(u_p * u_p + 8.0 * kt * (n * p.d_p) ** 2 / math.pi, 0.0))
    eta = p.eta
    u_r = p.epsilon * math.sqrt(eta * (u_p + p.kappa * (race - u_p)) ** 2 + (1.0 - eta) * u_p * u_p)
    beta_r = beta - p.l_r * rn
    gamma_r = p.gamma_r_pos if beta_r > 0 else p.gamma_r_neg
    v_r = U * gamma_r * beta_r
    alpha_r = delta - math.atan2(v_r, u_r)
    f_n = 0.5 * rho * p.a_r * (u_r * u_r + v_r * v_r) * p.f_alpha * math.sin(alpha_r)
    xr = -(1.0 - p.t_r) * f_n * math.sin(delta)
    yr = -(1.0 + p.a_h) * f_n * math.cos(delta)
    nr = -(p.x_r + p.a_h * p.x_h) * L * f_n * math.cos(delta)
    return Forces((xh, yh, nh), xp, (xr, yr, nr), f_n, 1.0 - one_minus_wp, j_p)


def mass_matrix(ship: MMGParameters) -> tuple:
    """The rigid-body plus added masses: (m + m_x, m + m_y, x_G m, I_zG + x_G^2 m + J_z), SI."""
    p = ship
    L, d, rho = p.lpp, p.draft, p.rho
    m = p.mass
    half = 0.5 * rho * L * L * d
    mx = p.m_x * half
    my = p.m_y * half
    jz = p.j_z * half * L * L
    izg = m * (p.k_zz * L) ** 2
    return m + mx, m + my, p.x_g * m, izg + p.x_g**2 * m + jz


def make_derivative(ship: MMGParameters, n: float):
    """A lean state-derivative function of the MMG model at constant propeller revolutions.

    Parameters
    ----------
    ship : MMGParameters
    n : float
        Propeller revolutions, 1/s.

    Returns
    -------
    callable
        ``f(u, v, r, psi, delta) -> (du, dv, dr, dpsi, dx, dy)`` in SI units; the same equations
        as :func:`forces` with every constant folded in, for the integrator's inner loop.
    """
    p = ship
    if not (n > 0 and math.isfinite(n)):
        raise ValueError(f"propeller revolutions n must be positive and finite (1/s), got {n!r}")
    L, d, rho = p.lpp, p.draft, p.rho
    m_u, m_v, m_xg, i_z = mass_matrix(p)  # m + m_x, m + m_y, x_G m, I_zG + x_G^2 m + J_z
    det = m_v * i_z - m_xg * m_xg
    inv_vv, inv_vr, inv_rr = i_z / det, -m_xg / det, m_v / det
    u_min = _MIN_SPEED_PER_LENGTH * L
    qf = 0.5 * rho * L * d
    qm = qf * L
    r0, x_vv, x_vr, x_rr, x_vvvv = p.r0, p.x_vv, p.x_vr, p.x_rr, p.x_vvvv
    y_v, y_r, y_vvv, y_vvr, y_vrr, y_rrr = p.y_v, p.y_r, p.y_vvv, p.y_vvr, p.y_vrr, p.y_rrr
    n_v, n_r, n_vvv, n_vvr, n_vrr, n_rrr = p.n_v, p.n_r, p.n_vvv, p.n_vvr, p.n_vrr, p.n_rrr
    x_p, c1, c2_pos, c2_neg, one_w0 = p.x_p, p.c1, p.c2_pos, p.c2_neg, 1.0 - p.w_p0
    nd = n * p.d_p
    k0, k1, k2 = p.k_t
    thrust_k = (1.0 - p.t_p) * rho * n * n * p.d_p**4
    race_k = 8.0 * nd * nd / math.pi
    eps, kappa, eta = p.epsilon, p.kappa, p.eta
    l_r, g_pos, g_neg = p.l_r, p.gamma_r_pos, p.gamma_r_neg
    fn_k = 0.5 * rho * p.a_r * p.f_alpha
    xr_k = -(1.0 - p.t_r)
    yr_k = -(1.0 + p.a_h)
    nr_k = -(p.x_r + p.a_h * p.x_h) * L
    sqrt, atan2, sin, cos, exp = math.sqrt, math.atan2, math.sin, math.cos, math.exp

    def derivative(u, v, r, psi, delta):
        speed = sqrt(u * u + v * v)
        U = speed if speed > u_min else u_min
        vn = v / U
        rn = r * L / U
        U2 = U * U
        vn2 = vn * vn
        rn2 = rn * rn
        xh = qf * U2 * (-r0 + x_vv * vn2 + x_vr * vn * rn + x_rr * rn2 + x_vvvv * vn2 * vn2)
        yh = qf * U2 * (y_v * vn + y_r * rn + y_vvv * vn2 * vn + y_vvr * vn2 * rn
                        + y_vrr * vn * rn2 + y_rrr * rn2 * rn)
        nh = qm * U2 * (n_v * vn + n_r * rn + n_vvv * vn2 * vn + n_vvr * vn2 * rn
                        + n_vrr * vn * rn2 + n_rrr * rn2 * rn)
        beta = atan2(-v, u) if speed > 0.0 else 0.0
        beta_p = beta - x_p * rn
        if c1 != 0.0:
            c2 = c2_pos if beta_p > 0.0 else c2_neg
            u_p = one_w0 * (1.0 + (1.0 - exp(-c1 * abs(beta_p))) * (c2 - 1.0)) * u
        else:
            u_p = one_w0 * u
        j_p = u_p / nd
        kt = k0 + (k1 + k2 * j_p) * j_p
        xp = thrust_k * kt
        race2 = u_p * u_p + race_k * kt
        race = sqrt(race2) if race2 > 0.0 else 0.0
        a = u_p + kappa * (race - u_p)
        u_r = eps * sqrt(eta * a * a + (1.0 - eta) * u_p * u_p)
        beta_r = beta - l_r * rn
        v_r = U * (g_pos if beta_r > 0.0 else g_neg) * beta_r
        f_n = fn_k * (u_r * u_r + v_r * v_r) * sin(delta - atan2(v_r, u_r))
        sd = sin(delta)
        cd = cos(delta)
        fx = xh + xp + xr_k * f_n * sd
        fy = yh + yr_k * f_n * cd
        fz = nh + nr_k * f_n * cd
        du = (fx + m_v * v * r + m_xg * r * r) / m_u
        rhs_v = fy - m_u * u * r
        rhs_r = fz - m_xg * u * r
        dv = inv_vv * rhs_v + inv_vr * rhs_r
        dr = inv_vr * rhs_v + inv_rr * rhs_r
        cp = cos(psi)
        sp = sin(psi)
        return du, dv, dr, r, u * cp - v * sp, u * sp + v * cp

    return derivative
