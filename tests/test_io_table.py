"""Plain tables of one's own measurements (shipid.records.io.table, ``shipid convert``): known answers
from the virtual tank written in other names, units and signs, and every refusal."""
import json
import math

import numpy as np
import pytest

from shipid.cli import main
from shipid.errors import RecordError
from shipid.records.io import detect_format, read_record
from shipid.records.io.table import read_table
from shipid.tank import run_maneuver

KNOT = 1852.0 / 3600.0
STATE = ("t", "u", "v", "r", "psi", "x", "y", "delta", "n")


@pytest.fixture(scope="module")
def tank():
    """A noisy KCS -10/-10 zigzag of the virtual tank (model scale, SI, MMG sign)."""
    return run_maneuver("kcs", "zigzag -10 -10", 40.0, noise=True, seed=3)


def write(path, header, rows, sep=","):
    lines = ["# exported by a trials logger", "", sep.join(header)]
    lines += [sep.join(str(v) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def logger_table(path, rec):
    """The record as a trials logger writes it: its own names, knots, deg/min, degrees, a
    rudder positive to port, rpm, and columns that are no channel (a clock, the roll)."""
    header = ["Time", "Clock", "Surge (kn)", "Sway (kn)", "ROT [deg/min]", "HDG [deg]", "North",
              "East", "Rudder [deg]", "Roll [deg]", "RPM"]
    rows = [[repr(float(t)), f"12:00:{k % 60:02d}", repr(float(u / KNOT)), repr(float(v / KNOT)),
             repr(float(math.degrees(r) * 60)), repr(float(math.degrees(p))), repr(float(x)),
             repr(float(y)), repr(float(-math.degrees(d))), "0.5", repr(float(n * 60))]
            for k, (t, u, v, r, p, x, y, d, n) in enumerate(zip(*(getattr(rec, c) for c in STATE)))]
    return write(path, header, rows, sep=";")


def test_a_loggers_table_reads_back_the_record(tank, tmp_path):
    got = read_table(logger_table(tmp_path / "trial.csv", tank), ship="KCS", lpp=tank.meta.lpp,
                     scale=tank.meta.scale, rudder_convention="simman", maneuver="zigzag -10 -10")
    for c in STATE:
        # repr() keeps 17 digits; the unit factors (knots, deg/min, rpm) and back cost a few ulp
        np.testing.assert_allclose(getattr(got, c), getattr(tank, c), rtol=1e-13,
                                   atol=1e-15 * np.max(np.abs(getattr(tank, c))), err_msg=c)
    assert (got.meta.ship, got.meta.scale, got.meta.maneuver) == ("KCS", 37.89, "zigzag -10 -10")
    assert got.meta.rudder_convention == "simman" and got.meta.source == "trial.csv"
    extra = got.meta.extra
    assert extra["columns"]["r"] == "ROT [deg/min]" and extra["units"]["u"] == "kn"
    assert extra["units"]["n"] == "rpm" and extra["derived"] == {}
    assert "Clock" not in extra["columns"].values()  # read past: it is no channel


def test_earth_fixed_speeds_and_derived_channels(tank, tmp_path):
    """Heading and earth-fixed velocity only, white-space separated: u, v are rotated exactly;
    r, x, y are derived and say so."""
    c, s = np.cos(tank.psi), np.sin(tank.psi)
    xdot, ydot = tank.u * c - tank.v * s, tank.u * s + tank.v * c
    truth = run_maneuver("kcs", "zigzag -10 -10", 40.0)  # the same run without noise
    c0, s0 = np.cos(truth.psi), np.sin(truth.psi)
    rows = [[repr(float(v)) for v in row] for row in zip(
        truth.t, truth.psi, truth.u * c0 - truth.v * s0, truth.u * s0 + truth.v * c0, truth.delta)]
    path = write(tmp_path / "ef.txt", ["t", "psi[rad]", "xdot", "ydot", "delta[rad]"], rows, sep=" ")
    got = read_table(path, ship="KCS", lpp=truth.meta.lpp, scale=truth.meta.scale, n=11.85)
    np.testing.assert_allclose(got.u, truth.u, rtol=1e-12)
    np.testing.assert_allclose(got.v, truth.v, rtol=0, atol=1e-14)
    # second-order differences of a 0.1 s heading, O(dt^2) in the third derivative of psi, which
    # jumps where the rudder starts and stops: measured 1.5e-3 of the peak yaw rate (first sample)
    assert np.max(np.abs(got.r - truth.r)) < 3e-3 * np.max(np.abs(truth.r))
    # trapezoid over 40 s from the true start (0, 0): measured 1.3e-4 m
    assert np.max(np.hypot(got.x - truth.x, got.y - truth.y)) < 1e-3
    assert set(got.meta.extra["derived"]) == {"u, v", "r", "x, y", "n"}
    assert np.all(got.n == 11.85)
    # the noisy run's earth-fixed speeds rotate back to its u, v
    rows = [[repr(float(v)) for v in row] for row in zip(tank.t, tank.psi, xdot, ydot, tank.delta)]
    noisy = read_table(write(tmp_path / "n.txt", ["t", "psi[rad]", "xdot", "ydot", "delta[rad]"], rows, " "),
                       ship="KCS", lpp=1.0)
    np.testing.assert_allclose(noisy.u, tank.u, rtol=1e-12)


def test_an_east_north_up_log(tank, tmp_path):
    """A robot's log (ROS REP 103): x east, y north, yaw counterclockwise from east, v to port,
    r counterclockwise, in degrees; read with frame="enu" it is the tank's record again."""
    header = ["t", "x", "y", "yaw[deg]", "u", "v", "r[deg/s]", "delta[deg]", "n"]
    rows = [[repr(float(v)) for v in row] for row in zip(
        tank.t, tank.y, tank.x, np.degrees(0.5 * np.pi - tank.psi), tank.u, -tank.v,
        -np.degrees(tank.r), np.degrees(tank.delta), tank.n)]
    path = write(tmp_path / "enu.csv", header, rows)
    got = read_table(path, ship="KCS", lpp=tank.meta.lpp, frame="enu")
    for c in STATE:
        # degrees and back, and pi/2 - (pi/2 - psi): a few ulp of the largest value
        np.testing.assert_allclose(getattr(got, c), getattr(tank, c), rtol=1e-13,
                                   atol=1e-14 * np.max(np.abs(getattr(tank, c))), err_msg=c)
    assert got.meta.extra["frame"] == "enu" and got.meta.extra["derived"] == {}
    # read as north-east-down, the same log is another ship's: mirrored and turned
    assert not np.allclose(read_table(path, ship="KCS", lpp=1.0).psi, tank.psi)
    # a column named for a direction means it in either frame; earth-fixed speeds as well
    c, s = np.cos(tank.psi), np.sin(tank.psi)
    header = ["t", "East", "North", "yaw[deg]", "veast", "vnorth", "delta[deg]"]
    rows = [[repr(float(v)) for v in row] for row in zip(
        tank.t, tank.y, tank.x, np.degrees(0.5 * np.pi - tank.psi), tank.u * s + tank.v * c,
        tank.u * c - tank.v * s, np.degrees(tank.delta))]
    named = read_table(write(tmp_path / "enu2.csv", header, rows), ship="KCS", lpp=1.0, frame="enu")
    for c in ("x", "y", "u", "v"):
        np.testing.assert_allclose(getattr(named, c), getattr(tank, c), rtol=1e-12, atol=1e-14, err_msg=c)
    assert named.meta.extra["columns"]["y"] == "North"  # the table's y axis, the record's x


def _bad(tmp_path, header, rows, **kw):
    path = write(tmp_path / "bad.csv", header, rows)
    return read_table(path, **{"ship": "KCS", "lpp": 6.07, **kw})


GOOD_ROW = [0.0, 2.0, 0.0, 0.0, 0.0, 0.0]
HEADER = ["t", "u", "v", "psi[deg]", "delta[deg]", "r[deg/s]"]


@pytest.mark.parametrize("header, rows, kw, message", [
    (["t", "u", "v", "delta[deg]"], [[0, 2, 0, 0], [1, 2, 0, 0]], {}, r"no column for psi"),
    (["t", "psi[deg]", "delta[deg]"], [[0, 0, 0], [1, 0, 0]], {}, r"u and v \(or xdot and ydot\)"),
    (["t", "u", "v", "psi", "delta[deg]"], [[0, 2, 0, 0, 0], [1, 2, 0, 0, 0]], {},
     r"'psi' \(psi\) has no unit; declare it in the header \('psi\[deg\]'\)"),
    (["t", "u", "v", "psi[grad]", "delta[deg]"], [[0, 2, 0, 0, 0], [1, 2, 0, 0, 0]], {},
     r"in 'grad'; expected one of \['deg', 'rad'\]"),
    (["t", "u", "v", "psi[deg]", "heading[deg]", "delta[deg]"], [[0, 2, 0, 0, 0, 0], [1, 2, 0, 0, 0, 0]], {},
     r"'psi\[deg\]' and 'heading\[deg\]' are both 'psi'"),
    (HEADER, [GOOD_ROW, [1, 2, 0, 0, 0, 0]], {"columns": {"psi": "HDG"}}, r"maps 'psi' to 'HDG', but the header"),
    (HEADER, [GOOD_ROW, [1, 2, 0, 0, 0, 0]], {"columns": {"roll": "x"}}, r"unknown channels \['roll'\]"),
    (HEADER, [GOOD_ROW, [1, 2, 0, 0, 0, 0]], {"units": {"vv": "kn"}}, r"units: unknown channels \['vv'\]"),
    (HEADER, [GOOD_ROW, [1, 2, 0, "n/a", 0, 0]], {}, r"line 5: field 4 \(psi\[deg\]\) is 'n/a', expected a number"),
    (HEADER, [GOOD_ROW, [1, 2, 0, "nan", 0, 0]], {}, r"line 5: channel 'psi\[deg\]' is NaN; expected a finite number in deg"),
    (HEADER, [GOOD_ROW, [1, 2, 0, 0, 0]], {}, r"line 5: 5 columns, expected 6"),
    (HEADER, [[1, 2, 0, 0, 0, 0], [1, 2, 0, 0, 0, 0]], {}, r"time goes from 1 s to 1 s; expected the time column to be strictly"),
    (HEADER, [GOOD_ROW, [1, 2, 0, 0, 10, 0]], {"units": {"delta": "rad"}}, r"'delta' reaches 10 rad; expected radians"),
    (HEADER, [GOOD_ROW, [1, 2, 0, 0, 0, 0]], {"rudder_convention": "port"}, r"expected 'mmg' \(positive to starboard\)"),
    (["time"], [], {}, r"no column for psi, delta, u and v"),
    (HEADER, [GOOD_ROW, [1, 2, 0, 0, 0, 0]], {"frame": "nwu"}, r"frame 'nwu'; expected 'ned' \(x north"),
])
def test_refusals_say_what_was_expected(tmp_path, header, rows, kw, message):
    with pytest.raises(RecordError, match=message):
        _bad(tmp_path, header, rows, **kw)


def test_no_header(tmp_path):
    path = tmp_path / "empty.csv"
    path.write_text("# only a comment\n\n", encoding="utf-8")
    with pytest.raises(RecordError, match="no header line"):
        read_table(path, ship="KCS", lpp=6.07)


def test_cli_convert_then_every_command_reads_it(tank, tmp_path, capsys):
    table = logger_table(tmp_path / "trial.csv", tank)
    with pytest.raises(RecordError, match="shipid convert TABLE --ship NAME --lpp M"):
        detect_format(table)  # not a record format: the message says how to convert it
    out = tmp_path / "trial_record.csv"
    assert main(["convert", str(table), "--ship", "KCS", "--lpp", repr(tank.meta.lpp), "--scale", "37.89",
                 "--rudder-convention", "simman", "--maneuver", "zigzag", "-10", "-10",
                 "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["samples"] == len(tank) and summary["units"]["psi"] == "deg"
    assert summary["frame"] == "ned"
    back = read_record(out)
    np.testing.assert_allclose(back.delta, tank.delta, rtol=1e-13, atol=1e-16)
    assert main(["metrics", str(out), "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert main(["metrics", str(tank.to_csv(tmp_path / "tank.csv")), "--json"]) == 0
    reference = json.loads(capsys.readouterr().out)
    # the same zigzag: the same overshoots and turning times (to the 1e-13 of the conversion)
    for key in ("overshoots_deg", "time_to_check_yaw_s"):
        assert metrics[key] == pytest.approx(reference[key], rel=1e-9), key
    # --units and --columns pairs; a malformed pair is refused with exit status 2
    assert main(["convert", str(table), "--ship", "KCS", "--lpp", "6.07", "--units", "psi", "-o", str(out)]) == 2
    assert "expected channel=value pairs" in capsys.readouterr().err
