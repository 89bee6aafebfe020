"""``marl plot``: learning-curve plots of a run directory."""

from __future__ import annotations

import argparse

from agents.plots import plot_run


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plot",
        help="plot a run's learning curves into RUN_DIR/plots",
        description=(
            "Write RUN_DIR/plots/learning_curve.png (each learner's discounted return, a moving average over "
            "training episodes, with the evaluations as points: one line per learner, a joint or shared "
            "learner's agents averaged; the task's reference levels dashed: random v random on the circle "
            "task, the scripted team and random play on the free kick, whose validation goal rate gets a "
            "second panel) and, for learners that log update shares (GraWoLF's winning-rate share), "
            "RUN_DIR/plots/learner_stats.png. Needs matplotlib."
        ),
    )
    parser.add_argument("run_dir", help="a run directory written by marl train")
    parser.add_argument("--window", type=int, default=100, help="moving-average window in episodes (default 100)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for path in plot_run(args.run_dir, args.window):
        print(f"wrote {path}")
    return 0
