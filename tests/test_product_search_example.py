"""examples/kvlcc2_product_search.py: its summaries of the batch replays (no data needed)."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import kvlcc2_product_search as product  # noqa: E402

ROWS = product.TABLE2_ROWS
PAPER = {k: np.array(product.protocol.PAPER_TABLE2[k]) for k in ROWS}


def _rows(*factors):
    """Per combination, every cell at ``factor`` times the paper's (inf: diverged)."""
    return {k: np.array([PAPER[k] * f for f in factors]) for k in ROWS}


def test_worst_ratio_and_lowest_cells():
    rows = _rows(2.0, 3.0, math.inf)
    rows[ROWS[2]][1, 0] = 0.5 * PAPER[ROWS[2]][0]  # one cell of the second below the paper
    assert product.ratios(rows) == pytest.approx([2.0, 3.0, math.inf], rel=1e-12)  # ratios of products
    scores = np.array([0.3, 0.1, 0.2, 0.05])
    got = product.summary(rows, np.array([0, 1, 3]), scores,
                          lambda i: {o: {"C": float(i), "gamma": 0.1} for o in "uvr"})
    assert got["n"] == 3 and got["n_replayed"] == 2  # the diverged one is not a replay of all three
    # each cell its own lowest: the 20/10 S surge from the second combination, the rest from the first
    assert got["lowest"][ROWS[2]]["u"] == pytest.approx(0.5 * PAPER[ROWS[2]][0])
    assert got["lowest"][ROWS[0]]["v"] == pytest.approx(2.0 * PAPER[ROWS[0]][1])
    best = got["lowest_worst_ratio"]
    assert best["ratio"] == pytest.approx(2.0) and best["holdout_m"] == 0.3 and best["settings"]["u"]["C"] == 0.0


def test_summary_where_every_combination_diverged():
    got = product.summary(_rows(math.inf), np.array([4]), np.zeros(5), lambda i: {})
    assert got["n_replayed"] == 0 and "lowest_worst_ratio" not in got
    assert product._cells({k: "diverged" for k in ROWS}) == "diverged | diverged | diverged"
