"""Record: exact CSV round trip, validation messages, selections and Froude scaling."""
import math
from dataclasses import replace

import numpy as np
import pytest

from shipid.errors import RecordError
from shipid.records.maneuvers import Maneuver
from shipid.training.preprocess import prepare
from shipid.records.record import MIN_JUDGED_TURN_RAD, Record, RecordMeta, check_yaw_rate_units, heading_to_yaw_ratio
from shipid.records.scaling import FroudeScaling


def make_record(n=50, **overrides):
    t = np.arange(n) * 0.1
    channels = dict(
        t=t, u=1.0 + 0.01 * np.sin(t), v=0.02 * np.cos(t), r=0.01 * np.sin(0.3 * t),
        psi=0.1 * t, x=np.cumsum(np.full(n, 0.1)), y=0.05 * t**2, delta=0.3 * np.sin(t),
        n=np.full(n, 10.23),
    )
    channels.update(overrides)
    meta = RecordMeta(ship="KVLCC2", lpp=7.0, scale=45.714, source="unit test",
                      maneuver="zigzag -10 -5", rudder_convention="simman", extra={"seed": 3})
    return Record(**channels, meta=meta, name="synthetic")


def test_csv_round_trip_is_exact(tmp_path):
    # 1/3-like values need all 17 significant digits: the round trip must be bit-exact.
    rec = make_record(u=np.full(50, 1.0 / 3.0))
    back = Record.from_csv(rec.to_csv(tmp_path / "rec.csv"))
    assert back.equals(rec)
    assert back.u[0] == 1.0 / 3.0
    assert back.name == "synthetic"


def test_csv_header_carries_units(tmp_path):
    lines = make_record().to_csv(tmp_path / "rec.csv").read_text().splitlines()
    header = next(line for line in lines if not line.startswith("#"))
    assert header == "t[s],u[m/s],v[m/s],r[rad/s],psi[rad],x[m],y[m],delta[rad],n[1/s]"


@pytest.mark.parametrize(
    "overrides, words",
    [
        ({"u": np.r_[1.0, np.nan, np.ones(48)]}, ["'u'", "NaN", "sample 1"]),
        ({"t": np.r_[0.0, 0.2, 0.1, np.arange(3, 50) * 0.1]}, ["not strictly increasing", "sample 2"]),
        ({"delta": np.full(50, 35.0)}, ["'delta'", "radians", "degrees"]),
        ({"r": np.full(50, 5.0)}, ["'r'", "rad/s", "deg/s"]),
        ({"v": np.zeros(49)}, ["'v'", "49", "expected 50"]),
    ],
)
def test_bad_channels_are_named(overrides, words):
    with pytest.raises(RecordError) as err:
        make_record(**overrides)
    for word in words:
        assert word in str(err.value)
    assert "synthetic" in str(err.value)


T50 = np.arange(50) * 0.1  # make_record's time base, s
ZIGZAG_PERIOD = 4.9  # one whole period over the record: the heading ends where it started


@pytest.mark.parametrize(
    "r, turn",
    [
        # a steady turn: trapezoids integrate r exactly, the ratio is 180/pi to round-off
        (np.full(50, 0.2), 0.2 * T50),
        # a zigzag-like heading that comes back to its start (a first-to-last ratio would be 0/0)
        (0.3 * np.cos(2 * np.pi * T50 / ZIGZAG_PERIOD),
         0.3 * ZIGZAG_PERIOD / (2 * np.pi) * np.sin(2 * np.pi * T50 / ZIGZAG_PERIOD)),
        # 5.7 deg a sample, more than pi: the heading is judged as given, not only unwrapped
        (np.full(50, 1.0), T50),
    ],
    ids=["turn", "zigzag", "coarse"],
)
def test_heading_in_degrees_is_refused(r, turn):
    with pytest.raises(RecordError) as err:
        make_record(r=r, psi=np.degrees(turn))
    message = str(err.value)
    for word in ("synthetic", "'psi'", "expected psi in rad", "degrees", "57.3"):
        assert word in message
    # The ratio printed is 180/pi within the trapezoid's error on the cosine (0.4 % at 49 steps).
    assert float(message.split("changes ")[1].split(" times")[0]) == pytest.approx(180 / np.pi, rel=0.005)
    make_record(r=r, psi=turn)  # the same record in radians is accepted


def test_heading_in_degrees_wrapped_to_180_is_refused():
    # A turn of 281 deg logged in degrees within +-180 (a review found it accepted): unwrapped
    # with a period of 360 it is 180/pi times the integral of r.
    wrapped = (np.degrees(T50) + 180.0) % 360.0 - 180.0
    with pytest.raises(RecordError, match="psi looks like degrees"):
        make_record(r=np.full(50, 1.0), psi=wrapped)


def test_heading_check_spares_radians_and_unrelated_records():
    # A heading in rad wrapped to +-pi follows the integral of r once unwrapped.
    make_record(r=np.full(50, 1.0), psi=np.angle(np.exp(1j * T50)))
    # r zero, or too small to judge by (make_record's 0.01 rad/s sine turns 0.03 rad), with any
    # heading: synthetic records whose channels are unrelated stay valid.
    make_record(r=np.zeros(50), psi=np.degrees(0.2 * T50))
    ratio, turned = heading_to_yaw_ratio(T50, 0.01 * np.sin(0.3 * T50), np.degrees(0.1 * T50))
    # (0.01 / 0.3) (1 - cos(0.3 * 4.9)), trapezoids within 1e-3 of it
    assert ratio is None and turned == pytest.approx(0.01 / 0.3 * (1 - math.cos(1.47)), rel=1e-3)
    assert turned < MIN_JUDGED_TURN_RAD
    # Judged, but a ratio that is neither 1 nor 180/pi (here -1.5) is not taken for degrees.
    assert heading_to_yaw_ratio(T50, np.full(50, 0.2), -0.3 * T50) == (None, pytest.approx(0.98))


