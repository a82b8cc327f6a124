"""Autopilot design: pole placement, stated margins, limits, anti-windup, Nomoto fit."""
import math
from dataclasses import replace

import numpy as np
import pytest

from shipid.autopilot.design import HeadingAutopilot, Nomoto, design_pid, fit_nomoto
from shipid.records.record import Record, RecordMeta

# A KCS-like model-scale Nomoto plant (K, T) and a 0.1 s co-simulation step.
PLANT = Nomoto(K=0.3, T=8.0)
LIMIT, RATE = math.radians(35.0), math.radians(14.28)


def closed_loop(pilot, nomoto, psi_ref, duration, dt_plant=0.01):
    """Heading, yaw rate and rudder of the Nomoto plant under the pilot (Euler, 0.01 s)."""
    steps = int(round(pilot.design.dt / dt_plant))
    psi = r = 0.0
    out = []
    for _ in range(int(round(duration / pilot.design.dt))):
        delta = pilot.update(psi_ref, psi, r)
        for _ in range(steps):
            r += dt_plant * (nomoto.K * delta - r) / nomoto.T
            psi += dt_plant * r
        out.append((psi, r, delta))
    return np.array(out)


def test_poles_are_placed_where_the_rule_says():
    d = design_pid(PLANT, dt=0.1, rudder_limit=LIMIT, rudder_rate=RATE, wn=0.125, zeta=0.9)
    wn, zeta = 0.125, 0.9
    target = np.roots(np.polymul([1, 2 * zeta * wn, wn**2], [1, wn / 10]))
    assert np.allclose(np.sort_complex(d.closed_loop_poles()), np.sort_complex(target), atol=1e-12)


@pytest.mark.parametrize("K, T, dt", [(0.3, 8.0, 0.1), (0.05, 20.0, 0.5), (0.2, 3.0, 0.05)])
def test_designed_loop_meets_its_stated_margins(K, T, dt):
    # The stated design margins: phase margin >= 45 deg and gain margin >= 6 dB, discrete loop.
    d = design_pid(Nomoto(K, T), dt=dt, rudder_limit=LIMIT, rudder_rate=RATE)
    m = d.margins()
    assert m["phase_margin_deg"] >= 45.0
    assert m["gain_margin_db"] >= 6.0


@pytest.mark.parametrize(
    "kwargs, said",
    [
        ({"rudder_limit": 35.0}, r"rudder_limit 35.0; expected a rudder limit in rad, in \(0, 1.571\] \(pi/2\); "
                                 r"35 looks like degrees \(math.radians\(35\) = 0.611\)"),
        ({"rudder_rate": 14.28}, r"rudder_rate 14.28; expected a rudder rate in rad/s, in \(0, 1.571\] \(pi/2\); "
                                 r"14.28 looks like deg/s \(math.radians\(14.28\) = 0.249\)"),
        ({"rudder_limit": 0.0}, r"rudder_limit 0.0; expected a rudder limit in rad, in \(0, 1.571\] \(pi/2\)$"),
        ({"rudder_limit": float("nan")}, r"rudder_limit nan; expected a rudder limit in rad"),
        ({"rudder_rate": -0.1}, r"rudder_rate -0.1; expected a rudder rate in rad/s"),
        # just beyond pi/2 is no angle in degrees (a review found "1.7453 looks like degrees")
        ({"rudder_limit": 1.7453}, r"rudder_limit 1.7453; expected .*; 1.7453 rad is beyond 90 deg$"),
        # a negative limit gets no degrees hint: radians(-35) is no limit either (the shared hint
        # of a review gave one)
        ({"rudder_limit": -35.0}, r"rudder_limit -35.0; expected a rudder limit in rad, in \(0, 1.571\] \(pi/2\)$"),
    ],
    ids=["limit-deg", "rate-deg-s", "limit-zero", "limit-nan", "rate-negative", "limit-beyond-90",
         "limit-negative-deg"],
)
def test_rudder_limit_and_rate_in_degrees_are_refused(kwargs, said):
    with pytest.raises(ValueError, match=said):
        design_pid(PLANT, dt=0.1, **{"rudder_limit": LIMIT, "rudder_rate": RATE, **kwargs})
    # The design itself refuses them too (a design written by hand).
    with pytest.raises(ValueError, match=said):
        replace(design_pid(PLANT, dt=0.1, rudder_limit=LIMIT, rudder_rate=RATE), **kwargs)


