"""GraWoLF (Bowling and Veloso, 2003): policy-gradient actor-critic with the WoLF variable learning rate.

Numpy only. For one learner (which may act for several agents, sharing its weights):

- features ``phi(s, a)``: tile coding of the observation plus the action (:class:`~agents.tile_coding.TileCoder`)
  for ``Box`` observations, one-hot for ``Discrete`` ones;
- policy: Gibbs, ``pi(s, a) ∝ exp(theta . phi(s, a))``;
- critic: gradient-descent Sarsa(lambda), ``Q(s, a) = w . phi(s, a)``, accumulating traces
  ``e <- gamma^dt lambda e + phi(s, a)``, ``w <- w + beta (R + gamma^dt Q(s', a') - Q(s, a)) e``;
- actor: at every decision state ``s`` (reached ``t`` after the trial began),
  ``theta <- theta + delta gamma^t sum_a phi(s, a) pi(s, a) (Q(s, a) - sum_b pi(s, b) Q(s, b))``;
- WoLF: ``theta_avg`` is a per-weight running mean of ``theta`` over that weight's updates; the agent is
  winning in ``s`` iff ``sum_a pi_theta(s, a) Q(s, a) > sum_a pi_avg(s, a) Q(s, a)`` and then steps with
  ``delta_win``, else with ``delta_lose``. ``variant="slow"`` always uses ``delta_win``, ``"fast"`` always
  ``delta_lose``; the shares of updates that used the winning rate, and that *were* winning, are logged;
- decision rule: a new decision only when the observation's tiles changed since the last decision;
  otherwise the action is kept, no update happens, and the steps are merged into one transition.

Step sizes are totals, divided by the number of active weights per feature vector (the tilings). When a
transition ``(s, a, R, s')`` closes, in this order: the actor step at ``s`` (with the ``Q`` values and
policies computed when ``s`` was decided) and ``phi(s, a)`` into the trace, which change no ``Q``; the
decision at ``s'`` (so ``a'`` is drawn from the policy just updated) and ``Q(s', a')``; then the critic
step with ``delta = R + gamma^dt Q(s', a') - Q(s, a)``, both ``Q`` from the weights before it.
See ``docs/agents/grawolf.md``.

**Implementation.** The weights live in one table of rows ``(theta, theta_avg, count, w, E_j, F_j ...)``,
grouped into the feature map's cells (one row per action slot). A decision gathers its state's cells once,
into its agent's preallocated workspace; one matrix-vector product turns them into every action's
``theta . phi``, ``theta_avg . phi`` and ``Q``. When the decision closes, and if nothing else wrote to the
table since (a version counter says), one matrix product of ``[I | incidence]`` with the block stacked on
the per-action change (actor step, update counts, trace additions) gives the updated block, which is
scattered back: one gather and one scatter per decision, and about fifteen numpy calls in all (each costs
about a microsecond here, more than the arithmetic). The eligibility trace is kept in a lazy, exact form: with
``C_t`` the product of the trace decays so far, ``e_t = C_t E_t`` and ``w_t = W + D_t E_t - F_t``, where
``E += phi / C``, ``F += D phi / C`` and ``D += beta delta C`` each touch only the 16 active rows, so a step
costs the same however long the trace is; it is folded into ``W`` at the end of the episode (and
renormalised if ``C`` gets small).
"""

from __future__ import annotations

import operator
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import accumulate
from math import exp
from typing import Any, Literal

import numpy as np
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator
from agents.config import check_params, param
from agents.tile_coding import OneHot, TileCoder

THETA, AVG, COUNT, W = 0, 1, 2, 3  # table columns; then E_j, F_j for each agent j
# Fold the lazy trace into W when the decay product C gets this small: D E and F grow like 1 / C and
# cancel in w = W + D E - F, so C must not get so small that their rounding errors show.
_RENORMALISE_BELOW = 1e-8
_UNIFORM_BLOCK = 256  # uniform draws taken from the generator at once


