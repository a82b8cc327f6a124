"""IMO maneuver metrics: the SIMMAN 2008 measured references, synthetic known answers, IMO bands."""
import math
from dataclasses import replace

import numpy as np
import pytest

from shipid.errors import RecordError
from shipid.records.io import read_record
from shipid.evaluation.events import rudder_execute_time
from shipid.evaluation.metrics import full_scale_l_over_v, imo_check, maneuver_metrics
from shipid.evaluation.scores import channel_errors
from shipid.evaluation.turning import turning_metrics, TurningMetrics
from shipid.evaluation.zigzag import zigzag_metrics, ZigzagMetrics
from shipid.records.record import Record, RecordMeta

# DATA.md, "Measured references, computed from these files (IMO definitions)".
ZIGZAG_REFERENCES = [
    ("marin", "MARIN_FREE_KVLCC2_zz_-20_m.dat", [12.6, 16.0, 10.5]),
    ("marin", "MARIN_FREE_KVLCC2_zz_-10_m.dat", [8.1, 22.0]),
    ("hsva", "HSVA_CPMC_KVLCC2_Z_10_05.dat", [5.4, 13.2]),
    ("hsva", "HSVA_CPMC_KVLCC2_Z_20_05.dat", [8.1, 13.9]),
    ("hsva", "HSVA_CPMC_KVLCC2_Z_30_05.dat", [12.2, 17.1]),
    ("hsva", "HSVA_CPMC_KVLCC2_Z_15_05.dat", [6.8, 12.6]),
    ("hsva", "HSVA_CPMC_KVLCC2_Z_10_10_S.dat", [9.7, 20.5]),
    ("hsva", "HSVA_CPMC_KVLCC2_Z_20_10_S.dat", [11.7, 15.6]),
]


@pytest.mark.parametrize("folder, name, reference", ZIGZAG_REFERENCES, ids=[z[1] for z in ZIGZAG_REFERENCES])
def test_zigzag_overshoots_match_data_md(simman_dir, folder, name, reference):
    zz = zigzag_metrics(read_record(simman_dir / folder / name))
    assert len(zz.overshoots_deg) >= len(reference)
    # Issue 2: within 0.2 deg (the references are printed to 0.1 deg; measured here within 0.05).
    np.testing.assert_allclose(zz.overshoots_deg[: len(reference)], reference, atol=0.2)
    # One time to check yaw per overshoot, each between the execute and the next one.
    assert len(zz.time_to_check_yaw_s) == len(zz.overshoots_deg)
    for k, tcy in enumerate(zz.time_to_check_yaw_s):
        assert 0 < tcy < zz.execute_times_s[k + 2] - zz.execute_times_s[k + 1] if k + 2 < len(zz.execute_times_s) else tcy > 0
    assert zz.initial_turning_time_s == pytest.approx(zz.execute_times_s[1] - zz.execute_times_s[0])


def test_zigzag_counts_all_overshoots(simman_dir):
    # The 30/5 run holds ten overshoots: every one is reported, and they alternate in time.
    zz = zigzag_metrics(read_record(simman_dir / "hsva" / "HSVA_CPMC_KVLCC2_Z_30_05.dat"))
    assert len(zz.overshoots_deg) == 10
    assert np.all(np.diff(zz.peak_times_s) > 0)
    # Steady zigzag: overshoots 13-15 deg after the first two (measured 13.3-15.1 deg).
    assert all(13.0 < v < 15.5 for v in zz.overshoots_deg[2:])


