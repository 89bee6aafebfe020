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
      target (the smaller detour), instead of straight at the target; a target that itself lies inside
      the inflated disc is approached directly (the robots then meet, and the physics resolves it);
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
        dx, dy = tx - px, ty - py
        seg2 = dx * dx + dy * dy
        r = self.clearance
        r2 = r * r
        best = None  # (distance along the path, obstacle) of the first obstacle that blocks the path
        for ox, oy in obstacles:
            wx, wy = ox - px, oy - py
            if (tx - ox) ** 2 + (ty - oy) ** 2 <= r2:
                continue  # the target is inside the inflated disc: go straight, the robots meet
            s = (wx * dx + wy * dy) / seg2 if seg2 > 0.0 else 0.0
            s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
            cx, cy = px + s * dx - ox, py + s * dy - oy
            if cx * cx + cy * cy < r2 and (best is None or s < best[0]):
                best = (s, wx, wy)
        if best is None:
            return dx, dy
        _, wx, wy = best
        # Turn toward the side of the line robot -> obstacle on which the target lies.
        side = 1.0 if wx * dy - wy * dx >= 0.0 else -1.0
        dist2 = wx * wx + wy * wy
        if dist2 <= r2:
            # Already inside the inflated disc (the other robot came close): slide along its edge.
            return -side * wy, side * wx
        dist = math.sqrt(dist2)
        sin_a = r / dist
        cos_a = math.sqrt(1.0 - sin_a * sin_a)
        ux, uy = wx / dist, wy / dist
        return cos_a * ux - side * sin_a * uy, side * sin_a * ux + cos_a * uy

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
        hx, hy = self.heading(px, py, tx, ty, obstacles)
        norm = math.hypot(hx, hy)
        if norm > 1e-12:
            speed = min(self.max_speed, math.sqrt(2.0 * self.max_accel * math.hypot(tx - px, ty - py)))
            gain = speed / norm
            desired_x, desired_y = hx * gain, hy * gain
        else:
            desired_x = desired_y = 0.0
        dvx, dvy = desired_x - vx, desired_y - vy
        change = math.hypot(dvx, dvy)
        limit = self.max_accel * dt
        if change > limit:
            scale = limit / change
            dvx, dvy = dvx * scale, dvy * scale
        return vx + dvx, vy + dvy
