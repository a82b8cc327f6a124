"""Autopilot scenarios and their metrics: course changes, course keeping, waypoint following.

Every scenario is stated in the ship's own units, time in ``L / U0`` and distance in ``L``
(:meth:`Scenario.at_scale`), so that one definition fits the KCS model (L / U0 = 3.03 s) and the
KVLCC2 model (5.94 s):

- ``course-change-10``, ``-20``, ``-45``: a step of the heading reference by 10, 20 or 45 deg
  (to starboard) at t = 0 from straight running, 60 L/U0;
- ``keeping-constant``: hold the course against a constant yaw-moment disturbance that sets in at
  t = 0, equivalent to 5 deg of rudder, 80 L/U0;
- ``keeping-varying``: against a slowly varying one, ``3 + 3 sin(2 pi t / (20 L/U0))`` deg of
  equivalent rudder, 80 L/U0;
- ``keeping-noise``: against white Gaussian sensor noise of 0.5 deg on the heading and 0.2 deg/s on
  the yaw rate (seed 0), 80 L/U0;
- ``waypoints``: line-of-sight guidance (:class:`LineOfSight`, look-ahead 3 L, acceptance circle
  2 L) along (0, 0), (15 L, 0), (30 L, 10 L), (45 L, 10 L) (x north, y east), 50 L/U0.

The yaw-moment disturbance (a current or wind stand-in) enters as an **equivalent rudder offset
added at the plant input**: a disturbance moment ``N_d`` is the rudder angle whose rudder moment
equals it, ``d = N_d / N_delta``. So any ship FMU with only a ``delta`` input takes it, and the
same signal reaches the identified model and the tank ship. It is not limited by the steering
gear (it is not a rudder) and the autopilot does not see it.

Metrics (:func:`heading_metrics`), degrees and SI units:

- ``overshoot_deg``: largest heading excursion beyond the new course, in the direction of the
  change (course changes);
- ``settling_time_s``: time from the order after which the heading stays within the band
  ``max(5 % of the change, 0.5 deg)`` of the new course (:data:`SETTLING_BAND`);
- ``rms_heading_error_deg``: RMS of ``psi - psi_ref`` over the run (true heading, not measured);
- ``max_heading_error_deg``;
- ``rms_rudder_deg``: RMS of the autopilot's order;
- ``rudder_travel_deg``: sum of the absolute changes of the order (steering-gear work);
- ``max_rudder_deg``;
- ``rms_cross_track_m``, ``max_cross_track_m``: the path error of the waypoint scenario.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from pathlib import Path

import numpy as np

from shipid.autopilot.design import HeadingAutopilot
from shipid.autopilot.cosim import CosimResult, FMUShip, TankShip, run_closed_loop
from shipid.autopilot.adapter_maneuvers import RUDDER_LIMIT_DEG, design_from_ship

DEG = math.pi / 180.0
#: Settling band: a fraction of the course change, with a floor in degrees.
SETTLING_BAND = {"fraction": 0.05, "floor_deg": 0.5}


@dataclass
class LineOfSight:
    """Line-of-sight guidance along a polyline of waypoints (Fossen 2011, sec. 10.3.2).

    On the segment from waypoint ``p_k`` to ``p_k+1`` (path angle ``alpha``) the cross-track error
    is ``e = -(x - x_k) sin(alpha) + (y - y_k) cos(alpha)`` (positive to starboard of the path)
    and the reference ``psi_ref = alpha + atan(-e / lookahead)``. The next segment starts when the
    ship is within ``acceptance`` of ``p_k+1``; after the last waypoint the last segment is
    followed on.

    Parameters
    ----------
    waypoints : array (n, 2)
        ``(x, y)`` of the waypoints, m (x north, y east), n >= 2.
    lookahead : float
        Look-ahead distance, m.
    acceptance : float
        Radius of the circle of acceptance, m.
    """

    waypoints: np.ndarray
    lookahead: float
    acceptance: float
    segment: int = 0
    _errors: list = field(default_factory=list, repr=False)

    def __post_init__(self):
        w = np.asarray(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or w.shape[0] < 2:
            raise ValueError(f"waypoints: wrong shape {w.shape}, expected (n >= 2, 2)")
        if not (self.lookahead > 0 and self.acceptance > 0):
            raise ValueError(f"lookahead and acceptance must be positive distances in m, got "
                             f"{self.lookahead!r}, {self.acceptance!r}")
        self.waypoints = w

    def reset(self) -> None:
        self.segment = 0
        self._errors = []

    def cross_track(self, x: float, y: float, segment: int | None = None) -> float:
        """Cross-track error (m, positive to starboard) from the segment's line."""
        k = self.segment if segment is None else segment
        (x0, y0), (x1, y1) = self.waypoints[k], self.waypoints[k + 1]
        alpha = math.atan2(y1 - y0, x1 - x0)
        return -(x - x0) * math.sin(alpha) + (y - y0) * math.cos(alpha)

    def __call__(self, t: float, state) -> float:
        x, y = float(state[4]), float(state[5])
        last = len(self.waypoints) - 2
        while self.segment < last:
            nx, ny = self.waypoints[self.segment + 1]
            if math.hypot(x - nx, y - ny) > self.acceptance:
                break
            self.segment += 1
        (x0, y0), (x1, y1) = self.waypoints[self.segment], self.waypoints[self.segment + 1]
        alpha = math.atan2(y1 - y0, x1 - x0)
        e = self.cross_track(x, y)
        self._errors.append((e, self.segment))
        return alpha + math.atan(-e / self.lookahead)

    def extra(self) -> dict:
        e = np.array([p[0] for p in self._errors])
        return {"cross_track_m": e, "segment": np.array([p[1] for p in self._errors])}


