"""SIMMAN 2008 loaders and read_record: metadata, conversions, round trip, refusals of bad input."""
import math
from pathlib import Path

import numpy as np
import pytest

from shipid.errors import RecordError
from shipid.records.io import FORMATS, detect_format, read_record
from shipid.records.record import Record, RecordMeta

HSVA = {
    "HSVA_CPMC_KVLCC2_Z_10_05.dat": "zigzag -10 -5",
    "HSVA_CPMC_KVLCC2_Z_10_10_S.dat": "zigzag -10 -10",
    "HSVA_CPMC_KVLCC2_Z_15_05.dat": "zigzag -15 -5",
    "HSVA_CPMC_KVLCC2_Z_20_05.dat": "zigzag -20 -5",
    "HSVA_CPMC_KVLCC2_Z_20_10_S.dat": "zigzag -20 -10",
    "HSVA_CPMC_KVLCC2_Z_30_05.dat": "zigzag -30 -5",
}
MARIN = {
    "MARIN_FREE_KVLCC2_zz_-20_m.dat": "zigzag -20 -20",
    "MARIN_FREE_KVLCC2_zz_-10_m.dat": "zigzag -10 -10",
    "MARIN_FREE_KVLCC2_tc_-35_m.dat": "turning -35",
}
MARIN_DT = 0.02 * math.sqrt(45.714)

HSVA_HEADER = [" HSVA, experimental data CPMC", " KVLCC2", " Z10\xb0/5\xb0", " Time series of motions"]


def hsva_line(t, x=0.0, y=0.0, psi=0.0, xdot=1.179, ydot=0.0, r=0.0, delta=0.0, n=10.2295):
    """One HSVA data line (12 columns)."""
    values = (t, x, y, psi, xdot, ydot, r, 0.0, delta, n, 41.0, 1.02)
    return "  ".join(f"{v:.9f}" for v in values)


def write_hsva(path, lines, header=HSVA_HEADER):
    path.write_text("\n".join(header + lines) + "\n", encoding="cp1252")
    return path


@pytest.mark.parametrize("name, maneuver", sorted(HSVA.items()))
def test_hsva_metadata_and_units(simman_dir, name, maneuver):
    rec = read_record(simman_dir / "hsva" / name)
    assert detect_format(simman_dir / "hsva" / name) == "hsva"
    assert rec.meta.maneuver == maneuver
    assert (rec.meta.ship, rec.meta.lpp, rec.meta.scale) == ("KVLCC2", 7.0, 45.714)
    assert rec.meta.source == name and rec.meta.rudder_convention == "simman"
    # Approach speed 1.179 m/s (DATA.md); the runs start within 4 mm/s of it.
    assert rec.u[0] == pytest.approx(1.179, abs=0.004)
    # Starting on a straight course: drift below 1 % of the speed.
    assert abs(rec.v[0]) < 0.012
    # n is 614 rpm = 10.23 rps, constant, written in rps.
    assert np.median(rec.n) == pytest.approx(10.23, abs=0.01)
    # Samples every 0.05 s (printed with 9 decimals).
    assert rec.dt == pytest.approx(0.05, abs=1e-9)
    # First rudder to starboard: the MMG rudder goes positive to delta0 (within 0.1 deg) ...
    first = rec.delta[np.argmax(np.abs(rec.delta) > math.radians(1.0))]
    assert first > 0
    delta0 = abs(rec.maneuver.delta0_deg)
    assert math.degrees(np.max(rec.delta)) == pytest.approx(delta0, abs=0.1)
    # ... and the heading goes to starboard (psi increases) before it goes to port.
    psi = np.degrees(rec.psi - rec.psi[0])
    sw = abs(rec.maneuver.psi_sw_deg)
    assert np.argmax(psi > sw) < np.argmax(psi < -sw)
    # r is d(psi)/dt in rad/s: the central difference of the heading agrees within 4 % RMS of r
    # (measured 1.4-3.0 %: differencing the 20 Hz heading amplifies its noise; a unit slip
    # would be off by a factor 57), with no mean offset beyond 1e-5 rad/s.
    error = (np.gradient(rec.psi, rec.t) - rec.r)[5:-5]
    assert np.sqrt(np.mean(error**2)) < 0.04 * np.sqrt(np.mean(rec.r**2))
    assert abs(np.mean(error)) < 1e-5


