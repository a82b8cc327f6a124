"""The one simulation engine (shipid.model.stepping): every caller steps the same trajectory.

Bit for bit where the arithmetic is the same (one model advanced by ShipModel.advance: simulate's
replay and closed loop, simulate_rudder, zigzag_record through ModelShip; a batch advanced by
ShipModel.advance_batch: refinement and the band's central sample), to round-off where the
kernels are evaluated another way (batched vs one point, 1e-12), and the C FMU's closed loop to
1e-12 as tests/test_fmu_c.py holds it. Then the divergence policy and the one rate limiter.
"""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from shipid.autopilot.cosim import ModelShip
from shipid.autopilot.adapter_maneuvers import zigzag_record
from shipid.conventions import INPUTS, OUTPUTS, STATE, STATE_UNITS
from shipid.errors import DivergenceError, ModelError
from shipid.identification.refine import _simulate_batch
from shipid.model import stepping
from shipid.model.grid import ModelGrid
from shipid.model.ship_model import ShipModel
from shipid.model.uncertainty import uncertainty_band
from shipid.rudder import Constant, RudderActuator, Zigzag, program_from_maneuver, steering_gear

MODELS = Path(__file__).resolve().parents[1] / "models"
#: Relative agreement of the batched kernel evaluation with the one-point one (round-off of a
#: different summation order over ~100 s of RK4 steps; measured ~1e-14).
BATCH_RTOL = 1e-12


def _load(name, pairing=None):
    model = ShipModel.load(MODELS / f"{name}.json")
    if pairing is not None:
        model = dataclasses.replace(model, provenance={**model.provenance, "pairing": pairing})
    return model


@pytest.fixture(scope="module", params=[("kcs_rvr", None), ("kcs_rvr", "same"), ("kvlcc2_rvr_ds", None)],
                ids=["kcs-next", "kcs-same", "kvlcc2-same"])
def case(request):
    """A saved model and a record of it: its own 20/20 zigzag (the record every caller replays)."""
    model = _load(*request.param)
    record = model.simulate("zigzag 20 20", 120.0, warn=False)
    return model, record


def _held(model, delta):
    """The rudder simulate_rudder must be given to hold what the model's pairing holds."""
    return np.append(delta[1:], delta[-1]) if model.pairing == "next" else delta


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_conventions_defined_once():
    assert STATE == ("u", "v", "r", "psi", "x", "y")
    assert INPUTS == ("u", "v", "r", "delta") and OUTPUTS == ("u", "v", "r")
    assert [STATE_UNITS[c] for c in STATE] == ["m/s", "m/s", "rad/s", "rad", "m", "m"]
    from shipid.autopilot.cosim import STATES
    from shipid.identification.refine import CHANNELS
    from shipid.records.record import STATE as RECORD_STATE
    from shipid.tank.noise import MOTION

    assert STATES is STATE and RECORD_STATE is STATE and MOTION == STATE
    assert CHANNELS == {c: j for j, c in enumerate(STATE)}


def test_replays_of_one_record_are_identical(case):
    model, record = case
    by_record = model.simulate(record, warn=False).state()
    by_pair = model.simulate((record.t, record.delta), warn=False).state()
    by_rudder = model.simulate_rudder(record.t, _held(model, record.delta), record.state()[0])
    np.testing.assert_array_equal(by_pair, by_record)
    np.testing.assert_array_equal(by_rudder, by_record)
    # the closed loop that made the record: its states replayed exactly
    np.testing.assert_array_equal(by_record, record.state())


