"""A hand-written attacking team for the free kick: the reference that shows the task can be solved.

Each attacker uses one skill, :meth:`ScriptedAttackers.line_up_and_kick`: walk around the ball to the
spot behind it on the line to a target (never touching it on the way), turn to face along that line,
and kick. The team's tactic decides the targets:

* ``"pass"`` (the default): while the ball waits at its free-kick spot, the attacker nearer to it
  passes to its teammate, who stands and faces the ball. When the ball has come to rest elsewhere,
  the attacker nearer to it shoots ``far_post_margin`` inside the far post (the post farther from
  the ball across the goal). While the ball rolls, both stand and face it.
* ``"direct"``: the nearer attacker shoots at the far post at once, as a single player would. The
  defender covers the goal mouth, so this is the shot the task is designed to block.

The policy reads only the observations (the 18 values; the teammate's view is the same vector with
the two poses swapped), so it drives the ParallelEnv, the AEC form and the joint-action view alike.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from marl_envs.core.geometry import wrap_angle
from marl_envs.free_kick.env import FreeKickEnv
from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1, ATTACKERS

TACTICS = ("pass", "direct")


def teammate_view(observation: np.ndarray) -> np.ndarray:
    """The observation as the teammate sees it: the first two poses swapped, the rest shared."""
    view = np.array(observation, copy=True)
    view[0:3], view[3:6] = observation[3:6], observation[0:3]
    return view


class ScriptedAttackers:
    """The scripted attacking team (see the module docstring for the tactics).

    Args:
        env: the free-kick env whose geometry, speeds and kick zone the team plans with (a
            :class:`FreeKickEnv`, or a wrapper exposing one as ``.unwrapped`` / ``.env``).
        tactic: ``"pass"`` or ``"direct"``.
        far_post_margin: how far inside the far post the shot aims, metres.
        spot_gap: gap between the robot's edge and the ball at the kicking spot, metres.
        orbit_radius: distance from the ball at which the robot circles it, metres.
        heading_tolerance: largest heading error at which it kicks, rad.
        position_tolerance: largest distance from the kicking spot at which it kicks, metres.
    """

    def __init__(
        self,
        env: Any,
        tactic: str = "pass",
        far_post_margin: float = 0.25,
        spot_gap: float = 0.04,
        orbit_radius: float = 0.35,
        heading_tolerance: float = 0.005,
        position_tolerance: float = 0.03,
    ) -> None:
        if tactic not in TACTICS:
            raise ValueError(f"tactic must be one of {TACTICS}, got {tactic!r}")
        self.env = _free_kick_env(env)
        self.tactic = tactic
        e = self.env
        self.far_post_margin = far_post_margin
        self.spot_distance = e.robot_radius + e.ball_radius + spot_gap
        if self.spot_distance - e.robot_radius > e.kick_reach:
            raise ValueError(
                f"spot_gap={spot_gap!r} puts the ball outside the kick zone (kick_reach={e.kick_reach:g} m)"
            )
        self.orbit_radius = max(orbit_radius, self.spot_distance + 0.05)
        self.heading_tolerance = heading_tolerance
        self.position_tolerance = position_tolerance
        self._dt = 1.0 / e.physics_hz
        self._n = e.physics_hz  # physics steps per 1-s walk
        self._rest_speed = 1e-9

    # -- the team ------------------------------------------------------------------------------------
    def __call__(
        self, observations: dict[str, np.ndarray], infos: dict[str, dict[str, Any]] | None = None
    ) -> dict[str, np.ndarray]:
        """One action per agent in ``observations`` (busy agents get a neutral walk, which is ignored)."""
        actions = {}
        for agent, obs in observations.items():
            ready = True if infos is None else infos.get(agent, {}).get("ready", True)
            actions[agent] = self.act(obs) if ready else self.stand()
        return actions

    def joint_action(self, observation: np.ndarray) -> np.ndarray:
        """The 10-value action of the joint-action view, from attacker_0's observation."""
        return np.concatenate([self.act(observation), self.act(teammate_view(observation))]).astype(np.float32)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action of the attacker whose observation this is."""
        obs = np.asarray(obs, dtype=np.float64)
        own, mate = obs[0:3], obs[3:6]
        ball, ball_velocity = obs[6:8], obs[8:10]
        if math.hypot(*ball_velocity) > self._rest_speed:
            return self.receive(own, ball, ball_velocity)
        nearer = math.hypot(*(own[:2] - ball)) <= math.hypot(*(mate[:2] - ball))
        if not nearer:
            return self.face(own, ball)
        at_start = math.hypot(*(ball - np.asarray(self.env.ball_start))) < 1e-6
        if self.tactic == "pass" and at_start:
            return self.line_up_and_kick(own, ball, mate[:2])
        return self.line_up_and_kick(own, ball, self.shot_target(ball))

    def shot_target(self, ball: np.ndarray) -> np.ndarray:
        """``far_post_margin`` inside the post farther from the ball (across the goal)."""
        left, right = self.env.field.left_post, self.env.field.right_post
        if ball[1] <= 0.0:
            return np.array([left[0], left[1] - self.far_post_margin])
        return np.array([right[0], right[1] + self.far_post_margin])

    # -- skills --------------------------------------------------------------------------------------
    def stand(self) -> np.ndarray:
        """Walk with zero velocity for one step."""
        return np.array([1.0, 0.0, 0.0, 0.0, 0.0], dtype=np.float32)

    def kick(self) -> np.ndarray:
        return np.array([0.0, 1.0, 0.0, 0.0, 0.0], dtype=np.float32)

    def face(self, own: np.ndarray, point: np.ndarray) -> np.ndarray:
        """Turn on the spot toward ``point``."""
        heading = math.atan2(point[1] - own[1], point[0] - own[0])
        return self.walk(own, own[:2], heading)

    def receive(self, own: np.ndarray, ball: np.ndarray, ball_velocity: np.ndarray) -> np.ndarray:
        """While the ball rolls: if it is coming this way, step onto its line (to meet it head-on, so it
        stops in front instead of glancing off); in any case face it."""
        speed = math.hypot(*ball_velocity)
        direction = ball_velocity / speed
        offset = own[:2] - ball
        along = float(offset @ direction)
        if along > 0.0 and along < speed * speed / (2.0 * self.env.ball_friction) + self.spot_distance:
            closest = ball + along * direction
            miss = closest - own[:2]
            if math.hypot(*miss) < self.orbit_radius:
                facing = math.atan2(-direction[1], -direction[0])
                return self.walk(own, own[:2] + miss, facing)
        return self.face(own, ball)

    def line_up_and_kick(self, own: np.ndarray, ball: np.ndarray, target: np.ndarray) -> np.ndarray:
        """One step of: circle the ball to the spot behind it on the line to ``target``, face along it, kick."""
        direction = np.asarray(target, dtype=np.float64) - ball
        aim = math.atan2(direction[1], direction[0])
        spot = ball - self.spot_distance * np.array([math.cos(aim), math.sin(aim)])
        position, heading = own[:2], own[2]
        if (
            math.hypot(*(position - spot)) <= self.position_tolerance
            and abs(wrap_angle(heading - aim)) <= self.heading_tolerance
        ):
            return self.kick()
        # Where around the ball the robot is, and where the spot is (angles seen from the ball).
        robot_angle = math.atan2(position[1] - ball[1], position[0] - ball[0])
        spot_angle = aim + math.pi
        gap = wrap_angle(spot_angle - robot_angle)
        distance = math.hypot(*(position - ball))
        if abs(gap) > 0.35 or distance < self.spot_distance - 0.01:
            # Circle the ball at orbit_radius, at most ~0.25 m of arc per step (what the walk can do).
            step = math.copysign(min(abs(gap), 0.25 / self.orbit_radius), gap)
            angle = robot_angle + step
            waypoint = ball + self.orbit_radius * np.array([math.cos(angle), math.sin(angle)])
            return self.walk(own, waypoint, aim)
        return self.walk(own, spot, aim)

    def walk(self, own: np.ndarray, destination: np.ndarray, heading: float) -> np.ndarray:
        """The walk action that ends one step at ``destination`` facing ``heading``, as far as the limits allow.

        The robot turns at a constant rate while walking with a constant body-frame velocity, so its
        world path is an arc; the body-frame velocity is solved from the exact discrete sum of the
        physics steps, then scaled down uniformly if an axis would exceed its limit (the path keeps
        its direction and falls short).
        """
        lf, ls, lt = self.env.walk_speed
        turn_error = wrap_angle(heading - own[2])
        turn = min(max(turn_error, -lt), lt)  # rad/s over the 1-s walk
        # Displacement = R(theta0) @ M @ v_body with M = dt * sum_k R(k * turn * dt).
        angles = own[2] + turn * self._dt * np.arange(self._n)
        m = self._dt * np.array(
            [[np.cos(angles).sum(), -np.sin(angles).sum()], [np.sin(angles).sum(), np.cos(angles).sum()]]
        )
        displacement = np.asarray(destination, dtype=np.float64) - own[:2]
        forward, sideways = np.linalg.solve(m, displacement)
        scale = max(abs(forward) / lf, abs(sideways) / ls, 1.0)
        return np.array([1.0, 0.0, forward / scale / lf, sideways / scale / ls, turn / lt], dtype=np.float32)


def _free_kick_env(env: Any) -> FreeKickEnv:
    """The FreeKickEnv inside ``env`` (itself, a Gymnasium/PettingZoo wrapper, or the JAL view)."""
    seen = 0
    while not isinstance(env, FreeKickEnv) and seen < 10:
        seen += 1
        for name in ("parallel_env", "sim", "unwrapped", "env"):
            inner = getattr(env, name, None)
            if inner is not None and inner is not env:
                env = inner
                break
        else:
            break
    if not isinstance(env, FreeKickEnv):
        raise TypeError(f"ScriptedAttackers needs a free_kick env, got {type(env).__name__}")
    return env


def scripted_policy(env: Any, tactic: str = "pass") -> ScriptedAttackers:
    """The scripted team for ``env`` (what ``marl rollout free_kick --policy scripted`` plays)."""
    return ScriptedAttackers(env, tactic=tactic)


#: The scripted policies by name, as the ``scripted`` learner type and ``marl rollout`` name them: one per
#: tactic, each playing either attacker (or the whole team through the joint-action view).
POLICIES: dict[str, tuple[str, ...]] = {tactic: ATTACKERS for tactic in TACTICS}


def policy(name: str, seed: int | None = None, *, agent: str | None = None, env: Any = None, **kwargs: Any):
    """The scripted team's tactic ``name`` as a callable ``observation -> action`` for one attacker.

    The callable is the team's :meth:`ScriptedAttackers.act` (one attacker's 5-value action from its own
    observation); ``.joint_action`` of the same object gives the joint-action view's 10 values. ``env``
    (the free-kick env it plays in) is required: the team plans with its geometry. ``seed`` is accepted
    for a uniform interface; the team draws no random numbers.
    """
    if name not in POLICIES:
        raise ValueError(f"unknown free_kick scripted policy {name!r}; expected one of {sorted(POLICIES)}")
    if agent is not None and agent not in POLICIES[name]:
        raise ValueError(f"free_kick scripted policy {name!r} plays {' or '.join(POLICIES[name])}, not {agent!r}")
    if env is None:
        raise ValueError(f"free_kick scripted policy {name!r} needs the env it plays in (env=...)")
    team = ScriptedAttackers(env, tactic=name, **kwargs)
    return team.act


__all__ = [
    "ATTACKERS",
    "ATTACKER_0",
    "ATTACKER_1",
    "POLICIES",
    "TACTICS",
    "ScriptedAttackers",
    "policy",
    "scripted_policy",
    "teammate_view",
]