@pytest.mark.parametrize("name, maneuver", sorted(MARIN.items()))
def test_marin_metadata_time_and_units(simman_dir, name, maneuver):
    path = simman_dir / "marin" / name
    rec = read_record(path)
    assert detect_format(path) == "marin"
    assert rec.meta.maneuver == maneuver
    assert (rec.meta.ship, rec.meta.lpp, rec.meta.scale) == ("KVLCC2", 320.0, 1.0)
    # Time rebuilt at the uniform full-scale step 0.02 sqrt(45.714) s.
    np.testing.assert_allclose(rec.t, MARIN_DT * np.arange(len(rec)), rtol=0, atol=1e-9)
    # Approach about 7.97 m/s (1.179 m/s at 1:45.714); MARIN ran 0.5-1.2 % faster.
    assert rec.u[0] == pytest.approx(7.97, abs=0.1)
    # About 91.7 rpm, converted to rps.
    assert np.median(rec.n[:100]) == pytest.approx(91.7 / 60, abs=0.01)
    # First rudder to starboard in MMG (positive), heading to starboard first.
    moved = rec.delta - rec.delta[0]
    assert moved[np.argmax(np.abs(moved) > math.radians(2.0))] > 0
    psi = np.degrees(rec.psi - rec.psi[0])
    assert np.argmax(psi > 5) < (np.argmax(psi < -5) if np.any(psi < -5) else len(psi))


def test_marin_turn_heading_unwrapped(simman_dir):
    rec = read_record(simman_dir / "marin" / "MARIN_FREE_KVLCC2_tc_-35_m.dat")
    # The turn with pull-out goes on past two full circles: 764 deg printed at the end (3 digits).
    assert math.degrees(rec.psi[-1]) == pytest.approx(764.0, abs=1.0)
    # Unwrapped: no step larger than the 1-deg print resolution.
    assert np.max(np.abs(np.diff(np.degrees(rec.psi)))) <= 1.0 + 1e-9


@pytest.mark.parametrize("folder, name", [("hsva", "HSVA_CPMC_KVLCC2_Z_20_10_S.dat"),
                                          ("marin", "MARIN_FREE_KVLCC2_zz_-20_m.dat")])
def test_round_trip_simman_to_csv(simman_dir, tmp_path, folder, name):
    rec = read_record(simman_dir / folder / name)
    path = rec.to_csv(tmp_path / "rec.csv")
    assert detect_format(path) == "shipid-csv"
    again = read_record(path)
    assert again.equals(rec)
    assert read_record(path, format="shipid-csv").equals(rec)


def test_body_speeds_rotated_with_heading(tmp_path):
    # Heading 90 deg (east), moving east at 1 m/s with 0.1 m/s to the south (port side drift... to
    # starboard of an east-heading ship is south): u = 1, v = 0.1.
    lines = [hsva_line(k * 0.05, psi=90.0, xdot=-0.1, ydot=1.0, r=2.0, delta=5.0) for k in range(5)]
    rec = read_record(write_hsva(tmp_path / "HSVA_CPMC_KVLCC2_Z_10_05.dat", lines))
    np.testing.assert_allclose(rec.u, 1.0, atol=1e-12)
    np.testing.assert_allclose(rec.v, 0.1, atol=1e-12)
    np.testing.assert_allclose(rec.psi, math.pi / 2, atol=1e-12)
    np.testing.assert_allclose(rec.r, math.radians(2.0), atol=1e-15)
    # SIMMAN +5 deg (to port) is MMG -5 deg.
    np.testing.assert_allclose(rec.delta, -math.radians(5.0), atol=1e-15)


