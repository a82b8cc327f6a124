"""Hyperparameter search: dynamic-simulation hold-out (nu-SVR paper) and k-fold cross-validation.

Dynamic-simulation tuning (Wang et al. 2020, Sec. 3.3, Fig. 1): for each candidate setting, fit
the three regressors on the training set, then from ``k`` starting points of a hold-out record
simulate the free-running motion forward with the record's rudder and score the mean RMSE of the
displacements ``x`` and ``y`` (m, at the hold-out record's scale) over the simulated segments.
The grid is over ``C`` and ``gamma`` for the SVRs (``nu`` or ``epsilon`` fixed) and over
``gamma`` alone for the RVR. With ``mode="shared"`` one setting serves the three outputs; with
``mode="coordinate"`` the shared optimum is then refined output by output (the others held);
with ``mode="product"`` every combination of per-output settings is scored (``G^3`` models of a
``G``-point grid, from ``3 G`` fits, simulated together by :class:`shipid.model.grid.ModelGrid`).

Cross-validation (:func:`cross_validation_search`) scores the one-step error of each output on
``cv`` contiguous folds, as the paper compares it with; it tends to pick large ``gamma``.

Parallel execution uses joblib (``n_jobs``); ``scheduler="tcp://host:8786"`` sends the same jobs
to a Dask cluster through joblib's ``"dask"`` backend (needs ``distributed``)::

    from shipid.identification.tuning import dynamic_simulation_search
    result = dynamic_simulation_search(train, holdout, method="nu-svr",
                                       scheduler="tcp://10.0.0.5:8786", progress=True)

``progress=True`` draws a one-line progress bar on standard error.
"""
from __future__ import annotations

import contextlib
import itertools
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from shipid.errors import DivergenceError, ModelError, RecordError
from shipid.identification.identify import (
    OUTPUTS, TrainingSet, check_model_dt, check_settings, fit_expansion, hyperparameters,
    model_from_training_set, prepare_record, training_set,
)
from shipid.model.ship_model import check_integrator
from shipid.records.record import Record

__all__ = ["connect_scheduler", "cross_validation_search", "DEFAULT_C_GRID", "DEFAULT_GAMMA_GRID",
           "displacement_score", "dynamic_simulation_search", "holdout_score", "holdout_segments",
           "MODES", "PRODUCT_CHUNK", "PRODUCT_RESCORE", "product_scores", "product_search",
           "Progress", "run_jobs", "SCHEDULER_TIMEOUT_S", "SearchResult", "segment_starts"]

#: Default grids in the standardised space (targets of unit variance: C up to |mean +- 5 std| = 5).
DEFAULT_C_GRID = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)
DEFAULT_GAMMA_GRID = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
MODES = ("shared", "coordinate", "product")
#: Combinations per job of a product search. A job replays them on the k hold-out segments as
#: one batch of k x PRODUCT_CHUNK rows, with one work array of rows x vectors of the largest
#: expansion (ModelGrid.workspace): about 40 MB per 1,000 vectors at the default k = 5 in single
#: precision (80 MB in double).
PRODUCT_CHUNK = 2000
#: Best screened combinations of a product search re-scored exactly (double precision, one
#: model at a time through :func:`holdout_score`).
PRODUCT_RESCORE = 10
#: Seconds a search waits for a Dask scheduler before saying it cannot be reached.
SCHEDULER_TIMEOUT_S = 3.0


