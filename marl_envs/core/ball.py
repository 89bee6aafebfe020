"""A ball that rolls on the ground: constant rolling deceleration, optional linear damping.

The ball is meant to be the only dynamic body of its space (the robots are kinematic, the posts
static). That lets the rolling friction run inside pymunk's C step with no Python at all between
contacts: a constant deceleration opposite the velocity is a uniform acceleration field, which is
exactly what the space's ``gravity`` is, and the optional damping is the space's ``damping``. The
field's direction only changes when a contact changes the ball's velocity, so the owner calls
:meth:`RollingBall.refresh` after any physics step in which the ball touched something, and
:meth:`RollingBall.after_step` after every step (it stops the ball when its speed runs out).
"""

from __future__ import annotations

import math

import pymunk


class RollingBall:
    """A disc ball in ``space``, slowed by rolling friction.

    Each physics step of ``dt`` seconds the speed falls by ``friction * dt`` (and is multiplied by
    ``exp(-damping * dt)``); when the next step would take it below zero, the ball stops instead,
    short of the analytic stopping point by at most ``friction * dt**2 / 2`` (0.2 mm at 50 Hz).
    The moment of inertia is infinite: the 2D ball slides rather than spins, and contacts have no
    friction, so spin would never be excited anyway.

    Args:
        space: the pymunk space; the ball takes over its ``gravity`` and ``damping``.
        x, y: starting position, metres.
        radius: metres. mass: kilograms.
        friction: rolling deceleration, m/s^2.
        damping: extra linear damping, 1/s (velocity multiplied by ``exp(-damping)`` per second).
        elasticity: the ball's shape elasticity; pymunk multiplies it by the other shape's, so give
            the robots and posts elasticity 1.0 for a restitution of exactly this value.
        dt: the physics step the owner will use, seconds.
        collision_type: pymunk collision type of the ball's shape.
    """

    def __init__(
        self,
        space: pymunk.Space,
        x: float,
        y: float,
        radius: float,
        mass: float,
        friction: float,
        damping: float,
        elasticity: float,
        dt: float,
        collision_type: int = 0,
    ) -> None:
        self.space = space
        self.radius = radius
        self.friction = friction
        self.damping = damping
        self.dt = dt
        self.body = pymunk.Body(mass, math.inf)
        self.body.position = (x, y)
        self.shape = pymunk.Circle(self.body, radius)
        self.shape.elasticity = elasticity
        self.shape.friction = 0.0
        self.shape.collision_type = collision_type
        space.add(self.body, self.shape)
        # pymunk's damping is the fraction of velocity kept after one second.
        space.damping = math.exp(-damping)
        space.gravity = (0.0, 0.0)
        self.moving = False
        self._steps_to_stop = 0

    @property
    def position(self) -> tuple[float, float]:
        p = self.body.position
        return p.x, p.y

    @property
    def velocity(self) -> tuple[float, float]:
        v = self.body.velocity
        return v.x, v.y

    def set_velocity(self, vx: float, vy: float) -> None:
        """Give the ball a new velocity (a kick), m/s."""
        self.body.velocity = (vx, vy)
        self.refresh()

    def refresh(self) -> None:
        """Point the friction against the current velocity and work out when the ball will stop."""
        v = self.body.velocity
        speed = math.hypot(v.x, v.y)
        steps = self._steps_with_speed(speed)
        if steps == 0:
            self._stop()
            return
        scale = -self.friction / speed
        self.space.gravity = (v.x * scale, v.y * scale)
        self.moving = True
        self._steps_to_stop = steps

    def _steps_with_speed(self, speed: float) -> int:
        """How many more physics steps the ball rolls before its speed would drop below zero."""
        loss = self.friction * self.dt
        if speed <= 0.0:
            return 0
        if loss <= 0.0:
            return 1_000_000_000  # no friction: it rolls until something else stops it
        if self.damping == 0.0:
            # After k steps the speed is speed - k * loss.
            return math.floor(speed / loss)
        keep = math.exp(-self.damping * self.dt)
        steps = 0
        while True:
            speed = speed * keep - loss
            if speed < 0.0:
                return steps
            steps += 1

    def after_step(self) -> None:
        """Count one physics step; stop the ball when its speed has run out."""
        if self.moving:
            self._steps_to_stop -= 1
            if self._steps_to_stop <= 0:
                self._stop()

    def _stop(self) -> None:
        self.body.velocity = (0.0, 0.0)
        self.space.gravity = (0.0, 0.0)
        self.moving = False
        self._steps_to_stop = 0
