"""Steps (c) and (d) of :func:`fmu_builder.validate.validate` inside the FMU: the child process.

The child loads the FMU's binary with fmpy's low-level API (FMU2Slave or FMU3Slave) and

(c) runs a value-reference round trip: every parameter and input is set to a distinct value and
    read back, every variable of the model description is read once, the outputs ``u ... y`` must
    then equal the initial state set through ``u0 ... y0``, and a fresh instance must start from
    the start values that the model description declares;
(d) steps the rudder series and records every output at every communication point.

A crash or a hang of the child is itself reported as a problem by the parent.
"""
from __future__ import annotations

import json
from pathlib import Path

from fmu_builder.child_process import run_child
from fmu_builder.ship_variables import STATE

__all__ = ["STATE_OUTPUTS", "probe_fmu"]

#: Outputs of a shipid FMU that hold the state, in the order of ``ShipModel`` states.
STATE_OUTPUTS = STATE
_REAL_TYPES = ("Real", "Float64", "Float32")
_INT_TYPES = ("Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Enumeration")
_ENUM_FMI3 = "Int64"
_CHILD = "import sys; from fmu_builder.fmu_probe import _worker_main; sys.exit(_worker_main(sys.argv[1:]))"


def probe_fmu(fmu_path: Path, t, delta, timeout: float):
    """Run (c) and (d) on ``fmu_path`` in a child process.

    Returns
    -------
    (dict or None, str or None)
        ``{"problems": [[where, message], ...], "series": {"names": [...], "values": [[...], ...]}
        or None}``, or None and why the child gave nothing (see :func:`run_child`).
    """
    spec = {"fmu": str(Path(fmu_path).resolve()), "t": t.tolist(), "delta": delta.tolist()}
    return run_child(_CHILD, spec, "loading the binary", timeout)


def _worker_main(argv) -> int:
    """Child process: load the FMU with fmpy, run (c) and (d), write the findings as JSON."""
    spec = json.loads(Path(argv[0]).read_text(encoding="utf-8"))
    spec["unzip"] = str(Path(spec["tmp"]) / "unzipped")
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

    def _checked(self, call, *args):
        """``call(*args)``; an error status or an error logged during the call raises."""
        seen = len(self.log)
        result = call(*args)
        errors = [m for s, m in self.log[seen:] if s >= 3]
        if errors:
            raise ValueError(f"the FMU logged an error: {errors[0]}")
        return result

    def _accessor(self, var) -> str:
        """The type in the name of fmpy's getter and setter of ``var`` (getReal, setFloat64, getInt32, ...)."""
        kind = self._kind(var)
        if kind == "real":
            return "Float64" if self.fmi3 else "Real"
        if kind == "int":
            if self.fmi3:
                return _ENUM_FMI3 if var.type == "Enumeration" else var.type
            return "Integer"
        return "Boolean" if kind == "bool" else "String"

    def get(self, fmu, var):
        """The variable's value; an error status or an error logged during the call raises."""
        value = self._checked(getattr(fmu, "get" + self._accessor(var)), [var.valueReference])[0]
        return bool(value) if self._kind(var) == "bool" else value

    def set(self, fmu, var, value):
        """Set the variable; an error status or an error logged during the call raises."""
        self._checked(getattr(fmu, "set" + self._accessor(var)), [var.valueReference], [value])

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
