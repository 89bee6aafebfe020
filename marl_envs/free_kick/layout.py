"""Where the free kick starts: the drawn start positions, the checks that they fit, and test scenarios.

A layout is a dict: ``"ball": (x, y)``, ``"ball_velocity": (vx, vy)``, a pose ``(x, y, heading)`` for
``attacker_0``, ``attacker_1`` and ``defender``, and ``"goalkeeper_y"`` (the keeper stands on its line).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from marl_envs.core import validation
from marl_envs.core.geometry import Field
from marl_envs.core.soccer_field import HalfField
from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1, ATTACKERS, DEFENDER, KEEPER


@dataclass(frozen=True)
class StartLayout:
    """The start rules of the env's "Starting State" section, from its validated arguments.

    The ball rests at ``ball_start``; the defender stands ``defender_distance`` from it toward the
    goal's centre; attacker_0 ``kicker_distance`` from it at an angle drawn from
    ``kicker_angle_range``; attacker_1 on ``y = receiver_y`` at an x drawn from ``receiver_x_range``;
    the goalkeeper at the centre of its line. Everyone faces the ball.
    """

    field: HalfField
    robot_radius: float
    ball_radius: float
    kick_speed: float
    ball_start: tuple[float, float]
    defender_distance: float
    kicker_distance: float
    kicker_angle_range: tuple[float, float]
    receiver_y: float
    receiver_x_range: tuple[float, float]

    @cached_property
    def robot_area(self) -> Field:
        """Where a robot's centre can be."""
        return self.field.area.shrunk(self.robot_radius)

    @property
    def keeper_line(self) -> float:
        return self.field.goal_line_x - self.robot_radius

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        """A start layout with the kicker's angle and the receiver's x drawn from ``rng`` (in that order)."""
        beta = float(rng.uniform(*self.kicker_angle_range))
        receiver_x = float(rng.uniform(*self.receiver_x_range))
        bx, by = self.ball_start
        dx, dy = self._defender_start()
        rx, ry = receiver_x, self.receiver_y
        return {
            "ball": (bx, by),
            "ball_velocity": (0.0, 0.0),
            ATTACKER_0: self.kicker_pose(beta),
            ATTACKER_1: (rx, ry, math.atan2(by - ry, bx - rx)),
            DEFENDER: (dx, dy, math.atan2(by - dy, bx - dx)),
            "goalkeeper_y": 0.0,
        }

    def kicker_pose(self, beta: float) -> tuple[float, float, float]:
        """attacker_0's start pose at kicker angle ``beta``: ``kicker_distance`` from the ball, facing it."""
        bx, by = self.ball_start
        kx, ky = bx - self.kicker_distance * math.cos(beta), by + self.kicker_distance * math.sin(beta)
        return kx, ky, math.atan2(by - ky, bx - kx)

    def _defender_start(self) -> tuple[float, float]:
        bx, by = self.ball_start
        gx, gy = self.field.goal_centre
        to_goal = math.hypot(gx - bx, gy - by)
        ux, uy = (gx - bx) / to_goal, (gy - by) / to_goal
        return bx + self.defender_distance * ux, by + self.defender_distance * uy

    # -- checks at construction ---------------------------------------------------------------------
    def check(self) -> None:
        """Fail (ValueError naming the arguments) when the starting positions do not fit the field."""
        area = self.field.area
        bx, by = self.ball_start
        if not area.shrunk(self.ball_radius).contains(bx, by):
            raise ValueError(f"ball_start={self.ball_start!r} is not inside the half-field {area}")
        robots = self.robot_area
        for x in self.receiver_x_range:
            if not robots.contains(x, self.receiver_y):
                raise ValueError(
                    f"receiver_x_range={self.receiver_x_range!r}, receiver_y={self.receiver_y!r}: attacker_1 "
                    f"would start at ({x:g}, {self.receiver_y:g}), outside the area its centre may occupy {robots}"
                )
        if self.kicker_distance < self.robot_radius + self.ball_radius:
            raise ValueError(
                f"kicker_distance={self.kicker_distance!r} would put attacker_0 into the ball: expected at "
                f"least robot_radius + ball_radius = {self.robot_radius + self.ball_radius:g} m"
            )
        if self.defender_distance < self.robot_radius + self.ball_radius:
            raise ValueError(
                f"defender_distance={self.defender_distance!r} would put the defender into the ball: expected "
                f"at least robot_radius + ball_radius = {self.robot_radius + self.ball_radius:g} m"
            )
        self._check_starts_fit(robots)

    def _check_starts_fit(self, robots: Field) -> None:
        """Every start reset can draw lies on the field and clear of the other bodies.

        The kicker's start is an arc (``kicker_angle_range``) and the receiver's a segment
        (``receiver_x_range``): both are sampled densely (65 and 17 points) together with the fixed starts.
        """
        bx, by = self.ball_start
        defender = self._defender_start()
        keeper = (self.keeper_line, 0.0)
        low, high = self.kicker_angle_range
        kickers = [
            (bx - self.kicker_distance * math.cos(b), by + self.kicker_distance * math.sin(b))
            for b in np.linspace(low, high, 65)
        ]
        receivers = [(x, self.receiver_y) for x in np.linspace(*self.receiver_x_range, 17)]
        arguments = {
            "defender": "ball_start and defender_distance",
            ATTACKER_0: "ball_start, kicker_distance and kicker_angle_range",
            ATTACKER_1: "receiver_x_range and receiver_y",
        }
        for name, places in ((DEFENDER, [defender]), (ATTACKER_0, kickers)):
            for x, y in places:
                if not robots.contains(x, y):
                    raise ValueError(
                        f"{arguments[name]}: {name} would start at ({x:g}, {y:g}), outside the area its centre "
                        f"may occupy {robots}"
                    )
        starts = {DEFENDER: [defender], ATTACKER_0: kickers, ATTACKER_1: receivers, KEEPER: [keeper]}
        names = list(starts)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                gap = min(math.dist(p, q) for p in starts[a] for q in starts[b])
                if gap < 2 * self.robot_radius - 1e-9:
                    raise ValueError(
                        f"{arguments.get(a, 'the goalkeeper')} / {arguments.get(b, 'the goalkeeper')}: {a} and {b} "
                        f"could start {gap:.3g} m apart; robot centres must be at least {2 * self.robot_radius:g} m "
                        "apart"
                    )
            if a in (ATTACKER_1, KEEPER):
                gap = min(math.dist(p, (bx, by)) for p in starts[a])
                if gap < self.robot_radius + self.ball_radius - 1e-9:
                    raise ValueError(
                        f"{arguments.get(a, 'ball_start')}: {a} could start {gap:.3g} m from the ball; expected at "
                        f"least robot_radius + ball_radius = {self.robot_radius + self.ball_radius:g} m"
                    )

    # -- scenarios of reset(options={"scenario": ...}) ----------------------------------------------
    def scenario(self, options: Any) -> dict[str, Any]:
        """Validate the placements of ``reset(options={"scenario": {...}})``: the layout keys they set."""
        if not isinstance(options, dict):
            raise TypeError(f"reset option 'scenario' must be a dict, got {type(options).__name__}")
        shapes = {"ball": 2, "ball_velocity": 2, ATTACKER_0: 3, ATTACKER_1: 3, DEFENDER: 3, "goalkeeper_y": 0}
        unknown = [key for key in options if key not in shapes]
        if unknown:
            raise ValueError(f"unknown scenario key(s) {unknown}; expected keys among {sorted(shapes)}")
        layout: dict[str, Any] = {}
        for key, value in options.items():
            n = shapes[key]
            if n == 0:
                layout[key] = validation.check_number(f"scenario key {key!r}", value)
                if abs(layout[key]) > self.field.goal_width / 2:
                    raise ValueError(
                        f"scenario key 'goalkeeper_y'={value!r}: expected a y between the posts, "
                        f"|y| <= {self.field.goal_width / 2:g} m"
                    )
                continue
            if not isinstance(value, tuple | list | np.ndarray) or len(value) != n:
                raise ValueError(f"scenario key {key!r}={value!r}: expected {n} numbers")
            layout[key] = tuple(validation.check_number(f"scenario key {key!r}[{i}]", v) for i, v in enumerate(value))
            if key == "ball_velocity" and math.hypot(*layout[key]) > self.kick_speed:
                raise ValueError(
                    f"scenario key 'ball_velocity'={value!r}: speed {math.hypot(*layout[key]):g} m/s is above "
                    f"kick_speed={self.kick_speed:g} m/s, the fastest start the observation bounds allow for"
                )
            if key in (ATTACKER_0, ATTACKER_1, DEFENDER) and not self.robot_area.contains(*layout[key][:2]):
                raise ValueError(f"scenario key {key!r}={value!r}: the robot's centre must lie in {self.robot_area}")
            if key == "ball" and not self.field.area.contains(*layout[key]):
                raise ValueError(f"scenario key 'ball'={value!r}: the ball must start inside {self.field.area}")
        return layout

    def check_no_overlap(self, layout: dict[str, Any]) -> None:
        """A scenario must not start with bodies inside each other (the projections assume it)."""
        centres = {name: layout[name][:2] for name in (*ATTACKERS, DEFENDER)}
        centres[KEEPER] = (self.keeper_line, layout["goalkeeper_y"])
        names = list(centres)
        for i, a in enumerate(names):
            gap = math.dist(centres[a], layout["ball"])
            if gap < self.robot_radius + self.ball_radius - 1e-9:
                raise ValueError(f"scenario: {a} at {centres[a]} overlaps the ball at {layout['ball']}")
            for b in names[i + 1 :]:
                if math.dist(centres[a], centres[b]) < 2 * self.robot_radius - 1e-9:
                    raise ValueError(
                        f"scenario: {a} at {centres[a]} and {b} at {centres[b]} overlap: robot centres must be "
                        f"at least {2 * self.robot_radius:g} m apart"
                    )
