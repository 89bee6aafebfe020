"""Drawing the circle task: the field, the circle, the attacker's action line, the robots with their trails,
velocities and targets, a header with the legend, the clock and the step, and at the end the outcome."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from marl_envs.core.geometry import Field
from marl_envs.reach_circle.env import ATTACKER, DEFENDER, REACHED, TIMEOUT

COLOURS = {
    "background": (24, 96, 40),
    "wall": (230, 230, 230),
    "circle": (250, 210, 60),
    ATTACKER: (220, 60, 50),
    DEFENDER: (50, 110, 230),
    "target": (255, 255, 255),
    "header": (20, 24, 28),
    "text": (245, 245, 245),
}


class CirclePainter:
    """Draws frames of :class:`~marl_envs.reach_circle.env.ReachCircleEnv` with a
    :class:`marl_envs.core.rendering.Renderer`, made on the first frame (pygame loads only then)."""

    header_m = 0.3  # a strip above the field for the legend and the clock, so they hide no play

    def __init__(
        self, field: Field, circle_radius: float, robot_radius: float, max_cycles: int, render_mode: str, fps: float
    ) -> None:
        self.field = field
        self.circle_radius = circle_radius
        self.robot_radius = robot_radius
        self.max_cycles = max_cycles
        self.render_mode = render_mode
        self.fps = fps
        self._renderer: Any = None

    def draw(
        self,
        now: Sequence[float],
        line: Sequence[tuple[float, float]],
        points: Sequence[tuple[float, float]],
        trails: Mapping[str, Sequence[tuple[float, float]]],
        targets: Mapping[str, tuple[float, float]],
        time: float,
        steps: int,
        ended: str | None,
    ) -> np.ndarray | None:
        """One frame of the world ``now`` (``ax, ay, avx, avy, dx, dy, dvx, dvy``): the action line's two
        ends ``line`` and its ``points``, each robot's trail and target, the clock at ``time`` s and step
        ``steps``, and the banner of the outcome ``ended`` (``"reached"``/``"timeout"``, None while live)."""
        if self._renderer is None:
            from marl_envs.core.rendering import Renderer

            f = self.field
            self._renderer = Renderer(
                Field(f.x_min, f.x_max, f.y_min, f.y_max + self.header_m),
                self.render_mode,
                pixels_per_metre=120,
                fps=self.fps,
                caption="reach_circle_v0",
            )
        r = self._renderer
        r.clear(COLOURS["background"])
        r.rect(self.field, COLOURS["wall"], width_m=0.03)
        r.disc(0.0, 0.0, self.circle_radius, COLOURS["circle"])
        r.line(line[0], line[1], COLOURS["target"], width_m=0.008)
        for px, py in points:
            r.disc(px, py, 0.02, COLOURS["target"])
        for agent, (x, y, vx, vy) in ((ATTACKER, now[:4]), (DEFENDER, now[4:])):
            r.polyline(trails[agent], COLOURS[agent], width_m=0.015)
            r.disc(x, y, self.robot_radius, COLOURS[agent])
            r.arrow((x, y), (0.25 * vx, 0.25 * vy), COLOURS["target"])
            if agent in targets:
                tx, ty = targets[agent]
                r.disc(tx, ty, 0.035, COLOURS[agent], width_m=0.01)
        strip = round(self.header_m * r.scale)
        r.fill_px((0, 0, r.size[0], strip), COLOURS["header"])
        legend = [(ATTACKER, COLOURS[ATTACKER]), (DEFENDER, COLOURS[DEFENDER]), ("circle", COLOURS["circle"])]
        right = r.legend(legend, 8, strip // 2, size_px=18, color=COLOURS["text"])
        r.text_px("rings: targets", right + 14, strip // 2, COLOURS["text"], size_px=15, anchor="midleft")
        clock = f"t = {time:.2f} s   step {steps}/{self.max_cycles}"
        r.text_px(clock, r.size[0] - 8, strip // 2, COLOURS["text"], size_px=18, anchor="midright")
        if ended == REACHED:
            r.banner(REACHED, f"the attacker reached the circle after {time:.2f} s", at=0.8)
        elif ended is not None:
            r.banner(TIMEOUT, f"the defender kept the attacker out for {time:.2f} s", at=0.8)
        return r.finish()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
