"""Learner types by name, as a run config's ``learners.<name>.type`` names them.

Each entry is a module exposing ``Config`` (a dataclass of the learner's hyperparameters, every field with
a default and a docstring-comment) and ``build(spec: LearnerSpec, config: Config) -> Learner``. Modules are
imported only when a config uses them, so a numpy-only run never imports torch.
"""

from __future__ import annotations

import importlib
from types import ModuleType

LEARNERS: dict[str, str] = {
    "random": "agents.random_learner",
    "scripted": "agents.scripted_learner",
    "grawolf": "agents.grawolf",
    "ddpg": "agents.ddpg",
    "sac": "agents.sac",
}


def learner_module(kind: str) -> ModuleType:
    """The module implementing learner type ``kind``, or a ValueError listing the known types."""
    if kind not in LEARNERS:
        raise ValueError(f"unknown learner type {kind!r}; expected one of {sorted(LEARNERS)}")
    module = importlib.import_module(LEARNERS[kind])
    for attr in ("Config", "build"):
        if not hasattr(module, attr):
            raise TypeError(f"learner module {module.__name__} (type {kind!r}) has no {attr!r}")
    return module
