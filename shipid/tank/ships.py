"""Coefficient sets of the virtual tank: one dataclass per published set, every field with its unit.

Two sets are carried, as SPEC.md section 3 gives them:

- :class:`KVLCC2L7`: the KVLCC2 L7 model of Yasukawa & Yoshimura (2015), at model scale
  (Lpp 7.00 m, scale 1:45.714), hull forces in the v'-r' form.
- :class:`KCS`: the KCS at full scale (Lpp 230 m) with hull forces in the beta-r' form of
  Yoshimura et al. (SIMMAN 2008), simulated at the SIMMAN 2020 model scale 1:37.89
  (Lpp 6.0702 m) by Froude similarity.

Both reduce to one :class:`MMGParameters` (the Y&Y 2015 v'-r' set at the scale simulated), which is
the only thing :mod:`shipid.tank.mmg` reads. Non-dimensional coefficients follow Y&Y 2015:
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
from dataclasses import dataclass, fields, replace

from shipid.records.scaling import G

__all__ = ["DEG", "KCS", "KVLCC2L7", "MMGParameters"]

DEG = math.pi / 180.0


@dataclass(frozen=True)
class MMGParameters:
    """The MMG standard model (Y&Y 2015, v'-r' hull form) of one ship at the scale simulated.

    Attributes
    ----------
    name : str
        Ship name written into records (``"KVLCC2"``, ``"KCS"``).
    scale : float
        Scale ratio lambda of this set (1.0 = full scale).
    lpp : float
        Length between perpendiculars L, m.
    breadth : float
        Breadth B, m.
    draft : float
        Draft d, m.
    volume : float
        Displacement volume, m^3.
    x_g : float
        Longitudinal centre of gravity from midship, positive forward, m.
    k_zz : float
        Yaw radius of gyration as a fraction of L, -.
    rho : float
        Water density, kg/m^3 (every force and the mass scale with it, so motions do not depend
        on it).
    m_x, m_y : float
        Surge and sway added masses m'_x, m'_y, normalised by 0.5 rho L^2 d, -.
    j_z : float
        Yaw added moment of inertia J'_z, normalised by 0.5 rho L^4 d, -.
    r0 : float
        Straight-running resistance coefficient R'_0 (X'_H(0, 0) = -R'_0), -.
    x_vv, x_vr, x_rr, x_vvvv : float
        Surge hull-force derivatives X'_vv, X'_vr, X'_rr, X'_vvvv, -.
    y_v, y_r, y_vvv, y_vvr, y_vrr, y_rrr : float
        Sway hull-force derivatives Y'_v ..., -.
    n_v, n_r, n_vvv, n_vvr, n_vrr, n_rrr : float
        Yaw hull-moment derivatives N'_v ..., -.
    d_p : float
        Propeller diameter D_P, m.
    t_p : float
        Thrust deduction factor t_P, -.
    w_p0 : float
        Wake fraction at the propeller in straight running w_P0, -.
    k_t : tuple of 3 floats
        Open-water thrust coefficient K_T(J) = k0 + k1 J + k2 J^2, -.
    x_p : float
        Longitudinal propeller position x'_P (fraction of L from midship), -.
    c1 : float
        Wake-change coefficient C_1 of (1 - w_P)/(1 - w_P0) = 1 + (1 - exp(-C_1 |beta_P|)) (C_2 - 1),
        -; 0 keeps the wake constant at w_P0.
    c2_pos, c2_neg : float
        C_2 for beta_P > 0 and beta_P < 0, -.
    h_r : float
        Rudder span H_R, m.
    a_r : float
        Rudder area A_R, m^2.
    t_r : float
        Steering resistance deduction factor t_R, -.
    a_h : float
        Rudder-force increase factor a_H, -.
    x_h : float
        Position of the additional lateral force x'_H (fraction of L), -.
    x_r : float
        Rudder position x'_R (fraction of L), -.
    gamma_r_neg, gamma_r_pos : float
        Flow-straightening coefficient gamma_R for beta_R < 0 and beta_R > 0, -.
    l_r : float
        Effective longitudinal rudder position l'_R (fraction of L), -.
    epsilon : float
        Ratio of wake fractions at rudder and propeller epsilon = (1 - w_R)/(1 - w_P), -.
    kappa : float
        Propeller-race increase factor kappa, -.
    f_alpha : float
        Rudder lift-gradient coefficient f_alpha, 1/rad.
    u0 : float
        Approach speed of the tests, m/s.
    rudder_rate : float
        Rudder rate limit, rad/s.
    rudder_limit : float
        Largest rudder angle, rad.
    """

    name: str
    scale: float
    lpp: float
    breadth: float
    draft: float
    volume: float
    x_g: float
    k_zz: float
    rho: float
    m_x: float
    m_y: float
    j_z: float
    r0: float
    x_vv: float
    x_vr: float
    x_rr: float
    x_vvvv: float
    y_v: float
    y_r: float
    y_vvv: float
    y_vvr: float
    y_vrr: float
    y_rrr: float
    n_v: float
    n_r: float
    n_vvv: float
    n_vvr: float
    n_vrr: float
    n_rrr: float
    d_p: float
    t_p: float
    w_p0: float
    k_t: tuple
    x_p: float
    c1: float
    c2_pos: float
    c2_neg: float
    h_r: float
    a_r: float
    t_r: float
    a_h: float
    x_h: float
    x_r: float
    gamma_r_neg: float
    gamma_r_pos: float
    l_r: float
    epsilon: float
    kappa: float
    f_alpha: float
    u0: float
    rudder_rate: float
    rudder_limit: float

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "name":
                continue
            if f.name == "k_t":
                if len(value) != 3 or not all(math.isfinite(k) for k in value):
                    raise ValueError(f"k_t must be 3 finite polynomial coefficients, got {value!r}")
                continue
            if not math.isfinite(value):
                raise ValueError(f"{self.name}: {f.name} must be finite, got {value!r}")
        for name in ("scale", "lpp", "breadth", "draft", "volume", "rho", "d_p", "h_r", "a_r",
                     "u0", "rudder_rate", "rudder_limit"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{self.name}: {name} must be positive, got {getattr(self, name)!r}")

    @property
    def mass(self) -> float:
        """Ship mass rho * volume, kg."""
        return self.rho * self.volume

    @property
    def eta(self) -> float:
        """Propeller diameter over rudder span eta = D_P / H_R, -."""
        return self.d_p / self.h_r

    @property
    def froude_number(self) -> float:
        """Froude number of the approach speed u0 / sqrt(g L), -."""
        return self.u0 / math.sqrt(G * self.lpp)

    def froude_scaled(self, scale: float) -> "MMGParameters":
        """The same ship at scale ratio ``scale`` by Froude similarity (coefficients unchanged)."""
        if not (scale > 0 and math.isfinite(scale)):
            raise ValueError(f"scale must be a positive ratio (1 = full scale), got {scale!r}")
        k = self.scale / scale  # length ratio target / source
        root = math.sqrt(k)
        return replace(
            self,
            scale=float(scale),
            lpp=self.lpp * k,
            breadth=self.breadth * k,
            draft=self.draft * k,
            volume=self.volume * k**3,
            x_g=self.x_g * k,
            d_p=self.d_p * k,
            h_r=self.h_r * k,
            a_r=self.a_r * k**2,
            u0=self.u0 * root,
            rudder_rate=self.rudder_rate / root,
        )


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
