"""One thing wrong with an FMU, as :func:`fmu_builder.validate.validate` reports it."""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Problem"]


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an FMU.

    Attributes
    ----------
    where : str
        The checker and the place: ``"fmpy"``, ``"fmutool"``, ``"value reference 12 (u0)"``,
        ``"outputs: psi at t = 4.5 s"``, ...
    message : str
        What was expected and what came.
    """

    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"
