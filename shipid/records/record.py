"""The maneuver record: the one currency of shipid.

A :class:`Record` holds the time series of one maneuver in SI units and radians, in the MMG sign
convention (positive rudder turns the ship to starboard, heading ``psi`` clockwise from north,
``x`` north, ``y`` east, ``r = dpsi/dt``), with the metadata that says what ship, at what scale,
from what source, and in what sign convention the source was written.

Loaders and the virtual tank produce Records; metrics, pre-processing and identification consume
them. Nothing downstream knows which file format a Record came from.

CSV format (``Record.to_csv`` / ``Record.from_csv``)::

    # shipid-record 1
    # ship: "KVLCC2"
    # lpp_m: 7.0
    # scale: 45.714
    # ...               (one JSON value per metadata key)
    t[s],u[m/s],v[m/s],r[rad/s],psi[rad],x[m],y[m],delta[rad],n[1/s]
    0.0,1.179,...

Numbers are written with 17 significant digits so that a round trip is exact.
"""
from __future__ import annotations

import json
import math
import reprlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from shipid.conventions import MAX_RUDDER_RAD, STATE
from shipid.errors import RecordError
from shipid_common.files import atomic_write
from shipid.records.maneuvers import Maneuver
from shipid.records.scaling import FroudeScaling, G

__all__ = ["CHANNELS", "check_yaw_rate_units", "CSV_MAGIC", "csv_version", "heading_to_yaw_ratio",
           "MAX_NONDIMENSIONAL_YAW_RATE", "MAX_STEP_RATIO", "MAX_YAW_RATE_RAD",
           "MIN_JUDGED_TURN_RAD", "Record", "RecordMeta", "STATE", "SURGE_LIMITS"]

#: Channels of a record with their SI units, in file order.
CHANNELS = {
    "t": "s",
    "u": "m/s",
    "v": "m/s",
    "r": "rad/s",
    "psi": "rad",
    "x": "m",
    "y": "m",
    "delta": "rad",
    "n": "1/s",
}
CSV_MAGIC = "# shipid-record 1"
#: The first line of a shipid record CSV of any version: ``# shipid-record <version>``.
_CSV_PREFIX, _, _CSV_VERSION = CSV_MAGIC.rpartition(" ")

#: Cuts a record's name in its repr (a file path, a tank label) to 60 characters.
_SHORT = reprlib.Repr()
_SHORT.maxstring = 60

#: Yaw rates beyond this (rad/s) are taken for deg/s put where rad/s was expected (no ship
#: or model turns at 2 rad/s; a simulation reaching it has diverged).
MAX_YAW_RATE_RAD = 2.0
#: A nondimensional yaw rate ``r' = |r| Lpp / U`` beyond this, with U the record's top speed, is
#: taken for deg/s put where rad/s was expected (:func:`check_yaw_rate_units`). A steady turn has
#: r' = 2 Lpp / D and ships turn no tighter than D = 1.5 Lpp or so: r' up to 1.3 (the SIMMAN 2008
#: files reach 0.5); the same turns in deg/s give 20-80.
MAX_NONDIMENSIONAL_YAW_RATE = 5.0
#: Records whose top Froude number U / sqrt(g Lpp) is below this are not judged by
#: :func:`check_yaw_rate_units`: a ship turned by tugs or thrusters at a crawl, or a vehicle
#: pivoting, can pass r' = 5 in rad/s. Maneuvering tests sail at 0.1-0.3 (the SIMMAN 2008
#: KVLCC2 at 0.142).
_MIN_JUDGED_FROUDE = 0.05
#: A simulated surge speed outside these multiples of the model's reference speed (the largest of
#: its training envelope's u, its u0 and the start's u) means the simulation diverged: shipid
#: models hold the propeller revolutions constant, so none goes astern (a little below 0 is
#: allowed for a start near rest) and none runs at twice its fastest record.
SURGE_LIMITS = (-0.1, 2.0)
#: The heading is judged against the integral of the yaw rate only where that integral reaches
#: this turn somewhere in the record (rad, 2.9 deg): less than any maneuver metrics are taken of
#: (a 5/5 zigzag turns 5 deg or more; the SIMMAN 2008 files turn 18-775 deg), and enough that
#: heading noise cannot fake the ratio (sensor noise of 6e-5 rad in the HSVA files, 1.7e-3 rad in
#: the tank's default, is 0.1-3 % of it). Straight runs, short windows and records whose r is
#: zero are not judged.
MIN_JUDGED_TURN_RAD = 0.05
#: Ratios of the heading's change to the integral of r within this factor of 180/pi are taken for
#: a heading in degrees (a yaw rate read 10 % off still gives 52-63); ratios within this factor
#: of 1 are a heading in radians.
_RATIO_FACTOR = 2.0
#: A time step longer than this many times the record's median step is a gap (samples lost, two
#: runs joined), and the record is refused: a replay would hold the rudder over the gap and
#: integrate blind through it (a 0.1 s record with a 1e5 s gap gave a 3,124 deg overshoot after
#: 1e6 steps). The SIMMAN 2008 files' largest step is 1.0000000000003 times their median; a
#: logger that drops a sample or two gives 2-3.
MAX_STEP_RATIO = 10.0


