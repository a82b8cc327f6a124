"""The IMO MSC.137(76) criteria of a maneuver and the metrics of a record as one summary
(SPEC.md section 4).

:func:`imo_check` applies the criteria with their L/V bands (advance and tactical diameter of a
turning circle; first and second overshoots of the 10/10 and 20/20 zigzags) to a record or to
metrics already measured (:mod:`shipid.evaluation.zigzag`, :mod:`shipid.evaluation.turning`);
:func:`maneuver_metrics` is the JSON object of ``shipid metrics``. Prediction scores (errors of a
prediction against a record) are in :mod:`shipid.evaluation.scores`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from shipid.evaluation.events import approach_speed
from shipid.evaluation.turning import turning_metrics, TurningMetrics
from shipid.evaluation.zigzag import zigzag_metrics, ZigzagMetrics
from shipid.records.record import Record

__all__ = ["full_scale_l_over_v", "imo_check", "ImoCriterion", "maneuver_metrics"]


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


def _overshoot_limits(l_over_v: float) -> tuple[float, float]:
    """IMO limits of the first and second overshoot of the 10/10 zigzag for this L/V (s)."""
    if l_over_v < 10:
        return 10.0, 25.0
    if l_over_v < 30:
        return 5.0 + 0.5 * l_over_v, 17.5 + 0.75 * l_over_v
    return 20.0, 40.0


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
