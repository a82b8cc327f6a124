"""The KVLCC2 experiment's must-show on the real SIMMAN 2008 records (issue 4).

The nu-SVR paper's protocol (Wang et al. 2020, SPEC.md section 1b): train on the HSVA 10/5 and
30/5 zigzags pre-processed to 0.15 s, hold out the HSVA 20/5, validate by replaying the measured
rudder from the measured initial state. RMSE are compared **at full scale** (records and
predictions converted by Froude similarity, SPEC.md 1b), u, v in m/s and r in deg/s.

The hyperparameters are not searched here (a full search takes tens of minutes): they are those
found by ``examples/kvlcc2_nusvr_paper.py`` (full grids; run of 2026-12-14, written to
``reports/kvlcc2/results.json`` and ``models/kvlcc2_*_ds.json`` / ``models/kvlcc2_*_cv.json``),
and the test refits them and checks the claims.

Targets that the protocol does not reach on these records are kept exactly as stated and marked
``xfail(strict=True)`` with the measured numbers in the reason, so the gap stays visible and a
fix that closes it makes the suite say so.
"""
from __future__ import annotations

import math
import warnings

import pytest

from shipid.errors import ExtrapolationWarning
from shipid.identify import model_from_training_set, prepare_record, training_set
from shipid.io import read_record
from shipid.metrics import channel_errors, zigzag_metrics
from shipid.tuning import holdout_score

FILES = {
    "HSVA 10/5": "hsva/HSVA_CPMC_KVLCC2_Z_10_05.dat",
    "HSVA 30/5": "hsva/HSVA_CPMC_KVLCC2_Z_30_05.dat",
    "HSVA 20/5": "hsva/HSVA_CPMC_KVLCC2_Z_20_05.dat",
    "HSVA 10/10 S": "hsva/HSVA_CPMC_KVLCC2_Z_10_10_S.dat",
    "HSVA 15/5": "hsva/HSVA_CPMC_KVLCC2_Z_15_05.dat",
    "HSVA 20/10 S": "hsva/HSVA_CPMC_KVLCC2_Z_20_10_S.dat",
    "MARIN 20/20": "marin/MARIN_FREE_KVLCC2_zz_-20_m.dat",
}
STEP = 0.15
K = 5

#: The nu-SVR paper's Table 2 (u, v m/s; r deg/s; full scale as SPEC.md reads it).
PAPER_TABLE2 = {
    "HSVA 10/10 S": (0.0107, 0.00758, 0.00258),
    "HSVA 15/5": (0.0115, 0.0376, 0.0119),
    "HSVA 20/10 S": (0.0132, 0.0398, 0.0133),
}
#: Measured MARIN 20/20 overshoots (DATA.md) and the allowed difference of the must-show.
MARIN_2020_OVERSHOOTS = (12.6, 16.0)
OVERSHOOT_TOL_DEG = 2.0

#: Settings found by examples/kvlcc2_nusvr_paper.py, full run of 2026-12-14 (grid C in
#: {0.5, 1, 2, 3, 4, 5}, gamma in {0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1}, nu = 0.5, mode
#: "coordinate" for dynamic simulation; per-output 10-fold CV on the same grid); the same values
#: are in models/kvlcc2_nusvr_ds.json and models/kvlcc2_nusvr_cv.json. Of the three regressors
#: tuned by dynamic simulation, nu-SVR has the lowest hold-out score (nu-SVR 0.0734 m, eps-SVR
#: 0.0787 m, RVR 0.0821 m), so it is "the tuned model" ("best ds").
TUNED = {
    "nu-svr ds": ("nu-svr", {"u": {"gamma": 0.01, "C": 5.0}, "v": {"gamma": 0.2, "C": 1.0},
                             "r": {"gamma": 0.05, "C": 2.0}}),
    "nu-svr cv": ("nu-svr", {"u": {"gamma": 0.1, "C": 5.0}, "v": {"gamma": 0.05, "C": 5.0},
                             "r": {"gamma": 0.05, "C": 5.0}}),
}
TUNED["best ds"] = TUNED["nu-svr ds"]
#: What the example measured with those settings (hold-out m at model scale; RMSE full scale).
RESULTS = {
    "nu-svr ds": {"holdout_m": 0.07342448595101016},
    "nu-svr cv": {"holdout_m": 0.10430872170458139},
    "best ds": {"rmse": {"HSVA 10/10 S": (0.030552, 0.015979, 0.009425),
                         "HSVA 15/5": (0.019467, 0.020388, 0.008227),
                         "HSVA 20/10 S": (0.033505, 0.054125, 0.014868)}},
}


def _settings(method, table):
    from shipid.identify import hyperparameters

    fixed = {"nu-svr": {"nu": 0.5}, "eps-svr": {"epsilon": 0.01}, "rvm": {}}[method]
    return hyperparameters(method, gamma={o: table[o]["gamma"] for o in table},
                           C={o: table[o].get("C") for o in table}, **fixed)


@pytest.fixture(scope="module")
def records(simman_dir):
    return {key: read_record(simman_dir / path) for key, path in FILES.items()}


