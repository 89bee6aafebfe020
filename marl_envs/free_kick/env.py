"""The 2 versus 2 offensive free-kick task: two attackers against a scripted defender and goalkeeper.

This module is the env as PettingZoo sees it: the doc page, the spaces, ``reset``, ``step`` and the
observation. The rest lives beside it: the physics and the kick in :mod:`~marl_envs.free_kick.physics`,
the defending team's rules in :mod:`~marl_envs.free_kick.defenders`, the rewards in
:mod:`~marl_envs.free_kick.rewards`, the start positions in :mod:`~marl_envs.free_kick.layout`,
episode records in :mod:`~marl_envs.free_kick.record` and drawing in :mod:`~marl_envs.free_kick.rendering`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from marl_envs.core import validation
from marl_envs.core.replay import ReplayCopy
from marl_envs.core.soccer_field import HalfField
from marl_envs.free_kick import rewards
from marl_envs.free_kick.layout import StartLayout
from marl_envs.free_kick.physics import PhysicsSettings, Pitch
from marl_envs.free_kick.record import EpisodeRecord, KickEvent, State
from marl_envs.free_kick.rendering import COLOURS, FreeKickPainter
from marl_envs.free_kick.roles import (
    ATTACKER_0,
    ATTACKER_1,
    ATTACKERS,
    DEFENDER,
    DEFENDER_TOUCH,
    GOAL,
    KEEPER,
    KEEPER_TOUCH,
    KICK,
    OUT,
    OUTCOMES,
    ROBOTS,
    STEP_TIME,
    TIME_BITS,
    TIMEOUT,
    WALK,
)

REWARD_MODES = ("individual", "team")
CREDITS = ("last_touch", "contact")

__all__ = [
    "ATTACKERS",
    "ATTACKER_0",
    "ATTACKER_1",
    "COLOURS",
    "CREDITS",
    "DEFENDER",
    "DEFENDER_TOUCH",
    "GOAL",
    "KEEPER",
    "KEEPER_TOUCH",
    "KICK",
    "OUT",
    "OUTCOMES",
    "REWARD_MODES",
    "ROBOTS",
    "STEP_TIME",
    "TIMEOUT",
    "TIME_BITS",
    "WALK",
    "EpisodeRecord",
    "FreeKickEnv",
    "KickEvent",
    "State",
    "env",
    "parallel_env",
    "raw_env",
]


@dataclass
class _Macro:
    """The macro action an attacker is executing."""

    kind: str | None = None  # WALK, KICK, or None before the first decision
    steps_left: int = 0  # env steps still to run, the current one included; 0 means ready
    decided_at: int = 0  # the env step (time step index) at which it was chosen
    kick_contact_at: int = -1  # global physics step after which the foot meets the ball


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
        self.max_steps = 20 if limit is None else validation.check_int(limit_name, limit, 1, 2**TIME_BITS - 1)
        self.max_cycles = self.max_steps
        self.physics_hz = validation.check_int("physics_hz", physics_hz, 1, 10_000)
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
        self.walk_speed = validation.check_positive_triple(
            "walk_speed", walk_speed, "(forward m/s, sideways m/s, turn rad/s)"
        )
        self.kick_steps = validation.check_int("kick_steps", kick_steps, 1, 2**TIME_BITS - 1)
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
        self.ball_start = validation.check_pair("ball_start", ball_start)
        self.kicker_distance = validation.check_positive("kicker_distance", kicker_distance)
        self.kicker_angle_range = validation.check_range("kicker_angle_range", kicker_angle_range)
        self.receiver_y = validation.check_number("receiver_y", receiver_y)
        self.receiver_x_range = validation.check_range("receiver_x_range", receiver_x_range)
        self._layout = StartLayout(**_arguments_of(StartLayout, self))
        self._layout.check()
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
        trace_every = 0 if self.trace_hz is None else self._physics_steps_per("trace_hz", self.trace_hz)
        if render_mode is not None:
            trace_every = math.gcd(trace_every, self._frame_every)
        self._physics = PhysicsSettings(**_arguments_of(PhysicsSettings, self, trace_every=trace_every))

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
        self._painter: FreeKickPainter | None = None
        self._macros = {agent: _Macro() for agent in ATTACKERS}
        self._pitch: Pitch | None = None  # this episode's world, made by reset()
        self._record = EpisodeRecord()
        self._trace_start = 0  # trace entries already drawn by render_step_frames()
        self._labels: dict[str, str] = {}
        self._steps = 0
        self._time = 0.0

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

    # -- episode ------------------------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        # Everything is checked before anything changes: the draws come from a copy of the generator,
        # which replaces the env's only once the layout is accepted.
        seed = validation.check_seed(self.metadata["name"], seed)
        options = validation.check_reset_options(self.metadata["name"], options, ("scenario",))
        scenario = self._layout.scenario(options["scenario"]) if options.get("scenario") is not None else None
        rng = seeding.np_random(seed)[0] if seed is not None else copy.deepcopy(self.np_random)
        start_state = copy.deepcopy(rng.bit_generator.state)
        layout = self._layout.draw(rng)
        if scenario is not None:
            layout.update(scenario)
            self._layout.check_no_overlap(layout)
        self.np_random = rng
        self._remember_reset(options, start_state)
        self._steps = 0
        self._time = 0.0
        self._macros = {agent: _Macro() for agent in ATTACKERS}
        self._labels = {}
        self._pitch = Pitch(self._physics, layout)
        self._state = self._pitch.read_state()
        self._record = EpisodeRecord(times=[0.0], states=[self._state], kicks=self._pitch.kicks)
        self._trace_start = 0
        self.agents = self.possible_agents[:]
        infos = {
            agent: {
                "ready": True,
                "duration": 0,
                "macro_action": None,
                "outcome": None,
                "reward_terms": rewards.zero_terms(self.reward_mode),
                "credited": False,
                "kick": None,
                "time": 0.0,
                "dt": 0.0,
                "step": 0,
            }
            for agent in self.agents
        }
        return self._observe(self._state), infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """One time step: start the macro actions of the ready attackers, simulate 1 s of physics (less
        if the episode ends inside it), then observe, reward and report (see the class docstring)."""
        validation.check_step_agents(self.metadata["name"], self.agents, actions)
        commands = {agent: self._check_action(agent, actions[agent]) for agent in self.agents}
        pitch = self._pitch
        kick_contacts, turning = self._start_macros(commands)
        if self.render_mode is not None:
            self._labels = self._macro_labels()
        before = self._state
        outcome, physics_steps = pitch.simulate(kick_contacts, turning, self.np_random)
        self._steps += 1
        dt = physics_steps * self._dt
        self._time = (self._steps - 1) * STEP_TIME + dt
        state = pitch.read_state()
        self._state = state
        macros_run = {agent: self._macros[agent].kind for agent in ATTACKERS}
        self._end_macros()
        truncated = outcome is None and self._steps >= self.max_steps
        if truncated:
            outcome = TIMEOUT
        if self.credit == "last_touch":
            credited = {agent: pitch.last_touch == agent for agent in ATTACKERS}
        else:
            credited = dict(pitch.contact_this_step)
        rewards_out, terms = rewards.step_rewards(
            before,
            state,
            outcome == GOAL,
            self.agents,
            reward_mode=self.reward_mode,
            credited=credited,
            left_post=self.field.left_post,
            right_post=self.field.right_post,
            goal_reward=self.goal_reward,
        )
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
                "kick": pitch.kicks_this_step.get(agent),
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
    def _start_macros(
        self, commands: dict[str, list[float]]
    ) -> tuple[list[tuple[int, str]], list[tuple[str, list[tuple[float, float]]]]]:
        """Start the macro action of each ready attacker; busy attackers' commands are ignored.

        Returns the kicks' contact moments ``(physics step since reset, attacker)`` and the attackers
        walking with a turn with their per-physics-step velocities: what :meth:`Pitch.simulate` needs.
        """
        turning = []
        n = self._physics_per_step
        pitch = self._pitch
        for agent in ATTACKERS:
            macro = self._macros[agent]
            if macro.steps_left > 0:
                continue  # busy: the action is ignored
            action = commands[agent]
            robot = pitch.robots[agent]
            macro.decided_at = self._steps
            if action[1] > action[0]:
                macro.kind = KICK
                macro.steps_left = self.kick_steps
                macro.kick_contact_at = pitch.physics_count + self._contact_delay
                robot.stand()
            else:
                macro.kind = WALK
                macro.steps_left = 1
                macro.kick_contact_at = -1
                lf, ls, lt = self.walk_speed
                plan = robot.walk(action[2] * lf, action[3] * ls, action[4] * lt, n, self._dt)
                if robot.command[2] != 0.0:
                    turning.append((agent, plan))
        kicks = [(m.kick_contact_at, agent) for agent, m in self._macros.items() if m.kind == KICK]
        return kicks, turning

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
                self._pitch.robots[agent].stand()

    # -- observations -------------------------------------------------------------------------------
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

    # -- records and rendering ----------------------------------------------------------------------
    def episode_record(self) -> EpisodeRecord:
        """The current (or last) episode: the state after every step, the macro actions and the kicks."""
        return self._record

    @property
    def trace(self) -> list[tuple[float, State]]:
        """``(time, state)`` samples of this episode, every ``1 / trace_hz`` game seconds (finer when the
        frames of ``render_fps`` need it), and the final state; empty without ``trace_hz`` or a render mode."""
        return [] if self._pitch is None else self._pitch.trace

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        if self._pitch is None:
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
        new = self.trace[self._trace_start :]
        self._trace_start += len(new)
        every = self._frame_every
        picked = [(t, s) for t, s in new if round(t * self.physics_hz) % every == 0]
        if new and not self.agents and (not picked or picked[-1][0] != new[-1][0]):
            picked.append(new[-1])  # the episode ended between two frames: show how
        return picked

    def _show_step(self) -> None:
        for time, state in self._new_frames():
            self._draw(state, time)

    def _draw(self, s: State, time: float) -> np.ndarray | None:
        if self._painter is None:
            self._painter = FreeKickPainter(
                self.field,
                self.robot_radius,
                self.ball_radius,
                self.kick_reach,
                self.kick_cone,
                self.max_steps,
                self.render_mode,
                self.render_fps,
            )
        step = min(math.ceil(time / STEP_TIME - 1e-9), self._steps)  # the step this frame belongs to
        outcome = self._record.outcome
        ended = (outcome, self._time) if not self.agents and outcome is not None and time >= self._time - 1e-9 else None
        return self._painter.draw(s, time, step, self._labels, ended)

    def close(self) -> None:
        if self._painter is not None:
            self._painter.close()
            self._painter = None


def _arguments_of(cls: type, env: FreeKickEnv, **extra: Any) -> dict[str, Any]:
    """The keyword arguments of the dataclass ``cls``: the env's validated attributes of the same names."""
    return {f.name: extra[f.name] if f.name in extra else getattr(env, f.name) for f in fields(cls)}


def parallel_env(**kwargs: Any) -> FreeKickEnv:
    """The PettingZoo ``ParallelEnv`` (see :class:`FreeKickEnv` for the keyword arguments)."""
    return FreeKickEnv(**kwargs)


raw_env = parallel_env


def env(**kwargs: Any):
    """The AEC form of the env, through PettingZoo's parallel-to-AEC conversion."""
    return parallel_to_aec(parallel_env(**kwargs))
