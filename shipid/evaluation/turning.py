"""Turning-circle metrics as naval architects measure them (IMO MSC.137(76), SPEC.md section 4):
advance, transfer, tactical diameter, steady turning diameter, T90, T180, T360.

The record's own maneuver name and its MMG channels (positive rudder and heading change to
starboard) are used, so it works alike on tank files and virtual-tank records. Heading-change
crossings and the positions at them are located by local quadratics
(:mod:`shipid.evaluation.events`), which quantised signals need.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shipid.errors import RecordError
from shipid.evaluation.events import first_rudder_sign, level_crossing, rudder_execute_time, smooth_crossing, smooth_value, value_at_execute
from shipid.records.record import Record

__all__ = ["turning_metrics", "TurningMetrics"]


@dataclass(frozen=True)
class TurningMetrics:
    """Turning-circle metrics (IMO MSC.137(76)); None where the record does not reach the heading.

    Attributes
    ----------
    advance_m, transfer_m, tactical_diameter_m, steady_diameter_m : float or None
        Distances, m: advance along the original course from the rudder execute to a 90 deg
        heading change; transfer, lateral, at 90 deg; tactical diameter, lateral, at 180 deg;
        steady turning diameter from a circle fitted to the steady part.
    advance_L, transfer_L, tactical_diameter_L, steady_diameter_L : float or None
        The same divided by the record's lpp.
    T90_s, T180_s, T360_s : float or None
        Times from the rudder execute to 90, 180 and 360 deg of heading change, s.
    execute_time_s : float
        Time of the rudder execute, s.
    lpp : float
        Length used to normalise, m.
    """

    advance_m: float | None
    transfer_m: float | None
    tactical_diameter_m: float | None
    steady_diameter_m: float | None
    advance_L: float | None
    transfer_L: float | None
    tactical_diameter_L: float | None
    steady_diameter_L: float | None
    T90_s: float | None
    T180_s: float | None
    T360_s: float | None
    execute_time_s: float = 0.0
    lpp: float = 1.0


def _fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle through points (Kasa's algebraic fit): centre x, centre y, radius."""
    a = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    (c0, c1, c2), *_ = np.linalg.lstsq(a, b, rcond=None)
    xc, yc = c0 / 2, c1 / 2
    return float(xc), float(yc), float(math.sqrt(c2 + xc * xc + yc * yc))


def turning_metrics(record: Record, *, window_s: float | None = None) -> TurningMetrics:
    """Advance, transfer, tactical and steady diameters, T90, T180, T360 of a turning record.

    Parameters
    ----------
    record : Record
        A record whose maneuver is ``"turning delta0"`` (SIMMAN sign: ``"turning -35"`` turns to
        starboard). Channels in MMG convention.
    window_s : float, optional
        Half-width of the local quadratic fits that locate heading crossings and the positions
        there, s. Defaults to 3 % of the time to turn 90 deg (about 5 s for the full-scale
        KVLCC2), and never less than 3 samples: long enough to average out printed
        quantisation, short enough that a quadratic follows the path.

    Returns
    -------
    TurningMetrics

    Notes
    -----
    The rudder execute is the start of the rudder motion (:func:`rudder_execute_time`); the
    original course is the heading then and the origin its position (both from straight lines
    fitted over the approach, as for the zigzag's initial heading). Heading crossings of 90,
    180 and 360 deg are located by a local quadratic of the heading change about the first
    sample beyond the level; advance and transfer are the along-course and lateral (towards the
    turn) distances there, from local quadratics of x and y.

    The steady turning diameter is the diameter of a least-squares circle (Kasa fit) through the
    trajectory of the last full turn (360 deg of heading) before the rudder leaves its turning
    angle (a pull-out) or the record ends, provided that turn starts at least 180 deg into the
    maneuver; otherwise, if the record turns through at least 360 deg in all, from 180 deg of
    heading change to that end. It is None when neither holds.
    """
    m = record.maneuver
    if m.kind != "turning":
        raise RecordError(f"{record.label}: maneuver is {record.meta.maneuver!r}; expected a turning circle")
    sign = first_rudder_sign(record)
    t = record.t
    lpp = record.meta.lpp
    t_ex = rudder_execute_time(record, sign)
    psi0 = value_at_execute(record, record.psi, t_ex)
    dev = sign * np.degrees(record.psi - psi0)
    x0, y0 = value_at_execute(record, record.x, t_ex), value_at_execute(record, record.y, t_ex)
    along = (record.x - x0) * math.cos(psi0) + (record.y - y0) * math.sin(psi0)
    lateral = sign * (-(record.x - x0) * math.sin(psi0) + (record.y - y0) * math.cos(psi0))
    start = int(np.searchsorted(t, t_ex))

    raw90 = level_crossing(t, dev, 90.0, start)
    if window_s is None:
        window_s = 0.03 * (raw90[0] - t_ex) if raw90 is not None else 5 * record.dt
    window_s = max(window_s, 3 * record.dt)

    times = {}
    for level in (90.0, 180.0, 360.0):
        hit = smooth_crossing(t, dev, level, start, window_s)
        times[level] = None if hit is None else hit[0]

    def at(level, channel):
        when = times[level]
        return None if when is None else smooth_value(t, channel, when, window_s)

    advance = at(90.0, along)
    transfer = at(90.0, lateral)
    tactical = at(180.0, lateral)
    steady = _steady_diameter(record, dev, sign, start)

    def per_l(value):
        return None if value is None else float(value / lpp)

    def since(level):
        return None if times[level] is None else float(times[level] - t_ex)

    return TurningMetrics(
        advance_m=advance,
        transfer_m=transfer,
        tactical_diameter_m=tactical,
        steady_diameter_m=steady,
        advance_L=per_l(advance),
        transfer_L=per_l(transfer),
        tactical_diameter_L=per_l(tactical),
        steady_diameter_L=per_l(steady),
        T90_s=since(90.0),
        T180_s=since(180.0),
        T360_s=since(360.0),
        execute_time_s=float(t_ex),
        lpp=float(lpp),
    )


def _steady_diameter(record: Record, dev: np.ndarray, sign: float, start: int) -> float | None:
    amplitude = math.radians(abs(record.maneuver.delta0_deg))
    moved = sign * (record.delta - record.delta[0])
    # End of the steady turn: the rudder falls back below half its angle after the execute.
    on = np.flatnonzero(moved >= 0.5 * amplitude)
    if not on.size:
        return None
    first_on = int(on[0])
    off = np.flatnonzero(moved[first_on:] < 0.5 * amplitude)
    end = first_on + int(off[0]) - 1 if off.size else record.t.size - 1
    dev_end = dev[end]
    if dev_end - 360.0 >= 180.0:
        lo = dev_end - 360.0
    elif dev_end >= 360.0:
        lo = 180.0
    else:
        return None
    keep = np.zeros(record.t.size, bool)
    keep[start : end + 1] = dev[start : end + 1] >= lo
    if np.count_nonzero(keep) < 10:
        return None
    _, _, radius = _fit_circle(record.x[keep], record.y[keep])
    return 2.0 * radius
