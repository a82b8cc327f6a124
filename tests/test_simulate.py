"""ShipModel.simulate: programs, replays, Froude conversion, pairing, band, extrapolation."""
import math
import warnings

import numpy as np
import pytest

from shipid.errors import ExtrapolationWarning, ModelError
from shipid.identification.identify import identify
from shipid.model.ship_model import ShipModel
from shipid.rudder import PseudoRandom, RudderActuator, Zigzag
from shipid.tank import run_maneuver


@pytest.fixture(scope="module")
def noisy_train():
    return [run_maneuver("kcs", "zigzag -10 -10", noise=True, seed=1),
            run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=2)]


@pytest.fixture(scope="module")
def rvr_model(noisy_train):
    return identify(noisy_train, "rvm", gamma=0.1, every=3, integrator="rk4", dt=0.05)


@pytest.fixture(scope="module")
def svr_model(noisy_train):
    return identify(noisy_train[:1], "eps-svr", gamma=0.1, C=5.0, epsilon=0.05, every=4)


def test_saved_and_loaded_model_simulates_identically(rvr_model, tmp_path):
    back = ShipModel.load(rvr_model.save(tmp_path / "kcs.json"))
    for rudder in ("zigzag 20 20", "zigzag -10 -10"):
        a = rvr_model.simulate(rudder, 40.0, warn=False)
        b = back.simulate(rudder, 40.0, warn=False)
        for c in ("u", "v", "r", "psi", "x", "y", "delta"):
            assert np.array_equal(getattr(a, c), getattr(b, c))  # bit-identical: same numbers, same order
    rec = run_maneuver("kcs", "zigzag 15 15", 30.0, noise=True, seed=4)
    assert np.array_equal(rvr_model.simulate(rec).x, back.simulate(rec).x)
    pa, ba = rvr_model.simulate(rec, uncertainty=True, n_samples=20)
    pb, bb = back.simulate(rec, uncertainty=True, n_samples=20)
    assert np.array_equal(ba.lower, bb.lower) and np.array_equal(ba.upper, bb.upper)


def test_closed_loop_equals_a_hand_written_loop(svr_model):
    rate, limit = svr_model.provenance["rudder"]["rate_rad_s"], math.radians(35)
    out = svr_model.simulate(Zigzag(math.radians(10), math.radians(10)), 20.0, dt=0.1)
    program, gear = Zigzag(math.radians(10), math.radians(10)), RudderActuator(rate, limit)
    s = svr_model.state_vector()
    program.reset(0.0, s)
    delta = 0.0
    for k in range(200):
        nxt = gear.step(delta, program.command(0.1 * k, s), 0.1)
        s = svr_model.advance(s, delta, 0.1)  # pairing "same": the rudder of the interval start
        delta = nxt
    assert np.allclose(out.state()[-1], s, rtol=1e-12, atol=1e-12)  # same operations
    # Rate limit respected to round-off, first rudder to starboard (positive MMG).
    assert np.max(np.abs(np.diff(out.delta))) <= rate * 0.1 * (1 + 1e-12)
    assert out.delta[5] > 0


def test_maneuver_beyond_the_rudder_limit_is_refused(svr_model):
    # "turning 50" would be sailed at the 35 deg limit under the name of a 50 deg turn.
    with pytest.raises(ModelError, match=r"'turning 50' orders 50 deg.*rudder limit of 35 deg"):
        svr_model.simulate("turning 50", 10.0)
    with pytest.raises(ModelError, match="zigzag 40 10.*35 deg"):
        svr_model.simulate("zigzag 40 10", 10.0)
    # With a steering gear that turns further, the same maneuver is sailed as named.
    out = svr_model.simulate("turning 50", 10.0, rudder_limit=math.radians(50), warn=False)
    assert math.degrees(np.max(np.abs(out.delta))) == pytest.approx(50.0, abs=1e-9)