@dataclass
class SearchResult:
    """Outcome of a hyperparameter search.

    Attributes
    ----------
    kind : str
        ``"dynamic-simulation"`` or ``"<cv>-fold CV"``.
    method : str
    best : dict
        Per-output settings ``{"u": {...}, "v": {...}, "r": {...}}`` of the best candidate.
    best_score : float or dict
        Its score (mean displacement RMSE, m; or per-output CV MSE in standardised units).
    candidates : list of dict
        Every setting tried with its score (``{"settings": ..., "score": ...}``); for a product
        search the re-scored best ones, exactly.
    elapsed_s : float
    mode : str, optional
        The dynamic-simulation search's mode (:data:`MODES`).
    table : dict, optional
        A product search's every combination: ``{"settings": {"u": [...], ...}`` (the
        candidates of each output), ``"combinations"`` (P, 3) indices into them, ``"scores"``
        (P,) their screened (single-precision) scores and ``"grid"`` the
        :class:`~shipid.model.grid.ModelGrid` of the fitted candidates (``grid.model(combination)``
        is any of the models without a refit)}.
    """

    kind: str
    method: str
    best: dict
    best_score: float | dict
    candidates: list = field(default_factory=list)
    elapsed_s: float = 0.0
    mode: str | None = None
    table: dict | None = None

    def to_dict(self) -> dict:
        """JSON-ready summary (for a model's provenance)."""
        n = len(self.candidates) if self.table is None else len(self.table["scores"])
        return {"kind": self.kind, "method": self.method, **({"mode": self.mode} if self.mode else {}),
                "best": self.best, "best_score": self.best_score, "n_candidates": n,
                "elapsed_s": self.elapsed_s}


# ---------------------------------------------------------------------------- scoring
def _check_starting_points(k) -> None:
    if int(k) != k or k < 1:
        raise ValueError(f"k must be a positive number of starting points, got {k!r}")


def _check_n_jobs(n_jobs) -> None:
    if isinstance(n_jobs, bool) or int(n_jobs) != n_jobs or not (n_jobs == -1 or n_jobs >= 1):
        raise ValueError(f"n_jobs {n_jobs!r}; expected -1 (all cores) or a positive number of workers")


def segment_starts(n_samples: int, k: int, length: int) -> np.ndarray:
    """``k`` evenly spaced start indices leaving room for segments of ``length`` samples."""
    _check_starting_points(k)
    last = n_samples - length - 1
    if last < 0:
        raise RecordError(f"hold-out record has {n_samples} samples, fewer than one segment of {length + 1}")
    return np.unique(np.linspace(0, last, k).round().astype(int))


def holdout_segments(holdout: Record, k: int = 5, horizon_s: float | None = None) -> list:
    """The ``k`` segments of a hold-out record that :func:`holdout_score` simulates, each
    ``horizon_s`` seconds long (default: the record's duration divided by ``k``, at least 10
    samples), evenly spaced."""
    _check_starting_points(k)  # before the horizon divides by it
    if horizon_s is not None and not (math.isfinite(horizon_s) and horizon_s > 0):
        raise ValueError(f"horizon_s {horizon_s!r}; expected a positive time in s")
    t = holdout.t
    if horizon_s is None:
        horizon_s = (t[-1] - t[0]) / k
    length = max(10, int(round(horizon_s / holdout.dt)))
    length = min(length, len(holdout) - 1)
    return [holdout._take(slice(i, i + length + 1)) for i in segment_starts(len(holdout), k, length)]


def displacement_score(sse_x, sse_y, n: int):
    """A segment's score from the sums of squared errors of x and y over its ``n`` samples:
    the mean of the two RMSE."""
    return 0.5 * (np.sqrt(sse_x / n) + np.sqrt(sse_y / n))


def holdout_score(model, holdout: Record, *, k: int = 5, horizon_s: float | None = None) -> float:
    """Mean RMSE of the displacements x, y (m) over ``k`` simulated segments of a record.

    Each segment (:func:`holdout_segments`) starts from the record's state at its start and
    replays the record's rudder; the RMSE of x and of y over the segment are averaged, then over
    the segments. A simulation that diverges scores ``inf``.
    """
    import warnings

    from shipid.errors import ExtrapolationWarning

    scores = []
    for part in holdout_segments(holdout, k, horizon_s):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ExtrapolationWarning)
                pred = model.simulate(part, warn=False)
        except DivergenceError:  # scored; any other ModelError (another ship) is the caller's
            return math.inf
        ex = pred.x - part.x
        ey = pred.y - part.y
        scores.append(displacement_score(np.sum(ex**2), np.sum(ey**2), ex.size))
    value = float(np.mean(scores))
    return value if math.isfinite(value) else math.inf