def csv_version(line: str) -> str | None:
    """The version a shipid record CSV's first line names (``"1"`` of ``# shipid-record 1``), or
    None for a line that is no shipid record CSV's; :meth:`Record.from_csv` reads
    :data:`CSV_MAGIC`'s."""
    line = line.strip()
    return line[len(_CSV_PREFIX) + 1:] if line.startswith(_CSV_PREFIX + " ") else None


def check_yaw_rate_units(record: "Record") -> None:
    """Refuse a measured record whose yaw rate looks like deg/s by its nondimensional size.

    ``Record`` itself catches a yaw rate in deg/s beyond 2 (model scale) and a heading in degrees
    against r in rad/s; a full-scale record with both psi and r in degrees passes both. Its
    ``r' = max|r| Lpp / U`` (U the record's top speed) is then 20-80 where a ship's turn gives
    at most about 1.3. Records slower than Froude number 0.05 throughout are not judged (a turn
    on thrusters can be tight there). Judged where measured records enter the training pipeline
    (:func:`shipid.training.preprocess.prepare`), not on every Record: a simulation's record is judged by
    the model's own divergence check.
    """
    top_speed = float(np.max(record.speed))
    if not top_speed > _MIN_JUDGED_FROUDE * math.sqrt(G * record.meta.lpp):
        return
    r_max = float(np.max(np.abs(record.r)))
    r_nd = r_max * record.meta.lpp / top_speed
    if r_nd > MAX_NONDIMENSIONAL_YAW_RATE:
        raise RecordError(
            f"{record.label}: channel 'r' reaches {r_max:.3g} rad/s, "
            f"a nondimensional yaw rate r Lpp/U of {r_nd:.3g} at the record's top speed "
            f"{top_speed:.3g} m/s (Lpp {record.meta.lpp:g} m); expected r in rad/s, r Lpp/U within "
            f"{MAX_NONDIMENSIONAL_YAW_RATE:g} (a ship's tightest turn gives about 1.3); were r and psi "
            "given in degrees (numpy.radians converts), or the wrong Lpp?")


