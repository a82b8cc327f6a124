"""Run Python code in a child process and read back what it wrote as JSON.

:func:`fmu_builder.validate.validate` loads an FMU's binary, and runs the Python model it compares
the outputs with, in child processes: a broken binary cannot crash the caller, and the oracle is
run by ``shipid`` as a user would run it, so that fmu_builder imports nothing of ``shipid``.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["run_child"]


def run_child(code: str, spec: dict, what: str, timeout: float):
    """Run ``python -c code spec.json result.json`` and return ``(result, failure)``.

    Parameters
    ----------
    code : str
        The child's program (fmu_builder's own text, never text from a file). It reads the spec from
        ``sys.argv[1]`` and writes its result as JSON to ``sys.argv[2]``.
    spec : dict
        What the child needs, written as JSON; ``spec["tmp"]`` is set to a temporary folder the
        child may use.
    what : str
        The child's job in the failure message: ``"loading the binary"``, ...
    timeout : float
        Seconds the child may take.

    Returns
    -------
    (dict or None, str or None)
        The child's result, or None and a message saying why there is none (a crash, a non-zero
        exit code or a timeout).
    """
    with tempfile.TemporaryDirectory(prefix="shipid_validate_") as tmp:
        spec_path, out = Path(tmp) / "spec.json", Path(tmp) / "result.json"
        spec_path.write_text(json.dumps(dict(spec, tmp=tmp)), encoding="utf-8")
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[1])
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        try:
            proc = subprocess.run([sys.executable, "-c", code, str(spec_path), str(out)], capture_output=True,
                                  text=True, timeout=timeout, env=env)
        except subprocess.TimeoutExpired:
            return None, f"the child process {what} did not finish within {timeout:g} s"
        if proc.returncode != 0 or not out.is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
            return None, (f"the child process {what} exited with code {proc.returncode} "
                          f"(expected 0): {' | '.join(tail)}")
        return json.loads(out.read_text(encoding="utf-8")), None
