"""Pre-processing of maneuver records: smoothing, resampling, accelerations, standardisation.

The nu-SVR identification of Wang et al. (Ocean Eng. 2020) smooths the measured speeds with a
cubic smoothing spline, interpolates linearly to a fixed step of 0.15 s, takes accelerations by
differentiating the smoothed speeds, and standardises every input and output. This module holds
those steps as functions of a :class:`~shipid.records.record.Record`.

Choice of smoothing
-------------------
The cubic smoothing spline minimises ``sum (y_i - f(t_i))^2 + lam * integral f''(t)^2 dt``
(:func:`scipy.interpolate.make_smoothing_spline`). On samples at a uniform step ``h`` it acts as
a low-pass filter of gain ``1 / (1 + h lam omega^4)``, so a *cutoff period* ``T_c`` (gain 1/2)
fixes ``lam = (T_c / 2 pi)^4 / h``; a sine of period ``2 T_c`` keeps 94 % of its amplitude,
one of ``T_c / 2`` 6 %. By default ``T_c = 0.2 L/U`` (L the record's lpp, U its approach
speed): 1.2 s for the HSVA KVLCC2 model, 8 s for the full-scale ship, 0.6 s for the KCS model,
well below the periods of maneuvering motion (a zigzag's period is 5-10 L/U) and above sensor
noise and the 3-digit quantisation of the MARIN files. ``lam`` may be given directly instead, or
chosen by generalised cross-validation (``"gcv"``, scipy's default; slow on long records and
little smoothing of quantised data).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.interpolate import make_interp_spline, make_smoothing_spline

from shipid.errors import RecordError
from shipid.records.record import CHANNELS, Record, check_yaw_rate_units

__all__ = [
    "DEFAULT_CUTOFF_LU",
    "PAPER_STEP_S",
    "cutoff_lam",
    "default_cutoff_period",
    "smoothing_spline",
    "smooth",
    "resample",
    "accelerations",
    "prepare",
    "Standardiser",
]

#: Default cutoff period of the smoothing spline, in units of L/U (see the module docstring).
DEFAULT_CUTOFF_LU = 0.2
#: The resampling step of the nu-SVR paper (model scale), s.
PAPER_STEP_S = 0.15
#: Speed channels that are smoothed and differentiated.
SPEEDS = ("u", "v", "r")


def cutoff_lam(cutoff_period: float, step: float) -> float:
    """Smoothing-spline ``lam`` (s^3) whose gain is 1/2 at ``cutoff_period`` (s) for samples ``step`` (s) apart."""
    if not (cutoff_period > 0 and step > 0):
        raise ValueError(f"cutoff_period and step must be positive, got {cutoff_period!r} and {step!r}")
    return (cutoff_period / (2 * math.pi)) ** 4 / step


def default_cutoff_period(record: Record) -> float:
    """``DEFAULT_CUTOFF_LU * L / U`` (s), with U the record's median speed over its first 5 %."""
    head = max(2, len(record) // 20)
    speed = float(np.median(record.speed[:head]))
    if speed <= 0:
        speed = float(np.max(record.speed))
    if speed <= 0:
        raise RecordError(f"{record.label}: the ship does not move; cannot choose a smoothing from L/U")
    return DEFAULT_CUTOFF_LU * record.meta.lpp / speed


def smoothing_spline(t, y, *, lam=None, cutoff_period: float | None = None):
    """Cubic smoothing spline of ``y(t)``, a :class:`scipy.interpolate.BSpline`.

    Parameters
    ----------
    t, y : array_like of shape (n,)
        Strictly increasing times and values.
    lam : float or "gcv", optional
        Penalty weight of ``integral f''^2`` (s^3 for t in s); ``0`` interpolates (a cubic
        interpolating spline); ``"gcv"`` chooses it by generalised cross-validation.
    cutoff_period : float, optional
        Period (s) at which the spline halves a sine; sets ``lam`` by :func:`cutoff_lam` with the
        median step. Exactly one of ``lam`` and ``cutoff_period`` must be given.

    Returns
    -------
    BSpline
        Call it for values; ``.derivative()`` for derivatives.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if (lam is None) == (cutoff_period is None):
        raise ValueError("give exactly one of lam and cutoff_period")
    if cutoff_period is not None:
        lam = cutoff_lam(cutoff_period, float(np.median(np.diff(t))))
    if isinstance(lam, str):
        if lam != "gcv":
            raise ValueError(f"lam must be a number or 'gcv', got {lam!r}")
        return make_smoothing_spline(t, y)
    if lam < 0:
        raise ValueError(f"lam must be >= 0, got {lam!r}")
    if lam == 0:
        return make_interp_spline(t, y, k=3)
    return make_smoothing_spline(t, y, lam=float(lam))


def _splines(record: Record, channels, smoothing, cutoff_period):
    if smoothing is not None and cutoff_period is not None:
        raise ValueError("give smoothing (lam) or cutoff_period, not both")
    if smoothing is None and cutoff_period is None:
        cutoff_period = default_cutoff_period(record)
    unknown = [c for c in channels if c not in CHANNELS or c == "t"]
    if unknown:
        raise RecordError(f"unknown channel(s) {unknown}; expected some of {[c for c in CHANNELS if c != 't']}")
    return {
        c: smoothing_spline(record.t, getattr(record, c), lam=smoothing, cutoff_period=cutoff_period)
        for c in channels
    }


def smooth(record: Record, channels=SPEEDS, *, smoothing=None, cutoff_period: float | None = None) -> Record:
    """The record with some channels replaced by their cubic smoothing splines.

    Parameters
    ----------
    record : Record
    channels : sequence of str, default ("u", "v", "r")
    smoothing : float or "gcv", optional
        The spline's ``lam`` (see :func:`smoothing_spline`).
    cutoff_period : float, optional
        Cutoff period, s. When neither is given, :func:`default_cutoff_period`.

    Returns
    -------
    Record
        Same times and metadata; ``meta.extra["smoothing"]`` says how it was smoothed.
    """
    splines = _splines(record, channels, smoothing, cutoff_period)
    values = {c: s(record.t) for c, s in splines.items()}
    return replace(record, **values, meta=_note(record, channels, smoothing, cutoff_period))


def _note(record, channels, smoothing, cutoff_period):
    if smoothing is None and cutoff_period is None:
        cutoff_period = default_cutoff_period(record)
    extra = dict(record.meta.extra)
    extra["smoothing"] = {"channels": list(channels), "lam": smoothing, "cutoff_period_s": cutoff_period}
    return replace(record.meta, extra=extra)


def resample(record: Record, dt: float, *, t0: float | None = None, t1: float | None = None) -> Record:
    """The record linearly interpolated to a fixed step.

    Parameters
    ----------
    record : Record
    dt : float
        Step, s (the nu-SVR paper uses 0.15 s at model scale: :data:`PAPER_STEP_S`).
    t0, t1 : float, optional
        First and last time, s; default the record's span. The new times are ``t0 + k dt`` up to
        ``t1`` (within a millionth of a step).

    Returns
    -------
    Record
        Every channel interpolated linearly (the heading is unwrapped, so this is safe).
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise RecordError(f"resample step must be a positive number of seconds, got {dt!r}")
    t0 = float(record.t[0]) if t0 is None else float(t0)
    t1 = float(record.t[-1]) if t1 is None else float(t1)
    if t0 < record.t[0] or t1 > record.t[-1] or t1 <= t0:
        raise RecordError(
            f"{record.label}: resample span {t0:g}..{t1:g} s; expected an interval within the "
            f"record's {record.t[0]:g}..{record.t[-1]:g} s"
        )
    count = int(math.floor((t1 - t0) / dt + 1e-6)) + 1
    t = t0 + dt * np.arange(count)
    values = {c: np.interp(t, record.t, getattr(record, c)) for c in CHANNELS if c != "t"}
    return replace(record, t=t, **values)


def accelerations(record: Record, *, smoothing=None, cutoff_period: float | None = None,
                  times=None) -> dict[str, np.ndarray]:
    """du/dt, dv/dt, dr/dt by differentiating the smoothing splines of u, v, r.

    Parameters
    ----------
    record : Record
    smoothing, cutoff_period :
        As in :func:`smooth` (default cutoff ``0.2 L/U``).
    times : array_like, optional
        Where to evaluate, s; default the record's times.

    Returns
    -------
    dict
        ``{"du_dt": m/s^2, "dv_dt": m/s^2, "dr_dt": rad/s^2}``, arrays like ``times``.
    """
    splines = _splines(record, SPEEDS, smoothing, cutoff_period)
    where = record.t if times is None else np.asarray(times, float)
    return {f"d{c}_dt": splines[c].derivative()(where) for c in SPEEDS}


def prepare(record: Record, *, smoothing=None, cutoff_period: float | None = None,
            resample_dt: float | None = None) -> tuple[Record, np.ndarray]:
    """Smooth the speeds, optionally resample, and differentiate: the training-set pipeline.

    The speeds u, v, r are replaced by their smoothing splines, then (if ``resample_dt``) every
    channel is interpolated linearly to that step, as in the nu-SVR paper; the accelerations are
    the splines' derivatives at the final times.

    Returns
    -------
    record : Record
        Smoothed (and resampled) record.
    acc : ndarray of shape (n_samples, 3)
        du/dt, dv/dt (m/s^2), dr/dt (rad/s^2) at ``record.t``.

    Raises
    ------
    RecordError
        A yaw rate that looks like deg/s by its nondimensional size
        (:func:`shipid.records.record.check_yaw_rate_units`).
    """
    check_yaw_rate_units(record)
    splines = _splines(record, SPEEDS, smoothing, cutoff_period)
    smoothed = replace(record, **{c: s(record.t) for c, s in splines.items()},
                       meta=_note(record, SPEEDS, smoothing, cutoff_period))
    if resample_dt is not None:
        smoothed = resample(smoothed, resample_dt)
    acc = np.column_stack([splines[c].derivative()(smoothed.t) for c in SPEEDS])
    return smoothed, acc


class Standardiser:
    """Zero mean, unit variance per column, and back.

    Parameters
    ----------
    with_mean : bool, default True
    with_std : bool, default True

    Attributes
    ----------
    mean_ : ndarray of shape (n_features,)
    scale_ : ndarray of shape (n_features,)
        Standard deviations; a column of zero variance gets scale 1 (it is only centred), so
        transforming never divides by zero.
    n_features_in_ : int

    Examples
    --------
    >>> s = Standardiser().fit([[1.0, 5.0], [3.0, 5.0]])
    >>> s.mean_.tolist(), s.scale_.tolist()
    ([2.0, 5.0], [1.0, 1.0])
    >>> s.transform([[3.0, 6.0]]).tolist()
    [[1.0, 1.0]]
    """

    def __init__(self, *, with_mean: bool = True, with_std: bool = True):
        self.with_mean = with_mean
        self.with_std = with_std

    def _check(self, X, fitting=False):
        X = np.asarray(X, dtype=float)
        one_d = X.ndim == 1
        if one_d:
            X = X[:, None]
        if X.ndim != 2:
            raise ValueError(f"X: wrong shape {X.shape}, expected (n_samples, n_features)")
        if not np.all(np.isfinite(X)):
            raise ValueError("X holds NaN or infinity; expected finite numbers")
        if not fitting:
            if not hasattr(self, "mean_"):
                raise ValueError("this Standardiser is not fitted yet; call fit first")
            if X.shape[1] != self.n_features_in_:
                raise ValueError(
                    f"X has {X.shape[1]} features, but Standardiser is expecting {self.n_features_in_} features as input"
                )
        return X, one_d

    def fit(self, X, y=None) -> "Standardiser":
        """Learn the column means and standard deviations of ``X`` (n_samples, n_features)."""
        X, _ = self._check(X, fitting=True)
        if X.shape[0] < 1:
            raise ValueError("X has 0 samples; expected at least 1")
        self.n_features_in_ = X.shape[1]
        self.mean_ = X.mean(axis=0) if self.with_mean else np.zeros(X.shape[1])
        scale = X.std(axis=0) if self.with_std else np.ones(X.shape[1])
        scale = np.where(scale > 1e-12 * np.maximum(1.0, np.abs(self.mean_)), scale, 1.0)
        self.scale_ = scale
        return self

    def transform(self, X) -> np.ndarray:
        """``(X - mean_) / scale_``, same shape as ``X``."""
        X, one_d = self._check(X)
        Z = (X - self.mean_) / self.scale_
        return Z[:, 0] if one_d else Z

    def inverse_transform(self, Z) -> np.ndarray:
        """``Z * scale_ + mean_``, same shape as ``Z``."""
        Z, one_d = self._check(Z)
        X = Z * self.scale_ + self.mean_
        return X[:, 0] if one_d else X

    def fit_transform(self, X, y=None) -> np.ndarray:
        """``fit(X).transform(X)``."""
        return self.fit(X).transform(X)