def heading_to_yaw_ratio(t: np.ndarray, r: np.ndarray, psi: np.ndarray) -> tuple[float | None, float]:
    """The ratio of the heading's change to the integral of the yaw rate, when it means degrees.

    ``k`` is the least-squares ratio of ``psi(t) - psi(t0)`` to the trapezoidal integral of
    ``r dt`` from ``t0``, over the whole record: 1 for a heading in rad and a yaw rate in rad/s
    (the SIMMAN 2008 files give 0.98-1.05, the virtual tank 0.998-1.0004 with its default noise),
    180/pi = 57.3 for a heading in degrees. A least-squares ratio over every sample, rather than
    the change from the first to the last, also judges a zigzag that ends on its initial heading.
    It is taken for the heading as given and, if it jumps by more than pi between samples, once
    unwrapped (a heading in rad wrapped to +-pi; a heading in degrees changing by more than
    pi deg a sample), and if it jumps by more than 180, unwrapped with a period of 360 (a heading
    in degrees wrapped to +-180 or [0, 360)).

    Parameters
    ----------
    t : array, s
    r : array, rad/s
    psi : array, rad

    Returns
    -------
    ratio : float or None
        ``k`` when the heading looks like degrees: the integral of ``r`` reaches
        :data:`MIN_JUDGED_TURN_RAD`, some ``k`` lies within a factor 2 of 180/pi and none within a
        factor 2 of 1; else None.
    turned : float
        The largest magnitude of the integral of ``r``, rad.
    """
    turn = np.empty(t.size)
    turn[0] = 0.0
    np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(t), out=turn[1:])
    turned = float(np.max(np.abs(turn)))
    if not turned >= MIN_JUDGED_TURN_RAD:
        return None, turned
    headings = [psi]
    jump = np.max(np.abs(np.diff(psi)))
    if jump > math.pi:
        headings.append(np.unwrap(psi))
    if jump > 180.0:  # a heading in degrees wrapped to 360 deg (found by a review)
        headings.append(np.unwrap(psi, period=360.0))
    norm = float(turn @ turn)
    ratios = [float(turn @ (h - h[0])) / norm for h in headings]
    degrees = 180.0 / math.pi
    if any(1 / _RATIO_FACTOR <= k <= _RATIO_FACTOR for k in ratios):
        return None, turned
    for k in ratios:
        if degrees / _RATIO_FACTOR <= k <= degrees * _RATIO_FACTOR:
            return k, turned
    return None, turned


@dataclass(frozen=True)
class RecordMeta:
    """What a record is about.

    Attributes
    ----------
    ship : str
        Ship name, e.g. ``"KVLCC2"`` or ``"KCS"``; records of one model must share it.
    lpp : float
        Length between perpendiculars at the record's scale, m.
    scale : float
        Scale ratio lambda of the record (1.0 at full scale, 45.714 for the HSVA KVLCC2 model).
    source : str
        Where the record came from (file name, ``"virtual tank"``, ...).
    maneuver : str
        SIMMAN-style maneuver name, e.g. ``"zigzag -20 -20"`` or ``"turning -35"``.
    rudder_convention : str
        Sign convention of the *source*: ``"mmg"`` (positive to starboard) or ``"simman"``
        (positive to port). The channels of the record are always MMG.
    extra : dict
        Any other facts (test facility, noise seed, ...), JSON-serialisable.
    """

    ship: str
    lpp: float
    scale: float = 1.0
    source: str = ""
    maneuver: str = "other"
    rudder_convention: str = "mmg"
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.rudder_convention not in ("mmg", "simman"):
            raise RecordError(
                f"rudder_convention must be 'mmg' or 'simman', got {self.rudder_convention!r}"
            )
        if not (self.lpp > 0 and math.isfinite(self.lpp)):
            raise RecordError(f"lpp must be a positive length in m, got {self.lpp!r}")
        if not (self.scale > 0 and math.isfinite(self.scale)):
            raise RecordError(f"scale must be a positive ratio (1 = full scale), got {self.scale!r}")

    @property
    def parsed_maneuver(self) -> Maneuver:
        """The maneuver name as a :class:`~shipid.records.maneuvers.Maneuver`."""
        return Maneuver.parse(self.maneuver)


