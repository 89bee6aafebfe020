"""The one env loop: any PettingZoo ``ParallelEnv``, agents mapped to learners, semi-Markov transitions.

:class:`Runner` plays episodes (training or evaluation, the same code path) and :class:`Trainer` adds the
budget, the evaluation schedule, metrics, checkpoints, resume and the progress display. The CLI, the
evaluations, the benchmarks and the tests all go through these two classes.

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

import contextlib
import importlib
import inspect
import itertools
import json
import math
import os
import signal
import sys
import threading
import time as walltime
import typing
import zlib
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from gymnasium import spaces

from agents import checkpoint as ckpt
from agents.base import TIME_UNITS, Learner, LearnerSpec, Stats, Transition
from agents.config import (
    DISPLAY_KEYS,
    ConfigError,
    LearnerEntry,
    RunConfig,
    config_differences,
    dump_yaml,
    load_run_dir_config,
    run_config_from_dict,
    to_dict,
)
from agents.loggers import open_loggers
from agents.registry import learner_module

CHECKPOINT_DIR = "checkpoints"
METRICS_FILES = ("metrics.jsonl", "episodes.csv", "evaluations.csv")


# -- envs -------------------------------------------------------------------------------------------
def make_env(env_id: str, kwargs: Mapping[str, Any] | None = None) -> Any:
    """A ParallelEnv from a marl_envs name (``reach_circle``), a PettingZoo registry id or ``module:callable``.

    Which ids a config may name is decided when it is loaded (:func:`agents.config.check_env_trust`);
    this builds the env. Errors name what is wrong: an unknown id lists the known ones, a
    ``module:callable`` that cannot be imported, is not callable or returns something other than a
    ParallelEnv is named, a keyword the env does not take is listed with the ones it does
    (``env.kwargs.latncy: ...``), and the env's own ValueError or TypeError for a value comes through with
    ``env.kwargs:`` in front.
    """
    kwargs = dict(kwargs or {})
    factory, label = _env_factory(env_id)
    if factory is None:  # a PettingZoo registry id: pettingzoo.make resolves and builds it
        import pettingzoo

        def factory(**kw: Any) -> Any:
            return pettingzoo.make("parallel", env_id, **kw)

    else:
        accepted = _accepted_arguments(factory)
        unknown = [key for key in kwargs if accepted is not None and key not in accepted]
        if unknown:
            raise TypeError(
                f"env.kwargs.{unknown[0]}: {label} takes no argument {unknown[0]!r}; "
                f"expected one of {sorted(accepted or ())}"
            )
    try:
        env = factory(**kwargs)
    except ValueError as err:  # the env's own check of a value: say which config key it came from
        raise ValueError(f"env.kwargs: {label}: {err}") from err
    except TypeError as err:
        raise TypeError(f"env.kwargs: {label}: {err}") from err
    if not _is_parallel_env(env):
        raise TypeError(
            f"env {env_id!r}: {label} returned {type(env).__name__}, not a PettingZoo ParallelEnv (an object with "
            "possible_agents, reset, step, observation_space and action_space)"
        )
    return env


def _env_factory(env_id: str) -> tuple[Callable[..., Any] | None, str]:
    """The callable that builds ``env_id`` and a name for it in errors; None for a PettingZoo registry id."""
    import pettingzoo

    import marl_envs
    from marl_envs.registration import find_env

    if ":" in env_id:
        module_name, _, attr = env_id.partition(":")
        if not module_name or not attr:
            raise ValueError(f"env {env_id!r}: expected module:callable, e.g. mypkg.envs:parallel_env")
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            raise ValueError(f"env {env_id!r}: cannot import module {module_name!r}: {err}") from err
        factory = getattr(module, attr, None)
        if factory is None:
            raise ValueError(f"env {env_id!r}: module {module_name!r} has no {attr!r}")
        if not callable(factory):
            raise TypeError(
                f"env {env_id!r}: {module_name}.{attr} is a {type(factory).__name__}, not a callable returning a "
                "PettingZoo ParallelEnv"
            )
        return factory, env_id
    try:
        entry = find_env(env_id)
    except ValueError:
        entry = None
    if entry is not None:
        return importlib.import_module(entry.module).parallel_env, entry.name
    if env_id in pettingzoo.parallel_registry:
        return None, env_id
    known = ", ".join(e.name for e in marl_envs.ENVS)
    raise ValueError(
        f"unknown env {env_id!r}: expected a marl_envs env ({known}), a PettingZoo parallel registry id, "
        "or module:callable"
    )


def _accepted_arguments(factory: Callable[..., Any]) -> set[str] | None:
    """The keyword arguments ``factory`` takes, or None where its signature does not say.

    A ``def parallel_env(**kwargs) -> SomeEnv`` (the PettingZoo convention) passes everything on to the
    class its return annotation names, so that class's constructor says.
    """
    for target in (factory, _returned_class(factory)):
        if target is None:
            return None
        try:
            signature = inspect.signature(target)
        except (TypeError, ValueError):  # builtins and C callables may have none
            return None
        params = signature.parameters.values()
        if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
            kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
            return {p.name for p in params if p.kind in kinds}
    return None


def _returned_class(factory: Callable[..., Any]) -> type | None:
    try:
        returned = typing.get_type_hints(factory).get("return")
    except Exception:  # an annotation that does not resolve: no answer, not an error
        return None
    return returned if isinstance(returned, type) else None


def _is_parallel_env(env: Any) -> bool:
    from pettingzoo import ParallelEnv

    if isinstance(env, ParallelEnv):
        return True
    # Duck-typed envs (PettingZoo's API is a protocol; not every wrapper subclasses ParallelEnv).
    return hasattr(env, "possible_agents") and all(
        callable(getattr(env, name, None)) for name in ("reset", "step", "observation_space", "action_space")
    )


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
    """The open transition of one acting id; members are the env agents it covers."""

    # Slots: the env loop reads and writes these several times per agent and step.
    __slots__ = (
        "_split",
        "action",
        "clock",
        "controller",
        "done",
        "elapsed",
        "env_actions",
        "explore",
        "first_obs",
        "gamma",
        "id",
        "joint",
        "last_obs",
        "learner",
        "learns",
        "members",
        "obs",
        "open",
        "reward",
        "seconds",
        "start",
        "team_reward",
    )  # fmt: skip

    def __init__(self, controller: Controller, actor_id: str, members: tuple[str, ...], env: Any) -> None:
        self.controller = controller
        self.learner = controller.learner
        self.id = actor_id
        self.members = members
        self.joint = controller.entry.joint
        self.gamma = float(controller.learner.gamma)
        self.first_obs = controller.entry.joint_observation == "first"
        self.team_reward = controller.entry.team_reward
        if self.joint:
            self._split = _joint_splitter([env.action_space(m) for m in members], actor_id)
        self.seconds = False  # count time in seconds (infos dt) rather than steps
        self.learns = False  # hand transitions to the learner in this episode
        self.explore = False  # act with training-time exploration in this episode
        self.reset()

    def reset(self) -> None:
        self.clock = 0.0  # episode time, learner unit
        self.open = False
        self.done = False
        self.last_obs: dict[str, Any] = {}
        self.env_actions: dict[str, Any] = {}

    def view(self, obs: Mapping[str, Any]) -> Any:
        if not self.joint:
            return obs[self.id]
        for m in self.members:
            if m in obs:
                self.last_obs[m] = obs[m]
        if self.first_obs:
            return self.last_obs[self.members[0]]
        return np.concatenate([np.asarray(self.last_obs[m], dtype=np.float32).ravel() for m in self.members])

    def decide(self, obs: Any, action: Any) -> None:
        self.obs, self.action = obs, action
        self.reward, self.elapsed, self.start = 0.0, 0.0, self.clock
        self.open = True
        if self.joint:  # a plain slot's env action is self.action itself
            self.env_actions = dict(zip(self.members, self._split(action), strict=True))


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
            spec = LearnerSpec(name, ids, obs_space, act_space, learner_seed(run_seed, name), members, self.env)
            learner = module.build(spec, entry.config)
            if entry.init:
                load_into(
                    learner, load_learner_state(entry.init, name, base_dir), f"learners.{name}.init {entry.init!r}"
                )
            controller = Controller(name, entry, learner, ids)
            self.controllers.append(controller)
            if entry.joint:
                self.slots.append(_Slot(controller, name, members, self.env))
            else:
                self.slots.extend(_Slot(controller, agent, (agent,), self.env) for agent in entry.agents)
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

    def play(self, seed: int, learn: bool, explore: bool | None = None, reward_at: str | None = None) -> EpisodeResult:
        """One episode from ``env.reset(seed=seed)``; learners update only if ``learn`` (and not frozen).

        ``explore`` (default: ``learn``) is passed to ``act``; in a learning episode frozen learners act
        with ``explore=False``.
        """
        env = self.env
        explore = learn if explore is None else explore
        at_end = (reward_at or self.config.train.reward_at) == "end"
        obs, infos = env.reset(seed=seed)
        has_dt = bool(infos) and all("dt" in infos[a] for a in infos)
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
        learning = self.learning if learn else []
        for slot in self.slots:
            slot.learns = slot.controller in learning
            # A frozen learner is a fixed policy: no training-time exploration, even in a training episode.
            slot.explore = explore and (slot.learns or not learn)
        # Only learners that override the per-step hook are called every step.
        step_hooks = [c for c in learning if type(c.learner).end_step is not Learner.end_step]
        stat_sums: dict[str, list[float]] = {}
        agents = list(env.agents)
        returns = dict.fromkeys(agents, 0.0)
        discounted = dict.fromkeys(agents, 0.0)
        steps, sim_time, outcome = 0, 0.0, None
        active = list(self.slots)
        while env.agents:
            live = env.agents
            actions = {}
            for slot in active:
                if not slot.open:  # a slot's transition closes exactly when it is ready again
                    view = slot.view(obs)
                    slot.decide(view, slot.learner.act(slot.id, view, slot.explore))
                if slot.joint:
                    for member, action in slot.env_actions.items():
                        if member in live:
                            actions[member] = action
                else:
                    actions[slot.id] = slot.action
            obs, rewards, terminations, truncations, infos = env.step(actions)
            steps += 1
            finished = False
            for slot in active:
                if slot.joint:
                    members = slot.members
                    info = next((infos[m] for m in members if m in infos), {})
                    r = _team_reward([float(rewards[m]) for m in members if m in rewards], slot.team_reward)
                    terminated = any(terminations.get(m, False) for m in members)
                    truncated = not terminated and all(
                        terminations.get(m, True) or truncations.get(m, True) for m in members
                    )
                    now_ready = any(infos[m].get("ready", True) for m in members if m in infos)
                else:
                    m = slot.id
                    members = slot.members
                    info = infos[m]
                    r = float(rewards[m])
                    terminated, truncated = bool(terminations[m]), bool(truncations[m])
                    now_ready = info.get("ready", True)
                dt = float(info["dt"]) if slot.seconds else 1.0
                for m in members:
                    reward_m = rewards.get(m, 0.0)
                    if reward_m:
                        returns[m] += reward_m
                        discounted[m] += slot.gamma ** (slot.clock + dt if at_end else slot.clock) * reward_m
                if r:
                    slot.reward += slot.gamma ** (slot.elapsed + dt if at_end else slot.elapsed) * r
                slot.elapsed += dt
                slot.clock += dt
                done = terminated or truncated
                if done or now_ready:
                    if slot.learns:
                        # (an agent that left the env without terminating keeps its last observation)
                        next_obs = slot.view(obs) if slot.joint else obs.get(slot.id, slot.obs)
                        transition = Transition(
                            slot.id,
                            slot.obs,
                            slot.action,
                            slot.reward,
                            next_obs,
                            slot.elapsed,
                            terminated,
                            truncated,
                            slot.start,
                            info,
                        )
                        stats = slot.learner.observe(transition)
                        if stats:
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


# -- training ---------------------------------------------------------------------------------------
RECENT_ROWS = 5  # metrics rows the progress display looks back over for the latest evaluation
RECENT_EPISODES = 100  # training episodes whose mean return the progress display shows


class RunHistory(Sequence[dict[str, Any]]):
    """The metrics rows of a run directory, read from its ``metrics.jsonl`` when asked for, never all kept.

    A sequence over the first ``len(self)`` rows of the file (the rows the trainer has written so far):
    ``len`` is a counter, iterating streams the file line by line, an index or a slice reads as far as it
    needs, and ``==`` compares row by row with any sequence of rows (a list, or another RunHistory). So a
    run's memory stays flat however many episodes it has, and callers read the rows as before.
    """

    def __init__(self, path: Path, length: int = 0) -> None:
        self.path = Path(path)
        self._length = length

    def _appended(self) -> None:
        """The trainer wrote one more row."""
        self._length += 1

    def __len__(self) -> int:
        return self._length

    def __iter__(self) -> Iterator[dict[str, Any]]:
        if self._length == 0:
            return
        with open(self.path, encoding="utf-8") as file:
            # range first: zip stops before reading a line past the rows this history covers.
            for _, line in zip(range(self._length), file, strict=False):
                yield json.loads(line)

    def __getitem__(self, index: Any) -> Any:
        positions = range(self._length)[index]  # IndexError / TypeError as a list gives them
        if isinstance(positions, int):
            return next(itertools.islice(self, positions, None))
        wanted = set(positions)
        picked = {i: row for i, row in enumerate(self) if i in wanted}
        return [picked[i] for i in positions]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, str | bytes):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))

    __hash__ = None  # type: ignore[assignment]  # a growing view: equality by content, like a list

    def __repr__(self) -> str:
        return f"RunHistory({str(self.path)!r}, {self._length} rows)"


@dataclass
class TrainResult:
    run_dir: Path | None
    episodes: int  # training episodes done in total
    interrupted: bool
    # Every metrics row (episodes and evaluations) of the whole run: a RunHistory over metrics.jsonl for a
    # run with a directory, a list in memory without one (there the rows exist nowhere else).
    history: Sequence[dict[str, Any]]


class Trainer:
    """Trains a run config for ``train.episodes`` episodes, with evaluations, metrics and checkpoints.

    With ``run_dir`` the run writes ``config.yaml`` (the resolved config), ``metrics.jsonl`` (one JSON
    object per episode and per evaluation, ``"kind"`` telling which), ``episodes.csv``,
    ``evaluations.csv`` and ``checkpoints/ep_NNNNNNNN.ckpt``, holding the directory's :class:`RunLock`
    (``run.lock``) from construction to the end of :meth:`run` so that it is the only writer; its
    :attr:`history` is a :class:`RunHistory` over ``metrics.jsonl`` and only a bounded window of rows (what
    the progress display shows) stays in memory. Without it, nothing is written and the metrics are only
    in :attr:`history`, a list. Use :meth:`resume` to continue a run directory.
    """

    def __init__(
        self,
        config: RunConfig,
        run_dir: str | Path | None = None,
        *,
        progress: bool | None = None,
        stream: TextIO | None = None,
        base_dir: str | Path | None = None,
        lock: ckpt.RunLock | None = None,
        loggers: str | Sequence[str] | None = None,
        _resuming: bool = False,
    ) -> None:
        """``lock``: a held :class:`RunLock` of ``run_dir`` to write under (its owner releases it);
        without one the trainer takes its own. ``loggers``: instead of ``train.logger``, the dashboards
        that also get every metrics row (:mod:`agents.loggers`; only with a run directory)."""
        self.config = config
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.base_dir = Path(base_dir) if base_dir is not None else None
        self.runner = Runner(config, base_dir=self.base_dir)
        self.episode = 0
        self.history: Sequence[dict[str, Any]] = (
            [] if self.run_dir is None else RunHistory(self.run_dir / "metrics.jsonl")
        )
        self._recent: deque[float] = deque(maxlen=RECENT_EPISODES)
        # The progress display's per-learner returns (the free kick shows one entry per learner).
        self._recent_by: dict[str, deque[float]] = {
            c.name: deque(maxlen=RECENT_EPISODES) for c in self.runner.controllers
        }
        self._tail: deque[dict[str, Any]] = deque(maxlen=RECENT_ROWS)
        self._csv_columns: dict[str, list[str]] = {}
        self._csv_known: dict[str, set[str]] = {}
        self._stop_requested = False
        self._stream = stream if stream is not None else sys.stderr
        self._progress_mode = _progress_mode(config.train.progress if progress is None else progress, self._stream)
        self._lock: ckpt.RunLock | None = None
        self._owns_lock = False
        self._loggers = open_loggers(config.train.logger if loggers is None else loggers, self.run_dir, config)
        if self.run_dir is None:
            return
        self._take_lock(lock)
        if _resuming:
            return
        try:
            if any((self.run_dir / f).exists() for f in (*METRICS_FILES, CHECKPOINT_DIR)):
                raise ValueError(
                    f"run directory {self.run_dir} already holds a run; continue it with --resume {self.run_dir} "
                    "or choose another --out"
                )
            (self.run_dir / "config.yaml").write_text(dump_yaml(config))
            for name in METRICS_FILES:
                (self.run_dir / name).write_text("")
        except BaseException:
            self.close()
            raise

    # -- the run directory's lock ---------------------------------------------------------------------
    def _take_lock(self, lock: ckpt.RunLock | None) -> None:
        assert self.run_dir is not None  # only called with a run directory
        if lock is None:
            self._lock, self._owns_lock = ckpt.RunLock(self.run_dir).acquire(), True
            return
        if not lock.held or lock.run_dir.resolve() != self.run_dir.resolve():
            raise ValueError(f"lock: expected a held RunLock of {self.run_dir}, got one of {lock.run_dir}")
        self._lock = lock

    def _ensure_lock(self) -> None:
        """Before writing: hold the lock again if :meth:`run` (or :meth:`close`) released it."""
        if self._lock is None or self._lock.held:
            return
        if not self._owns_lock:
            raise ValueError(f"the lock of {self.run_dir} given to this trainer was released by its owner")
        self._lock.acquire()

    def close(self) -> None:
        """Close the loggers and release the run directory's lock (if this trainer took it); a later write
        takes it again."""
        try:
            self._loggers.close()
        finally:
            if self._owns_lock and self._lock is not None:
                self._lock.release()

    # -- resume -------------------------------------------------------------------------------------
    @classmethod
    def resume(
        cls,
        run_dir: str | Path,
        *,
        episodes: int | None = None,
        progress: bool | None = None,
        stream: TextIO | None = None,
        lock: ckpt.RunLock | None = None,
        trust_config: bool = False,
        loggers: str | Sequence[str] | None = None,
    ) -> Trainer:
        """The trainer of ``run_dir`` at its newest checkpoint (or at the start if it has none).

        ``config.yaml`` is read with :func:`agents.config.load_run_dir_config`: a ``module:callable`` env
        id in it is refused unless ``trust_config`` (``--trust-config``) or this process trusts that id.

        Under the run's lock and before it changes anything, it checks that ``config.yaml`` is the config
        the checkpoint was written with (``train.episodes`` and the display keys aside: ``--episodes``
        changes the budget) and that every metrics file is at least as long as the checkpoint recorded;
        either failing is a ValueError naming the keys or the file. Then it removes the ``.NAME.tmp-PID``
        files of a write that was killed, cuts the metrics files back to the checkpoint, and with
        ``episodes`` writes the new budget into ``config.yaml`` (it may not be below the episodes done).
        ``loggers`` replaces the run's ``train.logger`` for this process (``config.yaml`` keeps its own).
        """
        run_dir = Path(run_dir)
        config_path = run_dir / "config.yaml"
        if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0):
            raise ValueError(f"--episodes {episodes!r}: expected a total episode budget, an integer >= 0")
        config = load_run_dir_config(run_dir, trust_config=trust_config)
        trainer = cls(config, run_dir, progress=progress, stream=stream, lock=lock, loggers=loggers, _resuming=True)
        try:
            newest = latest_checkpoint(run_dir)
            state = None if newest is None else trainer._checked_state(newest)
            done = 0 if state is None else int(state["episode"])
            if episodes is not None and episodes < done:
                raise ValueError(
                    f"--episodes {episodes}: the run in {run_dir} has already trained {done} episodes ({newest})"
                )
            for directory in (run_dir, run_dir / CHECKPOINT_DIR):
                ckpt.remove_stale_temporaries(directory)
            if state is None:
                trainer._truncate_metrics(dict.fromkeys(METRICS_FILES, 0))
            else:
                trainer._restore(state, newest)
            trainer._loggers.resumed(trainer.episode, trainer._csv_columns.get("evaluations.csv", ()))
            if episodes is not None and episodes != config.train.episodes:
                config.train.episodes = episodes  # the run directory says what the run now is
                ckpt.write_atomic(config_path, dump_yaml(config).encode())
        except BaseException:
            trainer.close()
            raise
        return trainer

    def load_checkpoint(self, path: str | Path) -> None:
        """Continue from trainer checkpoint ``path`` of this run directory (checked as :meth:`resume` says)."""
        self._restore(self._checked_state(path), path)

    def _checked_state(self, path: str | Path) -> dict[str, Any]:
        """The checkpoint's state, once it is known to fit this run directory; nothing is changed."""
        assert self.run_dir is not None  # resume always has a run directory
        state = ckpt.check_trainer_state(ckpt.load(path), path)
        if state.get("config") is not None:
            changed = _config_changes(self.config, state["config"], path)
            if changed:
                raise ValueError(
                    f"{self.run_dir / 'config.yaml'} is not the config checkpoint {path} was written with "
                    f"(they differ in {', '.join(changed)}); put the run's config back, or start a new run"
                )
        for name in METRICS_FILES:
            file = self.run_dir / name
            size, recorded = (file.stat().st_size if file.exists() else 0), int(state["metrics_bytes"].get(name, 0))
            if size < recorded:
                raise ValueError(
                    f"{file} holds {size} bytes, fewer than the {recorded} that checkpoint {path} recorded: rows "
                    "written before the checkpoint are gone, so the run cannot continue exactly; restore the "
                    "file, or start a new run"
                )
        return state

    def _restore(self, state: Mapping[str, Any], path: str | Path) -> None:
        saved_learners = state["learners"]
        for c in self.runner.controllers:
            if c.name not in saved_learners:
                raise ValueError(f"checkpoint {path} has no learner {c.name!r}; it has {sorted(saved_learners)}")
            load_into(c.learner, saved_learners[c.name], f"checkpoint {path}: learners.{c.name}")
        self.episode = int(state["episode"])
        self._csv_columns = {k: list(v) for k, v in state["csv_columns"].items()}
        self._truncate_metrics(state["metrics_bytes"])

    def _truncate_metrics(self, sizes: Mapping[str, int]) -> None:
        """Cut the metrics files back to what they held at the checkpoint, and reload the display window.

        A CSV whose header grew after the checkpoint (a key first seen later) is narrowed back to the
        checkpoint's columns rather than cut by bytes, since the rewrite moved every byte after the header.
        """
        assert self.run_dir is not None  # resume always has a run directory
        for name in METRICS_FILES:
            path = self.run_dir / name
            size = int(sizes.get(name, 0))
            if not path.exists():
                path.write_text("")
            columns = self._csv_columns.get(name)
            if columns is not None and _first_line(path) != _csv_header(columns):
                _narrow_csv(path, columns, size)
            else:
                with open(path, "r+b") as file:
                    file.truncate(size)
        self._csv_known = {name: set(columns) for name, columns in self._csv_columns.items()}
        # One pass over the rows, keeping only the display window: memory flat in the run's length.
        self._recent.clear()
        for recent in self._recent_by.values():
            recent.clear()
        self._tail.clear()
        count = 0
        metrics = self.run_dir / "metrics.jsonl"
        with open(metrics, encoding="utf-8", errors="replace") as file:
            for line in file:
                row = _metrics_row(line, metrics, count + 1)
                count += 1
                self._tail.append(row)
                if row["kind"] == "episode":
                    self._recent.append(_headline(row))
                    self._note_learner_returns(row)
        self.history = RunHistory(self.run_dir / "metrics.jsonl", count)

    # -- the loop -----------------------------------------------------------------------------------
    def run(self) -> TrainResult:
        """Train until ``train.episodes``; Ctrl-C stops after the current episode with a checkpoint.

        The run directory's lock is released at the end (taken again by a later write).
        """
        config = self.config
        total = config.train.episodes
        self._ensure_lock()
        progress = _Progress(total, self._progress_mode, config.train.progress_interval, self._stream, self.episode)
        interrupted = False
        try:
            with self._catch_interrupt():
                while self.episode < total:
                    seed = episode_seed(config.seed, self.episode)
                    result = self.runner.play(seed, learn=True)
                    self.episode += 1
                    self._record(_episode_row(self.episode, seed, result))
                    if config.eval.every and self.episode % config.eval.every == 0:
                        self.evaluate_now()
                    last = self.episode == total
                    if self.run_dir is not None and (
                        last
                        or (config.checkpoint.every and self.episode % config.checkpoint.every == 0)
                        or self.episode in config.checkpoint.keep_at
                    ):
                        self.save_checkpoint()
                    progress.update(self.episode, self._progress_text)
                    if self._stop_requested and not last:
                        interrupted = True
                        if self.run_dir is not None:
                            path = self.save_checkpoint()
                            progress.message(
                                f"interrupted after episode {self.episode}; checkpoint {path}; "
                                f"continue with: marl train --resume {self.run_dir}"
                            )
                        break
            progress.close()
        finally:
            self.close()
        return TrainResult(self.run_dir, self.episode, interrupted, self.history)

    def evaluate_now(self) -> dict[str, Any]:
        """Run the configured evaluation now and record its row."""
        self._ensure_lock()
        ev = self.config.eval
        summary = evaluate_runner(self.runner, ev.episodes, ev.seed)
        row = {"kind": "eval", "episode": self.episode, **summary}
        self._record(row)
        return row

    def _record(self, row: dict[str, Any]) -> None:
        self._tail.append(row)
        if row["kind"] == "episode":
            self._recent.append(_headline(row))
            self._note_learner_returns(row)
        if self.run_dir is None:
            self.history.append(row)  # type: ignore[attr-defined]  # a list without a run directory
            return
        with open(self.run_dir / "metrics.jsonl", "a", encoding="utf-8", newline="") as file:
            file.write(json.dumps(row) + "\n")
        self.history._appended()  # type: ignore[attr-defined]  # a RunHistory with a run directory
        name = "episodes.csv" if row["kind"] == "episode" else "evaluations.csv"
        path = self.run_dir / name
        columns = self._csv_columns.get(name)
        header = ""
        if columns is None:
            columns = self._csv_columns[name] = [k for k in row if k != "kind"]
            self._csv_known[name] = set(columns)
            header = _csv_header(columns)
        else:
            known = self._csv_known[name]
            new = [k for k in row if k != "kind" and k not in known]
            if new:  # e.g. an outcome first seen in a late evaluation: every row gets the column
                _widen_csv(path, columns, new)
                columns.extend(new)
                known.update(new)
        with open(path, "a", encoding="utf-8", newline="") as file:
            file.write(header + ",".join(_csv_value(row.get(k, "")) for k in columns) + "\n")
        self._loggers.write(row)

    def save_checkpoint(self) -> Path:
        """Write ``checkpoints/ep_<episode>.ckpt`` atomically (and drop older ones unless ``keep: all``).

        The metrics files are flushed to disk first: the checkpoint records their sizes, and a resume
        after a crash must find at least that much of them.
        """
        assert self.run_dir is not None  # callers check
        self._ensure_lock()
        directory = self.run_dir / CHECKPOINT_DIR
        for name in METRICS_FILES:
            ckpt.fsync_file(self.run_dir / name)
        self._loggers.flush()  # so the events up to the checkpoint survive a crash, as the rows do
        state = {
            "kind": "marl-trainer",
            "episode": self.episode,
            "config": to_dict(self.config),
            "learners": {c.name: c.learner.state_dict() for c in self.runner.controllers},
            "metrics_bytes": {name: (self.run_dir / name).stat().st_size for name in METRICS_FILES},
            "csv_columns": self._csv_columns,
        }
        path = ckpt.save(directory / f"ep_{self.episode:08d}.ckpt", state)
        if self.config.checkpoint.keep == "last":
            kept = {f"ep_{episode:08d}.ckpt" for episode in self.config.checkpoint.keep_at}
            for old in directory.glob("ep_*.ckpt"):
                if old != path and old.name not in kept:
                    old.unlink()
        return path

    def _note_learner_returns(self, row: Mapping[str, Any]) -> None:
        """Each learner's discounted return in an episode row: the mean over the agents it controls."""
        for c in self.runner.controllers:
            values = [row[f"discounted/{a}"] for a in c.entry.agents if f"discounted/{a}" in row]
            if values:
                self._recent_by[c.name].append(float(np.mean(values)))

    def _progress_text(self) -> str:
        if not self._recent:
            return ""
        if _scores_goals(self.runner.env):
            return self._goal_progress_text()
        agent = next(iter(self.runner.env.possible_agents))
        text = f"{agent} discounted {np.mean(self._recent):.3f} (last {len(self._recent)})"
        evals = [row for row in self._tail if row["kind"] == "eval"]
        if evals:
            text += f", eval {evals[-1].get(f'discounted/{agent}/mean', float('nan')):.3f}"
        return text

    def _goal_progress_text(self) -> str:
        """The free kick: each learner's team return (one entry per learner, not per agent) and the latest
        validation goal rate (``outcome/goal`` out of ``episodes`` of the newest evaluation row)."""
        entries = []
        for name, recent in self._recent_by.items():
            if recent:
                entries.append(f"{name} discounted {np.mean(recent):.3f}")
        text = ", ".join(entries) + f" (last {len(self._recent)})"
        evals = [row for row in self._tail if row["kind"] == "eval"]
        if evals:
            row = evals[-1]
            rate = row.get("outcome/goal", 0) / max(row.get("episodes", 0), 1)
            text += f", validation goal rate {rate:.2f}"
        return text

    @contextlib.contextmanager
    def _catch_interrupt(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum: int, frame: Any) -> None:
            if self._stop_requested:  # a second Ctrl-C: stop at once
                signal.signal(signal.SIGINT, previous)
                raise KeyboardInterrupt
            self._stop_requested = True
            print(
                "\nCtrl-C: stopping after this episode (press again to abort without a checkpoint)", file=self._stream
            )

        previous = signal.signal(signal.SIGINT, handler)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest ``checkpoints/ep_*.ckpt`` of a run directory, or None."""
    files = sorted((Path(run_dir) / CHECKPOINT_DIR).glob("ep_*.ckpt"))
    return files[-1] if files else None


def checkpoint_at(run_dir: str | Path, episode: int) -> Path:
    path = Path(run_dir) / CHECKPOINT_DIR / f"ep_{episode:08d}.ckpt"
    if not path.exists():
        raise FileNotFoundError(f"run {run_dir} has no checkpoint at episode {episode} ({path})")
    return path


def _episode_row(episode: int, seed: int, result: EpisodeResult) -> dict[str, Any]:
    row: dict[str, Any] = {"kind": "episode", "episode": episode, "seed": seed, "steps": result.steps}
    row["time"] = result.time
    for agent, value in result.returns.items():
        row[f"return/{agent}"] = value
    for agent, value in result.discounted.items():
        row[f"discounted/{agent}"] = value
    if result.outcome is not None:
        row["outcome"] = result.outcome
    row.update(result.stats)
    return row


def _metrics_row(line: str, path: Path, number: int) -> dict[str, Any]:
    """Row ``number`` (1-based) of a ``metrics.jsonl``, or a ValueError naming the file and the line."""
    try:
        row = json.loads(line)
    except (ValueError, RecursionError) as err:
        raise ValueError(f"{path}: line {number}: not a JSON metrics row ({err.__class__.__name__}: {err})") from None
    if not isinstance(row, dict) or row.get("kind") not in ("episode", "eval"):
        raise ValueError(f"{path}: line {number}: expected a metrics row with kind 'episode' or 'eval'")
    return row


def _scores_goals(env: Any) -> bool:
    """Whether the env is the free kick (its outcomes count goals): the progress display shows a goal rate."""
    from marl_envs.free_kick import FreeKickEnv

    return isinstance(getattr(env, "unwrapped", env), FreeKickEnv)


def _headline(row: Mapping[str, Any]) -> float:
    for key, value in row.items():
        if key.startswith("discounted/"):
            return float(value)
    return float("nan")


def _config_changes(config: RunConfig, saved: Mapping[str, Any], path: str | Path) -> list[str]:
    """The keys in which ``config`` differs from a checkpoint's stored config, the budget and display aside."""
    try:
        # Through the same validation as config.yaml, so both have every default filled in the same way.
        other: Any = run_config_from_dict(saved, f"checkpoint {path}")
    except ConfigError:
        other = saved  # written by other code: compare what it holds
    return config_differences(config, other, ignore=("train.episodes", *DISPLAY_KEYS))


