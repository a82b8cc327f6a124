"""The identification pipeline (shipid.identification.pipeline): what ``shipid identify`` calls.

Known answers: without a search or a refinement the pipeline is ``identify`` itself (the same
weights to the bit); with a hold-out record it is the dynamic-simulation search then ``identify``
with the search's best settings; with a refinement it is ``identify`` then
``refine_output_error`` with the selection of the training set; its refusals name the option and
what was expected.
"""
import copy

import numpy as np
import pytest

from shipid.identification.identify import identify
from shipid.identification.pipeline import identify_pipeline
from shipid.identification.refine import refine_output_error
from shipid.identification.tuning import dynamic_simulation_search
from shipid.tank import run_maneuver


@pytest.fixture(scope="module")
def kcs_zigzag():
    return run_maneuver("kcs", "zigzag -20 -20", 60.0)


def _weights(model):
    return {o: e.weights for o, e in model.expansions.items()}


def test_pipeline_without_search_or_refinement_is_identify(kcs_zigzag):
    settings = {"gamma": (0.2, 0.1, 0.1), "noise_variance": None}
    training = {"window": (5.0, 55.0), "every": 2, "pairing": "next"}
    provenance = {"command": "a test", "nested": {"kept": [1, 2]}}
    given = copy.deepcopy(provenance)
    got = identify_pipeline([kcs_zigzag], "rvm", settings=settings, training=training,
                            integrator="rk4", provenance=provenance)
    want = identify([kcs_zigzag], "rvm", gamma=(0.2, 0.1, 0.1), window=(5.0, 55.0), every=2,
                    pairing="next", integrator="rk4", provenance={"command": "a test",
                                                                  "nested": {"kept": [1, 2]}})
    for output in ("u", "v", "r"):
        assert np.array_equal(_weights(got)[output], _weights(want)[output])
    assert got.method == "rk4" and got.provenance["pairing"] == "next"
    assert got.provenance["command"] == "a test" and "tuning" not in got.provenance
    assert provenance == given  # the caller's dict is not changed


def test_pipeline_with_holdout_is_the_search_then_identify(kcs_zigzag):
    holdout = run_maneuver("kcs", "zigzag -10 -10", 40.0)
    training = {"every": 2, "pairing": "next"}
    tuning = {"C_grid": [1.0, 4.0], "gamma_grid": [0.05, 0.2], "k": 2, "horizon_s": 10.0}
    got = identify_pipeline([kcs_zigzag], "nu-svr", settings={"nu": 0.4}, training=training,
                            holdout=holdout, tuning=tuning)
    search = dynamic_simulation_search([kcs_zigzag], holdout, "nu-svr", fixed={"nu": 0.4},
                                       training_options=training, **tuning)
    best = search.best
    assert {(s["C"], s["gamma"], s["nu"]) for s in best.values()} <= {
        (c, g, 0.4) for c in tuning["C_grid"] for g in tuning["gamma_grid"]}
    want = identify([kcs_zigzag], "nu-svr", **{name: {o: best[o][name] for o in best}
                                               for name in ("C", "gamma", "nu", "u_scale")},
                    **training)
    for output in ("u", "v", "r"):
        assert np.array_equal(_weights(got)[output], _weights(want)[output])
    assert got.provenance["hyperparameters"] == want.provenance["hyperparameters"]
    tuned = got.provenance["tuning"]
    assert tuned["holdout"] == holdout.label and tuned["best"] == best
    assert tuned["best_score"] == search.best_score and tuned["n_candidates"] == 4


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")  # 3 evaluations
def test_pipeline_refinement_is_identify_then_refine(kcs_zigzag):
    got = identify_pipeline([kcs_zigzag], "rvm", settings={"gamma": 0.1},
                            training={"every": 2}, refinement={"channels": ["u", "v", "r"],
                                                               "max_nfev": 3})
    fitted = identify([kcs_zigzag], "rvm", gamma=0.1, every=2)
    want = refine_output_error(fitted, [kcs_zigzag], every=2, channels=["u", "v", "r"],
                               max_nfev=3)
    for output in ("u", "v", "r"):
        assert np.array_equal(_weights(got)[output], _weights(want)[output])
    assert got.provenance["refinement"]["channels"] == ["u", "v", "r"]


@pytest.mark.parametrize("kwargs, message", [
    ({"settings": {"width": 0.1}},
     "settings: unknown ['width']; expected some of ['gamma', 'C', 'epsilon', 'nu', "
     "'noise_variance', 'u_scale', 'polynomial_degree']"),
    ({"training": {"window": None, "step": 2}},
     "training: unknown ['step']; expected some of ['window', 'every', 'pairing', 'smoothing', "
     "'resample_dt', 'cutoff_period']"),
    ({"tuning": {"k": 3}},
     "tuning: options of the hold-out search, which needs a holdout record; give holdout or "
     "leave tuning out"),
    ({"settings": {"gamma": 0.1}, "holdout": "a record"},
     "settings: gamma and C are searched on the holdout record; give their candidates as "
     "tuning's gamma_grid and C_grid"),
    ({"average": True},
     "average averages the rounds of re-selection; give reselections >= 1"),
])
def test_pipeline_refuses_options_before_any_fit(kwargs, message):
    # no record is needed: every refusal comes before the records are looked at
    with pytest.raises(ValueError) as err:
        identify_pipeline([], "nu-svr", **kwargs)
    assert str(err.value) == message
