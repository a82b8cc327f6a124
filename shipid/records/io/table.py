"""A user's own measurements as a plain table: a header row, then rows of numbers.

Trials logs, tank exports and spreadsheets carry the channels under their own names and units,
and none of the facts a :class:`~shipid.records.record.Record` needs (ship, Lpp, scale, rudder sign).
:func:`read_table` takes those facts as arguments, finds the channels by name (or by the
``columns`` mapping), converts the units that the header or ``units`` declares, and returns a
record in SI units and the MMG convention; ``shipid convert`` writes it as a shipid CSV, which
every command reads.

The table
    Lines starting with ``#`` and blank lines before the header are skipped. The header names
    the columns as ``name``, ``name[unit]`` or ``name (unit)``; names are matched to
    :data:`ALIASES` ignoring case, spaces, ``_`` and ``-``. Fields are separated by commas,
    semicolons or TABs (whichever the header uses), else by white space. Columns that are no
    channel (roll, thrust, a comment column of numbers) are read and left out.
Channels
    Required: time ``t``; heading ``psi``; rudder ``delta``; the speeds as body-frame ``u``,
    ``v`` or as earth-fixed ``xdot``, ``ydot`` (x north, y east; rotated by the heading as for
    the SIMMAN files). Optional: yaw rate ``r`` (else the derivative of the unwrapped heading),
    position ``x``, ``y`` (else the integrated earth-fixed velocity, from 0), propeller
    revolutions ``n`` (else the ``n`` argument, else 0). What was derived is said in the
    record's ``meta.extra["derived"]``.
Units
    :data:`UNITS` lists what each kind of channel accepts. Time, speeds and lengths default to
    s, m/s and m; an angle or a yaw rate without a declared unit is refused, since degrees
    read as radians pass every range check of a heading.
Axes and signs
    ``frame`` says the table's axes. ``"ned"`` (default; ships, MMG, SIMMAN): x north, y east,
    heading clockwise from north as a compass, v positive to starboard, r clockwise. ``"enu"``
    (ROS REP 103 and many robot and GNSS logs): x east, y north, heading (yaw) counterclockwise
    from east, v positive to port, r counterclockwise; they are turned into the record's
    north-east-down axes. Columns named for a direction (``north``, ``east``, ``vnorth``,
    ``veast``) mean that direction in either frame. ``rudder_convention`` says which way a
    positive rudder angle of the table turns the ship: ``"mmg"`` to starboard, ``"simman"`` to
    port (flipped into the record's MMG sign).

Examples
--------
>>> rec = read_table("trial.csv", ship="KCS", lpp=230.0, units={"psi": "deg", "delta": "deg",
...                  "r": "deg/s"}, rudder_convention="simman")           # doctest: +SKIP
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from shipid.errors import RecordError
from shipid.records.io._text import body_speeds, check_time, earth_velocities, file_record, parse_table
from shipid.records.record import Record, RecordMeta

__all__ = ["ALIASES", "aliases", "DEFAULT_UNITS", "DIRECTIONS", "FRAMES", "KINDS", "read_table",
           "UNITS"]

#: Accepted header names of each channel (compared without case, spaces, "_" and "-").
ALIASES = {
    "t": ("t", "time"),
    "u": ("u", "surge", "surgespeed", "surgevelocity"),
    "v": ("v", "sway", "swayspeed", "swayvelocity"),
    "r": ("r", "yawrate", "rateofturn", "rot"),
    "psi": ("psi", "heading", "hdg", "yaw"),
    "delta": ("delta", "rudder", "rudderangle"),
    "x": ("x", "north", "xe"),
    "y": ("y", "east", "ye"),
    "xdot": ("xdot", "dx/dt", "vnorth", "northvelocity"),
    "ydot": ("ydot", "dy/dt", "veast", "eastvelocity"),
    "n": ("n", "rps", "rpm", "revolutions", "propellerspeed", "shaftspeed"),
}
#: The aliases of :data:`ALIASES` that name a direction, not an axis: the same in either frame.
DIRECTIONS = {"x": ("north",), "y": ("east",), "xdot": ("vnorth", "northvelocity"),
              "ydot": ("veast", "eastvelocity")}
#: Axes a table may use (see the module docstring).
FRAMES = ("ned", "enu")
#: Kind of each channel, for its units.
KINDS = {"t": "time", "u": "speed", "v": "speed", "xdot": "speed", "ydot": "speed", "r": "rate",
         "psi": "angle", "delta": "angle", "x": "length", "y": "length", "n": "revolutions"}
#: Units accepted per kind, with the factor to SI (s, m/s, rad/s, rad, m, 1/s).
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "speed": {"m/s": 1.0, "kn": 1852.0 / 3600.0, "knots": 1852.0 / 3600.0, "km/h": 1.0 / 3.6},
    "rate": {"rad/s": 1.0, "deg/s": math.pi / 180.0, "deg/min": math.pi / 180.0 / 60.0},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "length": {"m": 1.0, "km": 1000.0},
    "revolutions": {"1/s": 1.0, "rps": 1.0, "hz": 1.0, "rpm": 1.0 / 60.0},
}
#: Unit of a kind when the table and ``units`` declare none (angles and rates must be declared).
DEFAULT_UNITS = {"time": "s", "speed": "m/s", "length": "m", "revolutions": "1/s"}
#: A header name with its unit: ``name[unit]`` or ``name (unit)``.
_NAMED_UNIT = re.compile(r"^(.*?)\s*(?:\[([^\]]*)\]|\(([^)]*)\))\s*$")


def _key(name: str) -> str:
    return re.sub(r"[\s_\-]", "", name.strip().lower())


def _split(line: str) -> tuple[list[str], str | None]:
    """The header's fields and the separator the table uses (None: white space)."""
    for sep in (",", ";", "\t"):
        if sep in line:
            return [f.strip() for f in line.rstrip().split(sep)], sep
    return line.split(), None


