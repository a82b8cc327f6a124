"""The native C backend: a model JSON becomes an FMI 2.0 or 3.0 co-simulation FMU.

The model's numbers are written as ``static const double`` arrays into ``model_data.c`` from the
template ``templates/model_data.c.in``; the engine (``csrc/shipmodel.c``) and the FMI glue
(``csrc/fmi2_glue.c`` or ``csrc/fmi3_glue.c``) are shared by every model and copied unchanged.
The system C compiler builds the shared library, and the FMU archive holds::

    modelDescription.xml
    binaries/linux64/<id>.so            (FMI 2)   or binaries/x86_64-linux/<id>.so (FMI 3)
    sources/*.c, *.h                    (+ sources/buildDescription.xml for FMI 3)
    resources/model.json
    documentation/index.html
"""
from __future__ import annotations

import html
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from string import Template
from xml.sax.saxutils import quoteattr

from shipid_common.files import atomic_write
from fmu_builder.model_json import INITIAL_STATE, OUTPUTS, ModelData, load_model

__all__ = ["CFLAGS", "FMI_VERSIONS", "FMUBuildError", "GENERATION_TOOL", "Variable", "build", "compile_shared",
           "model_identifier_for", "platform_folder", "render_build_description", "render_documentation",
           "render_model_data", "render_model_description", "variables", "write_archive"]

HERE = Path(__file__).resolve().parent
CSRC = HERE / "csrc"
TEMPLATES = HERE / "templates"
INCLUDE = HERE / "include"

FMI_VERSIONS = (2, 3)
ENGINE_FILES = ("shipmodel.h", "shipmodel.c")
HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
GLUE = {2: "fmi2_glue.c", 3: "fmi3_glue.c"}
#: compiler flags: C99, optimised, position independent, only the FMI symbols exported, no FMA
#: contraction (keeps the arithmetic identical to the Python model's).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off",
          "-Wall")
GENERATION_TOOL = "shipid fmu_builder (C backend)"
#: The C engine's codes of the kernels and integrators (csrc/shipmodel.h).
KERNEL_CODE = {"rbf": 0, "linear": 1}
INTEGRATOR_CODE = {"euler": 0, "rk4": 1}


class FMUBuildError(RuntimeError):
    """The FMU could not be generated or compiled."""


@dataclass(frozen=True)
class Variable:
    """One model variable, shared by the FMI 2 and FMI 3 descriptions (and csrc/shipmodel.h)."""

    name: str
    vr: int
    type: str              # "Real", "Integer", "Boolean"
    causality: str         # "input", "output", "parameter", "independent"
    variability: str       # "continuous", "discrete", "fixed"
    unit: str | None
    description: str
    start: object = None   # value for inputs and parameters
    initial: str | None = None
    min: object = None
    max: object = None


STATE_UNITS = {"u": "m/s", "v": "m/s", "r": "rad/s", "psi": "rad", "x": "m", "y": "m"}
STATE_TEXT = {
    "u": "surge velocity (forward)", "v": "sway velocity (to starboard)",
    "r": "yaw rate (clockwise seen from above)", "psi": "heading (clockwise from north)",
    "x": "position north (earth frame)", "y": "position east (earth frame)",
}
ACC_UNITS = {"u": "m/s2", "v": "m/s2", "r": "rad/s2"}


def variables(model: ModelData, fmi_version: int) -> list[Variable]:
    """The model variables in the order of the model description (value references of
    ``csrc/shipmodel.h``)."""
    out = [Variable("delta", 0, "Real", "input", "continuous", "rad",
                    "rudder angle, MMG sign: positive turns to starboard", start=0.0)]
    for k, name in enumerate(STATE_UNITS):
        out.append(Variable(name, 1 + k, "Real", "output", "continuous", STATE_UNITS[name],
                            STATE_TEXT[name], initial="calculated"))
    for k, name in enumerate(INITIAL_STATE):
        state = name[:-1]
        out.append(Variable(name, 7 + k, "Real", "parameter", "fixed", STATE_UNITS[state],
                            f"initial {STATE_TEXT[state]}", start=model.initial_state[name],
                            initial="exact"))
    out.append(Variable("dt", 13, "Real", "parameter", "fixed", "s",
                        "internal integration step; a communication interval H takes "
                        "ceil(H/dt - 1e-9) equal sub-steps", start=model.dt, initial="exact",
                        min=0.0))
    for k, name in enumerate(OUTPUTS):
        has = model.expansions[name].has_variance
        out.append(Variable(f"std_d{name}", 14 + k, "Real", "output", "continuous",
                            ACC_UNITS[name],
                            f"predictive standard deviation of d{name}/dt (RVR)"
                            + ("" if has else "; always 0: this expansion has no variance"),
                            initial="calculated"))
    out.append(Variable("integrator", 17, "Integer", "parameter", "fixed", None,
                        "integrator: 0 explicit Euler, 1 classical RK4",
                        start=0 if model.method == "euler" else 1, initial="exact", min=0, max=1))
    out.append(Variable("out_of_envelope", 18, "Boolean", "output", "discrete", None,
                        "true while (u, v, r, delta) lie outside the training range",
                        initial="calculated"))
    if fmi_version == 3:
        out.insert(0, Variable("time", 19, "Real", "independent", "continuous", "s",
                               "simulation time"))
    return out


