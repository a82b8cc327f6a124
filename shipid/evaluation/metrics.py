"""Maneuver metrics as naval architects measure them (IMO MSC.137(76), SPEC.md section 4).

Zigzag: every overshoot, the initial turning time and the times to check yaw. Turning circle:
advance, transfer, tactical diameter, steady turning diameter, T90, T180, T360. The IMO check
with its L/V bands, and MSE/RMSE per channel between two records on a common time base.

Every metric uses the record's own maneuver name (``record.maneuver``: kind, ``delta0_deg``,
``psi_sw_deg`` in the SIMMAN sign) and its MMG channels (positive rudder and heading change to
starboard), so it works alike on tank files and virtual-tank records.

Measured signals may be quantised (the MARIN files print 3 significant digits: 0.1 deg of
heading at 30 deg, 1 deg at 300 deg, 10 m of position beyond 1000 m). Events are therefore
located with local least-squares polynomials rather than on raw samples: heading peaks by a
quadratic fitted to the samples near the top, heading-change crossings and positions at a
crossing by a quadratic fitted over a window a few seconds wide.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from shipid.errors import RecordError
from shipid.records.record import Record

__all__ = [
    "ZigzagMetrics",
    "TurningMetrics",
    "ImoCriterion",
    "zigzag_metrics",
    "turning_metrics",
    "imo_check",
    "maneuver_metrics",
    "channel_errors",
    "rudder_execute_time",
    "approach_speed",
    "full_scale_l_over_v",
]


# ---------------------------------------------------------------------------------- results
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


@dataclass(frozen=True)
class ImoCriterion:
    """One IMO criterion: its value, its limit and whether it is met (value <= limit)."""

    name: str
    value: float | None
    limit: float
    unit: str

    @property
    def passed(self) -> bool | None:
        """True when value <= limit; None when the value is not available."""
        return None if self.value is None else bool(self.value <= self.limit)

    def as_dict(self) -> dict:
        """``{"value", "limit", "unit", "passed"}``."""
        return {"value": self.value, "limit": self.limit, "unit": self.unit, "passed": self.passed}


# ---------------------------------------------------------------------------------- helpers
def _first_rudder_sign(record: Record) -> float:
    m = record.maneuver
    if m.delta0_deg == 0:
        raise RecordError(
            f"{record.label}: maneuver {record.meta.maneuver!r} has no first rudder angle; "
            "expected e.g. 'zigzag -20 -20' or 'turning -35'"
        )
    return 1.0 if m.first_rudder_mmg_deg > 0 else -1.0


def _level_crossing(t: np.ndarray, y: np.ndarray, level: float, start: int = 0) -> tuple[float, int] | None:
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
        sign = _first_rudder_sign(record)
    amplitude = math.radians(abs(record.maneuver.delta0_deg))
    if amplitude == 0:
        amplitude = float(np.max(np.abs(record.delta - record.delta[0])))
    moved = sign * (record.delta - record.delta[0])
    c50 = _level_crossing(record.t, moved, 0.5 * amplitude)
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
    c10 = _level_crossing(record.t, moved, 0.1 * amplitude, start)
    t10, t50 = c10[0], c50[0]
    return float(max(record.t[0], t10 - (t50 - t10) * 0.1 / 0.4))


def _interp(t: np.ndarray, y: np.ndarray, when: float) -> float:
    return float(np.interp(when, t, y))


#: Window of the straight-line fits that give heading and position at the rudder execute, in L/U.
APPROACH_WINDOW_LU = 0.5


def _at_execute(record: Record, channel: np.ndarray, t_ex: float) -> float:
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


def _smooth_crossing(t: np.ndarray, y: np.ndarray, level: float, start: int, half_width: float):
    """Crossing time of ``level`` by ``y`` (rising), refined with a local quadratic fit.

    Returns ``(time, index)`` of the raw first crossing refined, or None if never reached.
    """
    raw = _level_crossing(t, y, level, start)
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


def _smooth_value(t: np.ndarray, y: np.ndarray, when: float, half_width: float) -> float:
    """``y`` at ``when`` from a local quadratic fit (plain interpolation if the window is thin)."""
    poly = _local_fit(t, y, when, half_width)
    return _interp(t, y, when) if poly is None else float(poly(0.0))


# ---------------------------------------------------------------------------------- zigzag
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
    sign = _first_rudder_sign(record)
    psi_sw = abs(m.psi_sw_deg)
    if psi_sw <= 0:
        raise RecordError(f"{record.label}: zigzag switching heading is {m.psi_sw_deg}; expected a nonzero angle")
    t = record.t
    t_ex = rudder_execute_time(record, sign)
    psi0 = math.degrees(_at_execute(record, record.psi, t_ex))
    dev = np.degrees(record.psi) - psi0
    executes = [t_ex]
    crossing_index = []
    side = sign
    start = int(np.searchsorted(t, t_ex))
    while True:
        hit = _level_crossing(t, side * dev, psi_sw, start)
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


# ---------------------------------------------------------------------------------- turning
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
    sign = _first_rudder_sign(record)
    t = record.t
    lpp = record.meta.lpp
    t_ex = rudder_execute_time(record, sign)
    psi0 = _at_execute(record, record.psi, t_ex)
    dev = sign * np.degrees(record.psi - psi0)
    x0, y0 = _at_execute(record, record.x, t_ex), _at_execute(record, record.y, t_ex)
    along = (record.x - x0) * math.cos(psi0) + (record.y - y0) * math.sin(psi0)
    lateral = sign * (-(record.x - x0) * math.sin(psi0) + (record.y - y0) * math.cos(psi0))
    start = int(np.searchsorted(t, t_ex))

    raw90 = _level_crossing(t, dev, 90.0, start)
    if window_s is None:
        window_s = 0.03 * (raw90[0] - t_ex) if raw90 is not None else 5 * record.dt
    window_s = max(window_s, 3 * record.dt)

    times = {}
    for level in (90.0, 180.0, 360.0):
        hit = _smooth_crossing(t, dev, level, start, window_s)
        times[level] = None if hit is None else hit[0]

    def at(level, channel):
        when = times[level]
        return None if when is None else _smooth_value(t, channel, when, window_s)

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


# ---------------------------------------------------------------------------------- IMO
def _overshoot_limits(l_over_v: float) -> tuple[float, float]:
    """IMO limits of the first and second overshoot of the 10/10 zigzag for this L/V (s)."""
    if l_over_v < 10:
        return 10.0, 25.0
    if l_over_v < 30:
        return 5.0 + 0.5 * l_over_v, 17.5 + 0.75 * l_over_v
    return 20.0, 40.0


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


def full_scale_l_over_v(lpp: float, speed: float, scale: float = 1.0) -> float:
    """L/V of the full-scale ship (s) from a record's length (m), speed (m/s) and scale ratio.

    IMO's criteria concern the ship, and L/V is not Froude-invariant (it is a time): the model's
    L/V is multiplied by sqrt(scale).
    """
    return lpp / speed * math.sqrt(scale)


def imo_check(record_or_metrics, *, lpp: float | None = None, speed: float | None = None,
              scale: float | None = None, maneuver=None) -> dict[str, ImoCriterion]:
    """The IMO MSC.137(76) criteria that apply to a maneuver, with value, limit and pass.

    Parameters
    ----------
    record_or_metrics : Record, ZigzagMetrics or TurningMetrics
        A record (its metrics are computed), or metrics already computed.
    lpp : float, optional
        Length, m; from the record when one is given (required for zigzag metrics alone).
    speed : float, optional
        Approach speed, m/s; from the record when one is given (median speed before the execute).
        Required with zigzag metrics alone (the L/V bands of the overshoot limits need it).
    scale : float, optional
        Scale ratio of ``lpp`` and ``speed`` (1 = full scale, the default without a record); the
        L/V bands use the full-scale L/V (:func:`full_scale_l_over_v`).
    maneuver : Maneuver, optional
        Needed with metrics alone to tell a 10/10 from a 20/20 zigzag; for ZigzagMetrics the
        amplitude fields are used when this is None.

    Returns
    -------
    dict of str to ImoCriterion
        Turning: ``"advance"`` (<= 4.5 L) and ``"tactical_diameter"`` (<= 5 L), in L.
        10/10 zigzag: ``"first_overshoot"`` (<= 10 deg if L/V < 10 s, 5 + 0.5 L/V if
        10 <= L/V < 30 s, 20 deg beyond) and ``"second_overshoot"`` (25, 17.5 + 0.75 L/V, 40).
        20/20 zigzag: ``"first_overshoot"`` (<= 25 deg). Other maneuvers: empty.

    Raises
    ------
    ValueError
        If ``lpp``, ``speed`` or ``scale`` is given but is not a positive finite number (a zero,
        negative or NaN speed would put L/V in the wrong band), or the approach speed of a 10/10
        zigzag record is not positive.
    """
    for name, value, expected in (("lpp", lpp, "a positive length in m"),
                                  ("speed", speed, "a positive approach speed in m/s"),
                                  ("scale", scale, "a positive scale ratio (1 = full scale)")):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ValueError(f"imo_check: {name} must be {expected}, got {value!r}")
    if isinstance(record_or_metrics, Record):
        record = record_or_metrics
        lpp = record.meta.lpp if lpp is None else lpp
        scale = record.meta.scale if scale is None else scale
        kind = record.maneuver.kind
        if kind == "turning":
            metrics = turning_metrics(record)
        elif kind == "zigzag":
            metrics = zigzag_metrics(record)
            if speed is None:
                speed = approach_speed(record, metrics.execute_times_s[0])
        else:
            return {}
    else:
        metrics = record_or_metrics
    if isinstance(metrics, TurningMetrics):
        return {
            "advance": ImoCriterion("advance", metrics.advance_L, 4.5, "L"),
            "tactical_diameter": ImoCriterion("tactical_diameter", metrics.tactical_diameter_L, 5.0, "L"),
        }
    if isinstance(metrics, ZigzagMetrics):
        if maneuver is not None:
            amp, sw = abs(maneuver.delta0_deg), abs(maneuver.psi_sw_deg)
        else:
            amp, sw = metrics.delta0_deg, metrics.psi_sw_deg
        first = metrics.overshoots_deg[0] if metrics.overshoots_deg else None
        second = metrics.overshoots_deg[1] if len(metrics.overshoots_deg) > 1 else None
        if (amp, sw) == (20.0, 20.0):
            return {"first_overshoot": ImoCriterion("first_overshoot", first, 25.0, "deg")}
        if (amp, sw) == (10.0, 10.0):
            if lpp is None or speed is None:
                raise ValueError("imo_check of 10/10 zigzag metrics needs lpp (m) and a positive approach "
                                 "speed (m/s) for L/V (a record at rest has none)")
            if not speed > 0:
                raise ValueError(f"imo_check: the record's approach speed is {speed!r} m/s; expected a "
                                 "positive speed for the L/V of the 10/10 overshoot limits")
            lim1, lim2 = _overshoot_limits(full_scale_l_over_v(lpp, speed, 1.0 if scale is None else scale))
            return {
                "first_overshoot": ImoCriterion("first_overshoot", first, lim1, "deg"),
                "second_overshoot": ImoCriterion("second_overshoot", second, lim2, "deg"),
            }
        return {}
    raise TypeError(
        f"imo_check expects a Record, ZigzagMetrics or TurningMetrics, got {type(record_or_metrics).__name__}"
    )


# ---------------------------------------------------------------------------------- summary
def maneuver_metrics(record: Record) -> dict:
    """The metrics of a record as the JSON object of ``shipid metrics --json``.

    Keys: ``file`` (the record's label), ``ship``, ``maneuver`` (``"zigzag"``, ``"turning"`` or
    the record's kind), ``maneuver_name`` (SIMMAN-style, ``"zigzag -20 -20"``), ``scale``, ``overshoots_deg``, ``initial_turning_time_s``,
    ``time_to_check_yaw_s``, ``advance_L``, ``transfer_L``, ``tactical_diameter_L``,
    ``steady_diameter_L``, ``T90_s``, ``T180_s``, ``T360_s``, ``imo``. Keys that do not apply
    are None. ``imo`` is ``{"L_over_V_s": full-scale L/V (s) with V the approach speed, "criteria": {name:
    {"value", "limit", "unit", "passed"}}, "passed": all criteria met (None if there are none
    or a value is missing)}``; the criteria are those of :func:`imo_check`.
    """
    kind = record.maneuver.kind
    out = {
        "file": record.label,
        "ship": record.meta.ship,
        "maneuver": kind,
        "maneuver_name": record.maneuver.name,
        "scale": float(record.meta.scale),
        "overshoots_deg": None,
        "initial_turning_time_s": None,
        "time_to_check_yaw_s": None,
        "advance_L": None,
        "transfer_L": None,
        "tactical_diameter_L": None,
        "steady_diameter_L": None,
        "T90_s": None,
        "T180_s": None,
        "T360_s": None,
        "imo": None,
    }
    if kind == "zigzag":
        zz = zigzag_metrics(record)
        out["overshoots_deg"] = zz.overshoots_deg
        out["initial_turning_time_s"] = zz.initial_turning_time_s
        out["time_to_check_yaw_s"] = zz.time_to_check_yaw_s
        speed = approach_speed(record, zz.execute_times_s[0])
        imo = imo_check(zz, lpp=record.meta.lpp, speed=speed if speed > 0 else None, scale=record.meta.scale,
                        maneuver=record.maneuver)
    elif kind == "turning":
        tm = turning_metrics(record)
        for key in ("advance_L", "transfer_L", "tactical_diameter_L", "steady_diameter_L", "T90_s", "T180_s", "T360_s"):
            out[key] = getattr(tm, key)
        speed = approach_speed(record, tm.execute_time_s)
        imo = imo_check(tm)
    else:
        speed = approach_speed(record, float(record.t[0]))
        imo = {}
    verdicts = [c.passed for c in imo.values()]
    out["imo"] = {
        "L_over_V_s": full_scale_l_over_v(record.meta.lpp, speed, record.meta.scale) if speed > 0 else None,
        "criteria": {name: c.as_dict() for name, c in imo.items()},
        "passed": None if not verdicts or None in verdicts else all(verdicts),
    }
    return out


# ---------------------------------------------------------------------------------- errors
def channel_errors(measured: Record, predicted: Record, channels=("u", "v", "r", "psi")) -> dict:
    """MSE and RMSE per channel between two records on the measured record's time base.

    Parameters
    ----------
    measured, predicted : Record
        Where their times differ, ``predicted`` is interpolated linearly onto the times of
        ``measured`` that lie within its span.
    channels : sequence of str, default ("u", "v", "r", "psi")
        Channel names of :data:`shipid.records.record.CHANNELS`, in SI units (rad, rad/s).

    Returns
    -------
    dict
        ``{"mse": {channel: float}, "rmse": {channel: float}, "n_samples": int}``.

    Raises
    ------
    RecordError
        If the records are of different ships or scales (convert one with ``froude_scaled``),
        do not overlap in time (fewer than 2 common samples), or a channel is unknown.
    """
    from shipid.records.record import CHANNELS

    a, b = measured.meta, predicted.meta
    if a.ship.lower() != b.ship.lower() or not math.isclose(a.scale, b.scale, rel_tol=1e-9):
        raise RecordError(f"{predicted.label} ({b.ship} at scale {b.scale:g}) against {measured.label} "
                          f"({a.ship} at scale {a.scale:g}); expected the same ship at the same scale "
                          "(Record.froude_scaled converts a scale)")
    unknown = [c for c in channels if c not in CHANNELS or c == "t"]
    if unknown:
        raise RecordError(f"unknown channel(s) {unknown}; expected some of {[c for c in CHANNELS if c != 't']}")
    tm, tp = measured.t, predicted.t
    same = tm.size == tp.size and np.array_equal(tm, tp)
    if same:
        keep = np.ones(tm.size, bool)
    else:
        keep = (tm >= tp[0] - 1e-9 * max(1.0, abs(tp[0]))) & (tm <= tp[-1] + 1e-9 * max(1.0, abs(tp[-1])))
    if np.count_nonzero(keep) < 2:
        raise RecordError(
            f"{measured.label} (t {tm[0]:g}..{tm[-1]:g} s) and {predicted.label} (t {tp[0]:g}..{tp[-1]:g} s) "
            "do not overlap in time; expected at least 2 common samples"
        )
    mse, rmse = {}, {}
    for c in channels:
        a = getattr(measured, c)[keep]
        b = getattr(predicted, c) if same else np.interp(tm[keep], tp, getattr(predicted, c))
        value = float(np.mean((a - b) ** 2))
        mse[c] = value
        rmse[c] = math.sqrt(value)
    return {"mse": mse, "rmse": rmse, "n_samples": int(np.count_nonzero(keep))}