def test_replay_at_another_scale_uses_froude(svr_model):
    rec = run_maneuver("kcs", "zigzag -10 -10", 30.0)
    full = rec.froude_scaled(1.0)
    p_model = svr_model.simulate(rec)
    p_full = svr_model.simulate(full)
    assert p_full.meta.scale == 1.0 and p_full.meta.lpp == pytest.approx(230.0, rel=1e-3)
    back = p_full.froude_scaled(rec.meta.scale)
    # Same simulation, times and speeds scaled there and back: equal to round-off.
    assert np.allclose(back.x, p_model.x, rtol=1e-10, atol=1e-9)
    assert np.allclose(back.r, p_model.r, rtol=1e-10, atol=1e-12)
    other = run_maneuver("kvlcc2", "zigzag -10 -10", 10.0)
    with pytest.raises(ModelError, match="ship 'KVLCC2', but the model is of 'KCS'"):
        svr_model.simulate(other)


def test_pairing_next_holds_the_following_rudder(noisy_train):
    model = identify(noisy_train[:1], "eps-svr", gamma=0.1, C=5.0, epsilon=0.05, every=4, pairing="next")
    t = np.arange(0.0, 10.0, 0.1)
    delta = 0.2 * np.sin(0.5 * t)
    out = model.simulate((t, delta), warn=False)
    shifted = np.r_[delta[1:], delta[-1]]
    assert np.array_equal(out.state(), model.simulate_rudder(t, shifted))


def test_extrapolation_warning(svr_model, noisy_train):
    with pytest.warns(ExtrapolationWarning, match=r"turning -35: inputs .*'delta'.* leave the training envelope") as seen:
        svr_model.simulate("turning -35", 5.0)
    # the warning names the caller's line, for a program as for a record's replay
    assert [w.filename for w in seen] == [__file__]
    with pytest.warns(ExtrapolationWarning, match=r"turning -35: inputs .*'delta'.* leave the training envelope") as seen:
        svr_model.simulate(run_maneuver("kcs", "turning -35", 20.0))
    assert [w.filename for w in seen] == [__file__]
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExtrapolationWarning)
        svr_model.simulate(noisy_train[0], 20.0)  # the training maneuver itself stays inside
    with pytest.raises(ModelError, match="an uncertainty band needs an RVR model"):
        svr_model.simulate("zigzag 10 10", 5.0, uncertainty=True)
    with pytest.raises(ModelError, match="needs a positive duration"):
        svr_model.simulate("zigzag 10 10")


@pytest.mark.slow
def test_band_covers_the_truth(rvr_model):
    """95% band of models identified from noisy records against the noise-free tank.

    The coverage of one model is one draw: the time samples of one trajectory are strongly
    correlated, and the training noise realisation moves the r and psi coverage of the mirrored
    20/20 zigzag between 0.85 and 1.00 (measured over training seeds 1, 3, 5, 7, 11, 13: psi 0.887,
    0.875, 0.975, 0.854, 0.923, 0.995; the relevance vectors of r between 14 and 37, unrelated
    to the coverage). A 0.90 bound on a single model (this test until the RVR's fits reached
    higher-evidence, sparser r models: seed 1 gives 17 relevance vectors at log evidence 250.4
    against 40 at 220.9 before, and psi 0.887) is therefore a coin toss; the stated level is
    checked on the mean over six training realisations instead.
    """
    truth = run_maneuver("kcs", "zigzag 20 20", 60.0)
    noisy = run_maneuver("kcs", "zigzag 20 20", 60.0, noise=True, seed=9)
    channels = ("u", "v", "r", "psi", "x", "y")
    coverage = []
    for seed in (1, 3, 5, 7, 11, 13):
        train = [run_maneuver("kcs", "zigzag -10 -10", noise=True, seed=seed),
                 run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=seed + 1)]
        model = rvr_model if seed == 1 else identify(train, "rvm", gamma=0.1, every=3,
                                                     integrator="rk4", dt=0.05)
        _, band = model.simulate(noisy, uncertainty=True, level=0.95, n_samples=200, warn=False)
        coverage.append([np.mean(band.covers(c, truth.t, getattr(truth, c))) for c in channels])
        if seed == 1:
            lo, hi = band.channel("u")
            assert np.median(hi - lo) < 0.25  # m/s: the band is informative (u spans 1.46-2.0 m/s)
    mean = dict(zip(channels, np.mean(coverage, axis=0)))
    for c in channels:
        # Stated level 95%; seed-to-seed spread ~0.05, so the mean of six has a standard error
        # of ~0.02: accept 0.90 (measured: u, v 0.997, r 0.94, psi 0.92, x 0.97, y 0.93).
        assert mean[c] >= 0.90, (c, mean[c], coverage)
    # The -15/-15 zigzag (inside the training envelope) is covered by the first model alone.
    truth = run_maneuver("kcs", "zigzag -15 -15", 60.0)
    noisy = run_maneuver("kcs", "zigzag -15 -15", 60.0, noise=True, seed=9)
    _, band = rvr_model.simulate(noisy, uncertainty=True, level=0.95, n_samples=200, warn=False)
    for c in channels:
        # measured 0.965-0.998 over channels; 200 samples give quantiles within ~1.5%
        assert np.mean(band.covers(c, truth.t, getattr(truth, c))) >= 0.93, c


