"""Output-error refinement: an identified model's weights fitted to whole free-running trajectories.

:func:`shipid.identification.identify.identify` is an *equation-error* fit: it regresses accelerations
differentiated from measured speeds. With sensor noise those targets must be smoothed first, and
the smoothing that removes the noise also flattens the short peaks of the accelerations, so the
fitted model loses too little speed in a zigzag's swings; the noise that remains in the inputs
biases the fit further (errors in variables). An *output-error* fit has neither problem: it
simulates every training record from its first state with the record's own rudder, as a
prediction is made, and minimises the misfit of the simulated speeds to the measured ones, where
the measurement noise is additive and its variance known.

:func:`refine_output_error` starts from an identified model and keeps everything the regression
chose (relevance vectors or support vectors, monomials, kernel width, standardisation); it moves
only the linear weights ``[bias, monomial_weights, weights]`` of every output and, per record, the
initial (u, v, r, psi), and the initial (x, y) too when the track is among the channels (or it
holds every record's start at its first selected sample: ``fit_start=False``).
Objective (a maximum a posteriori estimate)::

    sum over records, selected samples n, channels c of ((s_c(t_n) - m_c(t_n)) / sd_c)^2
      + prior * sum over outputs of (w - w_0)^T Sigma_0^-1 (w - w_0)

with ``s`` the simulated and ``m`` the measured channel, ``sd_c`` the channel's noise standard
deviation (estimated from each record's deviation from its smoothing spline unless given), and
``w_0, Sigma_0`` the RVR posterior of the equation-error fit (the prior; an SVR has no
posterior and is refined with ``prior=0``). Minimised by a trust-region Gauss-Newton method
(:func:`scipy.optimize.least_squares`); the Jacobian comes from forward differences simulated in
one batch (every perturbed parameter vector is one trajectory of a vectorised simulation). The
refined model's ``sigma`` is the Gauss-Newton posterior covariance ``(J^T J + prior Sigma_0^-1)^-1``
of each output's weights, so its uncertainty band describes the refined fit.

Only the samples the training set used (``window``, ``every``) enter the misfit, so the refined
model sees the same measurements as the regression; the simulation in between needs the rudder,
an input that is known throughout.

Re-selection of the basis between refinements, averaging of the rounds and repeating a saved
model's refinement are :mod:`shipid.identification.reselect`.

References
----------
Ljung, L. System Identification: Theory for the User, 2nd ed., 1999, sections 4.2 and 7.3
(output-error model structures; prediction-error methods and their consistency under measurement
noise, which equation-error least squares lacks).
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares
from sklearn.exceptions import ConvergenceWarning

from shipid.conventions import OUTPUTS, STATE
from shipid.errors import DivergenceError, ModelError, RecordError
from shipid.model import stepping
from shipid.model.ship_model import ShipModel
from shipid.training.sets import _per_record, check_records, prepare_record, selected_samples

__all__ = ["CHANNELS", "holdout_misfit", "refine_output_error"]

#: Channels of the misfit that may be chosen, as state indices.
CHANNELS = {name: j for j, name in enumerate(STATE)}
#: Channels whose noise is estimated from second differences: the spline does not smooth them.
_INTEGRATED = ("psi", "x", "y")
#: Misfit given to every sample of a simulation that diverged (in noise standard deviations).
_DIVERGED = 1.0e3


def _noise_sd(record, cutoff_period):
    """Standard deviation of each channel's deviation from its smoothing spline."""
    smoothed, _ = prepare_record(record, cutoff_period=cutoff_period)
    sd = {}
    for c in ("u", "v", "r"):
        sd[c] = float(np.std(getattr(record, c) - getattr(smoothed, c)))
    # heading and positions are not smoothed by prepare(): their noise is estimated from second
    # differences (a smooth heading's or track's second difference is far below a sensor's noise
    # at a tank's step; white noise of variance s^2 gives second differences of variance 6 s^2)
    for c in _INTEGRATED:
        sd[c] = float(np.std(np.diff(getattr(record, c), 2)) / math.sqrt(6.0))
    return sd


def _check_channels(channels) -> None:
    unknown = set(channels) - set(CHANNELS)
    if unknown or not channels:
        raise ModelError(f"channels {sorted(unknown) or list(channels)}; expected some of {list(CHANNELS)}")


