"""Is an FMU fmu_builder's own? Checked before its binary is loaded, with nothing of it run.

The packed model JSON must pass the shared validator (:func:`shipid_common.model_format.check_model`)
and what the FMU holds must be byte for byte what fmu_builder generates from that model: for a C
FMU every file of ``sources/`` and ``modelDescription.xml`` (all but its generation date and
``generationTool``, which names the shipid version that built it), for a pythonfmu FMU the slave script and PythonFMU's own binary.
"""
from __future__ import annotations

import json
import math
import re
import zipfile
from pathlib import Path

from fmu_builder.problem import Problem

__all__ = ["NOT_LOADED", "provenance_problems"]

#: the end of every provenance problem: the FMU's binary is not loaded
NOT_LOADED = "; the binary is not loaded"
_DATE = re.compile(r'generation(?:DateAndTime|Tool)="[^"]*"')


def provenance_problems(fmu_path: Path) -> list[Problem]:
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
        return [Problem(where, "missing: expected the model JSON fmu_builder packs" + NOT_LOADED)]
    try:
        text = files[where].decode("utf-8")
        model = parse_model(json.loads(text), text=text, path=Path(where))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        if not isinstance(err, ModelJSONError):
            err = f"{where}: cannot read a model JSON ({err})"
        return [Problem("model JSON", f"{err}{NOT_LOADED}")]
    if "sources/model_data.c" in files:
        return _c_provenance(files, model)
    if "resources/slavemodule.txt" in files:
        return _pythonfmu_provenance(files)
    return [Problem("sources", "neither sources/model_data.c (fmu_builder's C backend) nor resources/"
                               "slavemodule.txt (its pythonfmu backend): not an FMU of fmu_builder" + NOT_LOADED)]


def _xml_root(files: dict):
    import xml.etree.ElementTree as ET

    try:
        return ET.fromstring(files.get("modelDescription.xml", b""))
    except ET.ParseError:
        return None


def _c_provenance(files: dict, model) -> list[Problem]:
    from fmu_builder import c_backend as cb
    from fmu_builder.c_layout import IDENTIFIER

    root = _xml_root(files)
    version = {"2.0": 2, "3.0": 3}.get(root.get("fmiVersion") if root is not None else None)
    cosim = root.find("CoSimulation") if root is not None else None
    ident = cosim.get("modelIdentifier", "") if cosim is not None else ""
    experiment = root.find("DefaultExperiment") if root is not None else None
    try:
        stop_time = float(experiment.get("stopTime"))
    except (AttributeError, TypeError, ValueError):
        stop_time = math.nan
    if version is None or not IDENTIFIER.fullmatch(ident) or not math.isfinite(stop_time):
        return [Problem("modelDescription.xml", "expected fmu_builder's description (fmiVersion 2.0 or 3.0, a C "
                                                "modelIdentifier, a DefaultExperiment stopTime)" + NOT_LOADED)]
    expected = {f"sources/{name}": data for name, data in cb.c_sources(model, version, ident).items()}
    problems = []
    for name in sorted(set(expected) | {n for n in files if n.startswith("sources/")}):
        if name not in expected:
            problems.append(Problem(name, "a source fmu_builder does not write" + NOT_LOADED))
        elif files.get(name) != expected[name]:
            problems.append(Problem(name, ("missing" if name not in files else
                                           "differs from what fmu_builder generates from resources/model.json")
                                    + NOT_LOADED))
    description = cb.render_model_description(model, version, ident, cb.compiled_sources(version), stop_time)
    got = files["modelDescription.xml"].decode("utf-8", errors="replace")
    if _DATE.sub("", got) != _DATE.sub("", description):
        problems.append(Problem("modelDescription.xml", "differs from what fmu_builder generates from "
                                                        "resources/model.json" + NOT_LOADED))
    binaries = [n for n in files if n.startswith("binaries/")]
    allowed = re.compile(rf"binaries/[A-Za-z0-9_-]+/{ident}\.(so|dll|dylib)")
    for name in binaries:
        if not allowed.fullmatch(name):
            problems.append(Problem(name, f"expected only binaries/<platform>/{ident}.so (or .dll, .dylib)"
                                    + NOT_LOADED))
    return problems


def _pythonfmu_provenance(files: dict) -> list[Problem]:
    import pythonfmu

    from fmu_builder.pythonfmu_backend import SLAVE_MODULE, SLAVE_SOURCE

    expected = {"resources/slavemodule.txt": SLAVE_MODULE.encode(),
                f"resources/{SLAVE_MODULE}.py": SLAVE_SOURCE.read_bytes()}
    problems = []
    for name, data in expected.items():
        if files.get(name) != data:
            problems.append(Problem(name, "differs from fmu_builder's pythonfmu slave" + NOT_LOADED))
    package = Path(pythonfmu.__file__).parent
    known = set(expected) | {"resources/model.json"}
    for name in sorted(n for n in files if n.startswith("resources/") and n not in known):
        # resources/ is on the slave's import path: any file there but PythonFMU's own (the copy
        # of the installed package that it packs) could be run
        original = package / name[len("resources/pythonfmu/"):] if name.startswith("resources/pythonfmu/") else None
        if original is None or not original.is_file() or original.read_bytes() != files[name]:
            problems.append(Problem(name, "a resource that is neither fmu_builder's nor PythonFMU's" + NOT_LOADED))
    shipped = package / "resources" / "binaries"
    for name in sorted(n for n in files if n.startswith("binaries/")):
        # PythonFMU renames its one binary per platform to <modelIdentifier>.<suffix>
        folder, suffix = Path(name).parent.name, Path(name).suffix
        originals = sorted((shipped / folder).glob(f"*{suffix}")) if suffix else []
        if len(originals) != 1 or originals[0].read_bytes() != files[name]:
            problems.append(Problem(name, "is not PythonFMU's binary" + NOT_LOADED))
    return problems


