"""Training sets: the (X, y) of an identification problem, built from maneuver records.

The regressors and targets of SPEC.md section 1: for every selected sample ``n`` of a
pre-processed record (:mod:`shipid.training.preprocess`), the inputs are
``(u[n], v[n], r[n], delta[n])`` (or, with the RVM paper's pairing ``pairing="next"``,
``(u[n], v[n], r[n], delta[n+1])``) and the targets are the accelerations
``(du/dt, dv/dt, dr/dt)`` at ``n``, obtained by differentiating the smoothed speeds.

Records of one training set must be of one ship; a record at another scale ratio is converted by
Froude similarity to the scale of the first record.

Examples
--------
>>> from shipid.training.sets import training_set                        # doctest: +SKIP
>>> ts = training_set(records, window=(0, 200), pairing="next")          # doctest: +SKIP
>>> ts.X.shape, ts.Y.shape                                               # doctest: +SKIP
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shipid.conventions import INPUTS, OUTPUTS
from shipid.errors import RecordError
from shipid.records.record import Record

__all__ = ["check_records", "MIN_SAMPLES", "PAIRINGS", "prepare_record", "selected_samples",
           "training_set", "TrainingSet"]

#: Input pairings: the rudder of the same sample, or of the next one (RVM paper, Eq. 3).
PAIRINGS = ("same", "next")
#: Fewest samples a training set may have (a kernel model of 4 inputs fitted on fewer is noise).
MIN_SAMPLES = 20
#: Relative difference of Lpp (after Froude conversion) beyond which two records are different ships.
_LPP_RTOL = 0.01


@dataclass
class TrainingSet:
    """Inputs and targets of one identification problem, in SI units at one scale.

    Attributes
    ----------
    X : ndarray of shape (n_samples, 4)
        Inputs ``(u, v, r, delta)`` in m/s, m/s, rad/s, rad.
    Y : ndarray of shape (n_samples, 3)
        Targets ``(du/dt, dv/dt, dr/dt)`` in m/s^2, m/s^2, rad/s^2.
    ship : str
    lpp : float
        Length between perpendiculars at ``scale``, m.
    scale : float
        Scale ratio of every sample (1.0 = full scale).
    dt : float
        Sample step of the pre-processed records, s.
    pairing : {"same", "next"}
    sources : list of dict
        One entry per record: label, maneuver, original scale, samples used, selection.
    """

    X: np.ndarray
    Y: np.ndarray
    ship: str = ""
    lpp: float = 1.0
    scale: float = 1.0
    dt: float = 0.1
    pairing: str = "same"
    sources: list = field(default_factory=list)
    initial_state: dict = field(default_factory=dict)
    rudder: dict = field(default_factory=dict)

    def __post_init__(self):
        X = np.asarray(self.X, dtype=float)
        Y = np.asarray(self.Y, dtype=float)
        if X.ndim != 2 or X.shape[1] != len(INPUTS):
            raise RecordError(f"X: wrong shape {X.shape}, expected (n_samples, {len(INPUTS)}) for {INPUTS}")
        if Y.ndim != 2 or Y.shape != (X.shape[0], len(OUTPUTS)):
            raise RecordError(f"Y: wrong shape {Y.shape}, expected ({X.shape[0]}, {len(OUTPUTS)}) "
                              f"(d{'/dt, d'.join(OUTPUTS)}/dt)")
        for name, values, columns in (("X", X, INPUTS), ("Y", Y, [f"d{c}/dt" for c in OUTPUTS])):
            bad = ~np.isfinite(values)
            if bad.any():
                row, col = np.argwhere(bad)[0]
                raise RecordError(
                    f"training set: {name} column {columns[col]!r} holds NaN or infinity at sample "
                    f"{row} ({int(bad.sum())} in all); expected finite numbers"
                )
        if X.shape[0] < MIN_SAMPLES:
            raise RecordError(
                f"training set has {X.shape[0]} samples, expected at least {MIN_SAMPLES} "
                "(select a longer window, a smaller 'every' or more records)"
            )
        if self.pairing not in PAIRINGS:
            raise RecordError(f"pairing {self.pairing!r}; expected one of {PAIRINGS}")
        self.X, self.Y = X, Y

    def __len__(self) -> int:
        return self.X.shape[0]

    @property
    def envelope(self) -> tuple[np.ndarray, np.ndarray]:
        """Training range ``(low, high)`` of the inputs (u, v, r, delta)."""
        return self.X.min(axis=0), self.X.max(axis=0)


def check_records(records) -> tuple[list[Record], float]:
    """Put records of one ship on the scale of the first one.

    Returns the converted records and that scale. Raises :class:`RecordError` when the records
    are of different ships (by name, or by Lpp once the scales agree) or when none is given.
    """
    records = list(records)
    if not records:
        raise RecordError("no records given; expected at least one Record")
    for k, rec in enumerate(records):
        if not isinstance(rec, Record):
            raise RecordError(f"records[{k}] is a {type(rec).__name__}, expected a shipid Record")
    first = records[0]
    scale = first.meta.scale
    out = []
    for rec in records:
        if rec.meta.ship != first.meta.ship:
            raise RecordError(
                f"{rec.label}: ship {rec.meta.ship!r}, expected {first.meta.ship!r} like {first.label}; "
                "a training set holds one ship (records of one ship at other scales are converted)"
            )
        if not math.isclose(rec.meta.scale, scale, rel_tol=1e-9):
            rec = rec.froude_scaled(scale)
        if not math.isclose(rec.meta.lpp, first.meta.lpp, rel_tol=_LPP_RTOL):
            raise RecordError(
                f"{rec.label}: Lpp {rec.meta.lpp:.4g} m at scale {scale:g}, expected {first.meta.lpp:.4g} m "
                f"like {first.label}; different hulls cannot share a training set"
            )
        out.append(rec)
    return out, scale


def _per_record(spec, n_records: int, what: str) -> list:
    """One selection per record from a single value or a list with one entry per record."""
    if what == "window":
        single = spec is None or (len(spec) == 2 and all(v is None or np.ndim(v) == 0 for v in spec))
    else:
        single = np.ndim(spec) == 0
    if single:
        return [spec] * n_records
    spec = list(spec)
    if len(spec) != n_records:
        raise RecordError(f"{what}: {len(spec)} entries, expected one for all records or {n_records} (one per record)")
    return spec


def selected_samples(t, window=None, every=1, label: str = "record", minimum: int = 1) -> np.ndarray:
    """Indices of the samples of times ``t`` inside ``window`` (``(t0, t1)``, either bound may be
    None), every ``every``-th of them: the selection of :func:`training_set`. Raises
    :class:`RecordError` when fewer than ``minimum`` are kept."""
    keep = np.ones(t.size, bool)
    if window is not None:
        t0, t1 = window
        if t0 is not None:
            keep &= t >= t0
        if t1 is not None:
            keep &= t <= t1
    if int(every) != every or every < 1:
        raise RecordError(f"every must be a positive integer, got {every!r}")
    index = np.flatnonzero(keep)[:: int(every)]
    if index.size < minimum:
        raise RecordError(f"{label}: the selection {window} keeps {index.size} sample(s), expected at "
                          f"least {minimum} (record spans {t[0]:g} to {t[-1]:g} s)")
    return index


def prepare_record(record: Record, *, smoothing=None, resample_dt=None, cutoff_period=None):
    """Smooth (and optionally resample) a record and differentiate its speeds.

    Returns ``(record, accelerations)`` where ``record`` has the smoothed speeds on the new time
    base and ``accelerations`` is ``(n_samples, 3)`` of du/dt, dv/dt, dr/dt (SI).
    """
    from shipid.training import preprocess

    return preprocess.prepare(record, smoothing=smoothing, resample_dt=resample_dt,
                              cutoff_period=cutoff_period)


def training_set(records, *, window=None, every=1, pairing="same", smoothing=None,
                 resample_dt=None, cutoff_period=None) -> TrainingSet:
    """Inputs and targets from records (SPEC.md section 1).

    Parameters
    ----------
    records : sequence of Record
        Records of one ship; other scales are converted to the first record's scale.
    window : (t0, t1) or list of them, optional
        Part of each record used (s, in the record's own time after Froude conversion); one
        tuple for all records or one per record; either bound may be None.
    every : int or list of int
        Keep every k-th sample of the selected part (after resampling).
    pairing : {"same", "next"}
        ``"same"``: inputs ``(u, v, r, delta)[n]``; ``"next"``: ``(u, v, r)[n]`` with
        ``delta[n+1]`` (the RVM paper's Eq. 3). Targets are the accelerations at ``n``.
    smoothing : float, optional
        Smoothing of the cubic spline (passed to :func:`shipid.training.preprocess.prepare`).
    resample_dt : float, optional
        Resample every record to this step (s) before selecting, as the nu-SVR paper does.
    cutoff_period : float, optional
        Cutoff period of the smoothing spline, s at the first record's scale (default
        :data:`shipid.training.preprocess.DEFAULT_CUTOFF_LU` L/U).

    Returns
    -------
    TrainingSet
    """
    if pairing not in PAIRINGS:
        raise RecordError(f"pairing {pairing!r}; expected one of {PAIRINGS}")
    if isinstance(records, Record):  # one record is a list of one, not an iterable of channels
        records = [records]
    originals = list(records)
    records, scale = check_records(originals)
    windows = _per_record(window, len(records), "window")
    steps = _per_record(every, len(records), "every")
    X, Y, sources, dts = [], [], [], []
    for k, rec in enumerate(records):
        prepared, acc = prepare_record(rec, smoothing=smoothing, resample_dt=resample_dt,
                                       cutoff_period=cutoff_period)
        t = prepared.t
        inputs = np.column_stack([prepared.u, prepared.v, prepared.r, prepared.delta])
        if pairing == "next":
            inputs = np.column_stack([inputs[:-1, :3], inputs[1:, 3]])
            acc, t = acc[:-1], t[:-1]
        win, step = windows[k], steps[k]
        index = selected_samples(t, win, step, rec.label)
        X.append(inputs[index])
        Y.append(acc[index])
        dts.append(prepared.dt)
        sources.append({
            "label": rec.label, "source": rec.meta.source, "maneuver": rec.meta.maneuver,
            "scale_of_record": originals[k].meta.scale,
            "samples": int(index.size), "window_s": None if win is None else list(win),
            "every": int(step), "t_first_s": float(t[index[0]]), "t_last_s": float(t[index[-1]]),
        })
    first = records[0]
    # Default initial state of the model: the approach of the first record (straight course).
    u0 = float(np.median(first.u[: max(3, min(10, len(first) // 20))]))
    rates = []
    for rec in records:
        d = np.abs(np.diff(rec.delta)) / np.diff(rec.t)
        rates.append(float(np.percentile(d, 99.5)) if d.size else 0.0)
    limit = max(float(np.max(np.abs(rec.delta))) for rec in records)
    return TrainingSet(
        X=np.vstack(X), Y=np.vstack(Y), ship=first.meta.ship, lpp=first.meta.lpp, scale=scale,
        dt=float(np.median(dts)), pairing=pairing, sources=sources,
        initial_state={"u0": u0},
        rudder={"rate_rad_s": max(rates), "limit_rad": limit},
    )