def test_batch_paths_equal_the_single_model(case):
    model, record = case
    single = record.state()
    # three rows of the same weights (the batch arithmetic may depend on the number of rows)
    W = {o: np.repeat(model.expansions[o].coefficients[None, :], 3, axis=0) for o in OUTPUTS}
    batch = _simulate_batch(model, record.t, record.delta, np.repeat(single[:1], 3, axis=0), W)
    refined = batch[:, 0]
    np.testing.assert_array_equal(batch[:, 1], refined)
    assert _relative(refined, single) < BATCH_RTOL
    # the band's central sample: every sample the posterior mean, no model error
    zero = dataclasses.replace(model, expansions={
        o: dataclasses.replace(e, noise_variance=0.0) for o, e in model.expansions.items()})
    zero.posterior_samples = lambda n, seed=None: {o: W[o][:n] for o in OUTPUTS}
    band = uncertainty_band(zero, record.t, single[0], rudder=record.delta, n_samples=3)
    np.testing.assert_array_equal(band.lower, refined)   # the same batch arithmetic: bit for bit
    np.testing.assert_array_equal(band.upper, refined)
    # the grid's replay in double precision: the squared errors of the same trajectory
    grid = ModelGrid(model, {o: [model.expansions[o]] for o in OUTPUTS})
    reference = single.copy()
    reference[1:] += 0.01      # the replay starts from the reference's first state
    sse = grid.replay_errors(np.diff(record.t), record.delta[None], reference[None], [[0, 0, 0]],
                             dtype=np.float64)[0, 0]
    expected = np.sum((single[1:] - reference[1:]) ** 2, axis=0)
    np.testing.assert_allclose(sse, expected, rtol=1e-9)


def test_closed_loops_are_identical(case):
    """ShipModel.simulate's zigzag and zigzag_record through ModelShip: the same program, gear,
    hold and steps (0.5 s: every interval exactly 0.5), so the same states bit for bit. An adapter
    holds the rudder of the interval's start whatever the model's pairing (the co-simulation
    contract: set the input, then step), so a "next"-pairing model's zigzag_record is its
    simulation with the "same" pairing -- asserted, not skipped."""
    model, _ = case
    rate, limit = 0.2, math.radians(35.0)
    held = dataclasses.replace(model, provenance={**model.provenance, "pairing": "same"})
    by_model = held.simulate("zigzag -20 -20", 60.0, dt=0.5, rudder_rate=rate, rudder_limit=limit,
                              warn=False)
    by_record = zigzag_record(ModelShip(model), step=0.5, duration=60.0, state0=model.state_vector(),
                              rudder_rate=rate)
    assert by_record.meta.maneuver == by_model.meta.maneuver == "zigzag -20 -20"
    np.testing.assert_array_equal(by_record.delta, by_model.delta)
    np.testing.assert_array_equal(by_record.state(), by_model.state())
    assert np.ptp(by_model.psi) > math.radians(20)  # a zigzag that switched
    if model.pairing == "next":  # the pairing matters: the model's own simulation differs
        own = model.simulate("zigzag -20 -20", 60.0, dt=0.5, rudder_rate=rate, rudder_limit=limit,
                             warn=False)
        assert not np.array_equal(own.state(), by_record.state())


def test_fmu_maneuver_runner_equals_the_model(tmp_path):
    """The FMU maneuver runner (library, not the CLI) on the C FMU of a saved model: 1e-12."""
    pytest.importorskip("fmpy")
    from fmu_builder import build

    from shipid.autopilot.adapter_maneuvers import fmu_maneuver

    model = _load("kcs_rvr")
    fmu = build(MODELS / "kcs_rvr.json", tmp_path / "KCS.fmu", fmi_version=2)
    rate = math.radians(5.0)
    got = fmu_maneuver(fmu, "zigzag 20 20", 60.0, rudder_rate=rate)
    ref = model.simulate("zigzag 20 20", 60.0, rudder_rate=rate, warn=False)
    np.testing.assert_array_equal(got.t, ref.t)
    np.testing.assert_array_equal(got.delta, ref.delta)
    assert _relative(got.state(), ref.state()) < 1e-12


# ------------------------------------------------------------------------------ divergence policy
def _turn_that_diverges():
    """kvlcc2_rvr_ds's -35 deg turn leaves its envelope (trained on 20 deg zigzags) and diverges
    at t = 60.9 s: u falls below -0.1 x 1.179 m/s (the times of ShipModel.simulate at its dt)."""
    model = _load("kvlcc2_rvr_ds")
    t = model.dt * np.arange(int(round(100.0 / model.dt)) + 1)
    rate, limit = steering_gear(model.provenance)
    return model, t, dict(program=program_from_maneuver("turning -35"),
                          actuator=RudderActuator(rate, limit), pairing=model.pairing,
                          u_ref=model.reference_speed())


