"""The errors of fmu_builder (each refines the built-in it subclasses)."""
from __future__ import annotations

__all__ = ["FMUBuildError"]


class FMUBuildError(RuntimeError):
    """The FMU could not be generated or compiled."""
