"""The ``marl`` command line: a thin layer over the package's functions.

Each subcommand lives in its own module under :mod:`agents.commands` with a ``register(subparsers)``
function that adds its parser and sets ``func``; this file only collects them. Tests call
:func:`main` in-process with an argument list.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# Subcommand modules, in the order `marl --help` lists them.
COMMANDS = ("train", "evaluate", "challenge", "validate", "plot", "reproduce", "sweep", "bench", "envs", "rollout")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="marl",
        description="marl-envs: multi-robot RL tasks (PettingZoo on pymunk) and their learners.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMANDS:
        importlib.import_module(f"agents.commands.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code (errors print one line, not a traceback)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, TypeError, FileNotFoundError) as err:
        print(f"marl {args.command}: error: {one_line(err)}", file=sys.stderr)
        return 2


def one_line(err: BaseException) -> str:
    """An error's message on one line: a message quoting a library's several lines (PyYAML, Ray) or a
    file's content must not spread a single error over the terminal."""
    return " ".join(str(err).split()) or type(err).__name__


if __name__ == "__main__":
    sys.exit(main())