def product_scores(grid, holdout: Record, combinations, *, k: int = 5, horizon_s: float | None = None,
                   dtype=np.float32) -> np.ndarray:
    """:func:`holdout_score` of the models of ``combinations`` (P, 3) of a
    :class:`~shipid.model.grid.ModelGrid`, simulated together (``inf`` where one diverges)."""
    model = grid.template
    # replayed at the models' scale (as ShipModel.simulate does), scored at the record's
    parts = [model.at_own_scale(p) for p in holdout_segments(holdout, k, horizon_s)]
    length_ratio = model.scale / holdout.meta.scale
    steps = [np.diff(p.t) for p in parts]
    # segments on one time base (to rounding: a resampled record's steps differ by 1e-14) run as
    # one batch on the first one's steps, otherwise one at a time
    same = all(s.shape == steps[0].shape and np.allclose(s, steps[0], rtol=1e-9, atol=0) for s in steps)
    batches = [(steps[0], parts)] if same else [(s, [p]) for s, p in zip(steps, parts)]
    scores = []
    for batch_steps, batch in batches:
        sse = grid.replay_errors(batch_steps, np.array([p.delta for p in batch]),
                                 np.array([p.state() for p in batch]), combinations, dtype=dtype)
        n = len(batch[0])
        scores += list(length_ratio * displacement_score(sse[:, :, 4], sse[:, :, 5], n))
    with np.errstate(invalid="ignore"):
        value = np.mean(scores, axis=0)
    return np.where(np.isfinite(value), value, math.inf)


def _score_candidate(ts, holdout, method, settings, k, horizon_s, integrator, dt, rvr_options,
                     max_vectors=None):
    """Fit one candidate and score it on the hold-out record (a joblib job)."""
    import warnings

    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = model_from_training_set(ts, method, settings=settings, integrator=integrator,
                                            dt=dt, rvr_options=rvr_options)
            if max_vectors is not None and max(e.n_vectors for e in model.expansions.values()) > max_vectors:
                return math.inf, time.perf_counter() - start
            score = holdout_score(model, holdout, k=k, horizon_s=horizon_s)
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        score = math.inf
    return score, time.perf_counter() - start


def _fit_candidate(ts, output, method, params, rvr_options):
    """One output's expansion at one setting (a joblib job); None where the fit fails."""
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fit_expansion(ts, output, method, params, rvr_options=rvr_options)
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        return None


def _product_chunk(grid, holdout, combinations, k, horizon_s, dtype):
    return product_scores(grid, holdout, combinations, k=k, horizon_s=horizon_s, dtype=dtype)


def _cv_candidate(ts, output, method, params, cv, rvr_options):
    """Mean one-step MSE (standardised target units) of one output over ``cv`` folds."""
    import warnings

    from sklearn.model_selection import KFold

    errors = []
    for train, test in KFold(n_splits=cv).split(ts.X):
        part = TrainingSet(X=ts.X[train], Y=ts.Y[train], ship=ts.ship, lpp=ts.lpp, scale=ts.scale,
                           dt=ts.dt, pairing=ts.pairing)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                e = fit_expansion(part, output, method, params, rvr_options=rvr_options)
            except (ValueError, np.linalg.LinAlgError):
                return math.inf
        j = OUTPUTS.index(output)
        y = ts.Y[test, j]
        errors.append(np.mean(((e.predict(ts.X[test]) - y) / e.output_scale) ** 2))
    return float(np.mean(errors))


