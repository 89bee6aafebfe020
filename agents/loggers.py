"""Loggers: a run's metrics rows as TensorBoard or Weights & Biases scalars, beside the run directory's files.

The run directory's ``metrics.jsonl``, ``episodes.csv`` and ``evaluations.csv`` stay the record of a run:
resume, ``marl plot`` and the sweeps read them, and nothing here changes them. A logger is a second,
optional copy for a dashboard: ``train.logger: [tensorboard]`` in a run config, or ``marl train
--logger tensorboard``, and the :class:`~agents.trainer.Trainer` hands every metrics row it records to
:class:`RunLoggers`, which turns it into tagged scalars (:func:`tagged_scalars`) at step = the row's
``episode`` and passes them to each logger:

* ``tensorboard`` (:class:`TensorBoardLogger`): event files under ``RUN_DIR/tensorboard/``, for
  ``tensorboard --logdir runs/``. Written with the ``tensorboard`` package's own event writer (the one
  ``torch.utils.tensorboard`` wraps), so it needs neither torch nor TensorFlow.
* ``wandb`` (:class:`WandbLogger`): a Weights & Biases run, offline under ``RUN_DIR/wandb/`` unless
  ``WANDB_MODE`` says otherwise.

Each is an optional extra (``pip install -e '.[tensorboard]'``, ``'.[wandb]'``); naming one whose package
is missing stops the run before it writes anything, with a :class:`MissingLoggerPackageError` that names
the extra. A Trainer without a run directory writes nothing, loggers included.

Any object with ``write(scalars, step)``, ``flush()`` and ``close()`` (:class:`MetricsLogger`) can be
handed to :class:`RunLoggers`.
"""

from __future__ import annotations

import dataclasses
import importlib
import numbers
import os
import secrets
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

__all__ = [
    "LOGGERS",
    "MetricsLogger",
    "MissingLoggerPackageError",
    "RunLoggers",
    "TensorBoardLogger",
    "WandbLogger",
    "logger_names",
    "open_loggers",
    "tagged_scalars",
]

LOGGERS = ("tensorboard", "wandb")  # the names train.logger and --logger take (and "none")
NO_LOGGER = "none"
TENSORBOARD_DIR = "tensorboard"  # under the run directory
WANDB_DIR = "wandb"  # wandb's own folder under the directory it is given (the run directory)
WANDB_ID_FILE = "marl-run-id"  # in RUN_DIR/wandb/: the W&B run id, so that a resume continues that run
WANDB_PROJECT = "marl-envs"  # unless WANDB_PROJECT is set
# Row keys that are not measurements: the episode is the step itself, and a 32-bit env seed is an
# identifier that TensorBoard's 32-bit floats could not even hold exactly.
NOT_SCALARS = frozenset({"kind", "episode", "seed"})


class MissingLoggerPackageError(ImportError, ValueError):
    """A logger named in ``train.logger`` or ``--logger`` whose package is not installed.

    One line naming the extra that installs it, e.g. ``--logger tensorboard needs the tensorboard package:
    pip install -e '.[tensorboard]'``. An ImportError (what it is) and a ValueError (so that the ``marl``
    CLI prints it as one error line, as it does for every bad input).
    """


@runtime_checkable
class MetricsLogger(Protocol):
    """What :class:`RunLoggers` writes to: tagged scalars at a step, flushed at checkpoints, closed at the end.

    A logger may also have ``restart(after)``: the run continues after episode ``after`` (a resume), so
    what it wrote for later steps before the crash is superseded.
    """

    def write(self, scalars: Mapping[str, float], step: int) -> None:
        """Record ``scalars`` (tag -> value) at ``step`` (the training episode)."""

    def flush(self) -> None:
        """Put everything written so far where a crash cannot lose it (called before each checkpoint)."""

    def close(self) -> None:
        """Flush and release files; a later :meth:`write` opens them again."""