def test_turning_circle_matches_data_md(simman_dir):
    tm = turning_metrics(read_record(simman_dir / "marin" / "MARIN_FREE_KVLCC2_tc_-35_m.dat"))
    # Issue 2: distances within 0.02 L (measured within 0.007 L; positions beyond 1000 m are
    # printed to 10 m = 0.03 L, which the local fits average out).
    assert tm.advance_L == pytest.approx(3.10, abs=0.02)
    assert tm.transfer_L == pytest.approx(1.35, abs=0.02)
    assert tm.tactical_diameter_L == pytest.approx(3.33, abs=0.02)
    assert tm.steady_diameter_L == pytest.approx(2.56, abs=0.02)
    # Times within 1 s: the references are printed to 1 s (rounding 0.5 s) and the heading beyond
    # 100 deg is printed to 1 deg, about 2 s of turn at 0.42 deg/s (measured 0.4 and 0.6 s off).
    assert tm.T90_s == pytest.approx(176.0, abs=1.0)
    assert tm.T180_s == pytest.approx(372.0, abs=1.0)
    # The turn goes past 360 deg before the pull-out; distances in m are the L values times 320 m.
    assert tm.T360_s is not None and tm.T360_s > 2 * tm.T180_s
    assert tm.advance_m == pytest.approx(320.0 * tm.advance_L, rel=1e-12)


# ------------------------------------------------------------------------ synthetic known answers
def _record(t, psi, x, y, delta, maneuver, lpp=100.0, u=None, r=None, scale=1.0):
    n = t.size
    return Record(
        t=t, u=np.full(n, 2.0) if u is None else u, v=np.zeros(n),
        r=np.gradient(psi, t) if r is None else r, psi=psi, x=x, y=y, delta=delta, n=np.full(n, 2.0),
        meta=RecordMeta(ship="TEST", lpp=lpp, scale=scale, source="synthetic", maneuver=maneuver),
    )


def _sine_zigzag(amplitude_deg=15.0, period=100.0, t0=10.0, end_phase=4.5 * math.pi + 0.3,
                 side=1.0, dt=0.1, quantum=None):
    """Heading A sin(w (t - t0)) after t0 (to starboard first if side > 0), rudder ramp at t0."""
    w = 2 * math.pi / period
    t = np.arange(0.0, t0 + end_phase / w, dt)
    phase = np.clip(w * (t - t0), 0.0, None)
    psi_deg = side * amplitude_deg * np.sin(phase)
    if quantum:
        psi_deg = np.round(psi_deg / quantum) * quantum
    delta = side * np.radians(np.clip((t - t0) * 4.0, 0.0, 10.0))  # 4 deg/s to 10 deg
    name = "zigzag -10 -10" if side > 0 else "zigzag 10 10"
    psi = np.radians(psi_deg)
    return _record(t, psi, 2.0 * t, np.zeros_like(t), delta, name, r=np.gradient(psi, t)), w


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["starboard-first", "port-first"])
def test_zigzag_of_a_heading_sine(side):
    rec, w = _sine_zigzag(side=side)
    zz = zigzag_metrics(rec)
    # Heading 15 sin(w t) with psi_sw 10 deg: every overshoot is 5 deg (the quadratic over the top
    # 1 deg misses the sine's quartic term by < 0.005 deg).
    np.testing.assert_allclose(zz.overshoots_deg, [5.0] * 5, atol=0.005)
    first = math.asin(10 / 15) / w
    # Executes: rudder start (t0 = 10 s, exactly, from the ramp), then sin(w t) = +-2/3.
    expected = [10.0, 10 + first, 10 + (math.pi + math.asin(2 / 3)) / w, 10 + (2 * math.pi + math.asin(2 / 3)) / w]
    # Linear interpolation between samples 0.1 s apart on a sine: within 2 ms.
    np.testing.assert_allclose(zz.execute_times_s[:4], expected, atol=2e-3)
    assert zz.initial_turning_time_s == pytest.approx(first, abs=2e-3)
    # Time to check yaw: from sin = 2/3 to the peak at w t = pi/2 (to 0.05 s: the vertex of the
    # fitted quadratic is within a fraction of a 0.1 s sample).
    np.testing.assert_allclose(zz.time_to_check_yaw_s, [(math.pi / 2 - math.asin(2 / 3)) / w] * 5, atol=0.05)
    assert zz.initial_heading_deg == pytest.approx(0.0, abs=1e-12)


