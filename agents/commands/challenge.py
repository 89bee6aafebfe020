"""``marl challenge``: freeze one side of a run, train a fresh challenger against it, evaluate the pair."""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path

from agents.checkpoint import RunLock, write_atomic
from agents.commands import add_trust_config, quick_cap
from agents.commands.evaluate import format_summary, parse_scripted
from agents.commands.train import check_out_dir
from agents.evaluation import challenge, policy_config


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "challenge",
        help="train a fresh challenger against a frozen policy: the policy's worst case",
        description=(
            "Freeze every learner of RUN_DIR at a checkpoint except the challenger(s), train fresh copies of "
            "those (same learner type and hyperparameters, a new seed) against the frozen policy for K episodes, "
            "then evaluate the pair over N episodes. The frozen side's result is its worst case (the GraWoLF "
            "paper's challengers)."
        ),
        epilog="example:  marl challenge runs/grawolf_reach_circle --challenger attacker --checkpoint 3000",
    )
    parser.add_argument("run_dir", help="a run directory written by marl train")
    parser.add_argument("--challenger", nargs="+", required=True, metavar="NAME", help="learners or agents to train")
    parser.add_argument(
        "--scripted",
        nargs="+",
        default=[],
        metavar="NAME=POLICY",
        help="play these learners or agents by a scripted policy of the env instead of the run's (e.g. "
        "defender=block: a challenger against the scripted blocker)",
    )
    parser.add_argument("--checkpoint", help="episode number or checkpoint file to freeze (default: the newest)")
    parser.add_argument("--episodes", type=int, default=4000, help="challenger training episodes (default 4000)")
    parser.add_argument("--eval-episodes", type=int, default=1000, help="evaluation episodes (default 1000)")
    parser.add_argument("--seed", type=int, default=1000, help="the challenger's run seed (default 1000)")
    parser.add_argument("--eval-seed", type=int, default=2_000_000, help="evaluation episode k uses EVAL_SEED + k")
    parser.add_argument("--out", help="keep the challenger's run directory here (resumable), with challenge.json")
    parser.add_argument("--progress", choices=("auto", "bar", "lines", "off"), default="auto")
    add_trust_config(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # MARL_DOCS_QUICK (agents/commands/__init__.py): smoke-test budgets.
    args.episodes = quick_cap(args.episodes, "--episodes")
    args.eval_episodes = quick_cap(args.eval_episodes, "--eval-episodes")
    config, path = policy_config(
        args.run_dir,
        args.checkpoint,
        fresh=args.challenger,
        scripted=parse_scripted(args.scripted),
        trust_config=args.trust_config,
    )
    if args.out:
        check_out_dir(Path(args.out))
    config.seed = args.seed
    config.checkpoint.keep_at = []
    # --out is locked from the training to challenge.json: one writer, and no half-written result.
    with RunLock(args.out) if args.out else contextlib.nullcontext() as lock:
        summary = challenge(
            config, args.episodes, args.eval_episodes, args.eval_seed, run_dir=args.out, progress=args.progress,
            lock=lock,
        )  # fmt: skip
        summary["frozen_checkpoint"] = str(path)
        if args.out:
            write_atomic(Path(args.out, "challenge.json"), json.dumps(summary, indent=1).encode())
    print(f"challengers {summary['challengers']} after {args.episodes} episodes against {path}:")
    print(format_summary(summary))
    return 0
