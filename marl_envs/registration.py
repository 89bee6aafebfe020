"""The one place where marl-envs' envs are declared and registered."""

from __future__ import annotations

from dataclasses import dataclass

import pettingzoo


@dataclass(frozen=True)
class EnvEntry:
    """One registered env: its short name, registry id and the module that builds it."""

    name: str  # short name, as the CLI takes it: "reach_circle"
    id: str  # PettingZoo registry id
    module: str  # the versioned shim with parallel_env() and env()
    summary: str


ENVS: tuple[EnvEntry, ...] = (
    EnvEntry(
        name="reach_circle",
        id="marl_envs/reach_circle-v0",
        module="marl_envs.reach_circle_v0",
        summary="1v1 adversarial: an attacker tries to reach a circle, a defender blocks it (100 ms latency)",
    ),
)


def register_all() -> None:
    """Register every env in PettingZoo's parallel and AEC registries (idempotent)."""
    for entry in ENVS:
        if entry.id not in pettingzoo.parallel_registry:
            pettingzoo.register("parallel", entry.id, f"{entry.module}:parallel_env")
        if entry.id not in pettingzoo.aec_registry:
            pettingzoo.register("aec", entry.id, f"{entry.module}:env")


def find_env(name: str) -> EnvEntry:
    """The entry for a short name (``reach_circle``), module name or registry id."""
    for entry in ENVS:
        if name in (entry.name, entry.id, entry.module.rsplit(".", 1)[-1], entry.module):
            return entry
    known = ", ".join(e.name for e in ENVS)
    raise ValueError(f"unknown env {name!r}; registered envs: {known}")
