"""FMU step-time benchmark: one communication step of the KCS RVR model (issue 5).

A communication step is what a co-simulation master does each interval H::

    set the input delta ; doStep(t, H) ; get the outputs u, v, r, psi, x, y

measured four ways, each in a child process on one thread (see benchmarks/README.md):

- ``python``: the same step of the Python model, ``ShipModel.advance(state, delta, H)``, the
  reference of every ratio;
- ``fmpy-c``: the native C FMU (fmu_builder's C backend, FMI 2.0) through fmpy's ``FMU2Slave``;
- ``fmpy-pythonfmu``: the pythonfmu FMU of the same model through fmpy;
- ``c-host``: the C FMU from the minimal C host ``benchmarks/c_host/fmu_step_host.c``
  (``dlopen`` of the binary, no Python at all in the loop).

The rudder follows a closed-loop zigzag from the outputs (command +RUDDER until psi reaches
+RUDDER, then -RUDDER, ...; the rudder moves at the model's rudder rate), the same arithmetic in
the C host and in Python, so that every path integrates the same trajectory: the table gives
each path's state after ``RECORD_AT`` steps against the Python model's. The model is the KCS RVR
model in ``models/`` (``kcs_rvr.json`` when it exists, else the one saved by the identification
example; kernels plus any polynomial terms; RK4); H is the model's internal step
and 0.1 s. The issue's target: the C FMU from C under 2 microseconds per step.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

from _harness import Section, fmt_ratio, ratio

TITLE = "FMU step time: KCS RVR model, C FMU (fmpy, C host), pythonfmu FMU, Python model"

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MODELS = ROOT / "models"
HOST_SOURCE = HERE / "c_host" / "fmu_step_host.c"
#: Preferred KCS RVR model files, in order: the project's KCS RVR model (kernels and, when it
#: has them, polynomial terms), then the ones written by examples/kcs_rvm_paper.py.
MODEL_CHOICES = ("kcs_rvr.json", "kcs_rvm_tuned.json", "kcs_rvm_paper.json")
TARGET_US = 2.0
#: Zigzag amplitude (rudder and heading check), rad: 15/15 keeps the KCS RVR model inside its
#: training envelope (trained on the 10/10 and 20/20 zigzags; 20/20 steps slightly out of it).
RUDDER = math.radians(15.0)
RECORD_AT = 500
#: Fallback rudder rate when the model has none in its provenance, rad/s.
DEFAULT_RATE = math.radians(2.32 * math.sqrt(37.89))
#: Value references of fmu_builder's C FMU (csrc/shipmodel.h).
C_VR_DELTA, C_VR_OUTPUTS, C_VR_INITIAL = 0, [1, 2, 3, 4, 5, 6], [7, 8, 9, 10, 11, 12]
STATES = ("u", "v", "r", "psi", "x", "y")
INITIAL = ("u0", "v0", "r0", "psi0", "x0", "y0")

#: (steps, child repeats) per path; quick mode uses QUICK_STEPS and one repeat.
STEPS = {"python": 4000, "fmpy-c": 40000, "fmpy-pythonfmu": 3000, "c-host": 200000}
QUICK_STEPS = {"python": 600, "fmpy-c": 2000, "fmpy-pythonfmu": 600, "c-host": 20000}
PATHS = (
    ("python", "Python model `ShipModel.advance`"),
    ("fmpy-pythonfmu", "pythonfmu FMU through fmpy `FMU2Slave`"),
    ("fmpy-c", "C FMU through fmpy `FMU2Slave`"),
    ("c-host", "C FMU from the C host `fmu_step_host`"),
)


# ----------------------------------------------------------------------------- the zigzag

def zigzag_rudder(psi: float, command: float, delta: float, rudder: float, max_move: float):
    """Next ``(command, delta)`` of the closed-loop zigzag; the arithmetic of fmu_step_host.c.

    The command reverses when the heading reaches ``+-rudder`` (the check angle equals the
    rudder angle); the rudder moves toward the command by at most ``max_move`` (rate * H).
    """
    if command > 0.0 and psi >= rudder:
        command = -rudder
    elif command < 0.0 and psi <= -rudder:
        command = rudder
    if max_move > 0.0:
        move = command - delta
        if move > max_move:
            move = max_move
        elif move < -max_move:
            move = -max_move
        delta += move
    else:
        delta = command
    return command, delta


def _clocks():
    return time.process_time(), time.perf_counter()


def _per_step(start, stop, steps):
    return {"cpu_us_per_step": (stop[0] - start[0]) * 1e6 / steps,
            "wall_us_per_step": (stop[1] - start[1]) * 1e6 / steps}


# ----------------------------------------------------------------------------- jobs (children)

def job_python(model_json: str, step: float, steps: int, rate: float) -> dict:
    """``steps`` zigzag steps of ``ShipModel.advance`` (runs in a child process)."""
    from shipid.model.ship_model import ShipModel

    model = ShipModel.load(model_json)
    state = model.state_vector()
    command, delta, max_move = RUDDER, 0.0, rate * step
    record = None
    start = _clocks()
    for k in range(steps):
        command, delta = zigzag_rudder(float(state[3]), command, delta, RUDDER, max_move)
        state = model.advance(state, delta, step)
        if k + 1 == RECORD_AT:
            record = [float(s) for s in state]
    out = _per_step(start, _clocks(), steps)
    out["state_at_record"] = record
    return out


def job_fmpy(fmu: str, step: float, steps: int, rate: float, initial: list) -> dict:
    """``steps`` zigzag steps of an FMI 2 FMU through fmpy's ``FMU2Slave`` (child process)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(fmu)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate()
    slave.setReal([vr[name] for name in INITIAL], list(initial))
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    delta_vr, out_vrs = [vr["delta"]], [vr[name] for name in STATES]
    y = slave.getReal(out_vrs)
    command, delta, max_move, t = RUDDER, 0.0, rate * step, 0.0
    record = None
    start = _clocks()
    for k in range(steps):
        command, delta = zigzag_rudder(y[3], command, delta, RUDDER, max_move)
        slave.setReal(delta_vr, [delta])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        y = slave.getReal(out_vrs)
        t += step
        if k + 1 == RECORD_AT:
            record = [float(s) for s in y]
    out = _per_step(start, _clocks(), steps)
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    out["state_at_record"] = record
    return out


