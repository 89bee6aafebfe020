"""The one env loop: any PettingZoo ``ParallelEnv``, agents mapped to learners, semi-Markov transitions.

:class:`Runner` plays episodes (training or evaluation, the same code path); :class:`agents.trainer.Trainer`
adds the budget, the evaluation schedule, metrics, checkpoints, resume and the progress display. The CLI,
the evaluations, ``marl rollout``, the benchmarks and the tests all go through these two classes.

How an episode runs (see also ``docs/training.md``)::

    obs, infos = env.reset(seed)
    loop while env.agents:
        every slot (an agent, or a team with a joint learner) that is ready decides: learner.act(...)
        busy agents repeat their last action (the env ignores it)
        env.step(actions)
        every open transition adds gamma^tau * reward and the step's duration (dt seconds, or 1 step)
        a slot that is ready again, or done, closes its transition and hands it to its learner
        learners' end_step(); at the end of the episode, end_episode()

A slot is ready when ``infos[agent]["ready"]`` says so (every step for envs without that key); a team is
ready when any member is. ``tau`` is the time from the decision to the step's start (``reward_at:
start``, the usual ``r_t + gamma r_{t+1} + ...``) or to its end (``reward_at: end``: a reward arriving at
the end of a 0.1 s step counts ``gamma^0.1``, so the circle task's return is ``gamma^T``, T the time the
attacker reached the circle, as in the paper).
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from agents import checkpoint as ckpt
from agents.base import TIME_UNITS, Learner, LearnerSpec, Stats, Transition
from agents.config import LearnerEntry, RunConfig
from agents.env_factory import make_env
from agents.registry import learner_module
from agents.run_dir import latest_checkpoint


def episode_seed(run_seed: int, episode: int) -> int:
    """The env seed of training episode ``episode`` (0-based): a function of the run seed only."""
    return int(np.random.SeedSequence(run_seed, spawn_key=(0, episode)).generate_state(1)[0])


def learner_seed(run_seed: int, name: str) -> np.random.SeedSequence:
    """A learner's own seed, keyed by its name so that adding a learner changes no other learner's draws."""
    return np.random.SeedSequence(run_seed, spawn_key=(1, zlib.crc32(name.encode())))


# -- slots: an agent, or a team acting through a joint learner --------------------------------------
class Controller:
    """One configured learner and the agents (or team) it controls."""

    def __init__(self, name: str, entry: LearnerEntry, learner: Learner, ids: tuple[str, ...]) -> None:
        self.name = name
        self.entry = entry
        self.learner = learner
        self.ids = ids  # what act() is called with
        self.frozen = entry.frozen
        if learner.time_unit not in TIME_UNITS:
            raise ValueError(f"learner {name!r}: time_unit {learner.time_unit!r}; expected one of {TIME_UNITS}")
        if not 0.0 <= float(learner.gamma) <= 1.0:
            raise ValueError(f"learner {name!r}: gamma {learner.gamma!r}; expected a number in [0, 1]")


class _Slot:
    """The open transition of one acting id (an agent, or a team acting through a joint learner).

    :class:`_AgentSlot` and :class:`_TeamSlot` differ only in how they read the env: where the action
    goes, what observation the learner sees, and what reward, end and readiness the step brings.
    """

    # Slots: the env loop reads and writes these several times per agent and step.
    __slots__ = (
        "action",
        "clock",
        "controller",
        "done",
        "elapsed",
        "explore",
        "gamma",
        "id",
        "learner",
        "learns",
        "members",
        "obs",
        "open",
        "reward",
        "seconds",
        "start",
    )  # fmt: skip

    def __init__(self, controller: Controller, actor_id: str, members: tuple[str, ...]) -> None:
        self.controller = controller
        self.learner = controller.learner
        self.id = actor_id
        self.members = members
        self.gamma = float(controller.learner.gamma)
        self.seconds = False  # count time in seconds (infos dt) rather than steps
        self.learns = False  # hand transitions to the learner in this episode
        self.explore = False  # act with training-time exploration in this episode
        self.reset()

    def reset(self) -> None:
        self.clock = 0.0  # episode time, learner unit
        self.open = False
        self.done = False

    def decide(self, obs: Any, action: Any) -> None:
        """Open a transition: the learner chose ``action`` on seeing ``obs``."""
        self.obs, self.action = obs, action
        self.reward, self.elapsed, self.start = 0.0, 0.0, self.clock
        self.open = True

    def accumulate(
        self,
        rewards: Mapping[str, float],
        reward: float,
        dt: float,
        at_end: bool,
        returns: dict[str, float],
        discounted: dict[str, float],
    ) -> None:
        """Add a step of ``dt`` (learner time unit): its ``reward`` into the open transition, discounted from
        the decision, and each member's env reward into the episode's returns, discounted from t = 0."""
        for m in self.members:
            reward_m = rewards.get(m, 0.0)
            if reward_m:
                returns[m] += reward_m
                discounted[m] += self.gamma ** (self.clock + dt if at_end else self.clock) * reward_m
        if reward:
            self.reward += self.gamma ** (self.elapsed + dt if at_end else self.elapsed) * reward
        self.elapsed += dt
        self.clock += dt

    def transition(self, obs: Mapping[str, Any], info: Any, terminated: bool, truncated: bool) -> Transition:
        """The open transition, closed at the observation ``obs`` of the step just taken."""
        return Transition(
            self.id,
            self.obs,
            self.action,
            self.reward,
            self.next_view(obs),
            self.elapsed,
            terminated,
            truncated,
            self.start,
            info,
        )

    # The env-facing half, per kind of slot.
    def view(self, obs: Mapping[str, Any]) -> Any:
        raise NotImplementedError

    def next_view(self, obs: Mapping[str, Any]) -> Any:
        raise NotImplementedError

    def put_actions(self, actions: dict[str, Any], live: Sequence[str]) -> None:
        raise NotImplementedError

    def step_outcome(
        self, rewards: Mapping[str, Any], terminations: Mapping[str, Any], truncations: Mapping[str, Any], infos: Any
    ) -> tuple[Any, float, bool, bool, bool]:
        """``(info, reward, terminated, truncated, ready)`` of the step just taken, for this slot."""
        raise NotImplementedError


class _AgentSlot(_Slot):
    """One env agent acting for itself."""

    __slots__ = ()
    joint = False

    def view(self, obs: Mapping[str, Any]) -> Any:
        return obs[self.id]

    def next_view(self, obs: Mapping[str, Any]) -> Any:
        # (an agent that left the env without terminating keeps its last observation)
        return obs.get(self.id, self.obs)

    def put_actions(self, actions: dict[str, Any], live: Sequence[str]) -> None:
        actions[self.id] = self.action

    def step_outcome(
        self, rewards: Mapping[str, Any], terminations: Mapping[str, Any], truncations: Mapping[str, Any], infos: Any
    ) -> tuple[Any, float, bool, bool, bool]:
        m = self.id
        info = infos[m]
        return info, float(rewards[m]), bool(terminations[m]), bool(truncations[m]), info.get("ready", True)


class _TeamSlot(_Slot):
    """A team acting through one joint learner: one joint action split among the members, one team
    reward (``team_reward``: first, sum or mean), ready when any member is, done when all are."""

    __slots__ = ("_split", "env_actions", "first_obs", "last_obs", "team_reward")
    joint = True

    def __init__(self, controller: Controller, team: str, members: tuple[str, ...], env: Any) -> None:
        self.first_obs = controller.entry.joint_observation == "first"
        self.team_reward = controller.entry.team_reward
        self._split = _joint_splitter([env.action_space(m) for m in members], team)
        super().__init__(controller, team, members)

    def reset(self) -> None:
        super().reset()
        self.last_obs: dict[str, Any] = {}
        self.env_actions: dict[str, Any] = {}

    def view(self, obs: Mapping[str, Any]) -> Any:
        for m in self.members:
            if m in obs:
                self.last_obs[m] = obs[m]
        if self.first_obs:
            return self.last_obs[self.members[0]]
        return np.concatenate([np.asarray(self.last_obs[m], dtype=np.float32).ravel() for m in self.members])

    next_view = view

    def decide(self, obs: Any, action: Any) -> None:
        super().decide(obs, action)
        self.env_actions = dict(zip(self.members, self._split(action), strict=True))

    def put_actions(self, actions: dict[str, Any], live: Sequence[str]) -> None:
        for member, action in self.env_actions.items():
            if member in live:
                actions[member] = action

    def step_outcome(
        self, rewards: Mapping[str, Any], terminations: Mapping[str, Any], truncations: Mapping[str, Any], infos: Any
    ) -> tuple[Any, float, bool, bool, bool]:
        members = self.members
        info = next((infos[m] for m in members if m in infos), {})
        reward = _team_reward([float(rewards[m]) for m in members if m in rewards], self.team_reward)
        terminated = any(terminations.get(m, False) for m in members)
        truncated = not terminated and all(terminations.get(m, True) or truncations.get(m, True) for m in members)
        ready = any(infos[m].get("ready", True) for m in members if m in infos)
        return info, reward, terminated, truncated, ready


def _joint_splitter(member_spaces: list[spaces.Space], team: str):
    if all(isinstance(s, spaces.Box) for s in member_spaces):
        sizes = np.cumsum([int(np.prod(s.shape)) for s in member_spaces])[:-1]
        shapes = [s.shape for s in member_spaces]
        dtypes = [s.dtype for s in member_spaces]

        def split_box(action: Any) -> list[np.ndarray]:
            parts = np.split(np.asarray(action).ravel(), sizes)
            return [p.reshape(shape).astype(dt) for p, shape, dt in zip(parts, shapes, dtypes, strict=True)]

        return split_box
    if all(isinstance(s, spaces.Discrete) for s in member_spaces):
        dims = tuple(int(s.n) for s in member_spaces)
        starts = [int(s.start) for s in member_spaces]

        def split_discrete(action: Any) -> list[int]:
            return [int(i) + s for i, s in zip(np.unravel_index(int(action), dims), starts, strict=True)]

        return split_discrete
    raise TypeError(
        f"team {team!r}: a joint learner needs all members' actions Box or all Discrete, got {member_spaces}"
    )


def joint_spaces(env: Any, entry: LearnerEntry, team: str) -> tuple[spaces.Space, spaces.Space]:
    """The observation and action spaces a joint learner sees for ``entry.agents``."""
    members = entry.agents
    obs_spaces = [env.observation_space(m) for m in members]
    act_spaces = [env.action_space(m) for m in members]
    if entry.joint_observation == "first":
        obs_space = obs_spaces[0]
    elif all(isinstance(s, spaces.Box) for s in obs_spaces):
        obs_space = spaces.Box(
            np.concatenate([s.low.ravel() for s in obs_spaces]).astype(np.float32),
            np.concatenate([s.high.ravel() for s in obs_spaces]).astype(np.float32),
            dtype=np.float32,
        )
    else:
        raise TypeError(f"team {team!r}: joint_observation 'concat' needs Box observations, got {obs_spaces}")
    if all(isinstance(s, spaces.Box) for s in act_spaces):
        act_space = spaces.Box(
            np.concatenate([s.low.ravel() for s in act_spaces]),
            np.concatenate([s.high.ravel() for s in act_spaces]),
            dtype=act_spaces[0].dtype,
        )
    elif all(isinstance(s, spaces.Discrete) for s in act_spaces):
        act_space = spaces.Discrete(int(np.prod([int(s.n) for s in act_spaces])))
    else:
        _joint_splitter(act_spaces, team)  # raises the error
        raise AssertionError("unreachable")
    return obs_space, act_space


# -- one episode ------------------------------------------------------------------------------------
@dataclass
class EpisodeResult:
    steps: int
    time: float  # seconds where the env reports dt, else steps
    returns: dict[str, float]  # undiscounted sum of each agent's rewards
    discounted: dict[str, float]  # each agent's return discounted with its learner's gamma from t = 0
    outcome: str | None = None  # infos[agent]["outcome"] at the end, where the env reports one
    stats: dict[str, float] = field(default_factory=dict)  # learner stats, "<learner>/<key>"


class Runner:
    """An env and its controllers; plays one episode at a time, learning or not."""

    def __init__(
        self, config: RunConfig, env: Any | None = None, base_dir: Path | None = None, seed: int | None = None
    ) -> None:
        self.config = config
        self.env = env if env is not None else make_env(config.env.id, config.env.kwargs)
        self.base_dir = base_dir
        run_seed = config.seed if seed is None else seed
        possible = list(self.env.possible_agents)
        self.controllers: list[Controller] = []
        self.slots: list[_Slot] = []
        covered: set[str] = set()
        for name, entry in config.learners.items():
            unknown = [a for a in entry.agents if a not in possible]
            if unknown:
                raise ValueError(f"learners.{name}.agents: {unknown} are not agents of the env; it has {possible}")
            covered.update(entry.agents)
            module = learner_module(entry.type)
            if entry.joint:
                team = name
                obs_space, act_space = joint_spaces(self.env, entry, team)
                ids, members = (team,), tuple(entry.agents)
            else:
                obs_space, act_space = self._shared_spaces(name, entry.agents)
                ids, members = tuple(entry.agents), ()
            own_seed = run_seed if entry.seed is None else entry.seed
            spec = LearnerSpec(name, ids, obs_space, act_space, learner_seed(own_seed, name), members, self.env)
            learner = module.build(spec, entry.config)
            if entry.init:
                load_into(
                    learner, load_learner_state(entry.init, name, base_dir), f"learners.{name}.init {entry.init!r}"
                )
            controller = Controller(name, entry, learner, ids)
            self.controllers.append(controller)
            if entry.joint:
                self.slots.append(_TeamSlot(controller, name, members, self.env))
            else:
                self.slots.extend(_AgentSlot(controller, agent, (agent,)) for agent in entry.agents)
        missing = [a for a in possible if a not in covered]
        if missing:
            raise ValueError(f"env agents {missing} have no learner; add them to a learners.<name>.agents list")
        self._member_slot = {m: s for s in self.slots for m in s.members}
        self.learning = [c for c in self.controllers if not c.frozen]

    def _shared_spaces(self, name: str, agents: Sequence[str]) -> tuple[spaces.Space, spaces.Space]:
        obs_space = self.env.observation_space(agents[0])
        act_space = self.env.action_space(agents[0])
        for agent in agents[1:]:
            if self.env.observation_space(agent) != obs_space or self.env.action_space(agent) != act_space:
                raise ValueError(
                    f"learners.{name}: agents {agents[0]!r} and {agent!r} have different spaces, so they cannot "
                    "share one learner"
                )
        return obs_space, act_space

    def learner(self, name: str) -> Learner:
        for c in self.controllers:
            if c.name == name:
                return c.learner
        raise ValueError(f"no learner {name!r}; the run has {[c.name for c in self.controllers]}")

    def play(
        self,
        seed: int,
        learn: bool,
        explore: bool | None = None,
        reward_at: str | None = None,
        options: dict[str, Any] | None = None,
    ) -> EpisodeResult:
        """One episode from ``env.reset(seed=seed)``; learners update only if ``learn`` (and not frozen).

        ``options``: passed on to ``env.reset`` (a start curriculum's scenario); None passes none.

        ``explore`` (default: ``learn``) is passed to ``act``; in a learning episode frozen learners act
        with ``explore=False``. The loop is the module docstring's pseudocode.
        """
        env = self.env
        explore = learn if explore is None else explore
        at_end = (reward_at or self.config.train.reward_at) == "end"
        obs, infos = env.reset(seed=seed) if options is None else env.reset(seed=seed, options=options)
        has_dt = bool(infos) and all("dt" in infos[a] for a in infos)
        learning = self.learning if learn else []
        self._start_episode(has_dt, learning, explore, learn)
        # Only learners that override the per-step hook are called every step.
        step_hooks = [c for c in learning if type(c.learner).end_step is not Learner.end_step]
        stat_sums: dict[str, list[float]] = {}
        agents = list(env.agents)
        returns = dict.fromkeys(agents, 0.0)
        discounted = dict.fromkeys(agents, 0.0)
        steps, sim_time, outcome = 0, 0.0, None
        active = list(self.slots)
        while env.agents:
            actions: dict[str, Any] = {}
            for slot in active:
                if not slot.open:  # a slot's transition closes exactly when it is ready again
                    view = slot.view(obs)
                    slot.decide(view, slot.learner.act(slot.id, view, slot.explore))
                slot.put_actions(actions, env.agents)  # busy agents repeat their action (the env ignores it)
            obs, rewards, terminations, truncations, infos = env.step(actions)
            steps += 1
            finished = False
            for slot in active:
                info, reward, terminated, truncated, ready = slot.step_outcome(
                    rewards, terminations, truncations, infos
                )
                slot.accumulate(
                    rewards, reward, float(info["dt"]) if slot.seconds else 1.0, at_end, returns, discounted
                )
                done = terminated or truncated
                if done or ready:
                    if slot.learns:
                        stats = slot.learner.observe(slot.transition(obs, info, terminated, truncated))
                        _add_stats(stat_sums, slot.controller.name, stats)
                    slot.open = False
                    if done:
                        slot.done = finished = True
                        if "outcome" in info:
                            outcome = info["outcome"]
            sim_time += float(next(iter(infos.values()), {}).get("dt", 1.0)) if has_dt else 1.0
            if finished:
                active = [slot for slot in active if not slot.done]
            for c in step_hooks:
                _add_stats(stat_sums, c.name, c.learner.end_step())
        stats = {key: total / count for key, (total, count) in stat_sums.items()}
        for c in learning:
            for key, value in c.learner.end_episode().items():
                stats[f"{c.name}/{key}"] = float(value)
        return EpisodeResult(steps, sim_time, returns, discounted, outcome, stats)

    def _start_episode(self, has_dt: bool, learning: list[Controller], explore: bool, learn: bool) -> None:
        """Reset the slots, pick each one's time unit and who learns and explores; tell the learners."""
        for slot in self.slots:
            slot.reset()
            unit = slot.learner.time_unit
            if unit == "seconds" and not has_dt:
                raise ValueError(
                    f"learner {slot.controller.name!r} counts time in seconds, but the env reports no "
                    "infos[agent]['dt']; set its time_unit to 'steps' or 'auto'"
                )
            slot.seconds = unit == "seconds" or (unit == "auto" and has_dt)
        for c in self.controllers:
            c.learner.start_episode(c.ids)
        for slot in self.slots:
            slot.learns = slot.controller in learning
            # A frozen learner is a fixed policy: no training-time exploration, even in a training episode.
            slot.explore = explore and (slot.learns or not learn)


def _team_reward(rewards: list[float], how: str) -> float:
    if not rewards:
        return 0.0
    if how == "first":
        return rewards[0]
    return sum(rewards) if how == "sum" else sum(rewards) / len(rewards)


def _add_stats(sums: dict[str, list[float]], prefix: str, stats: Stats | None) -> None:
    if not stats:
        return
    for key, value in stats.items():
        entry = sums.setdefault(f"{prefix}/{key}", [0.0, 0])
        entry[0] += float(value)
        entry[1] += 1


def load_learner_state(init: str, name: str, base_dir: Path | None = None) -> dict[str, Any]:
    """A learner's state from ``PATH`` (a checkpoint file or a run dir, its newest checkpoint) or ``PATH#other``."""
    path_text, _, other = init.partition("#")
    path = Path(path_text)
    if not path.is_absolute() and base_dir is not None and not path.exists():
        path = base_dir / path
    if path.is_dir():
        newest = latest_checkpoint(path)
        if newest is None:
            raise FileNotFoundError(f"init {init!r}: run directory {path} has no checkpoints")
        path = newest
    state = ckpt.load(path)
    learners = state.get("learners") if isinstance(state, Mapping) else None
    if not isinstance(learners, Mapping):
        raise ValueError(f"init {init!r}: checkpoint {path} holds no learners (no 'learners' mapping)")
    key = other or name
    if key not in learners:
        raise ValueError(f"init {init!r}: checkpoint {path} has no learner {key!r}; it has {sorted(learners)}")
    if not isinstance(learners[key], Mapping):
        raise ValueError(f"checkpoint {path}: learners.{key}: expected a mapping, got {type(learners[key]).__name__}")
    return learners[key]


def load_into(learner: Learner, state: Any, where: str) -> None:
    """``learner.load_state_dict(state)``, with a state that does not fit refused as a ValueError naming ``where``.

    The checksum of a checkpoint shows it is intact, not who wrote it: a forged one can hold any tree.
    Learners index their state directly, so a key that is missing, an array of the wrong shape or a value
    of the wrong type surfaces as whatever error that indexing raises; this names the file and the field.
    """
    if not isinstance(state, Mapping):
        raise ValueError(f"{where}: expected a mapping of learner state, got {type(state).__name__}")
    try:
        learner.load_state_dict(state)
    except KeyError as err:
        raise ValueError(f"{where}: the saved state has no {err.args[0]!r} (it has {sorted(state)})") from err
    except (IndexError, TypeError, ValueError, AttributeError, RuntimeError, OverflowError) as err:
        message = " ".join(str(err).split())
        raise ValueError(f"{where}: the saved state does not fit this learner: {message}") from err


# -- summaries --------------------------------------------------------------------------------------
def summarise_episodes(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """Mean and standard deviation of each agent's (discounted) return, mean length, outcome counts."""
    agents = list(results[0].returns) if results else []
    summary: dict[str, Any] = {"episodes": len(results)}
    for agent in agents:
        disc = np.array([r.discounted[agent] for r in results])
        ret = np.array([r.returns[agent] for r in results])
        summary[f"discounted/{agent}/mean"] = float(disc.mean())
        summary[f"discounted/{agent}/std"] = float(disc.std())
        summary[f"return/{agent}/mean"] = float(ret.mean())
        summary[f"return/{agent}/std"] = float(ret.std())
    if results:
        summary["time/mean"] = float(np.mean([r.time for r in results]))
        summary["steps/mean"] = float(np.mean([r.steps for r in results]))
    outcomes = [r.outcome for r in results if r.outcome is not None]
    for name in sorted(set(outcomes)):
        summary[f"outcome/{name}"] = outcomes.count(name)
    return summary


def evaluate_runner(runner: Runner, episodes: int, seed: int, explore: bool = False) -> dict[str, Any]:
    """``episodes`` episodes without learning, episode k reset with ``seed + k``; their summary."""
    results = [runner.play(seed + k, learn=False, explore=explore) for k in range(episodes)]
    return summarise_episodes(results)
