"""A heading autopilot designed with python-control on a Nomoto model of the ship.

Design chain:

1. :func:`fit_nomoto` identifies the first-order Nomoto model ``T r' + r = K delta`` (rudder to
   yaw rate, MMG sign) from any record, measured or simulated, by least squares on the smoothed
   yaw acceleration.
2. :func:`design_pid` places the closed-loop poles of the PID loop on the Nomoto plant
   ``psi / delta = K / (s (T s + 1))`` at ``(s^2 + 2 zeta wn s + wn^2)(s + wn / 10)`` (Fossen,
   Handbook of Marine Craft Hydrodynamics and Motion Control, 2011, sec. 15.3): the stated design
   rule. Derivative action acts on the measured yaw rate, so a heading step gives no rudder kick.
3. :class:`HeadingAutopilot` runs the design at the co-simulation step: discrete PID (integral by
   forward Euler), rudder saturation and rate limit, and anti-windup by conditional integration
   (the integral freezes while the rudder order is saturated in the direction that would grow it).

:meth:`AutopilotDesign.margins` reports the gain and phase margins of the loop discretised at the
co-simulation step (plant by zero-order hold, controller by its own difference equation).
"""
from __future__ import annotations

import functools
import math
import warnings
from dataclasses import asdict, dataclass, field

import control
import numpy as np

from shipid.conventions import MAX_RUDDER_RAD
from shipid.records.record import Record
from shipid.rudder import RudderActuator

__all__ = ["AutopilotDesign", "design_pid", "fit_nomoto", "HeadingAutopilot",
           "MAX_RUDDER_LIMIT_RAD", "MAX_RUDDER_RATE_RAD_S", "Nomoto"]

#: Largest rudder limit (rad) and rudder rate (rad/s) a design accepts: 90 deg and 90 deg/s. A
#: rudder turns at most 35-45 deg either side, and steering gears turn it at 2.3 deg/s at full
#: scale (SOLAS: 35 deg to 30 deg the other side in 28 s), 14-16 deg/s for the tank's Froude-scaled
#: models; a limit or a rate in degrees (35, 2.32, 14.28) lies beyond.
MAX_RUDDER_LIMIT_RAD = MAX_RUDDER_RAD
MAX_RUDDER_RATE_RAD_S = math.pi / 2


def _degrees_hint(value: float, high: float, unit: str) -> str:
    """The hint for an angle (``unit`` "rad") or rate ("rad/s") ``value`` beyond ``high``: degrees
    only where the value in radians would be a sensible one, from 3 on; "" within ``high``."""
    magnitude = abs(value)
    if not (math.isfinite(value) and magnitude > high):
        return ""
    deg = "degrees" if unit == "rad" else "deg/s"
    if 3 <= magnitude and math.radians(magnitude) <= high:
        return f"; {value:g} looks like {deg} (math.radians({value:g}) = {math.radians(value):.3g})"
    return f"; {value:g} {unit} is beyond {math.degrees(high):g} {'deg' if unit == 'rad' else 'deg/s'}"


def _check_steering(rudder_limit: float, rudder_rate: float) -> None:
    """Refuse a rudder limit or rate that is not positive, not finite or looks like degrees."""
    for name, value, high, unit in (("rudder_limit", rudder_limit, MAX_RUDDER_LIMIT_RAD, "rad"),
                                    ("rudder_rate", rudder_rate, MAX_RUDDER_RATE_RAD_S, "rad/s")):
        if not (math.isfinite(value) and 0 < value <= high):
            hint = _degrees_hint(value, high, unit) if value > 0 else ""  # -35 is no "-0.611 rad"
            raise ValueError(f"{name} {value!r}; expected a {name.replace('_', ' ')} in {unit}, in "
                             f"(0, {high:.4g}] (pi/2){hint}")


@dataclass(frozen=True)
class Nomoto:
    """First-order Nomoto model ``T r' + r = K delta``.

    Attributes
    ----------
    K : float
        Rudder gain, 1/s (yaw rate per rad of rudder, MMG sign: positive to starboard).
    T : float
        Time constant, s.
    """

    K: float
    T: float

    def transfer_function(self) -> control.TransferFunction:
        """Rudder (rad) to heading (rad): ``K / (s (T s + 1))``."""
        return control.tf([self.K], [self.T, 1.0, 0.0], inputs="delta", outputs="psi")


