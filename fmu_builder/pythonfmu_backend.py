"""The pythonfmu backend: a shipid model JSON as a PythonFMU co-simulation FMU (FMI 2.0).

The FMU holds PythonFMU's generic binary, the slave script :mod:`fmu_builder.pythonfmu_slave`
(numpy only, no shipid import, so a user can read and change it), the model JSON as
``resources/model.json`` and a short ``documentation/index.html``. Its variables, units and time
stepping are those of the C backend's FMU; see the slave's module docstring.

Running it needs a Python with numpy in the importing process: PythonFMU's binary calls into the
host's libpython (the model description says ``needsExecutionTool="true"``).
"""
from __future__ import annotations

import html
import json
import shutil
import sys
import tempfile
from pathlib import Path

from shipid_common.files import atomic_write
from fmu_builder.model_json import FORMAT, load_model

__all__ = ["FMI_VERSIONS", "MODEL_FORMAT", "SLAVE_MODULE", "SLAVE_SOURCE", "build", "publish"]

SLAVE_SOURCE = Path(__file__).with_name("pythonfmu_slave.py")
#: Module name of the slave inside the FMU (``resources/<name>.py``, ``slavemodule.txt``).
SLAVE_MODULE = "pythonfmu_slave"
MODEL_FORMAT = FORMAT
FMI_VERSIONS = (2,)


def build(model_json, out_fmu, fmi_version: int = 2) -> Path:
    """Pack a model JSON into a PythonFMU co-simulation FMU.

    Parameters
    ----------
    model_json : str or Path
        A shipid model JSON (``shipid.model.ship_model.ShipModel.save``).
    out_fmu : str or Path
        The FMU file to write (``.fmu``); its folder is created if needed.
    fmi_version : {2}
        PythonFMU exports FMI 2.0 only; use the C backend for FMI 3.0.

    Returns
    -------
    Path
        ``out_fmu``.

    Raises
    ------
    ValueError
        For another ``fmi_version`` or an ``out_fmu`` not ending in ``.fmu``; a file that is not a
        valid shipid model JSON raises ``ModelJSONError`` (a ValueError) naming the field.
    FileNotFoundError
        When ``model_json`` does not exist.

    Notes
    -----
    The model description that PythonFMU writes is completed by the slave's ``to_xml``: units
    (``UnitDefinitions`` and ``unit`` attributes), descriptions, ``ModelStructure/InitialUnknowns``
    (the outputs are ``initial="calculated"`` from the parameters ``u0 ... y0``), a GUID made from
    the SHA-256 of the model JSON and a DefaultExperiment whose step is the model's ``dt``.
    ``canGetAndSetFMUstate`` and ``canSerializeFMUstate`` are declared and implemented.
    """
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version {fmi_version!r}: the pythonfmu backend builds FMI 2.0 only "
                         f"(expected one of {FMI_VERSIONS}); use backend='c' for FMI 3.0")
    model_json, out_fmu = Path(model_json), Path(out_fmu)
    if out_fmu.suffix != ".fmu":
        raise ValueError(f"out_fmu {str(out_fmu)!r}: expected a file name ending in '.fmu'")
    if not model_json.is_file():
        raise FileNotFoundError(f"model JSON not found: {model_json}")
    # the whole model is checked (shipid_common.model_format, as shipid and the C backend check it) before
    # anything is written or the slave (which PythonFMU instantiates to describe it) runs
    model = load_model(model_json)
    data = json.loads(model.text)

    from pythonfmu import FmuBuilder

    with tempfile.TemporaryDirectory(prefix="shipid_pythonfmu_") as tmp:
        tmp = Path(tmp)
        src = tmp / "src"
        src.mkdir()
        script = src / f"{SLAVE_MODULE}.py"
        shutil.copyfile(SLAVE_SOURCE, script)
        model_copy = src / "model.json"
        model_copy.write_text(model.text, encoding="utf-8")
        docs = tmp / "documentation"
        docs.mkdir()
        (docs / "index.html").write_text(_documentation(data), encoding="utf-8")
        # FmuBuilder imports the script by module name from its folder and leaves that folder on
        # sys.path: isolate the import and undo both afterwards.
        saved_path = list(sys.path)
        saved_module = sys.modules.pop(SLAVE_MODULE, None)
        try:
            built = tmp / "out" / out_fmu.name
            FmuBuilder.build_FMU(script, dest=built, project_files=[model_copy],
                                 documentation_folder=docs,
                                 canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                                 canHandleVariableCommunicationStepSize=True)
        finally:
            sys.path[:] = saved_path
            sys.modules.pop(SLAVE_MODULE, None)
            if saved_module is not None:
                sys.modules[SLAVE_MODULE] = saved_module
        publish(built, out_fmu)
    return out_fmu