# -- names ------------------------------------------------------------------------------------------
def logger_names(value: str | Sequence[str] | None, where: str = "--logger") -> list[str]:
    """The loggers ``value`` names, in order and each once.

    ``value`` is a name, a comma list (``"tensorboard,wandb"``), a list of either, or None; ``none`` names
    no logger (``--logger none`` turns off a config's loggers). An unknown name is a ValueError naming
    ``where``, the value and the choices: ``train.logger: unknown logger 'tensorbord'; expected one of
    tensorboard, wandb, none``.
    """
    choices = ", ".join((*LOGGERS, NO_LOGGER))
    if value is None:
        return []
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list | tuple):
        raise ValueError(
            f"{where}: expected a logger name or a list of them ({choices}), got {value!r} ({type(value).__name__})"
        )
    names: list[str] = []
    for i, item in enumerate(items):
        if not isinstance(item, str):
            raise ValueError(f"{where}[{i}]: expected a logger name ({choices}), got {item!r} ({type(item).__name__})")
        for part in item.split(","):
            name = part.strip()
            if not name or name == NO_LOGGER:
                continue
            if name not in LOGGERS:
                raise ValueError(f"{where}: unknown logger {name!r}; expected one of {choices}")
            if name not in names:
                names.append(name)
    return names


def _import(logger: str, module: str) -> Any:
    """``module`` imported, or a MissingLoggerPackageError naming ``logger``'s extra."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        # The package itself missing is the usual case; a broken dependency of it says which one.
        missing = err.name or module
        why = "" if missing.split(".")[0] == module.split(".")[0] else f" (importing it failed: {err})"
        raise MissingLoggerPackageError(
            f"--logger {logger} needs the {logger} package{why}: pip install -e '.[{logger}]'", name=missing
        ) from err


# -- rows to scalars --------------------------------------------------------------------------------
def tagged_scalars(
    row: Mapping[str, Any], learners: Mapping[str, Sequence[str]] | None = None, outcomes: Iterable[str] = ()
) -> dict[str, float]:
    """The scalars a logger writes for one metrics row, by tag.

    Every numeric value of the row (bools, strings and None skipped; ``kind``, ``episode`` and ``seed``
    are not measurements) under ``train/<key>`` for an episode row and ``eval/<key>`` for an evaluation
    row: ``train/discounted/attacker``, ``train/attacker/win_rate_share``, ``eval/return/defender/std``,
    ``eval/outcome/goal``. Besides them:

    * ``<prefix>/learner/<name>/discounted`` for each of ``learners`` (name -> the agents it controls):
      the mean discounted return of its agents, the per-learner return the progress line shows (for a
      team, e.g. the free kick's joint learner, the team's return).
    * in an evaluation row, ``eval/outcome_rate/<name>``: the outcome's count over ``episodes`` (the free
      kick's ``eval/outcome_rate/goal`` is the validation goal rate). An outcome in ``outcomes`` (seen in
      an earlier evaluation of the run) that this evaluation lacks is written as count 0 and rate 0: the
      row leaves zero counts out, and a curve would otherwise step over them.
    """
    prefix = "train" if row.get("kind") == "episode" else "eval"
    scalars = {f"{prefix}/{key}": float(value) for key, value in row.items() if _numeric(key, value)}
    suffix = "" if prefix == "train" else "/mean"
    for name, agents in (learners or {}).items():
        values = [row[f"discounted/{a}{suffix}"] for a in agents if _numeric("", row.get(f"discounted/{a}{suffix}"))]
        if values:
            scalars[f"{prefix}/learner/{name}/discounted"] = float(sum(values)) / len(values)
    if prefix == "eval":
        episodes = row.get("episodes")
        names = {key.removeprefix("outcome/") for key in row if key.startswith("outcome/")} | set(outcomes)
        for name in sorted(names):
            count = row.get(f"outcome/{name}", 0)
            if not _numeric("", count):
                continue
            scalars[f"eval/outcome/{name}"] = float(count)
            if _numeric("", episodes) and episodes > 0:
                scalars[f"eval/outcome_rate/{name}"] = float(count) / float(episodes)
    return scalars


def _numeric(key: str, value: Any) -> bool:
    return key not in NOT_SCALARS and isinstance(value, numbers.Real) and not isinstance(value, bool)


# -- the trainer's handle ---------------------------------------------------------------------------
class RunLoggers:
    """The loggers of one run: each metrics row becomes tagged scalars once and goes to every logger.

    Args:
        loggers: the loggers to write to (none: every call does nothing).
        learners: the run's learners and the agents each controls, for the per-learner returns.
    """

    def __init__(
        self, loggers: Sequence[MetricsLogger] = (), learners: Mapping[str, Sequence[str]] | None = None
    ) -> None:
        self.loggers = list(loggers)
        self.learners = {name: list(agents) for name, agents in (learners or {}).items()}
        self._outcomes: set[str] = set()  # outcome names of the evaluations so far (zero-filled later)

    def __bool__(self) -> bool:
        return bool(self.loggers)

    def write(self, row: Mapping[str, Any]) -> None:
        """Write one metrics row (an episode or an evaluation) at step ``row["episode"]``."""
        if not self.loggers:
            return
        scalars = tagged_scalars(row, self.learners, self._outcomes)
        if row.get("kind") != "episode":
            self._outcomes.update(key.removeprefix("outcome/") for key in row if key.startswith("outcome/"))
        for logger in self.loggers:
            logger.write(scalars, int(row["episode"]))

    def resumed(self, episode: int, eval_columns: Iterable[str] = ()) -> None:
        """The run continues after training episode ``episode`` (a resume from its checkpoint).

        ``eval_columns``: the columns ``evaluations.csv`` had at the checkpoint (every key of the
        evaluations before it), so outcomes seen before the resume are zero-filled as in an uninterrupted
        run. Loggers that can (TensorBoard) mark what they wrote after ``episode`` before the crash as
        superseded; a resume repeats those episodes exactly, so the values are the same either way.
        """
        self._outcomes = {c.removeprefix("outcome/") for c in eval_columns if c.startswith("outcome/")}
        for logger in self.loggers:
            restart = getattr(logger, "restart", None)
            if restart is not None:
                restart(episode)

    def flush(self) -> None:
        """Flush every logger (the trainer calls this before each checkpoint)."""
        for logger in self.loggers:
            logger.flush()

    def close(self) -> None:
        """Close every logger, also when one of them fails (the first error is raised after)."""
        error: BaseException | None = None
        for logger in self.loggers:
            try:
                logger.close()
            except Exception as err:  # the others still close; the run's own files are unaffected
                error = error or err
        if error is not None:
            raise error


def open_loggers(names: str | Sequence[str] | None, run_dir: str | Path | None, config: Any = None) -> RunLoggers:
    """The :class:`RunLoggers` for loggers ``names`` (``train.logger``) of a run writing ``run_dir``.

    Each package is imported here, so a missing one is a :class:`MissingLoggerPackageError` before the
    run writes anything; files are created at the first row. Without ``run_dir`` there is nothing to
    write under and the result has no loggers. ``config`` (the :class:`~agents.config.RunConfig`) gives
    the learners for the per-learner returns and, for W&B, the run's name and config.
    """
    names = logger_names(names, "train.logger")
    learners = {name: list(entry.agents) for name, entry in getattr(config, "learners", {}).items()}
    if run_dir is None or not names:
        return RunLoggers((), learners)
    run_dir = Path(run_dir)
    loggers: list[MetricsLogger] = []
    for name in names:
        if name == "tensorboard":
            loggers.append(TensorBoardLogger(run_dir / TENSORBOARD_DIR))
        else:
            loggers.append(WandbLogger(run_dir, config))
    return RunLoggers(loggers, learners)


# -- TensorBoard ------------------------------------------------------------------------------------
class TensorBoardLogger:
    """Scalars into TensorBoard event files in ``logdir`` (a run's ``tensorboard/``).

    Uses the ``tensorboard`` package's event writer and protocol buffers, which need neither torch nor
    TensorFlow: ``torch.utils.tensorboard`` would import torch, which the envs and GraWoLF do without,
    and the viewer needs the ``tensorboard`` package anyway. Each row is one event with ``simple_value``
    scalars, the format PyTorch's ``SummaryWriter.add_scalar`` writes: 32-bit floats, so the CSV and
    JSONL files stay the exact record.

    A file is opened at the first :meth:`write` (and again after :meth:`close`). After :meth:`restart`
    the new file starts with a ``SessionLog.START`` event at the next step, as PyTorch's ``purge_step``
    does: TensorBoard then drops the events of later steps in the older files.

    Args:
        logdir: the directory of the event files (created when the first file is).
        flush_secs: at most this many seconds between the background writer's flushes.
    """

    def __init__(self, logdir: str | Path, *, flush_secs: float = 10.0) -> None:
        _import("tensorboard", "tensorboard")  # the package itself first: a clear error when it is absent
        self._event_pb2 = _import("tensorboard", "tensorboard.compat.proto.event_pb2")
        self._summary_pb2 = _import("tensorboard", "tensorboard.compat.proto.summary_pb2")
        self._file_writer = _import("tensorboard", "tensorboard.summary.writer.event_file_writer").EventFileWriter
        self.logdir = Path(logdir)
        self.flush_secs = flush_secs
        self._writer: Any = None
        self._restart_step: int | None = None

    def write(self, scalars: Mapping[str, float], step: int) -> None:
        """One event at ``step`` holding every scalar (a non-finite value is written as it is)."""
        if not scalars:
            return
        value = self._summary_pb2.Summary.Value
        summary = self._summary_pb2.Summary(value=[value(tag=tag, simple_value=v) for tag, v in scalars.items()])
        self._open().add_event(self._event_pb2.Event(wall_time=time.time(), step=int(step), summary=summary))

    def restart(self, after: int) -> None:
        """The run goes on after episode ``after``: events the old files hold for later steps are superseded."""
        self._restart_step = int(after) + 1
        if self._writer is not None:  # already writing: mark it now, in the open file
            self._write_restart()

    def flush(self) -> None:
        if self._writer is not None:
            self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()

    def _open(self) -> Any:
        if self._writer is None:
            if self._restart_step is not None:
                self._wait_for_a_later_name()
            self._writer = self._file_writer(str(self.logdir), flush_secs=self.flush_secs)
            if self._restart_step is not None:
                self._write_restart()
        return self._writer

    def _wait_for_a_later_name(self) -> None:
        """Wait, if need be, until a new event file's name sorts after the existing ones.

        TensorBoard reads a directory's event files in name order, and a name starts with the second it
        was created in (then host, PID and a counter, which need not sort): the restart marker must come
        after the events it supersedes. A resume within the crashed run's last second is the only case
        that waits (at most a second).
        """
        newest = -1
        for path in self.logdir.glob("events.out.tfevents.*"):
            stamp = path.name.split(".")[3]
            if stamp.isdigit():
                newest = max(newest, int(stamp))
        while int(time.time()) <= newest:
            time.sleep(0.05)

    def _write_restart(self) -> None:
        pb2 = self._event_pb2
        start = pb2.SessionLog(status=pb2.SessionLog.START)
        self._writer.add_event(pb2.Event(wall_time=time.time(), step=self._restart_step, session_log=start))
        self._restart_step = None


# -- Weights & Biases -------------------------------------------------------------------------------
class WandbLogger:
    """Scalars into a Weights & Biases run, kept under the run directory.

    ``wandb.init`` gets ``dir=run_dir`` (W&B writes ``RUN_DIR/wandb/``), the run's name and config, the
    project ``WANDB_PROJECT`` (default ``marl-envs``) and ``mode="offline"`` unless ``WANDB_MODE`` is set
    (then W&B follows it): an offline run uploads nothing until ``wandb sync``. The W&B run id is kept in
    ``RUN_DIR/wandb/marl-run-id``, and every later open (a resume, a write after :meth:`close`) continues
    that run (``resume="allow"``).

    Args:
        run_dir: the run directory.
        config: the run's :class:`~agents.config.RunConfig` (its name and its values go to W&B).
    """

    def __init__(self, run_dir: str | Path, config: Any = None) -> None:
        self._wandb = _import("wandb", "wandb")
        self.run_dir = Path(run_dir)
        self.config = config
        self._run: Any = None

    def write(self, scalars: Mapping[str, float], step: int) -> None:
        """``run.log(scalars, step=step)``; W&B keys its history by step, as TensorBoard does."""
        if scalars:
            self._open().log(dict(scalars), step=int(step))

    def flush(self) -> None:
        # W&B writes its history from a process of its own; there is nothing to push from here.
        return

    def close(self) -> None:
        if self._run is not None:
            run, self._run = self._run, None
            run.finish()

    def _open(self) -> Any:
        if self._run is None:
            folder = self.run_dir / WANDB_DIR
            folder.mkdir(parents=True, exist_ok=True)
            id_file = folder / WANDB_ID_FILE
            if id_file.exists():
                run_id = id_file.read_text().strip()
            else:
                run_id = secrets.token_hex(4)
                id_file.write_text(run_id + "\n")
            kwargs: dict[str, Any] = {
                "dir": str(self.run_dir),
                "project": os.environ.get("WANDB_PROJECT") or WANDB_PROJECT,
                "id": run_id,
                "resume": "allow",
            }
            if self.config is not None:
                kwargs["name"] = getattr(self.config, "name", None)
                kwargs["config"] = _plain(self.config)
            if not os.environ.get("WANDB_MODE"):
                kwargs["mode"] = "offline"
            self._run = self._wandb.init(**kwargs)
        return self._run


def _plain(config: Any) -> Any:
    return dataclasses.asdict(config) if dataclasses.is_dataclass(config) else dict(config)
