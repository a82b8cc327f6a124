"""Bad options and bad input files (issue 19): each is refused before the work starts, with exit
status 2 and one line naming what was expected; nothing is written, no traceback, no hang."""
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

from shipid.identification import jobs
from shipid.cli import build_parser, main
from shipid.errors import RecordError
from shipid.records.io import read_record
from shipid.records.io._text import earth_velocities
from shipid.records.record import CHANNELS
from shipid.tank import run_maneuver

MODEL = Path(__file__).resolve().parents[1] / "models" / "kcs_rvm_paper.json"
HSVA = "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
#: Added to the time of the second half of a record's samples: the gap of the issue.
GAP_S = 1e5


def hsva_lines(rec, columns: int = 12) -> list[str]:
    """The record as an HSVA CPMC file: 4 header lines, then t, x, y, psi [deg], xdot, ydot
    (earth-fixed), r [deg/s], roll, delta [deg, positive to port], n, thrust, torque; with
    ``columns`` 13, one column more than the format has."""
    xdot, ydot = earth_velocities(rec.psi, rec.u, rec.v)
    table = np.column_stack([rec.t, rec.x, rec.y, np.degrees(rec.psi), xdot, ydot,
                             np.degrees(rec.r), np.zeros(len(rec)), -np.degrees(rec.delta), rec.n,
                             np.full(len(rec), 10.0), np.full(len(rec), 0.5)])
    if columns == 13:
        table = np.column_stack([table, np.ones(len(rec))])
    header = ["HSVA CPMC free running test", "KVLCC2 model 1:45.714", "Z10/10 starboard", "t x y ..."]
    return header + [" ".join(f"{v:.9g}" for v in row) for row in table]


def with_gap(lines: list[str], first: int, sep) -> list[str]:
    """``lines`` with the time (field 1) of the second half of the data lines from ``first`` on
    moved on by :data:`GAP_S`."""
    out = list(lines)
    half = first + (len(lines) - first) // 2
    for i in range(half, len(lines)):
        fields = out[i].split(sep)
        fields[0] = repr(float(fields[0]) + GAP_S)
        out[i] = sep.join(fields)
    return out


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """Every input file of the table by its placeholder, written once."""
    build_parser()  # every subcommand module imported before the timings
    d = tmp_path_factory.mktemp("bad_input")
    rec = run_maneuver("kcs", "zigzag -10 -10", 30.0, noise=True, seed=4)
    good = rec.to_csv(d / "zz10.csv")
    text = good.read_text(encoding="utf-8").splitlines()
    header = next(i for i, line in enumerate(text) if line.startswith("t[s]"))
    cell = list(text)
    fields = cell[header + 20].split(",")
    fields[list(CHANNELS).index("psi")] = "n/a"
    cell[header + 20] = ",".join(fields)
    files = {
        "rec": good,
        "gap": with_gap(text, header + 1, ","),
        "cell": cell,
        "v2": ["# shipid-record 2"] + text[1:],
        "hsva_gap": with_gap(hsva_lines(rec), 4, " "),
        "hsva13": hsva_lines(rec, columns=13),
    }
    paths = {"model": str(MODEL)}
    for key, value in files.items():
        if isinstance(value, Path):
            paths[key] = str(value)
            continue
        path = d / key / (HSVA if key.startswith("hsva") else f"{key}.csv")
        path.parent.mkdir()
        path.write_text("\n".join(value) + "\n", encoding="utf-8")
        paths[key] = str(path)
    return paths


IDENTIFY = ["identify", "{rec}", "-o", "{out}"]
SIMULATE = ["simulate", "{model}", "--maneuver", "zigzag", "10", "10", "-o", "{out}"]
TUNE = IDENTIFY + ["--method", "nu-svr", "--tune", "--holdout", "{rec}", "--C-grid", "1",
                   "--gamma-grid", "0.1"]