@dataclass(frozen=True, eq=False)
class Record:
    """One maneuver: time series in SI units and radians, MMG sign convention.

    Parameters
    ----------
    t : array, s
    u, v : arrays, m/s (surge and sway speed in the body frame)
    r : array, rad/s (yaw rate, positive turning to starboard)
    psi : array, rad (heading, clockwise from north, unwrapped)
    x, y : arrays, m (earth-fixed position, x north, y east)
    delta : array, rad (rudder angle, positive turns to starboard)
    n : array, 1/s (propeller revolutions per second)
    meta : RecordMeta
    name : str, optional
        Label used in error messages (usually the file it came from).

    Raises
    ------
    RecordError
        If channels differ in length, hold NaN or infinity, time is not strictly increasing or
        has a gap (a step beyond :data:`MAX_STEP_RATIO` times the median step), or angles look
        like degrees: ``delta`` beyond pi/2, ``r`` beyond
        :data:`MAX_YAW_RATE_RAD`, or ``psi`` changing 180/pi times the integral of ``r``
        (:func:`heading_to_yaw_ratio`).

    Notes
    -----
    The heading is checked against the yaw rate here, where every record is made (the SIMMAN
    and table readers, the virtual tank, ``from_csv``, simulations of a model, a Record built by
    hand), rather than in the consumers that would suffer (the metrics, which read overshoots
    off ``psi`` in degrees; refinement and tuning, which score trajectories of ``psi``, ``x``,
    ``y``): a check in each consumer would miss the others, and a record converted by
    ``shipid convert`` would be written out wrong first. The check is specific to that mistake,
    so that synthetic records whose ``psi`` and ``r`` are unrelated (or ``r`` zero) stay valid:
    it judges only a record whose integral of ``r`` turns at least
    :data:`MIN_JUDGED_TURN_RAD`, and refuses only a heading that follows 180/pi times that
    integral and not the integral itself.
    """

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    psi: np.ndarray
    x: np.ndarray
    y: np.ndarray
    delta: np.ndarray
    n: np.ndarray
    meta: RecordMeta
    name: str = ""

    def __post_init__(self):
        label = self.label
        length = None
        for channel in CHANNELS:
            value = np.array(getattr(self, channel), dtype=float)
            if value.ndim == 0:
                value = np.full(1 if length is None else length, float(value))
            if value.ndim != 1:
                raise RecordError(f"{label}: channel {channel!r} must be 1-D, got shape {value.shape}")
            if length is None:
                length = value.size
            elif value.size != length:
                raise RecordError(
                    f"{label}: channel {channel!r} has {value.size} samples, expected {length} like 't'"
                )
            bad = np.flatnonzero(~np.isfinite(value))
            if bad.size:
                raise RecordError(
                    f"{label}: channel {channel!r} holds NaN or infinity at sample {bad[0]} "
                    f"({bad.size} in all); expected finite numbers"
                )
            value.setflags(write=False)
            object.__setattr__(self, channel, value)
        if length < 2:
            raise RecordError(f"{label}: a record needs at least 2 samples, got {length}")
        steps = np.diff(self.t)
        if np.any(steps <= 0):
            i = int(np.flatnonzero(steps <= 0)[0])
            raise RecordError(
                f"{label}: time is not strictly increasing at sample {i + 1} "
                f"(t = {self.t[i]:g} s then {self.t[i + 1]:g} s)"
            )
        median = float(np.median(steps))
        if steps.max() > MAX_STEP_RATIO * median:
            i = int(np.argmax(steps))
            raise RecordError(
                f"{label}: time jumps from {self.t[i]:g} s to {self.t[i + 1]:g} s after sample {i}, "
                f"a step {steps[i] / median:.3g} times the median step {median:g} s; expected steps "
                f"of at most {MAX_STEP_RATIO:g} times the median (a gap in the record: split it "
                "into one record per part)"
            )
        if np.max(np.abs(self.delta)) > MAX_RUDDER_RAD:
            raise RecordError(
                f"{label}: channel 'delta' reaches {np.max(np.abs(self.delta)):.3g} rad; expected "
                "radians within +-pi/2 (were degrees given?)"
            )
        if np.max(np.abs(self.r)) > MAX_YAW_RATE_RAD:
            raise RecordError(
                f"{label}: channel 'r' reaches {np.max(np.abs(self.r)):.3g} rad/s; expected rad/s "
                "(were deg/s given?)"
            )
        ratio, turned = heading_to_yaw_ratio(self.t, self.r, self.psi)
        if ratio is not None:
            raise RecordError(
                f"{label}: channel 'psi' changes {ratio:.3g} times the integral of 'r' (which "
                f"reaches {turned:.3g} rad); expected psi in rad, changing like the integral of "
                f"r in rad/s (a ratio near 1); psi looks like degrees (180/pi = {180 / math.pi:.1f}; "
                "numpy.radians converts)"
            )

    # ------------------------------------------------------------------ basic facts
    def __repr__(self) -> str:
        """One line (the dataclass repr printed every sample): maneuver, ship and scale, samples
        and time span, and the name; long texts are cut (:mod:`reprlib`)."""
        scale = "full scale" if self.meta.scale == 1 else f"1:{self.meta.scale:g}"
        name = f", name={_SHORT.repr(self.name)}" if self.name else ""
        return (f"Record({reprlib.repr(self.meta.maneuver)}, {reprlib.repr(self.meta.ship)} {scale}, "
                f"{len(self)} samples over {self.t[-1] - self.t[0]:.4g} s{name})")

    def __len__(self) -> int:
        return self.t.size

    @property
    def label(self) -> str:
        """A short name for messages: the record's name, else its source."""
        return self.name or self.meta.source or "record"

    @property
    def dt(self) -> float:
        """Median time step, s."""
        return float(np.median(np.diff(self.t)))

    @property
    def speed(self) -> np.ndarray:
        """Total speed sqrt(u^2 + v^2), m/s."""
        return np.hypot(self.u, self.v)

    @property
    def maneuver(self) -> Maneuver:
        """The record's maneuver."""
        return self.meta.parsed_maneuver

    def channels(self) -> dict[str, np.ndarray]:
        """All channels by name, in file order."""
        return {c: getattr(self, c) for c in CHANNELS}

    def state(self) -> np.ndarray:
        """The state matrix ``(n_samples, 6)`` of u, v, r, psi, x, y."""
        return np.column_stack([getattr(self, c) for c in STATE])

    def equals(self, other: "Record") -> bool:
        """Exact equality of every channel and of the metadata."""
        return self.meta == other.meta and all(
            np.array_equal(getattr(self, c), getattr(other, c)) for c in CHANNELS
        )

    # ------------------------------------------------------------------ selections
    def with_channels(self, **channels) -> "Record":
        """A copy with some channels (or ``meta``/``name``) replaced."""
        return replace(self, **channels)

    def window(self, t0: float | None = None, t1: float | None = None) -> "Record":
        """The samples with ``t0 <= t <= t1`` (either bound may be None)."""
        keep = np.ones(len(self), bool)
        if t0 is not None:
            keep &= self.t >= t0
        if t1 is not None:
            keep &= self.t <= t1
        return self._take(keep)

    def every(self, k: int) -> "Record":
        """Every k-th sample, starting with the first."""
        if int(k) != k or k < 1:
            raise RecordError(f"k must be a positive integer, got {k!r}")
        return self._take(slice(None, None, int(k)))

    def _take(self, index) -> "Record":
        values = {c: getattr(self, c)[index] for c in CHANNELS}
        if values["t"].size < 2:
            raise RecordError(f"{self.label}: selection keeps {values['t'].size} samples; expected at least 2")
        return replace(self, **values)

    # ------------------------------------------------------------------ scaling
    def froude_scaled(self, scale: float) -> "Record":
        """The same maneuver at another scale ratio, by Froude similarity.

        Lengths scale with lambda, time and speeds with sqrt(lambda), yaw rate and propeller
        revolutions with 1/sqrt(lambda); angles are unchanged. ``scale`` is the target ratio
        (1.0 for full scale).
        """
        f = FroudeScaling(self.meta.scale, scale)
        return replace(
            self,
            t=f.time(self.t),
            u=f.speed(self.u),
            v=f.speed(self.v),
            r=f.rate(self.r),
            psi=self.psi,
            x=f.length(self.x),
            y=f.length(self.y),
            delta=self.delta,
            n=f.rate(self.n),
            meta=replace(self.meta, lpp=f.length(self.meta.lpp), scale=float(scale)),
        )

    # ------------------------------------------------------------------ CSV
    def to_csv(self, path: str | Path) -> Path:
        """Write the record as a shipid CSV file (see the module docstring); returns the path."""
        path = Path(path)
        meta = {
            "ship": self.meta.ship,
            "lpp_m": self.meta.lpp,
            "scale": self.meta.scale,
            "source": self.meta.source,
            "maneuver": self.meta.maneuver,
            "rudder_convention_of_source": self.meta.rudder_convention,
            "extra": self.meta.extra,
            "name": self.name,
        }
        lines = [CSV_MAGIC]
        lines += [f"# {k}: {json.dumps(v, sort_keys=True)}" for k, v in meta.items()]
        lines.append(",".join(f"{c}[{u}]" for c, u in CHANNELS.items()))
        data = np.column_stack([getattr(self, c) for c in CHANNELS])
        lines += [",".join(repr(float(v)) for v in row) for row in data]
        with atomic_write(path) as fh:  # the old file stays whole if the write fails
            fh.write("\n".join(lines) + "\n")
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> "Record":
        """Read a shipid CSV file written by :meth:`to_csv`."""
        path = Path(path)
        try:  # utf-8-sig: a spreadsheet's byte order mark is not part of line 1
            text = path.read_text(encoding="utf-8-sig").splitlines()
        except UnicodeDecodeError as err:
            raise RecordError(f"{path}: not a UTF-8 text file ({err}); expected a shipid record CSV") from None
        version = csv_version(text[0]) if text else None
        if version is None:
            raise RecordError(f"{path}: line 1 is not {CSV_MAGIC!r}; not a shipid record CSV")
        if version != _CSV_VERSION:
            raise RecordError(f"{path}: line 1 says shipid record CSV version {version}, this shipid "
                              f"reads version {_CSV_VERSION} ({CSV_MAGIC!r})")
        meta = {}
        i = 1
        while i < len(text) and text[i].startswith("#"):
            key, sep, value = text[i][1:].partition(":")
            if not sep:
                raise RecordError(f"{path}: line {i + 1}: expected '# key: json-value'")
            try:
                meta[key.strip()] = json.loads(value)
            except json.JSONDecodeError as err:
                raise RecordError(f"{path}: line {i + 1}: metadata value is not JSON ({err})") from None
            i += 1
        expected_header = ",".join(f"{c}[{u}]" for c, u in CHANNELS.items())
        if i >= len(text) or text[i].strip() != expected_header:
            got = text[i].strip() if i < len(text) else "end of file"
            raise RecordError(f"{path}: line {i + 1}: expected column header {expected_header!r}, got {got!r}")
        rows = []
        for j, line in enumerate(text[i + 1 :], start=i + 2):
            if not line.strip():
                continue
            fields = line.split(",")
            if len(fields) != len(CHANNELS):
                raise RecordError(
                    f"{path}: line {j}: {len(fields)} fields, expected {len(CHANNELS)} ({', '.join(CHANNELS)})"
                )
            row = []
            for k, (channel, value) in enumerate(zip(CHANNELS, fields)):
                try:
                    row.append(float(value))
                except ValueError:
                    raise RecordError(
                        f"{path}: line {j}: column {k + 1} ({channel}[{CHANNELS[channel]}]) is "
                        f"{value.strip()[:40]!r}, expected a number"
                    ) from None
            rows.append(row)
        if not rows:
            raise RecordError(f"{path}: no data rows after the header")
        data = np.array(rows)
        missing = {"ship", "lpp_m"} - meta.keys()
        if missing:
            raise RecordError(f"{path}: metadata lacks {sorted(missing)}")
        record_meta = RecordMeta(
            ship=meta["ship"],
            lpp=float(meta["lpp_m"]),
            scale=float(meta.get("scale", 1.0)),
            source=meta.get("source", ""),
            maneuver=meta.get("maneuver", "other"),
            rudder_convention=meta.get("rudder_convention_of_source", "mmg"),
            extra=meta.get("extra", {}),
        )
        columns = {c: data[:, k] for k, c in enumerate(CHANNELS)}
        return cls(**columns, meta=record_meta, name=meta.get("name", "") or str(path))
