"""``marl reproduce EXPERIMENT``: run a paper's evaluation protocol end to end."""

from __future__ import annotations

import argparse
import importlib

from agents.commands import QUICK_EPISODES, QUICK_SEEDS, quick, quick_cap, quick_note
from agents.experiments import EXPERIMENTS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        help="run a paper's evaluation protocol (" + ", ".join(EXPERIMENTS) + ")",
        description=(
            "Run a paper's whole protocol (training, evaluations, tables, figures) over the local cores or Ray. "
            "Each experiment reads a YAML config of its own (--reproduce-config), whose keys --set and the named "
            "flags override."
        ),
    )
    experiments = parser.add_subparsers(dest="experiment", metavar="EXPERIMENT")
    experiments.required = True
    for name, (module_name, summary) in EXPERIMENTS.items():
        sub = experiments.add_parser(
            name,
            help=summary,
            description=importlib.import_module(module_name).__doc__,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        importlib.import_module(module_name).add_arguments(sub)
        sub.set_defaults(func=lambda args, m=module_name: importlib.import_module(m).run_from_args(quick_budget(args)))


def quick_budget(args: argparse.Namespace) -> argparse.Namespace:
    """``args`` with the protocol's budget cut to a smoke test under ``MARL_DOCS_QUICK`` (see
    :mod:`agents.commands`): one seed and at most 20 episodes per run, evaluation and challenger."""
    if not quick():
        return args
    if args.experiment == "grawolf":
        # Its flags default to None (the reproduce config's value stands), which quick_cap leaves alone:
        # the config's budget is cut through --set instead, and a flag given is capped where it is.
        quick_note(f"--set seeds={QUICK_SEEDS} --set episodes={QUICK_EPISODES} --set challenger_episodes="
                   f"{QUICK_EPISODES} --set eval_episodes={QUICK_EPISODES} (where no flag sets them)")  # fmt: skip
        args.overrides = [
            *args.overrides, f"seeds={QUICK_SEEDS}",
            *(f"{name}={QUICK_EPISODES}" for name in ("episodes", "challenger_episodes", "eval_episodes")),
        ]  # fmt: skip
        args.seeds = quick_cap(args.seeds, "--seeds", QUICK_SEEDS)
        for name in ("episodes", "challenger_episodes", "eval_episodes"):
            setattr(args, name, quick_cap(getattr(args, name), f"--{name.replace('_', '-')}"))
    elif args.experiment == "ddpg":
        # The budget lives in the reproduce config; --set values given later win, and --full would add its
        # own after them, so it is dropped.
        seeds = list(range(QUICK_SEEDS))
        quick_note(f"--set episodes={QUICK_EPISODES} --set seeds={seeds}" + (" (--full dropped)" if args.full else ""))
        args.overrides = [*args.overrides, f"episodes={QUICK_EPISODES}", f"seeds={seeds}"]
        args.full = False
    return args
