"""The flags every benchmark script takes, defined once: ``--quick``, ``--seconds`` and ``--out``.

* ``--quick``: a CI-sized budget (minutes at most); what it shrinks is the script's to say.
* ``--seconds S``: a wall-time budget. Scripts that time things (``env_speed``) measure each side for
  ``S`` seconds; episode-driven ones stop each training run (or measured round) at whichever of its
  episode budget and ``S`` seconds comes first, and record the episodes actually run.
* ``--out PATH``: write ``PATH.json`` and ``PATH.md``; the default is ``benchmarks/results/NAME``, or
  ``NAME_quick`` with ``--quick`` (so a smoke run never overwrites a measured table).

``--json FILE`` is kept as a deprecated alias of ``--out`` for the scripts that had it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"

OUT_HELP = "write the results to PATH.json and PATH.md (default: benchmarks/results/{name}, {name}_quick with --quick)"


def positive_seconds(text: str) -> float:
    """argparse ``type`` of ``--seconds``: a positive number of seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}") from None
    if not value > 0:  # also rejects nan
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def add_common_arguments(
    parser: argparse.ArgumentParser, name: str, *, quick: str, seconds: str, json_alias: bool = False
) -> None:
    """Add ``--quick``, ``--seconds`` and ``--out`` to ``parser`` (and the deprecated ``--json``).

    ``name`` is the results' default file name; ``quick`` says what ``--quick`` runs and ``seconds``
    what ``--seconds`` bounds in this script (the help text is where a user learns it).
    """
    group = parser.add_argument_group("common benchmark options (every `marl bench` script takes these)")
    group.add_argument("--quick", action="store_true", help=f"a CI-sized budget, minutes at most: {quick}")
    group.add_argument("--seconds", type=positive_seconds, default=None, metavar="S", help=seconds)
    group.add_argument("--out", type=Path, default=None, metavar="PATH", help=OUT_HELP.format(name=name))
    if json_alias:
        group.add_argument("--json", metavar="FILE", help="deprecated alias of --out (writes FILE's stem .json/.md)")
    parser.set_defaults(_results_name=name)


def out_path(args: argparse.Namespace) -> Path:
    """Where the results go, from ``--out`` (or the deprecated ``--json``) and ``--quick``."""
    json_file = getattr(args, "json", None)
    if json_file is not None:
        if args.out is not None:
            raise ValueError(f"--json {json_file!r} and --out {str(args.out)!r}: expected one (--json is deprecated)")
        print(f"--json is deprecated: use --out {Path(json_file).with_suffix('')}", file=sys.stderr)
        return Path(json_file).with_suffix("")
    if args.out is not None:
        return args.out
    name = args._results_name
    return RESULTS / (f"{name}_quick" if args.quick else name)


def pick(explicit: Any, quick: bool, quick_value: Any, full_value: Any) -> Any:
    """An option's value: what the user gave, else the ``--quick`` or the full budget's default."""
    if explicit is not None:
        return explicit
    return quick_value if quick else full_value


class Deadline:
    """A wall-time budget from now; ``None`` seconds is no budget (never passed)."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds = seconds
        self._end = None if seconds is None else time.perf_counter() + seconds

    def passed(self) -> bool:
        """Whether the budget is spent."""
        return self._end is not None and time.perf_counter() >= self._end


def run_trainer(trainer: Any, seconds: float | None, chunk: int = 50) -> Any:
    """Run an :class:`agents.trainer.Trainer` to its ``train.episodes``, or stop after ``seconds``.

    Without a budget this is ``trainer.run()``. With one the trainer runs ``chunk`` episodes at a time
    (the clock is read between chunks, so the overshoot is under one chunk); episode seeds and learner
    state carry over between chunks, so the episodes played are those of an uninterrupted run, cut short.
    Returns the last :class:`~agents.trainer.TrainResult`; ``trainer.episode`` is the episodes trained.
    """
    if seconds is None:
        return trainer.run()
    if chunk < 1:
        raise ValueError(f"run_trainer: chunk must be a positive number of episodes, got {chunk!r}")
    total = trainer.config.train.episodes
    deadline = Deadline(seconds)
    while True:
        trainer.config.train.episodes = min(total, trainer.episode + chunk)
        result = trainer.run()
        if trainer.episode >= total or result.interrupted or deadline.passed():
            return result