def test_maneuver_from_port_suffix_and_from_header(tmp_path):
    lines = [hsva_line(k * 0.05) for k in range(3)]
    assert read_record(write_hsva(tmp_path / "HSVA_CPMC_KVLCC2_Z_20_10_P.dat", lines)).meta.maneuver == "zigzag 20 10"
    # No SIMMAN file name: the third header line says the maneuver; starboard unless it says port.
    other = write_hsva(tmp_path / "run1.dat", lines, header=HSVA_HEADER[:2] + [" Z15\xb0/5\xb0 starting to port", HSVA_HEADER[3]])
    assert read_record(other).meta.maneuver == "zigzag 15 5"
    marin = tmp_path / "run2.dat"
    marin.write_text(
        "MARIN(Maritime Research Institute Netherlands)\nZig-zag manoeuvring for KVLCC2 : -10 / 10\n\n"
        + "\n".join("\t".join(["%.2E" % (k * MARIN_DT)] + ["1.00E+00"] * 10) for k in range(4)) + "\n"
    )
    rec = read_record(marin)
    assert rec.meta.maneuver == "zigzag -10 -10"
    # 1.00E+00 deg of MARIN rudder (to port) is -1 deg MMG; 1 rpm is 1/60 rps.
    np.testing.assert_allclose(rec.delta, -math.radians(1.0), atol=1e-15)
    np.testing.assert_allclose(rec.n, 1 / 60, atol=1e-15)


# ------------------------------------------------------------------------------------ bad input
def _real_lines(simman_dir, name="HSVA_CPMC_KVLCC2_Z_10_05.dat", count=40):
    text = (simman_dir / "hsva" / name).read_text(encoding="cp1252").splitlines()
    return text[:4], text[4 : 4 + count]


def test_truncated_line_names_file_line_and_columns(simman_dir, tmp_path):
    header, lines = _real_lines(simman_dir)
    lines[20] = " ".join(lines[20].split()[:7])  # a line cut after 7 of 12 columns
    path = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_05.dat"
    path.write_text("\n".join(header + lines) + "\n", encoding="cp1252")
    with pytest.raises(RecordError) as err:
        read_record(path)
    message = str(err.value)
    assert str(path) in message and "line 25" in message  # 4 header lines + 21st data line
    assert "7 columns, expected 12" in message


def test_header_only_file(simman_dir, tmp_path):
    header, _ = _real_lines(simman_dir)
    path = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_05.dat"
    path.write_text("\n".join(header) + "\n", encoding="cp1252")
    with pytest.raises(RecordError, match=r"no data lines after the 4 header lines; expected lines of 12 numbers") as err:
        read_record(path)
    assert str(path) in str(err.value)


def test_truncated_marin_line(simman_dir, tmp_path):
    text = (simman_dir / "marin" / "MARIN_FREE_KVLCC2_zz_-20_m.dat").read_text().splitlines()[:60]
    text[-1] = "\t".join(text[-1].split("\t")[:4])
    path = tmp_path / "MARIN_FREE_KVLCC2_zz_-20_m.dat"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(RecordError, match=r"line 60: 4 columns, expected 11") as err:
        read_record(path)
    assert str(path) in str(err.value)


def test_non_monotonic_time(simman_dir, tmp_path):
    header, lines = _real_lines(simman_dir)
    lines[10], lines[11] = lines[11], lines[10]
    path = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_05.dat"
    path.write_text("\n".join(header + lines) + "\n", encoding="cp1252")
    with pytest.raises(RecordError, match=r"line 16: time goes from 0.55 s to 0.5 s; expected the time column to be strictly increasing") as err:
        read_record(path)
    assert str(path) in str(err.value)


def test_marin_time_running_backwards(simman_dir, tmp_path):
    text = (simman_dir / "marin" / "MARIN_FREE_KVLCC2_zz_-10_m.dat").read_text().splitlines()[:30]
    text[20], text[21] = text[21], text[20]
    path = tmp_path / "MARIN_FREE_KVLCC2_zz_-10_m.dat"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(RecordError, match=r"line 22: time goes from .* expected the time column to be non-decreasing") as err:
        read_record(path)
    assert str(path) in str(err.value)


def test_marin_missing_lines_detected(simman_dir, tmp_path):
    text = (simman_dir / "marin" / "MARIN_FREE_KVLCC2_zz_-10_m.dat").read_text().splitlines()[:400]
    del text[50:150]  # 100 samples (13.5 s) missing: the printed time no longer fits i * dt
    path = tmp_path / "MARIN_FREE_KVLCC2_zz_-10_m.dat"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(RecordError, match=r"line 51: printed time 19.9 s, expected about 6.3.* s .*are lines missing"):
        read_record(path)


