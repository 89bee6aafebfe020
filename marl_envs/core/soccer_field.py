"""Soccer geometry: one half of a Standard Platform League field, with its goal and posts.

The half is the defending team's: ``x`` runs from the halfway line (``x = 0``) to the goal line
(``x = length``), ``y`` across the field, the goal centred on the goal line. The left post ``L`` is at
``+goal_width / 2`` (on the attackers' left as they face the goal), the right post ``R`` at
``-goal_width / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymunk

from marl_envs.core.geometry import Field

GOAL, OUT = "goal", "out"


@dataclass(frozen=True)
class HalfField:
    """One half of a soccer field, goal on the ``x = length`` side (SPL dimensions by default).

    Attributes:
        length: halfway line to goal line, metres (half of the 9 m SPL field).
        width: touchline to touchline, metres.
        goal_width: between the centres of the two posts, metres.
        post_radius: radius of a post, metres.
        goal_depth: how far the goal reaches behind the goal line, metres.
    """

    length: float = 4.5
    width: float = 6.0
    goal_width: float = 1.5
    post_radius: float = 0.05
    goal_depth: float = 0.5

    def __post_init__(self) -> None:
        for name in ("length", "width", "goal_width", "post_radius", "goal_depth"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0):
                raise ValueError(f"HalfField.{name} must be a positive number of metres, got {value!r}")
        if self.goal_width + 2 * self.post_radius >= self.width:
            raise ValueError(
                f"HalfField: the goal ({self.goal_width:g} m between posts of radius {self.post_radius:g} m) "
                f"must fit inside the field width {self.width:g} m"
            )

    @property
    def area(self) -> Field:
        """The playing area: ``x`` in [0, length], ``y`` in [-width / 2, width / 2]."""
        return Field(0.0, self.length, -self.width / 2, self.width / 2)

    @property
    def goal_line_x(self) -> float:
        return self.length

    @property
    def left_post(self) -> tuple[float, float]:
        return self.length, self.goal_width / 2

    @property
    def right_post(self) -> tuple[float, float]:
        return self.length, -self.goal_width / 2

    @property
    def goal_centre(self) -> tuple[float, float]:
        return self.length, 0.0

    @property
    def goal_box(self) -> Field:
        """The goal behind the line (for drawing): ``goal_depth`` deep, post centre to post centre wide."""
        return Field(self.length, self.length + self.goal_depth, -self.goal_width / 2, self.goal_width / 2)

    def add_posts(self, space: pymunk.Space, elasticity: float, collision_type: int = 0) -> list[pymunk.Circle]:
        """Add both posts to ``space`` as static discs; returns their shapes (left post first)."""
        posts = []
        for centre in (self.left_post, self.right_post):
            post = pymunk.Circle(space.static_body, self.post_radius, centre)
            post.elasticity = elasticity
            post.friction = 0.0
            post.collision_type = collision_type
            space.add(post)
            posts.append(post)
        return posts

    def ball_exit(self, x_before: float, y_before: float, x: float, y: float) -> str | None:
        """``"goal"``, ``"out"`` or None for a ball centre that moved from ``(x_before, y_before)`` to ``(x, y)``.

        A goal is a crossing of the goal line between the post centres; the crossing point is
        interpolated on the segment, so a fast ball that is already past the line at the end of a
        physics step is judged where it crossed. Out is a centre beyond the halfway line (x < 0), a
        touchline (|y| > width / 2), or the goal line outside the posts.
        """
        half_width = self.width / 2
        if x > self.length:
            dx = x - x_before
            y_cross = y if dx <= 0.0 else y_before + (y - y_before) * (self.length - x_before) / dx
            if abs(y_cross) < self.goal_width / 2 and x_before <= self.length:
                return GOAL
            return OUT
        if x < 0.0 or y > half_width or y < -half_width:
            return OUT
        return None
