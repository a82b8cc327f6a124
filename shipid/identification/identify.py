"""Identification: from maneuver records to a :class:`~shipid.model.ship_model.ShipModel`.

The regressors and targets of SPEC.md section 1: for every selected sample ``n`` of a
pre-processed record, the inputs are ``(u[n], v[n], r[n], delta[n])`` (or, with the RVM paper's
pairing ``pairing="next"``, ``(u[n], v[n], r[n], delta[n+1])``) and the targets are the
accelerations ``(du/dt, dv/dt, dr/dt)`` at ``n``, obtained by differentiating the smoothed speeds
(:mod:`shipid.training.preprocess`). One kernel regressor per acceleration (RVR, epsilon-SVR or nu-SVR) is
fitted on standardised inputs and targets; the standardisation is stored in each
:class:`~shipid.regression.expansion.KernelExpansion` of the model.

Records of one training set must be of one ship; a record at another scale ratio is converted by
Froude similarity to the scale of the first record. This module never imports the virtual tank.

Examples
--------
>>> from shipid.identification.identify import identify                       # doctest: +SKIP
>>> model = identify(records, method="rvm", gamma=(0.09, 0.08, 0.01))   # doctest: +SKIP
>>> model.save("models/kcs_rvm.json")                          # doctest: +SKIP
"""
from __future__ import annotations

import datetime as _dt
import math
import time
from dataclasses import dataclass, field

import numpy as np

from shipid.errors import ModelError, RecordError
from shipid.regression.expansion import KernelExpansion
from shipid.model.ship_model import INPUTS, OUTPUTS, ShipModel
from shipid.numerics import numerics_provenance
from shipid.records.record import Record

__all__ = ["check_model_dt", "check_records", "check_settings", "DEFAULTS", "fit_expansion",
           "hyperparameters", "identify", "identify_like", "make_estimator", "MAX_DT_RATIO",
           "METHODS", "MIN_SAMPLES", "model_from_expansions", "model_from_training_set",
           "PAIRINGS", "per_output", "prepare_record", "selected_samples", "training_set",
           "TrainingSet"]

#: Regression methods and the estimator each one fits.
METHODS = ("rvm", "eps-svr", "nu-svr")
#: Input pairings: the rudder of the same sample, or of the next one (RVM paper, Eq. 3).
PAIRINGS = ("same", "next")
#: Fewest samples a training set may have (a kernel model of 4 inputs fitted on fewer is noise).
MIN_SAMPLES = 20
#: Relative difference of Lpp (after Froude conversion) beyond which two records are different ships.
_LPP_RTOL = 0.01

#: Default hyperparameters per method (inputs and targets are standardised to unit variance).
#: ``u_scale`` multiplies the standardisation scale of the input u (a length scale of the kernel
#: along u relative to the other inputs: > 1 makes the model vary slowly with u, which
#: extrapolates better to the speed losses of turns than zigzag training data spans).
#: ``polynomial_degree`` (RVR only) adds every monomial of the standardised inputs of total degree
#: 1..degree to the RVR's candidate basis (an Abkowitz-like polynomial part); with it, ``gamma``
#: 0 means no kernel columns at all (a polynomial-only dictionary).
DEFAULTS = {
    "rvm": {"gamma": 0.1, "noise_variance": None, "u_scale": 1.0, "polynomial_degree": 0},
    "eps-svr": {"gamma": 0.1, "C": 5.0, "epsilon": 0.01, "u_scale": 1.0},
    "nu-svr": {"gamma": 0.1, "C": 5.0, "nu": 0.5, "u_scale": 1.0},
}
_ALLOWED = {"rvm": ("gamma", "noise_variance", "u_scale", "polynomial_degree"), "eps-svr": ("gamma", "C", "epsilon", "u_scale"),
            "nu-svr": ("gamma", "C", "nu", "u_scale")}
