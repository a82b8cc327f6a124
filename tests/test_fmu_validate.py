"""fmu_builder.validate: clean for both backends, and a problem where each deliberate fault is.

Every broken FMU is a copy of a good one with one thing changed (an entry of the model
description, the packed model JSON, the binary); the test asserts that validate() names the
right place (``Problem.where``) and finds nothing else wrong. Such an FMU is no longer what
fmu_builder generates, so validate() refuses to load its binary unless told ``trusted=True``:
the tests of the binary's checks (c) and (d) say so, and test_edited_fmu_is_not_loaded shows
the refusal.
"""
from __future__ import annotations

import json
import shutil
import sys
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("fmu_manipulation_toolbox")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmu_models import rvr_like_model, svr_model  # noqa: E402

from fmu_builder import build  # noqa: E402
from fmu_builder.validate import Problem, default_rudder_series, validate  # noqa: E402

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The RVR-like model as C FMUs (FMI 2 and 3) and as a pythonfmu FMU; the SVR model as C FMI 2;
    the RVR-like model with 20 polynomial terms per output on both backends (C FMI 2 and 3)."""
    tmp = tmp_path_factory.mktemp("validate")
    rvr = rvr_like_model(tmp / "rvr.json")
    svr = svr_model(tmp / "svr.json")
    poly = rvr_like_model(tmp / "poly.json", n_monomials=20, ship="SYNTH-POLY")
    out = {"rvr_json": rvr, "svr_json": svr, "poly_json": poly, "tmp": tmp,
           "py2": build(rvr, tmp / "PY2.fmu", backend="pythonfmu"),
           "poly_py2": build(poly, tmp / "POLYPY2.fmu", backend="pythonfmu")}
    if shutil.which("cc") is not None:
        out["c2"] = build(rvr, tmp / "C2.fmu", backend="c", fmi_version=2)
        out["c3"] = build(rvr, tmp / "C3.fmu", backend="c", fmi_version=3)
        out["svr_c2"] = build(svr, tmp / "SVRC2.fmu", backend="c", fmi_version=2)
        out["poly_c2"] = build(poly, tmp / "POLYC2.fmu", backend="c", fmi_version=2)
        out["poly_c3"] = build(poly, tmp / "POLYC3.fmu", backend="c", fmi_version=3)
    return out


def rewrite(src: Path, dst: Path, member: str, change) -> Path:
    """Copy an FMU, passing one member's bytes through ``change`` (None removes the member)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == member or (member.endswith("/") and item.filename.startswith(member)):
                data = change(data)
                if data is None:
                    continue
            zout.writestr(item, data)
    return dst


def edit_description(src: Path, dst: Path, edit) -> Path:
    """Copy an FMU with ``edit(root)`` applied to its parsed modelDescription.xml."""
    def change(data):
        root = ET.fromstring(data)
        edit(root)
        return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    return rewrite(src, dst, "modelDescription.xml", change)


def variable(root, name):
    return next(v for v in root.find("ModelVariables") if v.get("name") == name)


def type_element(var):
    """The FMI 2 type child (Real, Integer...), or the FMI 3 variable element itself."""
    return var[0] if len(var) and var[0].tag in ("Real", "Integer", "Boolean", "String", "Enumeration") else var


def wheres(problems):
    return sorted({p.where for p in problems})


# ---------------------------------------------------------------------- clean
@pytest.mark.parametrize("key", ["py2", pytest.param("c2", marks=needs_cc), pytest.param("c3", marks=needs_cc),
                                 pytest.param("svr_c2", marks=needs_cc), "poly_py2",
                                 pytest.param("poly_c2", marks=needs_cc), pytest.param("poly_c3", marks=needs_cc)])
def test_both_backends_validate_clean(fmus, key):
    # includes the comparison of every output (states and std) with ShipModel.simulate_rudder to
    # validate()'s 1e-9 relative tolerance
    assert validate(fmus[key]) == []


