"""Direct calls into pymunk's C functions, for the few operations inside physics loops.

pymunk's public properties wrap each C call in Python: a ``Vec2d`` is built for every read, every
write goes through a typing hook, and ``Space.step`` does bookkeeping for bodies added or removed
during the step and for post-step callbacks. For a task that steps a handful of bodies 50 times per
env step, that layer costs three to four times the C calls themselves. The functions here are the
same C functions pymunk calls (through its cffi module), taking raw handles from :func:`raw_space`
and :func:`raw_body`.

They are only valid where the skipped bookkeeping has nothing to do: no bodies or shapes added or
removed while stepping and no post-step callbacks (collision handlers are fine: Chipmunk calls
them from C). Readings have ``.x`` and ``.y`` like a ``Vec2d``. If pymunk's internals ever change,
the fallbacks below use the public API with the same signatures, only slower. Setting the
environment variable ``MARL_ENVS_PYMUNK_FALLBACK=1`` before import selects the fallbacks (the tests
use it to check that both paths play the same episodes).
"""

from __future__ import annotations

import os
from typing import Any

import pymunk


def _fast_path_available() -> bool:
    """Whether pymunk's cffi module and the raw handles are where this module expects them."""
    if os.environ.get("MARL_ENVS_PYMUNK_FALLBACK", "") not in ("", "0"):
        return False
    try:
        from pymunk._chipmunk import lib  # noqa: F401
    except ImportError:  # pragma: no cover - depends on pymunk's layout
        return False
    return hasattr(pymunk.Space(), "_space") and hasattr(pymunk.Body(body_type=pymunk.Body.KINEMATIC), "_body")


_FAST = _fast_path_available()

if _FAST:
    from pymunk._chipmunk import lib as _lib

    def raw_space(space: pymunk.Space) -> Any:
        """The handle the functions below take for ``space``."""
        return space._space

    def raw_body(body: pymunk.Body) -> Any:
        """The handle the functions below take for ``body``."""
        return body._body

    step = _lib.cpSpaceStep  # step(raw_space, dt)
    get_position = _lib.cpBodyGetPosition  # get_position(raw_body) -> .x, .y
    set_position = _lib.cpBodySetPosition  # set_position(raw_body, (x, y))
    get_velocity = _lib.cpBodyGetVelocity
    set_velocity = _lib.cpBodySetVelocity
    get_angle = _lib.cpBodyGetAngle
    set_angular_velocity = _lib.cpBodySetAngularVelocity

    def move_to_new_space(
        bodies: list[pymunk.Body], shapes: list[pymunk.Shape], source: Any, template: pymunk.Space, free_source: bool
    ) -> Any:
        """Take ``bodies`` and ``shapes`` out of the space ``source`` and into a new one; return its handle.

        The new space has ``template``'s gravity and collision slop and Chipmunk's other defaults, and
        gets the bodies, then the shapes, in the given order: the same C state as a new ``pymunk.Space``
        they are added to, without pymunk's per-object bookkeeping (which costs more than the rest of a
        short episode's reset). The pymunk objects still name the space they were created in. With
        ``free_source`` the old space (one this function made) is freed; release the last one with
        :func:`release_space`.
        """
        for shape in shapes:
            _lib.cpSpaceRemoveShape(source, shape._shape)
        for body in bodies:
            _lib.cpSpaceRemoveBody(source, body._body)
        if free_source:
            _lib.cpSpaceFree(source)
        space = _lib.cpSpaceNew()
        _lib.cpSpaceSetGravity(space, tuple(template.gravity))
        _lib.cpSpaceSetCollisionSlop(space, template.collision_slop)
        for body in bodies:
            _lib.cpSpaceAddBody(space, body._body)
        for shape in shapes:
            _lib.cpSpaceAddShape(space, shape._shape)
        return space

    def release_space(space: Any, bodies: list[pymunk.Body], shapes: list[pymunk.Shape]) -> None:
        """Free a space from :func:`move_to_new_space`, first taking its bodies and shapes out (so that
        pymunk, freeing them later, finds them in no space)."""
        for shape in shapes:
            if _lib.cpShapeGetSpace(shape._shape) == space:
                _lib.cpSpaceRemoveShape(space, shape._shape)
        for body in bodies:
            if _lib.cpBodyGetSpace(body._body) == space:
                _lib.cpSpaceRemoveBody(space, body._body)
        _lib.cpSpaceFree(space)

else:  # pragma: no cover - the public API, same signatures

    def raw_space(space: pymunk.Space) -> Any:
        return space

    def raw_body(body: pymunk.Body) -> Any:
        return body

    def step(space: pymunk.Space, dt: float) -> None:
        space.step(dt)

    def get_position(body: pymunk.Body) -> pymunk.Vec2d:
        return body.position

    def set_position(body: pymunk.Body, position: tuple[float, float]) -> None:
        body.position = position

    def get_velocity(body: pymunk.Body) -> pymunk.Vec2d:
        return body.velocity

    def set_velocity(body: pymunk.Body, velocity: tuple[float, float]) -> None:
        body.velocity = velocity

    def get_angle(body: pymunk.Body) -> float:
        return body.angle

    def set_angular_velocity(body: pymunk.Body, rate: float) -> None:
        body.angular_velocity = rate


def is_fast() -> bool:
    """True when the direct C calls are in use (False: the public-API fallbacks)."""
    return _FAST
