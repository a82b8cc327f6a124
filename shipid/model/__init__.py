"""The maneuvering model: :class:`ShipModel` (three kernel expansions of the accelerations and
the kinematics, the model JSON), its whole-maneuver simulation (prediction), the one simulation
engine every simulation of shipid steps through (stepping), the uncertainty band from the RVR
posterior (uncertainty) and :class:`ModelGrid` (many combinations of per-output expansions
simulated as one batch).
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "check_model_dt": "assembly",
    "MAX_DT_RATIO": "assembly",
    "model_from_expansions": "assembly",
    "ModelGrid": "grid",
    "batch_kinematics": "ship_model",
    "check_integrator": "ship_model",
    "CORRELATION_LU": "uncertainty",
    "diverged": "stepping",
    "divergence_message": "stepping",
    "power_table": "ship_model",
    "Run": "stepping",
    "ShipModel": "ship_model",
    "substeps": "ship_model",
    "UncertaintyBand": "uncertainty",
    "uncertainty_band": "uncertainty",
})
