"""Kernel blocks for :class:`shipid.rvr.RVR` (private).

A kernel here is a function ``k(A, B) -> (len(A), len(B))`` evaluated on blocks of rows, so that
no caller ever needs the full ``N x N`` matrix. The RBF block uses exactly the arithmetic of
:meth:`shipid.expansion.KernelExpansion.design` (``|a|^2 + |b|^2 - 2 a.b``, clipped at 0), so
that an RVR and its expansion agree to round-off.
"""
from __future__ import annotations

import numpy as np

from shipid.errors import ModelError


class Kernel:
    """A named kernel function of two row blocks.

    Parameters
    ----------
    name : {"rbf", "linear", "callable"}
    gamma : float
        RBF width in ``exp(-gamma ||a - b||^2)``; unused otherwise.
    function : callable or None
        For ``"callable"``: ``function(A, B)`` returning an array of shape ``(len(A), len(B))``.
    """

    def __init__(self, name: str, gamma: float = 1.0, function=None):
        self.name = name
        self.gamma = float(gamma)
        self.function = function

    def __call__(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        if self.name == "rbf":
            return rbf(A, B, self.gamma)
        if self.name == "linear":
            return A @ B.T
        K = np.asarray(self.function(A, B), dtype=float)
        if K.shape != (A.shape[0], B.shape[0]):
            raise ModelError(
                f"kernel callable returned shape {K.shape}, expected {(A.shape[0], B.shape[0])}"
            )
        if not np.all(np.isfinite(K)):
            raise ModelError("kernel callable returned non-finite values")
        return K


def rbf(A: np.ndarray, B: np.ndarray, gamma: float) -> np.ndarray:
    """``exp(-gamma ||a - b||^2)`` for every row pair, shape ``(len(A), len(B))``."""
    K = A @ B.T
    K *= -2.0
    # (|a|^2 + |b|^2) - 2 a.b, in the order KernelExpansion.design uses
    K += np.sum(A**2, axis=1)[:, None] + np.sum(B**2, axis=1)[None, :]
    np.maximum(K, 0.0, out=K)
    K *= -gamma
    np.exp(K, out=K)
    return K
