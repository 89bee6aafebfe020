"""Field geometry: an axis-aligned rectangle in metres, and the small vector helpers the tasks share."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Field:
    """An axis-aligned rectangle of play, in metres.

    The tasks put their walls (or out-of-bounds lines) on its edges, so a disc of radius ``r`` whose
    centre stays inside ``shrunk(r)`` never crosses an edge.
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def __post_init__(self) -> None:
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise ValueError(
                f"field bounds must satisfy x_min < x_max and y_min < y_max, got "
                f"x=[{self.x_min}, {self.x_max}], y=[{self.y_min}, {self.y_max}]"
            )

    @classmethod
    def centred(cls, width: float, height: float) -> Field:
        """A ``width`` x ``height`` rectangle centred on the origin."""
        return cls(-width / 2, width / 2, -height / 2, height / 2)

    @property
    def width(self) -> float:
        return self.x_max - self.x_min

    @property
    def height(self) -> float:
        return self.y_max - self.y_min

    @property
    def half_diagonal(self) -> float:
        """The largest distance from the origin to any point of a field centred on it."""
        return math.hypot(max(abs(self.x_min), abs(self.x_max)), max(abs(self.y_min), abs(self.y_max)))

    def shrunk(self, margin: float) -> Field:
        """The field with ``margin`` taken off every side (where a disc of that radius may be centred)."""
        return Field(self.x_min + margin, self.x_max - margin, self.y_min + margin, self.y_max - margin)

    def clamp(self, x: float, y: float) -> tuple[float, float]:
        """The point of the field nearest to ``(x, y)``."""
        return (
            min(max(x, self.x_min), self.x_max),
            min(max(y, self.y_min), self.y_max),
        )

    def contains(self, x: float, y: float) -> bool:
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max

    @property
    def corners(self) -> tuple[tuple[float, float], ...]:
        """Corners in counter-clockwise order, starting bottom-left."""
        return (
            (self.x_min, self.y_min),
            (self.x_max, self.y_min),
            (self.x_max, self.y_max),
            (self.x_min, self.y_max),
        )


def rotate(x: float, y: float, cos_a: float, sin_a: float) -> tuple[float, float]:
    """``(x, y)`` rotated by the angle whose cosine and sine are given."""
    return cos_a * x - sin_a * y, sin_a * x + cos_a * y


def wrap_angle(angle: float) -> float:
    """``angle`` mapped into [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi
