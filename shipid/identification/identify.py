"""Identification: from maneuver records to a :class:`~shipid.model.ship_model.ShipModel`.

The identify step of the pipeline: the training set of the records
(:func:`shipid.training.sets.training_set`: inputs ``(u, v, r, delta)``, targets the
accelerations, SPEC.md section 1), one kernel regressor per acceleration (RVR, epsilon-SVR or
nu-SVR, built by :func:`shipid.regression.estimators.make_estimator`) fitted on standardised
inputs and targets and reduced to a :class:`~shipid.regression.expansion.KernelExpansion` (which
stores the standardisation), and the model of the three with its envelope and provenance. This
module never imports the virtual tank.

Examples
--------
>>> from shipid.identification.identify import identify                       # doctest: +SKIP
>>> model = identify(records, method="rvm", gamma=(0.09, 0.08, 0.01))   # doctest: +SKIP
>>> model.save("models/kcs_rvm.json")                          # doctest: +SKIP
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from shipid.conventions import OUTPUTS
from shipid.regression.estimators import hyperparameters, make_estimator
from shipid.regression.expansion import KernelExpansion
from shipid.model.assembly import check_model_dt, model_from_expansions
from shipid.model.ship_model import ShipModel
from shipid.training.sets import TrainingSet, training_set

__all__ = ["fit_expansion", "identify", "model_from_training_set"]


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
    # every setting (u_scale too) is checked here, before it is used
    estimator = make_estimator(method, params, rvr_options=rvr_options, output=output)
    x_mean, x_scale = _standardisation(ts.X) if standardisation is None else \
        (np.asarray(standardisation[0], float), np.asarray(standardisation[1], float))
    u_scale = 1.0 if params.get("u_scale") is None else float(params["u_scale"])
    x_scale = x_scale * np.array([u_scale, 1.0, 1.0, 1.0])
    y = ts.Y[:, j]
    y_mean, y_scale = _standardisation(y[:, None])
    Z = (ts.X - x_mean) / x_scale
    target = (y - y_mean[0]) / y_scale[0]
    estimator.fit(Z, target)
    expansion = KernelExpansion.from_estimator(
        estimator, input_mean=x_mean, input_scale=x_scale,
        output_mean=float(y_mean[0]), output_scale=float(y_scale[0]),
    )
    hyper = dict(expansion.hyperparameters)
    hyper.update({k: float(v) for k, v in params.items() if v is not None})
    hyper["method"] = method
    return replace(expansion, hyperparameters=hyper)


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
        standardised space (inputs and targets of unit variance). Unset:
        :data:`~shipid.regression.estimators.DEFAULTS`.
    noise_variance : float, sequence of 3 or dict, optional
        RVR only: fixed noise variance in standardised target units (a fraction of the target
        variance); None estimates it (Tipping & Faul).
    u_scale : float, sequence of 3 or dict, optional
        Multiplier of the standardisation scale of the input u (see
        :data:`~shipid.regression.estimators.DEFAULTS`).
    polynomial_degree : int, sequence of 3 or dict, optional
        RVR only: also offer every monomial of the standardised inputs of total degree 1 to this
        (an Abkowitz-like polynomial part) as candidate basis functions; 0 (default) none. With
        ``polynomial_degree >= 1``, a ``gamma`` of 0 drops the kernel columns.
    window, every, pairing, smoothing, resample_dt, cutoff_period
        Selection and pre-processing, see :func:`~shipid.training.sets.training_set`.
    integrator : {"euler", "rk4"}
        Integrator stored in the model (the papers use Euler).
    dt : float, optional
        Internal step of the model, s; default the sample step of the training records; at most
        :data:`~shipid.model.assembly.MAX_DT_RATIO` (10) times it.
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
