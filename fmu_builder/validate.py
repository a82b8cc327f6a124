"""Validation of a shipid FMU: the standard checkers, then what neither of them checks.

:func:`validate` runs, in this order,

(a) fmpy's validator (``fmpy.validation.validate_fmu``: XML schema, variable names, model
    structure, start values, causality/variability/initial combinations, units);
(b) FMU Manipulation Toolbox's ``-check`` (its XSD and semantic checkers, through its Python API);
(c) a value-reference round trip through the binary: every parameter and input is set to a
    distinct value, read back, and every variable of the model description is read once; the
    outputs ``u ... y`` must then equal the initial state just set through ``u0 ... y0``; and a
    fresh instance must start from the start values that the model description declares;
(d) the outputs over a short zigzag-like rudder series against the Python model
    (``shipid.model.ship_model.ShipModel.simulate_rudder``, the oracle every FMU answers to), with the model
    JSON taken from ``resources/model.json`` inside the FMU unless one is given.

Steps (c) and (d) load the binary in a child Python process, so that a broken binary cannot crash
the caller; a crash or a hang is itself reported as a problem.

Before anything is loaded, the FMU must be fmu_builder's own: ``resources/model.json`` must pass
the shared model validator (:func:`shipid_common.model_format.check_model`), and what the FMU holds must be
what fmu_builder generates from that model -- for a C FMU ``sources/model_data.c``, the other
sources, ``sources/buildDescription.xml`` and ``modelDescription.xml`` (all but its generation
date), for a pythonfmu FMU the slave script and PythonFMU's own binary. An FMU whose sources are
not fmu_builder's own is not loaded: the mismatch is reported as a problem and (c) and (d) are
skipped, unless ``trusted=True``. What this cannot prove is that a C binary was compiled from the
sources beside it: a hand-made FMU with genuine sources and another binary would be loaded.
"""
from __future__ import annotations

import json
import logging
import math
import os
import re
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["EXPECTED_UNITS", "FLAG_OUTPUT", "Problem", "STATE_OUTPUTS", "STD_OUTPUTS", "default_rudder_series",
           "validate"]