def fit_nomoto(record: Record, *, skip_s: float = 0.0) -> Nomoto:
    """Least-squares Nomoto ``(K, T)`` from a record's yaw rate and rudder.

    Fits the zero-order-hold form of ``T r' + r = K delta`` on a uniform grid,
    ``r[k+1] = a r[k] + b delta[k]``, so that ``T = -dt / ln a`` and ``K = b / (1 - a)``; no
    differentiation of the measured yaw rate is needed. A record with a non-uniform time step is
    first interpolated linearly onto its median step. A zigzag (rich in both terms) suits it best;
    ``skip_s`` drops the start of the record.

    Raises
    ------
    ValueError
        If fewer than 10 samples remain, or the fit has no positive time constant (a record
        without yaw dynamics).
    """
    keep = record.t >= record.t[0] + skip_s
    t, r, delta = record.t[keep], record.r[keep], record.delta[keep]
    if t.size < 10:
        raise ValueError(f"{record.label}: {t.size} samples after skip_s; expected at least 10")
    dt = float(np.median(np.diff(t)))
    if np.ptp(np.diff(t)) > 0.01 * dt:
        grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
        r, delta, t = np.interp(grid, t, r), np.interp(grid, t, delta), grid
    A = np.column_stack([r[:-1], delta[:-1]])
    (a, b), *_ = np.linalg.lstsq(A, r[1:], rcond=None)
    if not 0 < a < 1:
        raise ValueError(
            f"{record.label}: fitted r[k+1] = {a:.4g} r[k] + {b:.3g} delta[k] has no positive time "
            "constant; expected a maneuver with yaw dynamics (e.g. a zigzag)"
        )
    return Nomoto(K=float(b / (1.0 - a)), T=float(-dt / math.log(a)))


