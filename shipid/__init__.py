"""shipid: sparse nonparametric ship maneuvering models, identified from free-running records and
exported as FMUs.

The pipeline, one subpackage a step (imports point down this list only)::

    records        Record, its checks, maneuver names, Froude scaling, file readers (io)
    rudder         rudder programs (zigzag, turning, replay) and the rate-limited actuator
    tank           the virtual tank: MMG simulators with published coefficients
    training       preprocessing of records and the (X, y) training sets
    regression     RVR and its solver, the estimator factory, KernelExpansion
    model          ShipModel, ModelGrid
    identification identify, output-error refinement, tuning and its jobs, the pipeline
    evaluation     IMO metrics, prediction scores, reports, plots
    autopilot      heading autopilot design, co-simulation, scenarios
    cli            the ``shipid`` command (thin: parse, call, print)

The names a user needs are importable from here (loaded on first use, so that ``import shipid``
stays light): ``Record``, ``read_record``, ``identify``, ``ShipModel``, ``KernelExpansion``,
``RVR`` and the errors.
"""
from importlib.metadata import PackageNotFoundError, version

from shipid._lazy import exports

try:
    __version__ = version("shipid")
except PackageNotFoundError:  # a source tree that was not installed
    __version__ = "0+unknown"

__all__, __getattr__, __dir__ = exports(__name__, {
    "DivergenceError": "errors",
    "ExtrapolationWarning": "errors",
    "ModelError": "errors",
    "RecordError": "errors",
    "Record": "records",
    "RecordMeta": "records",
    "read_record": "records",
    "identify": "identification.identify",
    "ShipModel": "model",
    "KernelExpansion": "regression",
    "RVR": "regression",
})
__all__ = ["__version__", *__all__]
