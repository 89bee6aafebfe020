"""Walking robots: kinematic discs with a heading and per-axis walk limits (humanoids such as the NAO).

A walk command is a body-frame velocity ``(forward, sideways, turn)`` in m/s, m/s and rad/s, each
axis limited on its own (a humanoid walks forward faster than it side-steps). The command is applied
at every physics step: the world-frame velocity follows the heading as the robot turns.

The bodies are kinematic: they move exactly as commanded and a 45 g ball cannot push them. pymunk's
kinematic bodies do not collide with each other (nor with static shapes), so the owner keeps robots
apart with :func:`push_apart` and out of posts with :func:`push_out_of_disc`, and inside the field
with :func:`clamp_position`: positional projections that leave the commanded velocities alone.
These three take :mod:`~marl_envs.core.pymunk_fast` raw handles (:attr:`WalkingRobot.raw`), as they
run inside physics loops.
"""

from __future__ import annotations

import math
from typing import Any

import pymunk

from marl_envs.core.geometry import Field
from marl_envs.core.pymunk_fast import (
    get_angle,
    get_position,
    raw_body,
    set_angular_velocity,
    set_position,
    set_velocity,
)


class WalkingRobot:
    """A kinematic disc robot with a heading, driven by walk commands.

    Args:
        space: the pymunk space to add the robot to.
        x, y: position, metres. heading: radians, counter-clockwise from +x.
        radius: metres.
        limits: the largest ``(forward, sideways, turn)`` speeds, m/s, m/s, rad/s.
        elasticity: shape elasticity (pymunk multiplies it with the other shape's).
        collision_type: pymunk collision type of the robot's shape.
    """

    def __init__(
        self,
        space: pymunk.Space,
        x: float,
        y: float,
        heading: float,
        radius: float,
        limits: tuple[float, float, float],
        elasticity: float = 1.0,
        collision_type: int = 0,
    ) -> None:
        self.radius = radius
        self.limits = limits
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.body.position = (x, y)
        self.body.angle = heading
        self.shape = pymunk.Circle(self.body, radius)
        self.shape.elasticity = elasticity
        self.shape.friction = 0.0
        self.shape.collision_type = collision_type
        space.add(self.body, self.shape)
        self.raw = raw_body(self.body)  # handle for the pymunk_fast functions
        self.command = (0.0, 0.0, 0.0)  # the body-frame walk command being executed

    @property
    def position(self) -> tuple[float, float]:
        p = self.body.position
        return p.x, p.y

    @property
    def heading(self) -> float:
        """The heading in radians (not wrapped: pymunk integrates it freely)."""
        return self.body.angle

    @property
    def pose(self) -> tuple[float, float, float]:
        p = self.body.position
        return p.x, p.y, self.body.angle

    def clip_command(self, forward: float, sideways: float, turn: float) -> tuple[float, float, float]:
        """The command with each axis clipped to its limit."""
        lf, ls, lt = self.limits
        return (
            min(max(forward, -lf), lf),
            min(max(sideways, -ls), ls),
            min(max(turn, -lt), lt),
        )

    def walk(self, forward: float, sideways: float, turn: float, steps: int, dt: float) -> list[tuple[float, float]]:
        """Start walking; returns the world velocity for each of the next ``steps`` physics steps.

        The turn rate is set on the body once (pymunk integrates the heading); the returned velocities
        are the command rotated by the heading at the start of each step, for the owner to apply step
        by step while turning. Without a turn they are all equal and applied here once.
        """
        forward, sideways, turn = self.clip_command(forward, sideways, turn)
        self.command = (forward, sideways, turn)
        raw = self.raw
        set_angular_velocity(raw, turn)
        heading = get_angle(raw)
        c, s = math.cos(heading), math.sin(heading)
        if turn == 0.0:
            plan = [(c * forward - s * sideways, s * forward + c * sideways)] * steps
        else:
            # Headings start + k * turn * dt, by rotating (cos, sin) one step at a time.
            dc, ds = math.cos(turn * dt), math.sin(turn * dt)
            plan = []
            for _ in range(steps):
                plan.append((c * forward - s * sideways, s * forward + c * sideways))
                c, s = c * dc - s * ds, s * dc + c * ds
        set_velocity(raw, plan[0] if plan else (0.0, 0.0))
        return plan

    def stand(self) -> None:
        """Stop walking (the robot stands still)."""
        self.command = (0.0, 0.0, 0.0)
        set_velocity(self.raw, (0.0, 0.0))
        set_angular_velocity(self.raw, 0.0)

    @property
    def standing(self) -> bool:
        return self.command == (0.0, 0.0, 0.0)