@dataclass(frozen=True)
class Scenario:
    """An autopilot scenario in the ship's units (time in L/U0, distance in L).

    Attributes
    ----------
    name : str
    kind : {"course-change", "course-keeping", "waypoints"}
    duration_lu : float
        Duration, L/U0.
    course_change_deg : float
        Heading step at t = 0 (course changes), deg, positive to starboard.
    offset_deg : float
        Constant equivalent rudder offset, deg.
    amplitude_deg, period_lu : float
        Slowly varying part ``amplitude sin(2 pi t / period)`` of the offset, deg and L/U0.
    noise_deg : (float, float) or None
        Sensor noise standard deviations: heading (deg) and yaw rate (deg/s).
    seed : int
    waypoints_l : tuple of (x, y)
        Waypoints in L.
    lookahead_l, acceptance_l : float
        LOS look-ahead and acceptance radius, L.
    """

    name: str
    kind: str
    duration_lu: float
    course_change_deg: float = 0.0
    offset_deg: float = 0.0
    amplitude_deg: float = 0.0
    period_lu: float = 20.0
    noise_deg: tuple | None = None
    seed: int = 0
    waypoints_l: tuple = ()
    lookahead_l: float = 3.0
    acceptance_l: float = 2.0

    def duration(self, lpp: float, u0: float) -> float:
        """Duration in s for a ship of length ``lpp`` (m) at ``u0`` (m/s)."""
        return self.duration_lu * lpp / u0

    def reference(self, lpp: float):
        """The heading reference: a constant (rad) or a :class:`LineOfSight` law."""
        if self.kind == "waypoints":
            return LineOfSight(np.array(self.waypoints_l) * lpp, self.lookahead_l * lpp,
                               self.acceptance_l * lpp)
        return self.course_change_deg * DEG

    def disturbance(self, lpp: float, u0: float):
        """The equivalent rudder offset ``d(t)`` (rad), or None."""
        if self.offset_deg == 0 and self.amplitude_deg == 0:
            return None
        c, a = self.offset_deg * DEG, self.amplitude_deg * DEG
        if a == 0:
            return c
        w = 2 * math.pi / (self.period_lu * lpp / u0)
        return lambda t: c + a * math.sin(w * t)

    def noise(self):
        """``(std_psi rad, std_r rad/s)`` or None."""
        if self.noise_deg is None:
            return None
        return (self.noise_deg[0] * DEG, self.noise_deg[1] * DEG)


def _course_change(deg: float) -> Scenario:
    return Scenario(f"course-change-{deg:g}", "course-change", 60.0, course_change_deg=float(deg))