def _csv_header(columns: Sequence[str]) -> str:
    return ",".join(columns) + "\n"


def _first_line(path: Path) -> str:
    with open(path, encoding="utf-8", newline="") as file:
        return file.readline()


def _widen_csv(path: Path, columns: Sequence[str], new: Sequence[str]) -> None:
    """Rewrite a CSV with ``new`` columns after ``columns``, empty in every row so far (tmp file, rename)."""
    tail = b"," * len(new) + b"\n"
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        src.readline()
        dst.write(_csv_header([*columns, *new]).encode())
        for line in src:  # one row at a time: flat in the file's length
            dst.write(line.removesuffix(b"\n") + tail)
        dst.flush()
        os.fsync(dst.fileno())
    os.replace(tmp, path)


def _narrow_csv(path: Path, columns: Sequence[str], size: int) -> None:
    """Undo the widenings after a checkpoint: the checkpoint's ``columns`` and its ``size`` bytes of rows.

    A widening appends empty fields to every row written before it, and every row the checkpoint
    counted was; so each of them loses exactly that many trailing commas.
    """
    header = _csv_header(columns).encode()
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        wide = src.readline()
        extra = wide.count(b",") - header.count(b",")
        if extra <= 0 or not wide.startswith(header[:-1] + b","):
            dst.close()
            tmp.unlink()
            raise ValueError(f"{path}: its header is neither the checkpoint's columns nor a widening of them")
        tail = b"," * extra + b"\n"
        dst.write(header)
        written = len(header)
        for line in src:
            if written >= size:
                break
            narrow = line.removesuffix(tail) + b"\n"
            dst.write(narrow)
            written += len(narrow)
        dst.flush()
        os.fsync(dst.fileno())
    if written != size:
        tmp.unlink()
        raise ValueError(f"{path}: {written} bytes of it fit the checkpoint's columns, the checkpoint recorded {size}")
    os.replace(tmp, path)


