"""The maneuvering model: :class:`ShipModel` (three kernel expansions of the accelerations and
the kinematics, simulation of whole maneuvers, the uncertainty band, the model JSON) and
:class:`ModelGrid` (many combinations of per-output expansions simulated as one batch).
"""
from shipid._lazy import exports

__all__, __getattr__, __dir__ = exports(__name__, {
    "ModelGrid": "grid",
    "batch_kinematics": "ship_model",
    "check_integrator": "ship_model",
    "CORRELATION_LU": "ship_model",
    "power_table": "ship_model",
    "ShipModel": "ship_model",
    "STATE_CHANNELS": "ship_model",
    "steering_gear": "ship_model",
    "substeps": "ship_model",
    "UncertaintyBand": "ship_model",
})
