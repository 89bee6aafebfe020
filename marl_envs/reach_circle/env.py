"""The adversarial circle task: an attacker tries to reach a circle, a defender tries to block it."""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from marl_envs.core import pymunk_fast, validation
from marl_envs.core.geometry import Field
from marl_envs.core.latency import DelayLine
from marl_envs.core.motion import HolonomicNavigator
from marl_envs.core.replay import ReplayCopy
from marl_envs.core.world import World

ATTACKER, DEFENDER = "attacker", "defender"
REACHED, TIMEOUT = "reached", "timeout"  # infos[agent]["outcome"] on the last step
NUM_POINTS = 7  # the discrete action's points on the action line
CENTRE_POINT = NUM_POINTS // 2
_LINE_POSITIONS = tuple((k - CENTRE_POINT) / CENTRE_POINT for k in range(NUM_POINTS))  # in [-1, 1]

# A frame of the world: (ax, ay, avx, avy, dx, dy, dvx, dvy), world coordinates.
WorldFrame = tuple[float, float, float, float, float, float, float, float]


def action_point(ax: float, ay: float, position: float) -> tuple[float, float]:
    """The point named by ``position`` in [-1, 1] on the action line of an attacker seen at ``(ax, ay)``.

    The line passes through the circle's centre (the origin), perpendicular to the centre-to-attacker
    direction, and is ``3 d`` long for an attacker at distance ``d``; -1 and 1 are its ends, 0 the
    centre. The discrete action ``k`` is ``position = (k - 3) / 3``: the point ``(k - 3) * (d / 2) * u``
    with ``u`` the centre-to-attacker direction turned 90 degrees counter-clockwise.
    """
    # u * (1.5 d) = (-ay, ax) * 1.5: the distance d cancels out of the unit vector.
    return -1.5 * position * ay, 1.5 * position * ax


