"""The identified ship model: three kernel expansions plus the 3-DOF kinematics.

State ``s = (u, v, r, psi, x, y)`` (m/s, m/s, rad/s, rad, m, m), input rudder ``delta`` (rad, MMG
sign). The expansions give the accelerations

    u' = f_u(u, v, r, delta),   v' = f_v(u, v, r, delta),   r' = f_r(u, v, r, delta)

and the kinematics ``psi' = r``, ``x' = u cos psi - v sin psi``, ``y' = u sin psi + v cos psi``.

Time stepping (the contract every FMU reproduces to round-off): over an interval ``[t_k, t_k+1]``
the rudder is held at ``delta_k`` and the state advances by ``n = ceil(H / h - 1e-9)`` equal
sub-steps of ``H / n`` with the model's integrator (``"euler"`` or ``"rk4"``), where ``H`` is the
interval and ``h`` the model's internal step.

Model JSON (``ShipModel.save`` / ``ShipModel.load``)::

    {"format": "shipid-model", "schema_version": 1,
     "ship": str, "lpp_m": float, "scale": float,
     "inputs": ["u", "v", "r", "delta"],
     "outputs": {"u": expansion, "v": expansion, "r": expansion},   # du/dt, dv/dt, dr/dt in SI
     "integrator": {"method": "euler" | "rk4", "dt": float},
     "envelope": {"low": [4 floats], "high": [4 floats]},           # training range of the inputs
     "initial_state": {"u0", "v0", "r0", "psi0", "x0", "y0"},
     "provenance": {...}}

where ``expansion`` is the format of :mod:`shipid.expansion`.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shipid.errors import ModelError
from shipid.expansion import KernelExpansion

FORMAT = "shipid-model"
SCHEMA_VERSION = 1
INPUTS = ("u", "v", "r", "delta")
OUTPUTS = ("u", "v", "r")
INTEGRATORS = ("euler", "rk4")
INITIAL_STATE = ("u0", "v0", "r0", "psi0", "x0", "y0")


def substeps(interval: float, h: float) -> int:
    """Number of equal internal steps for a communication interval (see the module docstring)."""
    return max(1, math.ceil(interval / h - 1e-9))


@dataclass(eq=False)
class ShipModel:
    """A 3-DOF maneuvering model made of three kernel expansions.

    Parameters
    ----------
    expansions : dict
        ``{"u": KernelExpansion, "v": ..., "r": ...}`` predicting du/dt (m/s^2), dv/dt (m/s^2),
        dr/dt (rad/s^2) from inputs ``(u, v, r, delta)`` in SI units.
    ship : str
    lpp : float
        Length between perpendiculars at the model's scale, m.
    scale : float
        Scale ratio of the training records (1.0 = full scale).
    method : {"euler", "rk4"}
        Integrator.
    dt : float
        Internal integration step, s.
    envelope_low, envelope_high : array of 4 floats
        Range of the training inputs (u, v, r, delta); outside it the model extrapolates.
    initial_state : dict
        Default initial state ``u0, v0, r0, psi0, x0, y0`` (SI units).
    provenance : dict
        Records used, settings and scores.
    """

    expansions: dict
    ship: str
    lpp: float
    scale: float = 1.0
    method: str = "rk4"
    dt: float = 0.1
    envelope_low: np.ndarray | None = None
    envelope_high: np.ndarray | None = None
    initial_state: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        if set(self.expansions) != set(OUTPUTS):
            raise ModelError(f"expansions for {sorted(self.expansions)}, expected {list(OUTPUTS)}")
        for name, expansion in self.expansions.items():
            if expansion.n_features != len(INPUTS):
                raise ModelError(
                    f"expansion {name!r} has {expansion.n_features} inputs, expected {len(INPUTS)} {INPUTS}"
                )
        if self.method not in INTEGRATORS:
            raise ModelError(f"integrator {self.method!r}; expected one of {INTEGRATORS}")
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ModelError(f"dt must be a positive step in s, got {self.dt!r}")
        low = np.full(4, -np.inf) if self.envelope_low is None else np.asarray(self.envelope_low, float)
        high = np.full(4, np.inf) if self.envelope_high is None else np.asarray(self.envelope_high, float)
        if low.shape != (4,) or high.shape != (4,):
            raise ModelError("envelope_low/high: expected 4 values each (u, v, r, delta)")
        self.envelope_low, self.envelope_high = low, high
        state = {k: 0.0 for k in INITIAL_STATE}
        state.update({k: float(v) for k, v in self.initial_state.items()})
        unknown = set(state) - set(INITIAL_STATE)
        if unknown:
            raise ModelError(f"initial_state: unknown keys {sorted(unknown)}; expected {INITIAL_STATE}")
        self.initial_state = state
        self._pack()

    def _pack(self):
        """Cache the expansions as arrays for fast single-point evaluation."""
        self._packed = []
        for name in OUTPUTS:
            e = self.expansions[name]
            self._packed.append((e.input_mean, e.input_scale, e.centres, e.weights, e.bias,
                                 e.kernel, e.gamma, e.output_mean, e.output_scale))

    # ------------------------------------------------------------------ dynamics
    def accelerations(self, u: float, v: float, r: float, delta: float) -> np.ndarray:
        """(du/dt, dv/dt, dr/dt) at one point, SI units."""
        x = np.array([u, v, r, delta])
        out = np.empty(3)
        for k, (mean, scale, centres, weights, bias, kernel, gamma, omean, oscale) in enumerate(self._packed):
            z = (x - mean) / scale
            if kernel == "rbf":
                diff = centres - z
                kvec = np.exp(-gamma * np.einsum("ij,ij->i", diff, diff))
            else:
                kvec = centres @ z
            out[k] = omean + oscale * (bias + kvec @ weights)
        return out

    def derivatives(self, state, delta: float) -> np.ndarray:
        """Time derivative of the 6-state at one point."""
        u, v, r, psi = state[0], state[1], state[2], state[3]
        acc = self.accelerations(u, v, r, delta)
        c, s = math.cos(psi), math.sin(psi)
        return np.array([acc[0], acc[1], acc[2], r, u * c - v * s, u * s + v * c])

    def advance(self, state, delta: float, interval: float) -> np.ndarray:
        """The state after ``interval`` seconds with the rudder held at ``delta``."""
        n = substeps(interval, self.dt)
        h = interval / n
        s = np.asarray(state, dtype=float).copy()
        f = self.derivatives
        for _ in range(n):
            if self.method == "euler":
                s = s + h * f(s, delta)
            else:
                k1 = f(s, delta)
                k2 = f(s + 0.5 * h * k1, delta)
                k3 = f(s + 0.5 * h * k2, delta)
                k4 = f(s + h * k3, delta)
                s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return s

    def outside_envelope(self, state, delta: float) -> bool:
        """True when (u, v, r, delta) leaves the training range."""
        x = np.array([state[0], state[1], state[2], delta])
        return bool(np.any(x < self.envelope_low) or np.any(x > self.envelope_high))

    def simulate_rudder(self, t, delta, state0=None) -> np.ndarray:
        """States ``(len(t), 6)`` at the times ``t`` with the rudder ``delta[k]`` held over
        ``[t[k], t[k+1]]`` (open loop, replay of a rudder time series)."""
        t = np.asarray(t, dtype=float)
        delta = np.asarray(delta, dtype=float)
        if t.ndim != 1 or delta.shape != t.shape:
            raise ModelError(f"delta: wrong shape {delta.shape}, expected {t.shape} like t")
        if np.any(np.diff(t) <= 0):
            raise ModelError("t must be strictly increasing")
        if not np.all(np.isfinite(delta)):
            raise ModelError("delta holds NaN or infinity; expected finite rudder angles in rad")
        s = self.state_vector(state0)
        out = np.empty((t.size, 6))
        out[0] = s
        for k in range(t.size - 1):
            s = self.advance(s, delta[k], t[k + 1] - t[k])
            out[k + 1] = s
        return out

    def state_vector(self, state0=None) -> np.ndarray:
        """The initial 6-state from a dict (``u0``...), a sequence, or the model's default."""
        if state0 is None:
            state0 = self.initial_state
        if isinstance(state0, dict):
            merged = dict(self.initial_state)
            merged.update(state0)
            return np.array([float(merged[k]) for k in INITIAL_STATE])
        s = np.asarray(state0, dtype=float).reshape(-1)
        if s.size != 6:
            raise ModelError(f"state0: {s.size} values, expected 6 (u, v, r, psi, x, y)")
        return s

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict:
        """The JSON-ready dictionary of the model format (module docstring)."""
        return {
            "format": FORMAT,
            "schema_version": SCHEMA_VERSION,
            "ship": self.ship,
            "lpp_m": float(self.lpp),
            "scale": float(self.scale),
            "inputs": list(INPUTS),
            "outputs": {k: self.expansions[k].to_dict() for k in OUTPUTS},
            "integrator": {"method": self.method, "dt": float(self.dt)},
            "envelope": {"low": _finite_or_none(self.envelope_low),
                         "high": _finite_or_none(self.envelope_high)},
            "initial_state": dict(self.initial_state),
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, data: dict, where: str = "model") -> "ShipModel":
        """Build from :meth:`to_dict` output; refuses another format, version or shape."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            got = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ModelError(f"{where}: format {got!r}, expected {FORMAT!r}")
        if data.get("schema_version") != SCHEMA_VERSION:
            raise ModelError(
                f"{where}: schema_version {data.get('schema_version')!r}, this shipid reads {SCHEMA_VERSION}"
            )
        if data.get("inputs") != list(INPUTS):
            raise ModelError(f"{where}: inputs {data.get('inputs')!r}, expected {list(INPUTS)}")
        outputs = data.get("outputs")
        if not isinstance(outputs, dict) or set(outputs) != set(OUTPUTS):
            raise ModelError(f"{where}: outputs must be an object with keys {list(OUTPUTS)}")
        try:
            integrator = data["integrator"]
            envelope = data.get("envelope", {})
            return cls(
                expansions={k: KernelExpansion.from_dict(outputs[k], where=f"{where}: outputs.{k}")
                            for k in OUTPUTS},
                ship=data["ship"],
                lpp=float(data["lpp_m"]),
                scale=float(data.get("scale", 1.0)),
                method=integrator["method"],
                dt=float(integrator["dt"]),
                envelope_low=_none_to_inf(envelope.get("low"), -np.inf),
                envelope_high=_none_to_inf(envelope.get("high"), np.inf),
                initial_state=data.get("initial_state", {}),
                provenance=data.get("provenance", {}),
            )
        except KeyError as err:
            raise ModelError(f"{where}: missing key {err}") from None

    def save(self, path: str | Path) -> Path:
        """Write the model JSON; returns the path."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1), encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: str | Path) -> "ShipModel":
        """Read a model JSON file."""
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as err:
            raise ModelError(f"{path}: cannot read a model JSON ({err})") from None
        return cls.from_dict(data, where=str(path))


def _finite_or_none(values) -> list:
    return [float(v) if np.isfinite(v) else None for v in values]


def _none_to_inf(values, fill):
    if values is None:
        return None
    return np.array([fill if v is None else float(v) for v in values])