@pytest.mark.parametrize("delta, said", [
    (20.0, r"delta 20.0; expected the rudder angle in rad, within \+-1.571 \(pi/2\); 20 looks like degrees "
           r"\(math.radians\(20\) = 0.349\)"),
    (-1.7, r"delta -1.7; expected .*; -1.7 rad is beyond 90 deg$"),
    (float("nan"), r"delta nan; expected the rudder angle in rad, within \+-1.571 \(pi/2\)$"),
], ids=["degrees", "beyond-90", "nan"])
def test_reset_refuses_a_rudder_in_degrees(delta, said):
    pilot = HeadingAutopilot(design_pid(PLANT, dt=0.1, rudder_limit=LIMIT, rudder_rate=RATE))
    with pytest.raises(ValueError, match=said):
        pilot.reset(delta)
    with pytest.raises(ValueError, match=said):  # and at construction
        HeadingAutopilot(pilot.design, delta=delta)


def test_reset_beyond_the_limit_returns_at_the_rate():
    # A ship handed over with 50 deg of rudder to a pilot limited to 35: the rudder starts where it
    # is and the rate limit brings it back, one RATE * dt per step.
    d = design_pid(PLANT, dt=0.1, rudder_limit=LIMIT, rudder_rate=RATE)
    pilot = HeadingAutopilot(d)
    pilot.reset(math.radians(50))
    first = pilot.update(0.0, 0.0, 0.0)
    assert first == pytest.approx(math.radians(50) - RATE * d.dt, abs=1e-12)


def test_rudder_limit_of_90_deg_is_accepted():
    # pi/2 itself is the largest limit: 90 deg of rudder and 90 deg/s of rate are radians still.
    d = design_pid(PLANT, dt=0.1, rudder_limit=math.pi / 2, rudder_rate=math.pi / 2)
    assert (d.rudder_limit, d.rudder_rate) == (math.pi / 2, math.pi / 2)


def test_rudder_never_exceeds_its_limits():
    d = design_pid(PLANT, dt=0.1, rudder_limit=math.radians(20), rudder_rate=RATE)
    run = closed_loop(HeadingAutopilot(d), PLANT, math.radians(60), 200.0)
    delta = run[:, 2]
    assert np.max(np.abs(delta)) <= math.radians(20) + 1e-15
    # Rate limit: consecutive orders differ by at most rate * dt (plus round-off).
    assert np.max(np.abs(np.diff(delta))) <= RATE * 0.1 + 1e-12