#: Outputs of a shipid FMU that hold the state, in the order of ``ShipModel`` states.
STATE_OUTPUTS = ("u", "v", "r", "psi", "x", "y")
STD_OUTPUTS = ("std_du", "std_dv", "std_dr")
FLAG_OUTPUT = "out_of_envelope"
_REAL_TYPES = ("Real", "Float64", "Float32")
_INT_TYPES = ("Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Enumeration")
_ENUM_FMI3 = "Int64"
#: The unit every shipid FMU declares for its Real variables (FMI unit names).
EXPECTED_UNITS = {
    "delta": "rad", "u": "m/s", "v": "m/s", "r": "rad/s", "psi": "rad", "x": "m", "y": "m",
    "std_du": "m/s2", "std_dv": "m/s2", "std_dr": "rad/s2",
    "u0": "m/s", "v0": "m/s", "r0": "rad/s", "psi0": "rad", "x0": "m", "y0": "m", "dt": "s",
}


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an FMU.

    Attributes
    ----------
    where : str
        The checker and the place: ``"fmpy"``, ``"fmutool"``, ``"value reference 12 (u0)"``,
        ``"outputs: psi at t = 4.5 s"``, ...
    message : str
        What was expected and what came.
    """

    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


def default_rudder_series(dt: float, n_steps: int = 40, amplitude: float = math.radians(20.0)):
    """A zigzag-like rudder series for step (d): times and rudder angles (rad).

    The communication step is ``2.5 dt`` (three internal sub-steps of ``2.5 dt / 3``, so that the
    sub-step rule ``n = ceil(H / dt - 1e-9)`` is exercised); the rudder is 0 for two steps, then
    flips between ``+amplitude`` and ``-amplitude`` every ten steps.
    """
    t = np.arange(n_steps + 1) * (2.5 * dt)
    k = np.arange(n_steps + 1)
    delta = np.where(k < 2, 0.0, amplitude * np.where(((k - 2) // 10) % 2 == 0, 1.0, -1.0))
    return t, delta


def validate(fmu_path, model_json=None, tolerance: float = 1e-9, *, t=None, delta=None,
             timeout: float = 120.0, trusted: bool = False) -> list[Problem]:
    """Check a shipid FMU; returns the problems found, an empty list when all is well.

    Parameters
    ----------
    fmu_path : str or Path
        The FMU (FMI 2.0 or 3.0 co-simulation).
    model_json : str or Path, optional
        The model JSON the FMU must reproduce; default ``resources/model.json`` inside the FMU.
    tolerance : float
        Largest relative difference allowed between the FMU's outputs and the Python model's, per
        output, relative to the largest magnitude of that output over the series (1 m/s, rad/s,
        rad or m when it stays 0). The predictive standard deviations may also differ by the
        round-off of their quadratic form (:func:`_std_roundoff`), which an ill-conditioned
        posterior makes larger than this.
    t, delta : array of float, optional
        Communication points (s) and the rudder (rad) held over ``[t[k], t[k+1]]``; default
        :func:`default_rudder_series` of the model's ``dt``.
    timeout : float
        Seconds the child process that loads the binary may take.
    trusted : bool
        Load the binary even when the FMU is not verified as fmu_builder's own (its packed model
        JSON invalid, or its sources or model description not what fmu_builder generates from
        that model); the check is then skipped. Only for an FMU whose origin you trust, such as
        one of your own edited on purpose: loading a binary runs its code.

    Returns
    -------
    list of Problem
    """
    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        return [Problem(str(fmu_path), "no such FMU file")]
    try:
        with zipfile.ZipFile(fmu_path) as zf:
            names = set(zf.namelist())
            packed_model = zf.read("resources/model.json") if "resources/model.json" in names else None
    except zipfile.BadZipFile as err:
        return [Problem(str(fmu_path), f"not a zip archive ({err})")]

    # ----------------------------------------------------------- is it fmu_builder's own? (nothing loaded)
    foreign = [] if trusted else _provenance_problems(fmu_path)

    problems = foreign + [Problem("fmpy", p) for p in _fmpy_problems(fmu_path)]
    problems += [Problem("fmutool", p) for p in _fmutool_problems(fmu_path)]
    problems += _unit_problems(fmu_path)

    # ----------------------------------------------------------- the oracle
    from shipid.errors import ModelError
    from shipid.model.ship_model import ShipModel

    try:
        if model_json is not None:
            model = ShipModel.load(model_json)
        elif packed_model is None:
            problems.append(Problem("resources/model.json", "missing: pass model_json to compare the outputs"))
            model = None
        else:
            model = ShipModel.from_dict(json.loads(packed_model.decode("utf-8")), where="resources/model.json")
    except (ModelError, UnicodeDecodeError, json.JSONDecodeError) as err:
        problems.append(Problem("model JSON", str(err)))
        model = None

    if t is None or delta is None:
        t, delta = default_rudder_series(model.dt if model is not None else 0.1)
    t, delta = np.asarray(t, dtype=float), np.asarray(delta, dtype=float)
    if t.ndim != 1 or delta.shape != t.shape or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError(f"t, delta: expected two 1-D arrays of one shape with t increasing, got shapes "
                         f"{t.shape} and {delta.shape}")

    if foreign:
        return problems  # not fmu_builder's own: its binary is not loaded

    # ----------------------------------------------------------- (c) and (d) in a child process
    result, crash = _run_worker(fmu_path, t, delta, timeout)
    if crash is not None:
        problems.append(Problem("binary", crash))
        return problems
    problems += [Problem(w, m) for w, m in result["problems"]]
    if model is not None and result.get("series") is not None:
        problems += _compare_outputs(result["series"], model, t, delta, tolerance)
    return problems


# ---------------------------------------------------------------------------- provenance
_DATE = re.compile(r'generationDateAndTime="[^"]*"')
_NOT_LOADED = "; the binary is not loaded"


def _provenance_problems(fmu_path: Path) -> list[Problem]:
    """Problems that make the FMU not fmu_builder's own; an empty list when it is.

    The packed model JSON must pass the shared validator, and the FMU's sources and model
    description must be byte for byte what fmu_builder generates from it (see the module
    docstring). Nothing of the FMU is loaded or run here.
    """
    from fmu_builder.model_json import ModelJSONError, parse_model

    with zipfile.ZipFile(fmu_path) as zf:
        files = {i.filename: zf.read(i) for i in zf.infolist() if not i.is_dir()}
    where = "resources/model.json"
    if where not in files:
        return [Problem(where, "missing: expected the model JSON fmu_builder packs" + _NOT_LOADED)]
    try:
        text = files[where].decode("utf-8")
        model = parse_model(json.loads(text), text=text, path=Path(where))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        if not isinstance(err, ModelJSONError):
            err = f"{where}: cannot read a model JSON ({err})"
        return [Problem("model JSON", f"{err}{_NOT_LOADED}")]
    if "sources/model_data.c" in files:
        return _c_provenance(files, model)
    if "resources/slavemodule.txt" in files:
        return _pythonfmu_provenance(files)
    return [Problem("sources", "neither sources/model_data.c (fmu_builder's C backend) nor resources/"
                               "slavemodule.txt (its pythonfmu backend): not an FMU of fmu_builder" + _NOT_LOADED)]


def _xml_root(files: dict):
    import xml.etree.ElementTree as ET

    try:
        return ET.fromstring(files.get("modelDescription.xml", b""))
    except ET.ParseError:
        return None


def _c_provenance(files: dict, model) -> list[Problem]:
    from fmu_builder import c_backend as cb

    root = _xml_root(files)
    version = {"2.0": 2, "3.0": 3}.get(root.get("fmiVersion") if root is not None else None)
    cosim = root.find("CoSimulation") if root is not None else None
    ident = cosim.get("modelIdentifier", "") if cosim is not None else ""
    experiment = root.find("DefaultExperiment") if root is not None else None
    try:
        stop_time = float(experiment.get("stopTime"))
    except (AttributeError, TypeError, ValueError):
        stop_time = math.nan
    if version is None or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident) or not math.isfinite(stop_time):
        return [Problem("modelDescription.xml", "expected fmu_builder's description (fmiVersion 2.0 or 3.0, a C "
                                                "modelIdentifier, a DefaultExperiment stopTime)" + _NOT_LOADED)]
    c_sources = [cb.GLUE[version], "shipmodel.c", "model_data.c"]
    expected = {f"sources/{name}": (cb.CSRC / name).read_bytes() for name in cb.ENGINE_FILES + (cb.GLUE[version],)}
    expected.update({f"sources/{name}": (cb.INCLUDE / f"fmi{version}" / name).read_bytes()
                     for name in cb.HEADERS[version]})
    expected["sources/model_data.c"] = cb.render_model_data(model).encode("utf-8")
    if version == 3:
        expected["sources/buildDescription.xml"] = cb.render_build_description(ident, c_sources).encode("utf-8")
    problems = []
    for name in sorted(set(expected) | {n for n in files if n.startswith("sources/")}):
        if name not in expected:
            problems.append(Problem(name, "a source fmu_builder does not write" + _NOT_LOADED))
        elif files.get(name) != expected[name]:
            problems.append(Problem(name, ("missing" if name not in files else
                                           "differs from what fmu_builder generates from resources/model.json")
                                    + _NOT_LOADED))
    description = cb.render_model_description(model, version, ident, c_sources, stop_time)
    got = files["modelDescription.xml"].decode("utf-8", errors="replace")
    if _DATE.sub("", got) != _DATE.sub("", description):
        problems.append(Problem("modelDescription.xml", "differs from what fmu_builder generates from "
                                                        "resources/model.json" + _NOT_LOADED))
    binaries = [n for n in files if n.startswith("binaries/")]
    allowed = re.compile(rf"binaries/[A-Za-z0-9_-]+/{ident}\.(so|dll|dylib)")
    for name in binaries:
        if not allowed.fullmatch(name):
            problems.append(Problem(name, f"expected only binaries/<platform>/{ident}.so (or .dll, .dylib)"
                                    + _NOT_LOADED))
    return problems


def _pythonfmu_provenance(files: dict) -> list[Problem]:
    import pythonfmu

    from fmu_builder.pythonfmu_backend import SLAVE_MODULE, SLAVE_SOURCE

    expected = {"resources/slavemodule.txt": SLAVE_MODULE.encode(),
                f"resources/{SLAVE_MODULE}.py": SLAVE_SOURCE.read_bytes()}
    problems = []
    for name, data in expected.items():
        if files.get(name) != data:
            problems.append(Problem(name, "differs from fmu_builder's pythonfmu slave" + _NOT_LOADED))
    package = Path(pythonfmu.__file__).parent
    known = set(expected) | {"resources/model.json"}
    for name in sorted(n for n in files if n.startswith("resources/") and n not in known):
        # resources/ is on the slave's import path: any file there but PythonFMU's own (the copy
        # of the installed package that it packs) could be run
        original = package / name[len("resources/pythonfmu/"):] if name.startswith("resources/pythonfmu/") else None
        if original is None or not original.is_file() or original.read_bytes() != files[name]:
            problems.append(Problem(name, "a resource that is neither fmu_builder's nor PythonFMU's" + _NOT_LOADED))
    shipped = package / "resources" / "binaries"
    for name in sorted(n for n in files if n.startswith("binaries/")):
        # PythonFMU renames its one binary per platform to <modelIdentifier>.<suffix>
        folder, suffix = Path(name).parent.name, Path(name).suffix
        originals = sorted((shipped / folder).glob(f"*{suffix}")) if suffix else []
        if len(originals) != 1 or originals[0].read_bytes() != files[name]:
            problems.append(Problem(name, "is not PythonFMU's binary" + _NOT_LOADED))
    return problems


# ---------------------------------------------------------------------------- (a) and (b)
def _fmpy_problems(fmu_path: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu_path)))


def _unit_problems(fmu_path: Path) -> list[Problem]:
    """The units of shipid's variables: declared, and the ones of :data:`EXPECTED_UNITS`."""
    import fmpy

    try:
        md = fmpy.read_model_description(str(fmu_path), validate=False)
    except Exception as err:  # fmpy raises several types for unreadable XML; (a) reports the details
        return [Problem("units", f"cannot read the model description ({err})")]
    problems = []
    for var in md.modelVariables:
        expected = EXPECTED_UNITS.get(var.name)
        if expected is None:
            continue
        unit = var.unit if var.unit is not None else getattr(var.declaredType, "unit", None)
        if unit != expected:
            problems.append(Problem(f"units: {var.name}", f"unit {unit!r}, expected {expected!r}"))
    return problems


