"""A steppable MMG ship: the virtual tank's RK4 step, written once.

:func:`rk4_step` is the one integration step of the tank: the MMG derivative ``f`` at constant
propeller revolutions, the rudder taken linear in time from ``delta0`` at the start of the step to
``delta1`` at its end (its value at the start, the mid-point and the end enter the four RK4
stages). :func:`shipid.tank.simulator.simulate` (whole maneuvers under a rudder program) and
:class:`Vessel` (a ship advanced interval by interval by an outside master, e.g. the autopilot
co-simulation of :mod:`shipid.autopilot.cosim`) both call it.

Examples
--------
>>> from shipid.tank.vessel import Vessel
>>> ship = Vessel("kcs")
>>> s = ship.advance(ship.initial_state(), 0.0, 1.0)     # straight running holds its speed
>>> bool(abs(s[0] - ship.ship.u0) < 1e-9)
True
"""
from __future__ import annotations

import math

import numpy as np

from shipid.errors import DivergenceError
from shipid.rudder import RudderActuator
from shipid.tank.mmg import make_derivative
from shipid.tank.propulsion import check_revolutions, self_propulsion_n
from shipid.tank.ships import get_ship

__all__ = ["check_bounded", "rk4_step", "RUDDER_MODES", "Vessel"]

#: Rudder models of :meth:`Vessel.advance`.
RUDDER_MODES = ("hold", "gear")


def check_bounded(name: str, u: float, r: float, t: float | None = None) -> None:
    """Raise DivergenceError where the integration has blown up: ``|u| >= 1e6`` m/s or
    ``|r| >= 1e3`` rad/s (or NaN), bounds no ship comes near.

    The tank is the truth, not a model: no training envelope or reference speed applies, so it
    does not use the divergence check of :func:`shipid.model.stepping.diverged`.
    """
    if not (abs(u) < 1e6 and abs(r) < 1e3):
        at = "" if t is None else f" at t = {t:g} s"
        raise DivergenceError(f"{name}: the ship diverged{at} (u = {u!r}, r = {r!r}; expected "
                              "|u| < 1e6 m/s and |r| < 1e3 rad/s)")


def rk4_step(f, u, v, r, psi, x, y, delta0, delta1, h):
    """One RK4 step of ``h`` seconds with the rudder linear from ``delta0`` to ``delta1``.

    Parameters
    ----------
    f : callable
        ``f(u, v, r, psi, delta) -> (du, dv, dr, dpsi, dx, dy)``, e.g.
        :func:`shipid.tank.mmg.make_derivative`.
    u, v, r, psi, x, y : float
        State at the start of the step (m/s, m/s, rad/s, rad, m, m).
    delta0, delta1 : float
        Rudder at the start and at the end of the step, rad.
    h : float
        Step, s.

    Returns
    -------
    tuple of 6 floats
        The state at the end of the step.
    """
    h2 = 0.5 * h
    h6 = h / 6.0
    dm = 0.5 * (delta0 + delta1)
    a1, b1, c1, e1, f1, g1 = f(u, v, r, psi, delta0)
    a2, b2, c2, e2, f2, g2 = f(u + h2 * a1, v + h2 * b1, r + h2 * c1, psi + h2 * e1, dm)
    a3, b3, c3, e3, f3, g3 = f(u + h2 * a2, v + h2 * b2, r + h2 * c2, psi + h2 * e2, dm)
    a4, b4, c4, e4, f4, g4 = f(u + h * a3, v + h * b3, r + h * c3, psi + h * e3, delta1)
    return (u + h6 * (a1 + 2.0 * (a2 + a3) + a4),
            v + h6 * (b1 + 2.0 * (b2 + b3) + b4),
            r + h6 * (c1 + 2.0 * (c2 + c3) + c4),
            psi + h6 * (e1 + 2.0 * (e2 + e3) + e4),
            x + h6 * (f1 + 2.0 * (f2 + f3) + f4),
            y + h6 * (g1 + 2.0 * (g2 + g3) + g4))


