"""Hold-out scores: how well a model predicts the free-running motion of a hold-out record.

The score of the nu-SVR paper's dynamic-simulation tuning (Wang et al. 2020, Sec. 3.3): from
``k`` evenly spaced starting points of a hold-out record (:func:`holdout_segments`), the model
simulates the motion forward with the record's rudder, and the RMSE of the displacements ``x``
and ``y`` (m, at the record's scale) are averaged over the segments (:func:`holdout_score`; a
model that diverges scores ``inf``). :func:`product_scores` gives the same score of many models
of a :class:`~shipid.model.grid.ModelGrid`, simulated together.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from shipid.errors import DivergenceError, ExtrapolationWarning, RecordError
from shipid.records.record import Record

__all__ = ["check_starting_points", "displacement_score", "holdout_score", "holdout_segments",
           "product_scores", "segment_starts"]


def check_starting_points(k) -> None:
    """Refuse a number of starting points that is not a positive whole number."""
    if int(k) != k or k < 1:
        raise ValueError(f"k must be a positive number of starting points, got {k!r}")


def segment_starts(n_samples: int, k: int, length: int) -> np.ndarray:
    """``k`` evenly spaced start indices leaving room for segments of ``length`` samples."""
    check_starting_points(k)
    last = n_samples - length - 1
    if last < 0:
        raise RecordError(f"hold-out record has {n_samples} samples, fewer than one segment of {length + 1}")
    return np.unique(np.linspace(0, last, k).round().astype(int))


def holdout_segments(holdout: Record, k: int = 5, horizon_s: float | None = None) -> list:
    """The ``k`` segments of a hold-out record that :func:`holdout_score` simulates, each
    ``horizon_s`` seconds long (default: the record's duration divided by ``k``, at least 10
    samples), evenly spaced."""
    check_starting_points(k)  # before the horizon divides by it
    if horizon_s is not None and not (math.isfinite(horizon_s) and horizon_s > 0):
        raise ValueError(f"horizon_s {horizon_s!r}; expected a positive time in s")
    t = holdout.t
    if horizon_s is None:
        horizon_s = (t[-1] - t[0]) / k
    length = max(10, int(round(horizon_s / holdout.dt)))
    length = min(length, len(holdout) - 1)
    return [holdout._take(slice(i, i + length + 1)) for i in segment_starts(len(holdout), k, length)]


def displacement_score(sse_x, sse_y, n: int):
    """A segment's score from the sums of squared errors of x and y over its ``n`` samples:
    the mean of the two RMSE."""
    return 0.5 * (np.sqrt(sse_x / n) + np.sqrt(sse_y / n))


def holdout_score(model, holdout: Record, *, k: int = 5, horizon_s: float | None = None) -> float:
    """Mean RMSE of the displacements x, y (m) over ``k`` simulated segments of a record.

    Each segment (:func:`holdout_segments`) starts from the record's state at its start and
    replays the record's rudder; the RMSE of x and of y over the segment are averaged, then over
    the segments. A simulation that diverges scores ``inf``.
    """
    scores = []
    for part in holdout_segments(holdout, k, horizon_s):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ExtrapolationWarning)
                pred = model.simulate(part, warn=False)
        except DivergenceError:  # scored; any other ModelError (another ship) is the caller's
            return math.inf
        ex = pred.x - part.x
        ey = pred.y - part.y
        scores.append(displacement_score(np.sum(ex**2), np.sum(ey**2), ex.size))
    value = float(np.mean(scores))
    return value if math.isfinite(value) else math.inf


def product_scores(grid, holdout: Record, combinations, *, k: int = 5, horizon_s: float | None = None,
                   dtype=np.float32) -> np.ndarray:
    """:func:`holdout_score` of the models of ``combinations`` (P, 3) of a
    :class:`~shipid.model.grid.ModelGrid`, simulated together (``inf`` where one diverges)."""
    model = grid.template
    # replayed at the models' scale (as ShipModel.simulate does), scored at the record's
    parts = [model.at_own_scale(p) for p in holdout_segments(holdout, k, horizon_s)]
    length_ratio = model.scale / holdout.meta.scale
    steps = [np.diff(p.t) for p in parts]
    # segments on one time base (to rounding: a resampled record's steps differ by 1e-14) run as
    # one batch on the first one's steps, otherwise one at a time
    same = all(s.shape == steps[0].shape and np.allclose(s, steps[0], rtol=1e-9, atol=0) for s in steps)
    batches = [(steps[0], parts)] if same else [(s, [p]) for s, p in zip(steps, parts)]
    scores = []
    for batch_steps, batch in batches:
        sse = grid.replay_errors(batch_steps, np.array([p.delta for p in batch]),
                                 np.array([p.state() for p in batch]), combinations, dtype=dtype)
        n = len(batch[0])
        scores += list(length_ratio * displacement_score(sse[:, :, 4], sse[:, :, 5], n))
    with np.errstate(invalid="ignore"):
        value = np.mean(scores, axis=0)
    return np.where(np.isfinite(value), value, math.inf)