@pytest.mark.parametrize("key", ["poly_py2", pytest.param("poly_c2", marks=needs_cc),
                                 pytest.param("poly_c3", marks=needs_cc)])
def test_polynomial_outputs_equal_python_model(fmus, key):
    """States and std outputs of both backends against ShipModel.simulate_rudder (the oracle)."""
    import fmpy
    from shipid.model.ship_model import ShipModel

    model = ShipModel.load(fmus["poly_json"])
    assert [model.expansions[k].n_monomials for k in "uvr"] == [20, 20, 20]
    t, delta = default_rudder_series(model.dt)
    names = ["u", "v", "r", "psi", "x", "y", "std_du", "std_dv", "std_dr"]
    res = fmpy.simulate_fmu(str(fmus[key]), start_time=float(t[0]), stop_time=float(t[-1]),
                            output_interval=float(t[1] - t[0]), output=names,
                            input=np.array(list(zip(t, delta)), dtype=[("time", float), ("delta", float)]))
    assert np.allclose(res["time"], t, rtol=0, atol=1e-12)
    states = model.simulate_rudder(t, delta)
    held = np.concatenate([delta[:1], delta[:-1]])  # outputs after a step see that step's rudder
    point = np.column_stack([states[:, :3], held])
    std = np.column_stack([model.expansions[k].predict(point, return_std=True)[1] for k in "uvr"])
    ref = np.hstack([states, std])
    got = np.column_stack([res[n] for n in names])
    # 1e-9 of each channel's largest magnitude: the brief's tolerance, far above the round-off
    # of exp and the dot products (~1e-15)
    err = np.abs(got - ref).max(axis=0) / np.abs(ref).max(axis=0)
    assert np.all(err < 1e-9), dict(zip(names, err))
    assert np.abs(states[:, 3]).max() > 0.1  # the rudder series really turns the ship


@needs_cc
def test_clean_over_a_given_series_and_model(fmus):
    # a turn with variable communication steps (0.3 s then 0.7 s), against the JSON file given
    t = np.concatenate([np.arange(0, 6, 0.3), 6 + np.arange(1, 10) * 0.7])
    delta = np.where(t > 1.0, -0.6, 0.0)
    assert validate(fmus["c2"], model_json=fmus["rvr_json"], t=t, delta=delta) == []


def test_default_series_exercises_substeps_and_both_rudder_signs():
    t, delta = default_rudder_series(0.1)
    assert np.allclose(np.diff(t), 0.25)  # 2.5 dt: n = 3 sub-steps of dt/1.2
    assert delta.max() == pytest.approx(np.radians(20)) and delta.min() == pytest.approx(-np.radians(20))


def test_problem_names_where_and_what():
    p = Problem("units: dt", "unit 'm', expected 's'")
    assert str(p) == "units: dt: unit 'm', expected 's'"


# ---------------------------------------------------------------------- broken on purpose
@needs_cc
def test_model_json_that_differs_from_the_binary(fmus, tmp_path):
    def change(data):
        model = json.loads(data)
        model["outputs"]["r"]["weights"][0] *= 1.001  # 0.1 % on one weight of the yaw expansion
        return json.dumps(model).encode()
    broken = rewrite(fmus["c2"], tmp_path / "B.fmu", "resources/model.json", change)
    problems = validate(broken, trusted=True)
    assert problems and all(p.where.startswith("outputs: ") for p in problems), problems
    assert any(p.where.startswith("outputs: r at") for p in problems)


@needs_cc
def test_monomial_weight_that_differs_from_the_binary(fmus, tmp_path):
    def change(data):
        model = json.loads(data)
        model["outputs"]["v"]["monomial_weights"][6] *= 1.001  # 0.1 % on the u r term of dv/dt
        return json.dumps(model).encode()
    broken = rewrite(fmus["poly_c2"], tmp_path / "B.fmu", "resources/model.json", change)
    problems = validate(broken, trusted=True)
    assert problems and all(p.where.startswith("outputs: ") for p in problems), problems
    assert any(p.where.startswith("outputs: v at") for p in problems)