# ---------------------------------------------------------------------- rendering helpers
_C_DOUBLE = re.compile(r"-?[0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?")


def _c_double(value: float) -> str:
    """A C double literal that parses back to exactly ``value`` (repr is the shortest round trip).

    Only a float (or int) reaches here, and only digits, a sign, a point and an exponent leave
    (``INFINITY`` for the envelope's unbounded sides); anything else is a bug and raises.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FMUBuildError(f"a number for the C source: expected a float, got {type(value).__name__}")
    value = float(value)
    if value == math.inf:
        return "INFINITY"
    if value == -math.inf:
        return "-INFINITY"
    text = repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    if not _C_DOUBLE.fullmatch(text):
        raise FMUBuildError(f"a number for the C source: expected a finite float, got {text}")
    return text


def _c_array(name: str, values: list) -> str:
    if not values:
        values = [0.0]  # C has no empty arrays; n_vectors = 0 keeps it unread
    body = ",\n    ".join(", ".join(_c_double(v) for v in values[i:i + 4])
                          for i in range(0, len(values), 4))
    return f"static const double {name}[{len(values)}] = {{\n    {body}\n}};\n"


def _c_int(value) -> str:
    if isinstance(value, bool) or not isinstance(value, int) or not -2**31 < value < 2**31:
        raise FMUBuildError(f"an integer for the C source: expected a C int, got {value!r}")
    return str(value)


def _c_int_array(name: str, values: list) -> str:
    if not values:
        values = [0]  # C has no empty arrays; n_monomials = 0 keeps it unread
    body = ",\n    ".join(", ".join(_c_int(v) for v in values[i:i + 4])
                          for i in range(0, len(values), 4))
    return f"static const int {name}[{len(values)}] = {{\n    {body}\n}};\n"


def _c_bytes(text: str) -> tuple[int, str]:
    """``text`` as the body of a C ``unsigned char`` array: its UTF-8 bytes and a final 0, as
    decimal numbers, 16 a line. No character of ``text`` reaches the C source."""
    data = list(text.encode("utf-8")) + [0]
    lines = (", ".join(str(b) for b in data[i:i + 16]) for i in range(0, len(data), 16))
    return len(data), ",\n    ".join(lines)


def _template(name: str) -> Template:
    return Template((TEMPLATES / name).read_text(encoding="utf-8"))


def render_model_data(model: ModelData) -> str:
    """The C source ``model_data.c`` holding the model's numbers."""
    arrays, inits = [], []
    for name in OUTPUTS:
        e = model.expansions[name]
        centres = [c for row in e.centres for c in row]
        # the comment holds generated names and counts only, no text of the model file
        arrays.append(f"/* d{name}/dt: {e.n_vectors} vectors, {('rbf', 'linear')[KERNEL_CODE[e.kernel]]} "
                      f"kernel, {e.n_monomials} monomials */\n")
        arrays.append(_c_array(f"{name}_centres", centres))
        arrays.append(_c_array(f"{name}_weights", e.weights))
        arrays.append(_c_array(f"{name}_input_mean", e.input_mean))
        arrays.append(_c_array(f"{name}_input_scale", e.input_scale))
        if e.has_variance:
            arrays.append(_c_array(f"{name}_sigma", [s for row in e.sigma for s in row]))
        if e.n_monomials:
            arrays.append(_c_int_array(f"{name}_monomials", [x for row in e.monomials for x in row]))
            arrays.append(_c_array(f"{name}_monomial_weights", e.monomial_weights))
        arrays.append("\n")
        inits.append(
            "        {{ {m}, {kernel}, {gamma}, {n}_centres, {n}_weights, {bias}, {n}_input_mean, "
            "{n}_input_scale, {om}, {os}, {hv}, {nv}, {sig},\n"
            "          {p}, {pe}, {mono}, {mw} }}".format(
                m=_c_int(e.n_vectors), kernel=KERNEL_CODE[e.kernel], gamma=_c_double(e.gamma),
                n=name, bias=_c_double(e.bias), om=_c_double(e.output_mean),
                os=_c_double(e.output_scale), hv=1 if e.has_variance else 0,
                nv=_c_double(e.noise_variance if e.has_variance else 0.0),
                sig=f"{name}_sigma" if e.has_variance else "NULL",
                p=_c_int(e.n_monomials), pe=_c_int(e.max_exponent),
                mono=f"{name}_monomials" if e.n_monomials else "NULL",
                mw=f"{name}_monomial_weights" if e.n_monomials else "NULL"))
    name_size, name_bytes = _c_bytes(model.ship)
    if not re.fullmatch(r"[0-9a-f]{64}", model.sha256):
        raise FMUBuildError(f"sha256 {model.sha256!r}: expected 64 hex digits")
    return _template("model_data.c.in").substitute(
        name_size=name_size,
        name_bytes=name_bytes,
        sha256=model.sha256,
        token=model.token,
        arrays="".join(arrays),
        expansions=",\n".join(inits),
        envelope_low=", ".join(_c_double(v) for v in model.envelope_low),
        envelope_high=", ".join(_c_double(v) for v in model.envelope_high),
        integrator=INTEGRATOR_CODE[model.method],
        dt=_c_double(model.dt),
        initial_state=", ".join(_c_double(model.initial_state[k]) for k in INITIAL_STATE),
        max_vectors=_c_int(model.max_basis - 1),
        max_exponent=_c_int(max(e.max_exponent for e in model.expansions.values())),
        shared_standardisation=int(all(
            model.expansions[k].input_mean == model.expansions["u"].input_mean
            and model.expansions[k].input_scale == model.expansions["u"].input_scale
            for k in OUTPUTS)),
    )


