"""``marl envs``: list the registered envs with their agents and spaces."""

from __future__ import annotations

import argparse

from marl_envs.registration import ENVS, load_entry_point


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "envs",
        help="list the registered envs with their agents and spaces",
        description="List every env marl-envs registers, with its registry id, agents and spaces.",
    )
    parser.set_defaults(func=run)


def describe_envs() -> str:
    """A text table of every registered env, built by instantiating each with its defaults."""
    lines = []
    for entry in ENVS:
        env = load_entry_point(entry.parallel_env)()
        lines.append(f"{entry.name}  ({entry.id}; from marl_envs import {entry.module.rsplit('.', 1)[-1]})")
        lines.append(f"  {entry.summary}")
        for agent in env.possible_agents:
            lines.append(f"  {agent}: action {env.action_space(agent)}")
            lines.append(f"  {' ' * len(agent)}  observation {env.observation_space(agent)}")
        for view in entry.gymnasium_views:
            lines.append(f"  gymnasium view: {view.id}")
        env.close()
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print :func:`describe_envs`."""
    print(describe_envs())
    return 0