def test_bad_csv_lines_are_named(tmp_path):
    path = make_record().to_csv(tmp_path / "rec.csv")
    lines = path.read_text().splitlines()
    lines[15] = "1.0,2.0"
    path.write_text("\n".join(lines))
    with pytest.raises(RecordError, match=r"line 16: 2 fields, expected 9"):
        Record.from_csv(path)
    path.write_text("time,u\n0,1\n")
    with pytest.raises(RecordError, match="not a shipid record CSV"):
        Record.from_csv(path)


def test_window_and_every():
    rec = make_record()
    part = rec.window(1.0, 2.0)
    assert part.t[0] == pytest.approx(1.0) and part.t[-1] == pytest.approx(2.0)
    assert len(part) == 11
    assert np.array_equal(rec.every(5).t, rec.t[::5])
    with pytest.raises(RecordError, match="at least 2"):
        rec.window(1.0, 1.0)


def test_froude_scaling_of_hsva_to_full_scale():
    rec = make_record()
    full = rec.froude_scaled(1.0)
    root = math.sqrt(45.714)
    # Froude similarity: L x lambda, t and U x sqrt(lambda), rates / sqrt(lambda), angles kept.
    assert full.meta.lpp == pytest.approx(7.0 * 45.714, rel=1e-15)
    assert np.allclose(full.t, rec.t * root, rtol=1e-15)
    assert np.allclose(full.u, rec.u * root, rtol=1e-15)
    assert np.allclose(full.r, rec.r / root, rtol=1e-15)
    assert np.array_equal(full.delta, rec.delta) and np.array_equal(full.psi, rec.psi)
    back = full.froude_scaled(45.714)
    assert np.allclose(back.x, rec.x, rtol=1e-14) and back.meta.scale == 45.714


def test_froude_scaling_factors():
    f = FroudeScaling(37.89, 1.0)
    # KCS SIMMAN 2020 model: 6.0702 m, 2.006 m/s -> 230 m, 12.35 m/s (SPEC.md section 1a/3).
    assert f.length(6.0702) == pytest.approx(230.0, rel=1e-3)
    assert f.speed(2.006) == pytest.approx(12.35, rel=1e-3)
    with pytest.raises(ValueError, match="positive scale ratio"):
        FroudeScaling(0.0, 1.0)


@pytest.mark.parametrize(
    "name, kind, first_mmg_deg, starboard",
    [("zigzag -20 -20", "zigzag", 20.0, True), ("zigzag 20/20", "zigzag", -20.0, False),
     ("turning -35", "turning", 35.0, True), ("turning 35", "turning", -35.0, False)],
)
def test_simman_names(name, kind, first_mmg_deg, starboard):
    m = Maneuver.parse(name)
    assert (m.kind, m.first_rudder_mmg_deg, m.starboard_first) == (kind, first_mmg_deg, starboard)
    assert Maneuver.parse(m.name) == m


def test_unknown_maneuver_lists_kinds():
    with pytest.raises(ValueError, match="expected one of"):
        Maneuver.parse("spiral 10")


def _full_scale_turn(in_degrees: bool) -> Record:
    # A steady full-scale KVLCC2 turn, 8 m/s and 0.0119 rad/s (the MARIN 35 deg turn's r, r' = 0.47)
    t = np.arange(0.0, 300.0, 1.0)
    r = np.full(t.size, 0.0119)
    psi = r * t
    if in_degrees:
        r, psi = np.degrees(r), np.degrees(psi)
    meta = RecordMeta(ship="KVLCC2", lpp=320.0, scale=1.0, source="unit test", maneuver="turning 35")
    return Record(t=t, u=np.full(t.size, 8.0), v=np.full(t.size, -0.8), r=r, psi=psi, x=np.zeros(t.size),
                  y=np.zeros(t.size), delta=np.full(t.size, math.radians(35)), n=np.zeros(t.size),
                  meta=meta, name="full-scale turn")


def test_yaw_rate_and_heading_both_in_degrees_are_refused_by_prepare():
    # Record itself accepts it: 0.68 deg/s is under 2 "rad/s" and psi follows the integral of r.
    record = _full_scale_turn(in_degrees=True)
    with pytest.raises(RecordError, match=r"full-scale turn: channel 'r' reaches 0.682 rad/s, a "
                                          r"nondimensional yaw rate r Lpp/U of 27.1 .*were r and psi "
                                          r"given in degrees"):
        check_yaw_rate_units(record)
    with pytest.raises(RecordError, match="nondimensional yaw rate"):
        prepare(record)
    # In rad/s: r' = 0.0119 * 320 / 8.04 = 0.47, accepted.
    check_yaw_rate_units(_full_scale_turn(in_degrees=False))
    prepare(_full_scale_turn(in_degrees=False))
    # A crawl (Froude number 0.0018, a ship turned by tugs) is not judged: r' = 8.4 in rad/s.
    crawl = replace(_full_scale_turn(in_degrees=False), u=np.full(300, 0.1), v=np.zeros(300),
                    r=np.full(300, math.radians(0.15)), psi=math.radians(0.15) * np.arange(300.0))
    check_yaw_rate_units(crawl)
