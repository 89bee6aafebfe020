"""A run directory's files: the metrics record (JSONL and two CSVs) and the checkpoints.

A run directory holds ``config.yaml``, ``metrics.jsonl`` (one JSON object per training episode and per
evaluation, ``"kind"`` telling which), ``episodes.csv`` and ``evaluations.csv`` (the same rows as
columns; a key first seen late widens the file, every earlier row getting an empty field), and
``checkpoints/ep_NNNNNNNN.ckpt``. A checkpoint records how many bytes each metrics file held when it
was written, so that a resume can cut the files back to exactly that point (:meth:`MetricsRecord.truncate`).
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

CHECKPOINT_DIR = "checkpoints"
METRICS_FILES = ("metrics.jsonl", "episodes.csv", "evaluations.csv")


class RunHistory(Sequence[dict[str, Any]]):
    """The metrics rows of a run directory, read from its ``metrics.jsonl`` when asked for, never all kept.

    A sequence over the first ``len(self)`` rows of the file (the rows the trainer has written so far):
    ``len`` is a counter, iterating streams the file line by line, an index or a slice reads as far as it
    needs, and ``==`` compares row by row with any sequence of rows (a list, or another RunHistory). So a
    run's memory stays flat however many episodes it has, and callers read the rows as before.
    """

    def __init__(self, path: Path, length: int = 0) -> None:
        self.path = Path(path)
        self._length = length

    def _appended(self) -> None:
        """The trainer wrote one more row."""
        self._length += 1

    def __len__(self) -> int:
        return self._length

    def __iter__(self) -> Iterator[dict[str, Any]]:
        if self._length == 0:
            return
        with open(self.path, encoding="utf-8") as file:
            # range first: zip stops before reading a line past the rows this history covers.
            for _, line in zip(range(self._length), file, strict=False):
                yield json.loads(line)

    def __getitem__(self, index: Any) -> Any:
        positions = range(self._length)[index]  # IndexError / TypeError as a list gives them
        if isinstance(positions, int):
            return next(itertools.islice(self, positions, None))
        wanted = set(positions)
        picked = {i: row for i, row in enumerate(self) if i in wanted}
        return [picked[i] for i in positions]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, str | bytes):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))

    __hash__ = None  # type: ignore[assignment]  # a growing view: equality by content, like a list

    def __repr__(self) -> str:
        return f"RunHistory({str(self.path)!r}, {self._length} rows)"


class MetricsRecord:
    """Appends metrics rows to a run directory's ``metrics.jsonl`` and its two CSVs.

    :attr:`csv_columns` (each CSV's columns so far) goes into every checkpoint, with the file sizes of
    :meth:`sizes`; :meth:`truncate` takes both back.
    """

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = run_dir
        self.csv_columns: dict[str, list[str]] = {}
        self._csv_known: dict[str, set[str]] = {}

    def create(self) -> None:
        """Start empty metrics files."""
        for name in METRICS_FILES:
            (self.run_dir / name).write_text("")

    def append(self, row: Mapping[str, Any]) -> None:
        """One row: a line of ``metrics.jsonl`` and a line of ``episodes.csv`` or ``evaluations.csv``."""
        with open(self.run_dir / "metrics.jsonl", "a", encoding="utf-8", newline="") as file:
            file.write(json.dumps(row) + "\n")
        name = "episodes.csv" if row["kind"] == "episode" else "evaluations.csv"
        path = self.run_dir / name
        columns = self.csv_columns.get(name)
        header = ""
        if columns is None:
            columns = self.csv_columns[name] = [k for k in row if k != "kind"]
            self._csv_known[name] = set(columns)
            header = _csv_header(columns)
        else:
            known = self._csv_known[name]
            new = [k for k in row if k != "kind" and k not in known]
            if new:  # e.g. an outcome first seen in a late evaluation: every row gets the column
                _widen_csv(path, columns, new)
                columns.extend(new)
                known.update(new)
        with open(path, "a", encoding="utf-8", newline="") as file:
            file.write(header + ",".join(_csv_value(row.get(k, "")) for k in columns) + "\n")

    def sizes(self) -> dict[str, int]:
        """Each metrics file's size in bytes (what a checkpoint records)."""
        return {name: (self.run_dir / name).stat().st_size for name in METRICS_FILES}

    def truncate(self, sizes: Mapping[str, int], csv_columns: Mapping[str, Sequence[str]]) -> None:
        """Cut the metrics files back to what they held at a checkpoint (``sizes``, ``csv_columns``).

        A CSV whose header grew after the checkpoint (a key first seen later) is narrowed back to the
        checkpoint's columns rather than cut by bytes, since the rewrite moved every byte after the header.
        """
        self.csv_columns = {k: list(v) for k, v in csv_columns.items()}
        for name in METRICS_FILES:
            path = self.run_dir / name
            size = int(sizes.get(name, 0))
            if not path.exists():
                path.write_text("")
            columns = self.csv_columns.get(name)
            if columns is not None and _first_line(path) != _csv_header(columns):
                _narrow_csv(path, columns, size)
            else:
                with open(path, "r+b") as file:
                    file.truncate(size)
        self._csv_known = {name: set(columns) for name, columns in self.csv_columns.items()}

    def rows(self) -> Iterator[dict[str, Any]]:
        """Every row of ``metrics.jsonl``, checked (a ValueError names the file and the line)."""
        metrics = self.run_dir / "metrics.jsonl"
        with open(metrics, encoding="utf-8", errors="replace") as file:
            for number, line in enumerate(file, start=1):
                yield metrics_row(line, metrics, number)


def metrics_row(line: str, path: Path, number: int) -> dict[str, Any]:
    """Row ``number`` (1-based) of a ``metrics.jsonl``, or a ValueError naming the file and the line."""
    try:
        row = json.loads(line)
    except (ValueError, RecursionError) as err:
        raise ValueError(f"{path}: line {number}: not a JSON metrics row ({err.__class__.__name__}: {err})") from None
    if not isinstance(row, dict) or row.get("kind") not in ("episode", "eval"):
        raise ValueError(f"{path}: line {number}: expected a metrics row with kind 'episode' or 'eval'")
    return row


# -- checkpoints ------------------------------------------------------------------------------------
def checkpoint_path(run_dir: str | Path, episode: int) -> Path:
    """Where the checkpoint after ``episode`` episodes goes."""
    return Path(run_dir) / CHECKPOINT_DIR / f"ep_{episode:08d}.ckpt"


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest ``checkpoints/ep_*.ckpt`` of a run directory, or None."""
    files = sorted((Path(run_dir) / CHECKPOINT_DIR).glob("ep_*.ckpt"))
    return files[-1] if files else None


def checkpoint_at(run_dir: str | Path, episode: int) -> Path:
    """The checkpoint after ``episode`` episodes; FileNotFoundError naming the path if there is none."""
    path = checkpoint_path(run_dir, episode)
    if not path.exists():
        raise FileNotFoundError(f"run {run_dir} has no checkpoint at episode {episode} ({path})")
    return path


def prune_checkpoints(directory: Path, newest: Path, keep_at: Sequence[int]) -> None:
    """Delete every checkpoint of ``directory`` but ``newest`` and those at the episodes ``keep_at``."""
    kept = {f"ep_{episode:08d}.ckpt" for episode in keep_at}
    for old in directory.glob("ep_*.ckpt"):
        if old != newest and old.name not in kept:
            old.unlink()


# -- CSV details ------------------------------------------------------------------------------------
def _csv_header(columns: Sequence[str]) -> str:
    return ",".join(columns) + "\n"


def _first_line(path: Path) -> str:
    with open(path, encoding="utf-8", newline="") as file:
        return file.readline()


def _widen_csv(path: Path, columns: Sequence[str], new: Sequence[str]) -> None:
    """Rewrite a CSV with ``new`` columns after ``columns``, empty in every row so far (tmp file, rename)."""
    tail = b"," * len(new) + b"\n"
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        src.readline()
        dst.write(_csv_header([*columns, *new]).encode())
        for line in src:  # one row at a time: flat in the file's length
            dst.write(line.removesuffix(b"\n") + tail)
        dst.flush()
        os.fsync(dst.fileno())
    os.replace(tmp, path)


def _narrow_csv(path: Path, columns: Sequence[str], size: int) -> None:
    """Undo the widenings after a checkpoint: the checkpoint's ``columns`` and its ``size`` bytes of rows.

    A widening appends empty fields to every row written before it, and every row the checkpoint
    counted was; so each of them loses exactly that many trailing commas.
    """
    header = _csv_header(columns).encode()
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        wide = src.readline()
        extra = wide.count(b",") - header.count(b",")
        if extra <= 0 or not wide.startswith(header[:-1] + b","):
            dst.close()
            tmp.unlink()
            raise ValueError(f"{path}: its header is neither the checkpoint's columns nor a widening of them")
        tail = b"," * extra + b"\n"
        dst.write(header)
        written = len(header)
        for line in src:
            if written >= size:
                break
            narrow = line.removesuffix(tail) + b"\n"
            dst.write(narrow)
            written += len(narrow)
        dst.flush()
        os.fsync(dst.fileno())
    if written != size:
        tmp.unlink()
        raise ValueError(f"{path}: {written} bytes of it fit the checkpoint's columns, the checkpoint recorded {size}")
    os.replace(tmp, path)


def _csv_value(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    return f'"{text}"' if "," in text else text
