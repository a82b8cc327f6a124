"""Reading maneuver records from files: shipid CSV and the SIMMAN 2008 KVLCC2 tank files.

:func:`read_record` reads any supported format into a :class:`~shipid.records.record.Record`, either
named or detected from the file's first lines. Nothing downstream knows which format a record
came from.

Formats
-------
``"shipid-csv"``
    The CSV written by :meth:`Record.to_csv <shipid.records.record.Record.to_csv>`.
``"hsva"``
    SIMMAN 2008 HSVA CPMC KVLCC2 free-running tests (model scale 1:45.714).
``"marin"``
    SIMMAN 2008 MARIN free-running KVLCC2 tests (full scale).

A plain table of one's own measurements (any column names and units) needs the facts a record
carries besides its numbers (ship, Lpp, scale, rudder sign): :func:`~shipid.records.io.table.read_table`
takes them as arguments, and ``shipid convert`` writes the table as a shipid CSV.
"""
from __future__ import annotations

from pathlib import Path

from shipid.errors import RecordError
from shipid.records.io._text import BOM
from shipid.records.io.simman import looks_like_hsva, looks_like_marin, read_hsva, read_marin
from shipid.records.io.table import read_table
from shipid.records.record import CSV_MAGIC, Record, csv_version

__all__ = ["FORMATS", "detect_format", "read_record", "read_hsva", "read_marin", "read_table"]

#: Names of the supported formats, in the order they are tried by :func:`detect_format`.
FORMATS = ["shipid-csv", "hsva", "marin"]

_READERS = {
    "shipid-csv": Record.from_csv,
    "hsva": read_hsva,
    "marin": read_marin,
}


def _head(path: Path, n: int = 4) -> list[str]:
    try:
        with open(path, "rb") as stream:
            raw = [stream.readline() for _ in range(n)]
    except IsADirectoryError:
        raise RecordError(f"{path}: is a directory; expected a record file") from None
    raw[0] = raw[0].removeprefix(BOM)  # a spreadsheet's byte order mark (Excel's UTF-8 CSV)
    return [line.decode("cp1252", errors="replace").rstrip("\r\n") for line in raw if line]


def detect_format(path: str | Path) -> str:
    """The format of a record file, from its first lines.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    str
        One of :data:`FORMATS`.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    RecordError
        If the file is none of the known formats; the message lists them.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    head = _head(path)
    if head and csv_version(head[0]) is not None:
        return "shipid-csv"  # of any version: the reader says which versions it reads
    if looks_like_hsva(path, head):
        return "hsva"
    if looks_like_marin(path, head):
        return "marin"
    first = head[0].strip()[:60] if head else "an empty file"
    raise RecordError(
        f"{path}: unknown format (line 1 is {first!r}); known formats: {', '.join(FORMATS)} "
        f"(a shipid CSV starts with {CSV_MAGIC!r}, an HSVA file with 'HSVA', a MARIN file with 'MARIN'); "
        "a table of your own measurements: shipid convert TABLE --ship NAME --lpp M ... -o record.csv"
    )


def read_record(path: str | Path, format: str | None = None) -> Record:
    """Read one maneuver record from a file.

    Parameters
    ----------
    path : str or Path
        The file.
    format : str, optional
        One of :data:`FORMATS`; detected from the file's first lines when None.

    Returns
    -------
    Record
        SI units, radians, MMG sign convention; ``meta.source`` is the file name.

    Raises
    ------
    RecordError
        If the format is unknown, or the file is not what its format expects (wrong number of
        columns, non-monotonic time, a time gap beyond
        :data:`~shipid.records.record.MAX_STEP_RATIO` median steps, NaN, degrees where radians are
        expected, a shipid CSV of another version, ...). Every message names the file. A UTF-8
        byte order mark before the first line (spreadsheets write one) is skipped.
    FileNotFoundError
        If the file does not exist.

    Examples
    --------
    >>> from shipid.records.io import read_record                               # doctest: +SKIP
    >>> rec = read_record("MARIN_FREE_KVLCC2_zz_-20_m.dat")              # doctest: +SKIP
    >>> rec.meta.maneuver, rec.meta.lpp                                  # doctest: +SKIP
    ('zigzag -20 -20', 320.0)
    """
    path = Path(path)
    if format is None:
        format = detect_format(path)
    elif format not in _READERS:
        raise RecordError(f"{path}: unknown format {format!r}; known formats: {', '.join(FORMATS)}")
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        return _READERS[format](path)
    except RecordError as err:
        message = str(err)
        if str(path) not in message:
            message = f"{path}: {message}"
        raise RecordError(message) from None
