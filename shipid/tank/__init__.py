"""The virtual tank: MMG 3-DOF simulators of the KVLCC2 L7 model and the KCS, producing Records.

A source of records and a truth for tests, nothing more: identification code never imports it.

Examples
--------
>>> from shipid.tank import run_maneuver
>>> rec = run_maneuver("kvlcc2", "turning -35", duration_s=20.0)
>>> rec.meta.ship, rec.meta.maneuver, rec.meta.rudder_convention
('KVLCC2', 'turning -35', 'mmg')
>>> bool(rec.r[-1] > 0)                 # 35 deg to starboard: turning to starboard
True
"""
from __future__ import annotations

from shipid.records.maneuvers import Maneuver
from shipid.rudder import program_from_maneuver
from shipid.tank.noise import HSVA_NOISE, SensorNoise, add_noise, estimate_noise
from shipid.tank.parameters import MMGParameters
from shipid.tank.propulsion import self_propulsion_n
from shipid.tank.ships import KCS, KVLCC2L7, SHIPS, get_ship
from shipid.tank.simulator import SOURCE, check_rudder_angle, simulate

__all__ = [
    "HSVA_NOISE",
    "SHIPS",
    "SOURCE",
    "KCS",
    "KVLCC2L7",
    "MMGParameters",
    "SensorNoise",
    "add_noise",
    "estimate_noise",
    "default_duration",
    "get_ship",
    "run_maneuver",
    "self_propulsion_n",
    "simulate",
]

def default_duration(ship, maneuver) -> float:
    """A duration (s) long enough for the maneuver's metrics, in units of ``L / U0``.

    Turning circle: ``1.25 (16 + 120 / delta0) L / U0`` (delta0 in deg), which passes the
    360 deg heading change with 25 % margin: both ships of the tank turn through 360 deg in
    18.0-18.8 L/U0 at 35 deg, 21.3-21.7 at 20 deg, 27.9-28.2 at 10 deg and 37.6-38.6 at 5 deg.
    Zigzag delta0/psi_sw: ``1.1 (12 + 0.6 psi_sw + 60 / delta0) L / U0``, which holds at least
    four overshoots (the fourth heading peak after the first execute comes at 13.8-21.8 L/U0
    over 5/5 ... 35/5 for both ships). Other maneuvers: ``20 L / U0``.

    Parameters
    ----------
    ship : str, ship dataclass or MMGParameters
    maneuver : Maneuver or str
    """
    p = get_ship(ship)
    m = maneuver if isinstance(maneuver, Maneuver) else Maneuver.parse(maneuver)
    unit = p.lpp / p.u0
    delta0 = max(abs(m.delta0_deg), 1.0)
    if m.kind == "zigzag":
        return 1.1 * unit * (12.0 + 0.6 * abs(m.psi_sw_deg) + 60.0 / delta0)
    if m.kind == "turning":
        return 1.25 * unit * (16.0 + 120.0 / delta0)
    return 20.0 * unit


def run_maneuver(ship_name, maneuver_name, duration_s: float | None = None, noise=False,
                 seed=0, dt: float = 0.01, output_dt: float = 0.1, *,
                 pull_out_after_s: float | None = None, state0=None, n: float | None = None):
    """Simulate a SIMMAN-named maneuver of a registered ship.

    Parameters
    ----------
    ship_name : str
        ``"kvlcc2"`` or ``"kcs"`` (or any ship :func:`get_ship` accepts).
    maneuver_name : str or Maneuver
        ``"zigzag -20 -20"`` (starboard first), ``"zigzag 10 10"`` (port first),
        ``"turning -35"`` (starboard), ``"straight"``.
    duration_s : float, optional
        Default :func:`default_duration`.
    noise : bool, dict or SensorNoise
        Sensor noise (False: none).
    seed : int
        Seed of the sensor noise.
    dt, output_dt : float
        Integration and sampling steps, s.
    pull_out_after_s : float, optional
        Pull-out time of a turning circle, s.
    state0 : sequence of 6 floats, optional
    n : float, optional
        Propeller revolutions, 1/s, not rpm (default: self-propulsion point); see
        :func:`shipid.tank.propulsion.check_revolutions`.

    Returns
    -------
    Record

    Raises
    ------
    ValueError
        For an unknown maneuver, a rudder angle beyond the ship's rudder limit
        (``"turning 90"``; :func:`check_rudder_angle`), or an implausible ``n``.
    """
    m = maneuver_name if isinstance(maneuver_name, Maneuver) else Maneuver.parse(maneuver_name)
    check_rudder_angle(ship_name, m)
    program = program_from_maneuver(m, pull_out_after_s=pull_out_after_s)
    if duration_s is None:
        duration_s = default_duration(ship_name, m)
    return simulate(ship_name, program, duration_s, dt=dt, output_dt=output_dt, state0=state0,
                    noise=noise, seed=seed if noise else None, n=n, maneuver=m.name)