# ---------------------------------------------------------------------------- parallel plumbing
class Progress:
    """A one-line text progress bar (``[#####.....] 12/40 3.1 s``) on a stream."""

    def __init__(self, total: int, label: str = "search", stream=None, width: int = 30):
        self.total, self.label, self.width = int(total), label, width
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.start = time.perf_counter()

    def update(self, n: int = 1) -> None:
        self.done += n
        filled = int(self.width * self.done / max(1, self.total))
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                          f"{self.done}/{self.total} {time.perf_counter() - self.start:.1f} s")
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def connect_scheduler(address: str, timeout: float | None = None):
    """A ``distributed.Client`` of the Dask scheduler at ``address``.

    Parameters
    ----------
    address : str
        E.g. ``"tcp://10.0.0.5:8786"``.
    timeout : float, optional
        Seconds to wait (default :data:`SCHEDULER_TIMEOUT_S`).

    Raises
    ------
    ConnectionError
        When no scheduler answers at ``address`` within ``timeout`` (or the address is not one).
    ValueError
        When the package ``distributed`` is not installed.
    """
    try:
        from distributed import Client
    except ImportError:
        raise ValueError(f"scheduler {address!r}: running on a Dask cluster needs the package "
                         "'distributed' (pip install distributed)") from None
    timeout = SCHEDULER_TIMEOUT_S if timeout is None else timeout
    try:
        return Client(address, timeout=timeout)
    except (OSError, ValueError, TypeError) as err:
        raise ConnectionError(f"cannot reach the Dask scheduler at {address} within {timeout:g} s: "
                              f"{err}") from None


@contextlib.contextmanager
def _backend(scheduler):
    """joblib's default backend, or the Dask backend on the cluster at ``scheduler`` (an address
    or a ``distributed.Client``)."""
    if scheduler is None:
        yield
        return
    import joblib

    client = connect_scheduler(scheduler) if isinstance(scheduler, str) else scheduler
    try:
        with joblib.parallel_config(backend="dask"):
            yield
    finally:
        if client is not scheduler:
            client.close()


def run_jobs(function, jobs, *, n_jobs=1, scheduler=None, progress=False, label="search"):
    """Run ``function(*job)`` for every job (joblib, or Dask with a scheduler address);
    results in job order."""
    from joblib import Parallel, delayed

    _check_n_jobs(n_jobs)
    jobs = list(jobs)
    bar = Progress(len(jobs), label) if progress else None
    results = [None] * len(jobs)
    with _backend(scheduler):
        parallel = Parallel(n_jobs=n_jobs if scheduler is None else -1, return_as="generator")
        tasks = (delayed(_indexed)(i, function, job) for i, job in enumerate(jobs))
        for i, value in parallel(tasks):
            results[i] = value
            if bar:
                bar.update()
    return results


def _indexed(i, function, job):
    return i, function(*job)


# ---------------------------------------------------------------------------- searches
def _as_training_set(train, options) -> TrainingSet:
    if isinstance(train, TrainingSet):
        return train
    if isinstance(train, Record):
        train = [train]
    return training_set(train, **options)


def _check_same_ship(holdout: Record, ts: TrainingSet) -> None:
    if holdout.meta.ship.lower() != ts.ship.lower():
        raise ModelError(f"{holdout.label}: a hold-out of the {holdout.meta.ship}, but the training "
                         f"records are of the {ts.ship}; expected the same ship")


def _grid(method, C_grid, gamma_grid, grid=None, base=None):
    """The candidate settings; each checked (:func:`~shipid.identification.identify.check_settings`) with the
    fixed settings ``base`` (per output) before any fit, so that a bad grid value is refused
    rather than scored as a diverged candidate."""
    if grid is not None:
        names = list(grid)
        out = [dict(zip(names, map(float, values))) for values in itertools.product(*grid.values())]
    else:
        gammas = tuple(DEFAULT_GAMMA_GRID if gamma_grid is None else gamma_grid)
        Cs = (None,) if method == "rvm" else tuple(DEFAULT_C_GRID if C_grid is None else C_grid)
        out = [({} if c is None else {"C": float(c)}) | {"gamma": float(g)}
               for c, g in itertools.product(Cs, gammas)]
    if not out:
        raise ValueError("the tuning grid is empty; expected at least one value of each setting "
                         "(C_grid, gamma_grid or grid)")
    try:
        for candidate in out:
            for o in OUTPUTS:
                check_settings(method, {**(base or {}).get(o, {}), **candidate}, o)
    except ModelError as err:
        raise ModelError(f"tuning grid: {err}") from None
    return out