#: (name, argv, the substring the last stderr line must hold); "hang" in a name: the run is timed.
CASES = [
    # ---- tracebacks of scikit-learn and joblib before
    ("gamma -1", IDENTIFY + ["--gamma", "-1"], "argument --gamma: expected one or three comma-separated values (u, v, r), each a number >= 0, got '-1'"),
    ("gamma nan", IDENTIFY + ["--gamma", "nan"], "argument --gamma: expected one or three comma-separated values (u, v, r), each a number >= 0, got 'nan'"),
    ("gamma inf", IDENTIFY + ["--gamma", "0.1,inf,0.1"], "each a number >= 0, got '0.1,inf,0.1' (inf is not)"),
    ("gamma 0 svr", IDENTIFY + ["--method", "nu-svr", "--gamma", "0"], "nu-svr: gamma 0 of output 'u' (no kernel columns); expected a positive RBF width"),
    ("C 0", IDENTIFY + ["--method", "eps-svr", "--C", "0"], "argument --C: expected one or three comma-separated values (u, v, r), each a positive number, got '0'"),
    ("nu 2", IDENTIFY + ["--method", "nu-svr", "--nu", "2"], "argument --nu: expected one or three comma-separated values (u, v, r), each a number in (0, 1], got '2'"),
    ("epsilon -1", IDENTIFY + ["--method", "eps-svr", "--epsilon", "-1"], "argument --epsilon: expected one or three comma-separated values (u, v, r), each a number >= 0, got '-1'"),
    ("noise-variance -1", IDENTIFY + ["--noise-variance", "-1"], "argument --noise-variance: expected one or three comma-separated values (u, v, r), each a positive number, got '-1'"),
    ("gamma abc", IDENTIFY + ["--gamma", "abc"], "argument --gamma: expected one or three comma-separated values (u, v, r), each a number >= 0, got 'abc'"),
    ("two gammas", IDENTIFY + ["--gamma", "0.1,0.2"], "argument --gamma: expected one or three comma-separated values (u, v, r), each a number >= 0, got '0.1,0.2'"),
    ("n-jobs 0", IDENTIFY + ["--n-jobs", "0"], "argument --n-jobs: expected -1 (all cores) or a positive number of workers, got '0'"),
    ("scheduler unreachable", TUNE + ["--scheduler", "tcp://127.0.0.1:1"], "cannot reach the Dask scheduler at tcp://127.0.0.1:1 within 0.5 s"),
    # ---- silently wrong before
    ("u-scale 0", IDENTIFY + ["--u-scale", "0"], "argument --u-scale: expected one or three comma-separated values (u, v, r), each a positive number, got '0'"),
    ("C-grid 0,1", TUNE[:-4] + ["--C-grid", "0,1"], "argument --C-grid: expected comma-separated values, each a positive number, got '0,1' (0 is not)"),
    ("k 0", TUNE + ["--k", "0"], "argument --k: expected a positive whole number, got '0'"),
    ("scheduler without tune", IDENTIFY + ["--scheduler", "tcp://127.0.0.1:1"], "--scheduler: options of the --tune search; give --tune or leave them out"),
    ("gamma with tune", TUNE + ["--gamma", "0.1"], "--gamma and --C are searched by --tune; give their candidates as --gamma-grid and --C-grid"),
    ("polynomial-degree 1.5", IDENTIFY + ["--polynomial-degree", "1.5"], "argument --polynomial-degree: expected one or three comma-separated values (u, v, r), each a whole number >= 0, got '1.5'"),
    ("every 0", IDENTIFY + ["--every", "0"], "argument --every: expected a positive whole number, got '0'"),
    ("window 5:1", IDENTIFY + ["--window", "5:1"], "argument --window: expected T0:T1 in s with T0 < T1 (either side may be empty), got '5:1'"),
    ("identify dt 1e9", IDENTIFY + ["--dt", "1e9"], "dt 1e+09 s is 1e+10 times the records' sample step 0.1 s; expected at most 10 times it (1 s)"),
    ("zigzag 500 500", ["fmu-maneuver", "missing.fmu", "--zigzag", "500", "500", "-o", "{out}"], "'zigzag 500 500': rudder angle 500 deg; expected at most 90 deg"),
    ("simulate zigzag 500", SIMULATE[:3] + ["zigzag", "10", "500", "-o", "{out}"], "'zigzag 10 500': switching heading 500 deg; expected at most 180 deg"),
    ("replay with dt", ["simulate", "{model}", "--rudder-from", "{rec}", "--dt", "0.1", "-o", "{out}"], "--dt and --rudder-rate are of a closed-loop --maneuver; a replay of --rudder-from steps on the record's times"),
    ("level 1", SIMULATE + ["--level", "1"], "argument --level: expected a probability in (0, 1), got '1'"),
    ("tank output-dt 0", ["tank", "--ship", "kcs", "--maneuver", "straight", "--output-dt", "0", "-o", "{out}"], "argument --output-dt: expected a positive number, got '0'"),
    ("convert lpp 0", ["convert", "{rec}", "--ship", "KCS", "--lpp", "0", "-o", "{out}"], "argument --lpp: expected a positive number, got '0'"),
    # ---- hangs before: refused at once
    ("hang: simulate dt 1e9", SIMULATE + ["--dt", "1e9"], "--dt 1e+09 s is longer than the maneuver (75.6"),
    ("hang: simulate dt 1e-9", SIMULATE + ["--dt", "1e-9"], "steps of 1e-09 s is 7.56e+10 steps; expected at most 10,000,000"),
    ("hang: tank dt 1e-9", ["tank", "--ship", "kcs", "--maneuver", "straight", "--duration", "100", "--dt", "1e-9", "-o", "{out}"], "100 s in steps of 1e-09 s is 1e+11 steps; expected at most 10,000,000"),
    ("hang: evaluate gap", ["evaluate", "{model}", "{gap}"], "time jumps from 14.9 s to 100015 s after sample 149, a step 1e+06 times the median step 0.1 s; expected steps of at most 10 times the median"),
    # ---- bad files
    ("identify gap", IDENTIFY[:1] + ["{gap}", "-o", "{out}"], "gap.csv: KCS zigzag -10 -10 (virtual tank (MMG)): time jumps from 14.9 s to 100015 s"),
    ("hsva gap", ["metrics", "{hsva_gap}"], f"{HSVA}: time jumps from 14.9 s to 100015 s"),
    ("hsva 13 columns", ["metrics", "{hsva13}"], "line 5: 13 columns, expected 12 (t, x, y, psi, xdot, ydot, r, roll, delta, n, thrust, torque); 1 more than the format has"),
    ("non-number cell", ["evaluate", "{model}", "{cell}"], "line 30: column 5 (psi[rad]) is 'n/a', expected a number"),
    ("shipid-record 2", ["evaluate", "{model}", "{v2}"], "line 1 says shipid record CSV version 2, this shipid reads version 1"),
]


