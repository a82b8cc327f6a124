"""Identification: a :class:`~shipid.model.ShipModel` from records (``identify``: the
training set, the three regressors), output-error refinement and re-selection (``refine``), and
hyperparameter tuning by dynamic-simulation hold-out or cross-validation, on joblib or Dask
(``tuning``).

The function ``identify`` is not re-exported here, where its module of the same name stands: import
it from ``shipid.identification.identify`` or from ``shipid``.
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "check_model_dt": "identify",
    "check_records": "identify",
    "check_settings": "identify",
    "DEFAULTS": "identify",
    "fit_expansion": "identify",
    "hyperparameters": "identify",
    "identify_like": "identify",
    "make_estimator": "identify",
    "MAX_DT_RATIO": "identify",
    "METHODS": "identify",
    "MIN_SAMPLES": "identify",
    "model_from_expansions": "identify",
    "model_from_training_set": "identify",
    "PAIRINGS": "identify",
    "per_output": "identify",
    "prepare_record": "identify",
    "selected_samples": "identify",
    "training_set": "identify",
    "TrainingSet": "identify",
    "average_models": "refine",
    "CHANNELS": "refine",
    "describe_refinement": "refine",
    "holdout_misfit": "refine",
    "refine_like": "refine",
    "refine_output_error": "refine",
    "refinement_options": "refine",
    "reselect_and_refine": "refine",
    "residual_training_set": "refine",
    "connect_scheduler": "tuning",
    "cross_validation_search": "tuning",
    "DEFAULT_C_GRID": "tuning",
    "DEFAULT_GAMMA_GRID": "tuning",
    "displacement_score": "tuning",
    "dynamic_simulation_search": "tuning",
    "holdout_score": "tuning",
    "holdout_segments": "tuning",
    "MODES": "tuning",
    "PRODUCT_CHUNK": "tuning",
    "PRODUCT_RESCORE": "tuning",
    "product_scores": "tuning",
    "product_search": "tuning",
    "Progress": "tuning",
    "run_jobs": "tuning",
    "SCHEDULER_TIMEOUT_S": "tuning",
    "SearchResult": "tuning",
    "segment_starts": "tuning",
})
