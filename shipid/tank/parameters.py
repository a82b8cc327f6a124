"""The parameters of the MMG standard model: one ship at the scale simulated, every field with its
unit.

:class:`MMGParameters` is the Yasukawa & Yoshimura (2015) v'-r' set, the only thing
:mod:`shipid.tank.mmg` reads; the published coefficient sets of :mod:`shipid.tank.ships` reduce to
it. Non-dimensional coefficients follow Y&Y 2015: forces by ``0.5 rho L d U^2``, moments by
``0.5 rho L^2 d U^2``, ``v' = v_m / U``, ``r' = r L / U``, masses by ``0.5 rho L^2 d`` and the yaw
added moment by ``0.5 rho L^4 d``.

References
----------
Yasukawa, H. & Yoshimura, Y. (2015). Introduction of MMG standard method for ship maneuvering
predictions. J. Mar. Sci. Technol. 20, 37-52.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from shipid.records.scaling import G

__all__ = ["DEG", "MMGParameters"]

#: One degree in radians.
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