def _header(path: Path, lines: list[str]) -> int:
    """Index of the header line: the first that is neither blank nor a ``#`` comment."""
    for index, line in enumerate(lines):
        if line.strip() and not line.lstrip().startswith("#"):
            return index
    raise RecordError(f"{path}: no header line; expected a row of column names, then rows of numbers")


def aliases(frame: str = "ned") -> dict:
    """The header names of each channel of a table in ``frame``: :data:`ALIASES` for ``"ned"``;
    for ``"enu"`` the names of :data:`DIRECTIONS` change axis (a ``north`` column is y there)."""
    if frame == "ned":
        return ALIASES
    other = {"x": "y", "y": "x", "xdot": "ydot", "ydot": "xdot"}
    return {c: tuple(a for a in names if a not in DIRECTIONS.get(c, ())) + DIRECTIONS.get(other.get(c), ())
            for c, names in ALIASES.items()}


def _enu_to_ned(col: dict) -> dict:
    """The channels of an east-north-up table (heading counterclockwise from east, v to port) in
    the record's north-east-down axes (heading clockwise from north, v to starboard)."""
    out = dict(col)
    for a, b in (("x", "y"), ("xdot", "ydot")):
        if a in col:
            out[b] = col[a]
        if b in col:
            out[a] = col[b]
        if (a in col) != (b in col):
            out.pop(a if a in col else b)
    out["psi"] = 0.5 * math.pi - col["psi"]
    for c in ("v", "r"):
        if c in col:
            out[c] = -col[c]
    return out


def _channels(path: Path, names: list[str], columns: dict | None, units: dict | None,
              frame: str = "ned") -> dict:
    """``{channel: (column index, unit)}`` of the channels the header holds."""
    table_aliases = aliases(frame)
    plain, declared = [], []
    for name in names:
        match = _NAMED_UNIT.match(name)
        plain.append(match[1] if match else name)
        declared.append((match[2] or match[3]).strip() if match else None)
    found = {}
    given = dict(columns or {})
    for what, mapping in (("columns", given), ("units", units or {})):
        unknown = sorted(set(mapping) - set(ALIASES))
        if unknown:
            raise RecordError(f"{what}: unknown channels {unknown}; expected some of {sorted(ALIASES)}")
    for channel, column in given.items():
        hits = [k for k, (p, full) in enumerate(zip(plain, names)) if column in (p, full)]
        if not hits:
            raise RecordError(f"{path}: columns maps {channel!r} to {column!r}, but the header is {names}")
        found[channel] = hits[0]
    for k, p in enumerate(plain):
        for channel, names_of in table_aliases.items():
            if channel in given or _key(p) not in names_of:
                continue
            if channel in found and found[channel] != k:
                raise RecordError(f"{path}: columns {names[found[channel]]!r} and {names[k]!r} are both "
                                  f"{channel!r}; say which with columns={{{channel!r}: ...}}")
            found[channel] = k
    out = {}
    for channel, k in found.items():
        kind = KINDS[channel]
        unit = (units or {}).get(channel) or declared[k]
        if unit is None and _key(plain[k]) == "rpm":
            unit = "rpm"
        if unit is None:
            unit = DEFAULT_UNITS.get(kind)
        if unit is None:
            example = {"angle": "deg", "rate": "deg/s"}.get(kind, next(iter(UNITS[kind])))
            raise RecordError(f"{path}: column {names[k]!r} ({channel}) has no unit; declare it in the "
                              f"header ('{plain[k]}[{example}]') or give it (units={{{channel!r}: ...}}, "
                              f"shipid convert --units {channel}=...), one of {sorted(UNITS[kind])}")
        if unit.lower() not in UNITS[kind]:
            raise RecordError(f"{path}: column {names[k]!r} ({channel}) in {unit!r}; expected one of "
                              f"{sorted(UNITS[kind])}")
        out[channel] = (k, unit.lower())
    return out