def dynamic_simulation_search(train, holdout: Record, method: str = "nu-svr", *, C_grid=None,
                              gamma_grid=None, fixed=None, mode: str = "shared", k: int = 5,
                              horizon_s: float | None = None, integrator: str = "euler",
                              dt: float | None = None, n_jobs: int = 1, scheduler=None,
                              progress: bool = False, rvr_options=None,
                              training_options=None, grid=None,
                              max_vectors: int | None = None) -> SearchResult:
    """The nu-SVR paper's dynamic-simulation hold-out search.

    Parameters
    ----------
    train : sequence of Record, Record or TrainingSet
        Training records (pre-processed and selected with ``training_options``, see
        :func:`shipid.identification.identify.training_set`) or a ready training set.
    holdout : Record
        Hold-out maneuver of the same ship (any scale; smoothed like the training records).
    method : {"rvm", "eps-svr", "nu-svr"}
    C_grid, gamma_grid : sequence of float, optional
        Candidate values (standardised space); defaults :data:`DEFAULT_C_GRID`,
        :data:`DEFAULT_GAMMA_GRID`. ``C_grid`` is ignored for the RVR.
    fixed : dict, optional
        Settings held fixed for every candidate (default ``nu=0.5`` / ``epsilon=0.01``).
    grid : dict, optional
        Full grid ``{name: values}`` (e.g. ``{"gamma": [...], "noise_variance": [...]}``),
        overriding ``C_grid`` and ``gamma_grid``.
    max_vectors : int, optional
        Candidates with more relevance/support vectors in any output score ``inf``.
    mode : {"shared", "coordinate", "product"}
        One setting for all outputs; that followed by a per-output refinement; or every
        combination of per-output settings (see :func:`product_search`).
    k : int
        Starting points in the hold-out record.
    horizon_s : float, optional
        Length of each simulated segment, s (default: the record's duration over ``k``).
    integrator, dt
        Integrator and step of the candidate models.
    n_jobs : int
        joblib workers (``-1``: all cores, else a positive count).
    scheduler : str or distributed.Client, optional
        Dask scheduler address (``"tcp://host:8786"``): run the candidates on that cluster. An
        address is connected to before any fit, waiting :data:`SCHEDULER_TIMEOUT_S`;
        :func:`connect_scheduler` says when it cannot be reached.
    progress : bool
        Progress bar on standard error.

    Returns
    -------
    SearchResult
        ``best_score`` is the mean displacement RMSE in m at the hold-out record's scale.
    """
    if mode not in MODES:
        raise ValueError(f"mode {mode!r}; expected one of {MODES}")
    start = time.perf_counter()
    # every argument is checked before the records are prepared and the first fit
    _check_starting_points(k)
    _check_n_jobs(n_jobs)
    base = hyperparameters(method, **(fixed or {}))
    grid = _grid(method, C_grid, gamma_grid, grid, base)
    client = connect_scheduler(scheduler) if isinstance(scheduler, str) else scheduler
    try:
        return _simulation_search(train, holdout, method, base, grid, mode=mode, k=k,
                                  horizon_s=horizon_s, integrator=integrator, dt=dt,
                                  n_jobs=n_jobs, scheduler=client, progress=progress,
                                  rvr_options=rvr_options, training_options=training_options,
                                  max_vectors=max_vectors, start=start)
    finally:
        if client is not scheduler:
            client.close()


