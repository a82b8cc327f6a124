"""The benchmark harness's statistics and its isolation of runs (no peers, a few seconds)."""
import importlib.util
import sys
import time
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name):
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


h = _load("_harness")


def test_median_odd_even_and_empty():
    assert h.median([3.0, 1.0, 2.0]) == 2.0
    assert h.median([4.0, 1.0, 3.0, 2.0]) == 2.5
    with pytest.raises(ValueError, match="expected at least one value"):
        h.median([])


def test_ratio_and_missing_values():
    assert h.ratio(4.7, 0.5) == pytest.approx(9.4, rel=1e-15)  # float division, rounding only
    assert h.ratio(None, 1.0) is None
    assert h.ratio(1.0, 0.0) is None


def test_combine_takes_medians_and_keeps_failures():
    runs = [h.RunResult(h.OK, {"fit_s": t, "n_vectors": 150, "class": "x.RVR"}, peak_rss=p,
                        wall_s=t + 1) for t, p in ((3.0, 300), (1.0, 100), (2.0, 250))]
    combined = h.combine(runs)
    assert combined.repeats == 3
    assert combined.get("fit_s") == 2.0
    assert combined.peak_rss == 250
    assert combined.get("n_vectors") == 150
    assert combined.get("class") == "x.RVR"
    assert combined.ranges["fit_s"] == (1.0, 3.0)
    assert h.fmt_seconds_range(combined, "fit_s") == "2.000 s (1.000-3.000)"
    assert h.fmt_seconds_range(runs[0], "fit_s") == "3.000 s"     # one run: no range
    failed = h.RunResult(h.TIME, message="killed after 600 s")
    assert h.combine(runs[:1] + [failed]).describe() == "did not finish (time)"


def test_timed_measures_a_known_sleep():
    result, seconds = h.timed(time.sleep, 0.05)
    assert result is None
    # sleep never returns early; 0.2 s of slack for a loaded 2-core machine
    assert 0.05 <= seconds < 0.25


def test_markdown_table_and_formats():
    assert h.markdown_table(["a", "b"], [[1, "x"]]) == "| a | b |\n|---|---|\n| 1 | x |"
    with pytest.raises(ValueError, match="row 0 has 1 cells, expected 2"):
        h.markdown_table(["a", "b"], [[1]])
    assert h.fmt_seconds(0.01234) == "0.0123 s"
    assert h.fmt_seconds(231.4) == "231 s"
    assert h.fmt_bytes(1.8e9) == "1.80 GB"
    assert h.fmt_ratio(23.85) == "23.9x"


def test_child_run_reports_metrics_timeout_and_memory(tmp_path):
    job = tmp_path / "jobs.py"
    job.write_text(
        "import time\n"
        "def ok(x):\n    return {'fit_s': 0.5 * x}\n"
        "def slow():\n    time.sleep(30)\n"
        "def hog():\n    b = bytearray(2 * 1024**3)\n    return {'n': len(b)}\n"
        "def boom():\n    raise KeyError('nope')\n")
    done = h.run_job(f"{job}:ok", {"x": 4})
    assert done.ok and done.get("fit_s") == 2.0
    assert done.peak_rss > 1e6  # a Python child resides in at least a megabyte
    late = h.run_job(f"{job}:slow", timeout=1.0)
    assert late.status == h.TIME
    assert late.wall_s < 10  # killed at 1 s, not after the 30 s sleep
    big = h.run_job(f"{job}:hog", memory_cap=512 * 2**20)
    assert big.status == h.MEMORY, big.message
    bad = h.run_job(f"{job}:boom")
    assert bad.status == h.ERROR and "KeyError" in bad.message


def test_repeat_budget_stops_repeating(tmp_path):
    job = tmp_path / "jobs.py"
    job.write_text("import time\ndef nap(s):\n    time.sleep(s)\n    return {'fit_s': s}\n")
    # each child takes >= 0.2 s of wall time, beyond the 0.1 s budget: only the first runs
    one = h.repeat_job(f"{job}:nap", {"s": 0.2}, repeats=3, budget_s=0.1)
    assert one.ok and one.repeats == 1
    three = h.repeat_job(f"{job}:nap", {"s": 0.0}, repeats=3, budget_s=None)
    assert three.repeats == 3


def test_blocks_of_an_existing_benchmarks_file(tmp_path):
    run_all = _load("run_all")
    path = tmp_path / "B.md"
    path.write_text("# B\n<!-- bench:rvr begin -->\n## RVR\nx\n<!-- bench:rvr end -->\n"
                    "<!-- bench:fmu begin -->\n## FMU\n<!-- bench:fmu end -->\n")
    assert run_all.read_blocks(path) == {"rvr": "## RVR\nx\n", "fmu": "## FMU\n"}
    assert run_all.read_blocks(tmp_path / "absent.md") == {}
