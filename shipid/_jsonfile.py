"""Reading and writing the project's JSON files with one error message shape."""
from __future__ import annotations

import json
from pathlib import Path

from shipid.errors import ModelError
from shipid_common.files import atomic_write
from shipid_common.model_format import ModelFormatError


def write_json(path: str | Path, data: dict) -> Path:
    """Write ``data`` as indented JSON (atomically: :func:`shipid_common.files.atomic_write`); returns
    the path."""
    path = Path(path)
    text = json.dumps(data, indent=1)
    with atomic_write(path) as fh:
        fh.write(text)
    return path


def write_checked_json(path: str | Path, data: dict, check) -> Path:
    """Write ``data`` as :func:`write_json` does once ``check(data, str(path))`` (a validator of
    :mod:`shipid_common.model_format`) accepts it; a refusal raises ModelError and writes nothing."""
    try:
        check(data, str(path))
    except ModelFormatError as err:
        raise ModelError(f"not saved: {err}") from None
    return write_json(path, data)


def read_json(path: str | Path, what: str) -> dict:
    """Read a JSON file, raising ModelError naming the file and the expected ``what``."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else err
        raise ModelError(f"{path}: cannot read {what} ({reason})") from None
    except RecursionError:  # a hostile file of deeply nested lists
        raise ModelError(f"{path}: cannot read {what} (nested too deeply for JSON of shipid's)") from None
