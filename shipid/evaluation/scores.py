"""Prediction scores: how far a predicted record is from a measured one, channel by channel.

:func:`channel_errors` gives the MSE and RMSE per channel on the measured record's time base (the
prediction interpolated onto it), for records of one ship at one scale.
"""
from __future__ import annotations

import math

import numpy as np

from shipid.errors import RecordError
from shipid.records.record import CHANNELS, Record

__all__ = ["channel_errors"]


def channel_errors(measured: Record, predicted: Record, channels=("u", "v", "r", "psi")) -> dict:
    """MSE and RMSE per channel between two records on the measured record's time base.

    Parameters
    ----------
    measured, predicted : Record
        Where their times differ, ``predicted`` is interpolated linearly onto the times of
        ``measured`` that lie within its span.
    channels : sequence of str, default ("u", "v", "r", "psi")
        Channel names of :data:`shipid.records.record.CHANNELS`, in SI units (rad, rad/s).

    Returns
    -------
    dict
        ``{"mse": {channel: float}, "rmse": {channel: float}, "n_samples": int}``.

    Raises
    ------
    RecordError
        If the records are of different ships or scales (convert one with ``froude_scaled``),
        do not overlap in time (fewer than 2 common samples), or a channel is unknown.
    """
    a, b = measured.meta, predicted.meta
    if a.ship.lower() != b.ship.lower() or not math.isclose(a.scale, b.scale, rel_tol=1e-9):
        raise RecordError(f"{predicted.label} ({b.ship} at scale {b.scale:g}) against {measured.label} "
                          f"({a.ship} at scale {a.scale:g}); expected the same ship at the same scale "
                          "(Record.froude_scaled converts a scale)")
    unknown = [c for c in channels if c not in CHANNELS or c == "t"]
    if unknown:
        raise RecordError(f"unknown channel(s) {unknown}; expected some of {[c for c in CHANNELS if c != 't']}")
    tm, tp = measured.t, predicted.t
    same = tm.size == tp.size and np.array_equal(tm, tp)
    if same:
        keep = np.ones(tm.size, bool)
    else:
        keep = (tm >= tp[0] - 1e-9 * max(1.0, abs(tp[0]))) & (tm <= tp[-1] + 1e-9 * max(1.0, abs(tp[-1])))
    if np.count_nonzero(keep) < 2:
        raise RecordError(
            f"{measured.label} (t {tm[0]:g}..{tm[-1]:g} s) and {predicted.label} (t {tp[0]:g}..{tp[-1]:g} s) "
            "do not overlap in time; expected at least 2 common samples"
        )
    mse, rmse = {}, {}
    for c in channels:
        a = getattr(measured, c)[keep]
        b = getattr(predicted, c) if same else np.interp(tm[keep], tp, getattr(predicted, c))
        value = float(np.mean((a - b) ** 2))
        mse[c] = value
        rmse[c] = math.sqrt(value)
    return {"mse": mse, "rmse": rmse, "n_samples": int(np.count_nonzero(keep))}
