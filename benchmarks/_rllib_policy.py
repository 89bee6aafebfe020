"""A trained RLlib ``RLModule`` as a frozen learner of our trainer, so that our evaluations and
challengers treat an RLlib policy exactly like one of ours.

Registered under the learner type ``rllib_module`` by the benchmark scripts that need it
(``agents.registry.LEARNERS["rllib_module"] = "_rllib_policy"``); it needs ``ray[rllib]`` and torch.
Discrete actions are *sampled* from the module's categorical distribution (its stochastic policy, as
PPO learned it), with the learner's own seeded generator: in an adversarial game a deterministic
argmax would be a different, more exploitable policy than the one trained.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator


@dataclass
class Config:
    """Where the module is, and how its agents' returns are discounted in the logs."""

    checkpoint: str = ""  # directory written by RLModule.save_to_path
    gamma: float = 0.8  # discount used for the logged discounted returns
    time_unit: Literal["seconds", "steps", "auto"] = "auto"


class RLlibModulePolicy(Learner):
    """Acts with an RLlib module's action distribution; never learns (always run it ``frozen``)."""

    def __init__(self, spec: LearnerSpec, config: Config) -> None:
        from ray.rllib.core.rl_module.rl_module import RLModule

        if not config.checkpoint:
            raise ValueError(f"learner {spec.name!r}: rllib_module needs config.checkpoint (an RLModule directory)")
        if not isinstance(spec.action_space, spaces.Discrete):
            raise TypeError(f"learner {spec.name!r}: rllib_module supports Discrete actions, got {spec.action_space}")
        self.module = RLModule.from_checkpoint(config.checkpoint)
        self.module.eval()
        self.rng = np.random.default_rng(spec.seed)
        self.gamma = config.gamma
        self.time_unit = config.time_unit

    def act(self, agent: str, obs: Any, explore: bool = True) -> int:
        with torch.no_grad():
            batch = {"obs": torch.as_tensor(np.asarray(obs, dtype=np.float32)[None])}
            logits = self.module.forward_inference(batch)["action_dist_inputs"][0].numpy().astype(np.float64)
        probs = np.exp(logits - logits.max())
        probs /= probs.sum()
        return int(self.rng.choice(len(probs), p=probs))

    def observe(self, transition: Transition) -> Stats:
        raise RuntimeError("an rllib_module learner is a frozen policy: map it with `frozen: true`")

    def state_dict(self) -> dict[str, Any]:
        return {"rng": generator_state(self.rng)}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        restore_generator(self.rng, state["rng"])


def build(spec: LearnerSpec, config: Config) -> RLlibModulePolicy:
    return RLlibModulePolicy(spec, config)
