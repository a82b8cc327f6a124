"""Rudder programs and the steering gear: switching, limits, rate, names, reproducibility."""
import copy
import math
import subprocess
import sys

import numpy as np
import pytest

from shipid.records.maneuvers import Maneuver
from shipid.rudder import (Constant, PseudoRandom, Replay, RudderActuator, Turning, Zigzag,
                             program_from_maneuver)
from shipid.tank import SHIPS, run_maneuver, simulate

DEG = math.pi / 180


def _state(psi_deg):
    return (1.0, 0.0, 0.0, psi_deg * DEG, 0.0, 0.0)


# ------------------------------------------------------------------------------ actuator
def test_actuator_rate_and_limit():
    gear = RudderActuator(2.0 * DEG, 35 * DEG)
    assert gear.step(0.0, 35 * DEG, 0.5) == pytest.approx(1.0 * DEG, abs=1e-15)  # 2 deg/s * 0.5 s
    assert gear.step(0.0, -35 * DEG, 0.5) == pytest.approx(-1.0 * DEG, abs=1e-15)
    assert gear.step(34.5 * DEG, 90 * DEG, 1.0) == pytest.approx(35 * DEG, abs=1e-15)  # clipped
    assert gear.step(10 * DEG, 10.5 * DEG, 1.0) == 10.5 * DEG  # within reach: exactly the order
    with pytest.raises(ValueError, match="degrees given"):
        RudderActuator(2.0 * DEG, 35.0)


# ------------------------------------------------------------------------------ zigzag
def test_zigzag_switches_at_the_switching_heading():
    zz = Zigzag(20 * DEG, 10 * DEG, starboard_first=True)
    zz.reset(0.0, _state(5.0))  # initial heading 5 deg: switching at 15 and -5 deg
    orders = [zz.command(t, _state(psi)) for t, psi in
              enumerate([5.0, 14.9, 15.001, 20.0, 0.0, -4.9, -5.001, 3.0, 15.1])]
    assert np.degrees(orders).round(9).tolist() == [20, 20, -20, -20, -20, -20, 20, 20, -20]
    assert [t for t, _ in zz.executes] == [0.0, 2.0, 6.0, 8.0]
    port = Zigzag(20 * DEG, 10 * DEG, starboard_first=False)
    port.reset(0.0, _state(0.0))
    assert port.command(0.0, _state(0.0)) == -20 * DEG
    assert port.command(1.0, _state(-10.0)) == 20 * DEG


@pytest.mark.parametrize("ship", ["kcs", "kvlcc2"])
def test_zigzag_in_the_tank_executes_at_psi_sw(ship):
    p = SHIPS[ship]
    zz = Zigzag(10 * DEG, 10 * DEG, starboard_first=False)
    rec = simulate(ship, zz, 20 * p.lpp / p.u0, output_dt=0.01)
    dt = 0.01
    assert len(zz.executes) >= 5
    for k, (t, order) in enumerate(zz.executes[1:]):
        i = int(round(t / dt))
        change = rec.psi[i] - rec.psi[0]
        # The order switches at the first step whose heading change reaches psi_sw on the side
        # the ship turns to: within one step's heading change |r| dt of it, never short of it.
        side = 1 if k % 2 == 0 else -1  # port first: -psi_sw reached first, order becomes +
        assert order == side * 10 * DEG
        assert -side * change >= 10 * DEG
        assert -side * change - 10 * DEG <= abs(rec.r[i]) * dt + 1e-12
    # Overshoot peaks lie beyond psi_sw: the rudder acts after the heading crossed.
    assert np.max(np.degrees(rec.psi)) > 10 and np.min(np.degrees(rec.psi)) < -10


# ------------------------------------------------------------------------------ limits
def test_rudder_never_exceeds_limit_and_respects_rate():
    p = SHIPS["kcs"]
    # An excitation larger than the gear allows (40 deg orders against a 35 deg limit).
    prog = PseudoRandom(40 * DEG, 1.0, 4.0, seed=3)
    with pytest.warns(UserWarning, match="holds it at the ship's limit of 35 deg"):
        rec = simulate("kcs", prog, 120.0, output_dt=0.01)
    assert np.max(np.abs(rec.delta)) <= p.rudder_limit + 1e-15
    assert np.max(np.abs(rec.delta)) == pytest.approx(p.rudder_limit, abs=1e-12)  # it gets there
    rate = np.abs(np.diff(rec.delta)) / 0.01
    assert np.max(rate) <= p.rudder_rate * (1 + 1e-9)  # round-off of the time step only
    assert np.max(rate) == pytest.approx(p.rudder_rate, rel=1e-9)  # the gear runs at full rate


