"""Co-simulation master and ship adapters: the tank vessel, the FMU and the Python model."""
import math
import shutil
import warnings

import numpy as np
import pytest

from shipid.autopilot.design import HeadingAutopilot, Nomoto, design_pid
from shipid.autopilot.cosim import FMUShip, ModelShip, TankShip, run_closed_loop
from shipid.identification.identify import identify
from shipid.rudder import Constant
from shipid.tank import SHIPS, run_maneuver, simulate
from shipid.tank.vessel import Vessel

fmpy = pytest.importorskip("fmpy")
needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")

KCS = SHIPS["kcs"]
H = 0.1
LIMIT, RATE = math.radians(20.0), KCS.rudder_rate


@pytest.fixture(scope="module")
def kcs_model():
    """A KCS RVR model identified from the noisy -10/-10 and -20/-20 tank zigzags (as
    tests/test_simulate.py; RK4 at 0.05 s)."""
    train = [run_maneuver("kcs", "zigzag -10 -10", noise=True, seed=1),
             run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=2)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(train, "rvm", gamma=0.1, every=3, integrator="rk4", dt=0.05)


@pytest.fixture(scope="module")
def kcs_fmu(kcs_model, tmp_path_factory):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    import fmu_builder

    tmp = tmp_path_factory.mktemp("cosim")
    return fmu_builder.build(kcs_model.save(tmp / "kcs.json"), tmp / "KCS.fmu")


@pytest.fixture(scope="module")
def design():
    # Nomoto (K, T) of the KCS model at 2.006 m/s, close to the fit of its 20/20 zigzag.
    return design_pid(Nomoto(K=0.33, T=4.27), dt=H, rudder_limit=LIMIT, rudder_rate=RATE)


def test_vessel_steps_like_the_tank_simulator():
    """The steppable vessel and simulate() share rk4_step: same numbers bit for bit."""
    delta = math.radians(-15.0)
    rec = simulate("kcs", Constant(delta), 20.0, dt=0.01, output_dt=0.1)
    vessel = Vessel("kcs")
    s, d = vessel.initial_state(), 0.0
    for k in range(len(rec) - 1):
        s = vessel.advance(s, delta, 0.1, rudder="gear", delta_now=d)
        d = vessel.last_delta
        assert np.array_equal(s, [rec.u[k + 1], rec.v[k + 1], rec.r[k + 1], rec.psi[k + 1],
                                  rec.x[k + 1], rec.y[k + 1]])
    assert d == rec.delta[-1] == delta  # the gear reached the order (after 15/14.28 s)


def test_tank_ship_holds_the_rudder_like_the_fmu_contract():
    """rudder='hold': one interval of H with the rudder held equals ten RK4 steps at that rudder."""
    ship = TankShip("kcs")
    s0 = ship.reset()
    got = ship.step(0.0, 0.2, H)
    v = Vessel("kcs")
    from shipid.tank.mmg import make_derivative
    from shipid.tank.vessel import rk4_step

    f = make_derivative(v.ship, v.n)
    s = tuple(s0)
    for _ in range(10):
        s = rk4_step(f, *s, 0.2, 0.2, 0.01)
    assert np.array_equal(got, s)


@needs_cc
def test_fmu_loop_equals_python_model_loop(kcs_model, kcs_fmu, design):
    """The C FMU and ShipModel.advance under the same autopilot: the FMU contract to round-off."""
    ref = math.radians(20.0)
    a = run_closed_loop(FMUShip(kcs_fmu), HeadingAutopilot(design), ref, 60.0, H)
    b = run_closed_loop(ModelShip(kcs_model), HeadingAutopilot(design), ref, 60.0, H)
    # 1e-9 relative: the FMU's outputs equal the Python model's to 1e-9 (issue 5); the loop
    # feeds them back 600 times through the same controller.
    scale = np.max(np.abs(b.state), axis=0)
    assert np.max(np.abs(a.state - b.state) / scale) < 1e-9
    assert np.max(np.abs(a.delta - b.delta)) < 1e-9
    # it did change course: inside the 1 deg settling band (5 % of 20 deg) after 33 s
    assert math.degrees(a.psi[-1]) == pytest.approx(20.0, abs=1.0)


