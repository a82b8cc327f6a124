"""The regressors: :class:`RVR` (Tipping & Faul's fast sequential sparse Bayesian
learning, with predictive variance) and its solver, the estimator factory (``estimators``: the
methods, their settings and checks, :func:`make_estimator`), and :class:`KernelExpansion`, the one
portable shape of a trained RVR, SVR or NuSVR (centres, structured terms, weights, scalers,
variance).
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "average": "expansion",
    "check_settings": "estimators",
    "DEFAULTS": "estimators",
    "hyperparameters": "estimators",
    "make_estimator": "estimators",
    "METHODS": "estimators",
    "per_output": "estimators",
    "KernelExpansion": "expansion",
    "SCHEMA": "expansion",
    "RVR": "rvr",
})
