"""The shipid model format, checked once for every reader.

The model JSON (written by ``shipid.model.ShipModel.save``) is the contract between ``shipid``
and ``fmu_builder``; neither imports the other, so both read it through this small package
(standard library only). :func:`check_model` and :func:`check_expansion` validate a decoded JSON
object completely before anything is built from it: every key known, every field of its type
(no booleans or strings where numbers go), every number finite, allowed values only, array
shapes consistent with each other. A file they accept is one that ``shipid`` simulates and
``fmu_builder`` compiles; a file they refuse raises :class:`ModelFormatError` naming the field,
what was expected and what came.

Text fields (``ship``, ``estimator``, the free-form ``provenance`` and ``hyperparameters``) are
data: a generator must never write them into code (``fmu_builder`` writes the ship name into C
only as an array of byte values).
"""
from __future__ import annotations

import json
import math
import unicodedata

__all__ = [
    "EXPANSION_FORMAT", "ESTIMATORS", "FORMAT", "INITIAL_STATE", "INPUTS", "INTEGRATORS", "KERNELS",
    "MAX_EXPONENT", "MAX_SHIP_NAME", "ModelFormatError", "OUTPUTS", "SCHEMA_VERSION",
    "check_expansion", "check_model", "check_ship_name",
]

FORMAT = "shipid-model"
SCHEMA_VERSION = 1
EXPANSION_FORMAT = "shipid-kernel-expansion"
INPUTS = ("u", "v", "r", "delta")
OUTPUTS = ("u", "v", "r")
KERNELS = ("rbf", "linear")
ESTIMATORS = ("RVR", "SVR", "NuSVR")
INTEGRATORS = ("euler", "rk4")
INITIAL_STATE = ("u0", "v0", "r0", "psi0", "x0", "y0")
#: Longest ship name, in characters.
MAX_SHIP_NAME = 200
#: Largest exponent of a monomial (the engines tabulate powers up to it).
MAX_EXPONENT = 64

MODEL_KEYS = ("format", "schema_version", "ship", "lpp_m", "scale", "inputs", "outputs",
              "integrator", "envelope", "initial_state", "provenance")
MODEL_REQUIRED = ("ship", "lpp_m", "scale", "integrator", "envelope", "initial_state")
EXPANSION_REQUIRED = ("format", "schema_version", "estimator", "kernel", "gamma", "centres",
                      "weights", "bias", "input_mean", "input_scale", "output_mean",
                      "output_scale")
EXPANSION_KEYS = EXPANSION_REQUIRED + ("noise_variance", "sigma", "monomials", "monomial_weights",
                                       "hyperparameters")


class ModelFormatError(ValueError):
    """A model (or kernel-expansion) JSON object is not of the shipid model format."""


