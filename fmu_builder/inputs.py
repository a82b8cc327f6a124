"""Rudder input files for ``fmpy simulate X.fmu --input-file rudder.csv``.

fmpy reads a CSV whose header names the time column ``time`` and then the input variables
(here the one input ``delta``, rad). At a communication point that coincides with a sample, fmpy
applies that sample exactly; between samples it interpolates linearly. To replay a rudder series
held over each interval (the shipid contract), simulate with ``--output-interval`` equal to the
sample step, starting at the first sample.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def write_rudder_csv(path, t, delta) -> Path:
    """Write a rudder time series as an fmpy input file.

    Parameters
    ----------
    path : str or Path
        CSV to write (header ``time,delta``).
    t : array of shape (n,)
        Strictly increasing times, s.
    delta : array of shape (n,)
        Rudder angles, rad (MMG sign: positive to starboard), finite.

    Returns
    -------
    Path
        ``path``. Numbers are written with 17 significant digits, so they read back exactly.
    """
    t = np.asarray(t, dtype=float)
    delta = np.asarray(delta, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t: wrong shape {t.shape}, expected (n_samples,) with n_samples >= 2")
    if delta.shape != t.shape:
        raise ValueError(f"delta: wrong shape {delta.shape}, expected {t.shape} like t")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t: expected strictly increasing times")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(delta))):
        raise ValueError("t and delta: expected finite numbers (no NaN or infinity)")
    path = Path(path)
    lines = ["time,delta"] + [f"{a!r},{b!r}" for a, b in zip(t.tolist(), delta.tolist())]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path
