"""``marl train``: train the learners of a run config, or continue a run with ``--resume``."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.commands import quick_cap
from agents.config import load_run_config
from agents.loggers import LOGGERS, logger_names
from agents.trainer import Trainer


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train learners from a YAML run config (default: GraWoLF self-play on reach_circle)",
        description=(
            "Train the learners of a run config (YAML) in its env, writing a run directory: config.yaml, "
            "metrics.jsonl, episodes.csv, evaluations.csv, checkpoints/ and plots/. Without CONFIG, the embedded "
            "default trains GraWoLF self-play on reach_circle_v0 for 4000 trials (the paper's setting). "
            "Ctrl-C stops after the current episode and writes a checkpoint; --resume RUN_DIR continues a run "
            "(also after a kill) and ends with exactly the metrics of an uninterrupted run."
        ),
        epilog="examples:  marl train  |  marl train configs/reach_circle/grawolf.yaml --set train.episodes=500  "
        "|  marl train --resume runs/grawolf_reach_circle",
    )
    parser.add_argument("config", nargs="?", help="run config YAML (default: the embedded GraWoLF config)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key, e.g. train.episodes=100 or learners.*.config.variant=slow (repeatable)",
    )
    parser.add_argument("--out", help="run directory (default: runs/<name>, or runs/<name>_2 ... if taken)")
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR from its last checkpoint")
    parser.add_argument("--episodes", type=int, help="with --resume: a new total episode budget")
    parser.add_argument(
        "--trust-config",
        action="store_true",
        help="with --resume: let the run's config.yaml name code to run (a module:callable env.id); without "
        "it such a run is refused, since a run directory may come from anyone (registered env ids need no flag)",
    )
    parser.add_argument("--progress", choices=("auto", "bar", "lines", "off"), help="progress display")
    parser.add_argument(
        "--logger",
        dest="loggers",
        action="append",
        metavar="NAME",
        help=f"also log every metrics row to {' / '.join(LOGGERS)} (repeatable, or a comma list; 'none' for "
        "none), instead of the config's train.logger: TensorBoard under RUN_DIR/tensorboard/, W&B offline "
        "under RUN_DIR/wandb/; each needs its extra (pip install -e '.[tensorboard]')",
    )
    parser.add_argument("--no-plot", action="store_true", help="do not write plots/ at the end")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.resume:
        if args.config or args.overrides or args.out:
            raise ValueError("--resume takes the run's own config.yaml: drop CONFIG, --set and --out")
        if args.episodes is not None and args.episodes < 0:
            raise ValueError(f"--episodes {args.episodes}: expected a total episode budget >= 0")
        episodes = quick_cap(args.episodes, "--episodes")  # MARL_DOCS_QUICK: see agents/commands/__init__.py
        trainer = Trainer.resume(
            args.resume,
            episodes=episodes,
            progress=args.progress,
            trust_config=args.trust_config,
            loggers=None if args.loggers is None else logger_names(args.loggers),
        )
        print(f"resuming {args.resume} at episode {trainer.episode} of {trainer.config.train.episodes}")
    else:
        if args.episodes is not None:
            raise ValueError("--episodes goes with --resume; for a new run use --set train.episodes=N")
        if args.trust_config:
            raise ValueError("--trust-config goes with --resume; a CONFIG you name is trusted already")
        config = load_run_config(args.config, args.overrides)  # the user named it: it may name code
        if args.progress:
            config.train.progress = args.progress
        if args.loggers is not None:  # recorded in config.yaml, as --progress is
            config.train.logger = logger_names(args.loggers)
        config.train.episodes = quick_cap(config.train.episodes, "train.episodes")  # MARL_DOCS_QUICK
        out = Path(args.out) if args.out else _free_run_dir(Path("runs") / config.name)
        check_out_dir(out)
        base = Path(args.config).resolve().parent if args.config else None
        trainer = Trainer(config, out, base_dir=base)
        print(f"training {config.name} ({config.train.episodes} episodes, seed {config.seed}) into {out}")
    result = trainer.run()
    if result.interrupted:
        return 130
    print(f"done: {result.episodes} episodes; run directory {result.run_dir}")
    if not args.no_plot:
        try:
            from agents.plots import plot_run

            for path in plot_run(result.run_dir):
                print(f"wrote {path}")
        except ValueError as err:  # matplotlib missing: the run itself is complete
            print(f"no plots: {err}")
    return 0


def check_out_dir(out: Path, flag: str = "--out") -> None:
    """Refuse an output directory that is an existing file (or under one), naming the flag."""
    for path in (out, *out.parents):
        if path.exists() and not path.is_dir():
            raise ValueError(f"{flag} {out}: {path} is a file; expected a directory (new, or empty)")
        if path.exists():
            return


def _free_run_dir(path: Path) -> Path:
    candidate, n = path, 1
    while candidate.exists() and any(candidate.iterdir()):
        n += 1
        candidate = path.with_name(f"{path.name}_{n}")
    return candidate
