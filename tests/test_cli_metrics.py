"""`shipid metrics` and `shipid plot` on the SIMMAN 2008 files."""
import json
import struct

import pytest

from shipid.cli import main

KEYS = {"file", "ship", "maneuver", "maneuver_name", "scale", "overshoots_deg", "initial_turning_time_s", "time_to_check_yaw_s",
        "advance_L", "transfer_L", "tactical_diameter_L", "steady_diameter_L", "T90_s", "T180_s", "T360_s", "imo"}


def test_metrics_json_one_object_per_file(simman_dir, capsys):
    turn = simman_dir / "marin" / "MARIN_FREE_KVLCC2_tc_-35_m.dat"
    zigzag = simman_dir / "marin" / "MARIN_FREE_KVLCC2_zz_-20_m.dat"
    assert main(["metrics", "--json", str(turn), str(zigzag)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    tc, zz = (json.loads(line) for line in lines)
    assert set(tc) == KEYS and set(zz) == KEYS
    assert (tc["file"], tc["ship"], tc["maneuver"], tc["scale"]) == ("MARIN_FREE_KVLCC2_tc_-35_m.dat", "KVLCC2", "turning", 1.0)
    # DATA.md references: distances within 0.02 L, times within 1 s (see test_metrics.py).
    for key, value in (("advance_L", 3.10), ("transfer_L", 1.35), ("tactical_diameter_L", 3.33),
                       ("steady_diameter_L", 2.56)):
        assert tc[key] == pytest.approx(value, abs=0.02)
    assert (tc["T90_s"], tc["T180_s"]) == pytest.approx((176.0, 372.0), abs=1.0)
    assert tc["overshoots_deg"] is None and tc["initial_turning_time_s"] is None
    # IMO: advance 3.1 L <= 4.5 L, tactical diameter 3.3 L <= 5 L.
    assert tc["imo"]["criteria"]["advance"]["limit"] == 4.5 and tc["imo"]["passed"] is True
    assert zz["maneuver"] == "zigzag" and zz["advance_L"] is None and zz["T90_s"] is None
    assert (tc["maneuver_name"], zz["maneuver_name"]) == ("turning -35", "zigzag -20 -20")
    assert zz["overshoots_deg"] == pytest.approx([12.6, 16.0, 10.5], abs=0.2)
    # 20/20: first overshoot <= 25 deg.
    assert zz["imo"]["criteria"]["first_overshoot"]["limit"] == 25.0
    assert zz["imo"]["criteria"]["first_overshoot"]["passed"] is True


def test_metrics_table_and_named_format(simman_dir, capsys):
    path = simman_dir / "hsva" / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
    assert main(["metrics", "--format", "hsva", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["file", "maneuver", "overshoots"]
    row = out[2].split()
    assert row[:4] == ["HSVA_CPMC_KVLCC2_Z_10_10_S.dat", "zigzag", "-10", "-10"]  # first rudder to starboard
    # Overshoots to 0.1 deg: DATA.md's 9.7 / 20.5; initial turning time 9.9 s; 10/10 limits met.
    assert row[4:7] == ["9.7", "/", "20.5"]
    assert float(row[7]) == pytest.approx(9.9, abs=0.05)
    assert row[-1] == "pass"


def test_metrics_of_a_csv_written_from_a_tank_file(simman_dir, tmp_path, capsys):
    from shipid.records.io import read_record

    csv = read_record(simman_dir / "hsva" / "HSVA_CPMC_KVLCC2_Z_20_05.dat").to_csv(tmp_path / "z20_5.csv")
    assert main(["metrics", "--json", str(csv)]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["scale"] == 45.714 and row["ship"] == "KVLCC2"
    assert row["overshoots_deg"][:2] == pytest.approx([8.1, 13.9], abs=0.2)


def test_metrics_bad_file_exit_status_and_message(tmp_path, capsys):
    bad = tmp_path / "notes.txt"
    bad.write_text("hello\n")
    assert main(["metrics", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("shipid metrics: error: ") and str(bad) in err and "known formats: shipid-csv, hsva, marin" in err


def test_plot_writes_a_png(simman_dir, tmp_path, capsys):
    out = tmp_path / "zz.png"
    assert main(["plot", str(simman_dir / "marin" / "MARIN_FREE_KVLCC2_zz_-10_m.dat"), "-o", str(out), "--dpi", "50"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    # The figure is 11 x 9 inches: 550 x 450 pixels at 50 dpi (IHDR width and height).
    assert struct.unpack(">II", data[16:24]) == (550, 450)
