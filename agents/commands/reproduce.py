"""``marl reproduce EXPERIMENT``: run a paper's evaluation protocol end to end."""

from __future__ import annotations

import argparse
import importlib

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
        sub.set_defaults(func=lambda args, m=module_name: importlib.import_module(m).run_from_args(args))