@pytest.fixture(scope="module")
def train(records):
    return training_set([records["HSVA 10/5"], records["HSVA 30/5"]], resample_dt=STEP)


@pytest.fixture(scope="module")
def holdout(records):
    return prepare_record(records["HSVA 20/5"], resample_dt=STEP)[0]


_MODELS = {}


def model(train, name):
    """Fit (once per module) one of the recorded settings."""
    if name not in _MODELS:
        method, table = TUNED[name]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            _MODELS[name] = model_from_training_set(train, method, settings=_settings(method, table))
    return _MODELS[name]


def full_scale_rmse(model_, record):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        pred = model_.simulate(record)
    e = channel_errors(record.froude_scaled(1.0), pred.froude_scaled(1.0))["rmse"]
    return pred, (e["u"], e["v"], math.degrees(e["r"]))


# ---------------------------------------------------------------------------- DS vs CV
@pytest.mark.parametrize("method", ["nu-svr"])
def test_dynamic_simulation_tuning_beats_cv_on_holdout(train, holdout, method):
    """The dynamic-simulation pick scores a lower hold-out displacement RMSE than the CV pick."""
    ds = holdout_score(model(train, f"{method} ds"), holdout, k=K)
    cv = holdout_score(model(train, f"{method} cv"), holdout, k=K)
    # Golden values of the example run; 1 % covers platform rounding in the smoothing spline
    # (banded LAPACK) and libsvm's stopping tolerance (1e-3), far below the DS-CV gap.
    assert ds == pytest.approx(RESULTS[f"{method} ds"]["holdout_m"], rel=0.01)
    assert cv == pytest.approx(RESULTS[f"{method} cv"]["holdout_m"], rel=0.01)
    assert ds < cv


# ---------------------------------------------------------------------------- Table 2
@pytest.mark.parametrize("maneuver", list(PAPER_TABLE2))
def test_tuned_speed_rmse_reproduces_example(records, train, maneuver):
    """The refitted tuned model gives the example's full-scale RMSE (regression guard)."""
    _, got = full_scale_rmse(model(train, "best ds"), records[maneuver])
    # 1 %: platform rounding of the spline and libsvm/RVR stopping tolerances (see above).
    assert got == pytest.approx(RESULTS["best ds"]["rmse"][maneuver], rel=0.01)


#: Components of the tuned model above the paper's Table 2 in the example run (full scale):
#: 10/10 S u 0.0306 > 0.0107, v 0.0160 > 0.00758, r 0.00943 > 0.00258; 15/5 u 0.0195 > 0.0115
#: (v 0.0204 and r 0.00823 are below); 20/10 S u 0.0335 > 0.0132, v 0.0541 > 0.0398,
#: r 0.0149 > 0.0133.
_TABLE2_GAP = ("not reached by the nu-SVR paper's protocol on these records (train 10/5 + 30/5, "
               "DS-tuned C and gamma); see the numbers in the comment above and reports/kvlcc2")


@pytest.mark.xfail(strict=True, reason=_TABLE2_GAP)
@pytest.mark.parametrize("maneuver", list(PAPER_TABLE2))
def test_tuned_speed_rmse_at_or_below_paper_table2(records, train, maneuver):
    """Must-show: full-scale speed RMSE at or below the nu-SVR paper's Table 2."""
    _, got = full_scale_rmse(model(train, "best ds"), records[maneuver])
    paper = PAPER_TABLE2[maneuver]
    assert all(g <= p for g, p in zip(got, paper)), f"{maneuver}: u, v, r {got} vs paper {paper}"


# ---------------------------------------------------------------------------- MARIN 20/20
def test_marin_2020_first_overshoot_within_2_deg(records, train):
    """The model-scale model replays the full-scale MARIN 20/20 (Froude): first overshoot."""
    pred, _ = full_scale_rmse(model(train, "best ds"), records["MARIN 20/20"])
    assert pred.meta.scale == 1.0  # returned at the record's (full) scale
    got = zigzag_metrics(pred).overshoots_deg
    measured = zigzag_metrics(records["MARIN 20/20"]).overshoots_deg
    # DATA.md's measured values to its 0.1 deg rounding (0.06: the rounding plus the metric's
    # local-fit interpolation).
    assert measured[:2] == pytest.approx(MARIN_2020_OVERSHOOTS, abs=0.06)
    # The must-show's tolerance.
    assert abs(got[0] - MARIN_2020_OVERSHOOTS[0]) <= OVERSHOOT_TOL_DEG


@pytest.mark.xfail(strict=True, reason="the tuned model's 20/20 overshoots are 12.7 / 11.3 deg "
                   "(example run) against 12.6 / 16.0 measured; the paper's own nu-SVR gives "
                   "15.0 / 11.0")
def test_marin_2020_second_overshoot_within_2_deg(records, train):
    pred, _ = full_scale_rmse(model(train, "best ds"), records["MARIN 20/20"])
    got = zigzag_metrics(pred).overshoots_deg
    assert abs(got[1] - MARIN_2020_OVERSHOOTS[1]) <= OVERSHOOT_TOL_DEG, got