def test_zigzag_last_peak_needs_the_heading_to_turn_back():
    # The record ends 0.1 rad after the 5th peak: the heading has fallen 0.075 deg, less than a
    # quarter of the 1-deg band, so that peak is not yet counted.
    rec, _ = _sine_zigzag(end_phase=4.5 * math.pi + 0.1)
    assert len(zigzag_metrics(rec).overshoots_deg) == 4


def test_zigzag_peak_of_a_quantised_heading():
    # Heading printed to 0.1 deg (like MARIN's 3 digits at 10-99 deg): the quadratic over the top
    # band still finds 5 deg within 0.03 deg (raw maxima would be off by up to 0.05 deg).
    rec, _ = _sine_zigzag(quantum=0.1, period=150.0, dt=0.135)
    np.testing.assert_allclose(zigzag_metrics(rec).overshoots_deg, [5.0] * 5, atol=0.03)


def test_rudder_execute_time_from_an_offset_ramp():
    # Rudder trimmed at -0.82 deg (as in the MARIN files), ordered to +20 deg at 2.32 deg/s at
    # t = 7.3 s: the 10 %/50 % extrapolation recovers the start within 1e-9 s.
    t = np.arange(0.0, 30.0, 0.1)
    delta = np.radians(-0.82 + np.clip((t - 7.3) * 2.32, 0.0, 20.0))
    rec = _record(t, np.zeros_like(t), 2 * t, np.zeros_like(t), delta, "zigzag -20 -20")
    assert rudder_execute_time(rec) == pytest.approx(7.3, abs=1e-9)
    with pytest.raises(RecordError, match=r"never moves 10 deg to port; expected a rudder execute of 20 deg"):
        rudder_execute_time(rec, sign=-1.0)


def _circle(radius=50.0, speed=2.0, t0=10.0, turns=2.5, side=1.0, pull_out_after=None, dt=0.1, quantum=None):
    """Straight north at ``speed`` until t0, then a circle of ``radius`` to starboard (side > 0)."""
    w = speed / radius
    t_end = t0 + turns * 2 * math.pi / w
    t = np.arange(0.0, t_end + 60.0, dt)
    theta = np.clip(w * (t - t0), 0.0, None)
    if pull_out_after is not None:
        theta = np.minimum(theta, pull_out_after)
    x = speed * np.minimum(t, t0) + radius * np.sin(theta)
    y = side * radius * (1 - np.cos(theta))
    if pull_out_after is not None:
        beyond = np.clip(t - (t0 + pull_out_after / w), 0.0, None)
        x = x + speed * beyond * np.cos(theta)
        y = y + side * speed * beyond * np.sin(theta)
    if quantum:
        x, y = np.round(x / quantum) * quantum, np.round(y / quantum) * quantum
    delta = side * np.radians(np.clip((t - t0) * 5.0, 0.0, 35.0))
    if pull_out_after is not None:
        delta = np.where(t > t0 + pull_out_after / w, 0.0, delta)
    name = "turning -35" if side > 0 else "turning 35"
    psi = side * theta
    return _record(t, psi, x, y, delta, name, lpp=25.0, r=np.gradient(psi, t)), w


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["starboard", "port"])
def test_turning_of_a_circle_of_known_radius(side):
    rec, w = _circle(side=side)
    tm = turning_metrics(rec)
    # Circle of radius 50 m entered at once: advance = transfer = R, tactical = steady = 2R; with
    # Lpp 25 m that is 2 L and 4 L. Exact up to the fits' round-off and the quadratic following a
    # sine over +-3 % of T90 (relative error < 1e-4).
    assert tm.advance_m == pytest.approx(50.0, rel=1e-4)
    assert tm.transfer_m == pytest.approx(50.0, rel=1e-4)
    assert tm.tactical_diameter_m == pytest.approx(100.0, rel=1e-4)
    assert tm.steady_diameter_m == pytest.approx(100.0, rel=1e-9)
    assert (tm.advance_L, tm.tactical_diameter_L) == pytest.approx((2.0, 4.0), rel=1e-4)
    # Heading linear in time: T90, T180, T360 exact (the rudder execute, t0 = 10 s, is exact too).
    assert tm.execute_time_s == pytest.approx(10.0, abs=1e-9)
    assert (tm.T90_s, tm.T180_s, tm.T360_s) == pytest.approx(
        (0.5 * math.pi / w, math.pi / w, 2 * math.pi / w), rel=1e-9)


