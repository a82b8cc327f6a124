"""Autopilot scenarios: the identified KCS FMU against the tank ship, metrics, guidance, CLI."""
import json
import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from shipid.cli import main as shipid_main
from shipid.autopilot.cosim import CosimResult, FMUShip, TankShip
from shipid.autopilot.adapter_maneuvers import design_from_ship
from shipid.identification.identify import identify
from shipid.autopilot.scenarios import (SCENARIOS, LineOfSight, compare_ships, get_scenario,
                              heading_metrics, run_course_change_comparison, run_scenario,
                              settling_band_deg)
from shipid.tank import SHIPS, run_maneuver

pytest.importorskip("fmpy")
KCS = SHIPS["kcs"]
H = 0.1


@pytest.fixture(scope="module")
def kcs_fmu(tmp_path_factory):
    """The C FMU of a KCS RVR model identified from the noisy -10/-10 and -20/-20 tank zigzags."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    import fmu_builder

    train = [run_maneuver("kcs", "zigzag -10 -10", noise=True, seed=1),
             run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=2)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = identify(train, "rvm", gamma=0.1, every=3, integrator="rk4", dt=0.05)
    tmp = tmp_path_factory.mktemp("scenarios")
    return fmu_builder.build(model.save(tmp / "kcs.json"), tmp / "KCS.fmu")


@pytest.fixture(scope="module")
def comparison(kcs_fmu):
    """The suite's course change and course keeping, FMU vs tank, under ONE autopilot designed
    from a Nomoto fit of a 20/20 zigzag of the identified FMU."""
    fmu, tank = FMUShip(kcs_fmu), TankShip("kcs")
    design, zigzag = design_from_ship(fmu, step=H, lpp=KCS.lpp, u0=KCS.u0, rudder_rate=KCS.rudder_rate)
    out = compare_ships({"fmu": fmu, "tank": tank}, design,
                        ["course-change-20", "keeping-constant", "keeping-varying"],
                        lpp=KCS.lpp, u0=KCS.u0)
    out["design"] = design
    return out


# ------------------------------------------------------------------------------ must show
def test_course_change_20_fmu_matches_tank(comparison):
    fmu = comparison["metrics"]["fmu"]["course-change-20"]
    tank = comparison["metrics"]["tank"]["course-change-20"]
    # Issue 6: overshoot within 1 deg, settling time within 10 % (band 1 deg = 5 % of 20 deg).
    # Measured: 4.83 vs 4.38 deg, 32.8 vs 30.8 s (+6.5 %).
    assert tank["overshoot_deg"] > 2.0  # a real overshoot to compare, not two zeros
    assert abs(fmu["overshoot_deg"] - tank["overshoot_deg"]) < 1.0
    assert abs(fmu["settling_time_s"] / tank["settling_time_s"] - 1) < 0.10
    assert fmu["settling_band_deg"] == 1.0


@pytest.mark.parametrize("scenario", ["keeping-constant", "keeping-varying"])
def test_course_keeping_rms_heading_error_fmu_matches_tank(comparison, scenario):
    fmu = comparison["metrics"]["fmu"][scenario]
    tank = comparison["metrics"]["tank"][scenario]
    # Issue 6: RMS heading error within 20 % (measured +4 % constant, +5 % varying).
    assert tank["rms_heading_error_deg"] > 0.5  # the disturbance does push the heading
    assert abs(fmu["rms_heading_error_deg"] / tank["rms_heading_error_deg"] - 1) < 0.20


def test_design_meets_its_stated_margins_and_rudder_limits(comparison):
    design = comparison["design"]
    m = design.margins()
    # The stated design margins (tests/test_autopilot.py): >= 45 deg and >= 6 dB.
    assert m["phase_margin_deg"] >= 45.0 and m["gain_margin_db"] >= 6.0
    # Nomoto fit of the FMU's 20/20 zigzag: T about 4.3 s, K about 0.33 1/s at 2.006 m/s;
    # the tank's own 20/20 zigzag gives T 4.15 s, K 0.325 1/s.
    assert design.nomoto.T == pytest.approx(4.2, rel=0.1)
    assert design.nomoto.K == pytest.approx(0.33, rel=0.1)
    for ship in ("fmu", "tank"):
        for run in comparison["runs"][ship].values():
            assert np.max(np.abs(run.delta)) <= design.rudder_limit + 1e-15
            assert np.max(np.abs(np.diff(run.delta))) <= design.rudder_rate * H * (1 + 1e-12)


def test_constant_disturbance_is_cancelled_by_an_equal_and_opposite_rudder(comparison):
    """The disturbance is an equivalent rudder at the plant input: in steady course keeping the
    integral action must hold the order at minus the offset and the heading on course."""
    run = comparison["runs"]["tank"]["keeping-constant"]
    tail = run.t > run.t[-1] - 20.0
    assert np.allclose(np.degrees(run.delta[tail]), -5.0, atol=0.05)  # within 1 % of the offset
    # The integral pole at wn / 10 (0.023 rad/s, time constant 43 s) still decays: 0.06 deg.
    assert np.max(np.abs(np.degrees(run.heading_error()[tail]))) < 0.1


# ------------------------------------------------------------------------------ metrics
def _result(t, psi, psi_ref, delta=None):
    state = np.zeros((t.size, 6))
    state[:, 3] = psi
    delta = np.zeros_like(t) if delta is None else delta
    return CosimResult(t=t, state=state, delta=delta, delta_plant=delta, psi_ref=np.full_like(t, psi_ref),
                       psi_measured=psi, step=float(t[1] - t[0]), ship="synthetic")


def test_metrics_of_a_known_response():
    """Second-order step response: overshoot exp(-pi zeta / sqrt(1 - zeta^2)) of the step."""
    zeta, wn, step = 0.5, 0.5, math.radians(20.0)
    t = np.arange(0.0, 200.0, 0.01)
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    psi = step * (1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2))
    delta = np.where(t < 10.0, math.radians(10.0), 0.0)
    m = heading_metrics(_result(t, psi, step, delta), "course-change-20")
    expected = 20.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))  # 3.25 deg
    assert m["overshoot_deg"] == pytest.approx(expected, abs=1e-4)  # 0.01 s sampling of the peak
    # Settling: the envelope exp(-zeta wn t) / sqrt(1 - zeta^2) reaches 5 % near 13 s; the last
    # band crossing of the oscillation lies before the envelope's time.
    envelope_t = -math.log(0.05 * math.sqrt(1 - zeta**2)) / (zeta * wn)
    assert 0.8 * envelope_t < m["settling_time_s"] <= envelope_t
    assert m["rudder_travel_deg"] == pytest.approx(10.0)  # starts at 10 deg, back to 0 at 10 s
    assert m["rms_rudder_deg"] == pytest.approx(10.0 * math.sqrt(10.0 / 200.0), rel=1e-3)
    assert m["max_heading_error_deg"] == pytest.approx(20.0)
    assert m["rms_cross_track_m"] is None


def test_settling_band_and_unknown_scenarios():
    assert settling_band_deg(20) == 1.0 and settling_band_deg(10) == 0.5 and settling_band_deg(45) == 2.25
    assert settling_band_deg(4) == 0.5  # the floor
    assert get_scenario("course-change-30").course_change_deg == 30.0
    assert set(SCENARIOS) == {"course-change-10", "course-change-20", "course-change-45",
                              "keeping-constant", "keeping-varying", "keeping-noise", "waypoints"}
    with pytest.raises(ValueError, match="unknown scenario 'zigzag'; expected one of"):
        get_scenario("zigzag")


def test_line_of_sight_reference_and_switching():
    los = LineOfSight(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]), lookahead=20.0, acceptance=10.0)
    los.reset()
    # 5 m to starboard (y > 0) of the first leg (heading north): steer back to port.
    assert los(0.0, (1, 0, 0, 0, 50.0, 5.0)) == pytest.approx(-math.atan(5.0 / 20.0), abs=1e-15)
    # Inside the acceptance circle (5.4 m) of the second waypoint: the leg east, alpha = 90 deg;
    # 5 m south of it is 5 m to starboard of an eastward path: steer back to port.
    assert los(1.0, (1, 0, 0, 0, 95.0, 2.0)) == pytest.approx(math.pi / 2 - math.atan(5.0 / 20.0), abs=1e-12)
    assert los.segment == 1
    assert list(los.extra()["cross_track_m"]) == pytest.approx([5.0, 5.0], abs=1e-12)


def test_waypoint_following_reaches_the_last_leg():
    """The tank ship under the pole-placement autopilot follows the LOS path within a few L."""
    from shipid.autopilot.design import Nomoto, design_pid

    design = design_pid(Nomoto(0.325, 4.15), dt=0.25, rudder_limit=math.radians(20), rudder_rate=KCS.rudder_rate)
    run, m = run_scenario(TankShip("kcs"), design, "waypoints", lpp=KCS.lpp, u0=KCS.u0)
    assert run.extra["segment"][-1] == 2  # reached the last leg
    # Measured: RMS 0.28 L; largest 1.08 L, where the 2 L acceptance circle cuts the corners;
    # 0.10 L at the end, still weaving on the last leg (look-ahead 3 L).
    assert m["rms_cross_track_m"] < 0.4 * KCS.lpp
    assert m["max_cross_track_m"] < 1.2 * KCS.lpp
    assert abs(run.extra["cross_track_m"][-1]) < 0.2 * KCS.lpp


# ------------------------------------------------------------------------------ demo and CLI
def test_course_change_comparison_and_cli_json(kcs_fmu, tmp_path, capsys):
    out = run_course_change_comparison(kcs_fmu, "kcs", 20, step=0.25, out_dir=tmp_path)
    assert (tmp_path / "autopilot_course-change-20.png").stat().st_size > 10_000  # a real figure
    assert out["figure"].endswith("autopilot_course-change-20.png")
    assert Path(out["bode_figure"]).stat().st_size > 10_000  # the loop's Bode plot with its margins
    assert abs(out["fmu"]["overshoot_deg"] - out["tank"]["overshoot_deg"]) < 1.0  # as at H = 0.1 s
    assert shipid_main([ "autopilot", str(kcs_fmu), "--course-change", "20", "--tank", "kcs",
                        "--step", "0.25", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"fmu", "tank", "gains"}
    # The CLI is the library call: the same numbers.
    assert doc["fmu"]["overshoot_deg"] == out["fmu"]["overshoot_deg"]
    assert doc["tank"]["settling_time_s"] == out["tank"]["settling_time_s"]
    assert doc["gains"]["Kp"] == out["gains"]["Kp"] and doc["gains"]["dt"] == 0.25
    assert shipid_main(["autopilot", str(kcs_fmu), "--scenario", "nonsense"]) == 2
    assert "unknown scenario 'nonsense'" in capsys.readouterr().err
    # a KCS FMU is not compared with the KVLCC2 tank ship
    assert shipid_main(["autopilot", str(kcs_fmu), "--tank", "kvlcc2", "--step", "0.25"]) == 2
    assert "a model of the KCS at Lpp 6.0702 m, but the tank ship is the KVLCC2" in capsys.readouterr().err
    # --rudder-limit is in degrees: judged in degrees, before it becomes radians
    assert shipid_main(["autopilot", str(kcs_fmu), "--rudder-limit", "100"]) == 2
    assert "--rudder-limit must be in (0, 90] deg, got 100.0" in capsys.readouterr().err