MODELS = Path(__file__).resolve().parents[1] / "models"


@needs_cc
def test_ill_conditioned_posterior_validates_to_its_roundoff(tmp_path):
    """The paper-settings KCS RVR: its yaw posterior sums terms up to 3.5e10 times its predictive
    variance, so the C loops and numpy's einsum agree on std_dr only to 1.1e-8 of its largest
    value, which the flat 1e-9 used to report as a problem. The bound that validate() now allows
    (4 m eps |phi|^T |sigma| |phi|) still catches a 0.1 % change of one posterior entry."""
    from fmu_builder.oracle import std_roundoff
    from shipid.model.ship_model import ShipModel

    good = build(MODELS / "kcs_rvm_paper.json", tmp_path / "PAPER.fmu", backend="c", fmi_version=2)
    assert validate(good) == []
    model = ShipModel.load(MODELS / "kcs_rvm_paper.json")
    t, delta = default_rudder_series(model.dt)
    states = model.simulate_rudder(t, delta)
    point = np.column_stack([states[:, :3], np.concatenate([delta[:1], delta[:-1]])])
    e = model.expansions["r"]
    std = e.predict(point, return_std=True)[1]
    bound = std_roundoff(e, point, std) / std.max()
    # measured 1.12e-5 at the worst point, against the 1.12e-8 the two evaluations differ by
    assert 1e-6 < bound.max() < 1e-4

    def change(data):
        m = json.loads(data)
        m["outputs"]["r"]["sigma"][0][0] *= 1.001  # 0.1 % on the bias variance of dr/dt
        return json.dumps(m).encode()
    problems = validate(rewrite(good, tmp_path / "B.fmu", "resources/model.json", change), trusted=True)
    assert wheres(problems) and all(p.where.startswith("outputs: std_dr at") for p in problems), problems


def test_pythonfmu_against_another_model(fmus):
    # the pythonfmu FMU runs its packed JSON; compared with the SVR model everything differs
    problems = validate(fmus["py2"], model_json=fmus["svr_json"])
    assert {"u", "v", "r", "psi"} <= {p.where.split()[1] for p in problems if p.where.startswith("outputs:")}


@pytest.mark.parametrize("key", ["py2", pytest.param("c2", marks=needs_cc), pytest.param("c3", marks=needs_cc)])
def test_wrong_but_defined_unit(fmus, tmp_path, key):
    broken = edit_description(fmus[key], tmp_path / "B.fmu",
                              lambda root: type_element(variable(root, "dt")).set("unit", "m"))
    assert validate(broken, trusted=True) == [Problem("units: dt", "unit 'm', expected 's'")]


@needs_cc
def test_undefined_unit(fmus, tmp_path):
    broken = edit_description(fmus["c2"], tmp_path / "B.fmu",
                              lambda root: type_element(variable(root, "r")).set("unit", "deg/s"))
    assert wheres(validate(broken, trusted=True)) == ["fmpy", "units: r"]


@pytest.mark.parametrize("key", ["py2", pytest.param("c2", marks=needs_cc), pytest.param("c3", marks=needs_cc)])
def test_extra_value_reference(fmus, tmp_path, key):
    def edit(root):
        copy = ET.fromstring(ET.tostring(variable(root, "dt")))
        copy.set("name", "extra")
        copy.set("valueReference", "99")
        root.find("ModelVariables").append(copy)  # last: the FMI 2 ModelStructure indices stay valid
    broken = edit_description(fmus[key], tmp_path / "B.fmu", edit)
    problems = validate(broken, trusted=True)
    assert wheres(problems) == ["value reference 99 (extra)"], problems


