"""The pymunk world: a space with walls on the field's edges, and disc-shaped robots in it.

Tasks build a fresh space on every reset: pymunk caches contact impulses between steps, and reusing a
space would carry that hidden state from one episode into the next.
"""

from __future__ import annotations

import math
import weakref

import pymunk

from marl_envs.core import pymunk_fast
from marl_envs.core.geometry import Field

# Contact slop in metres: pymunk's default (0.1) assumes pixel units and would let robots sink 10 cm.
COLLISION_SLOP = 1e-3


def make_space(field: Field | None = None, *, wall_thickness: float = 0.05) -> pymunk.Space:
    """A gravity-free space, with static walls whose inner faces lie on the edges of ``field``."""
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.collision_slop = COLLISION_SLOP
    if field is not None:
        # The walls get a static body of their own (not space.static_body) so that a World can move
        # them into its next space. Segments are rounded by their radius: shift them outward so the
        # inner face is the edge. Elasticity and friction keep pymunk's default of 0.
        walls_body = pymunk.Body(body_type=pymunk.Body.STATIC)
        r = wall_thickness
        x0, x1, y0, y1 = field.x_min - r, field.x_max + r, field.y_min - r, field.y_max + r
        corners = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
        walls = [pymunk.Segment(walls_body, corners[i], corners[(i + 1) % 4], r) for i in range(4)]
        space.add(walls_body, *walls)
    return space


class World:
    """The bodies of a task, moved into a brand-new pymunk space on every :meth:`rebuild`.

    A fresh space per episode matters because pymunk keeps contact impulses between steps (hidden
    state that would leak from one episode into the next). Building walls and discs anew costs more
    than the rest of a short episode, so the shapes persist and only the space is new: a removed body
    leaves its contacts behind in the old space.

    Step the world with :attr:`step` (or :func:`pymunk_fast.step` on :attr:`handle`): where pymunk's C
    layer is reachable, rebuilt spaces are made through :mod:`~marl_envs.core.pymunk_fast` and exist
    only as that handle, and :attr:`space` stays the ``pymunk.Space`` the world was built in (its
    settings, and the order its bodies and shapes were added in).
    """

    def __init__(self, field: Field | None = None, *, wall_thickness: float = 0.05) -> None:
        self.space = make_space(field, wall_thickness=wall_thickness)
        self.robots: list[DiscRobot] = []
        self.step = space_stepper(self.space)
        #: The current space's handle for :mod:`~marl_envs.core.pymunk_fast` (new at every rebuild).
        self.handle = pymunk_fast.raw_space(self.space)
        self._release: weakref.finalize | None = None

    def add_robot(self, radius: float, mass: float = 1.0, elasticity: float = 0.0, friction: float = 0.0) -> DiscRobot:
        if self._release is not None:
            raise RuntimeError("add robots before the first rebuild()")
        robot = DiscRobot(self.space, 0.0, 0.0, radius, mass=mass, elasticity=elasticity, friction=friction)
        self.robots.append(robot)
        return robot

    def rebuild(self) -> None:
        """Move every body and shape into a new space, robots at rest where they were."""
        if pymunk_fast.is_fast():
            bodies, shapes = list(self.space.bodies), list(self.space.shapes)
            first = self._release is None
            if not first:
                self._release.detach()
            self.handle = pymunk_fast.move_to_new_space(bodies, shapes, self.handle, self.space, not first)
            self._release = weakref.finalize(self, pymunk_fast.release_space, self.handle, bodies, shapes)
            handle, step = self.handle, pymunk_fast.step
            self.step = lambda dt: step(handle, dt)
        else:  # pragma: no cover - pymunk's public API
            old = self.space
            items = [*old.bodies, *old.shapes]
            old.remove(*items)
            space = pymunk.Space()
            space.gravity = old.gravity
            space.collision_slop = old.collision_slop
            space.add(*items)
            self.space = space
            self.step = space_stepper(space)
            self.handle = pymunk_fast.raw_space(space)
        for robot in self.robots:
            robot.stop()


def space_stepper(space: pymunk.Space):
    """A function ``step(dt)`` advancing ``space`` through :mod:`~marl_envs.core.pymunk_fast` (hot loops).

    The raw step skips pymunk's bookkeeping for bodies added or removed during a step and for post-step
    callbacks, which the tasks do not use. ``space.step(0.0)`` first lets pymunk validate the bodies
    added so far, once.
    """
    space.step(0.0)
    handle, raw_step = pymunk_fast.raw_space(space), pymunk_fast.step

    def step(dt: float) -> None:
        raw_step(handle, dt)

    return step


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

    def place(self, x: float, y: float, angle: float | None = None) -> None:
        """Put the robot at ``(x, y)`` at rest (and turn it to ``angle`` if given)."""
        self.stop()
        self.body.position = (x, y)
        if angle is not None:
            self.body.angle = angle

    def stop(self) -> None:
        """Bring the robot to rest: no velocity, and no leftover contact correction.

        Chipmunk's solver leaves a bias velocity on a body after a contact, which the next step's
        position update adds and then clears. A robot stopped in contact at the end of an episode would
        carry it into the next episode's first step (so the episode would depend on the one before);
        a position update over zero time clears it and moves nothing.
        """
        self.body.velocity = (0.0, 0.0)
        self.body.angular_velocity = 0.0
        pymunk.Body.update_position(self.body, 0.0)

    @property
    def position(self) -> tuple[float, float]:
        p = self.body.position
        return p.x, p.y

    @property
    def velocity(self) -> tuple[float, float]:
        v = self.body.velocity
        return v.x, v.y