def _xml_number(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def _variable_xml(var: Variable, fmi_version: int) -> str:
    attrs = [f"name={quoteattr(var.name)}", f'valueReference="{var.vr}"',
             f"description={quoteattr(var.description)}", f'causality="{var.causality}"',
             f'variability="{var.variability}"']
    if var.initial is not None and var.causality != "input":
        attrs.append(f'initial="{var.initial}"')
    type_attrs = []
    if var.unit:
        type_attrs.append(f'unit="{var.unit}"')
    if var.min is not None:
        type_attrs.append(f'min="{_xml_number(var.min)}"')
    if var.max is not None:
        type_attrs.append(f'max="{_xml_number(var.max)}"')
    if var.start is not None:
        start = var.start
        if var.type == "Boolean":
            start = bool(start)
        type_attrs.append(f'start="{_xml_number(start)}"')
    if fmi_version == 2:
        inner = f"<{var.type}" + "".join(" " + a for a in type_attrs) + "/>"
        return ("    <ScalarVariable " + " ".join(attrs) + ">\n      " + inner
                + "\n    </ScalarVariable>")
    tag = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}[var.type]
    return f"    <{tag} " + " ".join(attrs + type_attrs) + "/>"


UNITS = {
    "m": {"m": 1}, "s": {"s": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1}, "rad/s": {"s": -1, "rad": 1}, "rad/s2": {"s": -2, "rad": 1},
}


def _unit_definitions(used: list[str]) -> str:
    rows = ["  <UnitDefinitions>"]
    for name in UNITS:
        if name in used:
            base = " ".join(f'{k}="{v}"' for k, v in UNITS[name].items())
            rows.append(f'    <Unit name="{name}">\n      <BaseUnit {base}/>\n    </Unit>')
    rows.append("  </UnitDefinitions>")
    return "\n".join(rows)


