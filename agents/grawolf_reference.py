"""GraWoLF written as the paper's equations: a dense-numpy reference for :mod:`agents.grawolf`.

Bowling and Veloso, "Simultaneous Adversarial Multi-Robot Learning" (IJCAI 2003), section 4. For one
learner (its agents share ``theta``, ``theta_avg`` and ``w``; each has its own trace ``e``), with binary
features ``phi(s, a)`` (the same tile coding as :mod:`agents.grawolf`) and ``dt`` a transition's duration::

    pi(s, a)  = exp(theta . phi(s, a)) / sum_b exp(theta . phi(s, b))                Gibbs policy
    Q_w(s, a) = w . phi(s, a)                                                         critic
    f_w(s, a) = Q_w(s, a) - sum_b pi(s, b) Q_w(s, b)                                  advantage (eq. 6)
    winning   = sum_a pi_theta(s, a) Q_w(s, a) > sum_a pi_avg(s, a) Q_w(s, a)         WoLF test (eq. 7)
    theta    <- theta + delta gamma^t sum_a phi(s, a) pi(s, a) f_w(s, a)              actor (eq. 3),
                delta = delta_win if winning else delta_lose, t the time since the trial began
    theta_avg <- theta_avg + (theta - theta_avg) / n, n the weight's update count   average policy
    e        <- gamma^dt_prev lambda e + phi(s, a)                                    trace (eq. 4)
    w        <- w + beta (R + gamma^dt Q_w(s', a') - Q_w(s, a)) e                     Sarsa(lambda) (eq. 5)

Every array is dense over the whole table (``phi(s)`` is an ``(actions, rows)`` 0/1 matrix), so a step
costs O(rows): a reference to read and to test :class:`agents.grawolf.GraWoLF` against, not to train
with. It computes what that learner computes, in the same order: when a transition ``s -> s'`` closes,
the actor step at ``s`` (with the ``pi``, ``pi_avg`` and ``Q`` of the moment ``s`` was decided), the
trace, the decision at ``s'`` (a uniform draw from the learner's generator), then the critic step with
both ``Q`` from the weights before it. The values agree to rounding: see ``tests/agents/test_grawolf_reference.py``.
Not a registered learner type.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator
from agents.grawolf import Config, _make_features


@dataclass
class Decision:
    """What was known when ``s`` was decided: the actor step at ``s`` uses these, not newer values."""

    phi: np.ndarray  # (actions, rows): phi(s, a) for every a
    action: int
    pi: np.ndarray  # pi_theta(s, .)
    avg_pi: np.ndarray  # pi_avg(s, .)
    q: np.ndarray  # Q_w(s, .)
    time: float  # t: since the trial began
    obs: Any = None  # the observation object decided at (act() after observe() returns this decision)


@dataclass
class Memory:
    """One agent's episode: its open decision, steps merged by the decision rule, and its trace."""

    e: np.ndarray
    decision: Decision | None = None
    pending_reward: float = 0.0  # R of the merged steps, discounted to the decision
    pending_elapsed: float = 0.0
    last_elapsed: float | None = None  # dt of the previous transition: the trace's decay


def gibbs(prefs: np.ndarray) -> np.ndarray:
    """pi(s, .) from the preferences theta . phi(s, .) (shifted by their maximum, which pi ignores)."""
    z = np.exp(prefs - prefs.max())
    return z / z.sum()


def is_winning(pi: np.ndarray, avg_pi: np.ndarray, q: np.ndarray) -> bool:
    """Eq. 7: the current policy is worth more under Q_w than the average policy (strictly)."""
    return bool(pi @ q > avg_pi @ q)