def job_c_host(host: str, binary: str, guid: str, step: float, steps: int, rate: float,
               initial: list, repeats: int) -> dict:
    """Run ``fmu_step_host`` (child process); its medians over ``repeats`` in-process runs."""
    cmd = [host, binary, guid, "--steps", str(steps), "--step", repr(step),
           "--repeats", str(repeats), "--warmup", str(min(steps, 20000)),
           "--rudder", repr(RUDDER), "--rate", repr(rate), "--record-at", str(RECORD_AT)]
    for vr, value in zip(C_VR_INITIAL, initial):
        cmd += ["--set", f"{vr}={value!r}"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if done.returncode:
        raise RuntimeError(f"fmu_step_host exited with {done.returncode}: {done.stderr[-2000:]}")
    report = json.loads(done.stdout)
    return {"cpu_us_per_step": report["cpu_us_per_step"],
            "wall_us_per_step": report["wall_us_per_step"],
            "cpu_us_per_step_min": report["cpu_us_per_step_min"],
            "inner_repeats": report["repeats"],
            "warnings": done.stderr.count("logStatusWarning"),
            "state_at_record": report["state_at_record"]}


# ----------------------------------------------------------------------------- parent side

def choose_model(models: Path = MODELS) -> Path | None:
    """The KCS RVR model JSON in ``models/``: the first of ``MODEL_CHOICES`` found, else any
    ``kcs_rvm*.json`` / ``kcs_rvr*.json``; None when there is none."""
    for name in MODEL_CHOICES:
        if (models / name).is_file():
            return models / name
    found = sorted(models.glob("kcs_rv[mr]*.json")) if models.is_dir() else []
    return found[0] if found else None


def compile_host(out: Path, cc: str | None = None) -> Path:
    """Compile ``benchmarks/c_host/fmu_step_host.c`` against fmu_builder's FMI 2 headers.

    Raises ``RuntimeError`` with the compiler's output when the compilation fails.
    """
    import fmu_builder

    include = Path(fmu_builder.__file__).resolve().parent / "include" / "fmi2"
    compiler = cc or os.environ.get("CC") or "cc"
    cmd = [compiler, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", f"-I{include}",
           str(HOST_SOURCE), "-o", str(out), "-ldl", "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"compiling the C host failed ({' '.join(cmd)}):\n{done.stderr}")
    return out


def _rk4_copy(model_json: Path, folder: Path) -> tuple[Path, dict]:
    """The model's data, with the integrator set to RK4 (a copy in ``folder``) if it is not."""
    data = json.loads(model_json.read_text())
    if data.get("integrator", {}).get("method") == "rk4":
        return model_json, data
    data["integrator"] = {**data.get("integrator", {}), "method": "rk4"}
    copy = folder / (model_json.stem + "_rk4.json")
    copy.write_text(json.dumps(data))
    return copy, data


def _max_relative(a, b) -> float | None:
    """Largest per-channel ``|a - b| / |b|`` (b = the Python model's state)."""
    if a is None or b is None:
        return None
    return max(abs(x - y) / max(abs(y), 1e-300) for x, y in zip(a, b))


def _us(value) -> str:
    return "-" if value is None else f"{value:.3g} us"


def run(ctx) -> list:
    from fmpy import read_model_description

    from fmu_builder import build

    model_json = choose_model()
    title = "FMU step time (issue 5)"
    if model_json is None:
        return [Section(title, text="Not run: no KCS RVR model (`models/kcs_rvm*.json`); run "
                                    "`examples/kcs_rvm_paper.py` first.")]
    if shutil.which(os.environ.get("CC") or "cc") is None:
        return [Section(title, text="Not run: no C compiler (`cc` or `$CC`).")]
    steps = QUICK_STEPS if ctx.quick else STEPS
    repeats = 1 if ctx.quick else 3
    with tempfile.TemporaryDirectory(prefix="shipid-bench-fmu-") as tmp:
        tmp = Path(tmp)
        used_json, data = _rk4_copy(model_json, tmp)
        dt = float(data["integrator"]["dt"])
        rate = float(data.get("provenance", {}).get("rudder", {}).get("rate_rad_s") or DEFAULT_RATE)
        initial = [float(data.get("initial_state", {}).get(k, 0.0)) for k in INITIAL]
        vectors = {k: len(v["weights"]) for k, v in data["outputs"].items()}
        monomials = {k: len(v.get("monomials") or []) for k, v in data["outputs"].items()}
        ctx.log(f"bench_fmu: building the FMUs of {model_json.name}")
        fmu_c = build(used_json, tmp / "KCS.fmu")
        fmu_py = build(used_json, tmp / "KCSPY.fmu", backend="pythonfmu")
        unzip = tmp / "KCS"
        with zipfile.ZipFile(fmu_c) as zf:
            zf.extractall(unzip)
        md = read_model_description(str(fmu_c))
        binary = unzip / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        host = compile_host(tmp / "fmu_step_host")
        results = {}
        for step in sorted({dt, 0.1}):
            for path, _ in PATHS:
                n = steps[path]
                if path == "python":
                    target, kw = "bench_fmu.py:job_python", {"model_json": str(used_json)}
                elif path == "fmpy-c":
                    target, kw = "bench_fmu.py:job_fmpy", {"fmu": str(fmu_c), "initial": initial}
                elif path == "fmpy-pythonfmu":
                    target, kw = "bench_fmu.py:job_fmpy", {"fmu": str(fmu_py), "initial": initial}
                else:
                    target, kw = "bench_fmu.py:job_c_host", {
                        "host": str(host), "binary": str(binary), "guid": md.guid,
                        "initial": initial, "repeats": 1 if ctx.quick else 5}
                kw.update(step=step, steps=n, rate=rate)
                ctx.log(f"bench_fmu: {path}, H = {step:g} s, {n:,} steps")
                results[path, step] = ctx.run(target, kw, repeats=repeats)
        # the same C host over every saved model: step time against model size
        sizes = []
        for other in sorted(MODELS.glob("*.json")):
            try:
                other_data = json.loads(other.read_text())
                other_fmu = build(other, tmp / "sizes" / f"{other.stem.replace('-', '_')}.fmu")
            except Exception as exc:  # noqa: BLE001 - a model that does not build is reported
                sizes.append((other.name, None, None, None, f"not built: {exc}"))
                continue
            with zipfile.ZipFile(other_fmu) as zf:
                zf.extractall(tmp / "sizes" / other.stem)
            omd = read_model_description(str(other_fmu))
            obin = (tmp / "sizes" / other.stem / "binaries" / "linux64"
                    / f"{omd.coSimulation.modelIdentifier}.so")
            ostep = float(other_data["integrator"]["dt"])
            oinit = [float(other_data.get("initial_state", {}).get(k, 0.0)) for k in INITIAL]
            orate = float(other_data.get("provenance", {}).get("rudder", {}).get("rate_rad_s")
                          or rate)
            r = ctx.run("bench_fmu.py:job_c_host", {
                "host": str(host), "binary": str(obin), "guid": omd.guid, "step": ostep,
                "steps": steps["c-host"] // 4, "rate": orate, "initial": oinit,
                "repeats": 1 if ctx.quick else 3}, repeats=repeats)
            sizes.append((other.name, other_data, ostep, r, ""))
    return [_main_section(title, model_json, used_json, data, dt, vectors, rate, steps, results,
                          monomials),
            _sizes_section(sizes)]


def _main_section(title, model_json, used_json, data, dt, vectors, rate, steps, results,
                  monomials=None):
    headers = ["H", "path", "steps", "CPU per step", "wall per step", "speed-up vs Python (CPU)",
               f"state after {RECORD_AT} steps vs Python (max rel. diff)", "runs"]
    rows = []
    verdicts = []
    for step in sorted({dt, 0.1}):
        ref = results["python", step]
        substeps = max(1, math.ceil(step / dt - 1e-9))
        for path, label in PATHS:
            r = results[path, step]
            if not r.ok:
                rows.append([f"{step:g} s", label, f"{steps[path]:,}", r.describe(), "-", "-",
                             "-", r.message[:80]])
                continue
            cpu, wall = r.get("cpu_us_per_step"), r.get("wall_us_per_step")
            diff = _max_relative(r.get("state_at_record"), ref.get("state_at_record"))
            runs = f"{r.repeats}"
            if path == "c-host":
                runs += f" x {int(r.get('inner_repeats'))} in-process"
            rows.append([f"{step:g} s ({substeps} RK4 sub-step{'s' if substeps > 1 else ''})",
                         label, f"{steps[path]:,}", _us(cpu), _us(wall),
                         fmt_ratio(ratio(ref.get("cpu_us_per_step"), cpu)),
                         "reference" if path == "python" else
                         ("-" if diff is None else f"{diff:.1e}"), runs])
            if path == "c-host":
                met = cpu is not None and cpu < TARGET_US
                verdicts.append(f"H = {step:g} s: {cpu:.3g} us CPU per step (median), "
                                f"{'under' if met else 'NOT under'} the {TARGET_US:g} us target"
                                f"; wall {wall:.3g} us")
    rk4_note = ("" if used_json == model_json else
                " The saved model's integrator was not RK4; the benchmark used a copy with "
                "`method = \"rk4\"`.")
    text = (f"Model: `models/{model_json.name}` ({data.get('ship')} RVR, "
            f"{', '.join(f'{k}: {n}' for k, n in vectors.items())} relevance vectors"
            + (f" and {', '.join(f'{k}: {n}' for k, n in monomials.items())} polynomial terms"
               if monomials and any(monomials.values()) else "") + ", "
            f"{data['integrator']['method'].upper()} with dt = {dt:g} s, scale 1:{data.get('scale')})."
            f"{rk4_note} One step = set `delta`, `doStep(t, H)`, get u, v, r, psi, x, y. Rudder: "
            f"closed-loop {math.degrees(RUDDER):.0f}/{math.degrees(RUDDER):.0f} zigzag from the "
            f"heading output at {rate:.4f} rad/s (the model's rudder rate), identical arithmetic "
            "in every path, so all paths integrate the same trajectory (last column). CPU time "
            "is the process's (`time.process_time`, `CLOCK_PROCESS_CPUTIME_ID` in the C host); "
            "wall time (`time.perf_counter`, `CLOCK_MONOTONIC`) includes waiting for a core on a "
            "shared machine. Medians over the runs given; each run is a fresh child process "
            "(and, for the C host, fresh FMU instances inside it after an untimed warm-up).")
    notes = [f"Target (issue 5): the C FMU from C under {TARGET_US:g} us per step. " + v
             for v in verdicts]
    for step in sorted({dt, 0.1}):
        c_host, c_fmpy, py_fmu = (results[p, step] for p in ("c-host", "fmpy-c", "fmpy-pythonfmu"))
        if c_host.ok and c_fmpy.ok:
            notes.append(f"H = {step:g} s: fmpy's ctypes calls (three per step) add "
                         f"{c_fmpy.get('cpu_us_per_step') - c_host.get('cpu_us_per_step'):.3g} us "
                         "CPU per step to the C FMU's own cost (C host).")
        if py_fmu.ok and results["python", step].ok:
            same = _max_relative(py_fmu.get("state_at_record"),
                                 results["python", step].get("state_at_record")) == 0.0
            extra = py_fmu.get('cpu_us_per_step') - results['python', step].get('cpu_us_per_step')
            # a negative difference is the machine's run-to-run spread, not a saving: said so
            cost = (f"{extra:.3g} us CPU more per step." if extra > 0 else
                    f"here {-extra:.3g} us CPU *less* per step, which is this run's spread between "
                    "child processes, not a saving (the crossings cannot cost less than nothing).")
            notes.append(f"H = {step:g} s: the pythonfmu FMU evaluates numpy expressions like the "
                         "Python model's"
                         + (f" (its state after {RECORD_AT} steps is bit-identical)" if same else "")
                         + ", plus the crossings fmpy -> C++ -> Python: " + cost)
    host = results.get(("c-host", dt))
    if host is not None and host.ok and host.get("warnings"):
        notes.append("The FMU logged an envelope warning during the C host's run: the zigzag "
                     "left the training envelope.")
    notes.append("C host: `benchmarks/c_host/fmu_step_host.c` (C99, dlopen), compiled with "
                 "`cc -std=c99 -O2 -ffp-contract=off`; the FMU with fmu_builder's flags.")
    return Section(title, text=text, headers=headers, rows=rows, notes=notes)


def _sizes_section(sizes):
    headers = ["model", "method", "vectors (+ monomials) (u, v, r)", "integrator", "H = dt", "CPU per step",
               "wall per step"]
    rows = []
    for name, data, step, r, problem in sizes:
        if data is None or r is None:
            rows.append([f"`{name}`", "-", "-", "-", "-", problem[:80], "-"])
            continue
        vec = ", ".join(str(len(data["outputs"][k]["weights"]))
                        + (f" + {len(data['outputs'][k]['monomials'])}"
                           if data["outputs"][k].get("monomials") else "")
                        for k in ("u", "v", "r"))
        method = data.get("provenance", {}).get("method", "?")
        integ = data["integrator"]["method"]
        if not r.ok:
            rows.append([f"`{name}`", method, vec, integ, f"{step:g} s", r.describe(), "-"])
            continue
        rows.append([f"`{name}`", method, vec, integ, f"{step:g} s",
                     _us(r.get("cpu_us_per_step")), _us(r.get("wall_us_per_step"))])
    return Section("C FMU step time from the C host, every saved model", level=3,
                   text="Each model in `models/` as a C FMU stepped by `fmu_step_host` at H = "
                        "its dt (one sub-step), the same zigzag, median over child processes "
                        "(3 in full runs; a single process had outliers of up to 2x on this shared "
                        "machine): the step cost grows with the "
                        "vectors kept and the polynomial terms (and RK4 costs four evaluations of the expansions per "
                        "sub-step, Euler one).",
                   headers=headers, rows=rows)
