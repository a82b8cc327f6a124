"""Reading and writing the project's JSON files with one error message shape."""
from __future__ import annotations

import json
from pathlib import Path

from shipid.errors import ModelError


def write_json(path: str | Path, data: dict) -> Path:
    """Write ``data`` as indented JSON; returns the path."""
    path = Path(path)
    path.write_text(json.dumps(data, indent=1), encoding="utf-8")
    return path


def read_json(path: str | Path, what: str) -> dict:
    """Read a JSON file, raising ModelError naming the file and the expected ``what``."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as err:
        raise ModelError(f"{path}: cannot read {what} ({err})") from None
