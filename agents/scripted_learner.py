"""``scripted``: an env's hand-written policy played through the trainer, as a fixed opponent or baseline.

A run config names one of the run env's scripted policies::

    learners:
      defender:
        type: scripted
        agents: [defender]
        config: {policy: block}

so that ``marl train``, ``marl evaluate`` and ``marl challenge`` pit learners against it. The policies
are the env's own (``marl_envs.reach_circle.scripted``: ``random``, ``centre``, ``block``, ``feint``,
``lead``; ``marl_envs.free_kick.scripted``: the scripted team's tactics ``pass`` and ``direct``, for
either attacker or, with ``joint: true``, for the team). A scripted learner never learns; its checkpoint
holds its policy's name (and, for ``random``, the generator's state, so that a resumed run is exact).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator
from agents.config import check_params, param


@dataclass
class Config:
    """Which scripted policy to play; gamma and time_unit only set how its agents' returns are discounted."""

    policy: str = "random"  # a scripted policy of the run's env (see the module docstring)
    gamma: float = param(1.0, low=0.0, high=1.0)  # discount for the logged discounted returns
    time_unit: Literal["seconds", "steps", "auto"] = "auto"


def scripted_module(env: Any) -> Any:
    """The module of scripted policies of ``env`` (a registered marl_envs env), or a ValueError."""
    from marl_envs.registration import ENVS, find_env

    having = [e.name for e in ENVS if e.scripted]
    name = getattr(getattr(env, "unwrapped", env), "metadata", {}).get("name")
    try:
        entry = find_env(str(name))
    except ValueError:
        entry = None
    if entry is None or entry.scripted is None:
        raise ValueError(f"learner type 'scripted': env {name!r} has no scripted policies; envs with them: {having}")
    return importlib.import_module(entry.scripted)


class ScriptedLearner(Learner):
    """Plays a named scripted policy of the run's env for each of its agents; learns nothing."""

    def __init__(self, spec: LearnerSpec, config: Config | None = None) -> None:
        config = config or Config()
        check_params(config)
        if spec.env is None:
            raise ValueError(f"learner {spec.name!r} (type 'scripted') needs the env it plays in")
        module = scripted_module(spec.env)
        self.name = config.policy
        self.gamma = config.gamma
        self.time_unit = config.time_unit
        self._members = spec.joint_members
        seed = int(spec.seed.generate_state(1)[0])
        where = f"learners.{spec.name}.config.policy"
        try:
            if self._members:
                # A joint learner: the team's policy from the first member's part of the joint observation.
                for member in self._members:
                    module.policy(config.policy, seed, agent=member, env=spec.env)
                team = module.policy(config.policy, seed, agent=self._members[0], env=spec.env)
                joint = getattr(getattr(team, "__self__", None), "joint_action", None)
                if joint is None:
                    raise ValueError(f"scripted policy {config.policy!r} has no joint-action form")
                first = spec.env.observation_space(self._members[0])
                width = int(np.prod(first.shape))
                self._policies = {spec.agents[0]: lambda obs: joint(np.asarray(obs).ravel()[:width])}
            else:
                self._policies = {
                    agent: module.policy(config.policy, seed + index, agent=agent, env=spec.env)
                    for index, agent in enumerate(spec.agents)
                }
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from err
        self._action_space = spec.action_space

    def start_episode(self, agents: Sequence[str]) -> None:
        for agent in agents:
            reset = getattr(self._policies.get(agent), "reset", None)
            if reset is not None:
                reset()

    def act(self, agent: str, obs: Any, explore: bool = True) -> Any:
        action = self._policies[agent](obs)
        if isinstance(self._action_space, spaces.Box):
            return np.asarray(action, dtype=self._action_space.dtype)
        return action

    def observe(self, transition: Transition) -> Stats:
        return {}

    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = {"policy": self.name}
        generators = {
            a: p.rng for a, p in self._policies.items() if isinstance(getattr(p, "rng", None), np.random.Generator)
        }
        if generators:
            state["rng"] = {agent: generator_state(rng) for agent, rng in generators.items()}
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if state.get("policy") != self.name:
            raise ValueError(
                f"checkpoint holds scripted policy {state.get('policy')!r}, this learner plays {self.name!r}"
            )
        for agent, rng_state in dict(state.get("rng", {})).items():
            restore_generator(self._policies[agent].rng, rng_state)


def build(spec: LearnerSpec, config: Config) -> ScriptedLearner:
    return ScriptedLearner(spec, config)