def publish(built: Path, out_fmu: Path) -> Path:
    """Copy the finished FMU ``built`` to ``out_fmu`` (:func:`shipid_common.files.atomic_write`).

    The FMU appears under its name only when complete; a failure at any point (full disk, an
    interrupt) leaves an existing ``out_fmu`` untouched and no temporary file.
    """
    out_fmu.parent.mkdir(parents=True, exist_ok=True)
    with open(built, "rb") as src, atomic_write(out_fmu, "wb") as fh:
        shutil.copyfileobj(src, fh)
    return out_fmu


def _documentation(data: dict) -> str:
    """A short HTML page: what the FMU is, its variables, the model's provenance."""
    ship = html.escape(str(data.get("ship", "")))
    integrator = data.get("integrator", {})
    rows = "".join(
        f"<tr><td>{name}</td><td>{kind}</td><td>{unit}</td><td>{html.escape(text)}</td></tr>"
        for name, kind, unit, text in _VARIABLE_TABLE
    )
    provenance = html.escape(json.dumps(data.get("provenance", {}), indent=1))
    outputs = data.get("outputs") or {}
    counts = [len((outputs.get(k) or {}).get("monomials") or []) for k in ("u", "v", "r")]
    poly = (f" with polynomial terms ({', '.join(map(str, counts))} monomials in du, dv, dr)"
            if any(counts) else "")
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>{ship} maneuvering model (PythonFMU)</title></head><body>"
        f"<h1>{ship} 3-DOF maneuvering model</h1>"
        f"<p>Kernel-expansion model{poly} identified by shipid, exported with PythonFMU (FMI 2.0 "
        "co-simulation). The slave script is <code>resources/pythonfmu_slave.py</code>; the model's "
        "numbers are in <code>resources/model.json</code>. Over a communication step the rudder is "
        "held and the state advances by n = ceil(H / dt - 1e-9) equal sub-steps with the "
        f"integrator ({html.escape(str(integrator.get('method')))}, dt = {integrator.get('dt')} s).</p>"
        "<table border='1'><tr><th>variable</th><th>causality</th><th>unit</th><th>meaning</th></tr>"
        f"{rows}</table><h2>Provenance</h2><pre>{provenance}</pre></body></html>\n"
    )


_VARIABLE_TABLE = (
    ("delta", "input", "rad", "rudder angle, MMG sign (positive turns to starboard)"),
    ("u, v", "output", "m/s", "surge and sway speed"),
    ("r", "output", "rad/s", "yaw rate"),
    ("psi", "output", "rad", "heading"),
    ("x, y", "output", "m", "earth-fixed position"),
    ("std_du, std_dv, std_dr", "output", "m/s2, m/s2, rad/s2",
     "RVR predictive standard deviation of the accelerations (0 for SVR)"),
    ("out_of_envelope", "output", "", "true while (u, v, r, delta) is outside the training range"),
    ("u0, v0, r0, psi0, x0, y0", "parameter", "SI", "initial state"),
    ("dt", "parameter", "s", "internal integration step"),
    ("integrator", "parameter", "", "0 explicit Euler, 1 classical RK4"),
)
