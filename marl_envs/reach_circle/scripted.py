"""Scripted players for the circle task: fixed opponents, baselines and the game's sanity checks.

Each policy sees only its own agent's observation (the 7-value rotated view, or the 8 global values with
``obs_mode="global"``) and returns a ``Discrete(7)`` action, or with ``continuous=True`` the matching
``Box(-1, 1, (1,))`` action ``[(k - 3) / 3]``::

    from marl_envs import reach_circle_v0
    from marl_envs.reach_circle.scripted import policy

    env = reach_circle_v0.parallel_env()
    attacker, defender = policy("feint"), policy("block")
    observations, _ = env.reset(seed=0)
    while env.agents:
        actions = {"attacker": attacker(observations["attacker"]), "defender": defender(observations["defender"])}
        observations, rewards, terminations, truncations, infos = env.step(actions)

| name     | plays    | what it does |
|----------|----------|--------------|
| `random` | either   | a uniformly random action every decision |
| `centre` | attacker | always action 3: straight at the circle's centre |
| `block`  | defender | always action 3: the midpoint of the attacker and the centre, on the attacker's line |
| `feint`  | attacker | circles while the defender it sees blocks its line to the centre, dashes once it does not |
| `lead`   | defender | blocks where the attacker will be once the latency and the held target have passed |

In the rotated observation the attacker lies on the positive x axis at distance ``d`` and the action line
is the y axis: action ``k`` names the point ``(0, (k - 3) d / 2)``; the attacker drives to it, the
defender to the midpoint between the attacker and it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

ATTACKER, DEFENDER = "attacker", "defender"
CENTRE_ACTION = 3

Policy = Callable[[Any], Any]


def _rotated_view(observation: Any) -> tuple[float, ...]:
    """The 7-value rotated view of either observation mode (the global 8 values are turned here)."""
    values = np.asarray(observation, dtype=np.float64).ravel()
    if values.shape == (7,):
        return tuple(float(v) for v in values)
    if values.shape == (8,):
        from marl_envs.reach_circle.env import rotated_view

        return rotated_view(tuple(float(v) for v in values))
    raise ValueError(f"a reach_circle observation has 7 (rotated) or 8 (global) values, got shape {values.shape}")


class RandomPolicy:
    """Uniform over the seven actions, from its own seeded generator: the paper's "random" opponent."""

    def __init__(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, observation: Any) -> int:
        return int(self.rng.integers(7))


class CentrePolicy:
    """The attacker that always names the circle's centre, and lets its navigation take it around."""

    def __call__(self, observation: Any) -> int:
        return CENTRE_ACTION


class BlockPolicy:
    """The defender that always takes action 3: the midpoint of the attacker (as it sees it) and the centre.

    Without latency this is very hard to beat: it stays on the attacker's line at half the distance, so it
    needs only half the attacker's sideways speed to keep up.
    """

    def __call__(self, observation: Any) -> int:
        return CENTRE_ACTION


