"""``random``: uniform over the action space, the circle task's starting policy and a baseline everywhere."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator
from agents.config import check_params, param


@dataclass
class Config:
    """The random learner learns nothing; gamma and time_unit only set how its agents' returns are discounted."""

    gamma: float = param(1.0, low=0.0, high=1.0)  # discount for the logged discounted returns
    time_unit: Literal["seconds", "steps", "auto"] = "auto"


class RandomLearner(Learner):
    """Acts uniformly at random over a ``Discrete``, ``MultiDiscrete`` or bounded ``Box`` action space.

    Draws come from its own ``np.random.Generator`` (seeded from the spec), not from the space's sampler,
    so the draws are part of the learner's saved state. It learns nothing.
    """

    def __init__(self, spec: LearnerSpec, config: Config | None = None) -> None:
        check_params(config or Config())
        space = spec.action_space
        if isinstance(space, spaces.Box) and not space.is_bounded():
            raise ValueError(f"learner {spec.name!r}: random actions need a bounded Box, got {space}")
        if not isinstance(space, spaces.Discrete | spaces.MultiDiscrete | spaces.Box):
            raise TypeError(f"learner {spec.name!r}: random actions over {space} are not supported")
        self.action_space = space
        self.rng = np.random.default_rng(spec.seed)
        config = config or Config()
        self.gamma = config.gamma
        self.time_unit = config.time_unit

    def act(self, agent: str, obs: Any, explore: bool = True) -> Any:
        space = self.action_space
        if isinstance(space, spaces.Discrete):
            return int(space.start + self.rng.integers(space.n))
        if isinstance(space, spaces.MultiDiscrete):
            return (space.start + self.rng.integers(space.nvec)).astype(space.dtype)
        return self.rng.uniform(space.low, space.high).astype(space.dtype)

    def observe(self, transition: Transition) -> Stats:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"rng": generator_state(self.rng)}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        restore_generator(self.rng, state["rng"])


def build(spec: LearnerSpec, config: Config) -> RandomLearner:
    return RandomLearner(spec, config)
