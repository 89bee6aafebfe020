"""Start curricula: named start draws that replace the env's own start in a share of training episodes.

A run config's ``train.curriculum`` names one and ``train.curriculum_share`` says how often it is used.
It changes the problem trained on (the docs of each curriculum say how), never the evaluation: only
training episodes (``Runner.play(..., learn=True)`` from :class:`agents.trainer.Trainer`) get it.

Each episode's draw comes from its own seed (the episode seed and a fixed stream number), so a resumed
run starts every episode as the uninterrupted run did, and the env's own generator is untouched.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from agents.schema import ConfigError

# name -> "module:function(rng, env) -> scenario dict" (imported on use; a config names, never imports)
CURRICULA: dict[str, str] = {
    "free_kick_receiver": "marl_envs.free_kick.curriculum:receiver_start",
    "free_kick_small_kicker_angle": "marl_envs.free_kick.curriculum:small_kicker_angle_start",
}
STREAM = 0x5CA7  # the curriculum's stream beside the episode seed


class StartCurriculum:
    """``reset`` options for training episodes: a scenario with probability ``share``, else None."""

    def __init__(self, name: str, share: float, env: Any) -> None:
        if name == "none":
            if share:
                raise ConfigError(
                    f"train.curriculum_share={share!r} needs a train.curriculum; expected one of {sorted(CURRICULA)}"
                )
            self.draw = None
        elif name not in CURRICULA:
            raise ConfigError(f"train.curriculum: unknown curriculum {name!r}; expected one of {sorted(CURRICULA)}")
        elif not share:
            raise ConfigError(f"train.curriculum={name!r} needs a positive train.curriculum_share, got {share!r}")
        else:
            module, function = CURRICULA[name].split(":")
            self.draw = getattr(importlib.import_module(module), function)
        self.name, self.share, self.env = name, float(share), env

    def options(self, seed: int) -> dict[str, Any] | None:
        """The reset options of the training episode played from ``seed``: None for the env's own start."""
        if self.draw is None:
            return None
        rng = np.random.default_rng((seed, STREAM))
        if rng.random() >= self.share:
            return None
        return {"scenario": self.draw(rng, self.env)}
