"""Text tables of numbers, as the record readers parse them: the lines, the time column, the
rotation of earth-fixed velocities into the body frame, and the Record a reader returns."""
from __future__ import annotations

import codecs
import math
from pathlib import Path

import numpy as np

from shipid.errors import RecordError
from shipid.records.record import Record

#: The UTF-8 byte order mark that spreadsheets (Excel's "CSV UTF-8") put before the first line;
#: every text reader of shipid skips it (the UTF-8 ones by reading with the codec "utf-8-sig").
BOM = codecs.BOM_UTF8


def parse_table(path: Path, lines: list[str], first: int, columns, units, sep=None,
                keep=None) -> tuple[np.ndarray, np.ndarray]:
    """Numbers of the data lines from index ``first`` on; returns (table, 1-based line numbers).

    Blank lines (MARIN pads its files with lines of TABs) are skipped; every other line must
    hold ``len(columns)`` fields, and the fields of the columns ``keep`` (indices; default all)
    finite numbers, which are returned in that order.
    """
    expected = len(columns)
    keep = list(range(expected)) if keep is None else list(keep)
    rows, numbers = [], []
    for index in range(first, len(lines)):
        line = lines[index]
        if not line.strip():
            continue
        if sep is None:
            fields = line.split()
        else:
            # Trailing empty fields are padding; an interior empty field is a missing value.
            fields = [f.strip() for f in line.rstrip().split(sep)]
        if len(fields) != expected:
            why = ("is the file truncated?" if len(fields) < expected else
                   f"{len(fields) - expected} more than the format has: another layout or a "
                   "column added to the file?")
            raise RecordError(
                f"{path}: line {index + 1}: {len(fields)} columns, expected {expected} "
                f"({', '.join(columns)}); {why}"
            )
        try:
            row = [float(fields[k]) for k in keep]
        except ValueError:
            bad = next(k for k in keep if not _is_float(fields[k]))
            raise RecordError(
                f"{path}: line {index + 1}: field {bad + 1} ({columns[bad]}) is {fields[bad][:40]!r}, "
                f"expected a number: {line.strip()[:80]!r}"
            ) from None
        rows.append(row)
        numbers.append(index + 1)
    if not rows:
        raise RecordError(
            f"{path}: no data lines after the {first} header lines; expected lines of "
            f"{expected} numbers ({', '.join(columns)})"
        )
    table = np.array(rows)
    bad = ~np.isfinite(table)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise RecordError(
            f"{path}: line {numbers[row]}: channel {columns[keep[col]]!r} is "
            f"{_value_repr(table[row, col])}; expected a finite number in {units[keep[col]]}"
        )
    return table, np.array(numbers)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _value_repr(value: float) -> str:
    """How a non-finite value reads in a message."""
    return "NaN" if math.isnan(value) else repr(float(value))


def check_time(path: Path, t: np.ndarray, lines: np.ndarray, strict: bool) -> None:
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0 if strict else steps < 0)
    if bad.size:
        i = int(bad[0])
        expected = "strictly increasing" if strict else "non-decreasing (it is printed with 3 digits)"
        raise RecordError(
            f"{path}: line {lines[i + 1]}: time goes from {t[i]:g} s to {t[i + 1]:g} s; "
            f"expected the time column to be {expected}"
        )


def body_speeds(psi: np.ndarray, xdot: np.ndarray, ydot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame (u, v) of earth-fixed velocities (x north, y east) at headings ``psi`` (rad)."""
    c, s = np.cos(psi), np.sin(psi)
    return xdot * c + ydot * s, -xdot * s + ydot * c


def earth_velocities(psi: np.ndarray, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Earth-fixed (xdot, ydot) of body-frame speeds: the inverse of :func:`body_speeds`."""
    c, s = np.cos(psi), np.sin(psi)
    return u * c - v * s, u * s + v * c


def file_record(path: Path, **fields) -> Record:
    """The Record a reader made of the file ``path``, named by the file's name; a refusal of
    Record's (a gap, degrees, ...) names the file as it was given, once."""
    try:
        return Record(**fields, name=path.name)
    except RecordError as err:
        raise RecordError(f"{path}: {str(err).removeprefix(path.name + ': ')}") from None
