"""Errors and warnings of shipid; each refines the built-in it subclasses."""

__all__ = ["DivergenceError", "ExtrapolationWarning", "ModelError", "RecordError"]


class RecordError(ValueError):
    """A maneuver record (or the file it came from) is not what was expected."""


class ModelError(ValueError):
    """A model file or a model's inputs are not what was expected."""


class DivergenceError(ModelError):
    """A simulation left the physical states (``ShipModel.diverged``): the model is far outside
    its training envelope. A search scores such a candidate instead of stopping."""


class ExtrapolationWarning(UserWarning):
    """A model was asked to predict outside the envelope of its training data."""