def _show(value, limit: int = 60) -> str:
    """``repr`` of a value that came from a file, cut to ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _type(value) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null"}.get(type(value), type(value).__name__)


def _number(value, at: str) -> float:
    """A finite JSON number (int or float, not a boolean, not a string) as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelFormatError(f"{at}: expected a number, got {_type(value)} {_show(value)}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ModelFormatError(f"{at}: expected a finite number, got {_show(value)}")
    return number


def _positive(value, at: str, what: str = "a positive number") -> float:
    number = _number(value, at)
    if not number > 0:
        raise ModelFormatError(f"{at} {number!r}, expected {what}")
    return number


def _vector(value, n: int | None, at: str, why: str = "") -> list:
    if not isinstance(value, list):
        raise ModelFormatError(f"{at}: expected a list of numbers, got {_type(value)}")
    if n is not None and len(value) != n:
        raise ModelFormatError(f"{at}: {len(value)} values, expected {n}{why}")
    return [_number(v, f"{at}[{i}]") for i, v in enumerate(value)]


def _matrix(value, rows: int | None, cols: int | None, at: str, why: str = "") -> list:
    """A list of ``rows`` lists of ``cols`` numbers (None: any count, all rows alike)."""
    if not isinstance(value, list):
        raise ModelFormatError(f"{at}: expected a list of rows, got {_type(value)}")
    lengths = {len(row) for row in value if isinstance(row, list)}
    shape = (len(value), *lengths) if len(lengths) == 1 else (len(value),)
    if rows is not None and (len(value) != rows or (len(shape) == 2 and cols is not None and shape[1] != cols)):
        raise ModelFormatError(f"{at}: shape {shape}, expected ({rows}, {cols}){why}")
    out = []
    for i, row in enumerate(value):
        if cols is None and isinstance(row, list):
            cols = len(row)
        out.append(_vector(row, cols, f"{at}[{i}]", why))
    return out


def _keys(data, allowed, at: str) -> None:
    unknown = sorted(k for k in data if k not in allowed)
    if unknown:
        raise ModelFormatError(f"{at}: unknown keys {_show(unknown)}; expected keys among {list(allowed)}")


def _object(value, at: str, keys: str = "") -> dict:
    """``value`` if it is a JSON object (``keys`` says which keys it is expected to hold)."""
    if not isinstance(value, dict):
        got = _type(value) if value is None else f"{_type(value)} {_show(value)}"
        raise ModelFormatError(f"{at}: expected an object{keys}, got {got}")
    return value


def _json_object(value, at: str) -> dict:
    """A free-form JSON object of strict JSON (no NaN or infinity anywhere in it)."""
    _object(value, at)
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise ModelFormatError(f"{at}: expected an object of plain JSON values ({err})") from None
    return value


def _exponents(value, n_inputs: int, at: str) -> list:
    if not isinstance(value, list) or len(value) != n_inputs:
        got = f"{len(value)} values" if isinstance(value, list) else _type(value)
        names = " (u, v, r, delta)" if n_inputs == len(INPUTS) else ""
        raise ModelFormatError(f"{at}: {got}, expected {n_inputs} exponents{names}")
    row = []
    for i, e in enumerate(value):
        if isinstance(e, float) and e.is_integer():
            e = int(e)
        if isinstance(e, bool) or not isinstance(e, int) or not 0 <= e <= MAX_EXPONENT:
            raise ModelFormatError(f"{at}[{i}]: {_show(e)}, expected a non-negative integer exponent "
                                   f"(at most {MAX_EXPONENT})")
        row.append(e)
    if sum(row) < 1:
        raise ModelFormatError(f"{at}: {row}, expected a total degree >= 1 (the bias is the constant term)")
    return row


def check_ship_name(value, at: str = "ship") -> str:
    """The ship name: a string of 1 to :data:`MAX_SHIP_NAME` printable characters.

    Control characters (NUL, newline, tab, ...), unpaired surrogates and other unassigned or
    formatting code points are refused: a name is a label, never a layout.
    """
    if not isinstance(value, str):
        raise ModelFormatError(f"{at}: expected a string, got {_type(value)} {_show(value)}")
    if not 1 <= len(value) <= MAX_SHIP_NAME:
        raise ModelFormatError(f"{at}: {len(value)} characters, expected 1 to {MAX_SHIP_NAME}")
    for i, ch in enumerate(value):
        if unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"):
            raise ModelFormatError(f"{at}: character {i} is {ch!r} (U+{ord(ch):04X}), expected printable "
                                   "text without control characters")
    return value


def check_expansion(data, where: str = "expansion", n_inputs: int | None = None, *, _field: str = "") -> dict:
    """Check a decoded kernel-expansion JSON object completely; returns it unchanged.

    Parameters
    ----------
    data : object
        The decoded JSON (format ``shipid-kernel-expansion``).
    where : str
        The file (or object) named first in messages.
    n_inputs : int, optional
        Number of input features ``d``; default: the length of the centres' rows (or of
        ``input_mean`` when there are no centres).

    Returns
    -------
    dict
        ``data``.

    Raises
    ------
    ModelFormatError
        Naming the field, what was expected and what came.
    """
    at = f"{where}: {_field}"
    base = f"{where}: {_field[:-1]}" if _field else where  # the object itself
    if not isinstance(data, dict):
        raise ModelFormatError(f"{base}: expected a JSON object, got {_type(data)}")
    if data.get("format") != EXPANSION_FORMAT:
        raise ModelFormatError(f"{at}format {_show(data.get('format'))}, expected {EXPANSION_FORMAT!r}")
    _schema_version(data, at)
    missing = [k for k in EXPANSION_REQUIRED if k not in data]
    if missing:
        raise ModelFormatError(f"{base}: missing keys {missing}")
    _keys(data, EXPANSION_KEYS, base)
    if data["estimator"] not in ESTIMATORS:
        raise ModelFormatError(f"{at}estimator {_show(data['estimator'])}, expected one of {ESTIMATORS}")
    if data["kernel"] not in KERNELS:
        raise ModelFormatError(f"{at}kernel {_show(data['kernel'])} is not portable; expected one of {KERNELS}")
    centres = data["centres"]
    if n_inputs is None:
        if isinstance(centres, list) and centres and isinstance(centres[0], list):
            n_inputs = len(centres[0])
        elif isinstance(data["input_mean"], list):
            n_inputs = len(data["input_mean"])
    why = " (one per input)"
    _matrix(centres, None, n_inputs, f"{at}centres", why)
    m = len(centres)
    _vector(data["weights"], m, f"{at}weights", " (one per centre)")
    _number(data["bias"], f"{at}bias")
    if _number(data["gamma"], f"{at}gamma") < 0:
        raise ModelFormatError(f"{at}gamma {data['gamma']!r}, expected a kernel width >= 0")
    _vector(data["input_mean"], n_inputs, f"{at}input_mean", why)
    scale = _vector(data["input_scale"], n_inputs, f"{at}input_scale", why)
    if any(s <= 0 for s in scale):
        raise ModelFormatError(f"{at}input_scale: {_show(scale)}, expected positive values")
    _number(data["output_mean"], f"{at}output_mean")
    _positive(data["output_scale"], f"{at}output_scale")
    monomials = data.get("monomials")
    weights = data.get("monomial_weights")
    monomials = [] if monomials is None else monomials
    weights = [] if weights is None else weights
    if not isinstance(monomials, list):
        raise ModelFormatError(f"{at}monomials: expected a list of exponent rows, got {_type(monomials)}")
    for p, row in enumerate(monomials):
        _exponents(row, n_inputs, f"{at}monomials[{p}]")
    _vector(weights, len(monomials), f"{at}monomial_weights", " (one per monomial)")
    n_basis = 1 + len(monomials) + m
    if data.get("sigma") is not None:
        _matrix(data["sigma"], n_basis, n_basis, f"{at}sigma", " = 1 + P + M")
    if data.get("noise_variance") is not None:
        if _number(data["noise_variance"], f"{at}noise_variance") < 0:
            raise ModelFormatError(f"{at}noise_variance {data['noise_variance']!r}, expected a variance >= 0")
    if "hyperparameters" in data:
        _json_object(data["hyperparameters"], f"{at}hyperparameters")
    return data


def _schema_version(data, at: str) -> None:
    version = data.get("schema_version")
    if isinstance(version, bool) or not isinstance(version, int) or version != SCHEMA_VERSION:
        raise ModelFormatError(f"{at}schema_version {_show(version)}, this shipid reads {SCHEMA_VERSION}")


def _envelope_side(values, at: str) -> list:
    if values is None:
        return [None] * len(INPUTS)
    if not isinstance(values, list) or len(values) != len(INPUTS):
        got = f"{len(values)} values" if isinstance(values, list) else f"{_type(values)} {_show(values)}"
        raise ModelFormatError(f"{at}: {got}, expected {len(INPUTS)} values (u, v, r, delta) or null")
    return [None if v is None else _number(v, f"{at}[{i}]") for i, v in enumerate(values)]


def check_model(data, where: str = "model") -> dict:
    """Check a decoded model JSON object completely; returns it unchanged.

    Parameters
    ----------
    data : object
        The decoded JSON (format ``shipid-model``, :data:`SCHEMA_VERSION`).
    where : str
        The file (or object) named first in messages.

    Returns
    -------
    dict
        ``data``.

    Raises
    ------
    ModelFormatError
        Naming the field, what was expected and what came.
    """
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else _type(data)
        raise ModelFormatError(f"{where}: format {_show(got)}, expected {FORMAT!r}")
    at = f"{where}: "
    _schema_version(data, at)
    if data.get("inputs") != list(INPUTS):
        raise ModelFormatError(f"{where}: inputs {_show(data.get('inputs'))}, expected {list(INPUTS)}")
    outputs = _object(data.get("outputs"), f"{at}outputs", f" with keys {list(OUTPUTS)}")
    if set(outputs) != set(OUTPUTS):
        raise ModelFormatError(f"{where}: outputs {_show(sorted(outputs))}, expected an object with keys "
                               f"{list(OUTPUTS)}")
    # a saved model states its scale, start and envelope: a key deleted by hand would
    # otherwise turn into full scale, a ship at rest or no extrapolation warning
    missing = [k for k in MODEL_REQUIRED if k not in data]
    if missing:
        raise ModelFormatError(f"{where}: missing keys {missing}; a saved model states each of them")
    _keys(data, MODEL_KEYS, where)
    check_ship_name(data["ship"], f"{where}: ship")
    _positive(data["lpp_m"], f"{at}lpp_m")
    _positive(data["scale"], f"{at}scale")
    integrator = _object(data["integrator"], f"{at}integrator", " {method, dt}")
    _keys(integrator, ("method", "dt"), f"{where}: integrator")
    if integrator.get("method") not in INTEGRATORS:
        raise ModelFormatError(f"{where}: integrator.method {_show(integrator.get('method'))}, "
                               f"expected one of {INTEGRATORS}")
    _positive(integrator.get("dt"), f"{at}integrator.dt", "a positive step in s")
    envelope = _object(data["envelope"], f"{at}envelope", " {low, high}")
    _keys(envelope, ("low", "high"), f"{where}: envelope")
    low = _envelope_side(envelope.get("low"), f"{at}envelope.low")
    high = _envelope_side(envelope.get("high"), f"{at}envelope.high")
    if any(a is not None and b is not None and a > b for a, b in zip(low, high)):
        raise ModelFormatError(f"{where}: envelope low {low} above high {high}; expected numbers with low <= high")
    initial = _object(data["initial_state"], f"{at}initial_state", f" with the keys {list(INITIAL_STATE)}")
    if set(initial) != set(INITIAL_STATE):
        raise ModelFormatError(f"{where}: initial_state keys {_show(sorted(initial))}, expected the keys "
                               f"{list(INITIAL_STATE)}")
    for key in INITIAL_STATE:
        _number(initial[key], f"{at}initial_state.{key}")
    if "provenance" in data:
        _json_object(data["provenance"], f"{at}provenance")
    for name in OUTPUTS:
        check_expansion(outputs[name], where, len(INPUTS), _field=f"outputs.{name}.")
    return data