def _training_records(model, records, window, every):
    """The records at the model's scale (refused if of another ship), with one window and one
    sub-sampling step each."""
    records, scale = check_records(list(records))
    for rec in records:
        if rec.meta.ship.lower() != model.ship.lower():
            raise RecordError(f"{rec.label}: ship {rec.meta.ship!r}, but the model is of {model.ship!r}")
    if not math.isclose(scale, model.scale, rel_tol=1e-9):
        records = [rec.froude_scaled(model.scale) for rec in records]
    return records, _per_record(window, len(records), "window"), _per_record(every, len(records), "every")


def _channel_scales(record, channels, noise_sd, cutoff_period) -> np.ndarray:
    """Noise standard deviation of each misfit channel of one record: given, or estimated."""
    if noise_sd is None:
        own = _noise_sd(record, cutoff_period)
    else:
        missing = set(channels) - set(noise_sd)
        if missing:
            raise ModelError(f"noise_sd: no value for {sorted(missing)}; expected one per channel")
        own = {c: float(noise_sd[c]) for c in channels}
    for c in channels:
        if not (own[c] > 0 and math.isfinite(own[c])):
            raise ModelError(f"{record.label}: noise standard deviation of {c!r} is {own[c]!r}; "
                             "expected a positive number (pass noise_sd for noise-free records)")
    return np.array([own[c] for c in channels])


