"""Rudder programs: what the helmsman orders, and the steering gear that follows the order.

A program is an object with ``reset(t0, state)`` (called once, at the first execute) and
``command(t, state) -> float`` (the ordered rudder at time ``t``, rad, MMG sign: positive turns
the ship to starboard), where ``state = (u, v, r, psi, x, y)`` in SI units. Programs that close a
loop on the heading (the zigzag) keep their switching state between calls, so ``command`` is
called once per time step, in time order.

The ordered rudder goes through a :class:`RudderActuator` (rate and angle limits) to become the
rudder angle. A program whose order depends on time only says so with ``open_loop = True``; a
simulator may then sample its order at the end of each step, so that the rudder follows a
replayed series without a step of lag (the virtual tank does). Both the virtual tank and an identified ``ShipModel`` use these programs, so this
module depends on nothing else of shipid but the maneuver names (and the errors).

Examples
--------
>>> import math
>>> zz = Zigzag(math.radians(20), math.radians(20))          # starboard first
>>> zz.reset(0.0, (1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
>>> round(math.degrees(zz.command(0.0, (1.0, 0.0, 0.0, 0.0, 0.0, 0.0))), 6)
20.0
>>> round(math.degrees(zz.command(9.0, (1.0, 0.0, 0.0, math.radians(20.5), 0.0, 0.0))), 6)
-20.0
>>> zz.maneuver.name
'zigzag -20 -20'
"""
from __future__ import annotations

import math

import numpy as np

from shipid.conventions import MAX_RUDDER_RAD
from shipid.errors import ModelError
from shipid.records.maneuvers import Maneuver, rudder_beyond

__all__ = [
    "RudderActuator",
    "Zigzag",
    "Turning",
    "Replay",
    "PseudoRandom",
    "Constant",
    "program_from_maneuver",
    "steering_gear",
    "check_rudder_angle",
    "as_program",
]


def _check_angle(name: str, value: float, low: float = 0.0, high: float = MAX_RUDDER_RAD) -> float:
    value = float(value)
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(
            f"{name} must be an angle in [{low:g}, {high:.4g}] rad, got {value!r}"
            + (" (degrees given where radians are expected?)" if value > high else "")
        )
    return value


class RudderActuator:
    """Steering gear: follows the ordered rudder at a limited rate, within a largest angle.

    Parameters
    ----------
    rate_rad_s : float
        Largest rudder rate, rad/s (positive).
    limit_rad : float
        Largest rudder angle either side, rad (in (0, pi/2]).

    Examples
    --------
    >>> gear = RudderActuator(math.radians(2.32), math.radians(35))
    >>> round(math.degrees(gear.step(0.0, math.radians(35), 1.0)), 6)
    2.32
    """

    def __init__(self, rate_rad_s: float, limit_rad: float):
        rate = float(rate_rad_s)
        if not (rate > 0 and math.isfinite(rate)):
            raise ValueError(f"rate_rad_s must be a positive rudder rate in rad/s, got {rate_rad_s!r}")
        self.rate_rad_s = rate
        self.limit_rad = _check_angle("limit_rad", limit_rad)
        if self.limit_rad == 0:
            raise ValueError("limit_rad must be positive, got 0")

    def step(self, delta, command, dt: float):
        """The rudder angle after ``dt`` seconds from ``delta``, moving toward ``command`` (rad).

        This is the only rate limiter of shipid (the virtual tank, every simulation of
        :mod:`shipid.model.stepping` and the co-simulations call it). ``delta`` and ``command``
        may be arrays (one rudder per row of a batch): the same comparisons, element by element.
        """
        if np.ndim(delta) or np.ndim(command):
            target = np.minimum(np.maximum(command, -self.limit_rad), self.limit_rad)
            reach = self.rate_rad_s * dt
            up, down = delta + reach, delta - reach
            return np.where(target > up, up, np.where(target < down, down, target))
        target = min(max(command, -self.limit_rad), self.limit_rad)
        reach = self.rate_rad_s * dt
        if target > delta + reach:
            return delta + reach
        if target < delta - reach:
            return delta - reach
        return target

    def __repr__(self) -> str:
        return f"RudderActuator(rate_rad_s={self.rate_rad_s!r}, limit_rad={self.limit_rad!r})"


