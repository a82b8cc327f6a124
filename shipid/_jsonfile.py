"""Reading and writing the project's JSON files with one error message shape."""
from __future__ import annotations

import json
from pathlib import Path

from shipid.errors import ModelError
from shipid_common.files import atomic_write


def write_json(path: str | Path, data: dict) -> Path:
    """Write ``data`` as indented JSON (atomically: :func:`shipid_common.files.atomic_write`); returns
    the path."""
    path = Path(path)
    text = json.dumps(data, indent=1)
    with atomic_write(path) as fh:
        fh.write(text)
    return path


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
