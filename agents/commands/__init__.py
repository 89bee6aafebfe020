"""One module per ``marl`` subcommand; each exposes ``register(subparsers)``.

``MARL_DOCS_QUICK``: when this environment variable is set (to anything but ``""`` or ``0``), the
commands that spend a training or evaluation budget cut it to a smoke-test size before they start, and
say so on stderr: ``marl train`` (``train.episodes``, ``--resume --episodes``), ``marl evaluate`` and
``marl challenge`` (``--episodes``, ``--eval-episodes``), ``marl sweep`` (seeds and ``train.episodes``),
``marl reproduce`` (seeds, episodes) and ``marl bench`` (each benchmark's smallest budget). Every other
setting stays as given, so the same code paths run end to end in seconds. The documentation pages name
it: ``tests/docs/test_docs_snippets.py`` runs every command of the docs this way, so the commands a reader
sees are the commands that are tested.
"""

from __future__ import annotations

import argparse
import os
import sys

QUICK_ENV = "MARL_DOCS_QUICK"
QUICK_EPISODES = 20  # the most training or evaluation episodes any budget keeps under MARL_DOCS_QUICK
QUICK_SEEDS = 1  # the most seeds a sweep or a reproduction keeps


def quick() -> bool:
    """Whether ``MARL_DOCS_QUICK`` asks for smoke-test budgets (set, and neither empty nor ``0``)."""
    return os.environ.get(QUICK_ENV, "").strip() not in ("", "0")


def quick_cap(value: int | None, what: str, limit: int = QUICK_EPISODES) -> int | None:
    """``value`` cut to at most ``limit`` under ``MARL_DOCS_QUICK``, announced on stderr; otherwise, or
    for ``None`` (the caller's own default applies), ``value`` unchanged."""
    if value is None or not quick() or value <= limit:
        return value
    quick_note(f"{what} {value} -> {limit}")
    return limit


def quick_note(change: str) -> None:
    """Say on stderr which budget ``MARL_DOCS_QUICK`` changed, so a shrunk run is never mistaken for a full one."""
    print(f"marl: {QUICK_ENV} is set: {change}", file=sys.stderr)


def add_trust_config(parser: argparse.ArgumentParser) -> None:
    """``--trust-config``, the same for every command that reads a run directory's ``config.yaml``."""
    parser.add_argument(
        "--trust-config",
        action="store_true",
        help="let the run's config.yaml name code to run (a module:callable env.id); without it such a run "
        "is refused, since a run directory may come from anyone (registered env ids need no flag)",
    )