@pytest.mark.parametrize("key", ["py2", pytest.param("c2", marks=needs_cc), pytest.param("c3", marks=needs_cc)])
def test_swapped_value_references(fmus, tmp_path, key):
    def edit(root):
        a, b = variable(root, "u0"), variable(root, "v0")
        va, vb = a.get("valueReference"), b.get("valueReference")
        a.set("valueReference", vb)
        b.set("valueReference", va)
    problems = validate(edit_description(fmus[key], tmp_path / "B.fmu", edit), trusted=True)
    # u0 now reaches the binary's v0 and back, so set/get alone round-trips; the initial outputs
    # (u = u0 just set) and the start values (u0 = 1.5 declared, 0 held) tell
    ends = {p.where.rsplit(" ", 1)[-1] for p in problems}
    assert ends == {"(u)", "(v)", "(u0)", "(v0)"}, problems


@pytest.mark.parametrize("key", ["py2", pytest.param("c2", marks=needs_cc)])
def test_start_value_that_the_binary_does_not_hold(fmus, tmp_path, key):
    broken = edit_description(fmus[key], tmp_path / "B.fmu",
                              lambda root: type_element(variable(root, "u0")).set("start", "1.25"))
    problems = validate(broken, trusted=True)
    # the binary starts from u0 = 1.5: the start check names u0, and the trajectories from
    # the description's initial state no longer match what the binary computes
    assert any(p.where.endswith("(u0)") and "1.25" in p.message for p in problems), problems


@needs_cc
def test_output_missing_from_model_structure(fmus, tmp_path):
    def edit(root):
        outputs = root.find("ModelStructure").find("Outputs")
        outputs.remove(outputs[0])
    assert wheres(validate(edit_description(fmus["c2"], tmp_path / "B.fmu", edit), trusted=True)) == ["fmpy", "fmutool"]


@needs_cc
def test_wrong_guid_fails_to_instantiate_without_crashing(fmus, tmp_path):
    broken = edit_description(fmus["c2"], tmp_path / "B.fmu",
                              lambda root: root.set("guid", "{00000000-0000-0000-0000-000000000000}"))
    problems = validate(broken, trusted=True)
    assert "instantiate" in wheres(problems) and "simulation" in wheres(problems), problems


@needs_cc
def test_missing_binary_is_reported_not_fatal(fmus, tmp_path):
    broken = rewrite(fmus["c2"], tmp_path / "B.fmu", "binaries/", lambda data: None)
    problems = validate(broken)
    assert problems and {"instantiate", "simulation"} <= set(wheres(problems)), problems


def test_not_an_fmu(tmp_path):
    (tmp_path / "x.fmu").write_text("not a zip")
    assert wheres(validate(tmp_path / "x.fmu")) == [str(tmp_path / "x.fmu")]
    assert wheres(validate(tmp_path / "missing.fmu")) == [str(tmp_path / "missing.fmu")]


@pytest.mark.parametrize("key, member, expected", [
    ("py2", "modelDescription.xml", None),  # PythonFMU writes the description: not compared
    pytest.param("c2", "modelDescription.xml", ["modelDescription.xml"], marks=needs_cc),
    pytest.param("c3", "modelDescription.xml", ["modelDescription.xml"], marks=needs_cc),
    # the model's hash is the GUID: the description differs with the sources
    pytest.param("c2", "resources/model.json", ["modelDescription.xml", "sources/model_data.c"], marks=needs_cc),
    pytest.param("c3", "sources/shipmodel.c", ["sources/shipmodel.c"], marks=needs_cc),
    ("py2", "resources/pythonfmu_slave.py", ["resources/pythonfmu_slave.py"]),
    ("py2", "binaries/linux64/SYNTH_RVR.so", ["binaries/linux64/SYNTH_RVR.so"]),
])
def test_edited_fmu_is_not_loaded(fmus, tmp_path, key, member, expected):
    """An FMU that is not what fmu_builder generates from its packed model is reported and its
    binary is not loaded: no problem of the checks (c) and (d), which need the binary, comes back."""
    def change(data):
        if member == "resources/model.json":
            model = json.loads(data)
            model["outputs"]["r"]["weights"][0] *= 1.001
            return json.dumps(model).encode()
        if member == "modelDescription.xml":
            return data.replace(b"3-DOF maneuvering model", b"3-DOF  maneuvering model").replace(
                b'description="Rudder angle', b'description="Rudder  angle')
        return data + b"\n"
    broken = rewrite(fmus[key], tmp_path / "B.fmu", member, change)
    problems = validate(broken)
    if expected is None:
        assert problems == [], problems
        return
    assert wheres(problems) == expected, problems
    assert all(p.message.endswith("the binary is not loaded") for p in problems), problems
    # the same FMU, trusted: the binary is loaded and checks (c) and (d) run
    assert not any(p.message.endswith("not loaded") for p in validate(broken, trusted=True))


