"""Seeded sensor noise: white noise through a first-order low-pass filter, per measured channel.

Each measured channel ``c`` of a record gets ``c + e_c`` where ``e_c`` is Gaussian white noise
filtered by a first-order low-pass with time constant ``tau_s``, sampled at the record's step
``h``: ``e[k] = a e[k-1] + sqrt(1 - a^2) sigma w[k]``, ``a = exp(-h / tau_s)``, ``w ~ N(0, 1)``,
started from the stationary distribution. The stationary standard deviation of ``e_c`` is
``sigma`` exactly, whatever ``tau_s`` (``tau_s = 0`` gives white noise), so the configured numbers
are the standard deviations a user measures on the channels. The correlation time ``tau_s`` is
what a sensor's own filter leaves in its output.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import butter, filtfilt, lfilter

from shipid.conventions import STATE
from shipid.errors import RecordError

__all__ = ["add_noise", "estimate_noise", "HSVA_NOISE", "MEASURED", "MOTION", "SensorNoise"]

if TYPE_CHECKING:
    from shipid.records.record import Record

#: Channels that sensors measure, in the order the generator draws them.
MEASURED = STATE + ("delta",)
#: The motion channels among them: what :func:`estimate_noise` measures (not the rudder).
MOTION = MEASURED[:-1]


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the sensor noise per channel, and its correlation time.

    The defaults are a harsh test for a free-running model of 6-7 m: several times the noise
    that the SIMMAN 2008 HSVA KVLCC2 records show through :func:`estimate_noise` (speeds about
    0.5 mm/s, yaw rate 2e-5 rad/s, heading 5e-5 rad, positions 0.1 mm after the tank's own
    filtering; ``examples/tank_reference.py`` measures them). :func:`estimate_noise` on a user's
    own records gives the numbers of their tank.

    Attributes
    ----------
    u, v : float
        Surge and sway speed noise, m/s (default 0.003).
    r : float
        Yaw rate noise, rad/s (default 0.0005, about 0.03 deg/s).
    psi : float
        Heading noise, rad (default 0.0017, about 0.1 deg).
    x, y : float
        Position noise, m (default 0.01).
    delta : float
        Rudder-angle sensor noise, rad (default 0.0017, about 0.1 deg).
    tau_s : float
        Time constant of the low-pass filter, s (default 0.2; 0 = white noise).
    """

    u: float = 0.003
    v: float = 0.003
    r: float = 0.0005
    psi: float = 0.0017
    x: float = 0.01
    y: float = 0.01
    delta: float = 0.0017
    tau_s: float = 0.2

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not (value >= 0 and math.isfinite(value)):
                raise ValueError(f"SensorNoise.{name} must be a non-negative number, got {value!r}")

    def to_dict(self) -> dict:
        """The settings as a JSON-ready dict (units in the attribute docs)."""
        return asdict(self)

    def scaled(self, factor: float) -> "SensorNoise":
        """All standard deviations times ``factor`` (the same correlation time)."""
        values = {c: getattr(self, c) * factor for c in MEASURED}
        return SensorNoise(**values, tau_s=self.tau_s)

    def sample(self, n_samples: int, step_s: float, rng: np.random.Generator) -> dict:
        """Noise sequences ``{channel: array (n_samples,)}`` for every channel in :data:`MEASURED`.

        Parameters
        ----------
        n_samples : int
        step_s : float
            Sampling step of the record, s.
        rng : numpy.random.Generator
        """
        if not step_s > 0:
            raise ValueError(f"step_s must be positive, got {step_s!r}")
        a = math.exp(-step_s / self.tau_s) if self.tau_s > 0 else 0.0
        gain = math.sqrt(1.0 - a * a)
        white = rng.standard_normal((len(MEASURED), n_samples))
        out = {}
        for row, channel in zip(white, MEASURED):
            sigma = getattr(self, channel)
            if a == 0.0:
                e = row
            else:
                e = np.empty(n_samples)
                e[0] = row[0]
                # e[k] = a e[k-1] + gain w[k], started from the stationary state e[0] = w[0].
                e[1:] = lfilter([gain], [1.0, -a], row[1:], zi=[a * row[0]])[0]
            out[channel] = sigma * e
        return out


