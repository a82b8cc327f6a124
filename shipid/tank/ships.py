"""Coefficient sets of the virtual tank: one dataclass per published set, every field with its unit.

Two sets are carried, as SPEC.md section 3 gives them:

- :class:`KVLCC2L7`: the KVLCC2 L7 model of Yasukawa & Yoshimura (2015), at model scale
  (Lpp 7.00 m, scale 1:45.714), hull forces in the v'-r' form.
- :class:`KCS`: the KCS at full scale (Lpp 230 m) with hull forces in the beta-r' form of
  Yoshimura et al. (SIMMAN 2008), simulated at the SIMMAN 2020 model scale 1:37.89
  (Lpp 6.0702 m) by Froude similarity.

Both reduce to one :class:`~shipid.tank.parameters.MMGParameters` (the Y&Y 2015 v'-r' set at the
scale simulated), which is the only thing :mod:`shipid.tank.mmg` reads; :data:`SHIPS` holds them
by name and :func:`get_ship` finds one. Non-dimensional coefficients follow Y&Y 2015:
forces by ``0.5 rho L d U^2``, moments by ``0.5 rho L^2 d U^2``, ``v' = v_m / U``,
``r' = r L / U``, masses by ``0.5 rho L^2 d`` and the yaw added moment by ``0.5 rho L^4 d``.

References
----------
Yasukawa, H. & Yoshimura, Y. (2015). Introduction of MMG standard method for ship maneuvering
predictions. J. Mar. Sci. Technol. 20, 37-52.

Yoshimura, Y. et al. (2008). Analysis of steady hydrodynamic force components and prediction of
manoeuvring ship motion with KVLCC1, KVLCC2 and KCS. SIMMAN 2008 workshop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from shipid.records.scaling import G
from shipid.tank.parameters import DEG, MMGParameters

__all__ = ["get_ship", "KCS", "KVLCC2L7", "SHIPS"]


@dataclass(frozen=True)
class KVLCC2L7:
    """KVLCC2 L7 model (Yasukawa & Yoshimura 2015, Tables 1-4), model scale 1:45.714.

    Attributes
    ----------
    lpp : float
        7.00 m.
    breadth : float
        1.27 m.
    draft : float
        0.46 m.
    volume : float
        3.27 m^3.
    x_g : float
        0.25 m forward of midship.
    k_zz : float
        0.25 (fraction of L).
    scale : float
        45.714 (full scale Lpp 320 m).
    m_x, m_y, j_z : float
        0.022, 0.223, 0.011 (-).
    r0, x_vv, x_vr, x_rr, x_vvvv : float
        0.022, -0.040, 0.002, 0.011, 0.771 (-).
    y_v, y_r, y_vvv, y_vvr, y_vrr, y_rrr : float
        -0.315, 0.083, -1.607, 0.379, -0.391, 0.008 (-).
    n_v, n_r, n_vvv, n_vvr, n_vrr, n_rrr : float
        -0.137, -0.049, -0.030, -0.294, 0.055, -0.013 (-).
    d_p : float
        0.216 m.
    t_p, w_p0 : float
        0.220, 0.40 (-).
    k_t : tuple
        (0.2931, -0.2753, -0.1385): K_T = 0.2931 - 0.2753 J - 0.1385 J^2 (-).
    x_p : float
        -0.48 (fraction of L).
    c1, c2_pos, c2_neg : float
        2.0, 1.6 (beta_P > 0), 1.1 (beta_P < 0) (-).
    h_r : float
        0.345 m.
    a_r : float
        0.0539 m^2.
    t_r, a_h, x_h, x_r : float
        0.387, 0.312, -0.464, -0.5 (-).
    gamma_r_neg, gamma_r_pos : float
        0.395 (beta_R < 0), 0.640 (beta_R > 0) (-).
    l_r, epsilon, kappa : float
        -0.710, 1.09, 0.50 (-).
    f_alpha : float
        2.747 1/rad.
    u0 : float
        1.179 m/s (Fn 0.142).
    rudder_rate_deg_s : float
        15.68 deg/s (2.32 deg/s full scale).
    rudder_limit_deg : float
        35 deg.
    rho : float
        1000 kg/m^3 (fresh-water basin).
    """

    lpp: float = 7.00
    breadth: float = 1.27
    draft: float = 0.46
    volume: float = 3.27
    x_g: float = 0.25
    k_zz: float = 0.25
    scale: float = 320.0 / 7.0
    m_x: float = 0.022
    m_y: float = 0.223
    j_z: float = 0.011
    r0: float = 0.022
    x_vv: float = -0.040
    x_vr: float = 0.002
    x_rr: float = 0.011
    x_vvvv: float = 0.771
    y_v: float = -0.315
    y_r: float = 0.083
    y_vvv: float = -1.607
    y_vvr: float = 0.379
    y_vrr: float = -0.391
    y_rrr: float = 0.008
    n_v: float = -0.137
    n_r: float = -0.049
    n_vvv: float = -0.030
    n_vvr: float = -0.294
    n_vrr: float = 0.055
    n_rrr: float = -0.013
    d_p: float = 0.216
    t_p: float = 0.220
    w_p0: float = 0.40
    k_t: tuple = (0.2931, -0.2753, -0.1385)
    x_p: float = -0.48
    c1: float = 2.0
    c2_pos: float = 1.6
    c2_neg: float = 1.1
    h_r: float = 0.345
    a_r: float = 0.0539
    t_r: float = 0.387
    a_h: float = 0.312
    x_h: float = -0.464
    x_r: float = -0.5
    gamma_r_neg: float = 0.395
    gamma_r_pos: float = 0.640
    l_r: float = -0.710
    epsilon: float = 1.09
    kappa: float = 0.50
    f_alpha: float = 2.747
    u0: float = 1.179
    rudder_rate_deg_s: float = 15.68
    rudder_limit_deg: float = 35.0
    rho: float = 1000.0

    def to_mmg(self) -> MMGParameters:
        """The set as :class:`MMGParameters` at its own (model) scale."""
        same = {f.name for f in fields(MMGParameters)} & {f.name for f in fields(self)}
        return MMGParameters(
            name="KVLCC2",
            rudder_rate=self.rudder_rate_deg_s * DEG,
            rudder_limit=self.rudder_limit_deg * DEG,
            **{k: getattr(self, k) for k in same},
        )


@dataclass(frozen=True)
class KCS:
    """KCS at full scale, hull forces in the beta-r' form (Yoshimura et al., SIMMAN 2008).

    The published hull polynomial is in the drift angle beta = -atan(v/u); with v' = -beta
    (small angles) every odd power of beta flips sign when it is written in v'. The coefficients
    ``(X_br - m_y)`` and ``(Y_r - m_x)`` include the added-mass terms of the Y&Y 2015 equations
    (``m'_y v' r'`` in surge and ``-m'_x u' r'`` in sway, u' ~ 1); :meth:`to_mmg` takes them out,
    so that X'_vr = -(X_br - m_y) - m'_y and Y'_r = (Y_r - m_x) + m'_x.

    Attributes
    ----------
    lpp : float
        230.0 m.
    breadth : float
        32.2 m.
    draft : float
        10.8 m.
    block_coefficient : float
        0.651 (-); volume = Cb L B d.
    x_g : float
        -3.404 m (aft of midship).
    k_zz : float
        0.25 (fraction of L).
    m_x, m_y, j_z : float
        0.00627, 0.1552, 0.00927 (-).
    x0, x_bb, x_br_m_my, x_rr, x_bbbb : float
        X0 -0.0167, X_bb -0.0549, (X_br - m_y) -0.1084, X_rr -0.0120, X_bbbb -0.0417 (-).
    y_b, y_r_m_mx, y_bbb, y_bbr, y_brr, y_rrr : float
        0.2252, 0.0398, 1.7179, -0.4832, 0.8341, -0.0050 (-).
    n_b, n_r, n_bbb, n_bbr, n_brr, n_rrr : float
        0.1111, -0.0465, 0.1752, -0.6168, 0.0512, -0.0387 (-).
    d_p : float
        7.9 m.
    one_minus_w_p : float
        1 - w_P = 0.645 (-), constant (no wake-change model is published for this set).
    one_minus_t_p : float
        1 - t_P = 0.793 (-).
    k_t : tuple
        (0.5228, -0.4390, -0.0609): K_T = 0.5228 - 0.4390 J - 0.0609 J^2 (-).
    x_p : float
        -0.4565 (fraction of L).
    one_minus_t_r : float
        1 - t_R = 0.742 (-).
    a_h, x_h, x_r : float
        0.361, -0.436, -0.5 (-).
    epsilon, eta, kappa, l_r : float
        0.956, 0.7979 (D_P / H_R), 0.633, -0.755 (-).
    gamma_r_pos, gamma_r_neg : float
        0.492 (beta_R > 0), 0.338 (beta_R < 0) (-).
    rudder_area_ratio : float
        54.86: A_R = L d / 54.86, m^2.
    aspect_ratio : float
        2.164 (-); f_alpha = 6.13 Lambda / (Lambda + 2.25), 1/rad.
    fn : float
        Froude number of the approach, 0.26 (-): 12.35 m/s at full scale.
    n_rpm : float
        115.5 rpm, the published propeller revolutions at the approach speed (full scale).
    rudder_rate_deg_s : float
        2.32 deg/s full scale (14.28 deg/s at 1:37.89).
    rudder_limit_deg : float
        35 deg.
    model_scale : float
        37.89: the SIMMAN 2020 free-running model (Lpp 6.0702 m, 2.006 m/s) the tank simulates.
    rho : float
        1025 kg/m^3.
    """

    lpp: float = 230.0
    breadth: float = 32.2
    draft: float = 10.8
    block_coefficient: float = 0.651
    x_g: float = -3.404
    k_zz: float = 0.25
    m_x: float = 0.00627
    m_y: float = 0.1552
    j_z: float = 0.00927
    x0: float = -0.0167
    x_bb: float = -0.0549
    x_br_m_my: float = -0.1084
    x_rr: float = -0.0120
    x_bbbb: float = -0.0417
    y_b: float = 0.2252
    y_r_m_mx: float = 0.0398
    y_bbb: float = 1.7179
    y_bbr: float = -0.4832
    y_brr: float = 0.8341
    y_rrr: float = -0.0050
    n_b: float = 0.1111
    n_r: float = -0.0465
    n_bbb: float = 0.1752
    n_bbr: float = -0.6168
    n_brr: float = 0.0512
    n_rrr: float = -0.0387
    d_p: float = 7.9
    one_minus_w_p: float = 0.645
    one_minus_t_p: float = 0.793
    k_t: tuple = (0.5228, -0.4390, -0.0609)
    x_p: float = -0.4565
    one_minus_t_r: float = 0.742
    a_h: float = 0.361
    x_h: float = -0.436
    x_r: float = -0.5
    epsilon: float = 0.956
    eta: float = 0.7979
    kappa: float = 0.633
    l_r: float = -0.755
    gamma_r_pos: float = 0.492
    gamma_r_neg: float = 0.338
    rudder_area_ratio: float = 54.86
    aspect_ratio: float = 2.164
    fn: float = 0.26
    n_rpm: float = 115.5
    rudder_rate_deg_s: float = 2.32
    rudder_limit_deg: float = 35.0
    model_scale: float = 37.89
    rho: float = 1025.0

    @property
    def u0_full_scale(self) -> float:
        """Approach speed at full scale Fn sqrt(g L), m/s (12.35 m/s)."""
        return self.fn * math.sqrt(G * self.lpp)

    def to_mmg(self, scale: float | None = None) -> MMGParameters:
        """The set as :class:`MMGParameters` in the v'-r' form, at ``scale`` (default: the model).

        Parameters
        ----------
        scale : float, optional
            Target scale ratio; 1.0 gives full scale, None the SIMMAN 2020 model (1:37.89).
        """
        full = MMGParameters(
            name="KCS",
            scale=1.0,
            lpp=self.lpp,
            breadth=self.breadth,
            draft=self.draft,
            volume=self.block_coefficient * self.lpp * self.breadth * self.draft,
            x_g=self.x_g,
            k_zz=self.k_zz,
            rho=self.rho,
            m_x=self.m_x,
            m_y=self.m_y,
            j_z=self.j_z,
            # beta-r' -> v'-r': beta = -v' flips the odd powers of beta.
            r0=-self.x0,
            x_vv=self.x_bb,
            x_vr=-self.x_br_m_my - self.m_y,
            x_rr=self.x_rr,
            x_vvvv=self.x_bbbb,
            y_v=-self.y_b,
            y_r=self.y_r_m_mx + self.m_x,
            y_vvv=-self.y_bbb,
            y_vvr=self.y_bbr,
            y_vrr=-self.y_brr,
            y_rrr=self.y_rrr,
            n_v=-self.n_b,
            n_r=self.n_r,
            n_vvv=-self.n_bbb,
            n_vvr=self.n_bbr,
            n_vrr=-self.n_brr,
            n_rrr=self.n_rrr,
            d_p=self.d_p,
            t_p=1.0 - self.one_minus_t_p,
            w_p0=1.0 - self.one_minus_w_p,
            k_t=tuple(self.k_t),
            x_p=self.x_p,
            c1=0.0,
            c2_pos=1.0,
            c2_neg=1.0,
            h_r=self.d_p / self.eta,
            a_r=self.lpp * self.draft / self.rudder_area_ratio,
            t_r=1.0 - self.one_minus_t_r,
            a_h=self.a_h,
            x_h=self.x_h,
            x_r=self.x_r,
            gamma_r_neg=self.gamma_r_neg,
            gamma_r_pos=self.gamma_r_pos,
            l_r=self.l_r,
            epsilon=self.epsilon,
            kappa=self.kappa,
            f_alpha=6.13 * self.aspect_ratio / (self.aspect_ratio + 2.25),
            u0=self.u0_full_scale,
            rudder_rate=self.rudder_rate_deg_s * DEG,
            rudder_limit=self.rudder_limit_deg * DEG,
        )
        return full.froude_scaled(self.model_scale if scale is None else scale)


#: The ships of the tank at the scale they are simulated (KCS at the SIMMAN 2020 model 1:37.89).
SHIPS = {
    "kvlcc2": KVLCC2L7().to_mmg(),
    "kcs": KCS().to_mmg(),
}


def get_ship(ship) -> MMGParameters:
    """An :class:`MMGParameters` from a registry name, a ship dataclass or the parameters."""
    if isinstance(ship, MMGParameters):
        return ship
    if isinstance(ship, str):
        key = ship.lower()
        if key not in SHIPS:
            raise ValueError(f"unknown ship {ship!r}; expected one of {sorted(SHIPS)}")
        return SHIPS[key]
    if hasattr(ship, "to_mmg"):
        return ship.to_mmg()
    raise TypeError(f"ship must be a name, a ship dataclass or MMGParameters, got {type(ship).__name__}")
