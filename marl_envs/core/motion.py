"""Robot motion models: the navigation module the robots run below the learner.

The learner names a target point; the navigation module turns it into a velocity command at every
physics step, limited in speed and in acceleration, and steers around the other robots. Everything here
is plain floats on purpose: it runs several times per env step, and numpy's per-call overhead on
two-element vectors would dominate the step time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class HolonomicNavigator:
    """Speed- and acceleration-limited go-to-point control for a holonomic robot, with avoidance.

    At every physics step of length ``dt``:

    * the desired speed along the path is ``min(max_speed, sqrt(2 * max_accel * distance_to_target))``,
      the fastest speed from which the robot can still brake to a stop at the target;
    * if the straight segment to the target passes within ``clearance`` of an obstacle's centre, the
      robot heads for the point where its tangent to that inflated disc touches it, on the side of the
      target (the smaller detour), instead of straight at the target;
    * the rule has no exception: a target that lies inside an obstacle's inflated disc is replaced by the
      nearest point of that disc's edge, approached around the disc like any other target, never through
      it. (Letting a robot drive straight into the other one makes body-blocking unbeatable: the
      defender then simply parks on the attacker's line, and latency stops mattering.)
    * the velocity command moves from the robot's current velocity toward the desired one by at most
      ``max_accel * dt``: no teleporting and no instant stops.

    Args:
        max_speed: speed limit, m/s.
        max_accel: acceleration limit, m/s^2.
        clearance: distance between centres below which a path counts as blocked, metres
            (for two discs of radius r with a safety margin: ``2 * r + margin``).
    """

    def __init__(self, max_speed: float, max_accel: float, clearance: float) -> None:
        if max_speed <= 0 or max_accel <= 0:
            raise ValueError(f"max_speed and max_accel must be positive, got {max_speed}, {max_accel}")
        if clearance < 0:
            raise ValueError(f"clearance must be non-negative, got {clearance}")
        self.max_speed = max_speed
        self.max_accel = max_accel
        self.clearance = clearance

    def heading(
        self, px: float, py: float, tx: float, ty: float, obstacles: Sequence[tuple[float, float]]
    ) -> tuple[float, float]:
        """The direction to move in (not normalised): straight at the target or along a tangent."""
        tx, ty = self._reachable(px, py, tx, ty, obstacles)
        return self._heading(px, py, tx, ty, obstacles)

    def _reachable(
        self, px: float, py: float, tx: float, ty: float, obstacles: Sequence[tuple[float, float]]
    ) -> tuple[float, float]:
        """The target, moved out of every obstacle's inflated disc it lies in (see :func:`_outside`)."""
        for ox, oy in obstacles:
            tx, ty = _outside(tx, ty, ox, oy, px, py, self.clearance)
        return tx, ty

    def _heading(
        self, px: float, py: float, tx: float, ty: float, obstacles: Sequence[tuple[float, float]]
    ) -> tuple[float, float]:
        """:meth:`heading` for a target already outside every inflated disc."""
        dx, dy = tx - px, ty - py
        r2 = self.clearance * self.clearance
        first = None  # (fraction along the path, obstacle offset) of the first obstacle in the way
        for ox, oy in obstacles:
            s = _blocking(px, py, dx, dy, ox, oy, r2)
            if s is not None and (first is None or s < first[0]):
                first = (s, ox - px, oy - py)
        if first is None:
            return dx, dy
        return _tangent(first[1], first[2], dx, dy, self.clearance)

    def command(
        self,
        px: float,
        py: float,
        vx: float,
        vy: float,
        tx: float,
        ty: float,
        dt: float,
        obstacles: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float]:
        """The velocity command for one physics step of ``dt`` seconds toward target ``(tx, ty)``."""
        tx, ty = self._reachable(px, py, tx, ty, obstacles)  # the speed profile aims at this point too
        hx, hy = self._heading(px, py, tx, ty, obstacles)
        return self._accelerate(px, py, vx, vy, tx, ty, hx, hy, dt)

    def command_one(
        self, px: float, py: float, vx: float, vy: float, tx: float, ty: float, dt: float, ox: float, oy: float
    ) -> tuple[float, float]:
        """:meth:`command` with exactly one obstacle at ``(ox, oy)``: the hot path of 1v1 tasks.

        Same result as ``command(..., obstacles=[(ox, oy)])``; the blocking test is inlined because this
        runs twice per physics step.
        """
        r = self.clearance
        r2 = r * r
        if (tx - ox) ** 2 + (ty - oy) ** 2 <= r2:
            tx, ty = _outside(tx, ty, ox, oy, px, py, r)
        dx, dy = tx - px, ty - py
        hx, hy = dx, dy
        seg2 = dx * dx + dy * dy
        s = ((ox - px) * dx + (oy - py) * dy) / seg2 if seg2 > 0.0 else 0.0
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        cx, cy = px + s * dx - ox, py + s * dy - oy
        if cx * cx + cy * cy < r2:
            hx, hy = _tangent(ox - px, oy - py, dx, dy, r)
        return self._accelerate(px, py, vx, vy, tx, ty, hx, hy, dt)

    def _accelerate(
        self, px: float, py: float, vx: float, vy: float, tx: float, ty: float, hx: float, hy: float, dt: float
    ) -> tuple[float, float]:
        """Move the velocity toward speed-profile speed along ``(hx, hy)`` by at most ``max_accel * dt``."""
        norm = math.sqrt(hx * hx + hy * hy)
        if norm > 1e-12:
            distance = math.sqrt((tx - px) ** 2 + (ty - py) ** 2)
            speed = math.sqrt(2.0 * self.max_accel * distance)
            if speed > self.max_speed:
                speed = self.max_speed
            gain = speed / norm
            dvx, dvy = hx * gain - vx, hy * gain - vy
        else:
            dvx, dvy = -vx, -vy
        change2 = dvx * dvx + dvy * dvy
        limit = self.max_accel * dt
        if change2 > limit * limit:
            scale = limit / math.sqrt(change2)
            dvx, dvy = dvx * scale, dvy * scale
        return vx + dvx, vy + dvy


def _blocking(px: float, py: float, dx: float, dy: float, ox: float, oy: float, r2: float) -> float | None:
    """Where along the segment p -> t (a fraction in [0, 1]) an obstacle blocks it, or None.

    The segment is blocked when it passes within sqrt(r2) of the obstacle's centre (a target inside that
    inflated disc has already been moved to its edge by :func:`_outside`).
    """
    seg2 = dx * dx + dy * dy
    s = ((ox - px) * dx + (oy - py) * dy) / seg2 if seg2 > 0.0 else 0.0
    s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
    cx, cy = px + s * dx - ox, py + s * dy - oy
    return s if cx * cx + cy * cy < r2 else None


# The edge point is put this much (relative) outside the inflated disc, so that the segment ending there
# does not count as passing within the clearance through rounding.
_EDGE = 1.0 + 1e-9


def _outside(tx: float, ty: float, ox: float, oy: float, px: float, py: float, r: float) -> tuple[float, float]:
    """The target, or, if it lies inside the disc of radius ``r`` about ``(ox, oy)``, that disc's edge point
    nearest to it (toward the robot at ``(px, py)`` when the target is the disc's very centre)."""
    wx, wy = tx - ox, ty - oy
    dist2 = wx * wx + wy * wy
    if dist2 > r * r:
        return tx, ty
    if dist2 < 1e-24:
        wx, wy = px - ox, py - oy
        dist2 = wx * wx + wy * wy
        if dist2 < 1e-24:
            wx, wy, dist2 = 1.0, 0.0, 1.0  # robot, obstacle and target coincide: any edge point will do
    scale = r * _EDGE / math.sqrt(dist2)
    return ox + wx * scale, oy + wy * scale


def _tangent(wx: float, wy: float, dx: float, dy: float, r: float) -> tuple[float, float]:
    """The unit direction tangent to the disc of radius ``r`` at offset ``w``, on the target's side.

    ``w`` is the obstacle's centre and ``d`` the target, both relative to the robot.
    """
    # Turn toward the side of the line robot -> obstacle on which the target lies.
    side = 1.0 if wx * dy - wy * dx >= 0.0 else -1.0
    dist2 = wx * wx + wy * wy
    if dist2 <= r * r:
        # Already inside the inflated disc (the other robot came close): slide along its edge.
        return -side * wy, side * wx
    dist = math.sqrt(dist2)
    sin_a = r / dist
    cos_a = math.sqrt(1.0 - sin_a * sin_a)
    ux, uy = wx / dist, wy / dist
    return cos_a * ux - side * sin_a * uy, side * sin_a * ux + cos_a * uy
