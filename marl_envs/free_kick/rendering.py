"""Drawing the free kick: the half-field, the robots with their kick zones, the ball, a header with the
clock, the step and who is who, and at the end a banner with the outcome."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from marl_envs.core.geometry import Field
from marl_envs.core.soccer_field import HalfField
from marl_envs.free_kick.record import BALL_AT, POSE_AT, State
from marl_envs.free_kick.roles import (
    ATTACKER_0,
    ATTACKER_1,
    ATTACKERS,
    DEFENDER,
    DEFENDER_TOUCH,
    GOAL,
    KEEPER,
    KEEPER_TOUCH,
    OUT,
    ROBOTS,
    TIMEOUT,
)

COLOURS = {
    "grass": (30, 110, 50),
    "line": (235, 235, 235),
    "goal": (200, 200, 200),
    ATTACKER_0: (225, 60, 50),
    ATTACKER_1: (245, 140, 40),
    DEFENDER: (50, 100, 230),
    KEEPER: (120, 200, 240),
    "ball": (250, 250, 250),
    "ball_edge": (20, 20, 20),
    "zone": (255, 230, 120),
    "text": (255, 255, 255),
    "header": (20, 24, 28),
}

# The banner's second line, per outcome.
_HOW = {
    GOAL: "the attackers scored",
    OUT: "the ball left the field",
    DEFENDER_TOUCH: "the defender reached the ball",
    KEEPER_TOUCH: "the goalkeeper reached the ball",
    TIMEOUT: "time ran out",
}


class FreeKickPainter:
    """Draws :data:`~marl_envs.free_kick.record.State` tuples (see :meth:`draw`) with a
    :class:`marl_envs.core.rendering.Renderer`, made on the first frame (pygame loads only then)."""

    def __init__(
        self,
        field: HalfField,
        robot_radius: float,
        ball_radius: float,
        kick_reach: float,
        kick_cone: float,
        max_steps: int,
        render_mode: str,
        fps: float,
    ) -> None:
        self.field = field
        self.robot_radius = robot_radius
        self.ball_radius = ball_radius
        self.kick_reach = kick_reach
        self.kick_cone = kick_cone
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.fps = fps
        self._renderer: Any = None

    def _renderer_for(self) -> Any:
        if self._renderer is None:
            from marl_envs.core.rendering import Renderer

            f = self.field
            view = Field(-0.3, f.length + f.goal_depth + 0.2, -f.width / 2 - 0.3, f.width / 2 + 0.5)
            self._renderer = Renderer(view, self.render_mode, pixels_per_metre=80, fps=self.fps, caption="free_kick_v0")
        return self._renderer

    def draw(
        self,
        s: State,
        time: float,
        step: int,
        labels: dict[str, str],
        ended: tuple[str, float] | None = None,
    ) -> np.ndarray | None:
        """One frame of the world ``s`` at ``time`` s (time step ``step``), each attacker labelled with
        ``labels[agent]`` (its macro action); ``ended = (outcome, end time)`` adds the outcome banner.
        Returns the ``rgb_array`` frame, or None in ``"human"`` mode."""
        r = self._renderer_for()
        f = self.field
        r.clear(COLOURS["grass"])
        r.rect(f.area, COLOURS["line"], width_m=0.05)
        # Centre circle (its half on this side) and the goal.
        arc = [(0.75 * math.cos(a), 0.75 * math.sin(a)) for a in np.linspace(-math.pi / 2, math.pi / 2, 33)]
        r.polyline(arc, COLOURS["line"], width_m=0.05)
        g = f.goal_box
        r.polyline(
            [(g.x_min, g.y_min), (g.x_max, g.y_min), (g.x_max, g.y_max), (g.x_min, g.y_max)], COLOURS["goal"], 0.03
        )
        for px, py in (f.left_post, f.right_post):
            r.disc(px, py, f.post_radius, COLOURS["line"])
        radius = self.robot_radius
        for name in ROBOTS:
            i = POSE_AT[name]
            x, y, heading = s[i], s[i + 1], s[i + 2]
            if name in ATTACKERS:
                self._draw_kick_zone(r, x, y, heading)
            r.disc(x, y, radius, COLOURS[name])
            r.line((x, y), (x + radius * math.cos(heading), y + radius * math.sin(heading)), COLOURS["text"], 0.03)
            if name in ATTACKERS:
                label = f"{name[-1]} {labels.get(name, '')}"
                r.text(label, x - radius, y + radius + 0.25, COLOURS["text"], size_px=18)
        bx, by, bvx, bvy = s[BALL_AT : BALL_AT + 4]
        r.arrow((bx, by), (0.3 * bvx, 0.3 * bvy), COLOURS["ball"], width_m=0.02)
        r.disc(bx, by, self.ball_radius + 0.015, COLOURS["ball_edge"])
        r.disc(bx, by, self.ball_radius, COLOURS["ball"])
        # The header (the strip above the field): the clock and the step, then who is who.
        strip = round((r.view.y_max - f.area.y_max) * r.scale) - 4
        r.fill_px((0, 0, r.size[0], strip), COLOURS["header"])
        r.text_px(f"t = {time:.1f} s   step {step}/{self.max_steps}", 6, 3, COLOURS["text"], size_px=18)
        r.text_px("label: attacker, macro action", r.size[0] - 6, 4, COLOURS["text"], size_px=14, anchor="topright")
        names = {KEEPER: "goalkeeper"}
        legend = [(names.get(name, name), COLOURS[name]) for name in ROBOTS] + [("ball", COLOURS["ball"])]
        r.legend(legend, 6, strip - 9, size_px=15, color=COLOURS["text"])
        if ended is not None:
            outcome, end_time = ended
            r.banner(outcome.replace("_", " "), f"{_HOW.get(outcome, '')} after {end_time:.1f} s", at=0.85)
        return r.finish()

    def _draw_kick_zone(self, r: Any, x: float, y: float, heading: float) -> None:
        inner, outer = self.robot_radius, self.robot_radius + self.kick_reach
        angles = np.linspace(heading - self.kick_cone, heading + self.kick_cone, 9)
        edge = [(x + outer * math.cos(a), y + outer * math.sin(a)) for a in angles]
        start = (x + inner * math.cos(angles[0]), y + inner * math.sin(angles[0]))
        end = (x + inner * math.cos(angles[-1]), y + inner * math.sin(angles[-1]))
        r.polyline([start, *edge, end], COLOURS["zone"], width_m=0.015)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
