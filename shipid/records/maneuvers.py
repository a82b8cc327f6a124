"""Maneuver descriptors and their SIMMAN names.

SIMMAN names a maneuver by the angles of its first rudder order in the convention of its files,
where a positive rudder turns the ship to port: the "-20/-20 zigzag" and the "-35 deg turn" put
the first rudder to starboard, "20/20" to port. Internally shipid uses the MMG convention
(positive rudder turns to starboard), so the first MMG rudder angle is ``-angle`` of the name.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["KINDS", "Maneuver", "rudder_beyond"]

KINDS = ("zigzag", "turning", "replay", "prbs", "straight", "other")


@dataclass(frozen=True)
class Maneuver:
    """A maneuver as SIMMAN names it.

    Attributes
    ----------
    kind : str
        One of ``KINDS``.
    delta0_deg : float
        Rudder angle of the first order in the SIMMAN sign (negative: to starboard), deg.
        For a zigzag, its magnitude is the rudder amplitude.
    psi_sw_deg : float
        Zigzag switching heading, deg, with the sign of ``delta0_deg``; 0 for other kinds.
    """

    kind: str
    delta0_deg: float = 0.0
    psi_sw_deg: float = 0.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown maneuver kind {self.kind!r}; expected one of {KINDS}")

    @property
    def name(self) -> str:
        """The SIMMAN-style name, e.g. ``"zigzag -20 -20"`` or ``"turning -35"``."""
        if self.kind == "zigzag":
            return f"zigzag {_fmt(self.delta0_deg)} {_fmt(self.psi_sw_deg)}"
        if self.kind == "turning":
            return f"turning {_fmt(self.delta0_deg)}"
        return self.kind

    @property
    def first_rudder_mmg_deg(self) -> float:
        """First rudder order in the MMG sign (positive to starboard), deg."""
        return -self.delta0_deg

    @property
    def starboard_first(self) -> bool:
        """True when the first rudder order turns the ship to starboard."""
        return self.delta0_deg < 0

    @classmethod
    def parse(cls, text: str) -> "Maneuver":
        """Parse ``"zigzag -20 -20"``, ``"zigzag 10/10"``, ``"turning -35"`` or a bare kind."""
        parts = str(text).replace("/", " ").split()
        if not parts:
            raise ValueError("empty maneuver name; expected e.g. 'zigzag -20 -20' or 'turning -35'")
        kind = parts[0].lower()
        try:
            numbers = [float(p) for p in parts[1:]]
        except ValueError:
            raise ValueError(
                f"cannot read maneuver {text!r}; expected e.g. 'zigzag -20 -20' or 'turning -35'"
            ) from None
        if kind == "zigzag":
            if len(numbers) != 2:
                raise ValueError(f"zigzag needs two angles (delta0 psi_sw), got {text!r}")
            return cls("zigzag", numbers[0], numbers[1])
        if kind == "turning":
            if len(numbers) != 1:
                raise ValueError(f"turning needs one rudder angle, got {text!r}")
            return cls("turning", numbers[0])
        return cls(kind)


def rudder_beyond(maneuver, limit_rad: float) -> "Maneuver | None":
    """The zigzag or turning circle of ``maneuver`` when it orders more rudder than ``limit_rad``.

    A steering gear at its limit would sail another maneuver than the name says ("turning 90"
    at 35 deg). ``maneuver`` is a :class:`Maneuver` or a name; a name that does not parse, and
    kinds without a rudder angle (straight, replay, prbs, other), give None.
    """
    if not isinstance(maneuver, Maneuver):
        try:
            maneuver = Maneuver.parse(maneuver)
        except ValueError:
            return None
    if maneuver.kind in ("zigzag", "turning") and abs(maneuver.delta0_deg) > math.degrees(limit_rad) * (1 + 1e-9):
        return maneuver
    return None


def _fmt(value: float) -> str:
    return f"{value:g}"
