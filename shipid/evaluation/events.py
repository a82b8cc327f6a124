"""Events of a maneuver located on measured signals: the rudder execute, level crossings, values at
a time, the approach speed.

Measured signals may be quantised (the MARIN files print 3 significant digits: 0.1 deg of
heading at 30 deg, 1 deg at 300 deg, 10 m of position beyond 1000 m). Events are therefore
located with local least-squares polynomials rather than on raw samples: heading-change crossings
and positions at a crossing by a quadratic fitted over a window a few seconds wide, heading and
position at the execute by a straight line fitted over the approach. The zigzag
(:mod:`shipid.evaluation.zigzag`) and turning (:mod:`shipid.evaluation.turning`) metrics are
measured from these events.
"""
from __future__ import annotations

import math

import numpy as np

from shipid.errors import RecordError
from shipid.records.record import Record

__all__ = ["approach_speed", "APPROACH_WINDOW_LU", "first_rudder_sign", "level_crossing", "rudder_execute_time", "smooth_crossing", "smooth_value", "value_at_execute"]


def first_rudder_sign(record: Record) -> float:
    """+1 when the record's maneuver puts its first rudder to starboard, -1 to port (MMG sign)."""
    m = record.maneuver
    if m.delta0_deg == 0:
        raise RecordError(
            f"{record.label}: maneuver {record.meta.maneuver!r} has no first rudder angle; "
            "expected e.g. 'zigzag -20 -20' or 'turning -35'"
        )
    return 1.0 if m.first_rudder_mmg_deg > 0 else -1.0


def level_crossing(t: np.ndarray, y: np.ndarray, level: float, start: int = 0) -> tuple[float, int] | None:
    """First time at or after sample ``start`` where ``y`` rises through ``level`` (linear interp)."""
    above = np.flatnonzero(y[start:] >= level)
    if not above.size:
        return None
    k = start + int(above[0])
    if k == 0:
        return float(t[0]), 0
    y0, y1 = y[k - 1], y[k]
    frac = 0.0 if y1 == y0 else (level - y0) / (y1 - y0)
    return float(t[k - 1] + frac * (t[k] - t[k - 1])), k


def rudder_execute_time(record: Record, sign: float | None = None) -> float:
    """Time of the first rudder order, s.

    The rudder is taken to start from its value at the first sample; the times at which it has
    moved 10 % and 50 % of the first rudder angle towards ``sign`` (+1 starboard, -1 port; by
    default the side of the record's maneuver) are interpolated, and the straight line through
    them is extrapolated back to 0 %. That is the start of the rudder motion, insensitive to
    noise and quantisation of the rudder signal.

    Raises
    ------
    RecordError
        If the rudder never moves half the first rudder angle.
    """
    if sign is None:
        sign = first_rudder_sign(record)
    amplitude = math.radians(abs(record.maneuver.delta0_deg))
    if amplitude == 0:
        amplitude = float(np.max(np.abs(record.delta - record.delta[0])))
    moved = sign * (record.delta - record.delta[0])
    c50 = level_crossing(record.t, moved, 0.5 * amplitude)
    if c50 is None:
        raise RecordError(
            f"{record.label}: channel 'delta' never moves {math.degrees(0.5 * amplitude):.3g} deg to "
            f"{'starboard' if sign > 0 else 'port'}; expected a rudder execute of "
            f"{math.degrees(amplitude):.3g} deg"
        )
    # The 10 % crossing just before the 50 % one (search backwards from there).
    k50 = c50[1]
    below = np.flatnonzero(moved[: k50 + 1] < 0.1 * amplitude)
    start = int(below[-1]) if below.size else 0
    c10 = level_crossing(record.t, moved, 0.1 * amplitude, start)
    t10, t50 = c10[0], c50[0]
    return float(max(record.t[0], t10 - (t50 - t10) * 0.1 / 0.4))


def _interp(t: np.ndarray, y: np.ndarray, when: float) -> float:
    return float(np.interp(when, t, y))


#: Window of the straight-line fits that give heading and position at the rudder execute, in L/U.
APPROACH_WINDOW_LU = 0.5


def value_at_execute(record: Record, channel: np.ndarray, t_ex: float) -> float:
    """``channel`` at the execute from a straight line fitted over the approach.

    The line is fitted to the samples from ``t_ex - W`` to ``t_ex`` with
    ``W = APPROACH_WINDOW_LU * L / U`` (U the speed at the start), so that sensor noise on the
    initial heading and position averages out and nothing of the turn enters. With fewer than
    3 samples there (a record that starts with the execute), plain interpolation.
    """
    t = record.t
    speed = float(record.speed[0]) or float(np.max(record.speed)) or 1.0
    width = APPROACH_WINDOW_LU * record.meta.lpp / speed
    keep = (t >= t_ex - width) & (t <= t_ex)
    if np.count_nonzero(keep) < 3:
        return _interp(t, channel, t_ex)
    slope, intercept = np.polyfit(t[keep] - t_ex, channel[keep], 1)
    return float(intercept)


def _local_fit(t: np.ndarray, y: np.ndarray, center: float, half_width: float, degree: int = 2):
    """Least-squares polynomial of ``y`` about ``center`` over ``|t - center| <= half_width``.

    Returns the polynomial in ``(t - center)`` (a ``numpy.polynomial.Polynomial``), or None
    when the window holds too few samples.
    """
    keep = np.abs(t - center) <= half_width
    if np.count_nonzero(keep) <= degree + 1:
        return None
    return np.polynomial.Polynomial.fit(t[keep] - center, y[keep], degree, window=[-1, 1]).convert()


def smooth_crossing(t: np.ndarray, y: np.ndarray, level: float, start: int, half_width: float):
    """Crossing time of ``level`` by ``y`` (rising), refined with a local quadratic fit.

    Returns ``(time, index)`` of the raw first crossing refined, or None if never reached.
    """
    raw = level_crossing(t, y, level, start)
    if raw is None:
        return None
    t0, k = raw
    poly = _local_fit(t, y, t0, half_width)
    if poly is None:
        return raw
    c0, c1, c2 = (list(poly.coef) + [0.0, 0.0, 0.0])[:3]
    tau = _quadratic_root_near_zero(c2, c1, c0 - level)
    if tau is None or abs(tau) > half_width:
        return raw
    return t0 + tau, k


def _quadratic_root_near_zero(a: float, b: float, c: float) -> float | None:
    """The real root of ``a x^2 + b x + c`` nearest 0, computed without cancellation."""
    if a == 0.0:
        return None if b == 0.0 else -c / b
    disc = b * b - 4 * a * c
    if disc < 0:
        return None
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    roots = [r for r in ((q / a) if q != 0 else None, (c / q) if q != 0 else None) if r is not None]
    return min(roots, key=abs) if roots else 0.0


def smooth_value(t: np.ndarray, y: np.ndarray, when: float, half_width: float) -> float:
    """``y`` at ``when`` from a local quadratic fit (plain interpolation if the window is thin)."""
    poly = _local_fit(t, y, when, half_width)
    return _interp(t, y, when) if poly is None else float(poly(0.0))


def approach_speed(record: Record, t_ex: float | None = None) -> float:
    """Speed (m/s) at the first rudder execute (median over the samples before it, if any)."""
    if t_ex is None:
        try:
            t_ex = rudder_execute_time(record)
        except RecordError:
            t_ex = float(record.t[0])
    before = record.t <= t_ex
    speed = record.speed
    return float(np.median(speed[before])) if np.any(before) else float(speed[0])