@dataclass
class Config:
    """GraWoLF's hyperparameters (defaults: the values that learned the circle task in 4000 trials)."""

    variant: Literal["wolf", "slow", "fast"] = "wolf"  # WoLF switching, always delta_win, always delta_lose
    beta: float = param(0.5, low=0.0)  # critic step size, total over the tilings
    delta_win: float = param(3.0, low=0.0)  # actor step size when winning, total over the tilings
    delta_lose: float = param(12.0, low=0.0)  # actor step size when losing
    rate_decay: float = param(0.0, low=0.0)  # trials n0: every rate times 1/(1 + trials/n0); 0: constant rates
    lam: float = param(0.9, low=0.0, high=1.0)  # Sarsa(lambda)'s trace decay lambda
    gamma: float = param(0.8, low=0.0, high=1.0)  # discount per unit of time_unit
    time_unit: Literal["seconds", "steps", "auto"] = "auto"  # auto: seconds where the env reports dt
    num_tilings: int = param(16, low=1)  # offset tilings (Box observations)
    tile_widths: list[float] | None = None  # per observation dimension; None: a quarter of each Box range
    table_log2: int = param(16, low=4, high=30)  # hashed table of 2**table_log2 rows
    decision_rule: bool = True  # keep the action while the observation's tiles stay the same

    def validate(self) -> None:
        """Every field's type and range (:func:`agents.config.check_params`), then the cross-field rules."""
        check_params(self)
        if self.tile_widths is not None and any(w <= 0 for w in self.tile_widths):
            raise ValueError(f"tile_widths must all be positive, got {self.tile_widths}")
        if self.variant == "wolf" and self.delta_win > self.delta_lose:
            raise ValueError(
                f"WoLF learns slower when winning: delta_win ({self.delta_win}) must not exceed "
                f"delta_lose ({self.delta_lose})"
            )


@dataclass(slots=True)
class _Decision:
    """What was computed at one decision: reused for acting, for the actor step and for merging."""

    cells: np.ndarray  # the observation's active cells (one per tiling): its features, and its key
    key: bytes  # cells.tobytes(), compared at every step (decision rule: same cells, same features)
    action: int
    weights: list[float]  # exp(theta . phi(s, a) - max): the Gibbs policy, unnormalised
    avg_prefs: list[float]  # theta_avg . phi(s, a): the average policy's preferences
    q: list[float]  # Q of every action, from the weights when the decision was taken
    time: float  # since the trial began, learner time unit
    obs: Any = None  # the observation object it was made for (not saved)
    # Not saved either: the table version of the block gathered into the agent's workspace (-1: none,
    # gather again), and what turns q into Q with the agent's newer D (Q = q + (D - delta_sum) * trace).
    version: int = -1
    trace: list[float] | None = None  # the deciding agent's E summed per action
    delta_sum: float = 0.0  # its D when the decision was taken
    # Made by observe() for the next observation and not yet handed out by act(). act() must return it
    # even for an equal but new observation object (a joint learner's team view is built anew per call).
    unreturned: bool = False

    def policy(self) -> np.ndarray:
        weights = np.array(self.weights)
        return weights / weights.sum()


@dataclass(slots=True)
class _Memory:
    """Per agent, per episode: the open decision, merged steps, and the lazy trace."""

    decision: _Decision | None = None
    pending_reward: float = 0.0  # steps merged by the decision rule, discounted to the decision
    pending_elapsed: float = 0.0
    decay_product: float = 1.0  # C
    delta_sum: float = 0.0  # D
    last_elapsed: float | None = None  # duration of the previous transition (trace decay)
    touched: list[np.ndarray] | None = None  # per update, the cells whose E, F columns it wrote


class _Workspace:
    """One agent's preallocated arrays: its open decision's gathered block, with the update's per-action
    change stacked below it so that one matrix product gives the updated block."""

    def __init__(self, tilings: int, slots: int, actions: int, columns: int, count_vector: np.ndarray) -> None:
        positions = tilings * slots
        self.stack = np.zeros((positions + actions, columns))
        block = self.stack[:positions]
        self.cells = block.reshape(tilings, slots, columns)  # the gather's target
        self.flat = block.reshape(-1)  # the kernel's input
        self.change = self.stack[positions:]  # (actions, columns); zero but for COUNT between updates
        self.change[:, COUNT] = count_vector
        self.change_theta = self.change[:, THETA]