@needs_cc
def test_fmu_is_reset_between_runs_not_reinstantiated(kcs_fmu, design):
    ship = FMUShip(kcs_fmu)
    fmu_object = ship.fmu
    first = run_closed_loop(ship, HeadingAutopilot(design), math.radians(10.0), 30.0, H)
    other = run_closed_loop(ship, HeadingAutopilot(design), math.radians(-30.0), 30.0, H)
    again = run_closed_loop(ship, HeadingAutopilot(design), math.radians(10.0), 30.0, H)
    assert ship.fmu is fmu_object
    assert np.array_equal(first.state, again.state)  # reset: no memory of the run between
    assert other.psi[-1] < 0 < first.psi[-1]


@needs_cc
def test_fmu_ship_starts_from_the_given_state(kcs_fmu):
    ship = FMUShip(kcs_fmu)
    s0 = (1.9, 0.01, 0.002, 0.3, 5.0, -2.0)
    assert np.array_equal(ship.reset(s0), s0)  # outputs after initialisation are the start state


class NomotoShip:
    """A first-order Nomoto ship integrated exactly over each interval (rudder held)."""

    def __init__(self, K=0.3, T=5.0, u=2.0):
        self.K, self.T, self.u = K, T, u
        self.inputs = []

    def reset(self, state0):
        self.s = np.array(state0 if state0 is not None else (self.u, 0, 0, 0, 0, 0), float)
        self.inputs = []
        return self.s.copy()

    def step(self, t, delta, H):
        self.inputs.append((t, delta))
        K, T = self.K, self.T
        r0 = self.s[2]
        e = math.exp(-H / T)
        r1 = K * delta + (r0 - K * delta) * e
        self.s[3] += K * delta * H + (r0 - K * delta) * T * (1 - e)
        self.s[2] = r1
        return self.s.copy()


def test_master_loop_order_disturbance_and_delay(design):
    """The plant input is the order plus the disturbance; delay=1 shifts the orders by one step."""
    ship = NomotoShip()
    offset = math.radians(3.0)
    a = run_closed_loop(ship, HeadingAutopilot(design), 0.2, 20.0, H, disturbance=offset)
    t_in, d_in = np.array(ship.inputs).T
    assert np.allclose(t_in, np.arange(200) * H, rtol=0, atol=1e-12)  # t_k = k H, no drift
    assert np.array_equal(d_in, a.delta[:-1] + offset)
    # The same orders by hand: the autopilot fed the states of the run.
    pilot = HeadingAutopilot(design)
    by_hand = [pilot.update(0.2, a.psi[k], a.r[k]) for k in range(a.t.size)]
    assert np.array_equal(a.delta, by_hand)
    b = run_closed_loop(NomotoShip(), HeadingAutopilot(design), 0.2, 20.0, H, delay=1)
    pilot = HeadingAutopilot(design)
    later = [pilot.update(0.2, b.psi[k], b.r[k]) for k in range(b.t.size)]
    assert b.delta[0] == 0.0 and np.array_equal(b.delta[1:], later[:-1])


def test_sensor_noise_is_seeded_and_only_measured(design):
    runs = [run_closed_loop(NomotoShip(), HeadingAutopilot(design), 0.0, 10.0, H,
                            noise=(0.01, 0.001), seed=s) for s in (3, 3, 4)]
    assert np.array_equal(runs[0].psi_measured, runs[1].psi_measured)
    assert not np.array_equal(runs[0].psi_measured, runs[2].psi_measured)
    noise = runs[0].psi_measured - runs[0].psi
    # 101 draws of standard deviation 0.01 rad: the sample std lies within 25 % (5 sigma ~ 35 %)
    assert np.std(noise) == pytest.approx(0.01, rel=0.25)


