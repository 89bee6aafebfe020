"""The defending team's handcrafted rules: the defender and the goalkeeper.

Each rule is a plain-float function (:func:`defender_command`, :func:`keeper_target`: they run inside
the physics loop, 50 times per step, so they take and return floats rather than arrays) and a class
that owns the robot's state between physics steps (:class:`Defender`, :class:`Goalkeeper`).
"""

from __future__ import annotations

import math
from typing import Any

from marl_envs.core.geometry import wrap_angle
from marl_envs.core.pymunk_fast import (
    get_angle,
    get_position,
    get_velocity,
    set_angular_velocity,
    set_position,
    set_velocity,
)
from marl_envs.core.walker import walk_velocity_toward


def defender_command(
    x: float,
    y: float,
    heading: float,
    ball_x: float,
    ball_y: float,
    limits: tuple[float, float, float],
    dt: float,
) -> tuple[float, float, float]:
    """The defender's walk after the first touch: straight at the ball, as fast as it can, turning to it.

    The world velocity points at the ball; its speed is the largest that the forward and sideways
    limits allow at the current heading (so it is fastest once it faces the ball). The turn rate
    closes the heading error within one physics step when it can, at most ``limits[2]``.
    Returns ``(vx, vy, turn)`` in m/s, m/s and rad/s.
    """
    dx, dy = ball_x - x, ball_y - y
    if dx == 0.0 and dy == 0.0:
        return 0.0, 0.0, 0.0
    error = wrap_angle(math.atan2(dy, dx) - heading)
    max_turn = limits[2]
    turn = min(max(error / dt, -max_turn), max_turn)
    vx, vy, _, _ = walk_velocity_toward(heading, dx, dy, (limits[0], limits[1]))
    return vx, vy, turn


def keeper_target(
    keeper_y: float,
    ball_x: float,
    ball_y: float,
    ball_vx: float,
    ball_vy: float,
    line_x: float,
    y_min: float,
    y_max: float,
) -> float:
    """Where on its line the goalkeeper heads: the ball's crossing point while the ball moves forward.

    While the ball moves toward the goal (``ball_vx > 0``) and has not passed the keeper's line, the
    target is the point where the ball's velocity ray crosses the line ``x = line_x``, clamped to
    ``[y_min, y_max]`` (the posts); otherwise the keeper holds ``keeper_y``.
    """
    if ball_vx <= 0.0 or ball_x >= line_x:
        return keeper_y
    crossing = ball_y + ball_vy * (line_x - ball_x) / ball_vx
    return min(max(crossing, y_min), y_max)


class Defender:
    """The defender: it waits ``defender_distance`` from the ball (the free-kick rule) until an attacker
    touches the ball, and from then on walks straight at the ball (:func:`defender_command`).

    ``raw`` is the robot's :mod:`~marl_envs.core.pymunk_fast` handle; ``limits`` its walk speed limits
    ``(forward m/s, sideways m/s, turn rad/s)``; ``dt`` the physics step, s.
    """

    def __init__(self, raw: Any, limits: tuple[float, float, float], dt: float) -> None:
        self.raw = raw
        self.limits = limits
        self.dt = dt
        self.released = False  # has an attacker touched the ball (the defender may now go for it)

    def release(self) -> bool:
        """The first touch by an attacker; True if this call released the defender."""
        if self.released:
            return False
        self.released = True
        return True

    def act(self, ball_x: float, ball_y: float) -> None:
        """Set this physics step's velocity toward the ball at ``(ball_x, ball_y)`` (once released)."""
        raw = self.raw
        p = get_position(raw)
        vx, vy, turn = defender_command(p.x, p.y, get_angle(raw), ball_x, ball_y, self.limits, self.dt)
        set_velocity(raw, (vx, vy))
        set_angular_velocity(raw, turn)


class Goalkeeper:
    """The goalkeeper: it side-steps along its line (``x = line_x``) to where the ball's roll crosses it
    (:func:`keeper_target`), at ``speed`` m/s, landing on the target exactly, and holds otherwise.

    A rolling ball's velocity ray keeps its crossing point until a contact changes it, so the plan is
    made only when the ball's velocity changes (a kick, a contact, the ball stopping: :meth:`plan`) and
    :meth:`step` follows it one physics step at a time.
    """

    def __init__(self, raw: Any, line_x: float, half_goal: float, speed: float, dt: float, y: float) -> None:
        self.raw = raw
        self.line_x = line_x
        self.half_goal = half_goal
        self.speed = speed
        self.dt = dt
        self.target = y  # where on its line it is heading, m
        self.steps_left = 0  # physics steps of full-speed motion left
        self.moving = False

    def plan(self, ball_raw: Any) -> bool:
        """Head for the target of the ball's current roll; True if the keeper started moving now."""
        keeper = self.raw
        y = get_position(keeper).y
        bp, bv = get_position(ball_raw), get_velocity(ball_raw)
        target = keeper_target(y, bp.x, bp.y, bv.x, bv.y, self.line_x, -self.half_goal, self.half_goal)
        self.target = target
        gap = target - y
        if abs(gap) < 1e-12:
            set_velocity(keeper, (0.0, 0.0))
            self.moving = False
            return False
        # Full-speed steps, then one short step that lands on the target exactly.
        self.steps_left = math.floor(abs(gap) / (self.speed * self.dt))
        set_velocity(keeper, (0.0, math.copysign(self.speed, gap)))
        if self.steps_left == 0:
            set_velocity(keeper, (0.0, gap / self.dt))
        started = not self.moving
        self.moving = True
        return started

    def step(self) -> None:
        """Advance the plan by one physics step (call after each physics step while :attr:`moving`)."""
        keeper = self.raw
        if self.steps_left > 0:
            self.steps_left -= 1
            if self.steps_left == 0:
                gap = self.target - get_position(keeper).y
                set_velocity(keeper, (0.0, gap / self.dt))
            return
        # The short step has run: sit exactly on the target, on the line.
        set_position(keeper, (self.line_x, self.target))
        set_velocity(keeper, (0.0, 0.0))
        self.moving = False