#: The noise that :func:`estimate_noise` finds in the SIMMAN 2008 HSVA KVLCC2 records (model
#: scale, 7 m; the largest of the six records per channel, rounded up): a real tank's motion
#: channels after its own filtering (``examples/tank_reference.py`` prints the table).
HSVA_NOISE = SensorNoise(u=7e-4, v=5e-4, r=2e-5, psi=6e-5, x=1.1e-4, y=7e-5)


def add_noise(record: "Record", noise: SensorNoise, seed) -> "Record":
    """A copy of ``record`` with seeded sensor noise on the measured channels.

    Parameters
    ----------
    record : Record
    noise : SensorNoise
    seed : int or None
        Seed of ``numpy.random.default_rng``; the same seed gives the same noise.
    """
    rng = np.random.default_rng(seed)
    e = noise.sample(len(record), record.dt, rng)
    return record.with_channels(**{c: getattr(record, c) + e[c] for c in MEASURED})


def estimate_noise(record: "Record", cutoff_hz: float = 0.5, trim_s: float = 10.0) -> dict:
    """Standard deviation of each measured channel's content above ``cutoff_hz``, taken as noise.

    A free-running ship moves at periods of many seconds at model scale; what a channel holds
    above ``cutoff_hz`` is sensor noise. Each channel minus its zero-phase low-pass (4th-order
    Butterworth at ``cutoff_hz``) is the residual; its standard deviation, the first and last
    ``trim_s`` left out (the filter's edges), is divided by ``sqrt(1 - cutoff_hz / f_Nyquist)``
    so that white noise of standard deviation ``s`` gives ``s``. Noise slower than the cutoff
    cannot be told from motion, so for noise filtered by the sensor the numbers are lower bounds.
    The rudder angle is left out: the corners of its rate-limited ramps hold content above any
    useful cutoff that is not noise. (The output-error refinement weighs its misfit by its own
    per-record estimate, the deviation from the training spline, which depends on that spline's
    cutoff; this one characterises a tank.)

    Parameters
    ----------
    record : Record
        A uniformly sampled record (its own units: m/s, rad/s, rad, m).
    cutoff_hz : float, default 0.5
        Below the sensor noise's band and above the maneuvering band (model scale).
    trim_s : float, default 10.0
        Seconds left out at each end.

    Returns
    -------
    dict
        ``{channel: standard deviation}`` for u, v, r, psi, x and y, in the units of
        :class:`SensorNoise` (so ``SensorNoise(**estimate_noise(rec))`` mimics that tank's
        motion sensors).

    Raises
    ------
    RecordError
        If the cutoff is not below the record's Nyquist frequency or the record is too short.
    """
    dt = record.dt
    nyquist = 0.5 / dt
    if not (0 < cutoff_hz < nyquist):
        raise RecordError(f"{record.label}: cutoff_hz {cutoff_hz!r}; expected a frequency between 0 and "
                          f"the record's Nyquist frequency {nyquist:g} Hz (step {dt:g} s)")
    trim = int(round(trim_s / dt))
    # the residual's standard deviation needs a few filter lengths between the trimmed edges
    if len(record) - 2 * trim < max(50, int(10.0 / (cutoff_hz * dt))):
        raise RecordError(f"{record.label}: {len(record)} samples of {dt:g} s; expected at least "
                          f"{2 * trim_s + 10.0 / cutoff_hz:g} s to estimate the noise above {cutoff_hz:g} Hz")
    b, a = butter(4, cutoff_hz / nyquist)
    white_fraction = math.sqrt(1.0 - cutoff_hz / nyquist)
    out = {}
    for channel in MOTION:
        values = getattr(record, channel)
        if channel == "psi":
            values = np.unwrap(values)
        residual = (values - filtfilt(b, a, values))[trim:len(values) - trim]
        out[channel] = float(np.std(residual) / white_fraction)
    return out