class _Problem:
    """The stacked parameter vector, the batched simulation and the residuals."""

    def __init__(self, model, records, windows, steps, channels, scales, prior, fit_start=True):
        self.model = model
        self.channels = [CHANNELS[c] for c in channels]
        # initial states fitted per record: (u, v, r, psi), and (x, y) when the track is measured;
        # none when every record starts from its first selected sample as measured
        self.n_initial = (6 if {"x", "y"} & set(channels) else 4) if fit_start else 0
        self.blocks = []
        start = 0
        for name in OUTPUTS:
            w0 = model.expansions[name].coefficients
            self.blocks.append((name, slice(start, start + w0.size), w0))
            start += w0.size
        self.n_weights = start
        self.runs = []
        for rec, win, step, scale in zip(records, windows, steps, scales):
            # an output-error fit needs a start and at least one sample to compare
            index = selected_samples(rec.t, win, step, rec.label, minimum=2)
            first, last = index[0], index[-1]
            t = rec.t[first:last + 1]
            delta = rec.delta[first:last + 1]
            measured = rec.state()[index][:, self.channels]
            self.runs.append({"t": t, "delta": delta, "at": index - first, "measured": measured,
                              "scale": scale, "s0": rec.state()[first].copy(), "label": rec.label})
        self.theta0 = np.concatenate([b[2] for b in self.blocks]
                                     + [run["s0"][:self.n_initial] for run in self.runs])
        self.prior_rows = self._prior(prior)

    def _prior(self, prior):
        """Rows R with ``|R (theta - theta0)|^2`` the prior term, or None."""
        if not prior:
            return None
        rows = np.zeros((self.n_weights, self.theta0.size))
        for name, sl, _ in self.blocks:
            sigma = self.model.expansions[name].sigma
            if sigma is None:
                raise ModelError(f"output {name!r} has no posterior covariance to serve as the prior; "
                                 "pass prior=0 for a model without one (an SVR)")
            vals, vecs = np.linalg.eigh(0.5 * (sigma + sigma.T))
            vals = np.maximum(vals, 1e-12 * max(float(vals.max()), 1e-300))
            rows[sl, sl] = math.sqrt(prior) * (vecs / np.sqrt(vals)).T
        return rows

    def _run_misfit(self, k, Theta):
        """Residual rows ``(n_theta_sets, n_residuals of run k)`` and which of them diverged."""
        run = self.runs[k]
        n = Theta.shape[0]
        W = {name: Theta[:, sl] for name, sl, _ in self.blocks}
        offset = self.n_weights + self.n_initial * k
        S0 = np.tile(run["s0"], (n, 1))
        S0[:, :self.n_initial] = Theta[:, offset:offset + self.n_initial]
        traj = _simulate_batch(self.model, run["t"], run["delta"], S0, W)
        sim = traj[run["at"]][:, :, self.channels]                  # (n_at, n, channels)
        res = (sim - run["measured"][:, None, :]) / run["scale"]
        res = np.moveaxis(res, 1, 0).reshape(n, -1)
        bad = ~np.all(np.isfinite(res), axis=1)
        res[bad] = _DIVERGED
        return res, bad

    def _misfit(self, Theta):
        """Residual rows ``(n_theta_sets, n_residuals)`` of the data term."""
        return np.hstack([self._run_misfit(k, Theta)[0] for k in range(len(self.runs))])

    def start(self, misfit_scaled: bool) -> float:
        """Simulate every record once with the unrefined weights: refuse a start whose replay of
        every record diverges and warn for some (a diverged replay's misfit is the same constant
        for every small change of the weights: no gradient, the refinement follows the others);
        with ``misfit_scaled``, scale every record's channels by that simulation's RMS misfit.
        Returns the cost there (the prior term is 0 at the start)."""
        start = [self._run_misfit(k, self.theta0[None, :]) for k in range(len(self.runs))]
        diverged = [run["label"] for run, (_, bad) in zip(self.runs, start) if bad[0]]
        if len(diverged) == len(self.runs):
            raise DivergenceError(
                f"the model to refine diverges in its replay of {', '.join(diverged)}; expected a "
                "model whose simulation of some refinement record stays finite (the misfit of a "
                "diverged replay does not change with the weights: start from another fit)")
        if diverged:
            warnings.warn(
                f"the model to refine diverges in its replay of {', '.join(diverged)}; those records "
                "add a constant misfit and no direction: the refinement follows the others "
                f"({len(self.runs) - len(diverged)} of {len(self.runs)})", ConvergenceWarning, stacklevel=3)
        data = []
        for run, (res, bad) in zip(self.runs, start):
            if misfit_scaled:  # the residuals above are unscaled: every run's scale starts at 1
                res = res[0].reshape(-1, len(self.channels))
                rms = np.sqrt(np.mean(res ** 2, axis=0))
                run["scale"] = np.where(np.isfinite(rms) & (rms > 0), rms, 1.0)
                res = res if bad[0] else res / run["scale"]  # a diverged replay stays at _DIVERGED
            data.append(np.ravel(res))
        return 0.5 * float(np.sum(np.concatenate(data) ** 2))

    def residuals(self, theta):
        data = self._misfit(theta[None, :])[0]
        if self.prior_rows is None:
            return data
        return np.concatenate([data, self.prior_rows @ (theta - self.theta0)])

    def jacobian(self, theta):
        J = self.misfit_jacobian(theta)
        if self.prior_rows is None:
            return J
        return np.vstack([J, self.prior_rows])

    def misfit_jacobian(self, theta, free=None):
        """Forward-difference Jacobian of the data term in the parameters ``free`` (indices into
        ``theta``; default all), every perturbed trajectory in one batched simulation."""
        free = np.arange(theta.size) if free is None else np.asarray(free)
        steps = 1e-6 * np.maximum(1.0, np.abs(theta[free]))
        Theta = np.tile(theta, (free.size + 1, 1))
        Theta[1 + np.arange(free.size), free] += steps
        rows = self._misfit(Theta)
        return ((rows[1:] - rows[0]) / steps[:, None]).T


def _simulate_batch(model: ShipModel, t, delta, S0, W, on_divergence: str = "mark"):
    """States ``(len(t), n, 6)`` of ``n`` weight sets replaying the rudder ``delta``; a diverged
    row is NaN from there on (:func:`shipid.model.stepping.run`, policy ``"mark"``; the start is
    the refinement's parameter, not judged), or ``on_divergence="raise"``: DivergenceError."""
    W = model.pack_weights(W)
    S0 = np.array(S0, dtype=float)
    u_ref = max(model.reference_speed(), float(np.max(np.abs(S0[:, 0]))))

    def advance(S, held, h, t_k, rows):
        return model.advance_batch(S, held, W, h)

    return stepping.run(advance, t, S0, rudder=delta, pairing=model.pairing, u_ref=u_ref,
                        on_divergence=on_divergence, check_start=False).states