class _ErrorRecords(logging.Handler):
    def __init__(self):
        super().__init__(level=logging.ERROR)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def _fmutool_problems(fmu_path: Path) -> list[str]:
    """Errors that ``fmutool -input FMU -check`` reports, through the toolbox's Python API."""
    from fmu_manipulation_toolbox.checker import get_checkers
    from fmu_manipulation_toolbox.operations import FMU, FMUError, OperationError

    logger = logging.getLogger("fmu_manipulation_toolbox")
    handler = _ErrorRecords()
    saved = (logger.propagate, logger.level)
    logger.addHandler(handler)
    logger.propagate = False
    logger.setLevel(logging.INFO)
    try:
        with FMU(str(fmu_path)) as fmu:
            for checker in get_checkers():
                fmu.apply_operation(checker())
    except (FMUError, OperationError) as err:
        handler.messages.append(f"cannot check the FMU: {getattr(err, 'reason', err)}")
    finally:
        logger.removeHandler(handler)
        logger.propagate, logger.level = saved
    # The schema checker ends a failed check with a summary line that repeats the errors above.
    return [m for m in handler.messages if m != "This FMU does not validate with FMI standard."] or (
        handler.messages[:1])


# ---------------------------------------------------------------------------- (d) comparison
def _compare_outputs(series: dict, model, t: np.ndarray, delta: np.ndarray, tolerance: float) -> list[Problem]:
    names, values = series["names"], np.asarray(series["values"], dtype=float)
    problems = []
    missing = [n for n in STATE_OUTPUTS if n not in names]
    if missing:
        return [Problem("outputs", f"the FMU has no outputs {missing}; expected {list(STATE_OUTPUTS)}")]
    if values.shape[0] != t.size:
        return [Problem("outputs", f"{values.shape[0]} communication points came back, expected {t.size}")]
    states = model.simulate_rudder(t, delta)
    reference = {name: states[:, i] for i, name in enumerate(STATE_OUTPUTS)}
    # Row k holds the outputs after the step over [t[k-1], t[k]]: the input still holds delta[k-1]
    # (delta[0] at t[0], set before initialization).
    point = np.column_stack([states[:, :3], np.concatenate([delta[:1], delta[:-1]])])
    roundoff = {}
    if all(n in names for n in STD_OUTPUTS):
        for k, (name, key) in enumerate(zip(STD_OUTPUTS, ("u", "v", "r"))):
            expansion = model.expansions[key]
            if expansion.has_variance:
                reference[name] = expansion.predict(point, return_std=True)[1]
                roundoff[name] = _std_roundoff(expansion, point, reference[name])
            else:
                reference[name] = np.zeros(t.size)
    if FLAG_OUTPUT in names:
        reference[FLAG_OUTPUT] = np.array([float(model.outside_envelope(p[:3], p[3])) for p in point])
    for name, ref in reference.items():
        got = values[:, names.index(name)]
        scale = float(np.max(np.abs(ref))) or 1.0
        err = np.abs(got - ref)
        bad = np.flatnonzero(~(err <= np.maximum(tolerance * scale, roundoff.get(name, 0.0))))
        if bad.size:
            k = int(bad[0])
            problems.append(Problem(
                f"outputs: {name} at t = {t[k]:g} s",
                f"FMU gives {float(got[k])!r}, the Python model {float(ref[k])!r} (relative difference "
                f"{err[k] / scale:.3g} > {tolerance:g}; {bad.size} of {t.size} points differ)"))
    return problems


