"""The virtual tank's integrator: fixed-step RK4 of the MMG model under a rudder program.

Per step ``[t, t + dt]`` the program orders a rudder from the state at ``t`` (an open-loop program,
``program.open_loop`` true, is asked for its order at ``t + dt``, so that a replayed rudder series
is followed without a step of lag), the steering gear
(:class:`~shipid.rudder.RudderActuator`) moves the rudder toward it at its rate limit, and the
rudder is taken linear in time over the step (its value at ``t``, the mid-point and ``t + dt``
enter the RK4 stages). The step is :func:`shipid.tank.vessel.rk4_step`, shared with the
steppable :class:`~shipid.tank.vessel.Vessel`. The propeller turns at a constant ``n``, by
default the self-propulsion point at the initial speed (the root of ``X_H + X_P = 0`` in straight
running). The rudder inside the step, the order asked ahead and the decimated output are the
tank's own contract, so this loop is not :func:`shipid.model.stepping.run` (the engine of the
identified models holds one rudder over an interval).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from shipid.conventions import check_steps
from shipid.records.maneuvers import rudder_beyond
from shipid.rudder import PseudoRandom, Replay, RudderActuator
from shipid.records.record import Record, RecordMeta
from shipid.tank.mmg import make_derivative
from shipid.tank.noise import SensorNoise, add_noise
from shipid.tank.propulsion import check_revolutions, self_propulsion_n
from shipid.tank.ships import get_ship
from shipid.tank.vessel import check_bounded, rk4_step

__all__ = ["check_rudder_angle", "RUDDER_HELD_TOLERANCE_RAD", "simulate", "SOURCE",
           "warn_rudder_held"]

SOURCE = "virtual tank (MMG)"

#: Slack of :func:`warn_rudder_held` over the rudder limit (rad, 0.5 deg): a replayed record
#: sailed at the limit carries its rudder sensor's noise beyond it (0.3 deg in a noisy tank turn).
RUDDER_HELD_TOLERANCE_RAD = math.radians(0.5)


def check_rudder_angle(ship, maneuver) -> None:
    """Refuse a zigzag or turning circle whose rudder angle exceeds the ship's rudder limit.

    The steering gear would hold the rudder at the limit, and the record would carry the name of
    a maneuver that was not sailed ("turning 90" sailed at 35 deg).

    Parameters
    ----------
    ship : str, ship dataclass or MMGParameters
    maneuver : Maneuver or str
        A name that does not parse as a maneuver, and kinds without a rudder angle in their name
        (``straight``, ``replay``, ``prbs``, ``other``), pass.

    Raises
    ------
    ValueError
        Naming the maneuver's rudder angle and the ship's limit, deg.
    """
    p = get_ship(ship)
    beyond = rudder_beyond(maneuver, p.rudder_limit)
    if beyond is not None:
        limit = math.degrees(p.rudder_limit)
        raise ValueError(
            f"{p.name}: maneuver {beyond.name!r} orders {abs(beyond.delta0_deg):g} deg of rudder; expected at "
            f"most the ship's rudder limit of {limit:g} deg (the steering gear would stop at {limit:g} deg)"
        )


def warn_rudder_held(ship, program, duration_s: float) -> None:
    """Warn where a Replay or PseudoRandom program may order more rudder than the ship's limit.

    A replay of another ship's rudder, or a pseudo-random amplitude, beyond the limit is sailed
    with the rudder held at the limit (the record's ``delta`` is the actual rudder); their names
    claim no angle, so it is a warning, not an error (:func:`check_rudder_angle`). A Replay is
    judged over the part that ``duration_s`` sails, with :data:`RUDDER_HELD_TOLERANCE_RAD` of
    slack for the sensor noise of a replayed record at the limit; a PseudoRandom by its amplitude,
    the bound of its draws.
    """
    p = get_ship(ship)
    if isinstance(program, Replay):
        sailed = program.t <= program.t[0] + duration_s
        largest, verb = float(np.max(np.abs(program.delta[sailed]))), "orders"
    elif isinstance(program, PseudoRandom):
        largest, verb = program.amplitude_rad, "draws orders"
    else:
        return
    if largest > p.rudder_limit + RUDDER_HELD_TOLERANCE_RAD:
        limit = math.degrees(p.rudder_limit)
        warnings.warn(f"{p.name}: the {type(program).__name__} program {verb} up to "
                      f"{math.degrees(largest):.3g} deg of rudder; the steering gear holds it at the "
                      f"ship's limit of {limit:g} deg (the record's delta is the rudder sailed)",
                      UserWarning, stacklevel=3)


def _resolve_noise(noise):
    if noise is None or noise is False:
        return None
    if noise is True:
        return SensorNoise()
    if isinstance(noise, SensorNoise):
        return noise
    if isinstance(noise, dict):
        return SensorNoise(**noise)
    raise TypeError(f"noise must be None, a bool, a dict or SensorNoise, got {type(noise).__name__}")


def simulate(ship, program, duration_s: float, dt: float = 0.01, output_dt: float = 0.1,
             state0=None, noise=None, seed=None, *, n: float | None = None, delta0: float = 0.0,
             maneuver: str | None = None) -> Record:
    """Simulate a maneuver in the virtual tank.

    Parameters
    ----------
    ship : str, ship dataclass or MMGParameters
        ``"kvlcc2"``, ``"kcs"`` (see :data:`shipid.tank.ships.SHIPS`) or a parameter set.
    program : rudder program
        An object with ``reset(t0, state)`` and ``command(t, state)`` (:mod:`shipid.rudder`).
        It is reset at t = 0 (the first execute).
    duration_s : float
        Simulated time, s.
    dt : float
        Integration step, s.
    output_dt : float
        Sampling step of the record, s; a whole multiple of ``dt``.
    state0 : sequence of 6 floats, optional
        Initial ``(u, v, r, psi, x, y)``; default straight running at the ship's ``u0``.
    noise : None, bool, dict or SensorNoise
        Sensor noise on the recorded channels (True: the default :class:`SensorNoise`).
    seed : int, optional
        Seed of the sensor noise.
    n : float, optional
        Propeller revolutions, 1/s (revolutions per second, not rpm); default
        :func:`self_propulsion_n` at the initial surge speed. A given ``n`` must lie within
        :data:`N_RANGE` times the self-propulsion n at ``u0`` (:func:`check_revolutions`).
    delta0 : float
        Rudder angle at t = 0, rad.
    maneuver : str, optional
        Maneuver name for the record; default the program's own (``program.maneuver.name``).
        Neither it nor the program's own may order more rudder than the ship's rudder limit
        (:func:`check_rudder_angle`).

    Returns
    -------
    Record
        MMG sign convention, channel ``delta`` the actual (rate-limited) rudder; meta.extra holds
        ``n_rps``, ``dt_s``, ``integrator``, ``noise`` (settings or None) and ``seed``.

    Raises
    ------
    ValueError
        For a non-positive or non-finite time, ``output_dt`` not a multiple of ``dt``, a bad
        ``state0``, an implausible ``n`` (e.g. rpm) or a rudder angle beyond the ship's limit.
    """
    p = get_ship(ship)
    for name, value in (("duration_s", duration_s), ("dt", dt), ("output_dt", output_dt)):
        if not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{name} must be a positive time in s, got {value!r}")
    every = int(round(output_dt / dt))
    if every < 1 or abs(every * dt - output_dt) > 1e-9 * output_dt:
        raise ValueError(f"output_dt must be a whole multiple of dt; got output_dt={output_dt!r}, dt={dt!r}")
    check_steps(duration_s, dt, "dt")
    n_steps = int(math.ceil(duration_s / dt - 1e-9))
    n_out = n_steps // every + 1
    if n_out < 2:
        raise ValueError(f"duration_s={duration_s!r} gives fewer than 2 samples at output_dt={output_dt!r}")
    if state0 is None:
        state0 = (p.u0, 0.0, 0.0, 0.0, 0.0, 0.0)
    state0 = tuple(float(s) for s in state0)
    if len(state0) != 6 or not all(math.isfinite(s) for s in state0):
        raise ValueError(f"state0 must be 6 finite numbers (u, v, r, psi, x, y), got {state0!r}")
    if n is None:
        n = self_propulsion_n(p, state0[0])
    else:
        n = check_revolutions(p, n, state0[0])
    program_maneuver = getattr(program, "maneuver", None)
    if program_maneuver is not None:
        check_rudder_angle(p, program_maneuver)
    warn_rudder_held(p, program, duration_s)
    if maneuver is None:
        maneuver = program_maneuver.name if program_maneuver is not None else "other"
    else:
        check_rudder_angle(p, maneuver)
    noise = _resolve_noise(noise)
    f = make_derivative(p, n)
    gear = RudderActuator(p.rudder_rate, p.rudder_limit)
    step = gear.step
    command = program.command
    ahead = bool(getattr(program, "open_loop", False))
    program.reset(0.0, state0)

    out = np.empty((n_out, 7))
    u, v, r, psi, x, y = state0
    delta = float(delta0)
    h = dt
    j = 0
    for k in range(n_out * every - every + 1):
        if k % every == 0:
            out[j] = (u, v, r, psi, x, y, delta)
            j += 1
            if j == n_out:
                break
        t = k * h
        d1 = step(delta, command(t + h if ahead else t, (u, v, r, psi, x, y)), h)
        u, v, r, psi, x, y = rk4_step(f, u, v, r, psi, x, y, delta, d1, h)
        delta = d1
        check_bounded(p.name, u, r, t)

    meta = RecordMeta(
        ship=p.name,
        lpp=p.lpp,
        scale=p.scale,
        source=SOURCE,
        maneuver=maneuver,
        rudder_convention="mmg",
        extra={
            "n_rps": float(n),
            "dt_s": float(dt),
            "integrator": "rk4",
            "rudder_rate_rad_s": float(p.rudder_rate),
            "noise": None if noise is None else noise.to_dict(),
            "seed": None if seed is None else int(seed),
        },
    )
    record = Record(
        t=np.arange(n_out) * (every * dt),
        u=out[:, 0], v=out[:, 1], r=out[:, 2], psi=out[:, 3], x=out[:, 4], y=out[:, 5],
        delta=out[:, 6], n=np.full(n_out, float(n)),
        meta=meta,
        name=f"{p.name} {maneuver} ({SOURCE})",
    )
    if noise is not None:
        record = add_noise(record, noise, seed)
    return record
