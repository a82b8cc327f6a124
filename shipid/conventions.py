"""The conventions of shipid, defined once: the state and channel names, their units, and the
limits that every simulation keeps.

The state of every simulation is :data:`STATE` ``(u, v, r, psi, x, y)``: surge and sway speed
(m/s), yaw rate (rad/s), heading (rad), north and east position (m), in the MMG axes (rudder
``delta`` positive turns the ship to starboard). A model's regressors take :data:`INPUTS`
``(u, v, r, delta)`` and predict the accelerations of :data:`OUTPUTS` ``(u, v, r)``
(``du/dt``, ``dv/dt`` in m/s^2, ``dr/dt`` in rad/s^2); the model JSON's validator
(:mod:`shipid_common.model_format`, which fmu_builder shares and which may not import shipid)
holds the input and output names, and they are imported from it here.

:data:`MAX_RUDDER_RAD` bounds a rudder angle (90 deg): a larger one is degrees given where
radians are expected. :data:`MAX_STEPS` bounds the time steps of one simulation (a model's, the
virtual tank's or a co-simulation's): a step of 1e-9 s or a duration of 1e12 s is a mistake of units, not a
maneuver, and would otherwise run for days. :func:`check_steps` refuses such a simulation before
it starts.
"""
from __future__ import annotations

import math

from shipid.errors import ModelError
from shipid_common.model_format import INITIAL_STATE, INPUTS, OUTPUTS

__all__ = ["INITIAL_STATE", "INPUTS", "MAX_RUDDER_RAD", "MAX_STEPS", "OUTPUTS", "STATE",
           "STATE_UNITS", "UNITS", "check_steps"]

#: The state of every simulation, in this order (MMG axes).
STATE = ("u", "v", "r", "psi", "x", "y")
#: SI unit of each state channel.
STATE_UNITS = {"u": "m/s", "v": "m/s", "r": "rad/s", "psi": "rad", "x": "m", "y": "m"}
#: SI unit of every channel of a record and a model: the states, the rudder and the propeller.
UNITS = {**STATE_UNITS, "delta": "rad", "n": "1/s", "t": "s"}

#: Largest rudder angle either side, rad (90 deg): no rudder turns further, so a larger angle is
#: one in degrees.
MAX_RUDDER_RAD = math.pi / 2

#: Most time steps one simulation may take (10 million): a Python simulation steps some 10^5 times
#: a second, so more is a mistake of units (``--dt 1e-9``, ``--duration 1e12``), not a maneuver.
MAX_STEPS = 10_000_000


def check_steps(duration: float, step: float, what: str = "--dt", unit_step: float | None = None) -> int:
    """Refuse a simulation whose step is longer than its duration or that would take more than
    :data:`MAX_STEPS` steps; returns the number of steps.

    Parameters
    ----------
    duration : float
        Simulated time, s.
    step : float
        The output (communication) step, s, named ``what`` in the message.
    what : str
        The option or parameter that gave ``step``.
    unit_step : float, optional
        The model's internal step, s, when it is finer than ``step`` (each output step is split
        into internal steps of at most this).

    Raises
    ------
    ModelError
        With the step, the duration and the bound.

    Examples
    --------
    >>> check_steps(100.0, 0.1)
    1000
    >>> check_steps(100.0, 1e9)
    Traceback (most recent call last):
    ...
    shipid.errors.ModelError: --dt 1e+09 s is longer than the maneuver (100 s); expected a step of at most the duration
    """
    if not (math.isfinite(duration) and duration > 0 and math.isfinite(step) and step > 0):
        raise ModelError(f"{what} {step!r} s over a duration of {duration!r} s; expected two "
                         "positive finite times")
    if step > duration:
        raise ModelError(f"{what} {step:g} s is longer than the maneuver ({duration:g} s); "
                         "expected a step of at most the duration")
    finest = min(step, unit_step) if unit_step else step
    steps = duration / finest
    if steps > MAX_STEPS:
        raise ModelError(
            f"{duration:g} s in steps of {finest:g} s is {steps:.3g} steps; expected at most "
            f"{MAX_STEPS:,} (a longer {what} or a shorter duration)")
    return int(math.ceil(steps - 1e-9))
