"""The one place where marl-envs' envs are declared and registered.

Each :class:`EnvEntry` names everything about an env by ``"module:callable"`` entry points: the
PettingZoo parallel and AEC constructors, each single-agent Gymnasium view, the scripted team and the
trajectory plot. Registration and the CLI read these fields and import nothing else; a versioned module
(``free_kick_v0``) only re-exports what its package defines.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import gymnasium
import pettingzoo


def _check_entry_point(where: str, entry_point: str) -> None:
    module, sep, name = entry_point.partition(":")
    if not (sep and module and name):
        raise ValueError(
            f"{where}: expected 'module:callable' (e.g. 'marl_envs.free_kick_v0:env'), got {entry_point!r}"
        )


@dataclass(frozen=True)
class GymnasiumView:
    """A single-agent Gymnasium view of a registered env's simulation."""

    id: str  # Gymnasium registry id: "marl_envs/FreeKickJAL-v0"
    entry_point: str  # "module:callable" that builds it, as gymnasium.register takes it

    def __post_init__(self) -> None:
        _check_entry_point(f"Gymnasium view {self.id!r}", self.entry_point)


@dataclass(frozen=True)
class PlotHook:
    """An env's trajectory plot, as ``marl rollout --plot`` draws it.

    ``entry_point`` names ``plot(env, path)``, called with the env after an episode; ``env_kwargs`` are
    the keyword arguments the env needs to record what the plot draws (added when ``--plot`` builds it).
    """

    entry_point: str  # "module:callable"
    # Read-only (a MappingProxyType once built), and left out of the hash: a mapping has none.
    env_kwargs: Mapping[str, Any] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        _check_entry_point("plot hook", self.entry_point)
        object.__setattr__(self, "env_kwargs", MappingProxyType(dict(self.env_kwargs)))


@dataclass(frozen=True)
class EnvEntry:
    """One registered env: its names, and the entry points that build it and its companions.

    Attributes:
        name: the short name the CLI and run configs take (``reach_circle``).
        id: the PettingZoo registry id (``marl_envs/reach_circle-v0``).
        module: the versioned module users import (``from marl_envs import reach_circle_v0``); its
            ``parallel_env`` is the constructor :attr:`parallel_env` names.
        summary: one line for ``marl envs``.
        parallel_env: ``"module:callable"`` of the PettingZoo ``ParallelEnv`` constructor (default:
            ``module``'s ``parallel_env``).
        aec_env: ``"module:callable"`` of the PettingZoo AEC constructor (default: ``module``'s ``env``).
        gymnasium_views: its single-agent Gymnasium views, each with its own id and entry point.
        scripted: the module of its named scripted policies (``POLICIES`` and
            ``policy(name, seed, agent=, env=)``), if it has any.
        scripted_team: ``"module:callable"`` of ``team(env)``, a scripted team whose ``act(observation)``
            plays every agent (``marl rollout --policy scripted``), if it has one.
        plot: its trajectory plot, if it has one.
    """

    name: str
    id: str
    module: str
    summary: str
    parallel_env: str = ""  # default: the versioned module's ``parallel_env``
    aec_env: str = ""  # default: the versioned module's ``env``
    gymnasium_views: tuple[GymnasiumView, ...] = ()
    scripted: str | None = None
    scripted_team: str | None = None
    plot: PlotHook | None = None

    def __post_init__(self) -> None:
        # The PettingZoo convention: the versioned module holds both constructors, so say them once.
        if not self.parallel_env:
            object.__setattr__(self, "parallel_env", f"{self.module}:parallel_env")
        if not self.aec_env:
            object.__setattr__(self, "aec_env", f"{self.module}:env")
        _check_entry_point(f"env {self.name!r}: parallel_env", self.parallel_env)
        _check_entry_point(f"env {self.name!r}: aec_env", self.aec_env)
        if self.scripted_team is not None:
            _check_entry_point(f"env {self.name!r}: scripted_team", self.scripted_team)

    @property
    def gymnasium_ids(self) -> tuple[str, ...]:
        """The Gymnasium registry ids of its single-agent views."""
        return tuple(view.id for view in self.gymnasium_views)


ENVS: tuple[EnvEntry, ...] = (
    EnvEntry(
        name="reach_circle",
        id="marl_envs/reach_circle-v0",
        module="marl_envs.reach_circle_v0",
        summary="1v1 adversarial: an attacker tries to reach a circle, a defender blocks it (100 ms latency)",
        scripted="marl_envs.reach_circle.scripted",
    ),
    EnvEntry(
        name="free_kick",
        id="marl_envs/free_kick-v0",
        module="marl_envs.free_kick_v0",
        summary="2v2 cooperative: two attackers take a free kick against a scripted defender and goalkeeper",
        gymnasium_views=(GymnasiumView("marl_envs/FreeKickJAL-v0", "marl_envs.free_kick_v0:FreeKickJALEnv"),),
        scripted="marl_envs.free_kick.scripted",
        scripted_team="marl_envs.free_kick.scripted:scripted_policy",
        # A 10 Hz trace of the world for smooth paths between the 1 s steps.
        plot=PlotHook("marl_envs.free_kick.plot:plot_episode", {"trace_hz": 10}),
    ),
    EnvEntry(
        name="matrix_game",
        id="marl_envs/matrix_game-v0",
        module="marl_envs.matrix_game_v0",
        summary="2 players, one round: a one-shot matrix game (matching pennies, rock-paper-scissors) for learners",
    ),
)


def load_entry_point(entry_point: str) -> Any:
    """The object a ``"module:callable"`` entry point names, its module imported on first use."""
    _check_entry_point("entry point", entry_point)
    module_name, _, name = entry_point.partition(":")
    module = importlib.import_module(module_name)
    try:
        return getattr(module, name)
    except AttributeError:
        raise ValueError(f"entry point {entry_point!r}: module {module_name!r} has no {name!r}") from None


def register_all() -> None:
    """Register every env in PettingZoo's parallel and AEC registries, and its Gymnasium views (idempotent)."""
    for entry in ENVS:
        if entry.id not in pettingzoo.parallel_registry:
            pettingzoo.register("parallel", entry.id, entry.parallel_env)
        if entry.id not in pettingzoo.aec_registry:
            pettingzoo.register("aec", entry.id, entry.aec_env)
        for view in entry.gymnasium_views:
            if view.id not in gymnasium.registry:
                gymnasium.register(id=view.id, entry_point=view.entry_point)


def find_env(name: str) -> EnvEntry:
    """The entry for a short name (``reach_circle``), module name or registry id."""
    for entry in ENVS:
        if name in (entry.name, entry.id, entry.module.rsplit(".", 1)[-1], entry.module):
            return entry
    known = ", ".join(e.name for e in ENVS)
    raise ValueError(f"unknown env {name!r}; registered envs: {known}")