#: The values each setting may take (checked by :func:`check_settings` before any fit): what is
#: expected, in words, and the test. ``gamma`` may be 0 only for an RVR with a polynomial part.
_VALID = {
    "gamma": ("a number >= 0", lambda v: v >= 0),
    "C": ("a positive number", lambda v: v > 0),
    "epsilon": ("a number >= 0", lambda v: v >= 0),
    "nu": ("a number in (0, 1]", lambda v: 0 < v <= 1),
    "noise_variance": ("a positive number or None (estimated)", lambda v: v > 0),
    "u_scale": ("a positive number", lambda v: v > 0),
    "polynomial_degree": ("a whole number >= 0", lambda v: v >= 0 and float(v) == int(v)),
}
#: Largest model step :func:`identify` accepts, in sample steps of the training set: the
#: accelerations are fitted on states one sample step apart, and an explicit step many times
#: longer leaves the region where they describe the motion (``dt`` 1e9 s diverges at its first step).
MAX_DT_RATIO = 10.0


# ---------------------------------------------------------------------------- training sets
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


# ---------------------------------------------------------------------------- hyperparameters
def per_output(value, name: str) -> dict:
    """One value per output from a scalar, a sequence of 3, a ``"a,b,c"`` string or a dict."""
    if value is None:
        return {k: None for k in OUTPUTS}
    if isinstance(value, str):
        parts = [p for p in value.split(",") if p.strip()]
        try:
            value = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"{name}: cannot read {value!r}; expected a number or three comma-separated numbers") from None
        if len(value) == 1:
            value = value[0]
    if isinstance(value, dict):
        unknown = set(value) - set(OUTPUTS)
        if unknown:
            raise ValueError(f"{name}: unknown outputs {sorted(unknown)}; expected keys {list(OUTPUTS)}")
        return {k: value.get(k) for k in OUTPUTS}
    if np.ndim(value) == 0:
        return {k: float(value) for k in OUTPUTS}
    values = list(value)
    if len(values) != len(OUTPUTS):
        raise ValueError(f"{name}: {len(values)} values, expected 1 or {len(OUTPUTS)} (u, v, r)")
    return {k: (None if v is None else float(v)) for k, v in zip(OUTPUTS, values)}


def hyperparameters(method: str, **given) -> dict:
    # noise_variance (RVR only): None estimates it; a float fixes it, in standardised target units.
    """The per-output settings ``{"u": {...}, "v": {...}, "r": {...}}`` of a method.

    Unset values take :data:`DEFAULTS`; a setting the method does not use, or a value outside
    those it may take (:func:`check_settings`), raises.
    """
    if method not in METHODS:
        raise ValueError(f"method {method!r}; expected one of {METHODS}")
    out = {k: dict(DEFAULTS[method]) for k in OUTPUTS}
    for name, value in given.items():
        if value is None:
            continue
        if name not in _ALLOWED[method]:
            raise ValueError(f"{method} takes {_ALLOWED[method]}, not {name!r}")
        for k, v in per_output(value, name).items():
            if v is not None:
                out[k][name] = v
    for k in OUTPUTS:
        check_settings(method, out[k], k)
    return out


def check_settings(method: str, params: dict, output: str | None = None) -> None:
    """Refuse a setting outside the values it may take, before any fit.

    Parameters
    ----------
    method : {"rvm", "eps-svr", "nu-svr"}
    params : dict
        Settings of one output (``gamma``, ``C``, ...; None means the default or estimated).
    output : str, optional
        The output they are for, named in the message.

    Raises
    ------
    ModelError
        Naming the setting, the output, the value and what was expected (scikit-learn's own
        check would raise its InvalidParameterError only inside the fit).
    """
    where = "" if output is None else f" of output {output!r}"
    for name, value in params.items():
        if value is None or name not in _VALID:
            continue
        expected, accept = _VALID[name]
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not (math.isfinite(number) and accept(number)):
            raise ModelError(f"{method}: {name}{where} is {value!r}; expected {expected}")
    gamma, degree = params.get("gamma"), params.get("polynomial_degree") or 0
    if gamma is not None and float(gamma) == 0.0 and not (method == "rvm" and degree >= 1):
        needs = ("(no kernel columns) needs polynomial_degree >= 1" if method == "rvm"
                 else "(no kernel columns); expected a positive RBF width")
        raise ModelError(f"{method}: gamma 0{where} {needs}")