def _simulation_search(train, holdout, method, base, grid, *, mode, k, horizon_s, integrator, dt,
                       n_jobs, scheduler, progress, rvr_options, training_options, max_vectors,
                       start) -> SearchResult:
    """The body of :func:`dynamic_simulation_search`, its arguments checked."""
    options = dict(training_options or {})
    ts = _as_training_set(train, options)
    _check_same_ship(holdout, ts)
    check_integrator(integrator, ts.dt if dt is None else dt)
    check_model_dt(dt, ts.dt)
    prepared, _ = prepare_record(holdout, smoothing=options.get("smoothing"),
                                 resample_dt=options.get("resample_dt"),
                                 cutoff_period=options.get("cutoff_period"))
    if mode == "product":
        result = product_search(ts, prepared, method, [{o: {**base[o], **c} for o in OUTPUTS} for c in grid],
                                k=k, horizon_s=horizon_s, integrator=integrator, dt=dt, n_jobs=n_jobs,
                                scheduler=scheduler, progress=progress, rvr_options=rvr_options,
                                max_vectors=max_vectors)
        result.elapsed_s = time.perf_counter() - start
        return result

    def settings_of(candidate, outputs=OUTPUTS, current=None):
        current = current or base
        return {o: {**current[o], **(candidate if o in outputs else {})} for o in OUTPUTS}

    common = (k, horizon_s, integrator, dt, rvr_options, max_vectors)
    candidates = [settings_of(c) for c in grid]
    scores = run_jobs(_score_candidate, [(ts, prepared, method, s) + common for s in candidates],
                      n_jobs=n_jobs, scheduler=scheduler, progress=progress, label="shared grid")
    tried = [{"settings": s, "score": sc} for s, (sc, _) in zip(candidates, scores)]
    best_i = int(np.argmin([sc for sc, _ in scores]))
    best, best_score = candidates[best_i], scores[best_i][0]
    if mode == "coordinate":
        for output in OUTPUTS:
            cands = [settings_of(c, (output,), best) for c in grid]
            scores = run_jobs(_score_candidate, [(ts, prepared, method, s) + common for s in cands],
                              n_jobs=n_jobs, scheduler=scheduler, progress=progress,
                              label=f"output {output}")
            tried += [{"settings": s, "score": sc} for s, (sc, _) in zip(cands, scores)]
            i = int(np.argmin([sc for sc, _ in scores]))
            if scores[i][0] < best_score:
                best, best_score = cands[i], scores[i][0]
    if not math.isfinite(best_score):
        raise ModelError("every candidate diverged on the hold-out record; widen or shift the grid")
    return SearchResult(kind="dynamic-simulation", method=method, best=best,
                        best_score=float(best_score), candidates=tried,
                        elapsed_s=time.perf_counter() - start, mode=mode)