def _csv_value(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    return f'"{text}"' if "," in text else text


def _progress_mode(setting: Any, stream: TextIO) -> str:
    if setting is True:
        return "bar" if _isatty(stream) else "lines"
    if setting is False:
        return "off"
    if setting == "auto":
        return "bar" if _isatty(stream) else "lines"
    return str(setting)


def _isatty(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class _Progress:
    """Episodes done, episodes per second and the current metric: a bar on a terminal, lines otherwise."""

    def __init__(self, total: int, mode: str, interval: float, stream: TextIO, start: int) -> None:
        self.total, self.mode, self.interval, self.stream = total, mode, interval, stream
        self.start_episode = start
        self.started = self.last_print = walltime.perf_counter()
        self.shown = False

    def update(self, episode: int, text: Callable[[], str]) -> None:
        """Show progress after ``episode`` if it is time to; ``text()`` (the current metric) only then."""
        if self.mode == "off":
            return
        now = walltime.perf_counter()
        done = episode == self.total
        if self.mode == "bar" and (now - self.last_print > 0.2 or done):
            frac = episode / self.total if self.total else 1.0
            bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
            print(f"\r[{bar}] {self._line(episode, now, text())}", end="", file=self.stream, flush=True)
            self.last_print, self.shown = now, True
        elif self.mode == "lines" and (now - self.last_print >= self.interval or done):
            print(self._line(episode, now, text()), file=self.stream, flush=True)
            self.last_print = now

    def _line(self, episode: int, now: float, text: str) -> str:
        rate = (episode - self.start_episode) / max(now - self.started, 1e-9)
        left = (self.total - episode) / rate if rate > 0 else math.inf
        eta = f"{left:.0f} s left" if math.isfinite(left) else ""
        return f"episode {episode}/{self.total}  {rate:.1f} ep/s  {eta}  {text}"

    def message(self, text: str) -> None:
        if self.shown:
            print(file=self.stream)
            self.shown = False
        print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.shown:
            print(file=self.stream, flush=True)
