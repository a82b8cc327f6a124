"""ShipModel: kinematics and integrators against closed forms, JSON round trip, bad input."""
import json
import math

import numpy as np
import pytest

from shipid.errors import ModelError
from shipid.regression.expansion import KernelExpansion
from shipid.model.ship_model import ShipModel, substeps


def linear(weights_by_input, bias=0.0):
    """A linear-kernel expansion f(x) = bias + sum_j w_j x_j on raw (unscaled) inputs."""
    centres = np.eye(4)
    return KernelExpansion(centres=centres, weights=np.asarray(weights_by_input, float),
                           bias=bias, kernel="linear")


def decay_model(a=0.2, method="rk4", dt=0.1, yaw=0.0):
    # u' = -a u, v' = 0, r' = yaw * delta
    return ShipModel(
        expansions={"u": linear([-a, 0, 0, 0]), "v": linear([0, 0, 0, 0]), "r": linear([0, 0, 0, yaw])},
        ship="TEST", lpp=1.0, method=method, dt=dt, initial_state={"u0": 1.0},
        envelope_low=[0.0, -1, -1, -0.6], envelope_high=[2.0, 1, 1, 0.6],
    )


def test_rk4_matches_exponential_decay():
    model = decay_model()
    t = np.arange(0.0, 10.0 + 1e-9, 0.5)
    states = model.simulate_rudder(t, np.zeros_like(t))
    # RK4 with h = 0.1, a h = 0.02: local error (a h)^5 / 120 ~ 3e-11, global ~ 1e-9 relative.
    assert np.allclose(states[:, 0], np.exp(-0.2 * t), rtol=2e-9)
    # Straight course: x is the integral of u, psi and y stay zero.
    assert np.allclose(states[:, 4], (1 - np.exp(-0.2 * t)) / 0.2, rtol=1e-8)
    assert np.all(states[:, [1, 2, 3, 5]] == 0.0)


def test_euler_is_the_explicit_recursion():
    model = decay_model(method="euler", dt=0.1)
    states = model.simulate_rudder([0.0, 1.0], [0.0, 0.0])
    # Ten Euler steps of u <- u (1 - a h): exactly (0.98)^10 up to round-off.
    assert states[1, 0] == pytest.approx(0.98**10, rel=1e-14)


def test_constant_yaw_acceleration_and_kinematics():
    model = decay_model(a=0.0, yaw=0.01)
    t = np.linspace(0.0, 20.0, 41)
    states = model.simulate_rudder(t, np.full_like(t, 0.5))
    # r' = 0.005 rad/s^2 exactly integrable: r = 0.005 t, psi = 0.0025 t^2 (RK4 exact for it).
    assert np.allclose(states[:, 2], 0.005 * t, rtol=1e-12, atol=1e-15)
    assert np.allclose(states[:, 3], 0.0025 * t**2, rtol=1e-12, atol=1e-15)
    # u = 1 along the heading: |velocity over ground| stays 1 while the ship turns.
    speed = np.hypot(np.gradient(states[:, 4], t), np.gradient(states[:, 5], t))
    assert np.allclose(speed[5:-5], 1.0, rtol=5e-3)  # central differences on a 0.5 s grid


def test_substeps_contract():
    assert substeps(1.0, 0.1) == 10
    assert substeps(0.05, 0.1) == 1
    assert substeps(0.25, 0.1) == 3
    assert substeps(0.30000000000000004, 0.1) == 3  # round-off must not add a step


def test_saved_model_simulates_identically(tmp_path):
    model = decay_model()
    back = ShipModel.load(model.save(tmp_path / "m.json"))
    t = np.arange(0, 5, 0.1)
    delta = 0.2 * np.sin(t)
    assert np.array_equal(model.simulate_rudder(t, delta), back.simulate_rudder(t, delta))
    assert back.outside_envelope([3.0, 0, 0, 0], 0.0) and not back.outside_envelope([1.0, 0, 0, 0], 0.0)


def test_bad_model_files(tmp_path):
    data = decay_model().to_dict()
    path = tmp_path / "m.json"
    path.write_text(json.dumps(dict(data, schema_version=99)))
    with pytest.raises(ModelError, match="schema_version 99, this shipid reads 1"):
        ShipModel.load(path)
    broken = json.loads(json.dumps(data))
    broken["outputs"]["u"]["weights"] = [1.0]
    path.write_text(json.dumps(broken))
    with pytest.raises(ModelError, match=r"outputs\.u\.weights: 1 values, expected 4 \(one per centre\)"):
        ShipModel.load(path)
    path.write_text("{not json")
    with pytest.raises(ModelError, match="cannot read a model JSON"):
        ShipModel.load(path)
    # a file edited by hand: a deleted key is refused, not read as full scale, a ship at rest
    # or an envelope without bounds; impossible values are refused too
    for key in ("scale", "initial_state", "envelope"):
        path.write_text(json.dumps({k: v for k, v in data.items() if k != key}))
        with pytest.raises(ModelError, match=rf"missing keys \['{key}'\]"):
            ShipModel.load(path)
    for edit, said in (({"initial_state": {**data["initial_state"], "u0": float("nan")}}, r"initial_state\.u0: expected a finite number, got nan"),
                       ({"initial_state": {"u0": 1.0}}, "expected the keys"),
                       ({"envelope": {"low": [3.0, -1, -1, -0.6], "high": data["envelope"]["high"]}},
                        "expected numbers with low <= high"),
                       ({"scale": 0.0}, "scale 0.0, expected a positive number")):
        path.write_text(json.dumps(dict(data, **edit)))
        with pytest.raises(ModelError, match=said):
            ShipModel.load(path)
    negative = json.loads(json.dumps(data))
    negative["outputs"]["v"]["gamma"] = -0.1
    path.write_text(json.dumps(negative))
    with pytest.raises(ModelError, match=r"outputs\.v\.gamma -0\.1, expected a kernel width >= 0"):
        ShipModel.load(path)


def test_bad_rudder_series():
    model = decay_model()
    with pytest.raises(ModelError, match="NaN"):
        model.simulate_rudder([0.0, 1.0], [0.0, math.nan])
    with pytest.raises(ModelError, match=r"wrong shape \(3,\), expected \(2,\)"):
        model.simulate_rudder([0.0, 1.0], [0.0, 0.0, 0.0])


def test_divergence_is_a_model_error_not_a_bad_record():
    # r' = 0.5 rad/s^2 held for 10 s gives r = 5 rad/s, past what any record may hold (2 rad/s):
    # the simulation must say it diverged, not that the predicted record looks like deg/s.
    model = decay_model(a=0.0, yaw=1.0)
    t = np.arange(0.0, 10.0, 0.1)
    with pytest.raises(ModelError, match=r"diverged at t = 4.1 s \(u, v, r = .*; expected finite values, \|r\| <= 2 rad/s"):
        model.simulate((t, np.full_like(t, 0.5)))


def test_overflow_inside_an_interval_is_a_model_error():
    # r' = 1e308 delta: r overflows to inf within the 5 s interval (50 sub-steps), and psi after
    # it; the simulation reports a divergence instead of letting math.cos(inf) raise.
    model = decay_model(a=0.0, yaw=1e308)
    with pytest.raises(ModelError, match=r"diverged at t = 5 s \(u, v, r = nan, nan, nan"):
        model.simulate((np.array([0.0, 5.0, 10.0]), np.ones(3)), warn=False)