def check_model_dt(dt, sample_dt: float) -> None:
    """Refuse a model step that is not positive or longer than :data:`MAX_DT_RATIO` times the
    training set's sample step ``sample_dt`` (s)."""
    if dt is None:
        return
    if not (math.isfinite(dt) and dt > 0):
        raise ModelError(f"dt {dt!r}; expected a positive model step in s")
    if dt > MAX_DT_RATIO * sample_dt:
        raise ModelError(
            f"dt {dt:g} s is {dt / sample_dt:.3g} times the records' sample step {sample_dt:g} s; "
            f"expected at most {MAX_DT_RATIO:g} times it ({MAX_DT_RATIO * sample_dt:g} s): the "
            "accelerations were fitted one sample step apart")


def make_estimator(method: str, params: dict, *, rvr_options=None):
    """An unfitted estimator for one output (its settings checked by :func:`check_settings`)."""
    check_settings(method, params)
    if method == "rvm":
        from shipid.regression.rvr import RVR

        # A fixed seed: fits with more candidates than the working set start from a random
        # subset, and an identified model must be reproducible from its provenance.
        options = {"random_state": 0, **(rvr_options or {})}
        if params.get("noise_variance") is not None:
            options["noise_variance"] = float(params["noise_variance"])
        degree = int(params.get("polynomial_degree") or 0)
        gamma = float(params["gamma"])
        if gamma == 0.0:
            return _validated(RVR(kernel=None, polynomial_degree=degree, **options))
        return _validated(RVR(kernel="rbf", gamma=gamma, polynomial_degree=degree, **options))
    from sklearn.svm import SVR, NuSVR

    if method == "eps-svr":
        return _validated(SVR(kernel="rbf", gamma=float(params["gamma"]), C=float(params["C"]),
                              epsilon=float(params["epsilon"])))
    if method == "nu-svr":
        return _validated(NuSVR(kernel="rbf", gamma=float(params["gamma"]), C=float(params["C"]),
                                nu=float(params["nu"])))
    raise ValueError(f"method {method!r}; expected one of {METHODS}")


def _validated(estimator):
    """``estimator`` once scikit-learn's parameter check passed; its InvalidParameterError (which
    would otherwise come from inside the fit, as a traceback of scikit-learn) as a ModelError
    naming the estimator."""
    try:
        estimator._validate_params()
    except ValueError as err:  # InvalidParameterError subclasses ValueError
        raise ModelError(f"{type(estimator).__name__}: {err}") from None
    return estimator


def _standardisation(values):
    mean = values.mean(axis=0)
    scale = values.std(axis=0)
    return mean, np.where(scale > 1e-12 * np.maximum(1.0, np.abs(mean)), scale, 1.0)


def fit_expansion(ts: TrainingSet, output: str, method: str, params: dict, *,
                  rvr_options=None, standardisation=None) -> KernelExpansion:
    """Fit the regressor of one acceleration and reduce it to a kernel expansion.

    ``standardisation`` = ``(mean, scale)`` of the inputs (before ``u_scale``) replaces the
    training set's own, so that fits on different sets share one input space (and can be
    averaged: :func:`shipid.regression.expansion.average`)."""
    j = OUTPUTS.index(output)
    x_mean, x_scale = _standardisation(ts.X) if standardisation is None else \
        (np.asarray(standardisation[0], float), np.asarray(standardisation[1], float))
    check_settings(method, params, output)
    u_scale = 1.0 if params.get("u_scale") is None else float(params["u_scale"])
    x_scale = x_scale * np.array([u_scale, 1.0, 1.0, 1.0])
    y = ts.Y[:, j]
    y_mean, y_scale = _standardisation(y[:, None])
    Z = (ts.X - x_mean) / x_scale
    target = (y - y_mean[0]) / y_scale[0]
    estimator = make_estimator(method, {k: v for k, v in params.items() if k != "u_scale"},
                               rvr_options=rvr_options)
    estimator.fit(Z, target)
    expansion = KernelExpansion.from_estimator(
        estimator, input_mean=x_mean, input_scale=x_scale,
        output_mean=float(y_mean[0]), output_scale=float(y_scale[0]),
    )
    hyper = dict(expansion.hyperparameters)
    hyper.update({k: float(v) for k, v in params.items() if v is not None})
    hyper["method"] = method
    return KernelExpansion(**{**_fields(expansion), "hyperparameters": hyper})


