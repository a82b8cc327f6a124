"""Pre-processing: smoothing-spline cutoff, resampling, accelerations, standardisation."""
import math

import numpy as np
import pytest

from shipid.errors import RecordError
from shipid.records.io import read_record
from shipid.training.preprocess import (
    PAPER_STEP_S,
    Standardiser,
    accelerations,
    cutoff_lam,
    default_cutoff_period,
    prepare,
    resample,
    smooth,
    smoothing_spline,
)
from shipid.records.record import Record, RecordMeta


def _record(t, u, v=None, r=None, lpp=7.0, scale=45.714):
    n = t.size
    v = np.zeros(n) if v is None else v
    r = np.zeros(n) if r is None else r
    return Record(t=t, u=u, v=v, r=r, psi=0.01 * t, x=1.2 * t, y=-0.1 * t, delta=np.full(n, 0.1),
                  n=np.full(n, 10.23), meta=RecordMeta(ship="KVLCC2", lpp=lpp, scale=scale, maneuver="other"))


@pytest.mark.parametrize("ratio, gain", [(0.5, 1 / 17), (1.0, 0.5), (2.0, 16 / 17), (5.0, 625 / 626)])
def test_cutoff_period_halves_a_sine(ratio, gain):
    # Gain 1 / (1 + (T_c / T)^4) for a sine of period T (module docstring): 1/17, 1/2, 16/17, ...
    h, cutoff = 0.05, 2.0
    t = np.arange(0.0, 200.0, h)
    y = np.sin(2 * np.pi * t / (ratio * cutoff))
    spline = smoothing_spline(t, y, cutoff_period=cutoff)
    middle = (t > 30) & (t < 170)  # away from the ends, where the spline is not a stationary filter
    # Within 0.01: the continuous-filter formula holds to the discretisation at 20+ samples a period.
    assert np.max(np.abs(spline(t[middle]))) == pytest.approx(gain, abs=0.01)


def test_cutoff_lam_formula_and_arguments():
    assert cutoff_lam(2 * math.pi, 0.5) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="exactly one of lam and cutoff_period"):
        smoothing_spline([0, 1, 2, 3], [0, 1, 0, 1])
    with pytest.raises(ValueError, match="lam must be a number or 'gcv'"):
        smoothing_spline([0, 1, 2, 3], [0, 1, 0, 1], lam="auto")
    # lam = 0 interpolates.
    t = np.linspace(0, 1, 9)
    np.testing.assert_allclose(smoothing_spline(t, np.sin(5 * t), lam=0)(t), np.sin(5 * t), atol=1e-12)


def test_default_cutoff_is_a_fifth_of_l_over_u():
    t = np.arange(0.0, 10.0, 0.05)
    rec = _record(t, np.full(t.size, 1.179))
    assert default_cutoff_period(rec) == pytest.approx(0.2 * 7.0 / 1.179, rel=1e-12)


def test_accelerations_of_known_signals():
    # u = 1.2 + 0.05 sin(2 pi t / 30), v = 0.02 t - 0.001 t^2, r = 0.01 cos(2 pi t / 40), 20 Hz.
    t = np.arange(0.0, 120.0, 0.05)
    w_u, w_r = 2 * np.pi / 30, 2 * np.pi / 40
    rec = _record(t, 1.2 + 0.05 * np.sin(w_u * t), 0.02 * t - 0.001 * t**2, 0.01 * np.cos(w_r * t))
    acc = accelerations(rec)
    inner = (t > 10) & (t < 110)
    # Default cutoff 1.17 s: gain 1 - (1.17/30)^4 = 1 - 2e-6 at the 30 s period, so the derivative
    # is the analytic one to 1e-6 relative, up to the spline's discretisation (1e-6 m/s^2 allowed).
    np.testing.assert_allclose(acc["du_dt"][inner], 0.05 * w_u * np.cos(w_u * t[inner]), atol=1e-6)
    # A parabola lies in the spline's null space of roughness: exact to round-off.
    np.testing.assert_allclose(acc["dv_dt"][inner], 0.02 - 0.002 * t[inner], atol=1e-8)
    np.testing.assert_allclose(acc["dr_dt"][inner], -0.01 * w_r * np.sin(w_r * t[inner]), atol=1e-7)