@dataclass(frozen=True)
class AutopilotDesign:
    """PID heading autopilot gains and limits.

    ``delta = Kp e + Ki integral(e) - Kd r`` with ``e = psi_ref - psi`` wrapped to (-pi, pi].

    Attributes
    ----------
    Kp : float
        Proportional gain, rad of rudder per rad of heading error.
    Ki : float
        Integral gain, 1/s.
    Kd : float
        Derivative gain on the measured yaw rate, s.
    dt : float
        Controller (co-simulation) step, s.
    rudder_limit : float
        Rudder saturation, rad, in (0, pi/2].
    rudder_rate : float
        Rudder rate limit, rad/s, in (0, pi/2]; either beyond pi/2 is refused (ValueError) as
        degrees given where radians are expected.
    wn, zeta : float
        Design natural frequency (rad/s) and damping of the dominant closed-loop poles.
    nomoto : Nomoto
        The plant model the gains were placed on.
    """

    Kp: float
    Ki: float
    Kd: float
    dt: float
    rudder_limit: float
    rudder_rate: float
    wn: float
    zeta: float
    nomoto: Nomoto

    def __post_init__(self):
        _check_steering(self.rudder_limit, self.rudder_rate)

    @functools.cached_property
    def gear(self) -> RudderActuator:
        """The steering gear of the design (``rudder_rate``, ``rudder_limit``): the one rate
        limiter, :meth:`shipid.rudder.RudderActuator.step`, that :meth:`HeadingAutopilot.update`
        moves its rudder with."""
        return RudderActuator(self.rudder_rate, self.rudder_limit)

    def gains(self) -> dict:
        """The gains and design settings as plain numbers (for reports and JSON)."""
        data = asdict(self)
        data["nomoto"] = asdict(self.nomoto)
        return data

    def controller_tf(self, filter_s: float | None = None) -> control.TransferFunction:
        """Continuous PID from heading error to rudder, derivative filtered by ``filter_s``."""
        tf = filter_s if filter_s is not None else self.dt
        s = control.tf("s")
        return self.Kp + self.Ki / s + self.Kd * s / (tf * s + 1)

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of the continuous loop with the Nomoto plant (derivative on yaw rate)."""
        K, T = self.nomoto.K, self.nomoto.T
        return np.roots([T, 1.0 + K * self.Kd, K * self.Kp, K * self.Ki])

    def discrete_loop(self) -> control.TransferFunction:
        """Loop transfer ``C(z) P(z)`` at the step ``dt`` (plant by zero-order hold).

        The controller is its difference equation: ``Kp + Ki dt z / (z - 1)`` on the error, and
        ``Kd (z - 1) / (dt z)`` (backward difference of heading) standing for the yaw-rate
        feedback, all in one loop broken at the rudder.
        """
        P = control.sample_system(self.nomoto.transfer_function(), self.dt, method="zoh")
        z = control.tf([1.0, 0.0], [1.0], self.dt)
        C = self.Kp + self.Ki * self.dt * z / (z - 1) + self.Kd * (z - 1) / (self.dt * z)
        return C * P

    def margins(self) -> dict:
        """Gain margin (dB), phase margin (deg) and their crossover frequencies (rad/s)."""
        with warnings.catch_warnings():
            # python-control says when it falls back to its frequency-response method: expected.
            warnings.filterwarnings("ignore", message="stability_margins: Falling back")
            gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(self.discrete_loop())
        return {
            "gain_margin_db": float(20 * math.log10(gm)) if np.isfinite(gm) and gm > 0 else math.inf,
            "phase_margin_deg": float(pm),
            "phase_crossover_rad_s": float(wpc) if np.isfinite(wpc) else None,
            "gain_crossover_rad_s": float(wgc),
        }

    def bode_plot(self, path) -> None:
        """Write the Bode plot of the discrete loop, with its margins, to a PNG."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from shipid.evaluation.plotting import save_png

        fig = plt.figure(figsize=(7, 6))
        omega = np.logspace(-3, math.log10(math.pi / self.dt) - 1e-3, 400)
        control.bode_plot(self.discrete_loop(), omega, display_margins=True, dB=True)
        plt.suptitle("Heading autopilot loop C(z) P(z) (Nomoto K = %.3g 1/s, T = %.3g s)"
                     % (self.nomoto.K, self.nomoto.T))
        save_png(fig, path)


def design_pid(nomoto: Nomoto, *, dt: float, rudder_limit: float, rudder_rate: float,
               wn: float | None = None, zeta: float = 0.9) -> AutopilotDesign:
    """Place the PID loop's poles at ``(s^2 + 2 zeta wn s + wn^2)(s + wn / 10)``.

    With the plant ``K / (s (T s + 1))`` and ``delta = Kp e + Ki int(e) - Kd r`` the closed-loop
    characteristic polynomial is ``T s^3 + (1 + K Kd) s^2 + K Kp s + K Ki``; matching it gives

        Kp = T wn^2 (1 + zeta / 5) / K,  Kd = (T wn (2 zeta + 0.1) - 1) / K,  Ki = T wn^3 / (10 K).

    Parameters
    ----------
    nomoto : Nomoto
    dt : float
        Controller step, s.
    rudder_limit, rudder_rate : float
        Rudder saturation (rad, in (0, pi/2]; ``math.radians(35)`` = 0.611) and rate limit
        (rad/s, in (0, pi/2]).
    wn : float, optional
        Natural frequency, rad/s; default ``1 / T`` bounded so that the discrete loop keeps
        ``wn dt <= 0.1``.
    zeta : float
        Damping ratio of the dominant poles.

    Raises
    ------
    ValueError
        If the plant has no positive time constant or gain, ``dt`` is not positive, the rudder
        limit or rate is not positive or is beyond pi/2 (degrees given where radians are
        expected: :data:`MAX_RUDDER_LIMIT_RAD`, :data:`MAX_RUDDER_RATE_RAD_S`), or ``wn`` is too
        slow for a positive ``Kd``.
    """
    if not (nomoto.T > 0 and nomoto.K != 0):
        raise ValueError(f"need T > 0 and K != 0, got {nomoto}")
    if not dt > 0:
        raise ValueError(f"dt must be a positive step in s, got {dt!r}")
    _check_steering(rudder_limit, rudder_rate)
    if wn is None:
        wn = min(1.0 / nomoto.T, 0.1 / dt)
    K, T = nomoto.K, nomoto.T
    Kd = (T * wn * (2 * zeta + 0.1) - 1.0) / K
    if Kd < 0:
        raise ValueError(
            f"wn = {wn:.3g} rad/s is too slow for T = {T:.3g} s (negative Kd); "
            f"expected wn > {1 / (T * (2 * zeta + 0.1)):.3g} rad/s"
        )
    return AutopilotDesign(
        Kp=T * wn**2 * (1 + zeta / 5) / K,
        Ki=T * wn**3 / (10 * K),
        Kd=Kd,
        dt=float(dt),
        rudder_limit=float(rudder_limit),
        rudder_rate=float(rudder_rate),
        wn=float(wn),
        zeta=float(zeta),
        nomoto=nomoto,
    )


