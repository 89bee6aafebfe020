"""The 2 versus 2 offensive free-kick task: two attackers against a scripted defender and goalkeeper."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from marl_envs.core import validation
from marl_envs.core.ball import RollingBall
from marl_envs.core.geometry import Field, wrap_angle
from marl_envs.core.pymunk_fast import (
    get_angle,
    get_position,
    get_velocity,
    raw_body,
    raw_space,
    set_angular_velocity,
    set_position,
    set_velocity,
    step,
)
from marl_envs.core.replay import ReplayCopy
from marl_envs.core.soccer_field import GOAL, OUT, HalfField
from marl_envs.core.walker import WalkingRobot, clamp_position, push_apart, push_out_of_disc
from marl_envs.core.world import make_space
from marl_envs.free_kick import rewards
from marl_envs.free_kick.defenders import defender_command, keeper_target

ATTACKER_0, ATTACKER_1 = "attacker_0", "attacker_1"
ATTACKERS = (ATTACKER_0, ATTACKER_1)
DEFENDER, KEEPER = "defender", "goalkeeper"
ROBOTS = (*ATTACKERS, DEFENDER, KEEPER)
WALK, KICK = "walk", "kick"
DEFENDER_TOUCH, KEEPER_TOUCH, TIMEOUT = "defender_touch", "keeper_touch", "timeout"
OUTCOMES = (GOAL, DEFENDER_TOUCH, KEEPER_TOUCH, OUT, TIMEOUT)
REWARD_MODES = ("individual", "team")
CREDITS = ("last_touch", "contact")
STEP_TIME = 1.0  # seconds per env step (one time step of the paper)
TIME_BITS = 5  # the time step is observed as this many bits, so at most 31 steps

# pymunk collision types.
_BALL, _POST = 1, 2
_ROBOT_TYPES = {ATTACKER_0: 3, ATTACKER_1: 4, DEFENDER: 5, KEEPER: 6}

# The world state read after every step, as one flat tuple (cheap to build and to slice):
# poses (x, y, heading) of attacker_0, attacker_1, defender, goalkeeper, then the ball (x, y, vx, vy).
State = tuple[float, ...]
_POSE = {ATTACKER_0: 0, ATTACKER_1: 3, DEFENDER: 6, KEEPER: 9}
_BALL_AT = 12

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


@dataclass
class _Macro:
    """The macro action an attacker is executing."""

    kind: str | None = None  # WALK, KICK, or None before the first decision
    steps_left: int = 0  # env steps still to run, the current one included; 0 means ready
    decided_at: int = 0  # the env step (time step index) at which it was chosen
    kick_contact_at: int = -1  # global physics step after which the foot meets the ball


@dataclass
class KickEvent:
    """A kick's contact moment: who kicked, when, from where, and whether the ball was in the zone."""

    agent: str
    time: float  # seconds since reset
    x: float
    y: float
    heading: float
    hit: bool


@dataclass
class EpisodeRecord:
    """One episode as the env saw it, for plots: the state after every step and every kick.

    ``states[k]`` is the :data:`State` tuple at time ``times[k]`` (time step ``k``; the last entry may
    be earlier than a whole step when the episode ended inside it); ``macros[k]`` the macro action of
    each attacker during step ``k + 1``.
    """

    times: list[float] = field(default_factory=list)
    states: list[State] = field(default_factory=list)
    macros: list[dict[str, str]] = field(default_factory=list)
    kicks: list[KickEvent] = field(default_factory=list)
    outcome: str | None = None

    def pose(self, robot: str) -> np.ndarray:
        """``(n, 3)`` array of ``(x, y, heading)`` of ``robot`` (an attacker, DEFENDER or KEEPER)."""
        i = _POSE[robot]
        return np.array([s[i : i + 3] for s in self.states], dtype=np.float64).reshape(-1, 3)

    def ball(self) -> np.ndarray:
        """``(n, 4)`` array of the ball's ``(x, y, vx, vy)``."""
        return np.array([s[_BALL_AT : _BALL_AT + 4] for s in self.states], dtype=np.float64).reshape(-1, 4)


class _BallContacts:
    """What touched the ball, from pymunk's begin/separate callbacks.

    One log per episode: it is wired to that episode's space only, so the separate callbacks that
    pymunk fires while an old space is torn down cannot leak into the next episode.
    """

    _NAMES = {**{ctype: name for name, ctype in _ROBOT_TYPES.items()}, _POST: "post"}

    def __init__(self, space: Any) -> None:
        self.touched: list[str] = []  # bodies that started touching the ball since the last clear
        self.active: dict[str, int] = dict.fromkeys((*ROBOTS, "post"), 0)  # contacts in progress
        self.count = 0
        # One handler for the ball against anything (registering one per pair costs more per reset).
        space.on_collision(_BALL, None, begin=self._begin, separate=self._separate)

    def _other(self, arbiter: Any) -> str:
        a, b = arbiter.shapes
        return self._NAMES[b.collision_type if a.collision_type == _BALL else a.collision_type]

    def _begin(self, arbiter: Any, space: Any, data: Any) -> None:
        name = self._other(arbiter)
        self.touched.append(name)
        self.active[name] += 1
        self.count += 1

    def _separate(self, arbiter: Any, space: Any, data: Any) -> None:
        self.active[self._other(arbiter)] -= 1
        self.count -= 1


