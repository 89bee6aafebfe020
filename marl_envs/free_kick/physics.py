"""The free kick's physics: one episode's pymunk world, its 50 Hz loop, the kick and the contact rules.

:class:`Pitch` is built at every reset from a start layout (:mod:`marl_envs.free_kick.layout`) and
simulates one time step at a time, given the attackers' walk commands (already set on their robots)
and the physics steps at which a kicking attacker's foot meets the ball. What it decides:

* **contacts**: pymunk's callbacks log what touches the ball (:class:`BallContacts`); a defending
  robot's touch ends the episode, an attacker's touch credits it and releases the defender;
* **the kick**: at its contact moment the foot meets the ball if the ball's centre is in the kick
  zone, and the ball leaves along the heading at the kick speed, with Gaussian noise (:meth:`Pitch.kick`);
* **the defending team**: the defender's and the goalkeeper's rules (:mod:`marl_envs.free_kick.defenders`);
* **solid bodies**: robots never overlap, never leave the field and never enter a post, by positional
  projections (:meth:`Pitch.project`), checked only for the pairs that can meet (:meth:`Pitch.plan_projections`);
* **the ball's exit**: goal or out, tested at every physics step while the ball moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from marl_envs.core.ball import RollingBall
from marl_envs.core.geometry import Field, wrap_angle
from marl_envs.core.pymunk_fast import get_angle, get_position, get_velocity, raw_body, raw_space, set_velocity, step
from marl_envs.core.soccer_field import HalfField
from marl_envs.core.walker import WalkingRobot, clamp_position, push_apart, push_out_of_disc
from marl_envs.core.world import make_space
from marl_envs.free_kick.defenders import Defender, Goalkeeper
from marl_envs.free_kick.record import KickEvent, State
from marl_envs.free_kick.roles import (
    ATTACKER_0,
    ATTACKER_1,
    ATTACKERS,
    DEFENDER,
    DEFENDER_TOUCH,
    KEEPER,
    KEEPER_TOUCH,
    ROBOTS,
    STEP_TIME,
)

# pymunk collision types.
BALL_TYPE, POST_TYPE = 1, 2
ROBOT_TYPES = {ATTACKER_0: 3, ATTACKER_1: 4, DEFENDER: 5, KEEPER: 6}


@dataclass(frozen=True)
class PhysicsSettings:
    """The env's validated physical arguments (see :class:`~marl_envs.free_kick.env.FreeKickEnv`)."""

    field: HalfField
    physics_hz: int
    ball_radius: float
    ball_mass: float
    ball_friction: float
    ball_damping: float
    ball_elasticity: float
    robot_radius: float
    walk_speed: tuple[float, float, float]
    kick_reach: float
    kick_cone: float
    kick_speed: float
    kick_speed_noise: float
    kick_angle_noise: float
    trace_every: int  # physics steps between recorded states (0: none)

    # Cached: the physics loop reads these at every step (cached_property writes past the frozen fields).
    @cached_property
    def dt(self) -> float:
        """Seconds per physics step."""
        return 1.0 / self.physics_hz

    @cached_property
    def steps_per_time_step(self) -> int:
        """Physics steps per env step (one time step of ``STEP_TIME`` seconds)."""
        return round(STEP_TIME * self.physics_hz)

    @cached_property
    def robot_area(self) -> Field:
        """Where a robot's centre can be."""
        return self.field.area.shrunk(self.robot_radius)

    @cached_property
    def keeper_line(self) -> float:
        """The goalkeeper's line, x in metres: just in front of the goal line."""
        return self.field.goal_line_x - self.robot_radius

    @cached_property
    def keeper_speed(self) -> float:
        """The goalkeeper side-steps along its line at the sideways walk limit, m/s."""
        return self.walk_speed[1]


class BallContacts:
    """What touched the ball, from pymunk's begin/separate callbacks.

    One log per episode: it is wired to that episode's space only, so the separate callbacks that
    pymunk fires while an old space is torn down cannot leak into the next episode.
    """

    _NAMES = {**{ctype: name for name, ctype in ROBOT_TYPES.items()}, POST_TYPE: "post"}

    def __init__(self, space: Any) -> None:
        self.touched: list[str] = []  # bodies that started touching the ball since the last clear
        self.active: dict[str, int] = dict.fromkeys((*ROBOTS, "post"), 0)  # contacts in progress
        self.count = 0
        # One handler for the ball against anything (registering one per pair costs more per reset).
        space.on_collision(BALL_TYPE, None, begin=self._begin, separate=self._separate)

    def _other(self, arbiter: Any) -> str:
        a, b = arbiter.shapes
        return self._NAMES[b.collision_type if a.collision_type == BALL_TYPE else a.collision_type]

    def _begin(self, arbiter: Any, space: Any, data: Any) -> None:
        name = self._other(arbiter)
        self.touched.append(name)
        self.active[name] += 1
        self.count += 1

    def _separate(self, arbiter: Any, space: Any, data: Any) -> None:
        self.active[self._other(arbiter)] -= 1
        self.count -= 1


