"""The virtual tank against SPEC.md section 3 and against independent checks of its equations."""
import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from shipid.cli import main as shipid_main
from shipid.errors import RecordError
from shipid.evaluation.metrics import imo_check
from shipid.evaluation.turning import turning_metrics
from shipid.evaluation.zigzag import zigzag_metrics
from shipid.rudder import Constant, PseudoRandom, Replay, Turning, Zigzag
from shipid.records.record import Record
from shipid.tank import (KCS, SHIPS, SensorNoise, default_duration, estimate_noise, get_ship, run_maneuver,
                         self_propulsion_n, simulate)
from shipid.tank.mmg import forces, make_derivative, mass_matrix
from shipid.tank.vessel import Vessel

# SPEC.md section 3 gives the independent implementation's numbers rounded to 0.01 L and
# 0.1 deg; it differs from this one in details the SPEC does not fix (the KCS displacement from
# Cb L B d or from the model's 0.9565 m^3, how metrics interpolate between samples). Agreement
# within 0.05 L and 0.3 deg is five and three times that rounding, and well inside the 0.1 L and
# 1 deg the brief allows.
TOL_L = 0.05
TOL_DEG = 0.3


@pytest.fixture(scope="module")
def kvlcc2_turn():
    return run_maneuver("kvlcc2", "turning -35")


@pytest.fixture(scope="module")
def kcs_records():
    names = ["turning -35", "turning 35", "zigzag -10 -10", "zigzag 10 10", "zigzag -20 -20",
             "zigzag 20 20"]
    return {name: run_maneuver("kcs", name) for name in names}


# ------------------------------------------------------------------------------ ship data
def test_kcs_froude_scaling_to_simman_2020_model():
    p = SHIPS["kcs"]
    # SIMMAN 2020 model: Lpp 6.0702 m, 2.006 m/s, Fn 0.26; the SPEC prints 4 and 3 decimals.
    assert p.lpp == pytest.approx(6.0702, abs=5e-5)
    assert p.u0 == pytest.approx(2.006, abs=5e-4)
    assert p.froude_number == pytest.approx(0.26, abs=1e-12)  # fixed by construction
    # 2.32 deg/s full scale is 14.28 deg/s at the model (SPEC, 2 decimals).
    assert math.degrees(p.rudder_rate) == pytest.approx(14.28, abs=5e-3)
    # A_R = L d / 54.86 and f_alpha = 6.13 * 2.164 / (2.164 + 2.25) (hand values, 4 digits).
    full = KCS().to_mmg(1.0)
    assert full.a_r == pytest.approx(45.28, abs=5e-3)
    assert full.f_alpha == pytest.approx(3.0053, abs=5e-5)
    # beta-r' -> v'-r': odd powers of beta flip sign, added masses come out of X_vr and Y_r.
    assert (full.y_v, full.n_v, full.y_vvv, full.y_vrr) == (-0.2252, -0.1111, -1.7179, -0.8341)
    assert full.x_vr == pytest.approx(0.1084 - 0.1552, abs=1e-15)
    assert full.y_r == pytest.approx(0.0398 + 0.00627, abs=1e-15)


def test_kvlcc2_self_propulsion_n():
    n = self_propulsion_n("kvlcc2")
    assert 11.8 <= n <= 11.9  # issue 2's required range
    assert n == pytest.approx(11.85, abs=0.005)  # SPEC: 11.85 rps (2 decimals)


