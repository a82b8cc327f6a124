"""Identification: a :class:`~shipid.model.ShipModel` from records (``identify``: the three
regressors fitted on the training set), output-error refinement (``refine``) and re-selection of
the basis, averaging and repeating a saved refinement (``reselect``),
hyperparameter tuning by dynamic-simulation hold-out or cross-validation (``tuning``) with its
hold-out score (``holdout``) and its jobs on joblib or Dask (``jobs``), and the pipeline of these
as one call (``pipeline``: what ``shipid identify`` runs, and ``identify_like``, which repeats a
saved model's).

The function ``identify`` is not re-exported here, where its module of the same name stands: import
it from ``shipid.identification.identify`` or from ``shipid``.
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "fit_expansion": "identify",
    "model_from_training_set": "identify",
    "check_starting_points": "holdout",
    "displacement_score": "holdout",
    "holdout_score": "holdout",
    "holdout_segments": "holdout",
    "product_scores": "holdout",
    "segment_starts": "holdout",
    "check_n_jobs": "jobs",
    "connect_scheduler": "jobs",
    "Progress": "jobs",
    "run_jobs": "jobs",
    "SCHEDULER_TIMEOUT_S": "jobs",
    "identify_like": "pipeline",
    "identify_pipeline": "pipeline",
    "SETTINGS": "pipeline",
    "TRAINING_OPTIONS": "pipeline",
    "average_models": "reselect",
    "CHANNELS": "refine",
    "describe_refinement": "reselect",
    "holdout_misfit": "refine",
    "refine_like": "reselect",
    "refine_output_error": "refine",
    "refinement_options": "reselect",
    "reselect_and_refine": "reselect",
    "residual_training_set": "reselect",
    "cross_validation_search": "tuning",
    "DEFAULT_C_GRID": "tuning",
    "DEFAULT_GAMMA_GRID": "tuning",
    "dynamic_simulation_search": "tuning",
    "MODES": "tuning",
    "PRODUCT_CHUNK": "tuning",
    "PRODUCT_RESCORE": "tuning",
    "product_search": "tuning",
    "SearchResult": "tuning",
})
