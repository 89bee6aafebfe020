"""``marl bench``: run one of the benchmark scripts of the source checkout (``benchmarks/``).

The benchmarks compare us with other libraries (MPE, VMAS, Stable-Baselines3, RLlib, BenchMARL), which are
optional extras; they live as scripts beside the package rather than inside it. ``marl bench NAME [ARGS...]``
runs ``benchmarks/<script>.py`` with ``ARGS`` in this process, exactly as ``python benchmarks/<script>.py
ARGS`` would. Every script takes the same ``--quick``, ``--seconds`` and ``--out`` (``benchmarks/_cli.py``)
and records a peer that fails as failed rather than stopping (``benchmarks/_results.py``).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from agents.commands import quick, quick_note

# name -> (script, what it measures)
BENCHMARKS = {
    "env-speed": ("env_speed.py", "env steps (or game seconds) per second against MPE and VMAS"),
    "learner-speed": ("learner_speed.py", "training throughput of GraWoLF and DDPG (DDPG against SB3)"),
    "circle": ("circle_peers.py", "GraWoLF self-play against RLlib PPO self-play on reach_circle_v0"),
    "free-kick": ("free_kick_peers.py", "DDPG-JAL/IL against SB3 (and RLlib) on the free-kick"),
    "matchups": ("circle_matchups.py", "fixed-policy sanity matchups of reach_circle_v0"),
    "ddpg-speed": ("ddpg_speed.py", "DDPG-JAL training speed against SB3 DDPG (or the update alone)"),
    "benchmarl": (
        "benchmarl_free_kick.py",
        "BenchMARL IDDPG/MADDPG on the free-kick (runs in a venv of its own, see its --help)",
    ),
}

COMMON = """Every benchmark takes the same three options:
  --quick        a CI-sized budget (minutes at most)
  --seconds S    a wall-time budget: env-speed times each side of a comparison for S seconds in
                 all; the episode-driven ones stop each training run, timed round or matchup once
                 S seconds have passed, if its episode budget is not spent first (`marl bench NAME
                 --help` says what S bounds there)
  --out PATH     write PATH.json and PATH.md (default: benchmarks/results/<script>, or
                 <script>_quick with --quick)

A peer library that is missing or raises is recorded as failed, with its error's first line, in
the json and md results, and the other sides still run; the exit status is 1 only when one of our
own sides failed. `marl bench NAME --help` shows a benchmark's own options."""

# MARL_DOCS_QUICK (see agents.commands): arguments appended after the user's (argparse keeps the last
# value), so a benchmark runs its whole code path on a smoke-test budget. --quick also sends the results
# to results/*_quick rather than over the measured figures.
QUICK_ARGS = {
    "env-speed": "--quick --seconds 0.2",
    "learner-speed": "--quick --episodes 20",
    "circle": "--quick --seeds 0 --episodes 20 --eval-episodes 20 --challenge-episodes 20",
    "free-kick": "--quick --seeds 0 --episodes 20 --validate-every 10 --validation-episodes 2",
    "matchups": "--quick --episodes 5",
    "ddpg-speed": "--quick --episodes 5",
    "benchmarl": "--quick --episodes 20",
}


def benchmarks_dir() -> Path:
    """The checkout's ``benchmarks/`` folder (beside the ``agents`` package of an editable install)."""
    return Path(__file__).resolve().parents[2] / "benchmarks"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``marl bench`` to the CLI."""
    lines = "\n".join(f"  {name:14s} {what}" for name, (_, what) in BENCHMARKS.items())
    parser = subparsers.add_parser(
        "bench",
        help="run a benchmark against other libraries (see benchmarks/)",
        description=f"Run a benchmark script of benchmarks/ with the given arguments.\n\n{lines}\n\n{COMMON}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("name", choices=sorted(BENCHMARKS), help="which benchmark")
    parser.add_argument("args", nargs=argparse.REMAINDER, help="arguments of the benchmark script")
    parser.set_defaults(func=run)


def load(name: str) -> ModuleType:
    """Import benchmark ``name``'s script (a fresh module each call) without running it."""
    if name not in BENCHMARKS:
        raise ValueError(f"unknown benchmark {name!r}: expected one of {sorted(BENCHMARKS)}")
    script = benchmarks_dir() / BENCHMARKS[name][0]
    if not script.exists():
        raise FileNotFoundError(
            f"{script} not found: the benchmarks are scripts of the source checkout; "
            "clone the repository and install it with `pip install -e .[bench]`"
        )
    if str(script.parent) not in sys.path:
        sys.path.insert(0, str(script.parent))  # the scripts import their private helpers (_*.py) by name
    spec = importlib.util.spec_from_file_location(f"marl_bench_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses (and pickling) look the module up by name
    spec.loader.exec_module(module)
    return module


def run(args: argparse.Namespace) -> int:
    """Run the chosen script's ``main`` with the remaining arguments; its exit status is ours."""
    script = benchmarks_dir() / BENCHMARKS[args.name][0]
    module = load(args.name)
    script_args = list(args.args)
    if quick() and args.name in QUICK_ARGS:
        quick_note(f"{args.name}: appending {QUICK_ARGS[args.name]}")
        script_args += QUICK_ARGS[args.name].split()
    argv = sys.argv
    sys.argv = [str(script), *script_args]  # scripts that record their command line read sys.argv
    try:
        return int(module.main(script_args) or 0)
    finally:
        sys.argv = argv