def test_kcs_balances_at_fn_026():
    # Full scale: SPEC says 115.5 rpm balances at 12.35 m/s (both rounded: 0.05 rpm, 0.005 m/s).
    full = KCS().to_mmg(1.0)
    assert full.u0 == pytest.approx(12.35, abs=0.005)
    n_full = self_propulsion_n(full)
    assert n_full * 60 == pytest.approx(115.5, abs=0.1)  # 0.1 rpm: the 0.005 m/s speed rounding
    # Model scale 1:37.89 at 2.006 m/s: Froude similarity gives n * sqrt(lambda); K_T and R'_0
    # are the same numbers at both scales, so this holds to the root finder's tolerance.
    n_model = self_propulsion_n("kcs")
    assert n_model == pytest.approx(n_full * math.sqrt(37.89), rel=1e-10)
    # Balance: X_H + X_P = 0 at the model's point, to 1e-9 of the resistance.
    f = forces(SHIPS["kcs"], SHIPS["kcs"].u0, 0.0, 0.0, 0.0, n_model)
    assert abs(f.hull[0] + f.propeller) < 1e-9 * abs(f.hull[0])


def test_forces_known_answer_kvlcc2_straight_running():
    p = SHIPS["kvlcc2"]
    f = forces(p, 1.179, 0.0, 0.0, 0.0, 11.85)
    # Hand calculation with the Y&Y 2015 formulas: J = 1.179 * 0.6 / (11.85 * 0.216),
    # K_T = 0.2931 - 0.2753 J - 0.1385 J^2, X_P = 0.78 rho n^2 D^4 K_T, X_H = -0.022 q L d U^2.
    J = 1.179 * 0.6 / (11.85 * 0.216)
    kt = 0.2931 - 0.2753 * J - 0.1385 * J * J
    assert f.advance_ratio == pytest.approx(J, rel=1e-14)
    assert f.propeller == pytest.approx(0.78 * 1000 * 11.85**2 * 0.216**4 * kt, rel=1e-13)
    assert f.hull == pytest.approx((-0.022 * 0.5 * 1000 * 7 * 0.46 * 1.179**2, 0.0, 0.0), rel=1e-13)
    assert f.rudder == (0.0, 0.0, 0.0)  # no incidence at zero rudder in straight running


def test_rudder_to_starboard_turns_to_starboard():
    p = SHIPS["kvlcc2"]
    f = forces(p, 1.179, 0.0, 0.0, math.radians(10), 11.85)
    # MMG sign: positive rudder gives a force to port (Y_R < 0) and a yaw moment to starboard.
    assert f.rudder[1] < 0 < f.rudder[2]
    # N_R / Y_R = (x_R + a_H x_H) L / (1 + a_H): the lever of the rudder and hull-interaction forces.
    assert f.rudder[2] == pytest.approx((p.x_r + p.a_h * p.x_h) * p.lpp * f.rudder[1] / (1 + p.a_h), rel=1e-14)


@pytest.mark.parametrize("ship", ["kvlcc2", "kcs"])
def test_lean_derivative_equals_reference_forces(ship):
    """The integrator's folded-constant function gives the same accelerations as forces()."""
    p = SHIPS[ship]
    n = self_propulsion_n(p)
    f = make_derivative(p, n)
    m_u, m_v, m_xg, i_z = mass_matrix(p)
    rng = np.random.default_rng(1)
    for _ in range(50):
        u = p.u0 * rng.uniform(0.3, 1.2)
        v = p.u0 * rng.uniform(-0.3, 0.3)
        r = p.u0 / p.lpp * rng.uniform(-0.8, 0.8)
        delta = rng.uniform(-0.6, 0.6)
        psi = rng.uniform(-3, 3)
        X, Y, N = forces(p, u, v, r, delta, n).total
        # Y&Y 2015 Eq. 4 solved with numpy (an independent route to the same accelerations).
        A = np.array([[m_u, 0, 0], [0, m_v, m_xg], [0, m_xg, i_z]])
        b = np.array([X + m_v * v * r + m_xg * r * r, Y - m_u * u * r, N - m_xg * u * r])
        expected = np.linalg.solve(A, b)
        got = f(u, v, r, psi, delta)
        # Same formulas in another order: agreement to 1e-12 of the acceleration scale U^2/L.
        scale = p.u0**2 / p.lpp
        assert np.allclose(got[:2], expected[:2], rtol=0, atol=1e-12 * scale)
        assert got[2] == pytest.approx(expected[2], abs=1e-12 * scale / p.lpp)
        assert got[3:] == pytest.approx((r, u * math.cos(psi) - v * math.sin(psi),
                                         u * math.sin(psi) + v * math.cos(psi)), abs=1e-15)