def test_nan_in_a_channel(simman_dir, tmp_path):
    header, lines = _real_lines(simman_dir)
    fields = lines[30].split()
    fields[6] = "NaN"  # the yaw-rate column
    lines[30] = "   ".join(fields)
    path = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_05.dat"
    path.write_text("\n".join(header + lines) + "\n", encoding="cp1252")
    with pytest.raises(RecordError, match=r"line 35: channel 'r' is NaN; expected a finite number in deg/s") as err:
        read_record(path)
    assert str(path) in str(err.value)


def test_text_where_a_number_is_expected(simman_dir, tmp_path):
    header, lines = _real_lines(simman_dir)
    lines[3] = "abc " + " ".join(lines[3].split()[1:])
    path = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_05.dat"
    path.write_text("\n".join(header + lines) + "\n", encoding="cp1252")
    with pytest.raises(RecordError, match=r"line 8: field 1 \(t\) is 'abc', expected a number"):
        read_record(path)


def test_unknown_format(tmp_path):
    path = tmp_path / "log.txt"
    path.write_text("time,speed\n0,1\n")
    with pytest.raises(RecordError) as err:
        read_record(path)
    message = str(err.value)
    assert str(path) in message and "unknown format" in message and "line 1 is 'time,speed'" in message
    for name in FORMATS:
        assert name in message
    with pytest.raises(RecordError, match=r"unknown format 'csv'; known formats: shipid-csv, hsva, marin") as err:
        read_record(path, format="csv")
    assert str(path) in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        read_record(tmp_path / "nothing.dat")


def _csv_record(delta, r):
    t = np.arange(5) * 0.1
    meta = RecordMeta(ship="KVLCC2", lpp=7.0, scale=45.714, source="synthetic", maneuver="zigzag -10 -10")
    return Record(t=t, u=np.full(5, 1.179), v=np.zeros(5), r=r, psi=np.zeros(5), x=1.179 * t,
                  y=np.zeros(5), delta=delta, n=np.full(5, 10.23), meta=meta, name="synthetic run")


@pytest.mark.parametrize("channel, factor, expected", [("delta", 35.0, "expected radians"),
                                                       ("r", 3.0, "expected rad/s")])
def test_degrees_where_radians_expected(tmp_path, channel, factor, expected):
    rec = _csv_record(np.full(5, math.radians(10)), np.full(5, 0.01))
    path = rec.to_csv(tmp_path / "deg.csv")
    # Replace the channel's column by values in degrees (35 deg of rudder, 3 deg/s... or more).
    lines = path.read_text().splitlines()
    header_row = next(i for i, line in enumerate(lines) if line.startswith("t[s]"))
    column = list(rec.channels()).index(channel)
    for i in range(header_row + 1, len(lines)):
        fields = lines[i].split(",")
        fields[column] = repr(factor * (1 + i))
        lines[i] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordError) as err:
        read_record(path)
    message = str(err.value)
    # The record's own name is "synthetic run": the loader still names the file.
    assert str(path) in message and f"channel {channel!r}" in message and expected in message


def test_data_folder_from_environment(monkeypatch, tmp_path):
    from shipid.records.io.simman import DATA_ENV, simman2008_dir

    monkeypatch.setenv(DATA_ENV, str(tmp_path))
    assert simman2008_dir() == tmp_path
    monkeypatch.delenv(DATA_ENV)
    # the checkout's layout: the repository beside ../shared
    root = Path(__file__).resolve().parents[1]
    assert simman2008_dir() == root.parent / "shared" / "data" / "simman2008_kvlcc2"


def test_data_folder_beside_the_current_directory(monkeypatch, tmp_path):
    # a regular install (the package outside any checkout), run from a checkout: ../shared
    import shipid.records.io.simman as simman

    installed = tmp_path / "site" / "lib" / "shipid" / "io" / "simman.py"
    monkeypatch.setattr(simman, "__file__", str(installed))
    monkeypatch.delenv(simman.DATA_ENV, raising=False)
    data = tmp_path / "shared" / "data" / "simman2008_kvlcc2"
    checkout = tmp_path / "checkout"
    checkout.mkdir()
    monkeypatch.chdir(checkout)
    # neither exists: the package's place is named
    assert simman.simman2008_dir() == tmp_path / "site" / data.relative_to(tmp_path)
    data.mkdir(parents=True)
    assert simman.simman2008_dir() == data