def test_turning_steady_diameter_before_a_pull_out_and_quantised():
    # 2.2 turns, then rudder amidships and a straight run: the steady circle comes from the last
    # full turn before the pull-out; positions printed to 1 m shift the fitted diameter by far
    # less than 0.1 m (the fit averages ~1800 points).
    rec, _ = _circle(pull_out_after=2.2 * 2 * math.pi, quantum=1.0)
    tm = turning_metrics(rec)
    assert tm.steady_diameter_m == pytest.approx(100.0, abs=0.1)
    # Quantised positions: advance and tactical diameter within 0.5 m (half the print step).
    assert tm.advance_m == pytest.approx(50.0, abs=0.5)
    assert tm.tactical_diameter_m == pytest.approx(100.0, abs=0.5)


def test_turning_short_record_gives_none():
    # Only 120 deg of turn: T180, T360, tactical and steady diameter do not apply.
    rec, w = _circle(turns=120 / 360)
    rec = rec.window(None, 10.0 + (120 / 180) * math.pi / w)
    tm = turning_metrics(rec)
    assert tm.T90_s == pytest.approx(0.5 * math.pi / w, rel=1e-9)
    assert (tm.T180_s, tm.T360_s, tm.tactical_diameter_L, tm.steady_diameter_L) == (None, None, None, None)


def test_metrics_refuse_the_wrong_maneuver():
    rec, _ = _circle()
    with pytest.raises(RecordError, match=r"maneuver is 'turning -35'; expected a zigzag"):
        zigzag_metrics(rec)
    zz, _ = _sine_zigzag()
    with pytest.raises(RecordError, match=r"maneuver is 'zigzag -10 -10'; expected a turning circle"):
        turning_metrics(zz)


# ------------------------------------------------------------------------------------ IMO bands
def _zz(first, second, amplitude=10.0):
    return ZigzagMetrics(overshoots_deg=[first, second], initial_turning_time_s=1.0, time_to_check_yaw_s=[1.0, 1.0],
                         execute_times_s=[0.0, 1.0, 2.0], delta0_deg=amplitude, psi_sw_deg=amplitude)


@pytest.mark.parametrize("l_over_v, limits", [(5.0, (10.0, 25.0)), (18.6, (14.3, 31.45)), (29.9, (19.95, 39.925)),
                                              (30.0, (20.0, 40.0)), (45.0, (20.0, 40.0))])
def test_imo_10_10_bands(l_over_v, limits):
    # MSC.137(76): 10 deg / 25 deg below L/V 10 s, 5 + 0.5 L/V and 17.5 + 0.75 L/V up to 30 s, then
    # 20 / 40 deg. SPEC.md: the KCS (L/V 18.6 s) has 14.3 / 31.5 deg.
    imo = imo_check(_zz(12.0, 30.0), lpp=l_over_v * 10.0, speed=10.0)
    assert imo["first_overshoot"].limit == pytest.approx(limits[0], abs=1e-9)
    assert imo["second_overshoot"].limit == pytest.approx(limits[1], abs=1e-9)
    assert imo["first_overshoot"].passed == (12.0 <= limits[0])
    assert imo["second_overshoot"].passed == (30.0 <= limits[1])


def test_imo_uses_full_scale_l_over_v():
    # The KCS model (Lpp 6.0702 m, 2.006 m/s, 1:37.89) has the ship's L/V of 18.6 s.
    assert full_scale_l_over_v(6.0702, 2.006, 37.89) == pytest.approx(18.63, abs=0.01)
    imo = imo_check(_zz(12.0, 30.0), lpp=6.0702, speed=2.006, scale=37.89)
    assert imo["first_overshoot"].limit == pytest.approx(5 + 0.5 * 18.626, abs=0.01)


