"""Training sets: the records' preprocessing (smoothing spline, resampling, accelerations,
standardisation; ``preprocess``) and the (X, y) construction (``sets``: inputs (u, v, r, delta),
targets the accelerations, records of one ship on one scale) that turn maneuver records into the
samples the regressors are fitted on.
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "accelerations": "preprocess",
    "cutoff_lam": "preprocess",
    "DEFAULT_CUTOFF_LU": "preprocess",
    "default_cutoff_period": "preprocess",
    "PAPER_STEP_S": "preprocess",
    "prepare": "preprocess",
    "resample": "preprocess",
    "smooth": "preprocess",
    "smoothing_spline": "preprocess",
    "Standardiser": "preprocess",
    "check_records": "sets",
    "MIN_SAMPLES": "sets",
    "PAIRINGS": "sets",
    "prepare_record": "sets",
    "selected_samples": "sets",
    "training_set": "sets",
    "TrainingSet": "sets",
})