#: The scenario suite, by name.
SCENARIOS = {s.name: s for s in (
    _course_change(10), _course_change(20), _course_change(45),
    Scenario("keeping-constant", "course-keeping", 80.0, offset_deg=5.0),
    Scenario("keeping-varying", "course-keeping", 80.0, offset_deg=3.0, amplitude_deg=3.0, period_lu=20.0),
    Scenario("keeping-noise", "course-keeping", 80.0, noise_deg=(0.5, 0.2), seed=0),
    Scenario("waypoints", "waypoints", 50.0,
             waypoints_l=((0.0, 0.0), (15.0, 0.0), (30.0, 10.0), (45.0, 10.0))),
)}


def get_scenario(name) -> Scenario:
    """A :class:`Scenario` from its name (``"course-change-20"``, ...) or the scenario itself.

    Any ``course-change-N`` (N in deg) is accepted besides the suite's 10, 20 and 45.
    """
    if isinstance(name, Scenario):
        return name
    if name in SCENARIOS:
        return SCENARIOS[name]
    if isinstance(name, str) and name.startswith("course-change-"):
        try:
            return _course_change(float(name[len("course-change-"):]))
        except ValueError:
            pass
    raise ValueError(f"unknown scenario {name!r}; expected one of {sorted(SCENARIOS)} "
                     "(or course-change-N with N in deg)")


def run_scenario(ship, design, scenario, *, lpp: float, u0: float, state0=None,
                 delay: int = 0) -> tuple[CosimResult, dict]:
    """Run a scenario with a ship adapter under a fresh :class:`HeadingAutopilot`.

    Parameters
    ----------
    ship : ship adapter (:mod:`shipid.autopilot.cosim`)
    design : AutopilotDesign
        Its step ``dt`` is the master's communication step.
    scenario : Scenario or str
    lpp, u0 : float
        The ship's length (m) and approach speed (m/s), the units of the scenario.
    state0 : sequence of 6 floats, optional
        Default straight running at ``u0`` on heading 0 at the origin.
    delay : {0, 1}
        See :func:`shipid.autopilot.cosim.run_closed_loop`.

    Returns
    -------
    (CosimResult, dict)
        The run and its :func:`heading_metrics`.
    """
    sc = get_scenario(scenario)
    if state0 is None:
        state0 = (u0, 0.0, 0.0, 0.0, 0.0, 0.0)
    result = run_closed_loop(ship, HeadingAutopilot(design), sc.reference(lpp), sc.duration(lpp, u0),
                             design.dt, state0=state0, disturbance=sc.disturbance(lpp, u0),
                             noise=sc.noise(), seed=sc.seed, delay=delay)
    result.extra["scenario"] = sc.name
    return result, heading_metrics(result, sc)


def settling_band_deg(course_change_deg: float) -> float:
    """The settling band of a course change (deg), see :data:`SETTLING_BAND`."""
    return max(SETTLING_BAND["fraction"] * abs(course_change_deg), SETTLING_BAND["floor_deg"])


def heading_metrics(result: CosimResult, scenario=None) -> dict:
    """The metrics of a run (see the module docstring), degrees and SI units.

    Parameters
    ----------
    result : CosimResult
    scenario : Scenario or str, optional
        A course change adds overshoot and settling time; waypoints add the cross-track error.

    Returns
    -------
    dict of float (None where a metric does not apply or is not reached)
    """
    sc = None if scenario is None else get_scenario(scenario)
    err = np.degrees(result.heading_error())
    order = np.degrees(result.delta)
    out = {
        "rms_heading_error_deg": float(np.sqrt(np.mean(err**2))),
        "max_heading_error_deg": float(np.max(np.abs(err))),
        "rms_rudder_deg": float(np.sqrt(np.mean(order**2))),
        "max_rudder_deg": float(np.max(np.abs(order))),
        "rudder_travel_deg": float(np.sum(np.abs(np.diff(order)))),
        "overshoot_deg": None,
        "settling_time_s": None,
        "settling_band_deg": None,
        "rms_cross_track_m": None,
        "max_cross_track_m": None,
    }
    if sc is not None and sc.kind == "course-change" and sc.course_change_deg != 0:
        change = sc.course_change_deg
        sign = math.copysign(1.0, change)
        beyond = sign * err  # heading past the new course, in the direction of the change
        out["overshoot_deg"] = float(max(0.0, np.max(beyond)))
        band = settling_band_deg(change)
        outside = np.flatnonzero(np.abs(err) > band)
        out["settling_band_deg"] = band
        if outside.size == 0:
            out["settling_time_s"] = 0.0
        elif outside[-1] < err.size - 1:
            # Linear interpolation of the last exit from the band.
            k = outside[-1]
            e0, e1 = abs(err[k]), abs(err[k + 1])
            frac = (e0 - band) / (e0 - e1) if e0 != e1 else 0.0
            out["settling_time_s"] = float(result.t[k] + frac * (result.t[k + 1] - result.t[k]))
    if "cross_track_m" in result.extra:
        e = np.asarray(result.extra["cross_track_m"])
        out["rms_cross_track_m"] = float(np.sqrt(np.mean(e**2)))
        out["max_cross_track_m"] = float(np.max(np.abs(e)))
    return out