@pytest.mark.parametrize(
    "kwargs, said",
    [
        ({"lpp": 6.0702, "speed": 0.0}, r"imo_check: speed must be a positive approach speed in m/s, got 0.0"),
        ({"lpp": 6.0702, "speed": float("nan")}, r"speed must be a positive approach speed in m/s, got nan"),
        ({"lpp": 6.0702, "speed": -2.006}, r"speed must be a positive approach speed in m/s, got -2.006"),
        ({"lpp": 0.0, "speed": 2.006}, r"imo_check: lpp must be a positive length in m, got 0.0"),
        ({"lpp": -6.0702, "speed": 2.006}, r"lpp must be a positive length in m, got -6.0702"),
        ({"lpp": 6.0702, "speed": 2.006, "scale": 0.0}, r"scale must be a positive scale ratio \(1 = full scale\)"),
    ],
    ids=["speed-zero", "speed-nan", "speed-negative", "lpp-zero", "lpp-negative", "scale-zero"],
)
def test_imo_refuses_nonsense_speed_and_length(kwargs, said):
    # Without the check a negative L/V took the < 10 s band and NaN the > 30 s band.
    with pytest.raises(ValueError, match=said):
        imo_check(_zz(12.0, 30.0), **kwargs)
    # Given for a 20/20 zigzag, where L/V is not needed, they are refused too.
    with pytest.raises(ValueError, match=said):
        imo_check(_zz(26.0, 10.0, amplitude=20.0), **kwargs)


def test_imo_refuses_a_10_10_record_at_rest():
    # The approach speed of a record comes from its u and v: at rest there is no L/V to band by.
    rec, _ = _sine_zigzag()
    with pytest.raises(ValueError, match=r"the record's approach speed is 0.0 m/s; expected a positive speed"):
        imo_check(rec.with_channels(u=np.zeros(len(rec))))


def test_imo_20_20_and_turning():
    imo = imo_check(_zz(26.0, 10.0, amplitude=20.0))
    assert set(imo) == {"first_overshoot"}
    assert (imo["first_overshoot"].limit, imo["first_overshoot"].passed) == (25.0, False)
    tm = TurningMetrics(*(None,) * 4, 4.4, 2.0, 5.1, 4.0, 100.0, 200.0, 400.0)
    turn = imo_check(tm)
    assert (turn["advance"].limit, turn["advance"].passed) == (4.5, True)
    assert (turn["tactical_diameter"].limit, turn["tactical_diameter"].passed) == (5.0, False)