def render_model_description(model: ModelData, fmi_version: int, model_identifier: str,
                             source_files: list[str], stop_time: float = 100.0) -> str:
    """The ``modelDescription.xml`` text for FMI ``fmi_version`` (2 or 3)."""
    _check_identifier(model_identifier)
    vars_ = variables(model, fmi_version)
    outputs = [v for v in vars_ if v.causality == "output"]
    # Direct feedthrough: the state outputs u ... y depend on no input within a step (they are
    # states); the predictive std and the envelope flag are functions of the current delta.
    if fmi_version == 2:
        index = {v.vr: i + 1 for i, v in enumerate(vars_)}  # 1-based positions
        delta = index[0]

        def deps(v):
            if v.name in STATE_UNITS:
                return ' dependencies=""'
            return f' dependencies="{delta}" dependenciesKind="dependent"'

        out_xml = "\n".join(f'      <Unknown index="{index[v.vr]}"{deps(v)}/>' for v in outputs)
        init_xml = "\n".join(f'      <Unknown index="{index[v.vr]}"/>' for v in outputs)
        files = "\n".join(f'      <File name="{f}"/>' for f in source_files)
    else:
        def deps(v):
            if v.name in STATE_UNITS:
                return ' dependencies=""'
            return ' dependencies="0" dependenciesKind="dependent"'

        out_xml = "\n".join(f'    <Output valueReference="{v.vr}"{deps(v)}/>' for v in outputs)
        init_xml = "\n".join(f'    <InitialUnknown valueReference="{v.vr}"/>' for v in outputs)
        files = ""
    poly = (" with polynomial terms" if any(model.expansions[k].n_monomials for k in OUTPUTS)
            else "")
    description = (f"3-DOF maneuvering model of {model.ship} (Lpp {model.lpp:g} m, scale "
                   f"1:{model.scale:g}) identified by shipid: kernel expansions of the "
                   f"accelerations{poly}, {model.method} integration")
    text = _template(f"modelDescription{fmi_version}.xml.in").substitute(
        model_name=html.escape(model.ship, quote=True),
        token=model.token,
        description=html.escape(description, quote=True),
        generation_tool=GENERATION_TOOL,
        date=datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        model_identifier=model_identifier,
        source_files=files,
        unit_definitions=_unit_definitions([v.unit for v in vars_ if v.unit]),
        stop_time=_xml_number(float(stop_time)),
        step_size=_xml_number(model.dt),
        variables="\n".join(_variable_xml(v, fmi_version) for v in vars_),
        outputs=out_xml,
        initial_unknowns=init_xml,
    )
    return text


def render_build_description(model_identifier: str, source_files: list[str]) -> str:
    """``sources/buildDescription.xml`` (FMI 3)."""
    _check_identifier(model_identifier)
    files = "\n".join(f'      <SourceFile name="{f}"/>' for f in source_files)
    return _template("buildDescription.xml.in").substitute(model_identifier=model_identifier,
                                                           source_files=files)


def render_documentation(model: ModelData, fmi_version: int) -> str:
    """``documentation/index.html``: variables, units and provenance."""
    rows = "\n".join(
        f"<tr><td>{html.escape(v.name)}</td><td>{v.vr}</td><td>{v.causality}</td>"
        f"<td>{html.escape(v.unit or '-')}</td><td>{html.escape(v.description)}</td></tr>"
        for v in variables(model, fmi_version))
    e = model.expansions
    return _template("index.html.in").substitute(
        model_name=html.escape(model.ship),
        fmi_version=f"{fmi_version}.0",
        variable_rows=rows,
        lpp=_xml_number(model.lpp),
        scale=f"{model.scale:g}",
        vectors=", ".join(str(e[k].n_vectors) for k in OUTPUTS) + (
            "; monomials " + ", ".join(str(e[k].n_monomials) for k in OUTPUTS)
            if any(e[k].n_monomials for k in OUTPUTS) else ""),
        estimators=html.escape(", ".join(e[k].estimator or "?" for k in OUTPUTS)),
        envelope=html.escape(f"low {model.envelope_low}, high {model.envelope_high}"),
        method=model.method,
        dt=_xml_number(model.dt),
        sha256=model.sha256,
        provenance=html.escape(json.dumps(model.provenance, indent=1, default=str)),
    )


# ---------------------------------------------------------------------- platform and compiler
def platform_folder(fmi_version: int) -> str:
    """The ``binaries/`` sub-folder of this machine for FMI ``fmi_version``."""
    machine = platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return "linux64" if fmi_version == 2 else "x86_64-linux"
    if sys.platform.startswith("linux") and machine in ("aarch64", "arm64") and fmi_version == 3:
        return "aarch64-linux"
    raise FMUBuildError(
        f"no FMI {fmi_version} binary folder for platform {sys.platform}/{machine}; "
        "expected Linux x86_64 (or aarch64 for FMI 3)")