def read_table(path, *, ship: str, lpp: float, scale: float = 1.0, rudder_convention: str = "mmg",
               maneuver: str = "other", columns: dict | None = None, units: dict | None = None,
               n: float | None = None, source: str | None = None, frame: str = "ned") -> Record:
    """Read a table of measurements (see the module docstring) into a Record.

    Parameters
    ----------
    path : str or Path
        The table (UTF-8 text).
    ship : str
        Ship name; records of one model must share it.
    lpp : float
        Length between perpendiculars at the table's scale, m.
    scale : float
        Scale ratio of the table (1 at full scale).
    rudder_convention : {"mmg", "simman"}
        Which way a positive rudder of the table turns the ship: to starboard, or to port.
    maneuver : str
        SIMMAN-style name (``"zigzag -20 -20"``, ``"turning -35"``), or ``"other"``.
    columns : dict, optional
        ``{channel: header name}`` where the names are not in :data:`ALIASES`.
    units : dict, optional
        ``{channel: unit}``, over what the header says.
    n : float, optional
        Propeller revolutions (1/s) when the table has no ``n`` column.
    source : str, optional
        Where the table came from (default its file name).
    frame : {"ned", "enu"}
        The table's axes and signs (module docstring); the record is always north-east-down.

    Returns
    -------
    Record

    Raises
    ------
    RecordError
        A required channel missing, an angle without a unit, an unknown unit or channel, a line
        with the wrong number of fields or a non-finite field, time not strictly increasing: the
        message names the file, the line or column, and what was expected.
    """
    path = Path(path)
    if rudder_convention not in ("mmg", "simman"):
        raise RecordError(f"rudder_convention {rudder_convention!r}; expected 'mmg' (positive to "
                          "starboard) or 'simman' (positive to port)")
    if frame not in FRAMES:
        raise RecordError(f"frame {frame!r}; expected 'ned' (x north, y east, heading clockwise from "
                          "north) or 'enu' (x east, y north, heading counterclockwise from east)")
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()  # -sig: Excel's byte order mark
    except UnicodeDecodeError as err:
        raise RecordError(f"{path}: not a UTF-8 text file ({err})") from None
    first = _header(path, lines)
    names, sep = _split(lines[first])
    found = _channels(path, names, columns, units, frame)
    missing = [c for c in ("t", "psi", "delta") if c not in found]
    if not ({"u", "v"} <= set(found) or {"xdot", "ydot"} <= set(found)):
        missing.append("u and v (or xdot and ydot)")
    if missing:
        raise RecordError(f"{path}: no column for {', '.join(missing)}; the header is {names} "
                          f"(name them as in shipid.records.io.table.ALIASES or pass columns=)")
    # only the channels' fields must be numbers: a table may carry a clock time or a comment
    order = sorted(found, key=lambda c: found[c][0])
    unit_names = [""] * len(names)
    for c in order:
        unit_names[found[c][0]] = found[c][1]
    table, numbers = parse_table(path, lines, first + 1, names, unit_names, sep=sep,
                                 keep=[found[c][0] for c in order])
    col = {c: table[:, j] * UNITS[KINDS[c]][found[c][1]] for j, c in enumerate(order)}
    check_time(path, col["t"], numbers, strict=True)
    if frame == "enu":
        col = _enu_to_ned(col)
    t = col["t"]
    psi = np.unwrap(col["psi"])
    derived = {}
    if "u" in col and "v" in col:
        u, v = col["u"], col["v"]
    else:
        u, v = body_speeds(psi, col["xdot"], col["ydot"])
        derived["u, v"] = "earth-fixed xdot, ydot rotated by the heading"
    if "r" in col:
        r = col["r"]
    else:
        r = np.gradient(psi, t, edge_order=2) if t.size > 2 else np.gradient(psi, t)
        derived["r"] = "derivative of the unwrapped heading"
    if "x" in col and "y" in col:
        x, y = col["x"], col["y"]
    else:
        if "xdot" in col and "ydot" in col:
            xdot, ydot = col["xdot"], col["ydot"]
        else:
            xdot, ydot = earth_velocities(psi, u, v)
        from scipy.integrate import cumulative_trapezoid  # here: shipid --help stays light

        x, y = (cumulative_trapezoid(w, t, initial=0.0) for w in (xdot, ydot))
        derived["x, y"] = "earth-fixed velocity integrated (trapezoid) from (0, 0)"
    if "n" in col:
        revs = col["n"]
    else:
        revs = np.full(t.size, 0.0 if n is None else float(n))
        derived["n"] = "not in the table: " + ("0" if n is None else f"given, {float(n):g} 1/s")
    delta = -col["delta"] if rudder_convention == "simman" else col["delta"]
    meta = RecordMeta(ship=ship, lpp=float(lpp), scale=float(scale), source=source or path.name,
                      maneuver=maneuver, rudder_convention=rudder_convention,
                      extra={"format": "table", "frame": frame, "columns": {c: names[k] for c, (k, _) in found.items()},
                             "units": {c: unit for c, (_, unit) in found.items()}, "derived": derived})
    return file_record(path, t=t, u=u, v=v, r=r, psi=psi, x=x, y=y, delta=delta, n=revs, meta=meta)
