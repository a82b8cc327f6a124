"""Child process of the benchmark harness: run one job and write its result as JSON.

Reads ``{"target": "module.py:function", "kwargs": {...}, "out": path, "threads": n}`` on stdin,
limits BLAS/OpenMP threads with threadpoolctl when it is importable, calls the function and
writes ``{"status": "ok", "metrics": {...}}`` or ``{"status": "memory"|"error", "message": ...}``
to ``out``. Standard library only at module level: it runs in the project's venv and in the
peers' venv alike.
"""
from __future__ import annotations

import importlib.util
import json
import sys
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(target: str):
    path_text, _, name = target.rpartition(":")
    path = Path(path_text)
    if not path.is_absolute():
        path = HERE / path
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return getattr(module, name)


def _is_memory_error(exc: BaseException) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, MemoryError) or "bad_alloc" in str(exc) \
                or "Unable to allocate" in str(exc):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def main() -> int:
    job = json.loads(sys.stdin.read())
    out = Path(job["out"])
    try:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:  # the job still runs with the thread variables set by the parent
            limiter = None
        else:
            limiter = threadpool_limits(job.get("threads", 1))
        func = _load(job["target"])
        metrics = func(**job.get("kwargs", {}))
        report = {"status": "ok", "metrics": metrics}
        del limiter
    except BaseException as exc:  # noqa: BLE001 - every failure is reported to the parent
        status = "memory" if _is_memory_error(exc) else "error"
        text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        report = {"status": status, "message": text[-1000:]}
        traceback.print_exc(file=sys.stderr)
    out.write_text(json.dumps(report))
    return 0 if report["status"] == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