def _std_roundoff(expansion, X, std) -> np.ndarray:
    """How far two correct evaluations of the predictive standard deviation may differ.

    The variance's quadratic form ``phi^T sigma phi`` of an ill-conditioned posterior sums terms
    far larger than the result (weights that cancel: ``|phi|^T |sigma| |phi|`` up to 1e10 times
    ``phi^T sigma phi`` for models/kcs_rvm_paper.json), so any other order of summation, as the
    C engine's loops against numpy's, differs by up to ``m eps |phi|^T |sigma| |phi|`` for ``m``
    basis functions on each side. The bound is four times that, carried through the square root.
    """
    Phi = expansion.design(X)
    spread = np.einsum("ij,jk,ik->i", np.abs(Phi), np.abs(expansion.sigma), np.abs(Phi))
    var_bound = 4.0 * Phi.shape[1] * np.finfo(float).eps * expansion.output_scale ** 2 * spread
    return var_bound / (2.0 * np.maximum(std, np.finfo(float).tiny))


# ---------------------------------------------------------------------------- (c) and (d) run
def _run_worker(fmu_path: Path, t: np.ndarray, delta: np.ndarray, timeout: float):
    with tempfile.TemporaryDirectory(prefix="shipid_validate_") as tmp:
        spec, out = Path(tmp) / "spec.json", Path(tmp) / "result.json"
        spec.write_text(json.dumps({"fmu": str(fmu_path.resolve()), "t": t.tolist(), "delta": delta.tolist(),
                                    "unzip": str(Path(tmp) / "unzipped")}), encoding="utf-8")
        code = "import sys; from fmu_builder.validate import _worker_main; sys.exit(_worker_main(sys.argv[1:]))"
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[1])
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        try:
            proc = subprocess.run([sys.executable, "-c", code, str(spec), str(out)], capture_output=True,
                                  text=True, timeout=timeout, env=env)
        except subprocess.TimeoutExpired:
            return None, f"the child process loading the binary did not finish within {timeout:g} s"
        if proc.returncode != 0 or not out.is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
            return None, (f"the child process loading the binary exited with code {proc.returncode} "
                          f"(expected 0): {' | '.join(tail)}")
        return json.loads(out.read_text(encoding="utf-8")), None


