"""``marl sweep``: train one config over many seeds (and a grid of values), locally or on Ray."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agents.commands import QUICK_SEEDS, quick, quick_cap, quick_note
from agents.commands.train import check_out_dir
from agents.sweep import BACKENDS, parse_grid, parse_seeds, run_sweep


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="train a config over many seeds / a grid of values, on local cores or a Ray cluster",
        description=(
            "Train CONFIG (default: the embedded GraWoLF config) once per seed and grid point, each run in "
            "its own run directory OUT/<key=value,...>/seed_<n>, then write OUT/summary.json, summary.md "
            "(mean, std and per-seed values of the final metrics) and learning_curves.png. Rerunning the "
            "same command skips finished runs and resumes interrupted ones from their last checkpoint (a run "
            "directory trained with another config is refused, naming the keys). Killing or interrupting the "
            "sweep ends its worker processes too. "
            "--backend ray runs each run as a Ray task with one CPU: on a private loopback-only Ray "
            "instance, or on the cluster named by --address / RAY_ADDRESS (its nodes need this package "
            "installed and OUT on shared storage). Both backends write identical run directories."
        ),
    )
    parser.add_argument("config", nargs="?", help="run config YAML (default: the embedded default config)")
    parser.add_argument("--seeds", default="0-9", help="seeds, e.g. 0-9 or 0,3,7 (default 0-9)")
    parser.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="sweep a config key over values (repeat for a product grid), e.g. learners.attacker.config.beta=0.2,0.5",
    )
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override for every run"
    )
    parser.add_argument("--out", help="sweep directory (default: runs/sweep_<config name>)")
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="local process pool (default) or ray")
    parser.add_argument("--address", help="Ray cluster address (default: $RAY_ADDRESS, else a private local Ray)")
    parser.add_argument("--workers", type=int, help="parallel runs on the local backend (default: every core)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from agents.config import load_run_config

    seeds = parse_seeds(args.seeds)
    grid = parse_grid(args.grid)
    if quick():  # MARL_DOCS_QUICK (agents/commands/__init__.py): fewer seeds, smoke-test runs
        if len(seeds) > QUICK_SEEDS:
            quick_note(f"seeds {args.seeds} -> {seeds[:QUICK_SEEDS]}")
            seeds = seeds[:QUICK_SEEDS]
        episodes = load_run_config(args.config, args.overrides).train.episodes
        args.overrides = [*args.overrides, f"train.episodes={quick_cap(episodes, 'train.episodes')}"]
    out = Path(args.out) if args.out else Path("runs") / f"sweep_{load_run_config(args.config, args.overrides).name}"
    check_out_dir(out)
    try:
        summary = run_sweep(
            args.config, seeds, grid, out, backend=args.backend, address=args.address, workers=args.workers,
            overrides=args.overrides, stream=sys.stdout,
        )  # fmt: skip
    except KeyboardInterrupt:  # the workers are ended; every run resumes from its last checkpoint
        print(f"marl sweep: interrupted; rerun the same command to continue the sweep in {out}", file=sys.stderr)
        return 130
    print(f"{len(seeds)} seeds x {len(summary['points'])} grid point(s); summary in {out / 'summary.md'}")
    return 0
