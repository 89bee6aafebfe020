"""The defending team's handcrafted policies: the defender and the goalkeeper (plain-float functions).

Both run inside the env's physics loop, so they take and return floats rather than arrays.
"""

from __future__ import annotations

import math

from marl_envs.core.geometry import wrap_angle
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