def _covariance(J):
    """``(J^T J)^-1`` from the SVD of ``J``: symmetric positive semi-definite even when ``J`` is
    nearly rank deficient (directions the records leave unidentified get a large, finite
    variance instead of a round-off sign)."""
    _, s, vt = np.linalg.svd(J, full_matrices=False)
    s = np.maximum(s, 1e-8 * max(float(s[0]), 1e-300))
    root = vt.T / s
    return root @ root.T


def refine_output_error(model: ShipModel, records, *, window=None, every=1,
                        channels=("u", "v", "r", "psi"), noise_sd=None, prior: float = 1.0,
                        cutoff_period: float | None = None, max_nfev: int = 30,
                        tol: float = 1e-6, fit_start: bool = True) -> ShipModel:
    """Refit a model's weights so that its free-running simulations match the records.

    Parameters
    ----------
    model : ShipModel
        An identified model (usually RVR: its posterior is the prior of the refinement).
    records : sequence of Record
        Training records of the model's ship (other scales are converted by Froude similarity).
    window, every
        The samples whose misfit counts, as in :func:`shipid.training.sets.training_set` (one for all
        records or one per record); each record is simulated from its first selected sample.
    channels : sequence of {"u", "v", "r", "psi", "x", "y"}
        Measured channels of the misfit. The track (x, y; its start is then fitted per record as
        well) carries the speeds integrated: with a tank's position noise of centimetres it pins
        the mean surge speed better than the noisy speed samples do.
    noise_sd : dict or "misfit", optional
        Noise standard deviation per channel in SI units (m/s, rad/s, rad, m); default estimated
        from every record (deviation from its smoothing spline of ``cutoff_period``), which
        suits records whose misfit is mostly sensor noise (a virtual tank). ``"misfit"`` scales
        every record's channels by the RMS misfit of the unrefined model's simulation instead,
        for records that are smooth but far from any model of the class (filtered tank data,
        where the spline deviation is far below the model error and would let the heading
        dominate).
    prior : float
        Weight of the equation-error posterior as a prior (1: as fitted; 0: none).
    cutoff_period : float, optional
        Cutoff period (s) of the splines that estimate the noise (default as in
        :func:`shipid.training.preprocess.prepare`).
    max_nfev : int
        Most evaluations of the trajectories' misfit.
    tol : float
        Relative tolerance on the cost and the step (``ftol``, ``xtol`` of least_squares).
    fit_start : bool
        Fit every record's initial state with the weights (default), or hold it at the record's
        first selected sample, the state a replay of the record starts from. Fitting it keeps a
        noisy first sample from pulling the weights; holding it suits smooth records validated
        by replays from their first sample, where a fitted start can absorb what the weights
        should explain (the HSVA KVLCC2 10/5 zigzag: a start 0.007 m/s off in v).

    Returns
    -------
    ShipModel
        Same kernel centres, monomials and settings, refined weights and posterior covariance;
        ``provenance["refinement"]`` holds the records, channels, noise levels, costs before and
        after, evaluations and time.

    Raises
    ------
    DivergenceError
        If the model's own replay of every record diverges: no small change of the weights
        brings one back, so the misfit gives no direction to follow.

    Warns
    -----
    ConvergenceWarning
        If some records' replays diverge at the start (they add a constant to the cost), or the
        solver stops at ``max_nfev``.
    """
    _check_channels(channels)
    if not (prior >= 0 and math.isfinite(prior)):
        raise ModelError(f"prior must be a finite weight >= 0, got {prior!r}")
    if int(max_nfev) != max_nfev or max_nfev < 1:
        raise ModelError(f"max_nfev {max_nfev!r}; expected a whole number of evaluations >= 1")
    if not (math.isfinite(tol) and 0 < tol < 1):
        raise ModelError(f"tol {tol!r}; expected a relative tolerance in (0, 1), e.g. 1e-6")
    records, windows, steps = _training_records(model, records, window, every)
    misfit_scaled = isinstance(noise_sd, str)
    if misfit_scaled and noise_sd != "misfit":
        raise ModelError(f"noise_sd {noise_sd!r}; expected a dict, None or 'misfit'")
    scales = [np.ones(len(channels)) if misfit_scaled  # replaced by the misfit scales below
              else _channel_scales(rec, channels, noise_sd, cutoff_period) for rec in records]
    problem = _Problem(model, records, windows, steps, list(channels), scales, prior, fit_start)
    start = time.perf_counter()
    cost0 = problem.start(misfit_scaled)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = least_squares(problem.residuals, problem.theta0, jac=problem.jacobian, method="trf",
                            x_scale="jac", ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev)
    elapsed = time.perf_counter() - start
    if fit.status == 0:
        warnings.warn(f"output-error refinement stopped at max_nfev = {max_nfev} evaluations before "
                      f"reaching tol = {tol:g} (cost {cost0:.6g} -> {fit.cost:.6g}); raise max_nfev",
                      ConvergenceWarning, stacklevel=2)
    expansions = {}
    for name, sl, _ in problem.blocks:
        e = model.expansions[name]
        expansions[name] = e.with_coefficients(
            fit.x[sl], sigma=_covariance(fit.jac[:, sl]) if e.sigma is not None else None)
    prov = dict(model.provenance)
    prov["refinement"] = {
        "method": "output-error",
        "records": [rec.label for rec in records],
        "window": window, "every": every, "channels": list(channels),
        "noise": "misfit" if misfit_scaled else ("given" if noise_sd is not None else "spline"),
        "noise_sd": {run["label"]: dict(zip(channels, run["scale"].tolist())) for run in problem.runs},
        **({"noise_sd_given": {c: float(noise_sd[c]) for c in channels}}
           if noise_sd is not None and not misfit_scaled else {}),
        "cutoff_period_s": cutoff_period,
        "max_nfev": int(max_nfev), "tol": float(tol),
        "prior": float(prior),
        "cost_before": cost0, "cost_after": float(fit.cost),
        "n_residuals": int(fit.fun.size), "nfev": int(fit.nfev), "status": int(fit.status),
        "time_s": elapsed,
        "fit_start": bool(fit_start),
        "initial_states": {run["label"]: (fit.x[problem.n_weights + problem.n_initial * k:
                                                problem.n_weights + problem.n_initial * (k + 1)]
                                          if fit_start else run["s0"][:4]).tolist()
                           for k, run in enumerate(problem.runs)},
    }
    return replace(model, expansions=expansions, provenance=prov)