def test_raise_and_mark_stop_at_the_same_sample():
    model, t, kw = _turn_that_diverges()
    with pytest.raises(DivergenceError, match=r"diverged at t = 60\.9 s .*expected finite values") as err:
        stepping.run(model._advance, t, model.state_vector(), **kw)
    assert isinstance(err.value, ModelError) and isinstance(err.value, ValueError)
    kw["program"] = program_from_maneuver("turning -35")
    marked = stepping.run(model._advance, t, model.state_vector(), on_divergence="mark", **kw)
    k = marked.first_diverged
    assert t[k] == pytest.approx(60.9, abs=1e-9)
    assert np.all(np.isfinite(marked.states[:k])) and np.all(np.isnan(marked.states[k:]))
    # ShipModel.simulate raises at the same time, with the same message
    with pytest.raises(DivergenceError, match=r"diverged at t = 60\.9 s"):
        model.simulate("turning -35", 100.0, warn=False)
    # a batch: the diverging row is marked at the same sample, the straight-running row is not
    S0 = np.tile(model.state_vector(), (2, 1))
    batch = stepping.run(lambda S, d, h, tk, rows: np.vstack([model.advance(s, x, h) for s, x in zip(S, d)]),
                         t, S0, on_divergence="mark",
                         program=[program_from_maneuver("turning -35"), Constant(0.0)],
                         **{k_: v for k_, v in kw.items() if k_ != "program"})
    assert batch.first_diverged.tolist() == [k, -1]
    np.testing.assert_array_equal(batch.states[:k, 0], marked.states[:k])
    with pytest.raises(DivergenceError, match=r"diverged at t = 60\.9 s"):
        stepping.run(lambda S, d, h, tk, rows: np.vstack([model.advance(s, x, h) for s, x in zip(S, d)]),
                     t, S0, program=[program_from_maneuver("turning -35"), Constant(0.0)],
                     **{k_: v for k_, v in kw.items() if k_ != "program"})


def test_grid_scores_a_diverged_replay_inf():
    model, t, kw = _turn_that_diverges()
    run = stepping.run(model._advance, t, model.state_vector(), on_divergence="mark", **kw)
    delta = run.deltas
    grid = ModelGrid(model, {o: [model.expansions[o]] for o in OUTPUTS})
    reference = np.nan_to_num(run.states)
    sse = grid.replay_errors(np.diff(t), delta[None], reference[None], [[0, 0, 0]], dtype=np.float64)
    assert np.all(np.isinf(sse))
    # the same replay cut before the divergence is finite
    k = run.first_diverged
    sse = grid.replay_errors(np.diff(t[:k]), delta[None, :k], reference[None, :k], [[0, 0, 0]],
                             dtype=np.float64)
    assert np.all(np.isfinite(sse))


