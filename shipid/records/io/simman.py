"""Readers of the SIMMAN 2008 KVLCC2 free-running test files (HSVA model scale, MARIN full scale).

The column layouts follow ``DATA.md`` of the data set (checked numerically against each other;
the file headers name some columns differently):

HSVA (``HSVA_CPMC_KVLCC2_Z_<delta0>_<psi_sw>[_S|_P].dat``, model scale 1:45.714, dt 0.05 s)
    4 header lines in cp1252, then 12 whitespace-separated numbers a line: t [s], x, y [m]
    (earth-fixed), psi [deg], dx/dt, dy/dt [m/s] (earth-fixed), r [deg/s], roll [deg],
    delta [deg, positive to port], n [rps], thrust [N], torque [N m].
MARIN (``MARIN_FREE_KVLCC2_<tc|zz>_<angle>_m.dat``, full scale)
    2-3 header lines, then 11 TAB-separated numbers a line printed as ``%.2E``: t [s, quantised],
    x, y [m], roll [deg], psi [deg], dx/dt, dy/dt [m/s], p [deg/s], r [deg/s],
    delta [deg, positive to port], n [rpm]. The printed time repeats once it needs more than
    three significant digits, so time is rebuilt as ``i * 0.02 * sqrt(45.714)`` s.

Both readers rotate the earth-fixed velocities into the body frame with the heading,
``u = xdot cos psi + ydot sin psi``, ``v = -xdot sin psi + ydot cos psi``, convert to radians,
unwrap the heading, and flip the rudder sign into the MMG convention (positive to starboard).
"""
from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from shipid.errors import RecordError
from shipid.records.io._text import BOM, _is_float, body_speeds, check_time, file_record, parse_table
from shipid.records.maneuvers import Maneuver
from shipid.records.record import Record, RecordMeta

__all__ = ["DATA_ENV", "HSVA_COLUMNS", "HSVA_HEADER_LINES", "HSVA_LPP", "hsva_maneuver",
           "HSVA_UNITS", "KVLCC2_SCALE", "looks_like_hsva", "looks_like_marin", "MARIN_COLUMNS",
           "MARIN_LPP", "marin_maneuver", "MARIN_MODEL_DT", "MARIN_UNITS", "read_hsva",
           "read_marin", "simman2008_dir"]

#: Scale ratio of the KVLCC2 models tested at HSVA and MARIN.
KVLCC2_SCALE = 45.714
#: Length between perpendiculars of the HSVA model (m) and of the full-scale ship (m).
HSVA_LPP = 7.0
MARIN_LPP = 320.0
#: Model-scale sampling step of the MARIN runs (s); the full-scale step is this times sqrt(scale).
MARIN_MODEL_DT = 0.02

HSVA_COLUMNS = ("t", "x", "y", "psi", "xdot", "ydot", "r", "roll", "delta", "n", "thrust", "torque")
HSVA_UNITS = ("s", "m", "m", "deg", "m/s", "m/s", "deg/s", "deg", "deg", "rps", "N", "N m")
MARIN_COLUMNS = ("t", "x", "y", "roll", "psi", "xdot", "ydot", "p", "r", "delta", "n")
MARIN_UNITS = ("s", "m", "m", "deg", "deg", "m/s", "m/s", "deg/s", "deg/s", "deg", "rpm")
HSVA_HEADER_LINES = 4

#: Environment variable naming the folder of the SIMMAN 2008 KVLCC2 data (holding ``hsva/`` and
#: ``marin/``), for an installation outside the repository's checkout.
DATA_ENV = "SHIPID_SIMMAN2008"

_HSVA_NAME = re.compile(r"_Z_(\d+(?:\.\d+)?)_(\d+(?:\.\d+)?)(?:_([SP]))?(?:\.dat)?$", re.IGNORECASE)
_MARIN_NAME = re.compile(r"_(tc|zz)_(-?\d+(?:\.\d+)?)(?:_m)?(?:\.dat)?$", re.IGNORECASE)