def _fields(expansion: KernelExpansion) -> dict:
    return {name: getattr(expansion, name) for name in (
        "centres", "weights", "bias", "kernel", "gamma", "input_mean", "input_scale",
        "output_mean", "output_scale", "estimator", "noise_variance", "sigma", "hyperparameters",
        "monomials", "monomial_weights")}


def model_from_training_set(ts: TrainingSet, method: str = "rvm", *, settings=None,
                            integrator: str = "euler", dt: float | None = None,
                            rvr_options=None, provenance=None, standardisation=None) -> ShipModel:
    """Fit the three expansions of a training set into a :class:`ShipModel` (``standardisation``:
    see :func:`fit_expansion`)."""
    settings = settings if settings is not None else hyperparameters(method)
    check_model_dt(dt, ts.dt)
    start = time.perf_counter()
    expansions = {k: fit_expansion(ts, k, method, settings[k], rvr_options=rvr_options,
                                   standardisation=standardisation)
                  for k in OUTPUTS}
    return model_from_expansions(ts, method, expansions, settings=settings, integrator=integrator,
                                 dt=dt, provenance=provenance, fit_time=time.perf_counter() - start)


def model_from_expansions(ts: TrainingSet, method: str, expansions: dict, *, settings: dict,
                          integrator: str = "euler", dt: float | None = None, provenance=None,
                          fit_time: float | None = None) -> ShipModel:
    """The :class:`ShipModel` of expansions fitted on ``ts`` with ``settings`` (per output):
    its envelope, initial state and provenance from the training set."""
    check_model_dt(dt, ts.dt)
    low, high = ts.envelope
    prov = {
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "shipid_version": _version(),
        "method": method,
        "hyperparameters": {k: dict(settings[k]) for k in OUTPUTS},
        "pairing": ts.pairing,
        "samples": len(ts),
        "sample_dt_s": ts.dt,
        "records": ts.sources,
        "rudder": dict(ts.rudder),
        "n_vectors": {k: expansions[k].n_vectors for k in OUTPUTS},
        "n_monomials": {k: expansions[k].n_monomials for k in OUTPUTS},
        "fit_time_s": fit_time,
        # how the fit computed: an RVR fit on finely sampled records follows its BLAS kernels
        "numerics": numerics_provenance(),
    }
    prov.update(provenance or {})
    return ShipModel(
        expansions=expansions, ship=ts.ship, lpp=ts.lpp, scale=ts.scale, method=integrator,
        dt=float(dt if dt is not None else ts.dt), envelope_low=low, envelope_high=high,
        initial_state=ts.initial_state, provenance=prov,
    )