class ReachCircleEnv(ReplayCopy, ParallelEnv):
    """## Description

    Two small-size-league robots on a walled 4.9 m x 3.4 m field. The **attacker** tries to get its
    centre inside a circle of radius 0.25 m at the middle of the field; the **defender** tries to stop
    it. Neither learner drives wheels: each names a target point, and a navigation module below it
    (speed- and acceleration-limited, with obstacle avoidance) drives the robot there for the 0.1 s
    decision period. The control loop has 0.1 s latency, realised here as each agent seeing its own
    state exactly and its opponent's state as it was 0.1 s ago; the navigation, too, steers around the
    opponent where the robot sees it. That is what makes faking possible: an attacker that changes
    direction suddenly beats a blocker with latency, never without.

    ## Action Space

    ``Discrete(7)`` for both agents. For an attacker at distance ``d`` from the centre, action ``k`` names
    the point ``centre + (k - 3) * (d / 2) * u``, ``u`` the unit vector perpendicular to the
    centre-to-attacker direction (counter-clockwise): seven points on a line of length ``3 d`` through
    the centre. The attacker drives to the named point; the defender drives to the midpoint between the
    attacker and the named point. Each agent builds the points from its own view, so the defender's
    line uses the attacker's delayed position. A target outside the field is clamped into the field
    shrunk by the robot radius (the only clipping the env does). The target is fixed at the decision
    and held for the whole period.

    With ``continuous_actions=True`` the space is ``Box(-1, 1, (1,), float32)``: a position along the same
    line, -1 and 1 its ends, so that ``k`` corresponds to ``(k - 3) / 3``.

    ## Observation Space

    ``Box(7)``, float32, in a frame rotated about the centre so that the attacker, as this agent sees
    it, lies on the positive x axis (the task is symmetric under rotation):

    | Num | Observation                                   | Min     | Max     | Unit |
    |-----|-----------------------------------------------|---------|---------|------|
    | 0   | attacker distance to the centre               | 0       | D       | m    |
    | 1   | attacker radial velocity (away from centre)   | -vmax   | vmax    | m/s  |
    | 2   | attacker tangential velocity (along ``u``)    | -vmax   | vmax    | m/s  |
    | 3   | defender x                                    | -D      | D       | m    |
    | 4   | defender y                                    | -D      | D       | m    |
    | 5   | defender vx                                   | -vmax   | vmax    | m/s  |
    | 6   | defender vy                                   | -vmax   | vmax    | m/s  |

    ``D`` is the half-diagonal of the field (2.98 m by default) and ``vmax`` is ``max_speed``. The agent's
    own entries are current; the opponent's are ``latency`` seconds old. ``obs_mode="global"`` gives the
    world-frame ``[ax, ay, avx, avy, dx, dy, dvx, dvy]`` instead (x in ±2.45 m, y in ±1.7 m, velocities in
    ±vmax by default), under the same latency rule. :meth:`state` returns the current, undelayed global
    8 values.

    ## Rewards

    +1 to the attacker and -1 to the defender on the step where the attacker's centre enters the
    circle; 0 everywhere else. Learners discount per second of ``infos[agent]["time"]`` (the paper used
    0.8 per second).

    ## Starting State

    The attacker at distance ``start_distance + circle_radius`` (1.25 m) from the centre, at a radial
    angle drawn uniformly from the seeded RNG; the defender half-way between the attacker and the centre;
    both at rest.

    ## Episode End

    * Termination: the attacker's centre is inside the circle. This is checked every frame, so the
      last step can be shorter than 0.1 s (``infos[agent]["dt"]`` says how long it was).
    * Truncation: ``max_time`` seconds (10 s, 100 decisions) have passed.

    ``infos[agent]`` holds ``time`` (seconds since reset), ``dt`` (seconds this step lasted) and
    ``outcome``: ``"reached"`` or ``"timeout"`` on the episode's last step, None before.

    ``reset(seed=None, options=None)``: ``seed`` is None or a non-negative integer; the env has no reset
    options (a non-empty ``options`` is refused). A refused reset changes nothing.

    ## Arguments

    | Argument              | Default      | Meaning                                                         |
    |-----------------------|--------------|-----------------------------------------------------------------|
    | `field_size`          | (4.9, 3.4)   | walled field width and height, m                                |
    | `circle_radius`       | 0.25         | radius of the goal circle, m                                    |
    | `robot_radius`        | 0.09         | robot disc radius, m                                            |
    | `max_speed`           | 2.0          | speed limit, m/s                                                |
    | `max_accel`           | 3.0          | acceleration limit, m/s^2                                       |
    | `margin`              | 0.05         | avoidance clearance beyond touching (2 r + margin), m           |
    | `latency`             | 0.1          | control latency, s; a multiple of the frame time                |
    | `frame_rate`          | 30           | vision frames per second                                        |
    | `frames_per_decision` | 3            | frames per env step (0.1 s)                                     |
    | `substeps`            | 1            | physics steps per frame                                         |
    | `start_distance`      | 1.0          | attacker's starting distance from the circle's edge, m          |
    | `max_time`            | 10.0         | truncation time, s; a multiple of the decision period           |
    | `max_cycles`          | None         | truncation in decisions instead (PettingZoo's convention)       |
    | `continuous_actions`  | False        | ``Box(-1, 1, (1,))`` actions instead of ``Discrete(7)``         |
    | `obs_mode`            | "rotated"    | "rotated" (7 values) or "global" (8 values)                     |
    | `render_mode`         | None         | None, "rgb_array" or "human"                                    |
    | `render_fps`          | None         | human window rate; None plays in real time                      |

    ```python
    from marl_envs import reach_circle_v0
    env = reach_circle_v0.parallel_env(latency=0.0, continuous_actions=True)
    ```

    ## Version History

    * v0: initial release.
    """

    metadata = {
        "name": "reach_circle_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        field_size: tuple[float, float] = (4.9, 3.4),
        circle_radius: float = 0.25,
        robot_radius: float = 0.09,
        max_speed: float = 2.0,
        max_accel: float = 3.0,
        margin: float = 0.05,
        latency: float = 0.1,
        frame_rate: int = 30,
        frames_per_decision: int = 3,
        substeps: int = 1,
        start_distance: float = 1.0,
        max_time: float = 10.0,
        max_cycles: int | None = None,
        continuous_actions: bool = False,
        obs_mode: str = "rotated",
        render_mode: str | None = None,
        render_fps: float | None = None,
    ) -> None:
        self._remember_construction(locals())  # for copies and pickling (see marl_envs.core.replay)
        if not (isinstance(field_size, tuple | list) and len(field_size) == 2):
            raise ValueError(f"field_size must be (width, height) in metres, got {field_size!r}")
        width = validation.check_positive("field_size[0] (width)", field_size[0])
        height = validation.check_positive("field_size[1] (height)", field_size[1])
        self.field = Field.centred(width, height)
        self.circle_radius = validation.check_positive("circle_radius", circle_radius)
        self.robot_radius = validation.check_positive("robot_radius", robot_radius)
        self.max_speed = validation.check_positive("max_speed", max_speed)
        self.max_accel = validation.check_positive("max_accel", max_accel)
        self.margin = validation.check_non_negative("margin", margin)
        self.frame_rate = validation.check_count("frame_rate", frame_rate)
        self.frames_per_decision = validation.check_count("frames_per_decision", frames_per_decision)
        self.substeps = validation.check_count("substeps", substeps)
        self.frame_time = 1.0 / self.frame_rate  # seconds per vision frame
        self.decision_period = self.frames_per_decision * self.frame_time  # seconds per env step
        self.latency = validation.check_non_negative("latency", latency)
        self.latency_frames = validation.check_multiple("latency", self.latency, self.frame_time, "frame time")
        self.start_distance = validation.check_positive("start_distance", start_distance)
        start_radius = self.start_distance + self.circle_radius
        room = min(width, height) / 2 - self.robot_radius
        if start_radius > room:
            raise ValueError(
                f"start_distance={start_distance!r}: the attacker would start {start_radius:g} m from the "
                f"centre, but the field only has room for {room:g} m (half its smaller side less the robot)"
            )
        if max_cycles is not None:
            self.max_cycles = validation.check_count("max_cycles", max_cycles)
            self.max_time = self.max_cycles * self.decision_period
        else:
            self.max_time = validation.check_positive("max_time", max_time)
            self.max_cycles = validation.check_multiple(
                "max_time", self.max_time, self.decision_period, "decision period"
            )
        if self.latency > self.max_cycles * self.decision_period:
            # The frame history holds latency/frame_time frames: a latency beyond the episode means nothing
            # and would only allocate it.
            raise ValueError(
                f"latency={latency!r} s is longer than the episode ({self.max_cycles * self.decision_period:g} s); "
                "expected at most that"
            )
        if not isinstance(continuous_actions, bool):
            raise TypeError(f"continuous_actions must be True or False, got {continuous_actions!r}")
        self.continuous_actions = continuous_actions
        self.obs_mode = validation.check_choice("obs_mode", obs_mode, ("rotated", "global"))
        if render_mode is not None:
            validation.check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.render_fps = (
            1.0 / self.decision_period if render_fps is None else validation.check_positive("render_fps", render_fps)
        )

        self.possible_agents = [ATTACKER, DEFENDER]
        self.agents: list[str] = []
        self._arena = self.field.shrunk(self.robot_radius)  # where a robot's centre can be
        self._navigator = HolonomicNavigator(
            self.max_speed, self.max_accel, clearance=2 * self.robot_radius + self.margin
        )
        self._action_spaces = {
            agent: spaces.Box(-1.0, 1.0, (1,), np.float32) if continuous_actions else spaces.Discrete(NUM_POINTS)
            for agent in self.possible_agents
        }
        observation_space = self._make_observation_space()
        self._observation_spaces = {agent: observation_space for agent in self.possible_agents}
        self.state_space = self._global_space()
        self.np_random, _ = seeding.np_random(None)
        self._history: DelayLine[WorldFrame] = DelayLine(self.latency_frames)
        self._world = World(self.field)
        self._attacker = self._world.add_robot(self.robot_radius)
        self._defender = self._world.add_robot(self.robot_radius)
        self._attacker_handle = pymunk_fast.raw_body(self._attacker.body)
        self._defender_handle = pymunk_fast.raw_body(self._defender.body)
        self._painter: Any = None  # a CirclePainter, made at the first frame
        self._trails: dict[str, deque[tuple[float, float]]] = {}
        self._targets: dict[str, tuple[float, float]] = {}
        self._steps = 0
        self._time = 0.0

    # -- spaces -------------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._action_spaces[agent]

    def _make_observation_space(self) -> spaces.Box:
        if self.obs_mode == "global":
            return self._global_space()
        reach, v = self.field.half_diagonal, self.max_speed
        low = np.array([0.0, -v, -v, -reach, -reach, -v, -v], dtype=np.float32)
        high = np.array([reach, v, v, reach, reach, v, v], dtype=np.float32)
        return spaces.Box(low, high, dtype=np.float32)

    def _global_space(self) -> spaces.Box:
        f, v = self.field, self.max_speed
        low = np.array([f.x_min, f.y_min, -v, -v] * 2, dtype=np.float32)
        high = np.array([f.x_max, f.y_max, v, v] * 2, dtype=np.float32)
        return spaces.Box(low, high, dtype=np.float32)

    # -- episode ------------------------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        # Everything is checked before anything changes: a refused reset leaves the running episode as it was.
        seed = validation.check_seed(self.metadata["name"], seed)
        validation.check_reset_options(self.metadata["name"], options, ())
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        self._remember_reset(options)
        angle = self.np_random.uniform(-math.pi, math.pi)
        radius = self.start_distance + self.circle_radius
        ax, ay = radius * math.cos(angle), radius * math.sin(angle)
        self._world.rebuild()
        self._attacker.place(ax, ay)
        self._defender.place(ax / 2, ay / 2)
        self._history.reset((ax, ay, 0.0, 0.0, ax / 2, ay / 2, 0.0, 0.0))
        self._steps = 0
        self._time = 0.0
        self._targets = {}
        self.agents = self.possible_agents[:]
        if self.render_mode is not None:
            self._trails = {agent: deque(maxlen=30) for agent in self.possible_agents}
            self._record_trails()
        infos = {agent: {"time": 0.0, "dt": 0.0, "outcome": None} for agent in self.agents}
        return self._observe_all(), infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        validation.check_step_agents(self.metadata["name"], self.agents, actions)
        attacker_position = self._line_position(ATTACKER, actions[ATTACKER])
        defender_position = self._line_position(DEFENDER, actions[DEFENDER])

        now = self._history.latest
        seen_by_defender = self._history.delayed
        ax, ay = now[0], now[1]
        att_target = self._arena.clamp(*action_point(ax, ay, attacker_position))
        dax, day = seen_by_defender[0], seen_by_defender[1]
        px, py = action_point(dax, day, defender_position)
        def_target = self._arena.clamp((dax + px) / 2, (day + py) / 2)
        self._targets = {ATTACKER: att_target, DEFENDER: def_target}

        reached, frames = self._simulate(att_target, def_target)
        dt = frames * self.frame_time
        self._steps += 1
        self._time = (self._steps - 1) * self.decision_period + dt
        truncated = not reached and self._steps >= self.max_cycles
        reward = 1.0 if reached else 0.0
        agents = self.agents
        observations = self._observe_all()
        rewards = {ATTACKER: reward, DEFENDER: -reward}
        terminations = dict.fromkeys(agents, reached)
        truncations = dict.fromkeys(agents, truncated)
        outcome = REACHED if reached else (TIMEOUT if truncated else None)
        infos = {agent: {"time": self._time, "dt": dt, "outcome": outcome} for agent in agents}
        if reached or truncated:
            self.agents = []
        self._remember_step(actions)
        if self.render_mode is not None:
            self._record_trails()
            if self.render_mode == "human":
                self.render()
        return observations, rewards, terminations, truncations, infos

    def _line_position(self, agent: str, action: Any) -> float:
        """The action as a position in [-1, 1] along the action line, validated."""
        if self.continuous_actions:
            return float(validation.box_action(agent, action, self._action_spaces[agent])[0])
        return _LINE_POSITIONS[validation.discrete_action(agent, action, NUM_POINTS)]

    def _simulate(self, att_target: tuple[float, float], def_target: tuple[float, float]) -> tuple[bool, int]:
        """Run one decision period; returns (attacker reached the circle, frames simulated).

        The navigation modules run on the robots' own world models: each steers around the opponent as
        it saw it ``latency`` ago (the frame history's delayed entry), not where the opponent truly is.
        That is what lets a fake work: a robot that dodges where the other *was* can be wrong-footed,
        and only the physics (a real contact) stops it.

        The hot loop of the env: pymunk is called through :mod:`~marl_envs.core.pymunk_fast`, its state
        read once per physics step as plain floats, and the overlap/wall/speed projections only run when a
        limit is actually violated.
        """
        step, get_p, get_v, set_v = (
            pymunk_fast.step,
            pymunk_fast.get_position,
            pymunk_fast.get_velocity,
            pymunk_fast.set_velocity,
        )
        space, attacker, defender = self._world.handle, self._attacker_handle, self._defender_handle
        steer, push = self._navigator.command_one, self._history.push
        h = self.frame_time / self.substeps
        gap2 = (2 * self.robot_radius) ** 2
        vmax2 = self.max_speed**2
        arena = self._arena
        x_lo, x_hi, y_lo, y_hi = arena.x_min, arena.x_max, arena.y_min, arena.y_max
        circle2 = self.circle_radius**2
        atx, aty = att_target
        dtx, dty = def_target
        p, v = get_p(attacker), get_v(attacker)
        ax, ay, avx, avy = p.x, p.y, v.x, v.y
        p, v = get_p(defender), get_v(defender)
        dx, dy, dvx, dvy = p.x, p.y, v.x, v.y
        for frame in range(1, self.frames_per_decision + 1):
            # Each robot's navigation avoids the opponent where its world model has it: `latency` old.
            seen = self._history.delayed
            for _ in range(self.substeps):
                set_v(attacker, steer(ax, ay, avx, avy, atx, aty, h, seen[4], seen[5]))
                set_v(defender, steer(dx, dy, dvx, dvy, dtx, dty, h, seen[0], seen[1]))
                step(space, h)
                p, v = get_p(attacker), get_v(attacker)
                ax, ay, avx, avy = p.x, p.y, v.x, v.y
                p, v = get_p(defender), get_v(defender)
                dx, dy, dvx, dvy = p.x, p.y, v.x, v.y
                if (
                    (dx - ax) ** 2 + (dy - ay) ** 2 < gap2
                    or not (x_lo <= ax <= x_hi and y_lo <= ay <= y_hi and x_lo <= dx <= x_hi and y_lo <= dy <= y_hi)
                    or avx * avx + avy * avy > vmax2
                    or dvx * dvx + dvy * dvy > vmax2
                ):
                    ax, ay, avx, avy, dx, dy, dvx, dvy = self._project(ax, ay, avx, avy, dx, dy, dvx, dvy)
            push((ax, ay, avx, avy, dx, dy, dvx, dvy))
            if ax * ax + ay * ay < circle2:
                return True, frame
        return False, self.frames_per_decision

    def _project(
        self, ax: float, ay: float, avx: float, avy: float, dx: float, dy: float, dvx: float, dvy: float
    ) -> WorldFrame:
        """Undo what pymunk's soft contacts allow: overlap, sinking into walls, speed above the limit.

        On the two robots' state as floats (through raw handles), writing back to pymunk only what changes:
        the discs pushed apart, each robot confined to the field, each speed capped, in that order.
        """
        set_p, set_v = pymunk_fast.set_position, pymunk_fast.set_velocity
        attacker, defender = self._attacker_handle, self._defender_handle
        # Push the discs apart to touching, and remove the part of their relative velocity that closes.
        min_distance = 2 * self.robot_radius
        nx, ny = dx - ax, dy - ay
        dist = math.hypot(nx, ny)
        if dist < min_distance:
            if dist < 1e-12:
                nx, ny, dist = 1.0, 0.0, 1.0  # coincident centres: separate along +x, deterministically
            nx, ny = nx / dist, ny / dist
            shift = 0.5 * (min_distance - dist) * (1.0 + 1e-9)
            ax, ay, dx, dy = ax - nx * shift, ay - ny * shift, dx + nx * shift, dy + ny * shift
            set_p(attacker, (ax, ay))
            set_p(defender, (dx, dy))
            closing = (avx - dvx) * nx + (avy - dvy) * ny
            if closing > 0.0:
                half = 0.5 * closing
                avx, avy, dvx, dvy = avx - nx * half, avy - ny * half, dvx + nx * half, dvy + ny * half
                set_v(attacker, (avx, avy))
                set_v(defender, (dvx, dvy))
        # Back inside the field (less the radius), stopping the velocity into the wall.
        ax, ay, avx, avy = _confined(attacker, self._arena, ax, ay, avx, avy)
        dx, dy, dvx, dvy = _confined(defender, self._arena, dx, dy, dvx, dvy)
        # Contacts can hand a robot a little of its opponent's momentum; the motors cannot exceed vmax.
        avx, avy = _speed_capped(attacker, self.max_speed, avx, avy)
        dvx, dvy = _speed_capped(defender, self.max_speed, dvx, dvy)
        return ax, ay, avx, avy, dx, dy, dvx, dvy

    # -- observations -------------------------------------------------------------------------------
    def _observe_all(self) -> dict[str, np.ndarray]:
        now, old = self._history.latest, self._history.delayed
        # Each agent: its own state now, the opponent's as it was `latency` ago.
        attacker_view = now[:4] + old[4:]
        defender_view = old[:4] + now[4:]
        if self.obs_mode == "global":
            return {
                ATTACKER: np.array(attacker_view, dtype=np.float32),
                DEFENDER: np.array(defender_view, dtype=np.float32),
            }
        # One array for both (a row each): half the numpy calls of one array per agent.
        both = np.array((rotated_view(attacker_view), rotated_view(defender_view)), dtype=np.float32)
        return {ATTACKER: both[0], DEFENDER: both[1]}

    def state(self) -> np.ndarray:
        """The current global state ``[ax, ay, avx, avy, dx, dy, dvx, dvy]``, without latency."""
        return np.array(self._history.latest, dtype=np.float32)

    # -- rendering ----------------------------------------------------------------------------------
    def _record_trails(self) -> None:
        now = self._history.latest
        self._trails[ATTACKER].append((now[0], now[1]))
        self._trails[DEFENDER].append((now[4], now[5]))

    def render(self) -> np.ndarray | None:
        """The current frame: the field, the circle, the action line, the robots with their trails,
        velocities and targets, and above the field a header with the legend, the clock and the step; at the
        end of an episode a banner with its outcome."""
        if self.render_mode is None:
            return None
        if not self._trails:
            raise ValueError(f"{self.metadata['name']}: render() called before reset()")
        if self._painter is None:
            from marl_envs.reach_circle.rendering import CirclePainter

            self._painter = CirclePainter(
                self.field, self.circle_radius, self.robot_radius, self.max_cycles, self.render_mode, self.render_fps
            )
        now = self._history.latest
        ax, ay = now[0], now[1]
        line = [action_point(ax, ay, s) for s in (-1.0, 1.0)]  # the action line, as the attacker sees it now
        points = [action_point(ax, ay, position) for position in _LINE_POSITIONS]
        ended = None
        if not self.agents and self._steps > 0:  # the episode is over: say how it ended
            ended = REACHED if ax * ax + ay * ay < self.circle_radius**2 else TIMEOUT
        return self._painter.draw(now, line, points, self._trails, self._targets, self._time, self._steps, ended)

    def close(self) -> None:
        if self._painter is not None:
            self._painter.close()
            self._painter = None


