"""Rudder input files for ``fmpy simulate X.fmu --input-file rudder.csv``.

fmpy reads a CSV whose header names the time column ``time`` and then the input variables
(here the one input ``delta``, rad). At a communication point that coincides with a sample, fmpy
applies that sample exactly; between samples it interpolates linearly. To replay a rudder series
held over each interval (the shipid contract), simulate with ``--output-interval`` equal to the
sample step, starting at the first sample.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from shipid_common.files import atomic_write

#: Most samples a rudder file may hold (10 million rows, about 400 MB of CSV that fmpy reads into
#: memory whole): more is a mistake of units (``--duration 1e12`` or ``--step 1e-6``).
MAX_SAMPLES = 10_000_000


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
    with atomic_write(path, encoding="ascii") as fh:  # the old file stays whole if this fails
        fh.write("\n".join(lines) + "\n")
    return path


def turn_rudder(angle_deg: float, duration: float, step: float, start: float = 0.0,
                rate_deg_s: float | None = None):
    """An open-loop turning-circle rudder series on a regular grid.

    Parameters
    ----------
    angle_deg : float
        Rudder angle in the SIMMAN sign, deg: ``-35`` is a turn to starboard (MMG ``+35``).
    duration, step : float
        Length and sample step of the series, s.
    start : float
        Time of the execute, s (rudder 0 before it).
    rate_deg_s : float, optional
        Rudder rate, deg/s, from 0 to the angle; default: the whole angle in one sample.

    Returns
    -------
    t, delta : ndarray
        Times (s) and rudder angles (rad, MMG sign).
    """
    if not (duration > 0 and step > 0 and math.isfinite(duration) and math.isfinite(step)):
        raise ValueError(f"duration and step: expected positive times in s, got {duration!r}, {step!r}")
    if not (math.isfinite(angle_deg) and abs(angle_deg) <= 90):
        raise ValueError(f"angle_deg: expected a rudder angle in [-90, 90] deg, got {angle_deg!r}")
    if rate_deg_s is not None and not (rate_deg_s > 0 and math.isfinite(rate_deg_s)):
        raise ValueError(f"rate_deg_s: expected a positive rudder rate in deg/s, got {rate_deg_s!r}")
    if not (math.isfinite(start) and 0 <= start < duration):
        raise ValueError(f"start: expected the time of the execute within [0, {duration:g}) s (the "
                         f"series' span), got {start!r}")
    if duration / step > MAX_SAMPLES:
        raise ValueError(f"{duration:g} s in steps of {step:g} s is {duration / step:.3g} samples; "
                         f"expected at most {MAX_SAMPLES:,} (a longer step or a shorter duration)")
    n = max(1, int(round(duration / step)))
    t = step * np.arange(n + 1)
    target = math.radians(-angle_deg)
    if rate_deg_s is None:
        delta = np.where(t >= start - 1e-12, target, 0.0)
    else:
        ramp = np.clip((t - start) * math.radians(rate_deg_s), 0.0, abs(target))
        delta = math.copysign(1.0, target) * ramp
    return t, delta
