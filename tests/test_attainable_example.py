"""examples/kvlcc2_attainable.py: its oracle over a grid (no data needed)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import kvlcc2_attainable as attainable  # noqa: E402

ROWS = attainable.TABLE2_ROWS


def _point(C, gamma, u, v, r, diverged=()):
    return {"C": C, "gamma": gamma,
            "rmse": {k: "diverged" if k in diverged else {"u": u, "v": v, "r": r} for k in ROWS}}


def test_best_of_grid_takes_each_cell_from_its_own_setting():
    grid = [_point(1.0, 0.1, 0.01, 0.05, 0.003), _point(2.0, 0.2, 0.02, 0.04, 0.001),
            _point(5.0, 0.5, 0.03, 0.03, 0.002, diverged=(ROWS[0],))]
    best = attainable.best_of_grid(grid)
    assert best["rmse"][ROWS[0]] == {"u": 0.01, "v": 0.04, "r": 0.001}  # the diverged one left out
    assert best["rmse"][ROWS[1]] == {"u": 0.01, "v": 0.03, "r": 0.001}
    assert best["settings"][ROWS[1]] == {"u": {"C": 1.0, "gamma": 0.1}, "v": {"C": 5.0, "gamma": 0.5},
                                         "r": {"C": 2.0, "gamma": 0.2}}


def test_best_of_grid_where_every_setting_diverged():
    # Found in review: min() of nothing raised and lost the whole run.
    best = attainable.best_of_grid([_point(1.0, 0.1, 0, 0, 0, diverged=ROWS)])
    assert best["rmse"] == {k: "diverged" for k in ROWS}
    assert attainable._cell(best["rmse"], ROWS[0]) == "diverged"