def holdout_misfit(model: ShipModel, record, *, channels=("u", "v", "r", "psi"), window=None,
                   every: int = 1, noise_sd=None, cutoff_period: float | None = None,
                   max_nfev: int = 20) -> dict:
    """The output-error misfit of a record the model was not fitted on, its start estimated.

    The record is simulated from its first selected sample with its own rudder, as
    :func:`refine_output_error` simulates a training record; only the start (u, v, r, psi, and
    x, y with the track among the channels) is fitted, the weights stay. The result is the mean
    squared misfit in units of the record's noise (estimated as in :func:`refine_output_error`
    unless ``noise_sd`` gives it): about 1 for a model that explains the record to its noise.
    Unlike a replay from the first measured sample, the score is not at the mercy of that
    sample's noise.

    Returns
    -------
    dict
        ``"misfit"`` (all channels), ``"per_channel"`` and ``"start"`` (the fitted start).
    """
    _check_channels(channels)
    records, windows, steps = _training_records(model, [record], window, every)
    scales = [_channel_scales(records[0], channels, noise_sd, cutoff_period)]
    problem = _Problem(model, records, windows, steps, list(channels), scales, prior=0.0)
    start = np.arange(problem.n_weights, problem.theta0.size)       # the weights stay

    def theta(s0):
        out = problem.theta0.copy()
        out[start] = s0
        return out

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = least_squares(lambda s0: problem._misfit(theta(s0)[None, :])[0], problem.theta0[start],
                            jac=lambda s0: problem.misfit_jacobian(theta(s0), start),
                            method="trf", x_scale="jac", max_nfev=max_nfev)
    per = np.mean(fit.fun.reshape(-1, len(channels)) ** 2, axis=0)
    return {"misfit": float(np.mean(per)), "per_channel": dict(zip(channels, per.tolist())),
            "start": fit.x.tolist()}