def test_divergence_is_an_error_not_a_trajectory():
    """A committed model that goes astern in a 35 deg turn (models/kcs_rvm_tuned.json, an RBF
    RVR trained on zigzags of 20 deg: its unchecked arithmetic falls to -18 times its approach
    speed within 40 L/U, with a yaw rate far below the 2 rad/s limit, and the turn's metrics
    used to be computed from that) now stops with an error naming the state; the polynomial RVR
    of models/kcs_rvr.json keeps a physical speed (measured minimum 0.43 U)."""
    from pathlib import Path

    from shipid.records.record import MAX_YAW_RATE_RAD

    models = Path(__file__).resolve().parents[1] / "models"
    rbf = ShipModel.load(models / "kcs_rvm_tuned.json")
    poly = ShipModel.load(models / "kcs_rvr.json")
    duration = 40 * rbf.lpp / rbf.initial_state["u0"]
    from shipid.errors import DivergenceError  # a ModelError that a search scores instead

    with pytest.raises(DivergenceError, match=r"diverged at t = .* u within \[-0.1, 2\] x 2.0\d* m/s"):
        rbf.simulate("turning 35", duration, warn=False)
    rec = poly.simulate("turning 35", duration, warn=False)
    # the same turn unchecked: the rudder the closed loop held (pairing "next": the next sample's)
    assert rbf.pairing == "next"
    raw = rbf.simulate_rudder(rec.t, np.concatenate([rec.delta[1:], rec.delta[-1:]]))
    u_ref = rbf.reference_speed()
    assert raw[:, 0].min() == pytest.approx(-18.3 * u_ref, rel=0.01)  # measured -18.31 U
    assert np.abs(raw[:, 2]).max() < 0.1 * MAX_YAW_RATE_RAD  # the yaw-rate check alone passed it
    assert 0.3 * poly.reference_speed() < rec.u.min() < 0.5 * poly.reference_speed()


def test_bad_simulation_arguments_say_what_was_expected(rvr_model):
    """Found by an audit of the API: a given rudder limit is used (it was raised to 35 deg
    silently), a limit in degrees, a zero or NaN step, an empty rudder series, a misspelt
    initial-state key and a wrong state length are refused by name."""
    prbs = rvr_model.simulate(PseudoRandom(math.radians(20), 2.0, 5.0), 20.0, rudder_limit=0.1, warn=False)
    assert np.max(np.abs(prbs.delta)) == pytest.approx(0.1, abs=1e-12)
    for kwargs, said in (({"rudder_limit": 35.0}, r"rudder_limit 35.0; expected a rudder limit in rad"),
                         ({"rudder_rate": -0.1}, "rudder_rate -0.1; expected a positive rudder rate"),
                         ({"dt": 0.0}, "dt 0.0; expected a positive output step"),
                         ({"dt": float("nan")}, "dt nan; expected a positive output step"),
                         ({"state0": {"u": 1.6}}, r"state0: unknown keys \['u'\]; expected some of \['u0'")):
        with pytest.raises(ModelError, match=said):
            rvr_model.simulate("zigzag 20 20", 20.0, warn=False, **kwargs)
    with pytest.raises(ModelError, match="at least 2 samples"):
        rvr_model.simulate((np.array([]), np.array([])))
    with pytest.raises(ModelError, match=r"state: shape \(4,\), expected 6 values"):
        rvr_model.advance(np.zeros(4), 0.0, 0.1)
    with pytest.raises(ModelError, match="interval -1.0; expected a positive time"):
        rvr_model.advance(rvr_model.state_vector(), 0.0, -1.0)
    with pytest.raises(ModelError, match="n_samples 0; expected a whole number of sampled models"):
        rvr_model.simulate("zigzag 20 20", 20.0, uncertainty=True, n_samples=0, warn=False)
