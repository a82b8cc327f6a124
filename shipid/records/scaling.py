"""Froude similarity between a ship model and its full-scale ship.

With the scale ratio lambda = L_ship / L_model, Froude similarity keeps Fn = U / sqrt(g L):
lengths scale with lambda, speeds and times with sqrt(lambda), rates (yaw rate, propeller
revolutions, rudder rate) with 1 / sqrt(lambda), accelerations not at all, angles not at all.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["FroudeScaling", "G"]

#: Standard gravity, m/s^2 (Froude numbers U / sqrt(g L)).
G = 9.80665


@dataclass(frozen=True)
class FroudeScaling:
    """Converts quantities from scale ratio ``from_scale`` to ``to_scale`` (1.0 = full scale).

    Examples
    --------
    >>> f = FroudeScaling(45.714, 1.0)        # HSVA model to full scale
    >>> round(f.length(7.0), 3)
    319.998
    >>> round(f.speed(1.179), 3)
    7.971
    """

    from_scale: float
    to_scale: float

    def __post_init__(self):
        for name in ("from_scale", "to_scale"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be a positive scale ratio, got {value!r}")

    @property
    def ratio(self) -> float:
        """Length ratio target / source: lambda_source / lambda_target."""
        return self.from_scale / self.to_scale

    def length(self, value):
        """Lengths (m): times lambda."""
        return value * self.ratio

    def time(self, value):
        """Times (s): times sqrt(lambda)."""
        return value * math.sqrt(self.ratio)

    def speed(self, value):
        """Speeds (m/s): times sqrt(lambda)."""
        return value * math.sqrt(self.ratio)

    def rate(self, value):
        """Rates (rad/s, 1/s): divided by sqrt(lambda)."""
        return value / math.sqrt(self.ratio)

    def acceleration(self, value):
        """Linear accelerations (m/s^2): unchanged."""
        return value

    def angular_acceleration(self, value):
        """Angular accelerations (rad/s^2): divided by lambda."""
        return value / self.ratio