class Zigzag:
    """Zigzag delta0/psi_sw, closed loop on the heading (IMO MSC.137(76)).

    At ``reset`` the rudder is ordered to ``delta0`` toward the first side; each time the heading
    change from the initial heading reaches ``psi_sw`` on the side the ship is turning to, the
    rudder is ordered to the other side.

    Parameters
    ----------
    delta0_rad : float
        Rudder amplitude, rad (positive).
    psi_sw_rad : float
        Heading change that triggers each execute, rad (positive).
    starboard_first : bool
        True: the first order is to starboard (MMG positive), as in SIMMAN's "zigzag -20 -20".

    Attributes
    ----------
    executes : list of (t, command)
        Time and ordered rudder of every execute so far, the first at ``t0``.
    """

    open_loop = False

    def __init__(self, delta0_rad: float, psi_sw_rad: float, starboard_first: bool = True):
        self.delta0_rad = _check_angle("delta0_rad", delta0_rad)
        self.psi_sw_rad = _check_angle("psi_sw_rad", psi_sw_rad, high=math.pi)
        if self.delta0_rad == 0 or self.psi_sw_rad == 0:
            raise ValueError(
                f"a zigzag needs a positive rudder and switching heading, got delta0_rad="
                f"{delta0_rad!r}, psi_sw_rad={psi_sw_rad!r}"
            )
        self.starboard_first = bool(starboard_first)
        self._psi0 = None
        self._side = 0.0
        self.executes = []

    @property
    def maneuver(self) -> Maneuver:
        """The SIMMAN name: negative angles when the first rudder goes to starboard."""
        sign = -1.0 if self.starboard_first else 1.0
        return Maneuver("zigzag", sign * round(math.degrees(self.delta0_rad), 6),
                        sign * round(math.degrees(self.psi_sw_rad), 6))

    def reset(self, t0: float, state) -> None:
        """Take the initial heading and order the first rudder."""
        self._psi0 = float(state[3])
        self._side = 1.0 if self.starboard_first else -1.0
        self.executes = [(float(t0), self._side * self.delta0_rad)]

    def command(self, t: float, state) -> float:
        """The ordered rudder; switches side when the heading change reaches +-psi_sw."""
        if self._psi0 is None:
            raise RuntimeError("Zigzag.command called before reset(t0, state)")
        change = float(state[3]) - self._psi0
        if self._side * change >= self.psi_sw_rad:
            self._side = -self._side
            self.executes.append((float(t), self._side * self.delta0_rad))
        return self._side * self.delta0_rad

    def __repr__(self) -> str:
        return (f"Zigzag(delta0_rad={self.delta0_rad!r}, psi_sw_rad={self.psi_sw_rad!r}, "
                f"starboard_first={self.starboard_first!r})")


class Turning:
    """Turning circle: a constant rudder from ``t0``, optionally back to midships (pull-out).

    Parameters
    ----------
    delta_rad : float
        Ordered rudder, rad, MMG sign (positive: turn to starboard).
    pull_out_after_s : float, optional
        Seconds after ``t0`` at which the rudder is ordered back to zero.
    """

    open_loop = True

    def __init__(self, delta_rad: float, pull_out_after_s: float | None = None):
        self.delta_rad = _check_angle("delta_rad", delta_rad, low=-MAX_RUDDER_RAD)
        if pull_out_after_s is not None and not (pull_out_after_s >= 0 and math.isfinite(pull_out_after_s)):
            raise ValueError(f"pull_out_after_s must be a non-negative time in s or None, got {pull_out_after_s!r}")
        self.pull_out_after_s = pull_out_after_s
        self._t0 = None

    @property
    def maneuver(self) -> Maneuver:
        """The SIMMAN name, e.g. ``turning -35`` for 35 deg to starboard."""
        return Maneuver("turning", -round(math.degrees(self.delta_rad), 6))

    def reset(self, t0: float, state) -> None:
        """Remember the execute time."""
        self._t0 = float(t0)

    def command(self, t: float, state) -> float:
        """``delta_rad``, or 0 after the pull-out."""
        if self._t0 is None:
            raise RuntimeError("Turning.command called before reset(t0, state)")
        if self.pull_out_after_s is not None and t - self._t0 >= self.pull_out_after_s:
            return 0.0
        return self.delta_rad

    def __repr__(self) -> str:
        return f"Turning(delta_rad={self.delta_rad!r}, pull_out_after_s={self.pull_out_after_s!r})"