# ------------------------------------------------------------------------------ KVLCC2
def test_kvlcc2_turning_circle(kvlcc2_turn):
    tm = turning_metrics(kvlcc2_turn)
    assert 3.0 <= tm.advance_L <= 3.2  # issue 2's required ranges
    assert 3.0 <= tm.tactical_diameter_L <= 3.3
    assert tm.advance_L == pytest.approx(3.07, abs=TOL_L)  # SPEC's independent values
    assert tm.transfer_L == pytest.approx(1.33, abs=TOL_L)
    assert tm.tactical_diameter_L == pytest.approx(3.12, abs=TOL_L)
    # SPEC gives 2.3 to one decimal; the fitted steady circle depends on the window: 0.1 L.
    assert tm.steady_diameter_L == pytest.approx(2.3, abs=0.1)
    assert tm.T360_s is not None  # the default duration passes 360 deg


@pytest.mark.parametrize("name, expected", [("zigzag -10 -10", (5.0, 13.6)),
                                            ("zigzag -20 -20", (10.5, 15.7))])
def test_kvlcc2_zigzag_overshoots(name, expected):
    zz = zigzag_metrics(run_maneuver("kvlcc2", name))
    assert len(zz.overshoots_deg) >= 3  # the default duration holds 3+ overshoots
    assert zz.overshoots_deg[:2] == pytest.approx(expected, abs=TOL_DEG)


# ------------------------------------------------------------------------------ KCS
@pytest.mark.parametrize("name, advance, transfer, tactical", [
    ("turning -35", 3.35, 1.57, 3.58),   # starboard
    ("turning 35", 3.24, 1.47, 3.35),    # port
])
def test_kcs_turning_circle_matches_spec(kcs_records, name, advance, transfer, tactical):
    tm = turning_metrics(kcs_records[name])
    assert tm.advance_L == pytest.approx(advance, abs=TOL_L)
    assert tm.transfer_L == pytest.approx(transfer, abs=TOL_L)
    assert tm.tactical_diameter_L == pytest.approx(tactical, abs=TOL_L)


@pytest.mark.parametrize("name, expected", [
    ("zigzag -10 -10", (6.2, 12.4)), ("zigzag 10 10", (7.9, 9.4)),
    ("zigzag -20 -20", (14.0, 16.4)), ("zigzag 20 20", (16.2, 14.1)),
])
def test_kcs_zigzag_matches_spec(kcs_records, name, expected):
    zz = zigzag_metrics(kcs_records[name])
    assert len(zz.overshoots_deg) >= 3
    assert zz.overshoots_deg[:2] == pytest.approx(expected, abs=TOL_DEG)


def test_kcs_is_imo_compliant(kcs_records):
    # IMO criteria are for the ship: judge the full-scale record (L/V = 18.6 s, SPEC).
    checks = {}
    for name, rec in kcs_records.items():
        full = rec.froude_scaled(1.0)
        assert full.meta.lpp / full.speed[0] == pytest.approx(18.6, abs=0.05)  # SPEC, 1 decimal
        checks[name] = imo_check(full)
    for name in ("zigzag -10 -10", "zigzag 10 10"):
        assert checks[name]["first_overshoot"].limit == pytest.approx(14.3, abs=0.05)
        assert checks[name]["second_overshoot"].limit == pytest.approx(31.5, abs=0.05)
    assert checks["zigzag -20 -20"]["first_overshoot"].limit == 25.0
    assert checks["turning -35"]["advance"].limit == 4.5
    failed = [(n, c.name, c.value, c.limit) for n, cs in checks.items() for c in cs.values() if not c.passed]
    assert failed == []
    assert sum(len(cs) for cs in checks.values()) == 2 * 2 + 2 * 2 + 2 * 1


