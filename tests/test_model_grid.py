"""Every combination of per-output expansions simulated as one batch, and the product search."""
import dataclasses
import math

import numpy as np
import pytest

from shipid.errors import ModelError
from shipid.evaluation.scores import channel_errors
from shipid.identification.identify import fit_expansion
from shipid.training.sets import prepare_record
from shipid.model.ship_model import OUTPUTS
from shipid.model.grid import ModelGrid
from shipid.tank import run_maneuver
from shipid.identification.holdout import holdout_score, product_scores
from shipid.identification.tuning import dynamic_simulation_search

SETTINGS = ({"C": 1.0, "gamma": 0.05, "nu": 0.5}, {"C": 5.0, "gamma": 0.2, "nu": 0.5})
SEGMENTS = dict(k=3, horizon_s=10.0)


@pytest.fixture(scope="module")
def grid(tuning_data):
    ts, _ = tuning_data
    candidates = {o: [fit_expansion(ts, o, "nu-svr", p) for p in SETTINGS] for o in OUTPUTS}
    return ModelGrid.fitted(ts, "nu-svr", candidates, {o: list(SETTINGS) for o in OUTPUTS},
                            integrator="rk4", dt=0.1)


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


@pytest.mark.parametrize("method, dt, pairing", [("euler", 0.03, "same"), ("rk4", 0.1, "next")])
def test_sub_steps_and_the_next_rudder_pairing_as_one_model_at_a_time(tuning_data, grid, method, dt, pairing):
    # Euler at 0.03 s takes 4 sub-steps of each 0.1 s sample; "next" holds the rudder of n + 1
    _, holdout = tuning_data
    template = dataclasses.replace(grid.template, method=method, dt=dt,
                                   provenance={**grid.template.provenance, "pairing": pairing})
    g = ModelGrid(template, grid.candidates, grid.settings)
    combos = g.combinations()[[0, 3, 6]]
    assert product_scores(g, holdout, combos, dtype=np.float64, **SEGMENTS) == pytest.approx(
        exact_scores(g, holdout, combos), rel=1e-9)


def test_segments_on_one_time_base_run_as_one_batch(tuning_data, grid, monkeypatch):
    _, holdout = tuning_data
    combos = grid.combinations()[:2]
    calls = []
    replay = ModelGrid.replay_errors

    def counted(self, *args, **kwargs):
        calls.append(args[1].shape[0])  # segments in the batch
        return replay(self, *args, **kwargs)

    monkeypatch.setattr(ModelGrid, "replay_errors", counted)
    product_scores(grid, holdout, combos, **SEGMENTS)
    assert calls == [3]  # steps equal to rounding (1e-14): one batch of the three segments
    calls.clear()
    t = holdout.t + 0.01 * np.sin(holdout.t)  # an uneven time base: each segment on its own
    uneven = holdout.with_channels(t=t)
    scores = product_scores(grid, uneven, combos, dtype=np.float64, **SEGMENTS)
    assert calls == [1, 1, 1]
    assert scores == pytest.approx(exact_scores(grid, uneven, combos), rel=1e-9)


def test_a_combinations_model_says_its_own_settings(grid):
    m = grid.model((1, 0, 1))
    assert m.provenance["hyperparameters"] == {"u": SETTINGS[1], "v": SETTINGS[0], "r": SETTINGS[1]}
    assert m.provenance["n_vectors"] == {o: grid.candidates[o][i].n_vectors for o, i in zip(OUTPUTS, (1, 0, 1))}
    assert "fit_time_s" not in m.provenance
    m.provenance["note"] = "edited"  # a copy: the other models and the template keep theirs
    assert "note" not in grid.model((0, 0, 0)).provenance and "note" not in grid.template.provenance
    with pytest.raises(ModelError, match="settings: expected one dict per candidate of each output"):
        ModelGrid(grid.template, grid.candidates, {o: [SETTINGS[0]] for o in OUTPUTS})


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
    with pytest.raises(ModelError, match="ship 'KVLCC2', but the model is of 'KCS'"):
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
    # never worse than the coordinate search over the same grid (whose candidates it holds)
    coordinate = dynamic_simulation_search(ts, holdout, "nu-svr", C_grid=(1.0, 5.0), gamma_grid=(0.05, 0.2),
                                           fixed={"nu": 0.5}, mode="coordinate", integrator="rk4", dt=0.1,
                                           **SEGMENTS)
    assert result.best_score <= coordinate.best_score * (1 + 1e-12)
    # bad arguments are refused before the fits
    with pytest.raises(ValueError, match="k must be a positive number of starting points, got 0"):
        dynamic_simulation_search(ts, holdout, "nu-svr", C_grid=(1.0,), gamma_grid=(0.05,), mode="product", k=0)
    with pytest.raises(ModelError, match="integrator 'rk5'; expected one of"):
        dynamic_simulation_search(ts, holdout, "nu-svr", C_grid=(1.0,), gamma_grid=(0.05,), mode="product",
                                  integrator="rk5", **SEGMENTS)
    with pytest.raises(ModelError, match=r"no candidate expansions for \['v'\]"):
        ModelGrid.fitted(ts, "nu-svr", {**grid.candidates, "v": []}, {o: list(SETTINGS) for o in OUTPUTS})
    with pytest.raises(ModelError, match="every fit of output 'u' has more than max_vectors = 2 vectors"):
        dynamic_simulation_search(ts, holdout, "nu-svr", C_grid=(1.0,), gamma_grid=(0.05,), mode="product",
                                  max_vectors=2, **SEGMENTS)