class FeintPolicy:
    """The attacker that exploits latency: circle while the line is blocked, dash the moment it opens.

    The defender it sees is ``latency`` seconds old. While that defender lies within ``clearance`` of the
    straight path to the centre, the attacker runs sideways (toward the action line's end
    ``circle_action`` points from the centre, away from the side the seen defender stands on, so the
    defender is drawn off its line). As soon as the seen defender is off the path, it dashes at the
    centre and keeps dashing while it is still closing in. A defender that reacts only to what it saw a
    latency ago, and then holds its target for a decision period, is wrong-footed by that change of
    direction: it is still running sideways when the attacker goes in. Without latency the defender sees
    the dash at once, and the feint does not work.

    A dash that stops closing in (the attacker bounced off the defender), or a new episode (the distance
    jumps up), ends the dash. Call :meth:`reset` between episodes all the same when you can.

    Args:
        clearance: distance from the path at which the seen defender counts as blocking it, metres
            (the navigation's own ``2 * robot_radius + margin`` by default).
        circle_action: how many points from the centre (1, 2 or 3) the sideways target lies.
    """

    def __init__(self, clearance: float = 2 * 0.09 + 0.05, circle_action: int = 3) -> None:
        if not (isinstance(clearance, int | float) and math.isfinite(clearance) and clearance > 0):
            raise ValueError(f"feint: clearance must be a positive distance in metres, got {clearance!r}")
        if isinstance(circle_action, bool) or circle_action not in (1, 2, 3):
            raise ValueError(f"feint: circle_action must be 1, 2 or 3 (points from the centre), got {circle_action!r}")
        self.clearance = float(clearance)
        self.circle_action = circle_action
        self.reset()

    def reset(self) -> None:
        """Forget the running dash (a new episode)."""
        self._dashing = False
        self._last_distance = math.inf

    def __call__(self, observation: Any) -> int:
        d, _, _, x, y, _, _ = _rotated_view(observation)
        # Still closing in (with a millimetre of slack for a glancing contact): the dash goes on.
        self._dashing = self._dashing and d <= self._last_distance + 1e-3
        self._last_distance = d
        if self._dashing or not _blocks_path(d, x, y, self.clearance):
            self._dashing = True
            return CENTRE_ACTION
        # Run away from the side the defender stands on (toward -u when it is on the +u side). A defender
        # on the line within float32 rounding (as at reset) counts as centred: run toward +u.
        direction = -1 if y > 1e-4 else 1
        return CENTRE_ACTION + direction * self.circle_action


class LeadPolicy:
    """The defender that blocks where the attacker is going, not where it was seen.

    It sees the attacker ``latency`` seconds late and holds its target for a decision period, so it aims
    at the attacker's line extrapolated ``lead_time`` seconds ahead along the attacker's seen sideways
    velocity ``v_t``: the midpoint of that predicted line lies ``v_t * lead_time / 2`` off the seen one,
    which action ``3 + 2 * v_t * lead_time / d`` names (rounded, within 0..6).

    Args:
        lead_time: how far ahead to extrapolate, seconds (latency plus the decision period by default).
    """

    def __init__(self, lead_time: float = 0.2) -> None:
        if not (isinstance(lead_time, int | float) and math.isfinite(lead_time) and lead_time >= 0):
            raise ValueError(f"lead: lead_time must be a non-negative number of seconds, got {lead_time!r}")
        self.lead_time = float(lead_time)

    def __call__(self, observation: Any) -> int:
        d, _, v_tangential, *_ = _rotated_view(observation)
        if d <= 1e-9:
            return CENTRE_ACTION
        offset = 2.0 * v_tangential * self.lead_time / d
        return int(min(6, max(0, round(CENTRE_ACTION + offset))))


def _blocks_path(d: float, x: float, y: float, clearance: float) -> bool:
    """Whether a defender at ``(x, y)`` lies within ``clearance`` of the segment from ``(d, 0)`` to the centre."""
    s = min(max(x, 0.0), max(d, 0.0))
    return (x - s) ** 2 + y * y < clearance * clearance


@dataclass(frozen=True)
class ScriptedPolicy:
    """A named scripted policy: which agents it can play and how to build it."""

    name: str
    agents: tuple[str, ...]
    factory: Callable[..., Policy]
    seeded: bool = False  # whether it draws random numbers (then it takes the seed)

    @property
    def summary(self) -> str:
        return (self.factory.__doc__ or "").strip().splitlines()[0]


POLICIES: dict[str, ScriptedPolicy] = {
    spec.name: spec
    for spec in (
        ScriptedPolicy("random", (ATTACKER, DEFENDER), RandomPolicy, seeded=True),
        ScriptedPolicy("centre", (ATTACKER,), CentrePolicy),
        ScriptedPolicy("block", (DEFENDER,), BlockPolicy),
        ScriptedPolicy("feint", (ATTACKER,), FeintPolicy),
        ScriptedPolicy("lead", (DEFENDER,), LeadPolicy),
    )
}