def test_turning_reaches_order_at_rate_and_pulls_out():
    p = SHIPS["kvlcc2"]
    rec = simulate("kvlcc2", Turning(35 * DEG, pull_out_after_s=30.0), 40.0, output_dt=0.01)
    t_full = 35 * DEG / p.rudder_rate  # 35 / 15.68 = 2.232 s
    i = np.flatnonzero(rec.delta >= 35 * DEG - 1e-12)[0]
    assert rec.t[i] == pytest.approx(t_full, abs=0.01)  # to one step
    # After the pull-out order at 30 s the rudder is back to midships 2.232 s later.
    j = np.flatnonzero((rec.t > 30.0) & (np.abs(rec.delta) < 1e-12))[0]
    assert rec.t[j] - 30.0 == pytest.approx(t_full, abs=0.01)
    assert np.all(rec.delta[j:] == 0.0)


# ------------------------------------------------------------------------------ names
@pytest.mark.parametrize("name, cls, first_mmg_deg", [
    ("zigzag -20 -20", Zigzag, 20.0), ("zigzag 20 20", Zigzag, -20.0),
    ("zigzag -10/-10", Zigzag, 10.0), ("turning -35", Turning, 35.0), ("turning 35", Turning, -35.0),
    ("straight", Constant, 0.0),
])
def test_program_from_maneuver_simman_signs(name, cls, first_mmg_deg):
    prog = program_from_maneuver(name)
    assert isinstance(prog, cls)
    prog.reset(0.0, _state(0.0))
    assert math.degrees(prog.command(0.0, _state(0.0))) == pytest.approx(first_mmg_deg, abs=1e-12)
    assert prog.maneuver == Maneuver.parse(name)  # the name survives the round trip


def test_program_from_maneuver_refuses():
    with pytest.raises(ValueError, match="share their sign"):
        program_from_maneuver("zigzag 20 -20")
    with pytest.raises(ValueError, match="no rudder program for maneuver kind 'prbs'"):
        program_from_maneuver("prbs")
    with pytest.raises(ValueError, match="degrees given"):
        Zigzag(20.0, 20.0)


# ------------------------------------------------------------------------------ replay
def test_replay_interpolates_and_holds_ends():
    prog = Replay([10.0, 11.0, 13.0], [0.0, 0.2, -0.2])
    prog.reset(0.0, _state(0.0))  # t0 = 0 maps to the series' 10 s
    got = [prog.command(t, None) for t in (-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 9.0)]
    assert got == pytest.approx([0.0, 0.0, 0.1, 0.2, 0.0, -0.2, -0.2], abs=1e-15)
    assert prog.command(0.25, None) == pytest.approx(0.05, abs=1e-15)  # time may go back


def test_replay_of_a_tank_record_reproduces_it():
    rec = run_maneuver("kcs", "zigzag -20 -20", duration_s=40.0, output_dt=0.01)
    again = simulate("kcs", Replay.from_record(rec), 40.0, output_dt=0.01)
    # The record's rudder already obeys the gear, so the replayed rudder is the same up to
    # round-off of the rate limit, and the trajectory follows to 1e-9 of the ship length.
    assert np.max(np.abs(again.delta - rec.delta)) < 1e-12
    assert np.max(np.hypot(again.x - rec.x, again.y - rec.y)) < 1e-9 * rec.meta.lpp
    assert again.meta.maneuver == "replay"


# ------------------------------------------------------------------------------ prbs
def test_pseudo_random_is_seeded_and_within_bounds():
    a, b, c = PseudoRandom(20 * DEG, 2.0, 5.0, seed=5), PseudoRandom(20 * DEG, 2.0, 5.0, seed=5), \
        PseudoRandom(20 * DEG, 2.0, 5.0, seed=6)
    for p in (a, b, c):
        p.reset(100.0, _state(0.0))
    fine = np.array([a.command(100.0 + t, None) for t in np.arange(0, 300, 0.01)])
    coarse = np.array([b.command(100.0 + t, None) for t in np.arange(0, 300, 1.0)])
    # The sequence depends on the seed only, not on the sampling of the calls.
    assert np.array_equal(fine[::100], coarse)
    assert not np.array_equal(coarse, [c.command(100.0 + t, None) for t in np.arange(0, 300, 1.0)])
    assert np.max(np.abs(fine)) <= 20 * DEG
    switches = np.flatnonzero(np.diff(fine) != 0) * 0.01
    holds = np.diff(switches)
    assert holds.min() >= 2.0 - 0.011 and holds.max() <= 5.0 + 0.011  # within one call step
    assert len(holds) > 50  # 300 s of 2-5 s holds: about 85 switches
    d = copy.deepcopy(a)  # the identified model copies programs for its uncertainty band
    d.reset(100.0, _state(0.0))
    assert d.command(100.0 + 150.0, None) == fine[15000]


def test_programs_module_does_not_import_the_tank():
    code = "import sys, shipid.rudder; print(sorted(m for m in sys.modules if m.startswith('shipid.tank')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