def walk_velocity_toward(
    heading: float, dx: float, dy: float, limits: tuple[float, float]
) -> tuple[float, float, float, float]:
    """The fastest walk straight along ``(dx, dy)`` for a robot facing ``heading``.

    The direction is fixed in the world; the speed is the largest whose forward and sideways parts
    (in the robot's frame) stay within ``limits = (forward, sideways)``. Returns ``(vx, vy, forward,
    sideways)``: the world velocity and its body-frame parts. A zero direction gives zeros.
    """
    norm = math.hypot(dx, dy)
    if norm <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    ux, uy = dx / norm, dy / norm
    c, s = math.cos(heading), math.sin(heading)
    along, across = c * ux + s * uy, -s * ux + c * uy  # the direction in the robot's frame
    lf, ls = limits
    speed = math.inf
    if abs(along) > 1e-12:
        speed = lf / abs(along)
    if abs(across) > 1e-12:
        speed = min(speed, ls / abs(across))
    return ux * speed, uy * speed, along * speed, across * speed


def push_apart(a: Any, b: Any, min_distance: float, share_a: float = 0.5) -> bool:
    """Move two bodies apart until their centres are ``min_distance`` apart; True if they overlapped.

    ``a`` and ``b`` are :func:`~marl_envs.core.pymunk_fast.raw_body` handles. ``a`` moves by
    ``share_a`` of the overlap and ``b`` by the rest (``share_a=1.0``: ``b`` is immovable). Only
    positions change: kinematic bodies keep their commanded velocities, so a robot walking into
    another slides along it instead of passing through.
    """
    pa, pb = get_position(a), get_position(b)
    ax, ay, bx, by = pa.x, pa.y, pb.x, pb.y
    nx, ny = bx - ax, by - ay
    dist2 = nx * nx + ny * ny
    if dist2 >= min_distance * min_distance:
        return False
    dist = math.sqrt(dist2)
    if dist < 1e-12:
        nx, ny, dist = 1.0, 0.0, 1.0  # coincident centres: separate along +x, deterministically
    overlap = (min_distance - dist) * (1.0 + 1e-9) / dist
    if share_a > 0.0:
        set_position(a, (ax - nx * overlap * share_a, ay - ny * overlap * share_a))
    if share_a < 1.0:
        set_position(b, (bx + nx * overlap * (1.0 - share_a), by + ny * overlap * (1.0 - share_a)))
    return True


def push_out_of_disc(body: Any, cx: float, cy: float, min_distance: float) -> bool:
    """Move ``body`` (a raw handle) so its centre is at least ``min_distance`` from the point ``(cx, cy)``."""
    p = get_position(body)
    nx, ny = p.x - cx, p.y - cy
    dist2 = nx * nx + ny * ny
    if dist2 >= min_distance * min_distance:
        return False
    dist = math.sqrt(dist2)
    if dist < 1e-12:
        nx, ny, dist = -1.0, 0.0, 1.0
    scale = min_distance * (1.0 + 1e-9) / dist
    set_position(body, (cx + nx * scale, cy + ny * scale))
    return True


def clamp_position(body: Any, area: Field) -> bool:
    """Move ``body`` (a raw handle) back inside ``area``, positions only; True if it was outside."""
    p = get_position(body)
    x, y = p.x, p.y
    if area.x_min <= x <= area.x_max and area.y_min <= y <= area.y_max:
        return False
    set_position(body, area.clamp(x, y))
    return True