def policy(
    name: str,
    seed: int | None = None,
    *,
    agent: str | None = None,
    env: Any = None,
    continuous: bool | None = None,
    **kwargs: Any,
) -> Policy:
    """The scripted policy ``name`` as a callable ``observation -> action``.

    Args:
        name: one of :data:`POLICIES`.
        seed: seeds the policy's own generator (only ``random`` draws).
        agent: if given, the agent that will play it; a policy written for the other role is refused.
        env: if given, the env it will play in: ``feint``'s clearance and ``lead``'s lead time are then
            taken from its geometry and timing (``2 * robot_radius + margin``; latency plus the decision
            period), and ``continuous`` from its action space.
        continuous: return ``Box(-1, 1, (1,))`` actions (``[(k - 3) / 3]``) for ``continuous_actions=True``.
        **kwargs: the policy's own arguments (see its class); they win over what ``env`` implies.
    """
    if name not in POLICIES:
        raise ValueError(f"unknown reach_circle scripted policy {name!r}; expected one of {sorted(POLICIES)}")
    spec = POLICIES[name]
    if agent is not None and agent not in spec.agents:
        raise ValueError(
            f"reach_circle scripted policy {name!r} plays {' or '.join(spec.agents)}, not {agent!r}; "
            f"policies for {agent!r}: {sorted(n for n, s in POLICIES.items() if agent in s.agents)}"
        )
    if env is not None:
        env = getattr(env, "unwrapped", env)
        implied = {
            "feint": {"clearance": 2 * env.robot_radius + env.margin},
            "lead": {"lead_time": env.latency + env.decision_period},
        }.get(name, {})
        kwargs = {**implied, **kwargs}
        if continuous is None:
            continuous = env.continuous_actions
    play = spec.factory(seed, **kwargs) if spec.seeded else spec.factory(**kwargs)
    if not continuous:
        return play

    def continuous_play(observation: Any) -> np.ndarray:
        return np.array([(play(observation) - CENTRE_ACTION) / CENTRE_ACTION], dtype=np.float32)

    continuous_play.__doc__ = type(play).__doc__
    return continuous_play


@dataclass(frozen=True)
class Matchup:
    """What :func:`play_matchup` measured: per episode, the attacker's discounted reward and arrival time."""

    discounted: tuple[float, ...]  # gamma ** T when the attacker reached the circle at T, else 0
    times: tuple[float | None, ...]  # T, or None when it did not reach the circle

    @property
    def mean(self) -> float:
        """The attacker's expected discounted reward: the number the papers' figures plot."""
        return sum(self.discounted) / len(self.discounted)

    @property
    def reached(self) -> float:
        """The share of episodes in which the attacker reached the circle."""
        return sum(t is not None for t in self.times) / len(self.times)


def play_matchup(
    attacker: str, defender: str, episodes: int, seed: int = 0, gamma: float = 0.8, **env_kwargs: Any
) -> Matchup:
    """Play two scripted policies against each other on ``reach_circle_v0(**env_kwargs)``.

    Episode k is ``reset(seed=seed + k)``; the attacker's and the defender's policies are seeded ``seed``
    and ``seed + 1`` (only ``random`` draws) and reset before every episode. ``gamma`` discounts per
    second, as the GraWoLF paper does (0.8).
    """
    from marl_envs.reach_circle.env import ReachCircleEnv

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"play_matchup: episodes must be a positive integer, got {episodes!r}")
    env = ReachCircleEnv(**env_kwargs)
    players = {ATTACKER: policy(attacker, seed, agent=ATTACKER, env=env)}
    players[DEFENDER] = policy(defender, seed + 1, agent=DEFENDER, env=env)
    discounted, times = [], []
    for episode in range(episodes):
        observations, _ = env.reset(seed=seed + episode)
        for player in players.values():
            getattr(player, "reset", lambda: None)()
        while env.agents:
            actions = {agent: play(observations[agent]) for agent, play in players.items()}
            observations, rewards, terminations, _, infos = env.step(actions)
        reached = terminations[ATTACKER]
        discounted.append(rewards[ATTACKER] * gamma ** infos[ATTACKER]["time"])
        times.append(infos[ATTACKER]["time"] if reached else None)
    return Matchup(tuple(discounted), tuple(times))