# ------------------------------------------------------------------------------ design and comparison


def compare_ships(ships: dict, design, scenarios, *, lpp: float, u0: float, delay: int = 0) -> dict:
    """Run the same scenarios under the same autopilot design on several ships.

    Parameters
    ----------
    ships : dict
        ``{"fmu": adapter, "tank": adapter, ...}``.
    design : AutopilotDesign
    scenarios : sequence of Scenario or str
    lpp, u0 : float
        The units of the scenarios (m, m/s).

    Returns
    -------
    dict
        ``{"metrics": {ship: {scenario: metrics}}, "runs": {ship: {scenario: CosimResult}}}``.
    """
    metrics = {key: {} for key in ships}
    runs = {key: {} for key in ships}
    for name in scenarios:
        sc = get_scenario(name)
        for key, ship in ships.items():
            runs[key][sc.name], metrics[key][sc.name] = run_scenario(ship, design, sc, lpp=lpp, u0=u0,
                                                                     delay=delay)
    return {"metrics": metrics, "runs": runs}


def plot_runs(runs: dict, path, title: str = "") -> Path:
    """Heading, rudder and (for the waypoints) track of each ship's run, one scenario, to a PNG.

    Parameters
    ----------
    runs : dict
        ``{label: CosimResult}``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shipid.evaluation.plotting import save_png

    track = any("cross_track_m" in r.extra for r in runs.values())
    fig, axes = plt.subplots(3 if track else 2, 1, figsize=(7, 8 if track else 6))
    for label, r in runs.items():
        axes[0].plot(r.t, np.degrees(r.psi), label=label)
        axes[1].plot(r.t, np.degrees(r.delta), label=label)
        if track:
            axes[2].plot(r.y, r.x, label=label)
    first = next(iter(runs.values()))
    axes[0].plot(first.t, np.degrees(first.psi_ref), "k--", lw=0.8, label="reference")
    axes[0].set_ylabel("heading psi (deg)")
    axes[1].set_ylabel("rudder order (deg)")
    axes[1].set_xlabel("t (s)")
    if track:
        axes[2].set_xlabel("y east (m)")
        axes[2].set_ylabel("x north (m)")
        axes[2].set_aspect("equal", adjustable="datalim")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_png(fig, path)


def _tank_units(tank: str):
    from shipid.tank import get_ship

    p = get_ship(tank)
    return p, p.lpp, p.u0


def _check_same_ship(fmu, particulars) -> None:
    """Refuse an FMU of another ship or scale than the tank ship it is to be compared with (an
    FMU of another tool, without shipid's model JSON, cannot be checked and is taken as it is)."""
    from shipid.errors import ModelError

    info = fmu.model_info
    if not info:
        return
    ship, lpp = str(info.get("ship", "")), float(info.get("lpp_m", float("nan")))
    if ship.lower() != particulars.name.lower() or not abs(lpp / particulars.lpp - 1.0) < 1e-6:
        raise ModelError(f"{fmu.path.name}: a model of the {ship} at Lpp {lpp:g} m, but the tank ship "
                         f"is the {particulars.name} at Lpp {particulars.lpp:g} m; expected the same "
                         f"ship at the same scale (--tank {ship.lower() or '...'})")


def run_comparison(fmu_path, tank: str = "kcs", scenarios=("course-change-20",), *, step: float = 0.1,
                   rudder_limit_deg: float = RUDDER_LIMIT_DEG, out_dir=None, delay: int = 0) -> dict:
    """The identified FMU and the tank ship under one autopilot, over a list of scenarios.

    The autopilot is designed once, from a Nomoto fit of a 20/20 zigzag of the **identified
    FMU** (:func:`shipid.autopilot.adapter_maneuvers.design_from_ship`), with the tank ship's rudder rate and a rudder limit of
    ``rudder_limit_deg``; both ships start in straight running at the tank ship's ``u0``.

    Parameters
    ----------
    fmu_path : str or Path
        The ship FMU (``delta`` in; ``u v r psi x y`` out).
    tank : str
        The virtual tank's ship of the same hull (``"kcs"``, ``"kvlcc2"``).
    scenarios : sequence of str or Scenario
    step : float
        Communication step of the master, s.
    rudder_limit_deg : float
    out_dir : str or Path, optional
        Where to write one figure per scenario (``autopilot_<scenario>.png``).
    delay : {0, 1}
        See :func:`shipid.autopilot.cosim.run_closed_loop`.

    Returns
    -------
    dict
        ``{"fmu": {scenario: metrics}, "tank": {scenario: metrics}, "gains": {...},
        "margins": {...}, "step_s": float, "design_source": str, "figures": [paths],
        "bode_figure": path}`` in SI units and degrees; the figures, and the Bode plot of the
        loop with its margins, only with ``out_dir``.
    """

    p, lpp, u0 = _tank_units(tank)
    fmu = FMUShip(fmu_path)
    try:
        _check_same_ship(fmu, p)
        tank_ship = TankShip(tank)
        design, _ = design_from_ship(fmu, step=step, lpp=lpp, u0=u0, rudder_rate=p.rudder_rate,
                                     rudder_limit_deg=rudder_limit_deg)
        out = compare_ships({"fmu": fmu, "tank": tank_ship}, design, scenarios, lpp=lpp, u0=u0,
                            delay=delay)
    finally:
        fmu.close()
    figures, bode = [], None
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        bode = Path(out_dir) / "autopilot_bode.png"
        design.bode_plot(bode)
        for name in out["runs"]["fmu"]:
            runs = {f"identified FMU ({Path(fmu_path).name})": out["runs"]["fmu"][name],
                    f"tank ship ({p.name} MMG)": out["runs"]["tank"][name]}
            figures.append(str(plot_runs(runs, Path(out_dir) / f"autopilot_{name}.png",
                                         f"{p.name}: {name}, H = {step:g} s")))
    return {"fmu": out["metrics"]["fmu"], "tank": out["metrics"]["tank"], "gains": design.gains(),
            "margins": design.margins(), "step_s": float(step),
            "design_source": "Nomoto fit of a 20/20 zigzag of the identified FMU",
            "figures": figures, "bode_figure": None if bode is None else str(bode), "runs": out["runs"]}


def run_course_change_comparison(fmu_path, tank: str = "kcs", course_change_deg: float = 20.0,
                                 step: float = 0.1, out_dir=None) -> dict:
    """The course change of ``course_change_deg`` by the identified FMU and the tank ship.

    :func:`run_comparison` for one scenario, with its metrics unnested:
    ``{"fmu": {metrics}, "tank": {metrics}, "gains": {...}, "margins": {...}, "figure": path or
    None, ...}``.
    """
    name = f"course-change-{course_change_deg:g}"
    out = run_comparison(fmu_path, tank, [name], step=step, out_dir=out_dir)
    out["fmu"], out["tank"] = out["fmu"][name], out["tank"][name]
    out["figure"] = out["figures"][0] if out["figures"] else None
    out["runs"] = {k: v[name] for k, v in out["runs"].items()}
    return out


__all__ = ["LineOfSight", "RUDDER_LIMIT_DEG", "SCENARIOS", "SETTLING_BAND", "Scenario", "compare_ships",
           "get_scenario", "heading_metrics", "plot_runs", "run_comparison",
           "run_course_change_comparison", "run_scenario", "settling_band_deg"]
