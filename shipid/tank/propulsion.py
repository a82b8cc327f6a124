"""The propeller's operating point in the virtual tank: the self-propulsion revolutions of a ship
at a speed, and the check that given revolutions are plausible (1/s, not rpm, at the scale
simulated).
"""
from __future__ import annotations

import math

from scipy.optimize import brentq

from shipid.tank.mmg import forces
from shipid.tank.ships import get_ship

__all__ = ["check_revolutions", "N_RANGE", "self_propulsion_n"]


def self_propulsion_n(ship, U: float | None = None) -> float:
    """Propeller revolutions (1/s) at which straight running at speed ``U`` is in equilibrium.

    Solves ``X_H(U, 0, 0) + X_P(U, n) = 0`` (rudder at midships gives no surge force) by Brent's
    method on ``n`` in [0.01, 1000] * U / D_P.

    Parameters
    ----------
    ship : str, ship dataclass or MMGParameters
    U : float, optional
        Speed, m/s; default the ship's approach speed ``u0``.

    Examples
    --------
    >>> round(self_propulsion_n("kvlcc2"), 2)
    11.85
    """
    p = get_ship(ship)
    U = p.u0 if U is None else float(U)
    if not (U > 0 and math.isfinite(U)):
        raise ValueError(f"U must be a positive speed in m/s, got {U!r}")

    def surplus(n):
        f = forces(p, U, 0.0, 0.0, 0.0, n)
        return f.hull[0] + f.propeller

    lo, hi = 0.01 * U / p.d_p, 1000.0 * U / p.d_p
    if surplus(lo) * surplus(hi) > 0:
        raise ValueError(f"{p.name}: no self-propulsion point for U = {U:g} m/s with n in [{lo:g}, {hi:g}] 1/s")
    return float(brentq(surplus, lo, hi, xtol=1e-12, rtol=1e-14))


#: Propeller revolutions a simulation accepts, as multiples of the ship's self-propulsion n at
#: the simulation's approach speed (the ship's u0 unless the start says otherwise). A ship's speed goes roughly with n: a fifth of it is below dead slow
#: ahead and below the lowest steady speed of a ship's diesel (20-30 % of its rated rpm); three
#: times it would drive the ship at about three times its service speed, where no engine (rated
#: 5-10 % above service rpm) and no MMG coefficient set reaches. Revolutions per minute given as
#: 1/s (60 times the number: 614 for the KVLCC2 model's 10.2 rps) lie far above; a full-scale n
#: given to a model (1/sqrt(scale) of it: 1/6.8 for the KVLCC2 L7, 1/6.2 for the KCS) below.
N_RANGE = (0.2, 3.0)


def check_revolutions(ship, n: float, u: float | None = None) -> float:
    """``n`` (1/s) as a float, refused when it is not plausible for ``ship``.

    Parameters
    ----------
    ship : str, ship dataclass or MMGParameters
    n : float
        Propeller revolutions, 1/s (revolutions per second).
    u : float, optional
        Approach speed, m/s, whose self-propulsion n is the reference (default the ship's u0): a
        slow start with its own self-propulsion n is plausible.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``n`` is not finite, or lies outside :data:`N_RANGE` times the self-propulsion n at
        ``u`` (:func:`self_propulsion_n`); the message says when ``n / 60`` (rpm given) or
        ``n * sqrt(scale)`` (a full-scale n given to a model) would be plausible. A ship without
        a self-propulsion point at ``u`` (a start at rest) is not judged beyond ``n > 0``.

    Examples
    --------
    >>> check_revolutions("kvlcc2", 10.23)
    10.23
    """
    p = get_ship(ship)
    n = float(n)
    if not (n > 0 and math.isfinite(n)):
        raise ValueError(f"propeller revolutions n must be positive and finite, in 1/s (revolutions "
                         f"per second), got {n!r}")
    speed = p.u0 if u is None else float(u)
    try:
        reference = self_propulsion_n(p, speed)
    except ValueError:
        return n
    if not reference > 0:
        return n
    low, high = N_RANGE[0] * reference, N_RANGE[1] * reference
    if low <= n <= high:
        return n
    hint = ""
    if low <= n / 60.0 <= high:
        hint = f"; {n:g} looks like rpm ({n:g} / 60 = {n / 60.0:.4g} 1/s)"
    elif p.scale > 1 and low <= n * math.sqrt(p.scale) <= high:
        hint = (f"; {n:g} looks like the full-scale n of a ship simulated at model scale 1:{p.scale:g} "
                f"(times sqrt(scale): {n * math.sqrt(p.scale):.4g} 1/s)")
    raise ValueError(
        f"{p.name}: propeller revolutions n = {n:g}; expected n in 1/s (revolutions per second), "
        f"within {N_RANGE[0]:g}-{N_RANGE[1]:g} times the self-propulsion n of {reference:.4g} 1/s "
        f"at u = {speed:.4g} m/s, i.e. {low:.3g}-{high:.3g} 1/s{hint}"
    )
