"""The one place where marl-envs' envs are declared and registered."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium
import pettingzoo


@dataclass(frozen=True)
class EnvEntry:
    """One registered env: its short name, registry id and the module that builds it.

    ``gymnasium_ids`` are single-agent Gymnasium views of the same simulation; the view
    ``marl_envs/NAME-vN`` is built by the callable ``NAME`` of ``module``.
    """

    name: str  # short name, as the CLI takes it: "reach_circle"
    id: str  # PettingZoo registry id
    module: str  # the versioned shim with parallel_env() and env()
    summary: str
    gymnasium_ids: tuple[str, ...] = ()  # Gymnasium registry ids of its single-agent views
    # The module of its scripted policies (``POLICIES`` and ``policy(name, seed, agent=, env=)``), if any.
    scripted: str | None = None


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
        gymnasium_ids=("marl_envs/FreeKickJAL-v0",),
        scripted="marl_envs.free_kick.scripted",
    ),
)


def register_all() -> None:
    """Register every env in PettingZoo's parallel and AEC registries, and its Gymnasium views (idempotent)."""
    for entry in ENVS:
        if entry.id not in pettingzoo.parallel_registry:
            pettingzoo.register("parallel", entry.id, f"{entry.module}:parallel_env")
        if entry.id not in pettingzoo.aec_registry:
            pettingzoo.register("aec", entry.id, f"{entry.module}:env")
        for gym_id in entry.gymnasium_ids:
            if gym_id not in gymnasium.registry:
                gymnasium.register(id=gym_id, entry_point=f"{entry.module}:{gymnasium_entry_point(gym_id)}")


def gymnasium_entry_point(gym_id: str) -> str:
    """The callable's name for a Gymnasium id: ``"marl_envs/FreeKickJAL-v0"`` -> ``"FreeKickJAL"``."""
    name = gym_id.rsplit("/", 1)[-1]
    return name.rsplit("-v", 1)[0]


def find_env(name: str) -> EnvEntry:
    """The entry for a short name (``reach_circle``), module name or registry id."""
    for entry in ENVS:
        if name in (entry.name, entry.id, entry.module.rsplit(".", 1)[-1], entry.module):
            return entry
    known = ", ".join(e.name for e in ENVS)
    raise ValueError(f"unknown env {name!r}; registered envs: {known}")
