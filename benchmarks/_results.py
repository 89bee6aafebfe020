"""What the benchmarks measured, and what failed: ``OUT.json`` (every figure, per seed) and ``OUT.md``.

A benchmark compares *sides*: ours and the peer libraries. :class:`Sides` runs each one so that a peer
that raises (an optional library missing, an API that changed) is recorded as ``{"failed": "<the
error's first line>"}`` and the others still run; the script exits 0 unless one of *our* sides failed
(:meth:`Sides.exit_code`).
"""

from __future__ import annotations

import json
import sys
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

# How to get the optional peers; appended to an ImportError's line so the row says what to do.
INSTALL_BENCH = "pip install -e '.[bench]'"
INSTALL_RLLIB = "pip install -e '.[rllib]' in an environment of its own, since RLlib pins gymnasium 1.2.2"


def write_results(out: Path, results: dict[str, Any], table: str) -> None:
    """Write ``out.json`` and ``out.md`` (creating the folder) and print the table."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(results, indent=2))
    out.with_suffix(".md").write_text(table)
    print(table)


def results_header(
    script: str, argv: Sequence[str] | None, seeds: list[int], episodes: int, validation_episodes: int
) -> dict[str, Any]:
    """The fields every free-kick peer result starts with: the command that reran it, seeds and budgets."""
    args = sys.argv if argv is None else [script, *argv]
    return {
        "command": " ".join(["python", *args]),
        "seeds": seeds,
        "episodes": episodes,
        "validation_episodes": validation_episodes,
    }


def seconds_note(seconds: float | None) -> list[str]:
    """Markdown lines saying that ``--seconds`` capped the training runs (none when it did not)."""
    if seconds is None:
        return []
    return [
        f"Each training run was capped at {seconds:g} s (`--seconds`): the episodes each one trained are the "
        "`train_episodes` of the json.",
        "",
    ]


def first_line(error: BaseException) -> str:
    """``"TypeName: first line of the message"``: what a failed side's row shows."""
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[0]}" if lines else type(error).__name__


@dataclass(frozen=True)
class Failed:
    """A side that raised instead of producing its result."""

    error: str  # the error's first line, with the install hint for a missing library

    def record(self) -> dict[str, str]:
        """The side's entry in the results json (``{"failed": ...}``)."""
        return {"failed": self.error}


class Sides:
    """Runs a benchmark's sides so that one failing is recorded and the others still run.

    ``run`` returns the side's result, or a :class:`Failed` (after printing the failure; for our own
    sides with the traceback, since that is a bug to fix rather than a peer to install).
    """

    def __init__(self) -> None:
        self.failed: dict[str, tuple[bool, str]] = {}  # label -> (ours?, error line)

    def run(self, label: str, fn: Callable[[], T], *, ours: bool = False, install: str | None = None) -> T | Failed:
        """``fn()``, or a :class:`Failed` if it raises an ``Exception``.

        ``install``: how to get the library this side needs, added to the line of an ``ImportError``.
        Ctrl-C and ``SystemExit`` still stop the benchmark.
        """
        try:
            return fn()
        except Exception as error:
            line = first_line(error)
            if install and isinstance(error, ImportError):
                line = f"{line} (to install: {install})"
            self.failed[label] = (ours, line)
            print(f"{label}: failed: {line}", file=sys.stderr, flush=True)
            if ours:
                traceback.print_exc()
            return Failed(line)

    def exit_code(self) -> int:
        """1 if one of our own sides failed, else 0 (failed peers are results, not errors)."""
        return int(any(ours for ours, _ in self.failed.values()))


def not_measured(entry: Mapping[str, Any]) -> str | None:
    """A results entry's reason for having no figures (``failed: ...``; ``skipped: ...`` in older
    results files), or None if it was measured."""
    for key in ("failed", "skipped"):
        if key in entry:
            return f"{key}: {entry[key]}"
    return None
