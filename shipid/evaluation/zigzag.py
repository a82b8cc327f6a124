"""Zigzag metrics as naval architects measure them (IMO MSC.137(76), SPEC.md section 4): every
overshoot, the initial turning time and the times to check yaw.

The record's own maneuver name (``record.maneuver``: ``delta0_deg`` and ``psi_sw_deg`` in the
SIMMAN sign) and its MMG channels (positive rudder and heading change to starboard) are used, so it
works alike on tank files and virtual-tank records. Heading peaks are located by a quadratic
fitted to the samples near the top (the signals may be quantised; :mod:`shipid.evaluation.events`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shipid.errors import RecordError
from shipid.evaluation.events import first_rudder_sign, level_crossing, rudder_execute_time, value_at_execute
from shipid.records.record import Record

__all__ = ["PEAK_BAND_DEG", "zigzag_metrics", "ZigzagMetrics"]


@dataclass(frozen=True)
class ZigzagMetrics:
    """Zigzag metrics (IMO MSC.137(76)).

    Attributes
    ----------
    overshoots_deg : list of float
        Overshoot angles, deg: overshoot n is the peak heading deviation from the initial heading
        after execute n+1, minus the switching heading psi_sw (positive when beyond it).
    initial_turning_time_s : float or None
        Time from the first execute (rudder order) to the second (heading change reaches psi_sw), s.
    time_to_check_yaw_s : list of float
        Time from execute n+1 to the following heading peak (r = 0), s, one per overshoot.
    execute_times_s : list of float
        Times of the executes, s (the first is the first rudder order).
    peak_times_s : list of float
        Times of the heading peaks, s.
    initial_heading_deg : float
        Heading at the first execute, deg.
    delta0_deg, psi_sw_deg : float
        Rudder amplitude and switching heading, deg (magnitudes).
    """

    overshoots_deg: list
    initial_turning_time_s: float | None
    time_to_check_yaw_s: list
    execute_times_s: list
    peak_times_s: list = field(default_factory=list)
    initial_heading_deg: float = 0.0
    delta0_deg: float = 0.0
    psi_sw_deg: float = 0.0


#: Samples within this many degrees of a heading peak's top enter its quadratic fit.
PEAK_BAND_DEG = 1.0


def _heading_peak(t: np.ndarray, dev: np.ndarray, i0: int, i1: int, band: float, at_end: bool):
    """Maximum of ``dev`` (deg) over samples ``i0..i1``, refined by a quadratic over the top band.

    A first quadratic is fitted to the run of samples within ``band`` of the maximum; a second
    one over the window where the first lies within ``band`` of its vertex, symmetric in time
    about that vertex (so that neither the skew of a real peak nor noisy samples at the edges of
    the band bias the result); the second vertex is the peak. When the window reaches the record's end (``at_end``), the peak is accepted if
    the heading has turned back by at least a quarter of ``band`` by then. Returns
    ``(time, value)``, or None when there is no peak yet.
    """
    seg = dev[i0 : i1 + 1]
    k = int(np.argmax(seg))
    top = seg[k]
    lo = k
    while lo > 0 and seg[lo - 1] >= top - band:
        lo -= 1
    hi = k
    while hi < seg.size - 1 and seg[hi + 1] >= top - band:
        hi += 1
    if lo == 0 or k == seg.size - 1:
        return None
    if hi == seg.size - 1 and not (at_end and seg[-1] <= top - 0.25 * band):
        return None
    tt = t[i0 : i1 + 1]
    centre = float(tt[k])
    # First pass: the whole run of samples within `band` of the top; if its vertex falls outside,
    # the part of it symmetric about the highest sample.
    mid = 0.5 * float(tt[lo] + tt[hi])
    vertex = _vertex(tt, seg, mid, 0.5 * float(tt[hi] - tt[lo]))
    if vertex is None:
        vertex = _vertex(tt, seg, centre, min(centre - tt[lo], tt[hi] - centre))
    if vertex is None:
        return centre, float(top)
    # Second pass: the window where the first fit lies within `band` of its top, centred on its
    # vertex, so that noisy samples at the edges of the band do not shape the window.
    (when, value, curvature) = vertex
    if curvature < 0:
        half2 = math.sqrt(band / -curvature)
        half2 = min(half2, when - float(tt[0]), float(tt[-1]) - when)
        second = _vertex(tt, seg, when, half2) if half2 > 0 else None
        if second is not None and abs(second[0] - when) <= half2:
            return second[0], second[1]
    return when, value


def _vertex(tt, seg, centre, half):
    """Vertex ``(time, value, c2)`` of the quadratic fitted over ``|t - centre| <= half``, or None."""
    keep = np.abs(tt - centre) <= half
    if np.count_nonzero(keep) < 5:
        return None
    poly = np.polynomial.Polynomial.fit(tt[keep] - centre, seg[keep], 2, window=[-1, 1]).convert()
    c0, c1, c2 = (list(poly.coef) + [0.0, 0.0, 0.0])[:3]
    if c2 >= 0:
        return None
    tau = -c1 / (2 * c2)
    if abs(tau) > half:
        return None
    return centre + tau, float(c0 + c1 * tau + c2 * tau * tau), float(c2)


def zigzag_metrics(record: Record, *, peak_band_deg: float = PEAK_BAND_DEG) -> ZigzagMetrics:
    """Overshoots, initial turning time and times to check yaw of a zigzag record.

    Parameters
    ----------
    record : Record
        A record whose maneuver is ``"zigzag delta0 psi_sw"`` (SIMMAN sign: negative means the
        first rudder goes to starboard). Channels in MMG convention.
    peak_band_deg : float, default 1.0
        Heading samples within this of a peak's top (deg) are fitted by a quadratic whose vertex
        gives the peak, which averages out the quantisation of printed headings (0.1 deg in the
        MARIN files) and the sensor noise.

    Returns
    -------
    ZigzagMetrics

    Notes
    -----
    The first execute is the start of the first rudder motion (:func:`rudder_execute_time`);
    the initial heading is the heading then, from a straight line fitted to the heading over
    the approach (the half ship length of travel before the execute), which keeps sensor noise
    out of every overshoot. Execute n+1 (n >= 1) is the time the heading change
    from the initial heading reaches +-psi_sw, alternately on the side of the first rudder and on
    the other. Overshoot n is the peak heading change beyond psi_sw after execute n+1, taken
    between that execute and the next one (or the end of the record, if the heading has turned
    back by then). Crossings are interpolated linearly between samples.

    Raises
    ------
    RecordError
        If the record is not a zigzag, or its rudder never executes.
    """
    m = record.maneuver
    if m.kind != "zigzag":
        raise RecordError(f"{record.label}: maneuver is {record.meta.maneuver!r}; expected a zigzag")
    sign = first_rudder_sign(record)
    psi_sw = abs(m.psi_sw_deg)
    if psi_sw <= 0:
        raise RecordError(f"{record.label}: zigzag switching heading is {m.psi_sw_deg}; expected a nonzero angle")
    t = record.t
    t_ex = rudder_execute_time(record, sign)
    psi0 = math.degrees(value_at_execute(record, record.psi, t_ex))
    dev = np.degrees(record.psi) - psi0
    executes = [t_ex]
    crossing_index = []
    side = sign
    start = int(np.searchsorted(t, t_ex))
    while True:
        hit = level_crossing(t, side * dev, psi_sw, start)
        if hit is None:
            break
        executes.append(hit[0])
        crossing_index.append(hit[1])
        start = hit[1]
        side = -side
    overshoots, checks, peaks = [], [], []
    side = sign
    for n, k in enumerate(crossing_index):
        last = n + 1 >= len(crossing_index)
        k_end = t.size - 1 if last else crossing_index[n + 1]
        peak = _heading_peak(t, side * dev, k, k_end, peak_band_deg, at_end=last)
        if peak is None:
            break
        peaks.append(peak[0])
        overshoots.append(peak[1] - psi_sw)
        checks.append(peak[0] - executes[n + 1])
        side = -side
    return ZigzagMetrics(
        overshoots_deg=[float(v) for v in overshoots],
        initial_turning_time_s=float(executes[1] - executes[0]) if len(executes) > 1 else None,
        time_to_check_yaw_s=[float(v) for v in checks],
        execute_times_s=[float(v) for v in executes],
        peak_times_s=[float(v) for v in peaks],
        initial_heading_deg=psi0,
        delta0_deg=abs(m.delta0_deg),
        psi_sw_deg=psi_sw,
    )