class FreeKickEnv(ReplayCopy, ParallelEnv):
    """## Description

    The 2 versus 2 offensive free kick of the RoboCup Standard Platform League, as a cooperative
    task for two learning attackers against two scripted defenders, played in 2D with pymunk on the
    defending team's half (x in [0, 4.5] m, y in [-3, 3] m; the goal line is x = 4.5 m, the goal
    1.5 m wide between posts at y = +0.75 m (left, L) and y = -0.75 m (right, R)). The attackers get
    a free kick and must score within 20 s without a defending robot touching the ball and without
    the ball leaving the half. The defender may not come within 0.75 m of the ball before an attacker
    touches it, so a direct shot is blocked and the team has to pass: attacker_0 passes to
    attacker_1, whose shot to the far post beats the goalkeeper that the pass has drawn toward the
    near post.

    Every robot is a NAO modelled as a disc of radius 0.15 m with a heading, walking omnidirectionally
    with per-axis speed limits (0.3 m/s forward or back, 0.2 m/s sideways, 1 rad/s turning). Robots
    are kinematic pymunk bodies: they move as commanded, the 45 g ball bounces off them
    (restitution 0.3) and a walking robot pushes it; robots never overlap each other (positional
    projection, the attacker yields to a defending robot), never leave the field, and the posts are
    solid. The ball rolls with a constant deceleration of 0.8 m/s^2, so a 3 m/s kick rolls about
    5.6 m. Physics runs at 50 Hz; one ``step()`` is one time step of 1 s.

    ## Action Space

    ``Box(low=[0, 0, -1, -1, -1], high=[1, 1, 1, 1, 1], float32)`` per attacker:

    | Num | Action                                     | Min | Max |
    |-----|--------------------------------------------|-----|-----|
    | 0   | walk selector                              | 0   | 1   |
    | 1   | kick selector                              | 0   | 1   |
    | 2   | forward speed, fraction of ``walk_speed[0]`` | -1  | 1   |
    | 3   | sideways speed (left +), of ``walk_speed[1]`` | -1  | 1   |
    | 4   | turn rate (counter-clockwise +), of ``walk_speed[2]`` | -1 | 1 |

    The macro action with the larger selector runs (a tie walks):

    * **walk** lasts one time step (1 s): the robot walks with the body-frame velocity of entries
      2-4, applied at every physics step, then stops.
    * **kick** lasts ``kick_steps`` time steps (5 s) and ignores entries 2-4. The robot stands; the
      foot meets the ball ``kick_contact_time`` (1 s) into the kick. If the ball's centre is then in
      the kick zone (within ``kick_reach`` of the robot's edge and within ``kick_cone`` of its
      heading), the ball leaves along the heading at ``kick_speed`` (3 m/s), with Gaussian noise of
      ``kick_speed_noise`` (relative) on the speed and ``kick_angle_noise`` (rad) on the direction,
      drawn from the env's RNG; otherwise the kick misses. The rest of the 5 s is idle time.

    An attacker decides at t = 0 and at the first time step after its macro action ended. Every
    live agent sends an action at every ``step()`` (the PettingZoo rule), and the actions of agents
    still busy are ignored (they are still validated). ``infos[agent]["ready"]`` is True when the
    env will execute the agent's next action.

    ## Observation Space

    ``Box(18,)``, float32, the same world from each attacker's point of view ("own" is the observing
    attacker, "mate" its teammate):

    | Num | Observation                 | Min      | Max      | Unit  |
    |-----|-----------------------------|----------|----------|-------|
    | 0   | own x                       | 0        | 4.5      | m     |
    | 1   | own y                       | -3       | 3        | m     |
    | 2   | own heading                 | -pi      | pi       | rad   |
    | 3   | mate x                      | 0        | 4.5      | m     |
    | 4   | mate y                      | -3       | 3        | m     |
    | 5   | mate heading                | -pi      | pi       | rad   |
    | 6   | ball x                      | -m       | 5.0      | m     |
    | 7   | ball y                      | -3 - m   | 3 + m    | m     |
    | 8   | ball vx                     | -vmax    | vmax     | m/s   |
    | 9   | ball vy                     | -vmax    | vmax     | m/s   |
    | 10  | defender x                  | 0        | 4.5      | m     |
    | 11  | defender y                  | -3       | 3        | m     |
    | 12  | goalkeeper y                | -0.75    | 0.75     | m     |
    | 13-17 | time step t (0..20) as 5 bits, most significant first | 0 | 1 | |

    Headings are wrapped into [-pi, pi). The ball can be observed just outside the field on the
    step that ends the episode: ``m = vmax / physics_hz + ball_radius`` (0.19 m by default), and
    ``5.0 = 4.5 + goal_depth``. ``vmax = 2 * kick_speed + 2 * hypot(walk_speed[:2])`` (6.7 m/s), above
    any speed the ball can reach (kick speeds are clipped to ``[0, 2 * kick_speed]``).

    ## Rewards

    Per 1-s time step ``t``, with ``p`` the 2D positions and ``d`` Euclidean distance:
    ``d_goal(p_B)`` is the distance to the left post if ``y_B >= 0.75``, to the right post if
    ``y_B <= -0.75``, else ``|x_B - 4.5|``; ``G = goal_reward`` (20) on the step a goal is scored.

    ``reward_mode="individual"`` (eq. 9-15), attacker A with teammate T:
    ``R_A = D_A^B + max(D_B^T, D_B^G) + G`` with ``D_A^B = d(p_B[t], p_A[t-1]) - d(p_B[t], p_A[t])``,
    ``D_B^T = d(p_B[t-1], p_T[t]) - d(p_B[t], p_T[t])`` and ``D_B^G = d_goal(p_B[t-1]) - d_goal(p_B[t])``,
    the last two only if A pushed the ball, else 0. With ``credit="last_touch"`` A pushed the ball
    when A is, at the end of the step, the last attacker that touched it (by contact or by a kick):
    a ball that A kicked credits A while it rolls, until the teammate touches it. With
    ``credit="contact"`` only steps in which A touched the ball count.

    ``reward_mode="team"`` (eq. 16-19), every attacker receives
    ``R = sum_i D_{A_i}^B + max({D_B^{A_i}}_i, D_B^G) + G`` with the pass terms
    ``D_B^{A_i} = d(p_B[t-1], p_{A_i}[t]) - d(p_B[t], p_{A_i}[t])`` and ``D_B^G`` unconditioned.

    ``infos[agent]["reward_terms"]`` holds the terms: ``approach_ball``, ``pass``, ``shoot``, ``goal``
    (individual) or ``approach_ball`` (the sum), ``pass_attacker_0``, ``pass_attacker_1``, ``shoot``,
    ``goal`` (team); ``infos[agent]["credited"]`` says whether A pushed the ball.

    ## Starting State

    Ball at rest at ``ball_start`` (1.0, 2.0). Defender ``defender_distance`` (0.75 m) from the
    ball on the segment from the ball to the goal's centre, facing the ball. Goalkeeper at the
    centre of its line (x = 4.5 - 0.15), facing the field. attacker_0 ``kicker_distance`` (0.3 m)
    from the ball at ``ball + 0.3 (-cos b, sin b)`` with ``b`` uniform in ``kicker_angle_range``
    ([0, pi/4]), facing the ball: it can kick from where it starts. attacker_1 at
    ``y = receiver_y`` (-2.5), ``x`` uniform in ``receiver_x_range`` ([1, 2]), facing the ball. All
    draws come from the env's RNG, seeded by ``reset(seed=...)``.

    ``reset(options={"scenario": {...}})`` places bodies for a test or a drill after the draws (so a
    seed still gives the same kick noise), with any of the keys ``"ball": (x, y)``,
    ``"ball_velocity": (vx, vy)``, ``"attacker_0": (x, y, heading)``, ``"attacker_1"``, ``"defender"``
    (the same) and ``"goalkeeper_y": y``; an unknown key is an error. Other option keys are ignored.

    ## Episode End

    * Termination, ``"goal"``: the ball's centre crosses the goal line between the posts (+20).
    * Termination, ``"defender_touch"`` / ``"keeper_touch"``: a defending robot touches the ball.
    * Termination, ``"out"``: the ball's centre leaves the half (x < 0, |y| > 3, or x > 4.5 outside
      the posts).
    * Truncation, ``"timeout"``: ``max_steps`` (20) time steps have passed.

    These are checked at every physics step, so the last step can be shorter than 1 s; when two
    happen in the same physics step the order above decides. ``infos[agent]["outcome"]`` names the
    reason on the last step (None before).

    ``infos[agent]`` also holds ``ready`` (see Action Space), ``duration`` (time steps since the agent's
    last decision: on a ready step, the length of the macro action that just ended, which is what a
    semi-Markov learner discounts with), ``macro_action`` (what ran this step), ``kick`` (``"hit"`` or
    ``"miss"`` on the step the agent's foot met the ball or did not, else None), ``time`` (seconds
    since reset), ``dt`` (seconds this step lasted) and ``step`` (the time step reached).

    ## Arguments

    | Argument             | Default          | Meaning                                                   |
    |----------------------|------------------|-----------------------------------------------------------|
    | `reward_mode`        | "individual"     | "individual" (eq. 9) or "team" (eq. 16)                   |
    | `credit`             | "last_touch"     | who "pushed the ball": "last_touch" or "contact"          |
    | `goal_reward`        | 20.0             | ``G`` on the scoring step                                 |
    | `max_steps`          | 20               | time steps (1 s each) before truncation, at most 31       |
    | `max_cycles`         | None             | the same limit under PettingZoo's name (give one of the two) |
    | `physics_hz`         | 50               | physics steps per second (a divisor-friendly integer)     |
    | `field_length`       | 4.5              | halfway line to goal line, m                              |
    | `field_width`        | 6.0              | touchline to touchline, m                                 |
    | `goal_width`         | 1.5              | between the post centres, m                               |
    | `post_radius`        | 0.05             | m                                                         |
    | `goal_depth`         | 0.5              | m (drawing and the ball's x bound)                        |
    | `ball_radius`        | 0.05             | m                                                         |
    | `ball_mass`          | 0.045            | kg (the robots are kinematic, so it does not change play) |
    | `ball_friction`      | 0.8              | rolling deceleration, m/s^2                               |
    | `ball_damping`       | 0.0              | extra linear damping, 1/s                                 |
    | `ball_elasticity`    | 0.3              | restitution against robots and posts, in [0, 1]           |
    | `robot_radius`       | 0.15             | m                                                         |
    | `walk_speed`         | (0.3, 0.2, 1.0)  | forward m/s, sideways m/s, turn rad/s limits              |
    | `kick_steps`         | 5                | time steps a kick lasts                                   |
    | `kick_contact_time`  | 1.0              | s into the kick when the foot meets the ball              |
    | `kick_reach`         | 0.2              | kick zone depth from the robot's edge, m                  |
    | `kick_cone`          | 0.6              | kick zone half-angle about the heading, rad               |
    | `kick_speed`         | 3.0              | m/s                                                       |
    | `kick_speed_noise`   | 0.05             | relative standard deviation of the kick speed             |
    | `kick_angle_noise`   | 0.02             | standard deviation of the kick direction, rad             |
    | `defender_distance`  | 0.75             | defender's start distance from the ball, m                |
    | `ball_start`         | (1.0, 2.0)       | m                                                         |
    | `kicker_distance`    | 0.3              | attacker_0's start distance from the ball (centres), m    |
    | `kicker_angle_range` | (0, pi/4)        | range of ``b``, rad                                       |
    | `receiver_y`         | -2.5             | attacker_1's start y, m                                   |
    | `receiver_x_range`   | (1.0, 2.0)       | range of attacker_1's start x, m                          |
    | `render_mode`        | None             | None, "rgb_array" or "human"                              |
    | `render_fps`         | None             | frames per game second drawn and per second shown (5)     |
    | `trace_hz`           | None             | record the world this often per game second (``trace``)   |

    ```python
    from marl_envs import free_kick_v0
    env = free_kick_v0.parallel_env(reward_mode="team", kick_angle_noise=0.05)
    ```

    ## Version History

    * v0: initial release.
    """

    metadata = {
        "name": "free_kick_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 5,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        reward_mode: str = "individual",
        credit: str = "last_touch",
        goal_reward: float = 20.0,
        max_steps: int | None = None,
        physics_hz: int = 50,
        field_length: float = 4.5,
        field_width: float = 6.0,
        goal_width: float = 1.5,
        post_radius: float = 0.05,
        goal_depth: float = 0.5,
        ball_radius: float = 0.05,
        ball_mass: float = 0.045,
        ball_friction: float = 0.8,
        ball_damping: float = 0.0,
        ball_elasticity: float = 0.3,
        robot_radius: float = 0.15,
        walk_speed: tuple[float, float, float] = (0.3, 0.2, 1.0),
        kick_steps: int = 5,
        kick_contact_time: float = 1.0,
        kick_reach: float = 0.2,
        kick_cone: float = 0.6,
        kick_speed: float = 3.0,
        kick_speed_noise: float = 0.05,
        kick_angle_noise: float = 0.02,
        defender_distance: float = 0.75,
        ball_start: tuple[float, float] = (1.0, 2.0),
        kicker_distance: float = 0.3,
        kicker_angle_range: tuple[float, float] = (0.0, math.pi / 4),
        receiver_y: float = -2.5,
        receiver_x_range: tuple[float, float] = (1.0, 2.0),
        render_mode: str | None = None,
        render_fps: float | None = None,
        trace_hz: float | None = None,
        max_cycles: int | None = None,
    ) -> None:
        self._remember_construction(locals())  # for copies and pickling (see marl_envs.core.replay)
        self.reward_mode = validation.check_choice("reward_mode", reward_mode, REWARD_MODES)
        self.credit = validation.check_choice("credit", credit, CREDITS)
        self.goal_reward = validation.check_number("goal_reward", goal_reward)
        # max_cycles is PettingZoo's name for the step limit, max_steps this env's first one: either works.
        if max_cycles is not None and max_steps is not None and max_cycles != max_steps:
            raise ValueError(f"max_cycles={max_cycles!r} and max_steps={max_steps!r} name the same limit; give one")
        limit, limit_name = (max_cycles, "max_cycles") if max_cycles is not None else (max_steps, "max_steps")
        self.max_steps = 20 if limit is None else _check_int(limit_name, limit, 1, 2**TIME_BITS - 1)
        self.max_cycles = self.max_steps
        self.physics_hz = _check_int("physics_hz", physics_hz, 1, 10_000)
        self.field = HalfField(
            length=validation.check_positive("field_length", field_length),
            width=validation.check_positive("field_width", field_width),
            goal_width=validation.check_positive("goal_width", goal_width),
            post_radius=validation.check_positive("post_radius", post_radius),
            goal_depth=validation.check_positive("goal_depth", goal_depth),
        )
        self.ball_radius = validation.check_positive("ball_radius", ball_radius)
        self.ball_mass = validation.check_positive("ball_mass", ball_mass)
        self.ball_friction = validation.check_non_negative("ball_friction", ball_friction)
        self.ball_damping = validation.check_non_negative("ball_damping", ball_damping)
        self.ball_elasticity = validation.check_non_negative("ball_elasticity", ball_elasticity)
        if self.ball_elasticity > 1.0:
            raise ValueError(f"ball_elasticity must be in [0, 1], got {ball_elasticity!r}")
        self.robot_radius = validation.check_positive("robot_radius", robot_radius)
        self.walk_speed = _check_triple_positive("walk_speed", walk_speed)
        self.kick_steps = _check_int("kick_steps", kick_steps, 1, 2**TIME_BITS - 1)
        self.kick_contact_time = validation.check_positive("kick_contact_time", kick_contact_time)
        self._dt = 1.0 / self.physics_hz  # seconds per physics step
        self._physics_per_step = round(STEP_TIME * self.physics_hz)
        self._contact_delay = validation.check_multiple(
            "kick_contact_time", self.kick_contact_time, self._dt, "physics step"
        )
        if self._contact_delay > self.kick_steps * self._physics_per_step:
            raise ValueError(
                f"kick_contact_time={kick_contact_time!r} s is after the kick's end "
                f"({self.kick_steps} steps of {STEP_TIME:g} s): expected a time in (0, {self.kick_steps * STEP_TIME:g}]"
            )
        self.kick_reach = validation.check_non_negative("kick_reach", kick_reach)
        self.kick_cone = validation.check_positive("kick_cone", kick_cone)
        if self.kick_cone > math.pi:
            raise ValueError(f"kick_cone must be in (0, pi] rad, got {kick_cone!r}")
        self.kick_speed = validation.check_positive("kick_speed", kick_speed)
        self.kick_speed_noise = validation.check_non_negative("kick_speed_noise", kick_speed_noise)
        self.kick_angle_noise = validation.check_non_negative("kick_angle_noise", kick_angle_noise)
        self.defender_distance = validation.check_positive("defender_distance", defender_distance)
        self.ball_start = _check_pair("ball_start", ball_start)
        self.kicker_distance = validation.check_positive("kicker_distance", kicker_distance)
        self.kicker_angle_range = _check_range("kicker_angle_range", kicker_angle_range)
        self.receiver_y = validation.check_number("receiver_y", receiver_y)
        self.receiver_x_range = _check_range("receiver_x_range", receiver_x_range)
        self._check_layout()
        if render_mode is not None:
            validation.check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.render_fps = (
            float(self.metadata["render_fps"])
            if render_fps is None
            else validation.check_positive("render_fps", render_fps)
        )
        self.trace_hz = None if trace_hz is None else validation.check_positive("trace_hz", trace_hz)
        # Physics steps between recorded states (0: none), and between drawn frames.
        self._frame_every = self._physics_steps_per("render_fps", self.render_fps)
        self._trace_every = 0 if self.trace_hz is None else self._physics_steps_per("trace_hz", self.trace_hz)
        if render_mode is not None:
            self._trace_every = math.gcd(self._trace_every, self._frame_every)

        self.possible_agents = list(ATTACKERS)
        self.agents: list[str] = []
        self._action_space = spaces.Box(
            np.array([0.0, 0.0, -1.0, -1.0, -1.0], dtype=np.float32),
            np.array([1.0, 1.0, 1.0, 1.0, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
        self._observation_space = self._make_observation_space()
        self.state_space = self._make_state_space()
        self.np_random, _ = seeding.np_random(None)
        self._time_bits = [tuple(float((t >> b) & 1) for b in range(TIME_BITS - 1, -1, -1)) for t in range(32)]
        self._robot_area = self.field.area.shrunk(self.robot_radius)  # where a robot's centre can be
        self._keeper_line = self.field.goal_line_x - self.robot_radius
        self._keeper_speed = self.walk_speed[1]  # it side-steps along its line
        self._renderer = None
        self._macros = {agent: _Macro() for agent in ATTACKERS}
        self._last_touch: str | None = None  # the last attacker that touched the ball
        self._touched = False  # has any attacker touched the ball (the defender's release)
        self._physics_count = 0  # physics steps since reset
        self._record = EpisodeRecord()
        self._trace: list[tuple[float, State]] = []
        self._trace_start = 0
        self._steps = 0
        self._time = 0.0
        self._space = None

    def _physics_steps_per(self, name: str, rate: float) -> int:
        """Physics steps per sample at ``rate`` samples per game second (every step above physics_hz)."""
        ratio = self.physics_hz / rate
        if ratio <= 1.0:
            return 1
        if abs(ratio - round(ratio)) > 1e-9:
            fits = ", ".join(f"{self.physics_hz / k:g}" for k in (1, 2, 5, 10) if self.physics_hz % k == 0)
            raise ValueError(
                f"{name}={rate!r} does not divide physics_hz={self.physics_hz}: samples must fall on physics "
                f"steps (e.g. {fits}, or anything above physics_hz for every step)"
            )
        return round(ratio)

    # -- spaces -------------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_space

    @property
    def ball_speed_bound(self) -> float:
        """An upper bound on the ball's speed, m/s (the observation's velocity bound)."""
        return 2.0 * self.kick_speed + 2.0 * math.hypot(self.walk_speed[0], self.walk_speed[1])

    def _make_observation_space(self) -> spaces.Box:
        f = self.field
        half = f.width / 2
        v = self.ball_speed_bound
        margin = v / self.physics_hz + self.ball_radius
        pi = math.pi
        low = [0.0, -half, -pi, 0.0, -half, -pi, -margin, -half - margin, -v, -v, 0.0, -half, -f.goal_width / 2]
        # The ball is read after a physics step, so it may lie one step's travel past any line that ends
        # the episode (the halfway line, the touch lines, the goal's back).
        high = [f.length, half, pi, f.length, half, pi, f.length + f.goal_depth + margin, half + margin, v, v]
        high += [f.length, half, f.goal_width / 2]
        low += [0.0] * TIME_BITS
        high += [1.0] * TIME_BITS
        return spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)

    def _make_state_space(self) -> spaces.Box:
        """Bounds of :meth:`state`: four poses, then the ball's position and velocity."""
        obs = self._observation_space
        pose_low, pose_high = [0.0, obs.low[1], -math.pi], [self.field.length, obs.high[1], math.pi]
        low = pose_low * 4 + obs.low[6:10].tolist()
        high = pose_high * 4 + obs.high[6:10].tolist()
        return spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)

    def _check_layout(self) -> None:
        """Fail at construction when the starting positions do not fit the field."""
        area = self.field.area
        bx, by = self.ball_start
        if not area.shrunk(self.ball_radius).contains(bx, by):
            raise ValueError(f"ball_start={self.ball_start!r} is not inside the half-field {area}")
        robots = self.field.area.shrunk(self.robot_radius)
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

    def _check_starts_fit(self, robots: Any) -> None:
        """Every start reset can draw lies on the field and clear of the other bodies.

        The kicker's start is an arc (``kicker_angle_range``) and the receiver's a segment
        (``receiver_x_range``): both are sampled densely (65 and 17 points) together with the fixed starts.
        """
        bx, by = self.ball_start
        gx, gy = self.field.goal_centre
        to_goal = math.hypot(gx - bx, gy - by)
        defender = (
            bx + self.defender_distance * (gx - bx) / to_goal,
            by + self.defender_distance * (gy - by) / to_goal,
        )
        keeper = (self.field.goal_line_x - self.robot_radius, 0.0)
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

    # -- episode ------------------------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        # Everything is checked before anything changes: the draws come from a copy of the generator,
        # which replaces the env's only once the layout is accepted.
        seed = validation.check_seed(self.metadata["name"], seed)
        options = validation.check_reset_options(self.metadata["name"], options, ("scenario",))
        scenario = self._scenario(options["scenario"]) if options.get("scenario") is not None else None
        rng = seeding.np_random(seed)[0] if seed is not None else copy.deepcopy(self.np_random)
        start_state = copy.deepcopy(rng.bit_generator.state)
        beta = float(rng.uniform(*self.kicker_angle_range))
        receiver_x = float(rng.uniform(*self.receiver_x_range))

        bx, by = self.ball_start
        gx, gy = self.field.goal_centre
        to_goal = math.hypot(gx - bx, gy - by)
        ux, uy = (gx - bx) / to_goal, (gy - by) / to_goal
        dx, dy = bx + self.defender_distance * ux, by + self.defender_distance * uy
        kx, ky = bx - self.kicker_distance * math.cos(beta), by + self.kicker_distance * math.sin(beta)
        rx, ry = receiver_x, self.receiver_y
        layout = {
            "ball": (bx, by),
            "ball_velocity": (0.0, 0.0),
            ATTACKER_0: (kx, ky, math.atan2(by - ky, bx - kx)),
            ATTACKER_1: (rx, ry, math.atan2(by - ry, bx - rx)),
            DEFENDER: (dx, dy, math.atan2(by - dy, bx - dx)),
            "goalkeeper_y": 0.0,
        }
        if scenario is not None:
            layout.update(scenario)
            self._check_no_overlap(layout)
        self.np_random = rng
        self._remember_reset(options, start_state)
        self._steps = 0
        self._time = 0.0
        self._macros = {agent: _Macro() for agent in ATTACKERS}
        self._labels: dict[str, str] = {}
        self._contact_this_step = dict.fromkeys(ATTACKERS, False)
        self._kicks_this_step = {}
        self._last_touch = None
        self._touched = False
        self._physics_count = 0
        self._build_world(layout)
        self._state = self._read_state()
        self._record = EpisodeRecord(times=[0.0], states=[self._state])
        self._trace = [(0.0, self._state)] if self._trace_every else []
        self._trace_start = 0
        self.agents = self.possible_agents[:]
        infos = {
            agent: {
                "ready": True,
                "duration": 0,
                "macro_action": None,
                "outcome": None,
                "reward_terms": self._zero_terms(),
                "credited": False,
                "kick": None,
                "time": 0.0,
                "dt": 0.0,
                "step": 0,
            }
            for agent in self.agents
        }
        return self._observe(self._state), infos

    def _scenario(self, options: Any) -> dict[str, Any]:
        """Validate the placements of ``reset(options={"scenario": {...}})``."""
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
            if key in (ATTACKER_0, ATTACKER_1, DEFENDER) and not self._robot_area.contains(*layout[key][:2]):
                raise ValueError(f"scenario key {key!r}={value!r}: the robot's centre must lie in {self._robot_area}")
            if key == "ball" and not self.field.area.contains(*layout[key]):
                raise ValueError(f"scenario key 'ball'={value!r}: the ball must start inside {self.field.area}")
        return layout

    def _check_no_overlap(self, layout: dict[str, Any]) -> None:
        """A scenario must not start with bodies inside each other (the projections assume it)."""
        centres = {name: layout[name][:2] for name in (*ATTACKERS, DEFENDER)}
        centres[KEEPER] = (self._keeper_line, layout["goalkeeper_y"])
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

    def _build_world(self, layout: dict[str, Any]) -> None:
        # A fresh space every episode: pymunk caches contact impulses, which would be hidden state.
        space = make_space()
        self._space = space
        self.field.add_posts(space, elasticity=1.0, collision_type=_POST)
        bx, by = layout["ball"]
        self._ball = RollingBall(
            space,
            bx,
            by,
            self.ball_radius,
            self.ball_mass,
            self.ball_friction,
            self.ball_damping,
            self.ball_elasticity,
            self._dt,
            collision_type=_BALL,
        )
        self._robots: dict[str, WalkingRobot] = {}
        keeper_y = layout["goalkeeper_y"]
        poses = {
            **{name: layout[name] for name in (*ATTACKERS, DEFENDER)},
            KEEPER: (self._keeper_line, keeper_y, math.pi),
        }
        for name in ROBOTS:
            x, y, heading = poses[name]
            # Elasticity 1.0: pymunk multiplies it by the ball's, so ball_elasticity is the restitution.
            self._robots[name] = WalkingRobot(
                space, x, y, heading, self.robot_radius, self.walk_speed, 1.0, _ROBOT_TYPES[name]
            )
        self._contacts = _BallContacts(space)
        self._turning: list[tuple[str, list[tuple[float, float]]]] = []  # attackers walking with a turn
        self._ball_raw = raw_body(self._ball.body)
        self._keeper_steps = 0  # physics steps of full-speed keeper motion left
        self._keeper_target = keeper_y
        self._keeper_moving = False
        vx, vy = layout["ball_velocity"]
        if vx or vy:
            self._ball.set_velocity(vx, vy)
            self._plan_keeper()

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        validation.check_step_agents(self.metadata["name"], self.agents, actions)
        commands = {agent: self._check_action(agent, actions[agent]) for agent in self.agents}
        self._start_macros(commands)
        if self.render_mode is not None:
            self._labels = self._macro_labels()
        before = self._state
        self._contact_this_step = dict.fromkeys(ATTACKERS, False)  # touched the ball during this step
        self._kicks_this_step: dict[str, str] = {}  # "hit" / "miss" of the kicks that met the ball now
        outcome, physics_steps = self._simulate()
        self._steps += 1
        dt = physics_steps * self._dt
        self._time = (self._steps - 1) * STEP_TIME + dt
        state = self._read_state()
        self._state = state
        macros_run = {agent: self._macros[agent].kind for agent in ATTACKERS}
        self._end_macros()
        truncated = outcome is None and self._steps >= self.max_steps
        if truncated:
            outcome = TIMEOUT
        rewards_out, terms, credited = self._rewards(before, state, outcome == GOAL)
        self._record.times.append(self._time)
        self._record.states.append(state)
        self._record.macros.append(macros_run)
        if outcome is not None:
            self._record.outcome = outcome
        agents = self.agents
        done = outcome is not None
        observations = self._observe(state)
        terminations = dict.fromkeys(agents, done and not truncated)
        truncations = dict.fromkeys(agents, truncated)
        infos = {
            agent: {
                "ready": self._macros[agent].steps_left == 0,
                "duration": self._steps - self._macros[agent].decided_at,
                "macro_action": macros_run[agent],
                "outcome": outcome,
                "reward_terms": terms[agent],
                "credited": credited[agent],
                "kick": self._kicks_this_step.get(agent),
                "time": self._time,
                "dt": dt,
                "step": self._steps,
            }
            for agent in agents
        }
        if done:
            self.agents = []
        self._remember_step(actions)
        if self.render_mode == "human":
            self._show_step()
        return observations, rewards_out, terminations, truncations, infos

    def _check_action(self, agent: str, action: Any) -> list[float]:
        """The action as five floats, or the ValueError/TypeError of :func:`validation.box_action`."""
        # Fast path for the common case (a float array inside the box); anything else, NaN included
        # (it fails every comparison), goes through the full check and its error message.
        if type(action) is np.ndarray and action.shape == (5,) and action.dtype.kind == "f":
            w, k, f, s, t = action.tolist()
            if 0.0 <= w <= 1.0 and 0.0 <= k <= 1.0 and -1.0 <= f <= 1.0 and -1.0 <= s <= 1.0 and -1.0 <= t <= 1.0:
                return [w, k, f, s, t]
        return validation.box_action(agent, action, self._action_space).tolist()

    # -- macro actions ------------------------------------------------------------------------------
    def _start_macros(self, commands: dict[str, list[float]]) -> None:
        self._turning = []
        n = self._physics_per_step
        for agent in ATTACKERS:
            macro = self._macros[agent]
            if macro.steps_left > 0:
                continue  # busy: the action is ignored
            action = commands[agent]
            robot = self._robots[agent]
            macro.decided_at = self._steps
            if action[1] > action[0]:
                macro.kind = KICK
                macro.steps_left = self.kick_steps
                macro.kick_contact_at = self._physics_count + self._contact_delay
                robot.stand()
            else:
                macro.kind = WALK
                macro.steps_left = 1
                macro.kick_contact_at = -1
                lf, ls, lt = self.walk_speed
                plan = robot.walk(action[2] * lf, action[3] * ls, action[4] * lt, n, self._dt)
                if robot.command[2] != 0.0:
                    self._turning.append((agent, plan))

    def _macro_labels(self) -> dict[str, str]:
        """What each attacker does during the coming step, for drawing: "walk" or "kick 2/5"."""
        labels = {}
        for agent, macro in self._macros.items():
            if macro.kind == KICK:
                labels[agent] = f"kick {self.kick_steps - macro.steps_left + 1}/{self.kick_steps}"
            else:
                labels[agent] = macro.kind or ""
        return labels

    def _end_macros(self) -> None:
        for agent in ATTACKERS:
            macro = self._macros[agent]
            macro.steps_left -= 1
            if macro.steps_left == 0 and macro.kind == WALK:
                self._robots[agent].stand()

    # -- physics ------------------------------------------------------------------------------------
    def _simulate(self) -> tuple[str | None, int]:
        """Run one time step of physics; returns (outcome or None, physics steps simulated).

        The loop is the env's hot path (50 iterations per step), so it works on raw pymunk handles
        (:mod:`marl_envs.core.pymunk_fast`) and does per-physics-step work only for what moves: the
        turning attackers' velocities, the defender once released, the keeper while it walks, the
        robot pairs that can meet this step, and the ball's exit test while it rolls or is touched.
        """
        n = self._physics_per_step
        h = self._dt
        start = self._physics_count
        space = raw_space(self._space)
        ball = self._ball
        ball_raw = self._ball_raw
        contacts = self._contacts
        defender = self._robots[DEFENDER].raw
        limits = self.walk_speed
        length, half_width = self.field.length, self.field.width / 2
        turning = [(self._robots[agent].raw, plan) for agent, plan in self._turning]
        kicks = sorted(
            (m.kick_contact_at - start, agent)
            for agent, m in self._macros.items()
            if m.kind == KICK and start < m.kick_contact_at <= start + n
        )
        next_kick = kicks[0][0] if kicks else n + 1
        trace_every = self._trace_every
        walkers_still = all(self._robots[a].standing for a in ATTACKERS)
        self._plan_projections(STEP_TIME)
        bp = get_position(ball_raw)
        ball_x, ball_y = bp.x, bp.y
        outcome = None
        k = 0
        while k < n:
            if (
                walkers_still
                and not ball.moving
                and not self._touched
                and not self._keeper_moving
                and not contacts.count
                and not trace_every
            ):
                # Nothing moves and nothing touches: the physics steps until the next kick contact
                # (or the end of the step) would change nothing, so skip them.
                k = min(next_kick, n)
                self._physics_count = start + k
                if k == next_kick:
                    next_kick = self._kick_contacts(kicks, k, n)
                continue
            for raw, plan in turning:
                set_velocity(raw, plan[k])
            if self._touched:
                dp = get_position(defender)
                vx, vy, turn = defender_command(dp.x, dp.y, get_angle(defender), ball_x, ball_y, limits, h)
                set_velocity(defender, (vx, vy))
                set_angular_velocity(defender, turn)
            step(space, h)
            k += 1
            self._physics_count = start + k
            touched = contacts.touched or contacts.count
            if touched:
                outcome = self._ball_contacts()
            elif ball.moving:
                ball.after_step()
                if not ball.moving:
                    self._plan_keeper()  # the ball stopped: the keeper holds
            if self._keeper_moving:
                self._step_keeper()
            if self._projections:
                self._project()
            if touched or ball.moving:
                bp = get_position(ball_raw)
                x, y = bp.x, bp.y
                if outcome is None and (x > length or x < 0.0 or y > half_width or y < -half_width):
                    outcome = self.field.ball_exit(ball_x, ball_y, x, y)
                ball_x, ball_y = x, y
            if k == next_kick and outcome is None:
                next_kick = self._kick_contacts(kicks, k, n)
            if trace_every and self._physics_count % trace_every == 0:
                self._trace.append((self._physics_count * h, self._read_state()))
            if outcome is not None:
                break
        if trace_every and self._physics_count % trace_every != 0:
            self._trace.append((self._physics_count * h, self._read_state()))
        return outcome, k

    def _ball_contacts(self) -> str | None:
        """Handle the ball's contacts of the last physics step; returns an outcome if one ends the episode."""
        contacts = self._contacts
        touched = contacts.touched
        for name in touched:
            if name in ATTACKERS:
                self._attacker_touch(name)
        for name in ATTACKERS:
            if contacts.active[name] > 0:
                self._contact_this_step[name] = True  # a contact still in progress (pushing the ball)
        outcome = DEFENDER_TOUCH if DEFENDER in touched else (KEEPER_TOUCH if KEEPER in touched else None)
        touched.clear()
        self._ball.refresh()
        self._plan_keeper()
        return outcome

    def _attacker_touch(self, agent: str) -> None:
        self._last_touch = agent
        self._contact_this_step[agent] = True
        if not self._touched:
            self._touched = True
            self._plan_projections(self._remaining_time())

    def _kick_contacts(self, kicks: list[tuple[int, str]], k: int, n: int) -> int:
        """Run the kicks whose foot meets the ball after physics step ``k``; returns the next one's step."""
        for at, agent in kicks:
            if at == k:
                self._kick(agent)
        later = [at for at, _ in kicks if at > k]
        return later[0] if later else n + 1

    def _kick(self, agent: str) -> None:
        """The foot meets the ball (or misses it): the kick's contact moment."""
        x, y, heading = self._robots[agent].pose
        bx, by = self._ball.position
        dx, dy = bx - x, by - y
        reach = math.hypot(dx, dy) - self.robot_radius
        bearing = abs(wrap_angle(math.atan2(dy, dx) - heading))
        hit = reach <= self.kick_reach and bearing <= self.kick_cone
        if hit:
            rng = self.np_random
            speed = self.kick_speed * (1.0 + self.kick_speed_noise * float(rng.standard_normal()))
            speed = min(max(speed, 0.0), 2.0 * self.kick_speed)
            angle = heading + self.kick_angle_noise * float(rng.standard_normal())
            self._ball.set_velocity(speed * math.cos(angle), speed * math.sin(angle))
            self._attacker_touch(agent)
            self._plan_keeper()
            self._plan_projections(self._remaining_time())
        self._kicks_this_step[agent] = "hit" if hit else "miss"
        self._record.kicks.append(KickEvent(agent, self._physics_count * self._dt, x, y, wrap_angle(heading), hit))

    def _remaining_time(self) -> float:
        return (self._physics_per_step - (self._physics_count % self._physics_per_step)) * self._dt

    def _plan_keeper(self) -> None:
        """Point the goalkeeper at its target for the ball's current (straight) roll.

        A rolling ball's velocity ray keeps its crossing point until a contact changes it, so this
        runs only when the ball's velocity changes (a kick, a contact, the ball stopping).
        """
        keeper = self._robots[KEEPER].raw
        y = get_position(keeper).y
        bp, bv = get_position(self._ball_raw), get_velocity(self._ball_raw)
        half_goal = self.field.goal_width / 2
        target = keeper_target(y, bp.x, bp.y, bv.x, bv.y, self._keeper_line, -half_goal, half_goal)
        self._keeper_target = target
        gap = target - y
        if abs(gap) < 1e-12:
            set_velocity(keeper, (0.0, 0.0))
            self._keeper_moving = False
            return
        # Full-speed steps, then one short step that lands on the target exactly.
        self._keeper_steps = math.floor(abs(gap) / (self._keeper_speed * self._dt))
        set_velocity(keeper, (0.0, math.copysign(self._keeper_speed, gap)))
        if self._keeper_steps == 0:
            set_velocity(keeper, (0.0, gap / self._dt))
        if not self._keeper_moving:
            self._keeper_moving = True
            self._plan_projections(self._remaining_time())  # the keeper may now reach an attacker

    def _step_keeper(self) -> None:
        """Advance the keeper's plan by one physics step."""
        keeper = self._robots[KEEPER].raw
        if self._keeper_steps > 0:
            self._keeper_steps -= 1
            if self._keeper_steps == 0:
                gap = self._keeper_target - get_position(keeper).y
                set_velocity(keeper, (0.0, gap / self._dt))
            return
        # The short step has run: sit exactly on the target, on the line.
        set_position(keeper, (self._keeper_line, self._keeper_target))
        set_velocity(keeper, (0.0, 0.0))
        self._keeper_moving = False

    def _plan_projections(self, horizon: float) -> None:
        """Decide which robot pairs, posts and field edges could meet within ``horizon`` seconds.

        Checking everything after every physics step would cost more than the physics. Each robot
        can move at most ``reach`` (its speed times the horizon); a pair can only meet if its gap is
        less than both reaches plus what pushes by the other robots could add. A robot can only be
        pushed by robots it can meet, so its margin to a post or an edge is its reach plus the
        reaches of the robots it is connected to by such pairs.
        """
        robots = self._robots
        lf, ls, _ = self.walk_speed
        reach = {}
        for name in ATTACKERS:
            f, s, _ = robots[name].command
            reach[name] = math.hypot(f, s) * horizon
        reach[DEFENDER] = math.hypot(lf, ls) * horizon if self._touched else 0.0
        reach[KEEPER] = self._keeper_speed * horizon if (self._keeper_moving or self._ball.moving) else 0.0
        total = sum(reach.values())
        if total == 0.0:
            # Nothing moves by itself, so nothing can meet or be pushed.
            self._pairs, self._edges, self._posts = [], [], []
            self._projections = False
            return
        where = {}
        for name in ROBOTS:
            p = get_position(robots[name].raw)
            where[name] = (p.x, p.y)
        gap = 2 * self.robot_radius
        pairs = []
        group = {name: {name} for name in ROBOTS}
        # (mover, other, share of the overlap the mover takes): an attacker yields to a defending robot.
        for a, b, share in (
            (ATTACKER_0, ATTACKER_1, 0.5),
            (ATTACKER_0, DEFENDER, 1.0),
            (ATTACKER_1, DEFENDER, 1.0),
            (ATTACKER_0, KEEPER, 1.0),
            (ATTACKER_1, KEEPER, 1.0),
            (DEFENDER, KEEPER, 1.0),
        ):
            (ax, ay), (bx, by) = where[a], where[b]
            if math.hypot(ax - bx, ay - by) < gap + total + 1e-9:
                pairs.append((robots[a].raw, robots[b].raw, share))
                merged = group[a] | group[b]
                for name in merged:
                    group[name] = merged
        area = self._robot_area
        edges = []
        posts = []
        post_gap = self.robot_radius + self.field.post_radius
        for name in (*ATTACKERS, DEFENDER):
            margin = sum(reach[other] for other in group[name])
            if margin == 0.0:
                continue
            x, y = where[name]
            if min(x - area.x_min, area.x_max - x, y - area.y_min, area.y_max - y) < margin + 1e-9:
                edges.append(robots[name].raw)
            for px, py in (self.field.left_post, self.field.right_post):
                if math.hypot(x - px, y - py) < post_gap + margin + 1e-9:
                    posts.append((robots[name].raw, px, py))
        self._pairs, self._edges, self._posts = pairs, edges, posts
        self._projections = bool(pairs or edges or posts)

    def _project(self) -> None:
        """Keep robots apart, off the posts and inside the field (positions only)."""
        gap = 2 * self.robot_radius
        for a, b, share in self._pairs:
            push_apart(a, b, gap, share)
        post_gap = self.robot_radius + self.field.post_radius
        for body, px, py in self._posts:
            push_out_of_disc(body, px, py, post_gap)
        area = self._robot_area
        for body in self._edges:
            clamp_position(body, area)

    # -- observations and rewards -------------------------------------------------------------------
    def _read_state(self) -> State:
        r = self._robots
        a0, a1, d, g = r[ATTACKER_0].raw, r[ATTACKER_1].raw, r[DEFENDER].raw, r[KEEPER].raw
        p0, p1, pd, pg = get_position(a0), get_position(a1), get_position(d), get_position(g)
        bp, bv = get_position(self._ball_raw), get_velocity(self._ball_raw)
        return (
            p0.x,
            p0.y,
            wrap_angle(get_angle(a0)),
            p1.x,
            p1.y,
            wrap_angle(get_angle(a1)),
            pd.x,
            pd.y,
            wrap_angle(get_angle(d)),
            pg.x,
            pg.y,
            wrap_angle(get_angle(g)),
            bp.x,
            bp.y,
            bv.x,
            bv.y,
        )

    def _observe(self, s: State) -> dict[str, np.ndarray]:
        shared = (s[12], s[13], s[14], s[15], s[6], s[7], s[10]) + self._time_bits[self._steps]
        return {
            ATTACKER_0: np.array(s[0:6] + shared, dtype=np.float32),
            ATTACKER_1: np.array(s[3:6] + s[0:3] + shared, dtype=np.float32),
        }

    def state(self) -> np.ndarray:
        """The world after the last step, ``(x, y, heading)`` of attacker_0, attacker_1, defender,
        goalkeeper, then the ball's ``(x, y, vx, vy)``: 16 values, float32."""
        return np.array(self._state, dtype=np.float32)

    def _zero_terms(self) -> dict[str, float]:
        if self.reward_mode == "team":
            return {"approach_ball": 0.0, "pass_attacker_0": 0.0, "pass_attacker_1": 0.0, "shoot": 0.0, "goal": 0.0}
        return {"approach_ball": 0.0, "pass": 0.0, "shoot": 0.0, "goal": 0.0}

    def _rewards(
        self, before: State, after: State, scored: bool
    ) -> tuple[dict[str, float], dict[str, dict[str, float]], dict[str, bool]]:
        ball_before, ball_after = (before[12], before[13]), (after[12], after[13])
        left, right = self.field.left_post, self.field.right_post
        goal = rewards.goal_bonus(scored, self.goal_reward)
        shot = rewards.ball_to_goal(ball_before, ball_after, left, right)
        position = {
            agent: ((before[i], before[i + 1]), (after[i], after[i + 1]))
            for agent, i in ((ATTACKER_0, 0), (ATTACKER_1, 3))
        }
        approach = {
            agent: rewards.approach_ball(ball_after, position[agent][0], position[agent][1]) for agent in ATTACKERS
        }
        passes = {agent: rewards.ball_to_player(ball_before, ball_after, position[agent][1]) for agent in ATTACKERS}
        if self.credit == "last_touch":
            credited = {agent: self._last_touch == agent for agent in ATTACKERS}
        else:
            credited = dict(self._contact_this_step)
        if self.reward_mode == "team":
            total = rewards.team_reward(list(approach.values()), list(passes.values()), shot, goal)
            team_terms = {
                "approach_ball": approach[ATTACKER_0] + approach[ATTACKER_1],
                "pass_attacker_0": passes[ATTACKER_0],
                "pass_attacker_1": passes[ATTACKER_1],
                "shoot": shot,
                "goal": goal,
            }
            return (
                dict.fromkeys(self.agents, total),
                {agent: dict(team_terms) for agent in self.agents},
                credited,
            )
        out, terms = {}, {}
        for agent in self.agents:
            mate = ATTACKER_1 if agent == ATTACKER_0 else ATTACKER_0
            pass_term = passes[mate] if credited[agent] else 0.0
            shot_term = shot if credited[agent] else 0.0
            out[agent] = rewards.individual_reward(approach[agent], pass_term, shot_term, goal)
            terms[agent] = {"approach_ball": approach[agent], "pass": pass_term, "shoot": shot_term, "goal": goal}
        return out, terms, credited

    # -- records and rendering ----------------------------------------------------------------------
    def episode_record(self) -> EpisodeRecord:
        """The current (or last) episode: the state after every step, the macro actions and the kicks."""
        return self._record

    @property
    def trace(self) -> list[tuple[float, State]]:
        """``(time, state)`` samples of this episode, every ``1 / trace_hz`` game seconds (finer when the
        frames of ``render_fps`` need it), and the final state; empty without ``trace_hz`` or a render mode."""
        return self._trace

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        if self._space is None:
            raise ValueError(f"{self.metadata['name']}: render() called before reset()")
        return self._draw(self._state, self._time)

    def render_step_frames(self) -> list[np.ndarray]:
        """``rgb_array`` frames since the last call, ``render_fps`` per game second (the last is the end state).

        PettingZoo's :meth:`render` gives one frame per ``step()``, one per game second here; this
        gives the frames in between too, for smooth GIFs (``marl rollout`` uses it). After ``reset`` the
        first call returns the starting frame.
        """
        if self.render_mode != "rgb_array":
            raise ValueError(f"render_step_frames() needs render_mode='rgb_array', got {self.render_mode!r}")
        return [self._draw(state, time) for time, state in self._new_frames()]

    def _new_frames(self) -> list[tuple[float, State]]:
        """The traced states to draw since the last call: every ``render_fps``-th one and the final one."""
        new = self._trace[self._trace_start :]
        self._trace_start = len(self._trace)
        every = self._frame_every
        picked = [(t, s) for t, s in new if round(t * self.physics_hz) % every == 0]
        if new and not self.agents and (not picked or picked[-1][0] != new[-1][0]):
            picked.append(new[-1])  # the episode ended between two frames: show how
        return picked

    def _show_step(self) -> None:
        for time, state in self._new_frames():
            self._draw(state, time)

    def _renderer_for(self) -> Any:
        if self._renderer is None:
            from marl_envs.core.rendering import Renderer

            f = self.field
            view = Field(-0.3, f.length + f.goal_depth + 0.2, -f.width / 2 - 0.3, f.width / 2 + 0.5)
            self._renderer = Renderer(
                view, self.render_mode, pixels_per_metre=80, fps=self.render_fps, caption="free_kick_v0"
            )
        return self._renderer

    def _draw(self, s: State, time: float) -> np.ndarray | None:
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
            i = _POSE[name]
            x, y, heading = s[i], s[i + 1], s[i + 2]
            if name in ATTACKERS:
                self._draw_kick_zone(r, x, y, heading)
            r.disc(x, y, radius, COLOURS[name])
            r.line((x, y), (x + radius * math.cos(heading), y + radius * math.sin(heading)), COLOURS["text"], 0.03)
            if name in ATTACKERS:
                label = f"{name[-1]} {self._labels.get(name, '')}"
                r.text(label, x - radius, y + radius + 0.25, COLOURS["text"], size_px=18)
        bx, by, bvx, bvy = s[12:16]
        r.arrow((bx, by), (0.3 * bvx, 0.3 * bvy), COLOURS["ball"], width_m=0.02)
        r.disc(bx, by, self.ball_radius + 0.015, COLOURS["ball_edge"])
        r.disc(bx, by, self.ball_radius, COLOURS["ball"])
        # The header (the strip above the field): the clock and the step, then who is who.
        strip = round((r.view.y_max - f.area.y_max) * r.scale) - 4
        r.fill_px((0, 0, r.size[0], strip), COLOURS["header"])
        step = min(math.ceil(time / STEP_TIME - 1e-9), self._steps)  # the step this frame belongs to
        r.text_px(f"t = {time:.1f} s   step {step}/{self.max_steps}", 6, 3, COLOURS["text"], size_px=18)
        r.text_px("label: attacker, macro action", r.size[0] - 6, 4, COLOURS["text"], size_px=14, anchor="topright")
        names = {KEEPER: "goalkeeper"}
        legend = [(names.get(name, name), COLOURS[name]) for name in ROBOTS] + [("ball", COLOURS["ball"])]
        r.legend(legend, 6, strip - 9, size_px=15, color=COLOURS["text"])
        if not self.agents and self._record.outcome is not None and time >= self._time - 1e-9:
            how = {
                GOAL: "the attackers scored",
                OUT: "the ball left the field",
                DEFENDER_TOUCH: "the defender reached the ball",
                KEEPER_TOUCH: "the goalkeeper reached the ball",
                TIMEOUT: "time ran out",
            }.get(self._record.outcome, "")
            r.banner(self._record.outcome.replace("_", " "), f"{how} after {self._time:.1f} s", at=0.85)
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


def _check_int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def _check_pair(name: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise ValueError(f"{name} must be a pair of numbers, got {value!r}")
    return (
        validation.check_number(f"{name}[0]", value[0]),
        validation.check_number(f"{name}[1]", value[1]),
    )


def _check_range(name: str, value: Any) -> tuple[float, float]:
    low, high = _check_pair(name, value)
    if low > high:
        raise ValueError(f"{name} must be (low, high) with low <= high, got {value!r}")
    return low, high


def _check_triple_positive(name: str, value: Any) -> tuple[float, float, float]:
    if not isinstance(value, tuple | list) or len(value) != 3:
        raise ValueError(f"{name} must be (forward m/s, sideways m/s, turn rad/s), got {value!r}")
    return tuple(validation.check_positive(f"{name}[{i}]", v) for i, v in enumerate(value))  # type: ignore[return-value]


def parallel_env(**kwargs: Any) -> FreeKickEnv:
    """The PettingZoo ``ParallelEnv`` (see :class:`FreeKickEnv` for the keyword arguments)."""
    return FreeKickEnv(**kwargs)


raw_env = parallel_env


def env(**kwargs: Any):
    """The AEC form of the env, through PettingZoo's parallel-to-AEC conversion."""
    return parallel_to_aec(parallel_env(**kwargs))