def test_kcs_model_and_full_scale_give_the_same_maneuver():
    """Froude similarity: simulating at 1:1 with the scaled step reproduces the model record."""
    k = math.sqrt(37.89)
    model = run_maneuver("kcs", "zigzag -10 -10", duration_s=30.0)
    full = simulate(KCS().to_mmg(1.0), Zigzag(math.radians(10), math.radians(10)), 30.0 * k,
                    dt=0.01 * k, output_dt=0.1 * k)
    back = full.froude_scaled(37.89)
    # Every non-dimensional quantity is the same; only round-off of the scaled numbers differs.
    for c in ("u", "v", "x", "y"):
        assert np.allclose(getattr(back, c), getattr(model, c), rtol=0, atol=1e-9 * model.meta.lpp)
    assert np.allclose(back.psi, model.psi, rtol=0, atol=1e-9)
    assert np.allclose(back.delta, model.delta, rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------ equations
@pytest.mark.parametrize("ship", ["kvlcc2", "kcs"])
def test_straight_run_holds_speed(ship):
    p = SHIPS[ship]
    rec = simulate(ship, Constant(0.0), 100.0)
    # At the self-propulsion root (xtol 1e-12 1/s) the surge acceleration is ~1e-13 m/s^2:
    # over 100 s the speed may drift by 1e-9 of U0 at most; sway, yaw and heading stay zero.
    assert np.max(np.abs(rec.u - p.u0)) < 1e-9 * p.u0
    assert np.max(np.abs(rec.v)) == 0 and np.max(np.abs(rec.r)) == 0 and np.max(np.abs(rec.psi)) == 0
    assert rec.x[-1] == pytest.approx(100.0 * p.u0, rel=1e-9)


@pytest.mark.parametrize("ship", ["kvlcc2", "kcs"])
def test_speed_returns_to_self_propulsion(ship):
    """Off the balance point the surge equation pulls the speed back (a stable equilibrium)."""
    p = SHIPS[ship]
    n = self_propulsion_n(p)
    rec = simulate(ship, Constant(0.0), 40 * p.lpp / p.u0, state0=(1.1 * p.u0, 0, 0, 0, 0, 0), n=n)
    # After 40 ship lengths the 10 % excess speed has decayed below 1 %.
    assert abs(rec.u[-1] - p.u0) < 0.01 * p.u0
    assert np.all(np.diff(rec.u) < 0)


@pytest.mark.parametrize("ship", ["kvlcc2", "kcs"])
@pytest.mark.parametrize("maneuver", ["zigzag", "turning"])
def test_port_and_starboard_mirror(ship, maneuver):
    """With the asymmetric coefficients made symmetric, port and starboard are mirror images.

    The published sets are deliberately asymmetric (gamma_R and C_2 differ by the sign of the
    drift at rudder and propeller); with one value for both signs the equations are odd in
    (v, r, psi, y, delta) and even in (u, x), which the integrated maneuvers show to round-off.
    """
    p = SHIPS[ship]
    sym = replace(p, gamma_r_neg=p.gamma_r_pos, c2_neg=p.c2_pos)
    if maneuver == "zigzag":
        a = Zigzag(math.radians(20), math.radians(20), starboard_first=True)
        b = Zigzag(math.radians(20), math.radians(20), starboard_first=False)
    else:
        a, b = Turning(math.radians(35)), Turning(math.radians(-35))
    duration = 25 * p.lpp / p.u0
    ra = simulate(sym, a, duration)
    rb = simulate(sym, b, duration)
    assert np.max(np.abs(ra.r)) > 0.1 * p.u0 / p.lpp  # a real maneuver, not a straight run
    for c in ("u", "x"):
        assert np.allclose(getattr(ra, c), getattr(rb, c), rtol=1e-13, atol=0)
    for c in ("v", "r", "psi", "y", "delta"):
        scale = np.max(np.abs(getattr(ra, c)))
        assert np.allclose(getattr(ra, c), -getattr(rb, c), rtol=0, atol=1e-12 * scale)
    # The published (asymmetric) KCS set turns wider to starboard, as SPEC's numbers say.
    if ship == "kcs" and maneuver == "turning":
        wide = turning_metrics(simulate(p, Turning(math.radians(35)), duration))
        tight = turning_metrics(simulate(p, Turning(math.radians(-35)), duration))
        assert wide.tactical_diameter_L > tight.tactical_diameter_L + 0.1


# ------------------------------------------------------------------------------ records
def test_record_metadata_and_csv_round_trip(tmp_path):
    rec = run_maneuver("kcs", "zigzag 20 20", duration_s=5.0, noise=True, seed=7)
    meta = rec.meta
    assert (meta.ship, meta.scale, meta.source, meta.maneuver, meta.rudder_convention) == (
        "KCS", 37.89, "virtual tank (MMG)", "zigzag 20 20", "mmg")
    assert meta.lpp == SHIPS["kcs"].lpp
    assert meta.extra["n_rps"] == self_propulsion_n("kcs")
    assert meta.extra["seed"] == 7 and meta.extra["noise"]["tau_s"] == SensorNoise().tau_s
    assert np.all(rec.n == meta.extra["n_rps"])
    assert len(rec) == 51 and rec.t[-1] == pytest.approx(5.0, abs=1e-12)  # 0.1 s sampling
    back = Record.from_csv(rec.to_csv(tmp_path / "rec.csv"))
    assert back.equals(rec)


def test_default_durations_cover_the_metrics():
    # T360 of the KCS 35 deg turn is 18.8 L/U0 here; the default leaves 25 % more.
    p = SHIPS["kcs"]
    assert default_duration("kcs", "turning -35") == pytest.approx(1.25 * (16 + 120 / 35) * p.lpp / p.u0)
    assert default_duration("kcs", "turning -35") > 1.2 * 18.8 * p.lpp / p.u0


# ------------------------------------------------------------------------------ noise
def test_noise_is_seeded():
    a = run_maneuver("kvlcc2", "zigzag -10 -10", duration_s=20.0, noise=True, seed=1)
    b = run_maneuver("kvlcc2", "zigzag -10 -10", duration_s=20.0, noise=True, seed=1)
    c = run_maneuver("kvlcc2", "zigzag -10 -10", duration_s=20.0, noise=True, seed=2)
    assert a.equals(b)
    for ch in ("u", "v", "r", "psi", "x", "y", "delta"):
        assert not np.array_equal(getattr(a, ch), getattr(c, ch))
    assert np.array_equal(a.n, c.n)  # the revolutions are set, not measured


@pytest.mark.parametrize("tau", [0.0, 0.5])
def test_noise_standard_deviation_as_configured(tau):
    noise = SensorNoise(u=0.004, v=0.002, r=0.001, psi=0.003, x=0.02, y=0.05, delta=0.002, tau_s=tau)
    clean = simulate("kcs", Turning(math.radians(20)), 400.0, output_dt=0.1)
    noisy = simulate("kcs", Turning(math.radians(20)), 400.0, output_dt=0.1, noise=noise, seed=11)
    a = math.exp(-0.1 / tau) if tau else 0.0
    n = len(clean)
    # Sampling error of a std estimate from an AR(1) sequence: sd/sigma ~ sqrt((1 + a^2) /
    # (2 n (1 - a^2))) (0.8 % white, 2 % at tau 0.5 s); 4 of those bound each channel.
    rel = 4 * math.sqrt((1 + a * a) / (2 * n * (1 - a * a)))
    for ch in ("u", "v", "r", "psi", "x", "y", "delta"):
        e = getattr(noisy, ch) - getattr(clean, ch)
        sigma = getattr(noise, ch)
        assert np.std(e) == pytest.approx(sigma, rel=rel), ch
        assert abs(np.mean(e)) < 5 * sigma * math.sqrt((1 + a) / ((1 - a) * n)), ch
        # Lag-1 autocorrelation is exp(-h / tau) (standard error ~ 1/sqrt(n); 4 of those).
        rho1 = np.corrcoef(e[:-1], e[1:])[0, 1]
        assert rho1 == pytest.approx(a, abs=4 / math.sqrt(n)), ch


# ------------------------------------------------------------------------------ CLI
def test_cli_tank_writes_the_named_maneuver(tmp_path, capsys):
    out = tmp_path / "rec.csv"
    status = shipid_main(["tank", "--ship", "kcs", "--maneuver", "zigzag", "20", "20", "-o", str(out),
                          "--duration", "12", "--dt", "0.02", "--noise", "--seed", "4"])
    assert status == 0
    rec = Record.from_csv(out)
    assert rec.meta.maneuver == "zigzag 20 20" and rec.meta.extra["seed"] == 4
    assert rec.meta.extra["dt_s"] == 0.02
    assert rec.t[-1] == pytest.approx(12.0, abs=1e-9)
    # SIMMAN "20 20" starts to port: the rudder goes negative (MMG) at 14.28 deg/s first.
    clean = run_maneuver("kcs", "zigzag 20 20", duration_s=12.0, dt=0.02)
    assert clean.delta[10] == pytest.approx(-math.radians(14.28), abs=1e-3)
    expected = run_maneuver("kcs", "zigzag 20 20", duration_s=12.0, dt=0.02, noise=True, seed=4)
    assert rec.equals(expected.with_channels(name=rec.name))
    assert str(out) in capsys.readouterr().out


def test_cli_tank_rejects_bad_maneuver(tmp_path, capsys):
    status = shipid_main(["tank", "--ship", "kcs", "--maneuver", "zigzag", "20", "-20", "-o",
                          str(tmp_path / "x.csv")])
    assert status == 2
    assert "share their sign" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_bad_arguments_say_what_was_expected():
    with pytest.raises(ValueError, match=r"unknown ship 'kvlcc1'; expected one of \['kcs', 'kvlcc2'\]"):
        simulate("kvlcc1", Constant(0.0), 10.0)
    with pytest.raises(ValueError, match="output_dt must be a whole multiple of dt"):
        simulate("kcs", Constant(0.0), 10.0, dt=0.01, output_dt=0.015)
    with pytest.raises(ValueError, match=r"state0 must be 6 finite numbers"):
        simulate("kcs", Constant(0.0), 10.0, state0=(2.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="SensorNoise.u must be a non-negative number"):
        SensorNoise(u=-1.0)


def test_revolutions_in_rpm_are_refused():
    # The KVLCC2 model's self-propulsion n is 11.85 1/s (test_kvlcc2_self_propulsion_n): the
    # tank accepts 0.2-3 times it, 2.37-35.6 1/s. 614 is HSVA's 10.23 1/s in rpm.
    rpm = (r"KVLCC2: propeller revolutions n = 614; expected n in 1/s \(revolutions per second\), within "
           r"0.2-3 times the self-propulsion n of 11.85 1/s at u = 1.179 m/s, i.e. 2.37-35.6 1/s; "
           r"614 looks like rpm \(614 / 60 = 10.23 1/s\)")
    with pytest.raises(ValueError, match=rpm):
        simulate("kvlcc2", Constant(0.0), 1.0, n=614.0)
    with pytest.raises(ValueError, match=rpm):
        run_maneuver("kvlcc2", "zigzag 20 20", 1.0, n=614.0)
    with pytest.raises(ValueError, match=rpm):
        Vessel("kvlcc2", n=614.0)
    # The ship's full-scale n (1.75 1/s = 11.85 / sqrt(45.714)) given to the model is refused too.
    with pytest.raises(ValueError, match=r"1.75 looks like the full-scale n of a ship simulated at model scale"):
        simulate("kvlcc2", Constant(0.0), 1.0, n=1.75)
    with pytest.raises(ValueError, match=r"n = 100; expected n in 1/s .* i.e. 2.37-35.6 1/s$"):
        simulate("kvlcc2", Constant(0.0), 1.0, n=100.0)
    with pytest.raises(ValueError, match=r"must be positive and finite, in 1/s \(revolutions per second\), got nan"):
        simulate("kvlcc2", Constant(0.0), 1.0, n=float("nan"))
    # HSVA's measured 10.23 1/s runs, and is what the record says it ran at.
    rec = run_maneuver("kvlcc2", "straight", 0.5, n=10.23)
    assert rec.meta.extra["n_rps"] == 10.23 and np.all(rec.n == 10.23)
    assert Vessel("kvlcc2", n=10.23).n == 10.23
    # A slow start is judged at its own speed: the n the tank picks for it (found by a review) runs.
    slow = 0.15 * get_ship("kvlcc2").u0
    n_slow = run_maneuver("kvlcc2", "straight", 0.5, state0=(slow, 0, 0, 0, 0, 0)).meta.extra["n_rps"]
    assert n_slow < 0.2 * 11.85
    rec = run_maneuver("kvlcc2", "straight", 0.5, state0=(slow, 0, 0, 0, 0, 0), n=n_slow)
    assert rec.meta.extra["n_rps"] == n_slow
    assert Vessel("kvlcc2", u0=slow, n=n_slow).n == n_slow


def test_rudder_beyond_the_ship_limit_is_refused(tmp_path, capsys):
    # Both ships' steering gear stops at 35 deg: "turning 90" would be sailed at 35 deg.
    limit = r"KCS: maneuver 'turning 90' orders 90 deg of rudder; expected at most the ship's rudder limit of 35 deg"
    with pytest.raises(ValueError, match=limit):
        run_maneuver("kcs", "turning 90", 1.0)
    with pytest.raises(ValueError, match=r"'zigzag -40 -20' orders 40 deg of rudder; expected at most .* 35 deg"):
        run_maneuver("kcs", "zigzag -40 -20", 1.0)
    # simulate() judges the program's own name and the name given for the record.
    with pytest.raises(ValueError, match=r"'turning -50' orders 50 deg of rudder"):
        simulate("kvlcc2", Turning(math.radians(50.0)), 1.0)
    with pytest.raises(ValueError, match=r"'turning 90' orders 90 deg"):
        simulate("kcs", Constant(0.0), 1.0, maneuver="turning 90")
    with pytest.raises(ValueError, match=r"'zigzag 36 5' orders 36 deg"):
        simulate("kcs", Zigzag(math.radians(36.0), math.radians(5.0), starboard_first=False), 1.0)
    status = shipid_main(["tank", "--ship", "kcs", "--maneuver", "turning", "90", "-o", str(tmp_path / "x.csv")])
    assert status == 2 and "rudder limit of 35 deg" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()
    # The limit itself is a maneuver of the ship.
    assert run_maneuver("kcs", "turning -35", 0.5).meta.maneuver == "turning -35"


def test_open_loop_programs_beyond_the_limit_warn_and_are_held():
    # A replay or pseudo-random amplitude of 40 deg on a ship whose gear stops at 35 deg: sailed
    # at 35 deg, with a warning (their names claim no angle, so no error).
    t = np.arange(0.0, 30.0, 0.1)
    replay = Replay(t, np.full(t.size, math.radians(40.0)))
    with pytest.warns(UserWarning, match=r"KCS: the Replay program orders up to 40 deg of rudder; the "
                                         r"steering gear holds it at the ship's limit of 35 deg"):
        rec = simulate("kcs", replay, 30.0)
    assert np.max(np.abs(rec.delta)) == pytest.approx(math.radians(35.0), abs=1e-12)
    with pytest.warns(UserWarning, match=r"the PseudoRandom program draws orders up to 40 deg"):
        simulate("kcs", PseudoRandom(math.radians(40.0), 2.0, 5.0, seed=1), 10.0)
    # No warning within the limit and its 0.5 deg of slack (a replayed record's sensor noise at
    # 35 deg), nor for a part of the series that the simulation does not reach.
    late = np.where(t < 20.0, math.radians(10.0), math.radians(40.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate("kcs", Replay(t, np.full(t.size, math.radians(35.4))), 5.0)
        simulate("kcs", Replay(t, late), 10.0)
    with pytest.warns(UserWarning, match="orders up to 40 deg"):
        simulate("kcs", Replay(t, late), 25.0)


def test_estimate_noise_recovers_white_noise_and_bounds_filtered_noise():
    noise = SensorNoise(u=0.004, v=0.002, r=0.001, psi=0.003, x=0.02, y=0.05, tau_s=0.0)
    clean = simulate("kcs", Turning(math.radians(20)), 400.0, output_dt=0.1)
    noisy = simulate("kcs", Turning(math.radians(20)), 400.0, output_dt=0.1, noise=noise, seed=11)
    est, own = estimate_noise(noisy), estimate_noise(clean)
    assert set(est) == {"u", "v", "r", "psi", "x", "y"}  # the rudder's ramp corners are not noise
    for ch in est:
        sigma = getattr(noise, ch)
        # the motion itself holds almost nothing above 0.5 Hz (under 5 % of these sigmas)
        assert own[ch] < 0.05 * sigma, ch
        # white noise: sampling error of a std from ~3800 samples is 1.2 %; 4 of those
        assert est[ch] == pytest.approx(sigma, rel=0.05), ch
    # noise through the 0.2 s sensor filter is partly below the cutoff: a lower bound
    filtered = simulate("kcs", Turning(math.radians(20)), 400.0, output_dt=0.1,
                        noise=replace(noise, tau_s=0.2), seed=11)
    for ch, value in estimate_noise(filtered).items():
        assert 0.5 * getattr(noise, ch) < value < getattr(noise, ch), ch


def test_estimate_noise_refuses_a_cutoff_above_nyquist_and_a_short_record():
    rec = run_maneuver("kcs", "zigzag 20 20", duration_s=100.0, noise=True, seed=1)
    with pytest.raises(RecordError, match="Nyquist"):
        estimate_noise(rec, cutoff_hz=5.0)  # 0.1 s step: Nyquist 5 Hz
    with pytest.raises(RecordError, match="expected at least"):
        estimate_noise(run_maneuver("kcs", "zigzag 20 20", duration_s=20.0, noise=True, seed=1))


def test_estimate_noise_on_the_hsva_records(simman_dir):
    # Golden values (examples/tank_reference.py prints them for every HSVA record): the real
    # tank's filtered channels hold 4.5-220 times less noise than SensorNoise's defaults.
    from shipid.records.io import read_record

    est = estimate_noise(read_record(simman_dir / "hsva" / "HSVA_CPMC_KVLCC2_Z_10_05.dat"))
    golden = {"u": 6.74e-4, "v": 3.52e-4, "r": 1.86e-5, "psi": 5.71e-5, "x": 1.01e-4, "y": 5.44e-5}
    for ch, value in golden.items():
        assert est[ch] == pytest.approx(value, rel=0.01), ch  # printed to 3 digits
        assert est[ch] < getattr(SensorNoise(), ch) / 4, ch


def test_hsva_noise_is_the_largest_hsva_estimate_rounded_up(simman_dir):
    """shipid.tank.HSVA_NOISE is what its docstring says: per channel the largest estimate over
    the six HSVA records, rounded up (to at most 25 % above it: one or two significant digits)."""
    from shipid.records.io import read_record
    from shipid.tank import HSVA_NOISE

    estimates = [estimate_noise(read_record(path)) for path in sorted((simman_dir / "hsva").glob("HSVA_*.dat"))]
    assert len(estimates) == 6
    for ch in estimates[0]:
        largest = max(e[ch] for e in estimates)
        assert largest <= getattr(HSVA_NOISE, ch) <= 1.25 * largest, ch
