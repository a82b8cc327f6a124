"""The heading autopilot as a small native FMI 2.0 co-simulation FMU.

The discrete PID of ``shipid.autopilot.design.HeadingAutopilot`` (same arithmetic, same order, no fused
multiply-add) compiled from ``csrc/autopilot/autopilot_fmu.c``, a unit of the shared FMI 2 glue
(``csrc/common/``, the glue of the ship FMU too): a C FMU needs no Python inside the importer (a
pythonfmu autopilot would need the host's libpython inside libcosim or ecos).

Variables (value references): inputs ``psi_ref`` (0), ``psi`` (1), ``r`` (2); outputs ``delta``
(3, the rudder order) and ``integral`` (4); parameters ``Kp`` (5), ``Ki`` (6), ``Kd`` (7), ``dt``
(8), ``rudder_limit`` (9), ``rudder_rate`` (10), ``delta0`` (11). One controller update per
``fmi2DoStep`` from the inputs at the start of the step; the outputs do not depend on the inputs
at the same instant (no direct feedthrough), so a Jacobi master applies the order over the next
interval: ``shipid.autopilot.cosim.run_closed_loop(..., delay=1)`` is the same loop.

>>> from fmu_builder.autopilot_fmu import build_autopilot          # doctest: +SKIP
>>> build_autopilot("Autopilot.fmu", design.gains())               # doctest: +SKIP
"""
from __future__ import annotations

import hashlib
import json
import math
import numbers
import tempfile
from pathlib import Path
from xml.sax.saxutils import escape

from fmu_builder.c_backend import compile_shared, model_identifier_for, write_archive
from fmu_builder.c_layout import AUTOPILOT, GLUE, UNIT_INTERFACE, common_sources

SOURCE = AUTOPILOT / "autopilot_fmu.c"
#: (name, value reference, causality, unit, description)
VARIABLES = (
    ("psi_ref", 0, "input", "rad", "heading reference (MMG: clockwise from x, north)"),
    ("psi", 1, "input", "rad", "measured heading"),
    ("r", 2, "input", "rad/s", "measured yaw rate"),
    ("delta", 3, "output", "rad", "rudder order, MMG sign: positive to starboard"),
    ("integral", 4, "output", "rad.s", "integral of the heading error"),
    ("Kp", 5, "parameter", None, "proportional gain, rad of rudder per rad of heading error"),
    ("Ki", 6, "parameter", "1/s", "integral gain"),
    ("Kd", 7, "parameter", "s", "derivative gain on the measured yaw rate"),
    ("dt", 8, "parameter", "s", "controller step: must equal the communication step"),
    ("rudder_limit", 9, "parameter", "rad", "rudder saturation"),
    ("rudder_rate", 10, "parameter", "rad/s", "rudder rate limit"),
    ("delta0", 11, "parameter", "rad", "rudder order before the first step"),
)
PARAMETERS = ("Kp", "Ki", "Kd", "dt", "rudder_limit", "rudder_rate", "delta0")
DEFAULTS = {"Kp": 1.0, "Ki": 0.0, "Kd": 0.0, "dt": 0.1, "rudder_limit": 0.6108652381980153,
            "rudder_rate": 0.2492330171847902, "delta0": 0.0}
UNITS = {"rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad.s": {"rad": 1, "s": 1},
         "1/s": {"s": -1}, "s": {"s": 1}}


def _parameters(gains) -> dict:
    """The parameter start values: the defaults, overridden by ``gains``; each a finite number
    (it is written into the shipped C source as a literal, so nothing else may reach it)."""
    values = dict(DEFAULTS)
    for name, value in (gains or {}).items():
        if name not in PARAMETERS:
            continue
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise ValueError(f"gains[{name!r}]: expected a finite number, got {value!r}")
        values[name] = float(value)
    return values


def render_model_description(identifier: str, guid: str, values: dict) -> str:
    """The FMI 2.0 modelDescription.xml of the autopilot FMU."""
    units = []
    for name, dims in UNITS.items():
        attrs = " ".join(f'{k}="{v}"' for k, v in dims.items())
        units.append(f'    <Unit name="{name}"><BaseUnit {attrs}/></Unit>')
    variables = []
    for name, vr, causality, unit, text in VARIABLES:
        if causality == "input":
            extra, start = ' variability="continuous"', ' start="0.0"'
        elif causality == "output":
            extra, start = ' variability="discrete" initial="calculated"', ""
        else:
            extra, start = ' variability="fixed" initial="exact"', f' start="{values[name]!r}"'
        unit_attr = f' unit="{unit}"' if unit else ""
        variables.append(
            f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}"{extra}'
            f' description="{escape(text)}">\n      <Real{unit_attr}{start}/>\n    </ScalarVariable>')
    index = {name: k + 1 for k, (name, *_rest) in enumerate(VARIABLES)}
    outputs = "\n".join(f'      <Unknown index="{index[n]}" dependencies=""/>' for n in ("delta", "integral"))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="HeadingAutopilot" guid="{guid}"
  description="shipid heading autopilot: discrete PID with rudder saturation, rate limit and conditional-integration anti-windup"
  generationTool="shipid fmu_builder (autopilot)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
{chr(10).join(units)}
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="100.0" stepSize="{values['dt']!r}"/>
  <ModelVariables>
{chr(10).join(variables)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
    <InitialUnknowns>
{outputs}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_autopilot(out_fmu, gains=None, *, cc: str | None = None) -> Path:
    """Build the autopilot FMU with the design's gains and limits as parameter start values.

    Parameters
    ----------
    out_fmu : str or Path
        The FMU to write; its stem is the model identifier.
    gains : dict, optional
        ``Kp, Ki, Kd, dt, rudder_limit, rudder_rate`` (and ``delta0``), e.g.
        ``AutopilotDesign.gains()``; other keys are ignored. Missing ones take :data:`DEFAULTS`.
    cc : str, optional
        C compiler (default ``$CC`` or ``cc``).

    Returns
    -------
    Path
    """
    out_fmu = Path(out_fmu)
    ident = model_identifier_for(out_fmu)
    values = _parameters(gains)
    code = SOURCE.read_bytes()
    common = {name: path.read_bytes() for name, path in common_sources(2).items()}
    shipped = b"".join(common[name] for name in sorted(common)) + code
    digest = hashlib.sha256(shipped + json.dumps(values, sort_keys=True).encode()).hexdigest()
    guid = "{%s-%s-%s-%s-%s}" % (digest[:8], digest[8:12], digest[12:16], digest[16:20], digest[20:32])
    with tempfile.TemporaryDirectory(prefix="autopilot_fmu_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        # The token and the start values are written into the shipped source, so that sources/ rebuilds the same FMU.
        numbers = ", ".join(repr(values[n]) for n in PARAMETERS)
        header = f'#define AP_GUID "{guid}"\n#define AP_PARAMETERS {numbers}\n'
        (src / SOURCE.name).write_text(header + code.decode("ascii"), encoding="ascii")
        for name, data in common.items():
            (src / name).write_bytes(data)
        binaries = root / "binaries" / "linux64"
        binaries.mkdir(parents=True)
        c_files = [*GLUE[2], *(n for n in UNIT_INTERFACE if n.endswith(".c")), SOURCE.name]
        compile_shared([src / name for name in c_files], src, binaries / f"{ident}.so", cc=cc)
        (root / "modelDescription.xml").write_text(render_model_description(ident, guid, values),
                                                   encoding="utf-8")
        write_archive(root, out_fmu)
    return out_fmu


__all__ = ["build_autopilot", "DEFAULTS", "PARAMETERS", "VARIABLES"]