@pytest.mark.parametrize("name, argv, expected", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_exit_2(name, argv, expected, inputs, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(jobs, "SCHEDULER_TIMEOUT_S", 0.5)
    out = tmp_path / "out.file"
    argv = [a.format(out=out, **inputs) for a in argv]
    monkeypatch.chdir(tmp_path)  # a default output (plot's PNG, report.md) would land here
    folder = Path(inputs["rec"]).parent
    before = {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}
    start = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's error
        code = exit_.code
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2
    assert "Traceback" not in err
    assert lines and lines[-1].startswith(f"shipid {argv[0]}: error: ")
    assert expected in lines[-1]
    # one message line: argparse's usage lines come before its error line, nothing else does
    assert all(line.startswith(("usage:", " ")) for line in lines[:-1])
    assert list(tmp_path.iterdir()) == []  # nothing written: no -o file, no default output
    assert {p.name: p.stat().st_mtime_ns for p in folder.iterdir()} == before  # inputs untouched
    if name.startswith("hang"):
        assert elapsed < 1.0


def test_a_refused_file_is_named_once_as_given(inputs, capsys):
    """The readers name a record by its file's name and the message by the path the user gave:
    a Record's refusal of a SIMMAN file or a table (the gap) names the file once, not both ways."""
    assert main(["metrics", inputs["hsva_gap"]]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith(f"shipid metrics: error: {inputs['hsva_gap']}: time jumps") and line.count(HSVA) == 1
    table = Path(inputs["gap"]).with_name("gap_table.csv")
    rows = [line for line in Path(inputs["gap"]).read_text().splitlines() if not line.startswith("#")]
    table.write_text("\n".join(rows) + "\n", encoding="utf-8")
    from shipid.records.io.table import read_table

    with pytest.raises(RecordError) as refused:
        read_table(table, ship="KCS", lpp=6.0)
    assert str(refused.value).startswith(f"{table}: time jumps") and str(refused.value).count(table.name) == 1


def test_a_byte_order_mark_is_read_past(inputs, tmp_path, capsys):
    """Excel's CSV UTF-8 starts with a byte order mark: a shipid CSV and a table holding one read
    as the same file without it (they broke ``convert`` and the CSV reader before)."""
    plain = Path(inputs["rec"])
    marked = tmp_path / "marked.csv"
    marked.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    assert read_record(marked).equals(read_record(plain).with_channels(name=str(marked)))
    rec = read_record(plain)
    table = tmp_path / "table.csv"
    rows = ["t[s],u[m/s],v[m/s],r[rad/s],psi[rad],delta[rad]"]
    rows += [",".join(repr(float(getattr(rec, c)[k])) for c in ("t", "u", "v", "r", "psi", "delta"))
             for k in range(len(rec))]
    table.write_bytes(b"\xef\xbb\xbf" + ("\n".join(rows) + "\n").encode("utf-8"))
    out = tmp_path / "converted.csv"
    assert main(["convert", str(table), "--ship", "KCS", "--lpp", str(rec.meta.lpp), "--n", "10",
                 "-o", str(out)]) == 0
    converted = read_record(out)
    np.testing.assert_array_equal(converted.t, rec.t)
    np.testing.assert_array_equal(converted.psi, rec.psi)
    assert math.isclose(converted.meta.lpp, rec.meta.lpp)


def test_the_library_refuses_the_same_values(inputs):
    """The Python calls behind the commands refuse the values themselves, before any fit (a bad
    grid value or n_jobs was scored as a diverged candidate; u_scale 0 became 1.0)."""
    from shipid.errors import ModelError, RecordError
    from shipid.identification.identify import identify
    from shipid.regression.estimators import make_estimator
    from shipid.identification.tuning import dynamic_simulation_search

    rec = read_record(inputs["rec"])
    for kwargs, said in (({"gamma": -1.0}, "rvm: gamma of output 'u' is -1.0; expected a number >= 0"),
                         ({"u_scale": (1.0, 0.0, 1.0)}, "rvm: u_scale of output 'v' is 0.0; expected a positive number"),
                         ({"dt": 1e9}, "dt 1e+09 s is 1e+10 times the records' sample step 0.1 s")):
        with pytest.raises(ModelError, match=re.escape(said)):
            identify([rec], "rvm", every=3, **kwargs)
    # scikit-learn's own check, run where the estimator is built (not inside the fit)
    with pytest.raises(ModelError, match=re.escape("RVR: The 'max_iter' parameter of RVR must be an int "
                                                   "in the range [1, inf). Got 0 instead.")):
        make_estimator("rvm", {"gamma": 0.1}, rvr_options={"max_iter": 0})
    search = dict(method="nu-svr", C_grid=(1.0,), gamma_grid=(0.1,))
    for kwargs, said in (({"n_jobs": 0}, "n_jobs 0; expected -1 (all cores) or a positive number of workers"),
                         ({"k": 0}, "k must be a positive number of starting points, got 0"),
                         ({"C_grid": (0.0, 1.0)}, "tuning grid: nu-svr: C of output 'u' is 0.0; expected a positive number")):
        with pytest.raises(ValueError, match=re.escape(said)):
            dynamic_simulation_search([rec], rec, **{**search, **kwargs})
    t = rec.t.copy()
    t[100:] += GAP_S
    with pytest.raises(RecordError, match=re.escape("time jumps from 9.9 s to 100010 s after sample 99")):
        rec.with_channels(t=t)


def test_every_simulation_refuses_a_step_count_beyond_the_bound():
    """Python callers of the model and the tank get the command line's bound
    (shipid.conventions.MAX_STEPS): refused at once instead of running for days."""
    from shipid.errors import ModelError
    from shipid.model.ship_model import ShipModel
    from shipid.rudder import Zigzag
    from shipid.tank import simulate

    model = ShipModel.load(MODEL)
    calls = [
        (lambda: model.simulate("zigzag 10 10", 100.0, dt=1e-9), "100 s in steps of 1e-09 s is 1e+11 steps"),
        (lambda: model.simulate("zigzag 10 10", 100.0, dt=1e9), "dt 1e+09 s is longer than the maneuver (100 s)"),
        (lambda: simulate("kcs", Zigzag(0.17, 0.17), 100.0, dt=1e-9, output_dt=1e-9),
         "100 s in steps of 1e-09 s is 1e+11 steps"),
    ]
    for call, said in calls:
        start = time.perf_counter()
        with pytest.raises(ModelError, match=re.escape(said)):
            call()
        assert time.perf_counter() - start < 1.0