def test_accelerations_remove_noise():
    # White noise of 5 mm/s on a constant speed: finite differences at 20 Hz give 0.14 m/s^2 of
    # noise; the smoothed derivative keeps under 0.005 m/s^2.
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 100.0, 0.05)
    rec = _record(t, 1.179 + 0.005 * rng.standard_normal(t.size))
    raw = np.std(np.gradient(rec.u, t))
    smoothed = np.std(accelerations(rec)["du_dt"][100:-100])
    assert raw > 0.05 and smoothed < 0.005


def test_smooth_keeps_times_and_notes_the_choice():
    t = np.arange(0.0, 20.0, 0.05)
    rec = _record(t, 1.2 + 0.01 * np.sin(t))
    out = smooth(rec, cutoff_period=0.5)
    assert np.array_equal(out.t, rec.t) and np.array_equal(out.x, rec.x)
    assert out.meta.extra["smoothing"] == {"channels": ["u", "v", "r"], "lam": None, "cutoff_period_s": 0.5}
    # sin(t) has a period of 6.3 s >> 0.5 s: kept to within 1e-6 m/s away from the ends.
    np.testing.assert_allclose(out.u[40:-40], rec.u[40:-40], atol=1e-6)


def test_resample_to_the_paper_step():
    t = np.arange(0.0, 10.01, 0.05)
    rec = _record(t, 1.0 + 0.01 * t)
    out = resample(rec, PAPER_STEP_S)
    # 0 to 9.9 s at 0.15 s: 67 samples; linear channels interpolate exactly.
    assert len(out) == 67
    np.testing.assert_allclose(np.diff(out.t), 0.15, atol=1e-12)
    np.testing.assert_allclose(out.u, 1.0 + 0.01 * out.t, atol=1e-12)
    np.testing.assert_allclose(out.x, 1.2 * out.t, atol=1e-12)
    assert out.meta == rec.meta
    with pytest.raises(RecordError, match="expected an interval within the record's 0..10 s"):
        resample(rec, 0.15, t1=12.0)
    with pytest.raises(RecordError, match="positive number of seconds"):
        resample(rec, 0.0)


def test_prepare_resamples_and_differentiates(simman_dir):
    rec = read_record(simman_dir / "hsva" / "HSVA_CPMC_KVLCC2_Z_20_05.dat")
    out, acc = prepare(rec, resample_dt=PAPER_STEP_S)
    assert acc.shape == (len(out), 3)
    assert len(out) == int(round((rec.t[-1] - rec.t[0]) / 0.15)) + 1
    # r of the HSVA files is smooth: its smoothed derivative agrees with the central difference of
    # the raw r within 3 % RMS (measured 1 %), and dr/dt is in rad/s^2 (RMS about 0.003).
    fd = np.interp(out.t, rec.t, np.gradient(rec.r, rec.t))
    rms = np.sqrt(np.mean(acc[:, 2] ** 2))
    assert np.sqrt(np.mean((acc[:, 2] - fd) ** 2)) < 0.03 * rms
    assert 0.001 < rms < 0.01
    # The zigzag's surge speed falls from 1.18 to about 0.9 m/s: mean du/dt equals that drop
    # over the run (integral of the derivative), to 2 mm/s.
    drop = out.u[-1] - out.u[0]
    assert np.trapezoid(acc[:, 0], out.t) == pytest.approx(drop, abs=0.002)


def test_standardiser():
    X = np.array([[1.0, 10.0, 3.0], [3.0, 30.0, 3.0], [5.0, 20.0, 3.0]])
    s = Standardiser().fit(X)
    np.testing.assert_allclose(s.mean_, [3.0, 20.0, 3.0])
    # Population standard deviation, as scikit-learn's StandardScaler; constant column scale 1.
    np.testing.assert_allclose(s.scale_, [math.sqrt(8 / 3), math.sqrt(200 / 3), 1.0])
    Z = s.transform(X)
    np.testing.assert_allclose(Z.mean(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(Z.std(axis=0), [1.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(s.inverse_transform(Z), X, atol=1e-14)
    assert s.fit_transform(X[:, 0]).shape == (3,)
    with pytest.raises(ValueError, match="X has 2 features, but Standardiser is expecting 1 features as input"):
        s.transform(X[:, :2])
    with pytest.raises(ValueError, match="not fitted yet"):
        Standardiser().transform(X)
    with pytest.raises(ValueError, match="NaN or infinity"):
        Standardiser().fit([[np.nan]])
    assert Standardiser(with_mean=False, with_std=False).fit(X).transform(X).tolist() == X.tolist()