@needs_cc
def test_cli_refuses_to_load_an_edited_fmu_unless_trusted(fmus, tmp_path, capsys):
    """``fmu-builder validate`` on an FMU whose C source was edited: exit 1, the source named,
    its binary not loaded; ``--trusted`` loads it (and the binary's own checks then pass)."""
    from fmu_builder.cli import main

    broken = rewrite(fmus["c2"], tmp_path / "B.fmu", "sources/shipmodel.c", lambda data: data + b"\n")
    assert main(["validate", str(broken)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and out[0].startswith("sources/shipmodel.c: ") and out[0].endswith("the binary is not loaded")
    assert main(["validate", "--trusted", str(broken)]) == 0
    assert capsys.readouterr().out.strip() == f"{broken}: valid"


@needs_cc
def test_foreign_fmu_runs_neither_its_binary_nor_the_oracle(fmus, tmp_path, monkeypatch):
    """An FMU that is not fmu_builder's own is refused before either child process starts: with
    both runners made to fail the test, validate() still returns the one provenance problem."""
    from fmu_builder import validate as validate_module

    def no_child(*args, **kwargs):
        raise AssertionError("a child process was started for an FMU that is not fmu_builder's own")

    broken = rewrite(fmus["c2"], tmp_path / "B.fmu", "sources/shipmodel.c", lambda data: data + b"\n")
    monkeypatch.setattr(validate_module, "run_oracle", no_child)
    monkeypatch.setattr(validate_module, "probe_fmu", no_child)
    assert wheres(validate(broken)) == ["sources/shipmodel.c"]


# ---------------------------------------------------------------------- the oracle in a child process
def test_fmu_builder_runs_the_oracle_in_a_child_process(fmus, monkeypatch):
    """fmu_builder imports nothing of shipid (tests/test_import_graph.py reads the imports); step (d)
    runs the Python model in a child process, as a user would. A child without shipid is one
    problem of step (d), named "oracle"; the binary is still checked (no value-reference problem)."""
    from fmu_builder import oracle

    assert "from shipid.model.ship_model import ShipModel" in oracle.ORACLE_CODE
    # sys.modules["shipid"] = None makes every import of shipid fail, as in a Python without it
    monkeypatch.setattr(oracle, "ORACLE_CODE", "import sys; sys.modules['shipid'] = None\n" + oracle.ORACLE_CODE)
    assert validate(fmus["py2"]) == [Problem(
        "oracle", "shipid is not importable in a child process (No module named 'shipid.errors'; 'shipid' is "
                  "not a package); expected shipid installed, to compare the outputs with the Python model")]


def test_a_model_that_shipid_refuses_is_a_problem_of_the_model_json(fmus, tmp_path):
    """The oracle child reports shipid's own message for a model file it refuses."""
    bad = tmp_path / "bad.json"
    data = json.loads(Path(fmus["svr_json"]).read_text())
    data["integrator"]["dt"] = -1.0
    bad.write_text(json.dumps(data))
    assert validate(fmus["py2"], model_json=bad) == [
        Problem("model JSON", f"{bad}: integrator.dt -1.0, expected a positive step in s")]