class GraWoLFReference(Learner):
    """The paper's equations on dense arrays; same :class:`~agents.grawolf.Config` as the fast learner."""

    def __init__(self, spec: LearnerSpec, config: Config) -> None:
        config.validate()
        if not isinstance(spec.action_space, spaces.Discrete):
            raise TypeError(f"learner {spec.name!r}: GraWoLF needs a Discrete action space, got {spec.action_space}")
        self.config, self.gamma, self.time_unit = config, config.gamma, config.time_unit
        self.num_actions, self.action_start = int(spec.action_space.n), int(spec.action_space.start)
        self.features = _make_features(spec, config, self.num_actions)
        rows = self.features.table_size
        self.theta, self.theta_avg, self.count, self.w = (np.zeros(rows) for _ in range(4))
        self.rng = np.random.default_rng(spec.seed)  # the fast learner's generator: the same draws
        self.memory = {agent: Memory(np.zeros(rows)) for agent in spec.agents}
        self.trials = self.updates = self.win_rate_updates = self.winning_updates = self.episode_updates = 0
        self.rates = self.step_sizes()

    def step_sizes(self) -> tuple[float, float, float]:
        """(beta, delta_win, delta_lose) per active weight: the totals over the tilings, decayed by trials."""
        decay = 1.0 + self.trials / self.config.rate_decay if self.config.rate_decay > 0 else 1.0
        c, tilings = self.config, self.features.num_tilings
        return c.beta / tilings / decay, c.delta_win / tilings / decay, c.delta_lose / tilings / decay

    def phi(self, obs: Any) -> np.ndarray:
        """phi(s, a) for every action as rows of a 0/1 matrix: one active tile per tiling (tile_coding.py)."""
        rows = self.features.cells(obs)[:, None] * self.features.slots + self.features.slot  # (tilings, actions)
        phi = np.zeros((self.num_actions, self.features.table_size))
        phi[np.arange(self.num_actions), rows] = 1.0
        return phi

    def decide(self, phi: np.ndarray, time: float, obs: Any) -> Decision:
        """Draw a ~ pi(s, .) by inverting its cumulative distribution at one uniform draw."""
        pi = gibbs(phi @ self.theta)
        action = min(int(np.searchsorted(np.cumsum(pi), self.rng.random(), side="right")), self.num_actions - 1)
        return Decision(phi, action, pi, gibbs(phi @ self.theta_avg), phi @ self.w, time, obs)

    def act(self, agent: str, obs: Any, explore: bool = True) -> int:
        """The open decision's action if observe() decided at ``obs`` or its features are unchanged.

        The Gibbs policy explores by itself, so ``explore`` changes nothing (as in the fast learner).
        """
        d = self.memory[agent].decision
        if d is not None and d.obs is obs:  # the trainer acts at the very next_obs observe() just decided at
            return d.action + self.action_start
        phi = self.phi(obs)
        if d is not None and self.config.decision_rule and np.array_equal(phi, d.phi):
            d.obs = obs
            return d.action + self.action_start
        self.memory[agent].decision = self.decide(phi, 0.0 if d is None else d.time, obs)
        return self.memory[agent].decision.action + self.action_start

    def actor_step(self, d: Decision) -> None:
        """Eq. 3 with the WoLF rate of eq. 7, then the average policy: a running mean per updated weight."""
        _, delta_win, delta_lose = self.rates
        winning = is_winning(d.pi, d.avg_pi, d.q)
        use_win = self.config.variant == "slow" or (self.config.variant == "wolf" and winning)
        delta = delta_win if use_win else delta_lose
        advantage = d.q - d.pi @ d.q  # f_w(s, .), eq. 6
        self.theta += delta * self.gamma**d.time * (d.phi.T @ (d.pi * advantage))
        updated = d.phi.any(axis=0)  # every weight of phi(s, .): the rows this update touched
        self.count[updated] += 1.0
        self.theta_avg[updated] += (self.theta[updated] - self.theta_avg[updated]) / self.count[updated]
        self.updates, self.episode_updates = self.updates + 1, self.episode_updates + 1
        self.win_rate_updates += use_win
        self.winning_updates += winning

    def start_episode(self, agents: Sequence[str]) -> None:
        for agent in agents:
            self.memory[agent] = Memory(np.zeros(self.features.table_size))  # e <- 0: a new trial
        self.rates = self.step_sizes()

    def trace_step(self, m: Memory, phi_sa: np.ndarray) -> None:
        """Eq. 4: e <- gamma^dt_prev lambda e + phi(s, a), dt_prev the previous transition's duration."""
        if m.last_elapsed is not None:
            m.e *= self.gamma**m.last_elapsed * self.config.lam
        m.e += phi_sa

    def critic_step(self, m: Memory, reward: float, elapsed: float, q_next: float, q_sa: float) -> None:
        """Eq. 5: w <- w + beta (R + gamma^dt Q_w(s', a') - Q_w(s, a)) e."""
        self.w += self.rates[0] * (reward + self.gamma**elapsed * q_next - q_sa) * m.e

    def observe(self, transition: Transition) -> Stats:
        """A transition s -> s' closes: actor at s, trace, decision at s', critic (the fast learner's order)."""
        m, tr = self.memory[transition.agent], transition
        d = m.decision
        if d is None:
            raise ValueError(f"a transition of {tr.agent!r} arrived before it acted")
        reward = m.pending_reward + self.gamma**m.pending_elapsed * tr.reward  # R of the semi-Markov step
        elapsed = m.pending_elapsed + tr.elapsed
        done = tr.terminated or tr.truncated
        phi_next = self.phi(tr.next_obs)
        if not done and self.config.decision_rule and np.array_equal(phi_next, d.phi):
            # The paper's decision rule: the features did not change, so keep a, merge the steps, no update.
            m.pending_reward, m.pending_elapsed, d.obs = reward, elapsed, tr.next_obs
            return {}
        self.actor_step(d)
        self.trace_step(m, d.phi[d.action])
        q_sa = d.phi[d.action] @ self.w  # neither step above changed w
        following = None
        if not done:  # a' ~ pi(s', .) of the theta just updated; Q_w(s', a') before the critic step
            # t at s': the last merged step's start plus its duration, as the fast learner counts it.
            following = self.decide(phi_next, tr.time + tr.elapsed, tr.next_obs)
            q_next = following.q[following.action]
        elif tr.truncated:  # cut off: bootstrap from the policy's expected Q_w(s', .)
            q_next = gibbs(phi_next @ self.theta) @ (phi_next @ self.w)
        else:
            q_next = 0.0
        self.critic_step(m, reward, elapsed, q_next, q_sa)
        m.decision, m.last_elapsed, m.pending_reward, m.pending_elapsed = following, elapsed, 0.0, 0.0
        if done:
            self.memory[tr.agent] = Memory(np.zeros(self.features.table_size))
        return {}

    def end_episode(self) -> Stats:
        self.trials += 1
        episode_updates, self.episode_updates = self.episode_updates, 0
        updates = max(self.updates, 1)  # no update yet: both shares 0
        return {
            "win_rate_share": self.win_rate_updates / updates,
            "winning_share": self.winning_updates / updates,
            "updates": float(episode_updates),
        }

    def state_dict(self) -> dict[str, Any]:
        """The weights, counters and generator (at an episode boundary: the open decisions are not saved)."""
        names = ("theta", "theta_avg", "count", "w", "trials", "updates", "win_rate_updates", "winning_updates")
        return {"rng": generator_state(self.rng)} | {name: getattr(self, name) for name in names}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        for name in ("theta", "theta_avg", "count", "w"):
            getattr(self, name)[:] = state[name]
        restore_generator(self.rng, state["rng"])
        for name in ("trials", "updates", "win_rate_updates", "winning_updates"):
            setattr(self, name, int(state[name]))
        self.rates = self.step_sizes()