class Constant:
    """A constant ordered rudder (0 by default: a straight run)."""

    open_loop = True

    def __init__(self, delta_rad: float = 0.0):
        self.delta_rad = _check_angle("delta_rad", delta_rad, low=-MAX_RUDDER_RAD)

    @property
    def maneuver(self) -> Maneuver:
        """``straight`` for zero rudder, else a turning circle."""
        if self.delta_rad == 0:
            return Maneuver("straight")
        return Maneuver("turning", -round(math.degrees(self.delta_rad), 6))

    def reset(self, t0: float, state) -> None:
        """Nothing to remember."""

    def command(self, t: float, state) -> float:
        """``delta_rad``."""
        return self.delta_rad

    def __repr__(self) -> str:
        return f"Constant(delta_rad={self.delta_rad!r})"


class Replay:
    """Replays a rudder time series (e.g. a record's ``delta``), linearly interpolated.

    Times are relative to the series' own clock: at ``reset(t0, ...)`` the program maps ``t0``
    to ``t[0]``. Before the first sample and after the last, the end values hold.

    Parameters
    ----------
    t : array of float
        Strictly increasing times, s.
    delta : array of float
        Rudder angles, rad, MMG sign.
    """

    open_loop = True

    def __init__(self, t, delta):
        t = np.asarray(t, dtype=float)
        delta = np.asarray(delta, dtype=float)
        if t.ndim != 1 or t.shape != delta.shape or t.size < 2:
            raise ValueError(
                f"t and delta must be 1-D of equal length >= 2, got shapes {t.shape} and {delta.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(delta))):
            raise ValueError("t and delta must be finite (NaN or infinity found)")
        if np.any(np.diff(t) <= 0):
            i = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise ValueError(f"t must be strictly increasing; t[{i}] = {t[i]:g}, t[{i + 1}] = {t[i + 1]:g}")
        if np.max(np.abs(delta)) > MAX_RUDDER_RAD:
            raise ValueError(
                f"delta reaches {np.max(np.abs(delta)):.3g} rad; expected radians within +-pi/2 "
                "(were degrees given?)"
            )
        self.t = t
        self.delta = delta
        self._offset = None
        self._tl = t.tolist()
        self._dl = delta.tolist()
        self._i = 0

    @classmethod
    def from_record(cls, record) -> "Replay":
        """The rudder of a :class:`~shipid.records.record.Record`."""
        return cls(record.t, record.delta)

    @property
    def maneuver(self) -> Maneuver:
        """``replay``."""
        return Maneuver("replay")

    def reset(self, t0: float, state) -> None:
        """Map ``t0`` to the first sample of the series."""
        self._offset = self.t[0] - float(t0)
        self._i = 0

    def command(self, t: float, state) -> float:
        """The series' rudder at ``t`` (linear interpolation, end values held)."""
        if self._offset is None:
            raise RuntimeError("Replay.command called before reset(t0, state)")
        tau = t + self._offset
        tl, dl = self._tl, self._dl
        if tau <= tl[0]:
            return dl[0]
        if tau >= tl[-1]:
            return dl[-1]
        i = self._i
        if tl[i] > tau:  # time went back: search from the start
            i = 0
        while tl[i + 1] < tau:
            i += 1
        self._i = i
        w = (tau - tl[i]) / (tl[i + 1] - tl[i])
        return dl[i] + w * (dl[i + 1] - dl[i])

    def __repr__(self) -> str:
        return f"Replay(<{self.t.size} samples over {self.t[-1] - self.t[0]:g} s>)"


class PseudoRandom:
    """Piecewise-constant random rudder orders for rich excitation, reproducible by seed.

    Each order is drawn uniformly in ``[-amplitude, amplitude]`` and held for a time drawn
    uniformly in ``[min_hold_s, max_hold_s]``. The sequence depends only on the seed, not on how
    often ``command`` is called.

    Parameters
    ----------
    amplitude_rad : float
        Largest order, rad.
    min_hold_s, max_hold_s : float
        Range of the hold times, s (0 < min <= max).
    seed : int
        Seed of the generator (``numpy.random.default_rng``).
    """

    open_loop = True

    def __init__(self, amplitude_rad: float, min_hold_s: float, max_hold_s: float, seed: int = 0):
        self.amplitude_rad = _check_angle("amplitude_rad", amplitude_rad)
        if not (0 < min_hold_s <= max_hold_s and math.isfinite(max_hold_s)):
            raise ValueError(
                f"hold times must satisfy 0 < min_hold_s <= max_hold_s, got {min_hold_s!r}, {max_hold_s!r}"
            )
        self.min_hold_s = float(min_hold_s)
        self.max_hold_s = float(max_hold_s)
        self.seed = seed
        self._t0 = None

    @property
    def maneuver(self) -> Maneuver:
        """``prbs``."""
        return Maneuver("prbs")

    def reset(self, t0: float, state) -> None:
        """Start a new sequence (the same for the same seed) at ``t0``."""
        self._t0 = float(t0)
        self._rng = np.random.default_rng(self.seed)
        self._ends = []
        self._levels = []
        self._end = 0.0
        self._k = 0

    def _extend(self, until: float) -> None:
        while self._end <= until:
            self._levels.append(float(self._rng.uniform(-self.amplitude_rad, self.amplitude_rad)))
            self._end += float(self._rng.uniform(self.min_hold_s, self.max_hold_s))
            self._ends.append(self._end)

    def command(self, t: float, state) -> float:
        """The order held at ``t``."""
        if self._t0 is None:
            raise RuntimeError("PseudoRandom.command called before reset(t0, state)")
        tau = t - self._t0
        if tau >= self._end:
            self._extend(tau)
        k = self._k
        if k > 0 and self._ends[k - 1] > tau:
            k = 0
        while self._ends[k] <= tau:
            k += 1
        self._k = k
        return self._levels[k]

    def __repr__(self) -> str:
        return (f"PseudoRandom(amplitude_rad={self.amplitude_rad!r}, min_hold_s={self.min_hold_s!r}, "
                f"max_hold_s={self.max_hold_s!r}, seed={self.seed!r})")


#: Largest rudder angle and zigzag switching heading of a maneuver name, deg.
MAX_RUDDER_DEG, MAX_SWITCH_DEG = 90.0, 180.0


def _check_degrees(m: Maneuver) -> None:
    """Refuse a zigzag or turning circle whose angles (degrees, as the name gives them) no rudder
    or zigzag can have, before they are converted to radians."""
    if m.kind not in ("zigzag", "turning"):
        return
    if not (math.isfinite(m.delta0_deg) and abs(m.delta0_deg) <= MAX_RUDDER_DEG):
        raise ValueError(f"{m.name!r}: rudder angle {abs(m.delta0_deg):g} deg; expected at most "
                         f"{MAX_RUDDER_DEG:g} deg (35 deg is the usual limit)")
    if m.kind == "zigzag" and not (math.isfinite(m.psi_sw_deg) and abs(m.psi_sw_deg) <= MAX_SWITCH_DEG):
        raise ValueError(f"{m.name!r}: switching heading {abs(m.psi_sw_deg):g} deg; expected at "
                         f"most {MAX_SWITCH_DEG:g} deg")


def program_from_maneuver(maneuver, pull_out_after_s: float | None = None):
    """The rudder program of a SIMMAN-named maneuver.

    Parameters
    ----------
    maneuver : Maneuver or str
        ``"zigzag -20 -20"`` (first rudder 20 deg to starboard, switch at 20 deg),
        ``"zigzag 10 10"`` (port first), ``"turning -35"`` (35 deg to starboard),
        ``"straight"`` (zero rudder).
    pull_out_after_s : float, optional
        For a turning circle, the time of the pull-out.

    Returns
    -------
    Zigzag, Turning or Constant

    Raises
    ------
    ValueError
        For a maneuver kind that has no program of its own (``replay``, ``prbs``, ``other``:
        build :class:`Replay` or :class:`PseudoRandom` directly), mismatched zigzag signs, or a
        rudder beyond :data:`MAX_RUDDER_DEG` or switching heading beyond :data:`MAX_SWITCH_DEG`
        (degrees, as the name gives them).
    """
    m = maneuver if isinstance(maneuver, Maneuver) else Maneuver.parse(maneuver)
    _check_degrees(m)
    if m.kind == "zigzag":
        if m.delta0_deg * m.psi_sw_deg < 0:
            raise ValueError(
                f"zigzag angles must share their sign (SIMMAN names: 'zigzag -20 -20'), got {m.name!r}"
            )
        if m.delta0_deg == 0:
            raise ValueError(f"zigzag rudder must not be 0, got {m.name!r}")
        return Zigzag(math.radians(abs(m.delta0_deg)), math.radians(abs(m.psi_sw_deg)),
                      starboard_first=m.starboard_first)
    if m.kind == "turning":
        return Turning(math.radians(m.first_rudder_mmg_deg), pull_out_after_s=pull_out_after_s)
    if m.kind == "straight":
        return Constant(0.0)
    raise ValueError(
        f"no rudder program for maneuver kind {m.kind!r}; expected 'zigzag', 'turning' or "
        "'straight' (use Replay or PseudoRandom for replay/prbs)"
    )


# ------------------------------------------------------------------------------ steering of a model
def steering_gear(provenance, rate=None, limit=None) -> tuple[float, float]:
    """Rudder rate (rad/s) and limit (rad) of a model's closed-loop simulation: as given, else the
    training records' (``provenance["rudder"]`` of a model JSON); a stored limit is raised to
    35 deg, so that a model trained on 20 deg zigzags still turns at 35 deg. A given limit is used
    as it is. A ModelError for a rate that is not positive (or none given or stored) and a
    limit outside (0, pi/2]."""
    info = provenance.get("rudder", {}) if isinstance(provenance, dict) else {}
    if rate is None:
        rate = info.get("rate_rad_s")
        if rate is None or not rate > 0:
            raise ModelError("rudder_rate: this model stores no rudder rate (provenance['rudder']); "
                             "pass rudder_rate in rad/s")
    elif not (math.isfinite(rate) and rate > 0):
        raise ModelError(f"rudder_rate {rate!r}; expected a positive rudder rate in rad/s")
    if limit is None:
        limit = max(float(info.get("limit_rad", math.radians(35.0))), math.radians(35.0))
    elif not (math.isfinite(limit) and 0 < limit <= MAX_RUDDER_RAD):
        raise ModelError(f"rudder_limit {limit!r}; expected a rudder limit in rad, in (0, pi/2] "
                         "(35 deg = 0.611)")
    return float(rate), float(limit)


def check_rudder_angle(name: str, limit: float) -> None:
    """Refuse a zigzag or turn whose rudder angle is beyond the actuator's ``limit`` (rad): it
    would be sailed at the limit under the name of a maneuver that was not ("turning 50")."""
    beyond = rudder_beyond(name, limit)
    if beyond is not None:
        raise ModelError(f"maneuver {beyond.name!r} orders {abs(beyond.delta0_deg):g} deg of rudder; expected "
                         f"at most the rudder limit of {math.degrees(limit):g} deg (pass rudder_limit in rad "
                         "for a steering gear that turns further)")


def as_program(rudder):
    """A rudder program and its maneuver name from a program object or a maneuver name (a
    ModelError for anything else, listing what a simulation accepts)."""
    if hasattr(rudder, "command") and hasattr(rudder, "reset"):
        name = getattr(rudder, "maneuver", None)
        name = getattr(name, "name", name) or type(rudder).__name__.lower()
        return rudder, str(name)
    if isinstance(rudder, (str, Maneuver)):
        maneuver = Maneuver.parse(rudder) if isinstance(rudder, str) else rudder
        return program_from_maneuver(maneuver), maneuver.name
    raise ModelError(f"rudder: a {type(rudder).__name__}; expected a rudder program, a maneuver name, "
                     "a Record or a (t, delta) pair")