def _worker_main(argv) -> int:
    """Child process: load the FMU with fmpy, run (c) and (d), write the findings as JSON."""
    spec = json.loads(Path(argv[0]).read_text(encoding="utf-8"))
    result = _Worker(spec).run()
    Path(argv[1]).write_text(json.dumps(result), encoding="utf-8")
    return 0


class _Worker:
    """Drive one FMU through fmpy's low-level API (FMU2Slave or FMU3Slave)."""

    def __init__(self, spec: dict):
        import fmpy

        self.spec = spec
        self.md = fmpy.read_model_description(spec["fmu"], validate=False)
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.unzip = fmpy.extract(spec["fmu"], unzipdir=spec["unzip"])
        self.problems: list[list[str]] = []
        self.log: list[str] = []
        self.variables = [v for v in self.md.modelVariables if v.causality != "independent"]
        self.bad: set[str] = set()

    # ------------------------------------------------------------------ instance handling
    def instance(self, name: str):
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        kwargs = dict(guid=self.md.guid, unzipDirectory=self.unzip, instanceName=name,
                      modelIdentifier=self.md.coSimulation.modelIdentifier)
        if self.fmi3:
            fmu = FMU3Slave(**kwargs)

            def log_message(env, status, category, message):
                self.log.append((int(status), message.decode(errors="replace") if message else ""))

            fmu.instantiate(loggingOn=True, logMessage=log_message)
        else:
            from ctypes import byref

            from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                   fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
            from fmpy import calloc, free
            from fmpy.logging import addLoggerProxy

            def logger(env, instance, status, category, message):
                self.log.append((int(status), message.decode(errors="replace") if message else ""))

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(logger)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(byref(callbacks))
            fmu = FMU2Slave(**kwargs)
            fmu.instantiate(callbacks=callbacks, loggingOn=True)
            fmu._callbacks_keepalive = callbacks
            fmu.setupExperiment(startTime=float(self.spec["t"][0]))
        return fmu

    def enter_init(self, fmu):
        if self.fmi3:
            fmu.enterInitializationMode(startTime=float(self.spec["t"][0]))
        else:
            fmu.enterInitializationMode()

    def get(self, fmu, var):
        """The variable's value; an error status or an error logged during the call raises."""
        seen = len(self.log)
        value = self._get(fmu, var)
        errors = [m for s, m in self.log[seen:] if s >= 3]
        if errors:
            raise ValueError(f"the FMU logged an error: {errors[0]}")
        return value

    def _get(self, fmu, var):
        kind = self._kind(var)
        vr = [var.valueReference]
        if kind == "real":
            return fmu.getFloat64(vr)[0] if self.fmi3 else fmu.getReal(vr)[0]
        if kind == "int":
            if self.fmi3:
                getter = getattr(fmu, "get" + (_ENUM_FMI3 if var.type == "Enumeration" else var.type))
                return getter(vr)[0]
            return fmu.getInteger(vr)[0]
        if kind == "bool":
            return bool(fmu.getBoolean(vr)[0])
        return fmu.getString(vr)[0]

    def set(self, fmu, var, value):
        """Set the variable; an error status or an error logged during the call raises."""
        seen = len(self.log)
        self._set(fmu, var, value)
        errors = [m for s, m in self.log[seen:] if s >= 3]
        if errors:
            raise ValueError(f"the FMU logged an error: {errors[0]}")

    def _set(self, fmu, var, value):
        kind = self._kind(var)
        vr = [var.valueReference]
        if kind == "real":
            (fmu.setFloat64 if self.fmi3 else fmu.setReal)(vr, [value])
        elif kind == "int":
            if self.fmi3:
                getattr(fmu, "set" + (_ENUM_FMI3 if var.type == "Enumeration" else var.type))(vr, [value])
            else:
                fmu.setInteger(vr, [value])
        elif kind == "bool":
            fmu.setBoolean(vr, [value])
        else:
            fmu.setString(vr, [value])

    @staticmethod
    def _kind(var) -> str:
        if var.type in _REAL_TYPES:
            return "real"
        if var.type in _INT_TYPES:
            return "int"
        return "bool" if var.type == "Boolean" else "string"

    def where(self, var) -> str:
        return f"value reference {var.valueReference} ({var.name})"

    def fail(self, where: str, message: str):
        tail = f" [FMU log: {' | '.join(m for _, m in self.log[-3:])}]".replace("\n", " ") if self.log else ""
        self.problems.append([where, message + tail])
        self.log.clear()

    # ------------------------------------------------------------------ (c)
    def probe_value(self, i: int, var):
        """A value to set, distinct per variable and allowed by its min, max or items."""
        kind = self._kind(var)
        declared = var.declaredType
        lo = var.min if var.min is not None else getattr(declared, "min", None)
        hi = var.max if var.max is not None else getattr(declared, "max", None)
        if kind == "real":
            start = float(var.start) if var.start is not None else 0.0
            value = start + 0.125 * (i + 1) * max(1.0, abs(start))
            if hi is not None and value > float(hi):
                value = 0.5 * (start + float(hi))
            if lo is not None and value < float(lo):
                value = float(lo)
            return value
        if kind == "int":
            start = int(var.start) if var.start is not None else 0
            if var.type == "Enumeration" and declared is not None and declared.items:
                values = [int(item.value) for item in declared.items]
                others = [v for v in values if v != start]
                return others[0] if others else start
            if hi is not None and start + 1 <= int(hi):
                return start + 1
            if lo is not None and start - 1 >= int(lo):
                return start - 1
            return start if (lo is not None or hi is not None) else start + 1
        if kind == "bool":
            return not (var.start in ("true", "1"))
        return f"probe{i}"

    def roundtrip(self):
        """(c), restarted on a fresh instance whenever a call fails.

        A careful FMU enters its error state after a refused call, so a failing value reference is
        reported once, left out, and the round trip starts over without it.
        """
        self.bad = set()
        for _ in range(len(self.variables) + 1):
            failure, mismatches = self._roundtrip_once()
            if failure is None:
                for where, message in mismatches:
                    self.fail(where, message)
                return
            var, where, message = failure
            self.fail(where, message)
            if var is None:
                return  # instantiation or a mode change failed: nothing to leave out
            self.bad.add(var.name)

    def _roundtrip_once(self):
        """One pass; returns ``(failure, mismatches)``, failure = ``(var, where, message)`` or None."""
        settable = [v for v in self.variables if v.name not in self.bad
                    and v.causality in ("parameter", "input") and v.variability != "constant"]
        mismatches = []
        try:
            fmu = self.instance("roundtrip")
        except Exception as err:  # fmpy raises a bare Exception when instantiation fails
            return (None, "instantiate", f"fmpy could not instantiate the FMU ({err})"), mismatches
        sent = {}
        for i, var in enumerate(settable):
            value = self.probe_value(i, var)
            try:
                self.set(fmu, var, value)
            except Exception as err:
                return (var, self.where(var), f"setting {var.causality} {var.name} = {value!r} failed ({err})"), []
            sent[var.name] = (var, value)
        try:
            self.enter_init(fmu)
        except Exception as err:
            return (None, "initialization", f"enterInitializationMode with the probe values set failed ({err})"), []
        for name, (var, value) in sent.items():
            try:
                got = self.get(fmu, var)
            except Exception as err:
                return (var, self.where(var), f"reading back {var.causality} {var.name} failed ({err})"), []
            if got != value:
                mismatches.append((self.where(var), f"set {value!r}, read back {got!r} (expected the same value)"))
        try:
            fmu.exitInitializationMode()
        except Exception as err:
            return (None, "initialization", f"exitInitializationMode with the probe values set failed ({err})"), []
        got_all = {}
        for var in self.variables:
            if var.name in self.bad:
                continue
            try:
                got_all[var.name] = self.get(fmu, var)
            except Exception as err:
                return (var, self.where(var), f"reading {var.causality} {var.name} failed ({err})"), []
        for name in STATE_OUTPUTS:
            if name in got_all and name + "0" in sent:
                expected = sent[name + "0"][1]
                if got_all[name] != expected:
                    var = next(v for v in self.variables if v.name == name)
                    mismatches.append((self.where(var), f"after initialization with {name}0 = {expected!r} the "
                                                        f"output {name} is {got_all[name]!r} (expected {expected!r})"))
        try:
            fmu.terminate()
            fmu.freeInstance()
        except Exception as err:
            return (None, "terminate", f"terminate or freeInstance failed ({err})"), []
        return None, mismatches

    # ------------------------------------------------------------------ (d)
    def check_starts(self, fmu):
        """The start values of the model description are the binary's values, exactly."""
        for var in self.variables:
            if var.causality not in ("parameter", "input") or var.start is None or var.name in self.bad:
                continue
            kind = self._kind(var)
            expected = {"real": float, "int": int, "bool": lambda s: s in ("true", "1"),
                        "string": str}[kind](var.start)
            try:
                got = self.get(fmu, var)
            except Exception as err:
                self.fail(self.where(var), f"reading the start value failed ({err})")
                continue
            if got != expected:
                self.fail(self.where(var), f"start={var.start!r} in the model description, but the binary "
                                           f"starts from {got!r}")

    def series(self):
        t, delta = self.spec["t"], self.spec["delta"]
        by_name = {v.name: v for v in self.variables}
        if "delta" not in by_name or by_name["delta"].causality != "input":
            self.fail("variables", "no input named 'delta'; expected the rudder angle input (rad)")
            return None
        outputs = [v for v in self.variables if v.causality == "output" and v.name not in self.bad]
        names = [v.name for v in outputs]
        try:
            fmu = self.instance("series")
            self.enter_init(fmu)
            self.check_starts(fmu)
            self.set(fmu, by_name["delta"], float(delta[0]))
            fmu.exitInitializationMode()
            rows = [[float(self.get(fmu, v)) for v in outputs]]
            for k in range(len(t) - 1):
                self.set(fmu, by_name["delta"], float(delta[k]))
                fmu.doStep(t[k], t[k + 1] - t[k])
                rows.append([float(self.get(fmu, v)) for v in outputs])
            fmu.terminate()
            fmu.freeInstance()
        except Exception as err:
            self.fail("simulation", f"stepping the rudder series failed ({err})")
            return None
        return {"names": names, "values": rows}

    def run(self) -> dict:
        self.roundtrip()
        series = self.series()
        return {"problems": self.problems, "series": series}
