"""Where the peer benchmarks put what they measured: ``OUT.json`` (every figure, per seed) and ``OUT.md``."""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any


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