class Pitch:
    """One episode's world: the ball, the four robots, the posts, and what happened to the ball.

    ``layout`` places the bodies: ``"ball": (x, y)``, ``"ball_velocity": (vx, vy)``, a pose
    ``(x, y, heading)`` for each attacker and the defender, and ``"goalkeeper_y"``.

    After each :meth:`simulate`, :attr:`last_touch` is the last attacker that touched the ball (by
    contact or kick), :attr:`contact_this_step` which attackers touched it during the step,
    :attr:`kicks_this_step` ``"hit"``/``"miss"`` for the kicks whose foot met the ball or missed it
    during the step; :attr:`kicks` lists every kick of the episode and :attr:`trace` the sampled states.
    """

    # Skip the physics steps in which nothing moves and nothing touches (a kick's idle seconds): they
    # would change nothing. tests/envs/test_free_kick_physics.py plays the same episodes without the skip.
    skip_idle_steps = True

    def __init__(self, settings: PhysicsSettings, layout: dict[str, Any]) -> None:
        self.settings = settings
        # A fresh space every episode: pymunk caches contact impulses, which would be hidden state.
        space = make_space()
        self.space = space
        settings.field.add_posts(space, elasticity=1.0, collision_type=POST_TYPE)
        bx, by = layout["ball"]
        self.ball = RollingBall(
            space,
            bx,
            by,
            settings.ball_radius,
            settings.ball_mass,
            settings.ball_friction,
            settings.ball_damping,
            settings.ball_elasticity,
            settings.dt,
            collision_type=BALL_TYPE,
        )
        self.robots: dict[str, WalkingRobot] = {}
        keeper_y = layout["goalkeeper_y"]
        poses = {
            **{name: layout[name] for name in (*ATTACKERS, DEFENDER)},
            KEEPER: (settings.keeper_line, keeper_y, math.pi),
        }
        for name in ROBOTS:
            x, y, heading = poses[name]
            # Elasticity 1.0: pymunk multiplies it by the ball's, so ball_elasticity is the restitution.
            self.robots[name] = WalkingRobot(
                space, x, y, heading, settings.robot_radius, settings.walk_speed, 1.0, ROBOT_TYPES[name]
            )
        self.contacts = BallContacts(space)
        self.ball_raw = raw_body(self.ball.body)
        self.defender = Defender(self.robots[DEFENDER].raw, settings.walk_speed, settings.dt)
        self.keeper = Goalkeeper(
            self.robots[KEEPER].raw,
            settings.keeper_line,
            settings.field.goal_width / 2,
            settings.keeper_speed,
            settings.dt,
            keeper_y,
        )
        self.physics_count = 0  # physics steps since reset
        self.last_touch: str | None = None
        self.contact_this_step = dict.fromkeys(ATTACKERS, False)
        self.kicks_this_step: dict[str, str] = {}
        self.kicks: list[KickEvent] = []
        self.trace: list[tuple[float, State]] = [(0.0, self.read_state())] if settings.trace_every else []
        self._pairs: list[tuple[Any, Any, float]] = []
        self._edges: list[Any] = []
        self._posts: list[tuple[Any, float, float]] = []
        self._projections = False
        vx, vy = layout["ball_velocity"]
        if vx or vy:
            self.ball.set_velocity(vx, vy)
            self.plan_keeper()

    # -- one time step --------------------------------------------------------------------------------
    def simulate(
        self, kick_contacts: list[tuple[int, str]], turning: list[tuple[str, list[tuple[float, float]]]], rng: Any
    ) -> tuple[str | None, int]:
        """Run one time step of physics; returns (outcome or None, physics steps simulated).

        ``kick_contacts`` are ``(physics step since reset, attacker)`` of the kicks whose foot meets
        the ball after that physics step; ``turning`` the attackers walking with a turn and their
        per-physics-step world velocities (:meth:`WalkingRobot.walk`); ``rng`` draws the kick noise.

        The loop is the env's hot path (50 iterations per step), so it works on raw pymunk handles
        (:mod:`marl_envs.core.pymunk_fast`) and does per-physics-step work only for what moves: the
        turning attackers' velocities, the defender once released, the keeper while it walks, the
        robot pairs that can meet this step, and the ball's exit test while it rolls or is touched.
        """
        settings = self.settings
        self.contact_this_step = dict.fromkeys(ATTACKERS, False)  # touched the ball during this step
        self.kicks_this_step = {}  # "hit" / "miss" of the kicks that met the ball now
        n = settings.steps_per_time_step
        h = settings.dt
        start = self.physics_count
        space = raw_space(self.space)
        ball = self.ball
        ball_raw = self.ball_raw
        contacts = self.contacts
        defender = self.defender
        keeper = self.keeper
        field = settings.field
        length, half_width = field.length, field.width / 2
        turning_raw = [(self.robots[agent].raw, plan) for agent, plan in turning]
        kicks = sorted((at - start, agent) for at, agent in kick_contacts if start < at <= start + n)
        next_kick = kicks[0][0] if kicks else n + 1
        trace_every = settings.trace_every
        walkers_still = all(self.robots[a].standing for a in ATTACKERS)
        self.plan_projections(STEP_TIME)
        bp = get_position(ball_raw)
        ball_x, ball_y = bp.x, bp.y
        outcome = None
        k = 0
        skip_idle = self.skip_idle_steps
        while k < n:
            if (
                skip_idle
                and walkers_still
                and not ball.moving
                and not defender.released
                and not keeper.moving
                and not contacts.count
                and not trace_every
            ):
                # Nothing moves and nothing touches: the physics steps until the next kick contact
                # (or the end of the step) would change nothing, so skip them.
                k = min(next_kick, n)
                self.physics_count = start + k
                if k == next_kick:
                    next_kick = self._kick_contacts(kicks, k, n, rng)
                continue
            for raw, plan in turning_raw:
                set_velocity(raw, plan[k])
            if defender.released:
                defender.act(ball_x, ball_y)
            step(space, h)
            k += 1
            self.physics_count = start + k
            touched = contacts.touched or contacts.count
            if touched:
                outcome = self._ball_contacts()
            elif ball.moving:
                ball.after_step()
                if not ball.moving:
                    self.plan_keeper()  # the ball stopped: the keeper holds
            if keeper.moving:
                keeper.step()
            if self._projections:
                self.project()
            if touched or ball.moving:
                bp = get_position(ball_raw)
                x, y = bp.x, bp.y
                if outcome is None and (x > length or x < 0.0 or y > half_width or y < -half_width):
                    outcome = field.ball_exit(ball_x, ball_y, x, y)
                ball_x, ball_y = x, y
            if k == next_kick and outcome is None:
                next_kick = self._kick_contacts(kicks, k, n, rng)
            if trace_every and self.physics_count % trace_every == 0:
                self.trace.append((self.physics_count * h, self.read_state()))
            if outcome is not None:
                break
        if trace_every and self.physics_count % trace_every != 0:
            self.trace.append((self.physics_count * h, self.read_state()))
        return outcome, k

    def _ball_contacts(self) -> str | None:
        """Handle the ball's contacts of the last physics step; returns an outcome if one ends the episode."""
        contacts = self.contacts
        touched = contacts.touched
        for name in touched:
            if name in ATTACKERS:
                self._attacker_touch(name)
        for name in ATTACKERS:
            if contacts.active[name] > 0:
                self.contact_this_step[name] = True  # a contact still in progress (pushing the ball)
        outcome = DEFENDER_TOUCH if DEFENDER in touched else (KEEPER_TOUCH if KEEPER in touched else None)
        touched.clear()
        self.ball.refresh()
        self.plan_keeper()
        return outcome

    def _attacker_touch(self, agent: str) -> None:
        self.last_touch = agent
        self.contact_this_step[agent] = True
        if self.defender.release():
            self.plan_projections(self._remaining_time())  # the defender may now reach anyone

    def _kick_contacts(self, kicks: list[tuple[int, str]], k: int, n: int, rng: Any) -> int:
        """Run the kicks whose foot meets the ball after physics step ``k``; returns the next one's step."""
        for at, agent in kicks:
            if at == k:
                self.kick(agent, rng)
        later = [at for at, _ in kicks if at > k]
        return later[0] if later else n + 1

    def kick(self, agent: str, rng: Any) -> None:
        """The foot meets the ball (or misses it): the kick's contact moment."""
        settings = self.settings
        x, y, heading = self.robots[agent].pose
        bx, by = self.ball.position
        dx, dy = bx - x, by - y
        reach = math.hypot(dx, dy) - settings.robot_radius
        bearing = abs(wrap_angle(math.atan2(dy, dx) - heading))
        hit = reach <= settings.kick_reach and bearing <= settings.kick_cone
        if hit:
            speed = settings.kick_speed * (1.0 + settings.kick_speed_noise * float(rng.standard_normal()))
            speed = min(max(speed, 0.0), 2.0 * settings.kick_speed)
            angle = heading + settings.kick_angle_noise * float(rng.standard_normal())
            self.ball.set_velocity(speed * math.cos(angle), speed * math.sin(angle))
            self._attacker_touch(agent)
            self.plan_keeper()
            self.plan_projections(self._remaining_time())
        self.kicks_this_step[agent] = "hit" if hit else "miss"
        self.kicks.append(KickEvent(agent, self.physics_count * settings.dt, x, y, wrap_angle(heading), hit))

    def _remaining_time(self) -> float:
        """Seconds left in the current time step."""
        n = self.settings.steps_per_time_step
        return (n - (self.physics_count % n)) * self.settings.dt

    def plan_keeper(self) -> None:
        """Point the goalkeeper at its target for the ball's current roll (when the ball's velocity changed)."""
        if self.keeper.plan(self.ball_raw):
            self.plan_projections(self._remaining_time())  # the keeper may now reach an attacker

    # -- solid bodies ---------------------------------------------------------------------------------
    def plan_projections(self, horizon: float) -> None:
        """Decide which robot pairs, posts and field edges could meet within ``horizon`` seconds.

        Checking everything after every physics step would cost more than the physics. Each robot
        can move at most ``reach`` (its speed times the horizon); a pair can only meet if its gap is
        less than both reaches plus what pushes by the other robots could add. A robot can only be
        pushed by robots it can meet, so its margin to a post or an edge is its reach plus the
        reaches of the robots it is connected to by such pairs.
        """
        settings = self.settings
        robots = self.robots
        lf, ls, _ = settings.walk_speed
        reach = {}
        for name in ATTACKERS:
            f, s, _ = robots[name].command
            reach[name] = math.hypot(f, s) * horizon
        reach[DEFENDER] = math.hypot(lf, ls) * horizon if self.defender.released else 0.0
        moving = self.keeper.moving or self.ball.moving
        reach[KEEPER] = settings.keeper_speed * horizon if moving else 0.0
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
        gap = 2 * settings.robot_radius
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
        area = settings.robot_area
        edges = []
        posts = []
        post_gap = settings.robot_radius + settings.field.post_radius
        for name in (*ATTACKERS, DEFENDER):
            margin = sum(reach[other] for other in group[name])
            if margin == 0.0:
                continue
            x, y = where[name]
            if min(x - area.x_min, area.x_max - x, y - area.y_min, area.y_max - y) < margin + 1e-9:
                edges.append(robots[name].raw)
            for px, py in (settings.field.left_post, settings.field.right_post):
                if math.hypot(x - px, y - py) < post_gap + margin + 1e-9:
                    posts.append((robots[name].raw, px, py))
        self._pairs, self._edges, self._posts = pairs, edges, posts
        self._projections = bool(pairs or edges or posts)

    def project(self) -> None:
        """Keep robots apart, off the posts and inside the field (positions only)."""
        settings = self.settings
        gap = 2 * settings.robot_radius
        for a, b, share in self._pairs:
            push_apart(a, b, gap, share)
        post_gap = settings.robot_radius + settings.field.post_radius
        for body, px, py in self._posts:
            push_out_of_disc(body, px, py, post_gap)
        area = settings.robot_area
        for body in self._edges:
            clamp_position(body, area)

    # -- reading the world ----------------------------------------------------------------------------
    def read_state(self) -> State:
        """The world now: the four poses, then the ball's position and velocity (see :data:`State`)."""
        r = self.robots
        a0, a1, d, g = r[ATTACKER_0].raw, r[ATTACKER_1].raw, r[DEFENDER].raw, r[KEEPER].raw
        p0, p1, pd, pg = get_position(a0), get_position(a1), get_position(d), get_position(g)
        bp, bv = get_position(self.ball_raw), get_velocity(self.ball_raw)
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