class Vessel:
    """An MMG ship of the virtual tank advanced by an outside master, interval by interval.

    Parameters
    ----------
    ship : str, ship dataclass or MMGParameters
        ``"kvlcc2"``, ``"kcs"`` or a parameter set (see :func:`shipid.tank.get_ship`).
    n : float, optional
        Propeller revolutions, 1/s (not rpm); default the self-propulsion point at ``u0``. A
        given ``n`` is checked by :func:`shipid.tank.propulsion.check_revolutions`.
    u0 : float, optional
        Approach speed, m/s; default the ship's.
    dt : float
        Internal RK4 step, s (the tank's default 0.01 s).

    Attributes
    ----------
    ship : MMGParameters
    n : float
        Propeller revolutions, 1/s.
    gear : RudderActuator
        The ship's steering gear (rate and limit), used by ``rudder="gear"``.
    """

    def __init__(self, ship, *, n: float | None = None, u0: float | None = None, dt: float = 0.01):
        self.ship = get_ship(ship)
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive step in s, got {dt!r}")
        self.dt = float(dt)
        self.u0 = self.ship.u0 if u0 is None else float(u0)
        self.n = self_propulsion_n(self.ship, self.u0) if n is None else check_revolutions(self.ship, n, self.u0)
        self._f = make_derivative(self.ship, self.n)
        self.gear = RudderActuator(self.ship.rudder_rate, self.ship.rudder_limit)

    def initial_state(self) -> np.ndarray:
        """Straight running at ``u0``: ``(u0, 0, 0, 0, 0, 0)``."""
        return np.array([self.u0, 0.0, 0.0, 0.0, 0.0, 0.0])

    def derivatives(self, state, delta: float) -> tuple:
        """``(du, dv, dr, dpsi, dx, dy)`` of the MMG model at one point."""
        u, v, r, psi = (float(s) for s in state[:4])
        return self._f(u, v, r, psi, float(delta))

    def advance(self, state, delta: float, interval: float, *, rudder: str = "hold",
                delta_now: float | None = None) -> np.ndarray:
        """The state after ``interval`` seconds.

        Parameters
        ----------
        state : sequence of 6 floats
            ``(u, v, r, psi, x, y)``.
        delta : float
            ``rudder="hold"``: the rudder angle held over the interval (the FMU's contract,
            :mod:`shipid.model.ship_model`); ``rudder="gear"``: the order the steering gear moves toward.
        interval : float
            Communication interval, s; split into ``ceil(interval / dt - 1e-9)`` equal RK4 steps.
        rudder : {"hold", "gear"}
        delta_now : float, optional
            ``rudder="gear"`` only: the actual rudder at the start of the interval (default
            ``delta``).

        Returns
        -------
        ndarray of 6 floats
            With ``rudder="gear"``, :attr:`last_delta` holds the rudder at the end.
        """
        if rudder not in RUDDER_MODES:
            raise ValueError(f"rudder {rudder!r}; expected one of {RUDDER_MODES}")
        if not (interval > 0 and math.isfinite(interval)):
            raise ValueError(f"interval must be a positive time in s, got {interval!r}")
        n = max(1, math.ceil(interval / self.dt - 1e-9))
        h = interval / n
        u, v, r, psi, x, y = (float(s) for s in state)
        f = self._f
        d0 = float(delta if delta_now is None or rudder == "hold" else delta_now)
        for _ in range(n):
            d1 = d0 if rudder == "hold" else self.gear.step(d0, float(delta), h)
            u, v, r, psi, x, y = rk4_step(f, u, v, r, psi, x, y, d0, d1, h)
            d0 = d1
        check_bounded(self.ship.name, u, r)
        self.last_delta = d0
        return np.array([u, v, r, psi, x, y])

    def __repr__(self) -> str:
        return f"Vessel({self.ship.name!r}, n={self.n!r}, u0={self.u0!r}, dt={self.dt!r})"