def test_the_tank_raises_the_same_error():
    from shipid.tank.vessel import Vessel

    vessel = Vessel("kcs")
    with pytest.raises(DivergenceError, match=r"the ship diverged \(u = .*expected \|u\| < 1e6 m/s"):
        vessel.advance((2e6, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0, 0.1)
    # the tank's maneuvers raise it too, naming the step it happened in
    from shipid.rudder import Constant
    from shipid.tank.simulator import simulate

    with pytest.raises(DivergenceError, match=r"the ship diverged at t = 0 s \(u = .*, r = .*; expected "
                                              r"\|u\| < 1e6 m/s and \|r\| < 1e3 rad/s\)"):
        simulate("kcs", Constant(0.0), 1.0, state0=(vessel.u0, 0.0, 2e3, 0.0, 0.0, 0.0))


def test_the_reference_speed_is_one_rule():
    """The speed the divergence check scales SURGE_LIMITS by: the largest of the start's |u|, the
    model's |u0| and the envelope's top u where it is known; a model and the FMU maneuver (from
    the model JSON the FMU ships, where an infinite bound is null) take it from the same rule."""
    from shipid.autopilot.adapter_maneuvers import _reference_speed

    assert stepping.reference_speed(0.5, -1.2, 1.1) == 1.2
    assert stepping.reference_speed(-2.0, 1.2, None) == 2.0
    assert stepping.reference_speed(0.0, 1.0, math.inf) == 1.0
    for name in ("kcs_rvr", "kvlcc2_rvr_ds"):
        model = _load(name)
        info = model.to_dict()
        unbounded = dataclasses.replace(model, envelope_high=np.full(4, np.inf))
        for s0 in (model.state_vector(), [3.0, 0.0, 0.0, 0.0, 0.0, 0.0], [-0.1, 0.0, 0.0, 0.0, 0.0, 0.0]):
            assert _reference_speed(info, s0) == model.reference_speed(s0)
            assert _reference_speed(unbounded.to_dict(), s0) == unbounded.reference_speed(s0)
        assert model.reference_speed() == max(abs(model.initial_state["u0"]), model.envelope_high[0])


def test_bad_arguments_name_what_was_expected():
    model = _load("kvlcc2_rvr_ds")
    t = np.arange(3.0)
    with pytest.raises(ModelError, match=r"pairing 'later'; expected one of \('same', 'next'\)"):
        stepping.run(model._advance, t, model.state_vector(), rudder=np.zeros(3), pairing="later")
    with pytest.raises(ModelError, match=r"on_divergence 'ignore'; expected one of \('raise', 'mark'\)"):
        stepping.run(model._advance, t, model.state_vector(), rudder=np.zeros(3), on_divergence="ignore")
    with pytest.raises(ModelError, match="expected either a rudder history"):
        stepping.run(model._advance, t, model.state_vector())
    with pytest.raises(ModelError, match="needs the steering gear"):
        stepping.run(model._advance, t, model.state_vector(), program=Zigzag(0.1, 0.1))
    with pytest.raises(ModelError, match="strictly increasing"):
        stepping.run(model._advance, t[::-1], model.state_vector(), rudder=np.zeros(3))


# ------------------------------------------------------------------------------ one rate limiter
def _old_model_limiter(current, command, limit, max_step):
    """The limiter ShipModel had before the one engine (clip to the limit, then the rate)."""
    command = float(np.clip(command, -limit, limit))
    return current + min(max(command - current, -max_step), max_step)


def test_the_actuator_equals_the_old_limiter_on_ramps():
    limit = math.radians(35.0)
    for rate, h in ((math.radians(2.32), 0.1), (0.27689126605068176, 0.05), (0.2, 0.37), (0.3, 1.0)):
        gear = RudderActuator(rate, limit)
        new = old = 0.0
        ramp = []
        for k in range(3000):
            command = (math.radians(20) if (k // 400) % 2 == 0 else -math.radians(40)) + 1e-3 * math.sin(k)
            new, old = gear.step(new, command, h), _old_model_limiter(old, command, limit, rate * h)
            assert new == old, (rate, h, k)
            ramp.append(new)
        ramp = np.array(ramp)
        assert np.max(np.abs(np.diff(ramp))) <= rate * h * (1 + 1e-12)   # the rate limit holds
        assert np.max(np.abs(ramp)) == pytest.approx(limit)               # and the angle limit
    # where the whole change fits in one step the gear lands on the order exactly; the old
    # limiter added the difference back (current + (order - current)), one ulp off here
    gear = RudderActuator(2.0, limit)
    assert gear.step(-0.69, 0.348264625608189, 1.0) == 0.348264625608189
    assert _old_model_limiter(-0.69, 0.348264625608189, limit, 2.0) == 0.34826462560818894
    # the array form (a batch's rows) is the scalar form, element by element
    rng = np.random.default_rng(0)
    delta, command = rng.uniform(-0.7, 0.7, 1000), rng.uniform(-1.0, 1.0, 1000)
    gear = RudderActuator(0.3, limit)
    np.testing.assert_array_equal(gear.step(delta, command, 0.1),
                                  [gear.step(float(d), float(c), 0.1) for d, c in zip(delta, command)])
