"""The FMUs in two independent importers: libcosimpy (OSP libcosim, FMI 2) and ecospy (Ecos, FMI 2
and 3), driven by a rudder set through each importer's own API before every step.

The reference is fmpy stepping the same FMU with the same rudder (fmu_models.Slave). Both call
the same binary with the same input and the same communication step, so the outputs agree to
round-off; RTOL = 1e-9 of each channel's largest magnitude still catches an input applied one
step late or a step of the wrong length (relative differences of 1e-3 and more here).

PythonFMU FMUs run too, because these importers live in this Python process and PythonFMU's
binary calls into its libpython; the test at the end records what a host without Python sees.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmu_models import STATES, Slave, relative_error, rvr_like_model  # noqa: E402

from fmu_builder import build  # noqa: E402
from shipid.model.ship_model import ShipModel  # noqa: E402

RTOL = 1e-9
H = 0.25  # communication step, s: exact in binary and in libcosim's integer nanoseconds
needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")


def _libcosimpy():
    try:
        from libcosimpy import CosimLogging
        from libcosimpy.CosimExecution import CosimExecution  # noqa: F401
    except (ImportError, OSError) as err:  # OSError: its shared library failed to load
        pytest.skip(f"libcosimpy unavailable: {err}")
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.ERROR)
    import libcosimpy
    return libcosimpy


def _ecospy():
    try:
        import ecospy
    except (ImportError, OSError) as err:  # OSError: libecosc.so needs Debian's libtbb12
        pytest.skip(f"ecospy unavailable: {err}")
    ecospy.EcosLib.set_log_level("err")
    return ecospy


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("importers")
    model_json = rvr_like_model(tmp / "rvr.json")
    out = {"json": model_json, "py2": build(model_json, tmp / "PY2.fmu", backend="pythonfmu")}
    if shutil.which("cc") is not None:
        out["c2"] = build(model_json, tmp / "C2.fmu", fmi_version=2)
        out["c3"] = build(model_json, tmp / "C3.fmu", fmi_version=3)
    return out


def rudder(n_steps=120, amplitude=math.radians(25.0), period=15.0, phase=0.0):
    """A rudder that changes at every communication point: a sine of ``period`` s, in rad."""
    t = np.arange(n_steps + 1) * H
    return t, amplitude * np.sin(2.0 * np.pi * t / period + phase)


def fmpy_run(fmu, t, delta, tmp_path, name="ship"):
    unzip = tmp_path / f"unzip_{Path(fmu).stem}_{name}"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzip)
    slave = Slave(fmu, unzip, name=name).start()
    try:
        return slave.run(t, delta)
    finally:
        slave.close()


def cosim_run(fmu, runs):
    """libcosim: one execution with one slave per ``(instance_name, delta)`` in ``runs``; returns
    the states after each step, ``{name: (len(delta) - 1, 6)}``."""
    _libcosimpy()
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = CosimExecution.from_step_size(step_size=round(H * 1e9))  # nanoseconds
    override = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    assert execution.add_manipulator(override) and execution.add_observer(observer)
    slaves = {}
    for name in runs:
        index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name=name))
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
        slaves[name] = (index, refs)
    n_steps = len(next(iter(runs.values()))) - 1
    rows = {name: [] for name in runs}
    for k in range(n_steps):
        for name, (index, refs) in slaves.items():
            assert override.slave_real_values(index, [refs["delta"]], [float(runs[name][k])])
        assert execution.step(), f"libcosim step {k} failed: {execution.status()}"
        for name, (index, refs) in slaves.items():
            rows[name].append(observer.last_real_values(index, [refs[s] for s in STATES]))
    assert execution.status().current_time == round(n_steps * H * 1e9)
    return {name: np.array(r) for name, r in rows.items()}


def ecos_run(fmu, delta, name="ship"):
    """Ecos: states at every communication point, ``(len(delta), 6)``."""
    ecospy = _ecospy()
    structure = ecospy.EcosSimulationStructure()
    structure.add_model(name, str(fmu))
    sim = ecospy.EcosSimulation(structure=structure, step_size=H)
    try:
        assert sim.init()
        rows = [[sim.get_real(f"{name}::{s}") for s in STATES]]
        for k in range(len(delta) - 1):
            sim.set_real(f"{name}::delta", float(delta[k]))
            sim.step()
            rows.append([sim.get_real(f"{name}::{s}") for s in STATES])
        assert sim.get_time() == pytest.approx((len(delta) - 1) * H, abs=1e-12)
        sim.terminate()
    finally:
        sim.free()
        structure.free()
    return np.array(rows)


# ---------------------------------------------------------------------- libcosimpy (FMI 2)
@needs_cc
def test_libcosimpy_runs_the_c_fmu_like_fmpy(fmus, tmp_path):
    t, delta = rudder()
    got = cosim_run(fmus["c2"], {"ship": delta})["ship"]
    ref = fmpy_run(fmus["c2"], t, delta, tmp_path)
    assert relative_error(got, ref[1:]) <= RTOL
    # and both are the Python model (same integrator, same step)
    assert relative_error(got, ShipModel.load(fmus["json"]).simulate_rudder(t, delta)[1:]) <= RTOL
    assert np.ptp(got[:, 3]) > 0.3  # the rudder really steers the ship (psi range in rad)


@needs_cc
def test_libcosimpy_two_instances_in_one_execution_stay_independent(fmus, tmp_path):
    t, port = rudder()
    _, starboard = rudder(amplitude=math.radians(-10.0), period=9.0)
    got = cosim_run(fmus["c2"], {"a": port, "b": starboard})
    assert relative_error(got["a"], fmpy_run(fmus["c2"], t, port, tmp_path, "a")[1:]) <= RTOL
    assert relative_error(got["b"], fmpy_run(fmus["c2"], t, starboard, tmp_path, "b")[1:]) <= RTOL
    assert np.max(np.abs(got["a"][:, 3] - got["b"][:, 3])) > 0.1  # they did follow different rudders


def test_libcosimpy_runs_the_pythonfmu_fmu(fmus, tmp_path):
    t, delta = rudder(n_steps=60)
    got = cosim_run(fmus["py2"], {"ship": delta})["ship"]
    assert relative_error(got, fmpy_run(fmus["py2"], t, delta, tmp_path)[1:]) <= RTOL


# ---------------------------------------------------------------------- ecospy (FMI 2 and 3)
@needs_cc
@pytest.mark.parametrize("key", ["c2", "c3"], ids=["fmi2", "fmi3"])
def test_ecospy_runs_the_c_fmu_like_fmpy(fmus, tmp_path, key):
    t, delta = rudder()
    got = ecos_run(fmus[key], delta)
    assert relative_error(got, fmpy_run(fmus[key], t, delta, tmp_path)) <= RTOL


def test_ecospy_runs_the_pythonfmu_fmu(fmus, tmp_path):
    t, delta = rudder(n_steps=60)
    got = ecos_run(fmus["py2"], delta)
    assert relative_error(got, fmpy_run(fmus["py2"], t, delta, tmp_path)) <= RTOL


# ---------------------------------------------------------------------- a host without Python
@needs_cc
def test_a_host_without_python_runs_the_c_fmu_but_not_the_pythonfmu_one(fmus, tmp_path):
    """Ecos' own command-line simulator is a C++ program with no Python in it."""
    ecospy = _ecospy()
    binaries = Path(ecospy.__file__).parent / "binaries"
    if not (binaries / "ecos").is_file():
        pytest.skip("ecospy ships no ecos executable for this platform")
    ecos = tmp_path / "ecos"  # the wheel installs it without the executable bit
    shutil.copy(binaries / "ecos", ecos)
    ecos.chmod(0o755)
    env = dict(os.environ, LD_LIBRARY_PATH=str(binaries))

    def run(fmu):
        work = tmp_path / Path(fmu).stem
        work.mkdir()
        proc = subprocess.run([str(ecos), "simulate", "--path", str(fmu), "--stepSize", str(H),
                               "--stopTime", "5", "-l", "err"], cwd=work, env=env,
                              capture_output=True, text=True, timeout=60)
        return proc.returncode, sorted(work.glob("*.csv"))

    code, csvs = run(fmus["c2"])
    assert code == 0 and len(csvs) == 1
    lines = csvs[0].read_text().splitlines()
    assert len(lines) == 1 + round(5 / H) + 1  # header + t = 0 ... 5 s
    columns = [c.strip() for c in lines[0].split(",")]
    last = [float(v) for v in lines[-1].split(",")]
    t = np.arange(round(5 / H) + 1) * H
    ref = ShipModel.load(fmus["json"]).simulate_rudder(t, np.zeros_like(t))[-1]  # rudder at its start 0
    for i, name in enumerate(STATES):
        got = last[columns.index(f"instance::{name}[REAL]")]
        assert abs(got - ref[i]) <= 0.5e-6 + 1e-12, name  # Ecos' CSV prints six decimals
    code, csvs = run(fmus["py2"])
    # PythonFMU's binary needs the Python C API of a host interpreter: here the process dies
    # (SIGSEGV, exit 139, on this machine) instead of returning an FMI error.
    assert code != 0
