"""Read and check a shipid model JSON without importing shipid.

The model JSON (written by ``shipid.model.ShipModel.save``) is the only contract between shipid
and fmu_builder. This module checks every number the generated C code will bake in: shapes,
finiteness, positive scales, known kernels and integrators, the exponents of the optional
polynomial terms (``monomials``: non-negative integers, total degree >= 1, with one
``monomial_weights`` entry each; absent or empty = none, so older model files stay valid), so
that the C side never sees a malformed model.
"""
from __future__ import annotations

import hashlib
import json
import math
import uuid
from dataclasses import dataclass, field
from pathlib import Path

FORMAT = "shipid-model"
SCHEMA_VERSION = 1
EXPANSION_FORMAT = "shipid-kernel-expansion"
INPUTS = ("u", "v", "r", "delta")
OUTPUTS = ("u", "v", "r")
KERNELS = ("rbf", "linear")
INTEGRATORS = ("euler", "rk4")
INITIAL_STATE = ("u0", "v0", "r0", "psi0", "x0", "y0")


class ModelJSONError(ValueError):
    """A model JSON file is not a shipid model that fmu_builder can compile."""


@dataclass(frozen=True)
class Expansion:
    """One kernel expansion's numbers, as plain Python floats.

    Attributes
    ----------
    centres : list of list of float
        ``M`` rows of 4 standardised inputs.
    weights : list of float
    bias, gamma, output_mean, output_scale : float
    kernel : {"rbf", "linear"}
    input_mean, input_scale : list of float
        4 values each (u, v, r, delta), scale > 0.
    estimator : str
    noise_variance : float or None
    sigma : list of list of float or None
        ``(1 + P + M) x (1 + P + M)`` posterior covariance of
        ``[bias, monomial_weights, weights]``.
    monomials : list of list of int
        ``P`` rows of 4 non-negative integer exponents over the standardised inputs, each of
        total degree >= 1 (the polynomial part of the basis; empty when the model has none).
    monomial_weights : list of float
        ``P`` weights of the monomials.
    """

    centres: list
    weights: list
    bias: float
    kernel: str
    gamma: float
    input_mean: list
    input_scale: list
    output_mean: float
    output_scale: float
    estimator: str
    noise_variance: float | None
    sigma: list | None
    monomials: list = field(default_factory=list)
    monomial_weights: list = field(default_factory=list)

    @property
    def n_vectors(self) -> int:
        """Number of relevance or support vectors M."""
        return len(self.centres)

    @property
    def n_monomials(self) -> int:
        """Number of polynomial basis functions P."""
        return len(self.monomials)

    @property
    def n_basis(self) -> int:
        """Number of weighted basis functions 1 + P + M (the size of ``sigma``)."""
        return 1 + self.n_monomials + self.n_vectors

    @property
    def max_exponent(self) -> int:
        """Largest single exponent of the monomials (0 without a polynomial part)."""
        return max((e for row in self.monomials for e in row), default=0)

    @property
    def has_variance(self) -> bool:
        """True for an RVR expansion carrying ``sigma`` and ``noise_variance``."""
        return self.sigma is not None and self.noise_variance is not None


@dataclass(frozen=True)
class ModelData:
    """The checked content of a model JSON.

    Attributes
    ----------
    path : Path or None
    text : str
        The file's text as read (shipped unchanged in ``resources/model.json``).
    ship : str
    lpp : float
        Length between perpendiculars, m.
    scale : float
    expansions : dict
        ``{"u": Expansion, "v": ..., "r": ...}``.
    method : {"euler", "rk4"}
    dt : float
        Internal step, s.
    envelope_low, envelope_high : list of float
        4 values each; ``-inf``/``inf`` where the JSON has null.
    initial_state : dict
        ``u0 v0 r0 psi0 x0 y0``.
    provenance : dict
    sha256 : str
        Hash of the canonical JSON (sorted keys, no whitespace): the model's identity.
    """

    path: Path | None
    text: str
    ship: str
    lpp: float
    scale: float
    expansions: dict
    method: str
    dt: float
    envelope_low: list
    envelope_high: list
    initial_state: dict
    provenance: dict = field(default_factory=dict)
    sha256: str = ""

    @property
    def token(self) -> str:
        """GUID / instantiation token ``{xxxxxxxx-...}`` derived from the model's content."""
        return "{" + str(uuid.UUID(bytes=bytes.fromhex(self.sha256[:32]))) + "}"

    @property
    def max_vectors(self) -> int:
        """Largest number of vectors of the three expansions."""
        return max(e.n_vectors for e in self.expansions.values())

    @property
    def max_basis(self) -> int:
        """Largest number of weighted basis functions ``1 + P + M`` of the three expansions."""
        return max(e.n_basis for e in self.expansions.values())