def test_imo_of_real_records(simman_dir):
    # MARIN 10/10 at full scale: L/V = 320 / 8.06 = 39.7 s, limits 20 / 40 deg; 8.1 / 22.0 pass.
    imo = imo_check(read_record(simman_dir / "marin" / "MARIN_FREE_KVLCC2_zz_-10_m.dat"))
    assert (imo["first_overshoot"].limit, imo["second_overshoot"].limit) == (20.0, 40.0)
    assert imo["first_overshoot"].passed and imo["second_overshoot"].passed
    # HSVA 10/10 at model scale: its L/V (5.9 s) is that of the ship (40.2 s) once Froude-scaled.
    imo = imo_check(read_record(simman_dir / "hsva" / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"))
    assert imo["first_overshoot"].limit == 20.0


# ------------------------------------------------------------------------------------ summaries
KEYS = {"file", "ship", "maneuver", "maneuver_name", "scale", "overshoots_deg", "initial_turning_time_s", "time_to_check_yaw_s",
        "advance_L", "transfer_L", "tactical_diameter_L", "steady_diameter_L", "T90_s", "T180_s", "T360_s", "imo"}


def test_maneuver_metrics_keys_and_nulls():
    zz, _ = _sine_zigzag()
    out = maneuver_metrics(zz)
    assert set(out) == KEYS
    assert out["maneuver"] == "zigzag" and out["scale"] == 1.0 and out["file"] == "synthetic"
    assert [out[k] for k in ("advance_L", "T90_s", "steady_diameter_L")] == [None, None, None]
    np.testing.assert_allclose(out["overshoots_deg"], [5.0] * 5, atol=0.005)
    # L/V = 100 m / 2 m/s = 50 s: 10/10 limits 20 / 40 deg, both met by 5 deg.
    assert out["imo"]["L_over_V_s"] == pytest.approx(50.0)
    assert out["imo"]["criteria"]["first_overshoot"] == {"value": out["overshoots_deg"][0], "limit": 20.0,
                                                          "unit": "deg", "passed": True}
    assert out["imo"]["passed"] is True
    circle, _ = _circle()
    out = maneuver_metrics(circle)
    assert set(out) == KEYS and out["maneuver"] == "turning"
    assert out["overshoots_deg"] is None and out["time_to_check_yaw_s"] is None
    assert out["advance_L"] == pytest.approx(2.0, rel=1e-4)


# ------------------------------------------------------------------------------- channel errors
def _line_record(t, offset=0.0):
    return _record(t, 0.01 * t, 2 * t, 0.1 * t, np.zeros_like(t), "other", u=2.0 + 0.1 * t + offset, r=np.full(t.size, 0.01))


def test_channel_errors_known_offset_and_interpolation():
    measured = _line_record(np.arange(0.0, 10.0, 0.5))
    # Predicted on a finer, longer grid, u offset by 0.03 m/s; linear channels interpolate exactly.
    predicted = _line_record(np.arange(-1.0, 12.0, 0.1), offset=0.03)
    err = channel_errors(measured, predicted)
    assert err["n_samples"] == 20
    assert err["mse"]["u"] == pytest.approx(0.03**2, rel=1e-9)
    assert err["rmse"]["u"] == pytest.approx(0.03, rel=1e-9)
    for c in ("v", "r", "psi"):
        assert err["rmse"][c] == pytest.approx(0.0, abs=1e-12)
    # Only the overlap counts: predicted over 5..20 s meets 10 of the measured samples.
    late = _line_record(np.arange(5.0, 20.0, 0.25))
    assert channel_errors(measured, late, channels=("x",))["n_samples"] == 10


def test_channel_errors_refuse_disjoint_records_and_unknown_channels():
    a = _line_record(np.arange(0.0, 10.0, 0.5))
    b = _line_record(np.arange(20.0, 30.0, 0.5))
    with pytest.raises(RecordError, match="do not overlap in time"):
        channel_errors(a, b)
    with pytest.raises(RecordError, match=r"unknown channel\(s\) \['speed'\]"):
        channel_errors(a, a, channels=("speed",))
    # a full-scale record against a model-scale prediction (or another ship) is refused, not
    # compared number for number
    full = a.froude_scaled(1.0) if a.meta.scale != 1.0 else replace(a, meta=replace(a.meta, scale=45.714))
    with pytest.raises(RecordError, match="expected the same ship at the same scale"):
        channel_errors(full, a)
    with pytest.raises(RecordError, match="expected the same ship at the same scale"):
        channel_errors(a, replace(a, meta=replace(a.meta, ship="KCS" if a.meta.ship != "KCS" else "KVLCC2")))


def test_zigzag_with_heading_noise_and_an_approach():
    # 50 s of straight approach, then the 15-deg heading sine, with 0.1 deg of white noise on
    # the heading (the virtual tank's sensor level). The initial heading comes from a line over
    # the approach (250 samples) and each peak from ~115 samples in its top band, so the
    # overshoots stay within 0.06 deg of 5 deg (3 standard errors of ~0.02 deg), where single
    # samples would scatter by 0.1-0.2 deg.
    rec, _ = _sine_zigzag(t0=50.0)
    rng = np.random.default_rng(7)
    noisy = rec.with_channels(psi=rec.psi + np.radians(0.1) * rng.standard_normal(len(rec)))
    zz = zigzag_metrics(noisy)
    np.testing.assert_allclose(zz.overshoots_deg, [5.0] * 5, atol=0.06)
    assert zz.execute_times_s[0] == pytest.approx(50.0, abs=1e-9)
