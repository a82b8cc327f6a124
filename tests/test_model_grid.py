"""Every combination of per-output expansions simulated as one batch, and the product search."""
import dataclasses
import math

import numpy as np
import pytest

from shipid.errors import ModelError
from shipid.metrics import channel_errors
from shipid.identify import fit_expansion, model_from_expansions, prepare_record
from shipid.model import OUTPUTS
from shipid.model_grid import ModelGrid
from shipid.tank import run_maneuver
from shipid.tuning import dynamic_simulation_search, holdout_score, product_scores

SETTINGS = ({"C": 1.0, "gamma": 0.05, "nu": 0.5}, {"C": 5.0, "gamma": 0.2, "nu": 0.5})
SEGMENTS = dict(k=3, horizon_s=10.0)


@pytest.fixture(scope="module")
def grid(tuning_data):
    ts, _ = tuning_data
    candidates = {o: [fit_expansion(ts, o, "nu-svr", p) for p in SETTINGS] for o in OUTPUTS}
    template = model_from_expansions(ts, "nu-svr", {o: candidates[o][0] for o in OUTPUTS},
                                     settings={o: SETTINGS[0] for o in OUTPUTS}, integrator="rk4", dt=0.1)
    return ModelGrid(template, candidates)


def exact_scores(grid, holdout, combos):
    return np.array([holdout_score(grid.model(c), holdout, **SEGMENTS) for c in combos])


def test_batch_scores_equal_one_model_at_a_time(tuning_data, grid):
    _, holdout = tuning_data
    combos = grid.combinations()
    assert grid.shape == (2, 2, 2) and combos.tolist()[:3] == [[0, 0, 0], [0, 0, 1], [0, 1, 0]]
    exact = exact_scores(grid, holdout, combos)
    assert np.all(np.isfinite(exact)) and len(set(np.round(exact, 9))) == 8  # eight different models
    # Double precision: the same arithmetic as ShipModel.simulate up to summation order (the
    # kernel by |z|^2 + |c|^2 - 2 z.c against the direct differences), 1e-9 relative.
    assert product_scores(grid, holdout, combos, dtype=np.float64, **SEGMENTS) == pytest.approx(exact, rel=1e-9)
    # Single precision: kernel values to about 1e-7 relative, carried through 100 RK4 steps;
    # 1e-4 relative is 0.01 % of a score, far finer than the spread of the candidates (> 1 %).
    assert product_scores(grid, holdout, combos, **SEGMENTS) == pytest.approx(exact, rel=1e-4)
    # a hold-out at another scale is scored at its own scale, as holdout_score does
    full = holdout.froude_scaled(50.0)
    assert product_scores(grid, full, combos[:2], dtype=np.float64, **SEGMENTS) == pytest.approx(
        exact_scores(grid, full, combos[:2]), rel=1e-9)


def test_replay_rmse_equals_the_models_own_replays(tuning_data, grid):
    _, holdout = tuning_data
    combos = grid.combinations()[[0, 5, 7]]
    for record in (holdout, holdout.froude_scaled(1.0)):  # own scale, and converted back from full
        got = grid.replay_rmse(record, combos, dtype=np.float64)
        for row, combo in zip(got, combos):
            pred = grid.model(combo).simulate(record, warn=False)
            want = channel_errors(record, pred, ("u", "v", "r", "psi", "x", "y"))["rmse"]
            # 1e-9: summation order only (see above); full scale goes through two conversions
            assert row == pytest.approx([want[c] for c in ("u", "v", "r", "psi", "x", "y")], rel=1e-9)


def test_a_diverging_combination_scores_inf_and_spares_the_others(tuning_data, grid):
    _, holdout = tuning_data
    wild = dataclasses.replace(grid.candidates["u"][0], bias=1e3)  # surges past the speed limit
    g = ModelGrid(grid.template, {**grid.candidates, "u": grid.candidates["u"] + [wild]})
    combos = np.array([[2, 0, 0], [0, 0, 0], [2, 1, 1]])
    scores = product_scores(g, holdout, combos, **SEGMENTS)
    assert math.isinf(scores[0]) and math.isinf(scores[2])
    assert holdout_score(g.model(combos[0]), holdout, **SEGMENTS) == math.inf
    assert scores[1] == pytest.approx(holdout_score(g.model(combos[1]), holdout, **SEGMENTS), rel=1e-4)


def test_bad_grids_and_arguments_are_refused(tuning_data, grid):
    _, holdout = tuning_data
    with pytest.raises(ModelError, match=r"candidates for \['u', 'v'\], expected \['u', 'v', 'r'\]"):
        ModelGrid(grid.template, {"u": grid.candidates["u"], "v": grid.candidates["v"]})
    with pytest.raises(ModelError, match=r"no candidate expansions for \['r'\]"):
        ModelGrid(grid.template, {**grid.candidates, "r": []})
    with pytest.raises(ModelError, match=r"combinations outside the grid of shape \(2, 2, 2\)"):
        product_scores(grid, holdout, [[0, 0, 2]], **SEGMENTS)
    with pytest.raises(ModelError, match=r"expected \(T,\), \(S, T \+ 1\) and \(S, T \+ 1, 6\)"):
        grid.replay_errors(np.full(3, 0.1), np.zeros((1, 4)), np.zeros((1, 3, 6)), [[0, 0, 0]])
    other = run_maneuver("kvlcc2", "zigzag -15 -15", 20.0)
    with pytest.raises(ModelError, match="ship 'KVLCC2', but the models are of 'KCS'"):
        product_scores(grid, other, [[0, 0, 0]], **SEGMENTS)


def test_product_search_finds_the_best_combination(tuning_data, grid):
    ts, holdout = tuning_data
    result = dynamic_simulation_search(ts, holdout, "nu-svr", C_grid=(1.0, 5.0), gamma_grid=(0.05, 0.2),
                                       fixed={"nu": 0.5}, mode="product", integrator="rk4", dt=0.1,
                                       **SEGMENTS)
    combos = result.table["combinations"]
    assert len(combos) == 4 ** 3 and result.to_dict()["n_candidates"] == 64
    assert result.to_dict()["mode"] == "product"
    # the exhaustive optimum, by brute force over the 64 models one at a time
    per_output = result.table["settings"]
    g = ModelGrid(grid.template, {o: [fit_expansion(ts, o, "nu-svr", p) for p in per_output[o]]
                                  for o in OUTPUTS})
    exact = exact_scores(g, prepare_record(holdout)[0], combos)  # the search smooths its hold-out
    best = int(np.argmin(exact))
    assert result.best_score == pytest.approx(exact[best], rel=1e-12)
    assert result.best == {o: per_output[o][j] for o, j in zip(OUTPUTS, combos[best])}
    assert result.table["scores"] == pytest.approx(exact, rel=1e-4)  # screened in single precision
    # the search's own grid holds the same fits: its models are the refitted ones
    assert holdout_score(result.table["grid"].model(combos[best]), prepare_record(holdout)[0],
                         **SEGMENTS) == exact[best]
    # it is never worse than the shared and coordinate searches over the same grid
    shared = dynamic_simulation_search(ts, holdout, "nu-svr", C_grid=(1.0, 5.0), gamma_grid=(0.05, 0.2),
                                       fixed={"nu": 0.5}, mode="coordinate", integrator="rk4", dt=0.1,
                                       **SEGMENTS)
    assert result.best_score <= shared.best_score * (1 + 1e-12)
