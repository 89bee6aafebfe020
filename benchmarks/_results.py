"""Where the peer benchmarks put what they measured: ``OUT.json`` (every figure, per seed) and ``OUT.md``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_results(out: Path, results: dict[str, Any], table: str) -> None:
    """Write ``out.json`` and ``out.md`` (creating the folder) and print the table."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(results, indent=2))
    out.with_suffix(".md").write_text(table)
    print(table)