def identify(records, method: str = "rvm", *, gamma=None, C=None, epsilon=None, nu=None,
             noise_variance=None, u_scale=None, polynomial_degree=None,
             window=None, every=1, pairing="same", smoothing=None, resample_dt=None,
             cutoff_period=None, integrator: str = "euler", dt: float | None = None, rvr_options=None,
             provenance=None) -> ShipModel:
    """Identify a ship model from maneuver records.

    Parameters
    ----------
    records : sequence of Record
        Records of one ship (any source, any scale; converted to the first record's scale).
    method : {"rvm", "eps-svr", "nu-svr"}
        RVR (Tipping & Faul fast marginal likelihood), epsilon-SVR or nu-SVR (libsvm).
    gamma, C, epsilon, nu : float, sequence of 3, ``"a,b,c"`` or dict, optional
        RBF width and SVR settings, one for all outputs or one per output (u, v, r), in the
        standardised space (inputs and targets of unit variance). Unset: :data:`DEFAULTS`.
    noise_variance : float, sequence of 3 or dict, optional
        RVR only: fixed noise variance in standardised target units (a fraction of the target
        variance); None estimates it (Tipping & Faul).
    u_scale : float, sequence of 3 or dict, optional
        Multiplier of the standardisation scale of the input u (see :data:`DEFAULTS`).
    polynomial_degree : int, sequence of 3 or dict, optional
        RVR only: also offer every monomial of the standardised inputs of total degree 1 to this
        (an Abkowitz-like polynomial part) as candidate basis functions; 0 (default) none. With
        ``polynomial_degree >= 1``, a ``gamma`` of 0 drops the kernel columns.
    window, every, pairing, smoothing, resample_dt, cutoff_period
        Selection and pre-processing, see :func:`training_set`.
    integrator : {"euler", "rk4"}
        Integrator stored in the model (the papers use Euler).
    dt : float, optional
        Internal step of the model, s; default the sample step of the training records; at most
        :data:`MAX_DT_RATIO` (10) times it.
    rvr_options : dict, optional
        Extra keyword arguments of :class:`shipid.regression.rvr.RVR` (e.g. ``max_iter``).
    provenance : dict, optional
        Extra facts stored in the model's provenance.

    Returns
    -------
    ShipModel
        With provenance: the records used and their selections, the settings, the number of
        vectors per output and the fit time.
    """
    settings = hyperparameters(method, gamma=gamma, C=C, epsilon=epsilon, nu=nu,
                               noise_variance=noise_variance, u_scale=u_scale,
                               polynomial_degree=polynomial_degree)
    ts = training_set(records, window=window, every=every, pairing=pairing,
                      smoothing=smoothing, resample_dt=resample_dt, cutoff_period=cutoff_period)
    extra = {"selection": {"window": window, "every": every, "smoothing": smoothing,
                           "resample_dt": resample_dt, "cutoff_period_s": cutoff_period}}
    extra.update(provenance or {})
    return model_from_training_set(ts, method, settings=settings, integrator=integrator, dt=dt,
                                   rvr_options=rvr_options, provenance=extra)


def identify_like(saved: ShipModel, records: dict, *, refine: bool = True,
                  provenance=None) -> ShipModel:
    """Identify a model from ``records`` with the protocol and settings of a saved model.

    The saved model's provenance names the training maneuvers, the window and sub-sampling of
    each, the input pairing, the smoothing cutoff, the integrator, the hyperparameters per output
    and any output-error refinement; the same identification is repeated on the given records.

    Parameters
    ----------
    saved : ShipModel
        A model identified by this library (its provenance says how).
    records : dict
        Records by maneuver name (``"zigzag -10 -10"``); those the saved model was trained on are
        used.
    refine : bool
        Repeat the saved model's output-error refinement too (if it had one).
    provenance : dict, optional
        Extra facts stored in the new model's provenance.
    """
    prov = saved.provenance
    missing = [r["maneuver"] for r in prov["records"] if r["maneuver"] not in records]
    if missing:
        raise RecordError(f"no record of {missing}: the saved model was trained on "
                          f"{[r['maneuver'] for r in prov['records']]}")
    protocol = prov.get("protocol", {})
    used = [records[r["maneuver"]] for r in prov["records"]]
    ts = training_set(used, window=[r["window_s"] for r in prov["records"]],
                      every=[r["every"] for r in prov["records"]], pairing=prov["pairing"],
                      cutoff_period=protocol.get("cutoff_period_s"))
    extra = {"repeats": prov.get("experiment"), "protocol": protocol, **(provenance or {})}
    model = model_from_training_set(ts, prov["method"], settings=prov["hyperparameters"],
                                    integrator=saved.method, dt=saved.dt, provenance=extra)
    if refine and prov.get("refinement"):
        from shipid.identification.refine import refine_like

        model = refine_like(saved, model, used)
    return model


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("shipid")
    except PackageNotFoundError:  # an uninstalled checkout
        return "unknown"