def product_search(ts: TrainingSet, holdout: Record, method: str, settings: list, *, k: int = 5,
                   horizon_s: float | None = None, integrator: str = "euler", dt: float | None = None,
                   n_jobs: int = 1, scheduler=None, progress: bool = False, rvr_options=None,
                   max_vectors: int | None = None, rescore: int = PRODUCT_RESCORE,
                   dtype=np.float32) -> SearchResult:
    """Dynamic-simulation search over every combination of per-output settings.

    Each output is fitted once at each of the ``G`` candidate ``settings`` (``3 G`` fits); the
    ``G^3`` models made of them are simulated together on the hold-out segments
    (:class:`~shipid.model.grid.ModelGrid`, in chunks of :data:`PRODUCT_CHUNK` combinations,
    the chunks run as the jobs of :func:`run_jobs`). Their scores in ``dtype`` rank them; the
    ``rescore`` best are scored again one model at a time in double precision by
    :func:`holdout_score`, and the best of those is the result.

    Parameters
    ----------
    ts : TrainingSet
    holdout : Record
        The hold-out record, pre-processed as the training records were.
    settings : list of dict
        Candidate settings ``{"u": {...}, "v": {...}, "r": {...}}`` (each output takes its own
        entries of every candidate).
    max_vectors : int, optional
        Expansions with more vectors are left out of the combinations.
    Other parameters as in :func:`dynamic_simulation_search`.
    """
    from shipid.model.grid import ModelGrid

    start = time.perf_counter()
    if not settings:
        raise ValueError("the tuning grid is empty; expected at least one candidate setting")
    _check_same_ship(holdout, ts)
    holdout_segments(holdout, k, horizon_s)  # bad k, horizon or a short record: before the fits
    check_integrator(integrator, ts.dt if dt is None else dt)
    if np.dtype(dtype) not in (np.float32, np.float64):
        raise ValueError(f"dtype {dtype!r}; expected numpy.float32 or numpy.float64")
    dtype = np.dtype(dtype).type
    jobs = [(ts, o, method, candidate[o], rvr_options) for o in OUTPUTS for candidate in settings]
    fitted = run_jobs(_fit_candidate, jobs, n_jobs=n_jobs, scheduler=scheduler, progress=progress,
                      label="fits per output")
    per_output, expansions = {}, {}
    for o in OUTPUTS:
        fits = [(job[3], e) for job, e in zip(jobs, fitted) if job[1] == o and e is not None]
        if not fits:
            raise ModelError(f"no setting of output {o!r} could be fitted; widen or shift the grid")
        usable = [(p, e) for p, e in fits if max_vectors is None or e.n_vectors <= max_vectors]
        if not usable:
            raise ModelError(f"every fit of output {o!r} has more than max_vectors = {max_vectors} "
                             f"vectors (the fewest: {min(e.n_vectors for _, e in fits)})")
        per_output[o] = [p for p, _ in usable]
        expansions[o] = [e for _, e in usable]
    grid = ModelGrid.fitted(ts, method, expansions, per_output, integrator=integrator, dt=dt)
    combos = grid.combinations()
    chunks = [combos[i:i + PRODUCT_CHUNK] for i in range(0, len(combos), PRODUCT_CHUNK)]
    parts = run_jobs(_product_chunk, [(grid, holdout, c, k, horizon_s, dtype) for c in chunks],
                     n_jobs=n_jobs, scheduler=scheduler, progress=progress, label="combinations")
    screened = np.concatenate(parts)
    order = [int(i) for i in np.argsort(screened, kind="stable")[:max(1, int(rescore))]
             if math.isfinite(screened[i])]
    tried = []
    for i in order:
        combo = combos[i]
        tried.append({"settings": {o: per_output[o][j] for o, j in zip(OUTPUTS, combo)},
                      "score": holdout_score(grid.model(combo), holdout, k=k, horizon_s=horizon_s),
                      "screened_score": float(screened[i])})
    if not tried:
        raise ModelError("every combination diverged on the hold-out record; widen or shift the grid")
    if not math.isfinite(min(c["score"] for c in tried)):
        raise ModelError(f"the {len(tried)} best combinations of the screening diverge in double precision; "
                         "rescore more of them (product_search's rescore=) or screen in float64")
    best = min(tried, key=lambda c: c["score"])
    table = {"settings": per_output, "combinations": combos, "scores": screened, "grid": grid}
    return SearchResult(kind="dynamic-simulation", method=method, best=best["settings"],
                        best_score=float(best["score"]), candidates=tried,
                        elapsed_s=time.perf_counter() - start, mode="product", table=table)


def cross_validation_search(train, method: str = "nu-svr", *, C_grid=None, gamma_grid=None,
                            fixed=None, cv: int = 10, n_jobs: int = 1, scheduler=None,
                            progress: bool = False, rvr_options=None,
                            training_options=None, grid=None) -> SearchResult:
    """Grid search per output on the one-step error with ``cv`` contiguous folds.

    Same grid and arguments as :func:`dynamic_simulation_search`; ``best_score`` is the
    per-output mean squared error in standardised target units.
    """
    start = time.perf_counter()
    _check_n_jobs(n_jobs)
    base = hyperparameters(method, **(fixed or {}))
    grid = _grid(method, C_grid, gamma_grid, grid, base)
    ts = _as_training_set(train, dict(training_options or {}))
    jobs = [(ts, o, method, {**base[o], **c}, cv, rvr_options) for o in OUTPUTS for c in grid]
    scores = run_jobs(_cv_candidate, jobs, n_jobs=n_jobs, scheduler=scheduler, progress=progress,
                      label=f"{cv}-fold CV")
    best, best_score, tried = {}, {}, []
    for o in OUTPUTS:
        rows = [(job[3], sc) for job, sc in zip(jobs, scores) if job[1] == o]
        tried += [{"output": o, "settings": p, "score": sc} for p, sc in rows]
        p, sc = min(rows, key=lambda row: row[1])
        best[o], best_score[o] = p, sc
    return SearchResult(kind=f"{cv}-fold CV", method=method, best=best, best_score=best_score,
                        candidates=tried, elapsed_s=time.perf_counter() - start)