def _check_rudder_start(delta) -> float:
    """The autopilot's starting rudder (rad) as a float; refused if not finite or beyond pi/2."""
    delta = float(delta)
    if not (math.isfinite(delta) and abs(delta) <= MAX_RUDDER_LIMIT_RAD):
        raise ValueError(f"delta {delta!r}; expected the rudder angle in rad, within "
                         f"+-{MAX_RUDDER_LIMIT_RAD:.4g} (pi/2){_degrees_hint(delta, MAX_RUDDER_LIMIT_RAD, 'rad')}")
    return delta


@dataclass
class HeadingAutopilot:
    """The discrete PID of an :class:`AutopilotDesign`, one :meth:`update` per step ``dt``.

    Attributes
    ----------
    design : AutopilotDesign
    integral : float
        Integral of the heading error, rad s.
    delta : float
        Last rudder order after saturation and rate limit, rad.
    """

    design: AutopilotDesign
    integral: float = 0.0
    delta: float = 0.0
    saturated_steps: int = field(default=0)

    def __post_init__(self):
        self.delta = _check_rudder_start(self.delta)

    def reset(self, delta: float = 0.0) -> None:
        """Start again with a zero integral and the rudder at ``delta`` (rad).

        The rudder may start beyond the design's limit (a ship handed over in a hard turn): the
        rate limit then brings it back. Beyond pi/2, or not finite, it is refused.
        """
        self.delta = _check_rudder_start(delta)
        self.integral = 0.0
        self.saturated_steps = 0

    def update(self, psi_ref: float, psi: float, r: float) -> float:
        """The rudder order (rad) for this step from the heading reference and measurements."""
        d = self.design
        error = math.remainder(psi_ref - psi, 2 * math.pi)
        unlimited = d.Kp * error + d.Ki * self.integral - d.Kd * r
        limited = min(max(unlimited, -d.rudder_limit), d.rudder_limit)
        saturated = limited != unlimited
        # Conditional integration: freeze the integral while saturation would make it grow.
        if not (saturated and error * unlimited > 0):
            self.integral += error * d.dt
        else:
            self.saturated_steps += 1
        self.delta = d.gear.step(self.delta, limited, d.dt)
        return self.delta

    def as_iosystem(self) -> control.NonlinearIOSystem:
        """The same controller as a discrete python-control system with named signals.

        States ``integral, delta``; inputs ``psi_ref, psi, r``; output ``delta_cmd``, the
        order :meth:`update` returns for these inputs (direct feedthrough).
        """
        design = self.design
        pilot = HeadingAutopilot(design)  # one controller, put in each call's state (x)

        def at(x):
            pilot.integral, pilot.delta = float(x[0]), float(x[1])
            return pilot

        def update(t, x, u, params):
            at(x).update(u[0], u[1], u[2])
            return np.array([pilot.integral, pilot.delta])

        def output(t, x, u, params):
            return np.array([at(x).update(u[0], u[1], u[2])])

        return control.nlsys(
            update, output, states=["integral", "delta"], inputs=["psi_ref", "psi", "r"],
            outputs=["delta_cmd"], dt=design.dt, name="autopilot",
        )
