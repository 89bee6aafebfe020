"""The pymunk world: a space with walls on the field's edges, and disc-shaped robots in it.

Tasks build a fresh space on every reset: pymunk caches contact impulses between steps, and reusing a
space would carry that hidden state from one episode into the next.
"""

from __future__ import annotations

import math

import pymunk

from marl_envs.core.geometry import Field

# Contact slop in metres: pymunk's default (0.1) assumes pixel units and would let robots sink 10 cm.
COLLISION_SLOP = 1e-3


def make_space(field: Field | None = None, *, wall_thickness: float = 0.05) -> pymunk.Space:
    """A gravity-free space, with static walls whose inner faces lie on the edges of ``field``."""
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.collision_slop = COLLISION_SLOP
    if field is not None:
        # Segments are rounded by their radius: shift them outward so the inner face is the edge.
        r = wall_thickness
        x0, x1, y0, y1 = field.x_min - r, field.x_max + r, field.y_min - r, field.y_max + r
        for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):
            wall = pymunk.Segment(space.static_body, a, b, r)
            wall.elasticity = 0.0
            wall.friction = 0.0
            space.add(wall)
    return space


class DiscRobot:
    """A disc robot in a pymunk space, driven by setting its velocity at every physics step.

    Its body is dynamic (kinematic bodies do not collide with each other) with an infinite moment, so
    contacts never spin it: for the holonomic robots heading is simply not simulated, and heading
    robots keep their heading in :attr:`angle`, set by their own controller.
    """

    def __init__(
        self,
        space: pymunk.Space,
        x: float,
        y: float,
        radius: float,
        mass: float = 1.0,
        elasticity: float = 0.0,
        friction: float = 0.0,
        angle: float = 0.0,
    ) -> None:
        self.radius = radius
        self.body = pymunk.Body(mass, math.inf)
        self.body.position = (x, y)
        self.body.angle = angle
        self.shape = pymunk.Circle(self.body, radius)
        self.shape.elasticity = elasticity
        self.shape.friction = friction
        space.add(self.body, self.shape)

    @property
    def position(self) -> tuple[float, float]:
        p = self.body.position
        return p.x, p.y

    @property
    def velocity(self) -> tuple[float, float]:
        v = self.body.velocity
        return v.x, v.y

    @property
    def angle(self) -> float:
        return self.body.angle


def separate_discs(a: pymunk.Body, b: pymunk.Body, min_distance: float) -> bool:
    """Push two bodies apart so their centres are ``min_distance`` apart; True if they overlapped.

    pymunk's contacts are soft: a fast approach can leave the discs overlapping by centimetres for a few
    steps. This positional projection after each physics step restores the invariant that robots never
    overlap, and removes the part of their relative velocity that still points into each other.
    """
    pa, pb = a.position, b.position
    nx, ny = pb.x - pa.x, pb.y - pa.y
    dist = math.hypot(nx, ny)
    if dist >= min_distance:
        return False
    if dist < 1e-12:
        nx, ny, dist = 1.0, 0.0, 1.0  # coincident centres: separate along +x, deterministically
    nx, ny = nx / dist, ny / dist
    push = 0.5 * (min_distance - dist) * (1.0 + 1e-9)
    a.position = (pa.x - nx * push, pa.y - ny * push)
    b.position = (pb.x + nx * push, pb.y + ny * push)
    va, vb = a.velocity, b.velocity
    closing = (va.x - vb.x) * nx + (va.y - vb.y) * ny
    if closing > 0.0:
        half = 0.5 * closing
        a.velocity = (va.x - nx * half, va.y - ny * half)
        b.velocity = (vb.x + nx * half, vb.y + ny * half)
    return True


def confine(body: pymunk.Body, area: Field) -> bool:
    """Move a body back inside ``area`` (the field shrunk by its radius); True if it was outside.

    The walls' soft contacts can let a disc sink into them by a few millimetres; this projection keeps
    the guarantee that a robot never leaves the field, and stops the velocity into the wall.
    """
    p = body.position
    x, y = area.clamp(p.x, p.y)
    if x == p.x and y == p.y:
        return False
    body.position = (x, y)
    v = body.velocity
    vx = 0.0 if x != p.x else v.x
    vy = 0.0 if y != p.y else v.y
    body.velocity = (vx, vy)
    return True