class GraWoLF(Learner):
    """GraWoLF for agents with ``Discrete`` actions and ``Box`` (tile coding) or ``Discrete`` observations."""

    def __init__(self, spec: LearnerSpec, config: Config) -> None:
        config.validate()
        if not isinstance(spec.action_space, spaces.Discrete):
            raise TypeError(f"learner {spec.name!r}: GraWoLF needs a Discrete action space, got {spec.action_space}")
        self.name = spec.name
        self.config = config
        self.gamma = config.gamma
        self.time_unit = config.time_unit
        self.num_actions = int(spec.action_space.n)
        self.action_start = int(spec.action_space.start)
        self.features = _make_features(spec, config, self.num_actions)
        self.agents = tuple(spec.agents)
        self._agent_column = {agent: W + 1 + 2 * j for j, agent in enumerate(self.agents)}  # E_j; F_j is next
        self.table = np.zeros((self.features.table_size, W + 1 + 2 * len(self.agents)))
        self.rng = np.random.default_rng(spec.seed)
        # The policy's uniform draws, taken from rng a block at a time (the same stream as one at a time,
        # at a fraction of the per-call cost); kept in pop order and saved with the state.
        self._uniforms: list[float] = []
        self.trials = 0
        self.updates = 0  # actor updates
        self.win_rate_updates = 0  # ... that used delta_win
        self.winning_updates = 0  # ... where the winning test held
        self._episode_updates = 0
        self._memory: dict[str, _Memory] = {agent: _Memory() for agent in self.agents}
        features = self.features
        tilings, slots, n = features.num_tilings, features.slots, self.num_actions
        columns = self.table.shape[1]
        # The table seen as cells of `slots` rows: one fancy index gathers a state's every row.
        self._cell_table = self.table.reshape(features.num_cells, slots, columns)
        # A gathered block, flattened, has position t * slots + slot for tiling t's row of that slot.
        # Action a's active rows are positions t * slots + slot[t, a]; `incidence` (positions, actions)
        # marks them, so one matmul turns a block into per-action sums, and one spreads per-action steps
        # back onto the rows.
        positions = tilings * slots
        self._incidence = np.zeros((positions, n))
        for action in range(n):
            self._incidence[np.arange(tilings) * slots + features.slot[:, action], action] = 1.0
        self._inv_tilings = 1.0 / tilings
        self._always_win, self._switch = config.variant == "slow", config.variant == "wolf"
        self._lam = config.lam
        self._decision_rule = config.decision_rule
        self._rate_values = self._rates()  # (beta, delta_win, delta_lose) per tiling, refreshed every episode
        # One matrix-vector product turns a gathered block into per-action sums of theta, theta_avg,
        # W - sum_j F_j and each E_j: the kernel is the incidence (rows -> actions) times a column selection.
        # Q adds sum_j D_j E_j, D_j being agent j's lazy trace scale (its memory's delta_sum, mirrored
        # here in agent order for _q).
        select = np.zeros((columns, 3 + len(self.agents)))
        select[THETA, 0] = select[AVG, 1] = select[W, 2] = 1.0
        for j, column in enumerate(self._agent_column.values()):
            select[column + 1, 2] = -1.0
            select[column, 3 + j] = 1.0
        self._kernel = np.einsum("pa,cm->pcma", self._incidence, select).reshape(positions * columns, -1)
        self._delta_sums = [0.0] * len(self.agents)
        self._agent_index = {agent: j for j, agent in enumerate(self.agents)}
        # The update of a decision state's block adds `incidence @ M`, M (actions, columns): the actor's
        # per-action step in THETA, phi(s, a)'s trace additions in E_j and F_j, and in COUNT a vector whose
        # spread is 1 on every row (with two slots per tiling, the two extreme actions cover every row).
        # The workspace stacks M under the block, so `[I | incidence] @ [block; M]` is the whole update.
        count_vector = None
        for candidate in (np.eye(n)[0] + np.eye(n)[-1], np.ones(n)):
            if np.array_equal(self._incidence @ candidate, np.ones(positions)):
                count_vector = candidate
                break
        if count_vector is None:  # pragma: no cover - every feature map here has one of the two
            raise ValueError(f"learner {self.name!r}: no action vector covers every feature row once")
        self._augmented = np.hstack([np.eye(positions), self._incidence])
        self._workspaces = {agent: _Workspace(tilings, slots, n, columns, count_vector) for agent in self.agents}
        self._updated = np.zeros((positions, columns))  # the product's output, scattered back
        self._updated_cells = self._updated.reshape(tilings, slots, columns)
        self._updated_theta = self._updated[:, THETA]
        self._updated_average = self._updated[:, AVG]
        self._updated_count = self._updated[:, COUNT]
        self._version = 0  # bumped at every write to the table: a gathered block is then stale
        self._fold_mix = {}  # per agent, _fold_trace's column mix: its D and C entries set at each fold
        for agent, column in self._agent_column.items():
            mix = self._fold_mix[agent] = np.eye(columns)
            mix[column + 1, W] = -1.0
            mix[column + 1, column + 1] = 0.0

    # -- acting -------------------------------------------------------------------------------------
    def act(self, agent: str, obs: Any, explore: bool = True) -> int:
        memory = self._memory_of(agent)
        decision = memory.decision
        if decision is not None and (decision.unreturned or decision.obs is obs):  # observe() decided already
            decision.unreturned = False
            return decision.action + self.action_start
        cells = self.features.cells(obs)
        key = cells.tobytes()
        if decision is not None and self._decision_rule and key == decision.key:
            decision.obs = obs
            return decision.action + self.action_start
        time = 0.0 if decision is None else decision.time
        memory.decision = self._decide(agent, memory, obs, cells, key, time, sample=True)
        return memory.decision.action + self.action_start

    def _look(self, obs: Any) -> _Decision:
        return self._decide(None, None, obs, self.features.cells(obs), b"", 0.0, sample=False)

    def policy(self, obs: Any) -> np.ndarray:
        """The Gibbs policy's probabilities at ``obs`` (no side effects)."""
        return self._look(obs).policy()

    def average_policy(self, obs: Any) -> np.ndarray:
        """The policy of the average weights at ``obs``."""
        return _softmax(np.array(self._look(obs).avg_prefs))

    def q_values(self, obs: Any) -> np.ndarray:
        """The critic's ``Q(obs, a)`` for every action, with the current weights."""
        return np.array(self._look(obs).q)

    def _decide(
        self,
        agent: str | None,
        memory: _Memory | None,
        obs: Any,
        cells: np.ndarray,
        key: bytes,
        time: float,
        sample: bool,
    ) -> _Decision:
        """A decision at ``obs``; with ``sample``, for ``agent``, gathered into its workspace."""
        n = self.num_actions
        if sample:
            sums = self._gather(self._workspaces[agent], cells)
        else:
            sums = self._cell_table[cells].ravel().dot(self._kernel).tolist()
        prefs, avg_prefs, q = sums[:n], sums[n : 2 * n], self._q(sums)
        top = max(prefs)
        weights = [exp(p - top) for p in prefs]
        if not sample:
            return _Decision(cells, key, -1, weights, avg_prefs, q, time, obs)
        cumulative = list(accumulate(weights))
        # The first action whose cumulative weight exceeds a uniform draw in [0, total).
        uniforms = self._uniforms
        if not uniforms:
            uniforms.extend(reversed(self.rng.random(_UNIFORM_BLOCK).tolist()))
        action = min(bisect_right(cumulative, uniforms.pop() * cumulative[-1]), n - 1)
        j = 3 + self._agent_index[agent]
        trace = sums[j * n : (j + 1) * n]
        return _Decision(cells, key, action, weights, avg_prefs, q, time, obs, self._version, trace, memory.delta_sum)

    def _gather(self, workspace: _Workspace, cells: np.ndarray) -> list[float]:
        """Gather the cells' block into ``workspace``; return the kernel's per-action sums of theta,
        theta_avg, W - sum_j F_j and each E_j."""
        self._cell_table.take(cells, axis=0, out=workspace.cells, mode="clip")  # cells are in range
        return workspace.flat.dot(self._kernel).tolist()

    def _q(self, sums: list[float]) -> list[float]:
        """Every action's ``Q`` from the kernel's per-action sums, with the current D_j."""
        n = self.num_actions
        q = sums[2 * n : 3 * n]
        for j, delta_sum in enumerate(self._delta_sums):
            if delta_sum:
                q = [v + delta_sum * e for v, e in zip(q, sums[(3 + j) * n : (4 + j) * n], strict=True)]
        return q

    def _set_delta_sum(self, agent: str, memory: _Memory, value: float) -> None:
        memory.delta_sum = value
        self._delta_sums[self._agent_index[agent]] = value

    # -- learning -----------------------------------------------------------------------------------
    def start_episode(self, agents: Sequence[str]) -> None:
        for agent in agents:
            memory = self._memory_of(agent)
            self._fold_trace(agent, memory, keep_trace=False)
            self._memory[agent] = _Memory()
        self._rate_values = self._rates()

    def observe(self, transition: Transition) -> Stats:
        agent = transition.agent
        memory = self._memory_of(agent)
        decision = memory.decision
        if decision is None:
            raise ValueError(f"learner {self.name!r}: a transition of {agent!r} arrived before it acted")
        if memory.pending_elapsed:
            reward = memory.pending_reward + self.gamma**memory.pending_elapsed * transition.reward
            elapsed = memory.pending_elapsed + transition.elapsed
        else:
            reward, elapsed = transition.reward, transition.elapsed
        next_obs = transition.next_obs
        done = transition.terminated or transition.truncated
        if not done:
            cells = self.features.cells(next_obs)
            key = cells.tobytes()
            if self._decision_rule and key == decision.key:
                # The paper's rule: the tiles did not change, so no new decision and no update.
                memory.pending_reward, memory.pending_elapsed = reward, elapsed
                decision.obs, decision.unreturned = next_obs, True
                return {}
        # The actor step and the trace's phi(s, a) leave every Q unchanged (w = W + D E - F): so Q(s, a)
        # here, and Q(s', a') of the next decision below, are the values before the critic step.
        q_sa = self._update(agent, memory, decision)
        next_decision = None
        if not done:
            time = transition.time + transition.elapsed
            next_decision = self._decide(agent, memory, next_obs, cells, key, time, sample=True)
            next_decision.unreturned = True
            bootstrap = next_decision.q[next_decision.action]
        elif transition.truncated:
            final = self._look(next_obs)
            bootstrap = float(final.policy() @ np.array(final.q))
        else:
            bootstrap = 0.0
        # Critic: D steps by the TD error, which moves every weight in the trace at once.
        td_error = reward + self.gamma**elapsed * bootstrap - q_sa
        self._set_delta_sum(agent, memory, memory.delta_sum + self._rate_values[0] * td_error * memory.decay_product)
        memory.last_elapsed = elapsed
        memory.decision = next_decision
        memory.pending_reward = memory.pending_elapsed = 0.0
        if done:
            self._fold_trace(agent, memory, keep_trace=False)
            self._memory[agent] = _Memory()
        return {}

    def _rates(self) -> tuple[float, float, float]:
        scale = self._inv_tilings
        if self.config.rate_decay > 0:
            scale /= 1.0 + self.trials / self.config.rate_decay
        c = self.config
        return c.beta * scale, c.delta_win * scale, c.delta_lose * scale

    def _update(self, agent: str, memory: _Memory, decision: _Decision) -> float:
        """The actor step at the decision's state and ``phi(s, a)`` into the trace; returns ``Q(s, a)``.

        The block gathered into the agent's workspace when the decision was made is updated and written
        back (gathered again if the table changed since: another agent of a shared learner wrote, or a fold).
        The 7-action vectors are Python floats: for vectors this short, numpy's per-call cost is most of
        the time (see benchmarks/learner_speed.py).
        """
        _, delta_win, delta_lose = self._rate_values
        q = decision.q
        weights = decision.weights
        total = sum(weights)
        value = sum(map(operator.mul, weights, q)) / total
        top = max(decision.avg_prefs)
        avg_weights = [exp(p - top) for p in decision.avg_prefs]
        avg_value = sum(map(operator.mul, avg_weights, q)) / sum(avg_weights)
        # Actor: WoLF picks the rate from the values of the current and the average policy under Q.
        winning = value > avg_value  # is_winning(), on floats
        use_win = self._always_win or (self._switch and winning)
        self.updates += 1
        self._episode_updates += 1
        self.win_rate_updates += use_win
        self.winning_updates += winning
        scale = (delta_win if use_win else delta_lose) * self.gamma**decision.time / total
        # Critic's trace: decay it (the product C) before phi(s, a) goes into the lazy E and F.
        if memory.last_elapsed is not None:
            memory.decay_product *= self.gamma**memory.last_elapsed * self._lam
            if memory.decay_product < _RENORMALISE_BELOW:
                self._fold_trace(agent, memory, keep_trace=True)
        action, cells = decision.action, decision.cells
        workspace = self._workspaces[agent]
        if decision.version == self._version:
            # Only this agent's D moved since the decision: Q(s, a) = W + D E - F, with the newer D.
            q_sa = q[action] + (memory.delta_sum - decision.delta_sum) * decision.trace[action]
        else:
            q_sa = self._q(self._gather(workspace, cells))[action]
        column = self._agent_column[agent]
        inverse = 1.0 / memory.decay_product
        change = workspace.change
        workspace.change_theta[:] = [
            scale * w * (v - value) for w, v in zip(weights, q, strict=True)
        ]  # delta gamma^t pi f_w
        change[action, column] = inverse
        change[action, column + 1] = memory.delta_sum * inverse
        self._augmented.dot(workspace.stack, self._updated)  # theta, the update counts, E and F
        change[action, column] = change[action, column + 1] = 0.0
        average = self._updated_average
        average += (self._updated_theta - average) / self._updated_count  # the per-weight running mean of theta
        self._cell_table[cells] = self._updated_cells
        self._version += 1
        if memory.touched is None:
            memory.touched = []
        memory.touched.append(cells)  # a superset of phi's rows: folding the others adds zero
        return q_sa

    def _fold_trace(self, agent: str, memory: _Memory, keep_trace: bool) -> None:
        """W += D E - F on the touched cells; keep e = C E as the new E (C = 1) or clear the trace."""
        if not memory.touched:
            return
        column = self._agent_column[agent]
        # Whole cells, gathered and written back at once: a cell listed twice gets the same values twice.
        # There is one cells array per update, and consecutive decisions share most cells, so each
        # tiling's repeats of the previous update's cell are dropped first.
        stacked = np.array(memory.touched)
        fresh = np.ones(stacked.shape, dtype=bool)
        np.not_equal(stacked[1:], stacked[:-1], out=fresh[1:])
        cells = stacked[fresh]
        # One product mixes the columns: W + D E - F into W, C E (or 0) into E, 0 into F.
        mix = self._fold_mix[agent]
        mix[column, W] = memory.delta_sum
        mix[column, column] = memory.decay_product if keep_trace else 0.0
        block = self._cell_table.take(cells, axis=0, mode="clip")  # cells are in range
        # As one (rows, columns) product: matmul of the 3-D block would loop over its cells.
        self._cell_table[cells] = block.reshape(-1, block.shape[-1]).dot(mix).reshape(block.shape)
        self._version += 1
        if not keep_trace:  # (a kept trace keeps its cells: a superset, folding the others adds zero)
            memory.touched = None
        self._set_delta_sum(agent, memory, 0.0)
        memory.decay_product = 1.0

    def end_episode(self) -> Stats:
        self.trials += 1
        episode_updates, self._episode_updates = self._episode_updates, 0
        return {
            "win_rate_share": self.win_rate_updates / self.updates if self.updates else 0.0,
            "winning_share": self.winning_updates / self.updates if self.updates else 0.0,
            "updates": float(episode_updates),
        }

    def _memory_of(self, agent: str) -> _Memory:
        try:
            return self._memory[agent]
        except KeyError:
            raise ValueError(f"learner {self.name!r} acts for {list(self.agents)}, not for {agent!r}") from None

    # -- state --------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Weights (only the rows ever touched), counters, RNG and the per-agent episode memory."""
        rows = np.flatnonzero(self.table.any(axis=1))
        memory = {}
        for agent, m in self._memory.items():
            d = m.decision
            saved = None
            if d is not None:
                saved = {
                    "cells": d.cells,
                    "action": d.action,
                    "weights": list(d.weights),
                    "avg_prefs": list(d.avg_prefs),
                    "q": list(d.q),
                    "time": d.time,
                }
                if d.unreturned:  # only then, so that checkpoints without one stay as they were
                    saved["unreturned"] = True
            memory[agent] = {
                "decision": saved,
                "pending_reward": m.pending_reward,
                "pending_elapsed": m.pending_elapsed,
                "decay_product": m.decay_product,
                "delta_sum": m.delta_sum,
                "last_elapsed": m.last_elapsed,
                "touched": None if m.touched is None else np.array(m.touched),  # (updates, tilings)
            }
        return {
            "features": self.features.describe(),
            "agents": list(self.agents),
            "table_shape": list(self.table.shape),
            "rows": rows,
            "values": self.table[rows],
            "rng": generator_state(self.rng),
            "uniforms": list(self._uniforms),
            "trials": self.trials,
            "updates": self.updates,
            "win_rate_updates": self.win_rate_updates,
            "winning_updates": self.winning_updates,
            "episode_updates": self._episode_updates,
            "memory": memory,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if state["features"] != self.features.describe():
            raise ValueError(
                f"learner {self.name!r}: saved features {state['features']} differ from this config's "
                f"{self.features.describe()}"
            )
        if list(state["table_shape"]) != list(self.table.shape):
            raise ValueError(f"learner {self.name!r}: saved table {state['table_shape']}, built {self.table.shape}")
        self.table[:] = 0.0
        self.table[np.asarray(state["rows"], dtype=np.intp)] = state["values"]
        restore_generator(self.rng, state["rng"])
        self._uniforms = [float(u) for u in state.get("uniforms", [])]
        self.trials = int(state["trials"])
        self.updates = int(state["updates"])
        self.win_rate_updates = int(state["win_rate_updates"])
        self.winning_updates = int(state["winning_updates"])
        self._episode_updates = int(state["episode_updates"])
        saved_agents = list(state["agents"])
        for agent, m in state["memory"].items():
            memory = _Memory()
            d = m["decision"]
            if d is not None:
                if "avg_prefs" not in d or "cells" not in d:
                    raise ValueError(
                        f"learner {self.name!r}: the saved decision of {agent!r} is from an older GraWoLF "
                        f"(fields {sorted(d)}); retrain, or resume with the version that wrote it"
                    )
                cells = np.asarray(d["cells"], dtype=np.intp)
                memory.decision = _Decision(
                    cells,
                    cells.tobytes(),
                    int(d["action"]),
                    [float(x) for x in d["weights"]],
                    [float(x) for x in d["avg_prefs"]],
                    [float(x) for x in d["q"]],
                    float(d["time"]),
                    unreturned=bool(d.get("unreturned", False)),
                )  # version -1: gathered again from the restored table
            memory.pending_reward = float(m["pending_reward"])
            memory.pending_elapsed = float(m["pending_elapsed"])
            memory.decay_product = float(m["decay_product"])
            memory.delta_sum = float(m["delta_sum"])
            memory.last_elapsed = None if m["last_elapsed"] is None else float(m["last_elapsed"])
            memory.touched = None if m["touched"] is None else list(np.asarray(m["touched"], dtype=np.intp))
            target = self.agents[saved_agents.index(agent)] if agent in saved_agents else agent
            self._memory[target] = memory
            self._set_delta_sum(target, memory, memory.delta_sum)
        self._rate_values = self._rates()
        self._version += 1


def is_winning(pi: np.ndarray, avg_pi: np.ndarray, q: np.ndarray) -> bool:
    """WoLF's test: the current policy's value under Q beats the average policy's (strictly)."""
    return float(pi @ q) > float(avg_pi @ q)


def _softmax(prefs: np.ndarray) -> np.ndarray:
    z = np.exp(prefs - prefs.max())
    return z / z.sum()


def _make_features(spec: LearnerSpec, config: Config, num_actions: int) -> TileCoder | OneHot:
    space = spec.observation_space
    if isinstance(space, spaces.Discrete):
        return OneHot(int(space.n), num_actions)
    if isinstance(space, spaces.Box) and len(space.shape) == 1:
        widths = config.tile_widths
        if widths is None:
            if not space.is_bounded():
                raise ValueError(
                    f"learner {spec.name!r}: tile_widths are needed for the unbounded observation space {space}"
                )
            widths = ((space.high - space.low) / 4.0).tolist()
        if len(widths) != space.shape[0]:
            raise ValueError(
                f"learner {spec.name!r}: {len(widths)} tile_widths for a {space.shape[0]}-dimensional observation"
            )
        return TileCoder(widths, num_actions, config.num_tilings, 2**config.table_log2)
    raise TypeError(f"learner {spec.name!r}: GraWoLF needs a Discrete or 1-D Box observation space, got {space}")


def build(spec: LearnerSpec, config: Config) -> GraWoLF:
    return GraWoLF(spec, config)


__all__ = ["Config", "GraWoLF", "build", "is_winning"]