def test_bad_arguments_say_what_was_expected(design):
    with pytest.raises(ValueError, match="designed for dt = 0.1 s but the master step is 0.2"):
        run_closed_loop(NomotoShip(), HeadingAutopilot(design), 0.0, 10.0, 0.2)
    with pytest.raises(ValueError, match="step must be a positive time"):
        run_closed_loop(NomotoShip(), HeadingAutopilot(design), 0.0, 10.0, -0.1)
    with pytest.raises(ValueError, match="delay 2; expected 0 or 1"):
        run_closed_loop(NomotoShip(), HeadingAutopilot(design), 0.0, 10.0, H, delay=2)
    with pytest.raises(ValueError, match="rudder 'ramp'; expected one of"):
        TankShip("kcs", rudder="ramp")
    with pytest.raises(ValueError, match="expected 6 finite numbers"):
        TankShip("kcs").reset((1.0, 0.0))
    with pytest.raises(FileNotFoundError, match="no FMU at"):
        FMUShip("/nonexistent/KCS.fmu")


@needs_cc
def test_fmi3_fmu_steers_like_the_fmi2_fmu(kcs_model, kcs_fmu, design, tmp_path):
    import fmu_builder

    fmu3 = fmu_builder.build(kcs_model.save(tmp_path / "kcs.json"), tmp_path / "KCS3.fmu", fmi_version=3)
    ship3 = FMUShip(fmu3)
    assert ship3.version == 3
    a = run_closed_loop(ship3, HeadingAutopilot(design), math.radians(20.0), 30.0, H)
    b = run_closed_loop(FMUShip(kcs_fmu), HeadingAutopilot(design), math.radians(20.0), 30.0, H)
    assert np.array_equal(a.state, b.state)  # the same engine behind both FMI versions


def test_bad_arguments_leave_the_ships_usable(kcs_model, kcs_fmu):
    """What a script can get wrong, found by an audit of the API: each is a ModelError (or the
    state's ValueError) naming what was expected, and the ship steps on afterwards."""
    from shipid.errors import ModelError

    ship = FMUShip(kcs_fmu)
    s0 = ship.reset()
    with pytest.raises(ValueError, match="expected 6 finite numbers"):
        ship.reset([2.0, 0.0, 0.0])  # checked before the instance is touched
    np.testing.assert_array_equal(ship.reset(), s0)
    with pytest.raises(ModelError, match="refused the step at t = 0 s: fmi2SetReal: 'delta' .* is not finite"):
        ship.step(0.0, float("nan"), 0.1)
    with pytest.raises(ModelError, match="step before reset"):
        ship.step(0.0, 0.0, 0.1)  # the instance is in its error state
    np.testing.assert_array_equal(ship.reset(), s0)  # and resets from it
    assert np.all(np.isfinite(ship.step(0.0, 0.0, 0.1)))
    ship.close()
    for parameters, said in (({"dtt": 0.1}, "parameter 'dtt' unknown; expected one of"),
                             ({"integrator": "rk4"}, r"expected an integer \(0 Euler, 1 RK4\)"),
                             ({"dt": -0.05}, "refused reset: fmi2SetReal: 'dt' = -0.05; expected a positive")):
        bad = FMUShip(kcs_fmu, parameters=parameters)
        with pytest.raises(ModelError, match=said):
            bad.reset()
        bad.close()
    # the Python ship refuses what the FMU refuses: a bad step, and a step into divergence
    py = ModelShip(kcs_model)
    with pytest.raises(ModelError, match="interval -0.1; expected a positive time"):
        py.step(0.0, 0.0, -0.1)
    with pytest.raises(ModelError, match="delta = nan at t = 0.0; expected a finite rudder angle"):
        py.step(0.0, float("nan"), 0.1)
    py.reset([2.0, 0.0, 3.0, 0.0, 0.0, 0.0])  # yaw rate above shipid.records.record.MAX_YAW_RATE_RAD
    before = py.state.copy()
    with pytest.raises(ModelError, match=r"diverged over \[0, 0.1\] s"):
        py.step(0.0, 0.0, 0.1)
    np.testing.assert_array_equal(py.state, before)