def rotated_view(view: WorldFrame) -> tuple[float, ...]:
    """The 7-value observation: the world turned so that the attacker lies on the positive x axis."""
    ax, ay, avx, avy, dx, dy, dvx, dvy = view
    d = math.hypot(ax, ay)
    if d > 0.0:
        c, s = ax / d, ay / d
    else:
        c, s = 1.0, 0.0
    return (
        d,
        c * avx + s * avy,
        c * avy - s * avx,
        c * dx + s * dy,
        c * dy - s * dx,
        c * dvx + s * dvy,
        c * dvy - s * dvx,
    )


def _confined(body: Any, arena: Field, x: float, y: float, vx: float, vy: float) -> tuple[float, float, float, float]:
    """A robot's state moved back into ``arena``, the velocity into the wall stopped (written to pymunk
    through the raw ``body`` handle only if it changed)."""
    cx, cy = arena.clamp(x, y)
    if cx == x and cy == y:
        return x, y, vx, vy
    vx, vy = (0.0 if cx != x else vx), (0.0 if cy != y else vy)
    pymunk_fast.set_position(body, (cx, cy))
    pymunk_fast.set_velocity(body, (vx, vy))
    return cx, cy, vx, vy


def _speed_capped(body: Any, vmax: float, vx: float, vy: float) -> tuple[float, float]:
    """A robot's velocity scaled down to ``vmax`` if above it (written to pymunk through the raw ``body``
    handle only then)."""
    speed2 = vx * vx + vy * vy
    if speed2 <= vmax * vmax:
        return vx, vy
    scale = vmax / math.sqrt(speed2)
    vx, vy = vx * scale, vy * scale
    pymunk_fast.set_velocity(body, (vx, vy))
    return vx, vy


def parallel_env(**kwargs: Any) -> ReachCircleEnv:
    """The PettingZoo ``ParallelEnv`` (see :class:`ReachCircleEnv` for the keyword arguments)."""
    return ReachCircleEnv(**kwargs)


raw_env = parallel_env


def env(**kwargs: Any):
    """The AEC form of the env, through PettingZoo's parallel-to-AEC conversion."""
    return parallel_to_aec(parallel_env(**kwargs))