def simman2008_dir() -> Path:
    """The folder of the SIMMAN 2008 KVLCC2 data (see its DATA.md).

    ``$SHIPID_SIMMAN2008`` when set; else ``../shared/data/simman2008_kvlcc2`` beside the checkout
    this package was imported from (an editable install, as ``make`` does), or beside the current
    directory (a checkout run with a regular install), the first that exists. The folder may not
    exist: callers say what is missing, and the path returned then is the checkout's.
    """
    given = os.environ.get(DATA_ENV)
    if given:
        return Path(given).expanduser()
    tail = Path("shared") / "data" / "simman2008_kvlcc2"
    beside_package = Path(__file__).resolve().parents[3] / tail
    beside_cwd = Path.cwd().resolve().parent / tail
    return next((p for p in (beside_package, beside_cwd) if p.is_dir()), beside_package)


def looks_like_hsva(path: Path, head: list[str]) -> bool:
    """True when the first lines are an HSVA CPMC header."""
    return bool(head) and head[0].strip().upper().startswith("HSVA")


def looks_like_marin(path: Path, head: list[str]) -> bool:
    """True when the first line is the MARIN banner."""
    return bool(head) and head[0].strip().upper().startswith("MARIN")


# ---------------------------------------------------------------------------------- maneuvers
def hsva_maneuver(path: Path, header: list[str]) -> Maneuver:
    """The SIMMAN name of an HSVA run, from the file name, else from the third header line.

    HSVA's ``Z_10_05`` is a 10/5 zigzag with the first rudder to starboard (SIMMAN
    ``zigzag -10 -5``); a ``_P`` suffix puts the first rudder to port (``zigzag 10 5``).
    """
    match = _HSVA_NAME.search(path.name)
    if match:
        delta0, psi_sw, side = float(match[1]), float(match[2]), (match[3] or "S").upper()
    else:
        title = header[2] if len(header) > 2 else ""
        found = re.search(r"Z\s*(\d+(?:\.\d+)?)\D+(\d+(?:\.\d+)?)", title)
        if not found:
            raise RecordError(
                f"{path}: cannot tell the maneuver: file name does not match "
                f"'..._Z_<delta0>_<psi_sw>[_S|_P].dat' and header line 3 is {title.strip()!r}, "
                "expected e.g. 'Z10/5'"
            )
        delta0, psi_sw = float(found[1]), float(found[2])
        side = "P" if "port" in title.lower() else "S"
    sign = -1.0 if side == "S" else 1.0
    return Maneuver("zigzag", sign * delta0, sign * psi_sw)


def marin_maneuver(path: Path, header: list[str]) -> Maneuver:
    """The SIMMAN name of a MARIN run: ``zz_-20`` is ``zigzag -20 -20``, ``tc_-35`` ``turning -35``.

    Falls back on the second header line (``Zig-zag manoeuvring for KVLCC2 : -10 / 10`` or
    ``Turning / Pull-out manoeuvring for KVLCC2 : -35 (deg)``) when the file name does not say.
    """
    match = _MARIN_NAME.search(path.name)
    if match:
        angle = float(match[2])
        if match[1].lower() == "tc":
            return Maneuver("turning", angle)
        return Maneuver("zigzag", angle, angle)
    title = header[1] if len(header) > 1 else ""
    numbers = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", title.partition(":")[2])]
    if "zig" in title.lower() and len(numbers) >= 2:
        # SIMMAN writes "-10 / 10": the sign of the first angle gives the side of both.
        return Maneuver("zigzag", numbers[0], math.copysign(abs(numbers[1]), numbers[0]))
    if "turn" in title.lower() and numbers:
        return Maneuver("turning", numbers[0])
    raise RecordError(
        f"{path}: cannot tell the maneuver: file name does not match "
        f"'..._<tc|zz>_<angle>_m.dat' and header line 2 is {title.strip()!r}"
    )


# ---------------------------------------------------------------------------------- parsing
def _read_lines(path: Path) -> list[str]:
    try:
        raw = path.read_bytes()
        return raw.removeprefix(BOM).decode("cp1252").splitlines()
    except UnicodeDecodeError as err:  # cp1252 leaves 5 bytes undefined
        raise RecordError(f"{path}: not a cp1252 text file ({err})") from None


def _record(path: Path, t, x, y, psi_deg, xdot, ydot, r_degs, delta_deg, n_rps, meta: RecordMeta) -> Record:
    psi = np.unwrap(np.radians(psi_deg))
    u, v = body_speeds(psi, xdot, ydot)
    return file_record(path, t=t, u=u, v=v, r=np.radians(r_degs), psi=psi, x=x, y=y,
                       delta=-np.radians(delta_deg), n=n_rps, meta=meta)