def test_the_rate_limit_is_the_steering_gear():
    # The pilot moves its rudder with the one rate limiter, RudderActuator.step of the design's
    # gear (rate and limit): bit for bit the clamp it had of its own (and the C autopilot has),
    # on orders that saturate, ramp and settle, from a start beyond the limit.
    from shipid.rudder import RudderActuator

    d = design_pid(PLANT, dt=0.1, rudder_limit=math.radians(20), rudder_rate=RATE)
    assert isinstance(d.gear, RudderActuator) and d.gear is d.gear
    assert (d.gear.rate_rad_s, d.gear.limit_rad) == (d.rudder_rate, d.rudder_limit)
    pilot = HeadingAutopilot(d, delta=math.radians(50))
    own = math.radians(50)
    rng = np.random.default_rng(3)
    for k in range(2000):
        psi_ref = math.radians(60 if (k // 300) % 2 == 0 else -30)
        psi, r = rng.normal(0.0, 0.5), rng.normal(0.0, 0.05)
        error = math.remainder(psi_ref - psi, 2 * math.pi)
        limited = min(max(d.Kp * error + d.Ki * pilot.integral - d.Kd * r, -d.rudder_limit), d.rudder_limit)
        step = d.rudder_rate * d.dt
        own = min(max(limited, own - step), own + step)
        assert pilot.update(psi_ref, psi, r) == own, k


class FreeIntegral(HeadingAutopilot):
    """The same PID with the integral running during saturation (no anti-windup)."""

    def update(self, psi_ref, psi, r):
        d = self.design
        error = math.remainder(psi_ref - psi, 2 * math.pi)
        self.integral += error * d.dt
        cmd = min(max(d.Kp * error + d.Ki * self.integral - d.Kd * r, -d.rudder_limit), d.rudder_limit)
        self.delta = d.gear.step(self.delta, cmd, d.dt)
        return self.delta


def test_saturated_rudder_does_not_wind_up():
    # A 90 deg course change with a 10 deg rudder saturates for tens of seconds.
    d = design_pid(PLANT, dt=0.1, rudder_limit=math.radians(10), rudder_rate=RATE)
    ref = math.radians(90)
    with_aw = closed_loop(HeadingAutopilot(d), PLANT, ref, 400.0)
    without = closed_loop(FreeIntegral(d), PLANT, ref, 400.0)
    overshoot_aw = math.degrees(with_aw[:, 0].max() - ref)
    overshoot_free = math.degrees(without[:, 0].max() - ref)
    # Conditional integration: 3.2 deg measured (under 4 % of the step; the linear loop's PID
    # zero gives 12 % on a small step); the free integral winds up to about 20 deg.
    assert overshoot_aw < 5.0
    assert overshoot_free > 3 * overshoot_aw
    assert abs(math.degrees(with_aw[-1, 0] - ref)) < 0.1  # settles on the new course


def test_iosystem_equals_update():
    d = design_pid(PLANT, dt=0.1, rudder_limit=LIMIT, rudder_rate=RATE)
    pilot = HeadingAutopilot(d)
    sys = pilot.as_iosystem()
    x = np.zeros(2)
    for k in range(50):
        u = np.array([0.3, 0.01 * k, 0.001 * k])
        expected = pilot.update(*u)
        assert sys._out(0.0, x, u)[0] == pytest.approx(expected, abs=1e-15)
        x = sys._rhs(0.0, x, u)


def test_nomoto_fit_recovers_known_plant():
    # A 10/10-like zigzag of the exact Nomoto plant: the least-squares fit returns K and T.
    dt, n = 0.05, 4000
    t = np.arange(n) * dt
    r = np.zeros(n)
    psi = np.zeros(n)
    delta = np.zeros(n)
    rudder = math.radians(10)
    for k in range(n - 1):
        if psi[k] > math.radians(10):
            rudder = -math.radians(10)
        elif psi[k] < -math.radians(10):
            rudder = math.radians(10)
        delta[k] = rudder
        # Exact zero-order-hold solution of T r' + r = K delta over one step.
        decay = math.exp(-dt / PLANT.T)
        r[k + 1] = r[k] * decay + PLANT.K * rudder * (1 - decay)
        psi[k + 1] = psi[k] + dt * 0.5 * (r[k] + r[k + 1])
    delta[-1] = rudder
    rec = Record(t=t, u=np.ones(n), v=0, r=r, psi=psi, x=t, y=0, delta=delta, n=10,
                 meta=RecordMeta(ship="NOMOTO", lpp=6.0, maneuver="zigzag -10 -10"))
    fit = fit_nomoto(rec)
    # The zero-order-hold fit is exact for this data: round-off only.
    assert fit.K == pytest.approx(PLANT.K, rel=1e-9)
    assert fit.T == pytest.approx(PLANT.T, rel=1e-9)


# ------------------------------------------------------------------------------ with the ship
def test_limits_and_anti_windup_with_the_tank_ship():
    """The KCS of the virtual tank (MMG, rudder held over each 0.1 s interval) under the autopilot:
    a 60 deg course change with a 10 deg rudder limit saturates for tens of seconds."""
    from shipid.autopilot.cosim import TankShip, run_closed_loop
    from shipid.tank import SHIPS

    kcs = SHIPS["kcs"]
    # Nomoto fit of the tank's own 20/20 zigzag (K 0.325 1/s, T 4.15 s at 2.006 m/s).
    d = design_pid(Nomoto(0.325, 4.15), dt=0.1, rudder_limit=math.radians(10), rudder_rate=kcs.rudder_rate)
    ref = math.radians(60)
    ship = TankShip("kcs")
    with_aw = run_closed_loop(ship, HeadingAutopilot(d), ref, 150.0, 0.1)
    free = run_closed_loop(ship, FreeIntegral(d), ref, 150.0, 0.1)
    assert np.max(np.abs(with_aw.delta)) <= math.radians(10) + 1e-15
    assert np.max(np.abs(np.diff(with_aw.delta))) <= kcs.rudder_rate * 0.1 * (1 + 1e-12)
    assert np.sum(np.abs(with_aw.delta) == math.radians(10)) > 100  # saturated > 10 s
    over_aw = math.degrees(with_aw.psi.max() - ref)
    over_free = math.degrees(free.psi.max() - ref)
    # Measured: conditional integration 5.0 deg (8 % of the change; the unsaturated loop gives 24 %
    # on a 20 deg step through the PID zero), the free integral 15.2 deg.
    assert over_aw < 6.0
    assert over_free > 2.5 * over_aw
    assert abs(math.degrees(with_aw.psi[-1] - ref)) < 0.5  # back on the new course