def _number(value, where: str, finite: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelJSONError(f"{where}: expected a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if finite and not math.isfinite(value):
        raise ModelJSONError(f"{where}: expected a finite number, got {value!r}")
    return value


def _vector(value, n: int | None, where: str) -> list:
    if not isinstance(value, list):
        raise ModelJSONError(f"{where}: expected a list of numbers, got {type(value).__name__}")
    if n is not None and len(value) != n:
        raise ModelJSONError(f"{where}: {len(value)} values, expected {n}")
    return [_number(v, f"{where}[{i}]") for i, v in enumerate(value)]


def _matrix(value, rows: int, cols: int, where: str) -> list:
    if not isinstance(value, list) or len(value) != rows:
        got = len(value) if isinstance(value, list) else type(value).__name__
        raise ModelJSONError(f"{where}: {got} rows, expected {rows}")
    return [_vector(row, cols, f"{where}[{i}]") for i, row in enumerate(value)]


def _exponents(value, where: str) -> list:
    if not isinstance(value, list) or len(value) != len(INPUTS):
        got = f"{len(value)} values" if isinstance(value, list) else type(value).__name__
        raise ModelJSONError(f"{where}: {got}, expected {len(INPUTS)} exponents (u, v, r, delta)")
    row = []
    for i, e in enumerate(value):
        if isinstance(e, float) and e.is_integer():
            e = int(e)
        if isinstance(e, bool) or not isinstance(e, int) or e < 0:
            raise ModelJSONError(f"{where}[{i}]: {e!r}, expected a non-negative integer exponent")
        row.append(e)
    if sum(row) < 1:
        raise ModelJSONError(f"{where}: {row}, expected a total degree >= 1 (the bias is the constant term)")
    return row


def _monomials(data, where: str) -> tuple[list, list]:
    monomials = data.get("monomials") or []
    weights = data.get("monomial_weights") or []
    if not isinstance(monomials, list):
        raise ModelJSONError(f"{where}.monomials: expected a list of exponent rows, got {type(monomials).__name__}")
    rows = [_exponents(row, f"{where}.monomials[{p}]") for p, row in enumerate(monomials)]
    return rows, _vector(weights, len(rows), f"{where}.monomial_weights")


def _expansion(data, where: str) -> Expansion:
    if not isinstance(data, dict):
        raise ModelJSONError(f"{where}: expected an object, got {type(data).__name__}")
    if data.get("format") != EXPANSION_FORMAT:
        raise ModelJSONError(f"{where}: format {data.get('format')!r}, expected {EXPANSION_FORMAT!r}")
    if data.get("schema_version") != SCHEMA_VERSION:
        raise ModelJSONError(
            f"{where}: schema_version {data.get('schema_version')!r}, fmu_builder reads {SCHEMA_VERSION}")
    required = ("kernel", "gamma", "centres", "weights", "bias", "input_mean", "input_scale",
                "output_mean", "output_scale")
    missing = [k for k in required if k not in data]
    if missing:
        raise ModelJSONError(f"{where}: missing keys {missing}")
    kernel = data["kernel"]
    if kernel not in KERNELS:
        raise ModelJSONError(f"{where}.kernel: {kernel!r}, expected one of {KERNELS}")
    weights = _vector(data["weights"], None, f"{where}.weights")
    m = len(weights)
    centres = _matrix(data["centres"], m, len(INPUTS), f"{where}.centres")
    input_scale = _vector(data["input_scale"], len(INPUTS), f"{where}.input_scale")
    if any(s <= 0 for s in input_scale):
        raise ModelJSONError(f"{where}.input_scale: {input_scale}, expected positive values")
    output_scale = _number(data["output_scale"], f"{where}.output_scale")
    if output_scale <= 0:
        raise ModelJSONError(f"{where}.output_scale: {output_scale!r}, expected a positive number")
    monomials, monomial_weights = _monomials(data, where)
    n_basis = 1 + len(monomials) + m
    sigma = data.get("sigma")
    noise = data.get("noise_variance")
    if sigma is not None:
        sigma = _matrix(sigma, n_basis, n_basis, f"{where}.sigma")
    if noise is not None:
        noise = _number(noise, f"{where}.noise_variance")
        if noise < 0:
            raise ModelJSONError(f"{where}.noise_variance: {noise!r}, expected >= 0")
    if _number(data["gamma"], f"{where}.gamma") < 0:
        raise ModelJSONError(f"{where}.gamma: {data['gamma']!r}, expected a kernel width >= 0")
    return Expansion(
        centres=centres, weights=weights, bias=_number(data["bias"], f"{where}.bias"),
        kernel=kernel, gamma=_number(data["gamma"], f"{where}.gamma"),
        input_mean=_vector(data["input_mean"], len(INPUTS), f"{where}.input_mean"),
        input_scale=input_scale,
        output_mean=_number(data["output_mean"], f"{where}.output_mean"),
        output_scale=output_scale, estimator=str(data.get("estimator", "")),
        noise_variance=noise, sigma=sigma, monomials=monomials, monomial_weights=monomial_weights,
    )


def _envelope(values, fill: float, where: str) -> list:
    if values is None:
        return [fill] * len(INPUTS)
    if not isinstance(values, list) or len(values) != len(INPUTS):
        raise ModelJSONError(f"{where}: expected {len(INPUTS)} values (u, v, r, delta) or null")
    return [fill if v is None else _number(v, f"{where}[{i}]") for i, v in enumerate(values)]


def parse_model(data: dict, text: str | None = None, path: Path | None = None) -> ModelData:
    """Check a decoded model JSON object and return its :class:`ModelData`.

    Raises
    ------
    ModelJSONError
        Naming the key, what was expected and what came.
    """
    where = str(path) if path else "model"
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise ModelJSONError(f"{where}: format {got!r}, expected {FORMAT!r}")
    if data.get("schema_version") != SCHEMA_VERSION:
        raise ModelJSONError(
            f"{where}: schema_version {data.get('schema_version')!r}, fmu_builder reads {SCHEMA_VERSION}")
    if data.get("inputs") != list(INPUTS):
        raise ModelJSONError(f"{where}: inputs {data.get('inputs')!r}, expected {list(INPUTS)}")
    outputs = data.get("outputs")
    if not isinstance(outputs, dict) or set(outputs) != set(OUTPUTS):
        got = sorted(outputs) if isinstance(outputs, dict) else type(outputs).__name__
        raise ModelJSONError(f"{where}: outputs {got}, expected an object with keys {list(OUTPUTS)}")
    for key in ("ship", "lpp_m", "integrator"):
        if key not in data:
            raise ModelJSONError(f"{where}: missing key {key!r}")
    integrator = data["integrator"]
    if not isinstance(integrator, dict) or integrator.get("method") not in INTEGRATORS:
        got = integrator.get("method") if isinstance(integrator, dict) else integrator
        raise ModelJSONError(f"{where}: integrator.method {got!r}, expected one of {INTEGRATORS}")
    dt = _number(integrator.get("dt"), f"{where}: integrator.dt")
    if dt <= 0:
        raise ModelJSONError(f"{where}: integrator.dt {dt!r}, expected a positive step in s")
    # as shipid.model.ShipModel.from_dict: a key deleted by hand is refused, not defaulted
    missing = [k for k in ("ship", "lpp_m", "scale", "envelope", "initial_state") if k not in data]
    if missing:
        raise ModelJSONError(f"{where}: missing keys {missing}; a saved model states each of them")
    envelope = data["envelope"] if isinstance(data["envelope"], dict) else {}
    initial = data["initial_state"] if isinstance(data["initial_state"], dict) else {}
    if set(initial) != set(INITIAL_STATE):
        raise ModelJSONError(f"{where}: initial_state keys {sorted(initial)}, expected {list(INITIAL_STATE)}")
    state = {k: _number(initial[k], f"{where}: initial_state.{k}") for k in INITIAL_STATE}
    for name in ("scale", "lpp_m"):
        if not _number(data[name], f"{where}: {name}") > 0:
            raise ModelJSONError(f"{where}: {name} {data[name]!r}, expected a positive number")
    low = _envelope(envelope.get("low"), -math.inf, f"{where}: envelope.low")
    high = _envelope(envelope.get("high"), math.inf, f"{where}: envelope.high")
    if any(a > b for a, b in zip(low, high)):
        raise ModelJSONError(f"{where}: envelope low {low} above high {high}; expected low <= high")
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return ModelData(
        path=path,
        text=text if text is not None else json.dumps(data, indent=1),
        ship=str(data["ship"]),
        lpp=_number(data["lpp_m"], f"{where}: lpp_m"),
        scale=_number(data["scale"], f"{where}: scale"),
        expansions={k: _expansion(outputs[k], f"{where}: outputs.{k}") for k in OUTPUTS},
        method=integrator["method"],
        dt=dt,
        envelope_low=low,
        envelope_high=high,
        initial_state=state,
        provenance=data.get("provenance") or {},
        sha256=hashlib.sha256(canonical.encode("utf-8")).hexdigest(),
    )


def load_model(path: str | Path) -> ModelData:
    """Read and check a model JSON file (see :func:`parse_model`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        data = json.loads(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ModelJSONError(f"{path}: cannot read a model JSON ({err})") from None
    except ValueError as err:  # e.g. NaN refused downstream
        raise ModelJSONError(f"{path}: {err}") from None
    try:
        return parse_model(data, text=text, path=path)
    except ValueError as err:
        if isinstance(err, ModelJSONError):
            raise
        raise ModelJSONError(f"{path}: {err}") from None