def _check_identifier(ident) -> str:
    if not isinstance(ident, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident):
        raise FMUBuildError(f"model_identifier {str(ident)[:80]!r}: expected a C identifier "
                            "([A-Za-z_][A-Za-z0-9_]*)")
    return ident


def model_identifier_for(out_fmu: Path) -> str:
    """A C identifier from the FMU file name (``KCS.fmu`` -> ``KCS``)."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", Path(out_fmu).stem)
    if not ident or ident[0].isdigit():
        ident = "m_" + ident
    return ident


def compile_shared(sources: list[Path], include_dir: Path, out_so: Path, cc: str | None = None) -> Path:
    """Compile C sources into a shared library with the system C compiler (``$CC`` or ``cc``)."""
    compiler = cc or os.environ.get("CC") or "cc"
    if shutil.which(compiler) is None:
        raise FMUBuildError(f"C compiler {compiler!r} not found; expected cc (or $CC) on PATH")
    cmd = [compiler, *CFLAGS, f"-I{include_dir}", "-o", str(out_so),
           *[str(s) for s in sources], "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FMUBuildError(f"compilation failed ({' '.join(cmd)}):\n{proc.stderr}")
    return out_so


# ---------------------------------------------------------------------- build
def build(model_json, out_fmu, fmi_version: int = 2, model_identifier: str | None = None,
          cc: str | None = None, stop_time: float = 100.0) -> Path:
    """Build a native co-simulation FMU from a shipid model JSON.

    Parameters
    ----------
    model_json : str or Path
        The model file written by ``shipid.model.ship_model.ShipModel.save``.
    out_fmu : str or Path
        The FMU to write (``.fmu``); its stem is the model identifier unless given.
    fmi_version : {2, 3}
    model_identifier : str, optional
        C identifier of the binary (default: from the file name).
    cc : str, optional
        C compiler (default ``$CC`` or ``cc``).
    stop_time : float
        DefaultExperiment stop time, s.

    Returns
    -------
    Path
        ``out_fmu``.

    Raises
    ------
    ModelJSONError
        The model file is not a valid shipid model.
    FMUBuildError
        Unknown FMI version, unsupported platform or a compiler error.
    """
    if fmi_version not in FMI_VERSIONS:
        raise FMUBuildError(f"fmi_version {fmi_version!r}, expected one of {FMI_VERSIONS}")
    model = load_model(model_json)
    out_fmu = Path(out_fmu)
    ident = _check_identifier(model_identifier or model_identifier_for(out_fmu))
    folder = platform_folder(fmi_version)
    c_sources = [GLUE[fmi_version], "shipmodel.c", "model_data.c"]
    with tempfile.TemporaryDirectory(prefix="fmu_builder_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        for name in ENGINE_FILES + (GLUE[fmi_version],):
            shutil.copy2(CSRC / name, src / name)
        for name in HEADERS[fmi_version]:
            shutil.copy2(INCLUDE / f"fmi{fmi_version}" / name, src / name)
        (src / "model_data.c").write_text(render_model_data(model), encoding="utf-8")
        if fmi_version == 3:
            (src / "buildDescription.xml").write_text(
                render_build_description(ident, c_sources), encoding="utf-8")
        binaries = root / "binaries" / folder
        binaries.mkdir(parents=True)
        compile_shared([src / f for f in c_sources], src, binaries / f"{ident}.so", cc=cc)
        (root / "modelDescription.xml").write_text(
            render_model_description(model, fmi_version, ident, c_sources, stop_time),
            encoding="utf-8")
        (root / "resources").mkdir()
        (root / "resources" / "model.json").write_text(model.text, encoding="utf-8")
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(
            render_documentation(model, fmi_version), encoding="utf-8")
        write_archive(root, out_fmu)
    return out_fmu


def write_archive(root: Path, out_fmu: Path) -> Path:
    """Zip the folder ``root`` into ``out_fmu`` (:func:`shipid_common.files.atomic_write`).

    The archive appears under its name only when complete; a failure at any point (full disk,
    an interrupt) leaves an existing ``out_fmu`` untouched and no temporary file.
    """
    out_fmu = Path(out_fmu)
    out_fmu.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(out_fmu, "wb") as fh, zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(root.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(root).as_posix())
    return out_fmu