def read_hsva(path: str | Path) -> Record:
    """Read an HSVA CPMC KVLCC2 file (model scale) into a :class:`~shipid.records.record.Record`.

    Parameters
    ----------
    path : str or Path
        An ``HSVA_CPMC_KVLCC2_Z_*.dat`` file.

    Returns
    -------
    Record
        Ship ``"KVLCC2"``, lpp 7.0 m, scale 45.714, MMG channels, source the file name,
        rudder convention of the source ``"simman"``.

    Raises
    ------
    RecordError
        If a line has the wrong number of columns, a field is not a finite number, or time is not
        strictly increasing; the message names the file and the line.
    """
    path = Path(path)
    lines = _read_lines(path)
    header = lines[:HSVA_HEADER_LINES]
    table, numbers = parse_table(path, lines, HSVA_HEADER_LINES, HSVA_COLUMNS, HSVA_UNITS)
    col = {name: table[:, k] for k, name in enumerate(HSVA_COLUMNS)}
    check_time(path, col["t"], numbers, strict=True)
    maneuver = hsva_maneuver(path, header)
    meta = RecordMeta(
        ship="KVLCC2", lpp=HSVA_LPP, scale=KVLCC2_SCALE, source=path.name, maneuver=maneuver.name,
        rudder_convention="simman", extra={"facility": "HSVA", "format": "hsva"},
    )
    return _record(path, col["t"], col["x"], col["y"], col["psi"], col["xdot"], col["ydot"],
                   col["r"], col["delta"], col["n"], meta)


def read_marin(path: str | Path) -> Record:
    """Read a MARIN free-running KVLCC2 file (full scale) into a :class:`~shipid.records.record.Record`.

    Time is rebuilt as ``i * 0.02 * sqrt(45.714)`` s (the printed column has three significant
    digits); the printed time is still checked to be non-decreasing and to agree with the
    rebuilt one to its printing precision. Revolutions are converted from rpm to rps.

    Parameters
    ----------
    path : str or Path
        A ``MARIN_FREE_KVLCC2_*_m.dat`` file.

    Returns
    -------
    Record
        Ship ``"KVLCC2"``, lpp 320 m, scale 1.0, MMG channels, source the file name, rudder
        convention of the source ``"simman"``.

    Raises
    ------
    RecordError
        If a line has the wrong number of columns, a field is not a finite number, or the time
        column runs backwards or away from the uniform step; the message names the file and line.
    """
    path = Path(path)
    lines = _read_lines(path)
    first = 0
    while first < len(lines) and not _is_numeric_line(lines[first]):
        first += 1
    header = lines[:first]
    table, numbers = parse_table(path, lines, first, MARIN_COLUMNS, MARIN_UNITS, sep="\t")
    col = {name: table[:, k] for k, name in enumerate(MARIN_COLUMNS)}
    printed = col["t"]
    check_time(path, printed, numbers, strict=False)
    dt = MARIN_MODEL_DT * math.sqrt(KVLCC2_SCALE)
    t = np.arange(printed.size) * dt
    # %.2E keeps 3 significant digits (a unit of the last digit is at most 1 % of the value) and
    # the true step differs from the nominal one by about 0.03 %: allow 1 % plus two steps.
    off = np.abs(printed - t) > 0.01 * np.abs(t) + 2 * dt
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise RecordError(
            f"{path}: line {numbers[i]}: printed time {printed[i]:g} s, expected about {t[i]:g} s "
            f"(sample {i} at the uniform step {dt:.4f} s); are lines missing?"
        )
    maneuver = marin_maneuver(path, header)
    meta = RecordMeta(
        ship="KVLCC2", lpp=MARIN_LPP, scale=1.0, source=path.name, maneuver=maneuver.name,
        rudder_convention="simman", extra={"facility": "MARIN", "format": "marin"},
    )
    return _record(path, t, col["x"], col["y"], col["psi"], col["xdot"], col["ydot"],
                   col["r"], col["delta"], col["n"] / 60.0, meta)


def _is_numeric_line(line: str) -> bool:
    fields = line.split()
    return bool(fields) and _is_float(fields[0])
