"""Training: :class:`Trainer` runs a config's episodes through a :class:`~agents.runner.Runner`, with the
evaluation schedule, the metrics record, checkpoints, resume and the progress display.

The loop (:meth:`Trainer.run`)::

    while episode < train.episodes:
        seed = episode_seed(run seed, episode)
        result = runner.play(seed, learn=True,                           # agents/runner.py
                             options=curriculum.options(seed))           # agents/curriculum.py (if any)
        record the episode's row                                         # agents/run_dir.py
        every eval.every episodes: evaluate (exploration off) and record the row
        every checkpoint.every episodes, at keep_at and at the end: save a checkpoint
        show progress                                                    # agents/progress.py
        on Ctrl-C: checkpoint and stop after this episode

A resumed run (:meth:`Trainer.resume`) continues from its newest checkpoint exactly: the learners'
state, the episode counter and the metrics files cut back to what they held then. The env loop itself
and how a transition is made are in :mod:`agents.runner`; this module re-exports its public names.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from agents import checkpoint as ckpt
from agents.config import (
    DISPLAY_KEYS,
    ConfigError,
    RunConfig,
    config_differences,
    dump_yaml,
    load_run_dir_config,
    run_config_from_dict,
    to_dict,
)
from agents.curriculum import StartCurriculum
from agents.env_factory import make_env
from agents.loggers import open_loggers
from agents.progress import Progress, RecentMetrics, progress_mode
from agents.registry import learner_module
from agents.run_dir import (
    CHECKPOINT_DIR,
    METRICS_FILES,
    MetricsRecord,
    RunHistory,
    checkpoint_at,
    checkpoint_path,
    latest_checkpoint,
    prune_checkpoints,
)
from agents.runner import (
    Controller,
    EpisodeResult,
    Runner,
    episode_seed,
    evaluate_runner,
    joint_spaces,
    learner_seed,
    load_into,
    load_learner_state,
    summarise_episodes,
)

__all__ = [
    "CHECKPOINT_DIR",
    "METRICS_FILES",
    "Controller",
    "EpisodeResult",
    "RunHistory",
    "Runner",
    "TrainResult",
    "Trainer",
    "checkpoint_at",
    "episode_seed",
    "evaluate_runner",
    "joint_spaces",
    "latest_checkpoint",
    "learner_module",
    "learner_seed",
    "load_into",
    "load_learner_state",
    "make_env",
    "summarise_episodes",
]


@dataclass
class TrainResult:
    run_dir: Path | None
    episodes: int  # training episodes done in total
    interrupted: bool
    # Every metrics row (episodes and evaluations) of the whole run: a RunHistory over metrics.jsonl for a
    # run with a directory, a list in memory without one (there the rows exist nowhere else).
    history: Sequence[dict[str, Any]]


class Trainer:
    """Trains a run config for ``train.episodes`` episodes, with evaluations, metrics and checkpoints.

    With ``run_dir`` the run writes ``config.yaml`` (the resolved config), ``metrics.jsonl`` (one JSON
    object per episode and per evaluation, ``"kind"`` telling which), ``episodes.csv``,
    ``evaluations.csv`` and ``checkpoints/ep_NNNNNNNN.ckpt``, holding the directory's :class:`RunLock`
    (``run.lock``) from construction to the end of :meth:`run` so that it is the only writer; its
    :attr:`history` is a :class:`RunHistory` over ``metrics.jsonl`` and only a bounded window of rows (what
    the progress display shows) stays in memory. Without it, nothing is written and the metrics are only
    in :attr:`history`, a list. Use :meth:`resume` to continue a run directory.
    """

    def __init__(
        self,
        config: RunConfig,
        run_dir: str | Path | None = None,
        *,
        progress: bool | None = None,
        stream: TextIO | None = None,
        base_dir: str | Path | None = None,
        lock: ckpt.RunLock | None = None,
        loggers: str | Sequence[str] | None = None,
        _resuming: bool = False,
    ) -> None:
        """``lock``: a held :class:`RunLock` of ``run_dir`` to write under (its owner releases it);
        without one the trainer takes its own. ``loggers``: instead of ``train.logger``, the dashboards
        that also get every metrics row (:mod:`agents.loggers`; only with a run directory)."""
        self.config = config
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.base_dir = Path(base_dir) if base_dir is not None else None
        self.runner = Runner(config, base_dir=self.base_dir)
        self.curriculum = StartCurriculum(config.train.curriculum, config.train.curriculum_share, self.runner.env)
        self.episode = 0
        self.history: Sequence[dict[str, Any]] = (
            [] if self.run_dir is None else RunHistory(self.run_dir / "metrics.jsonl")
        )
        self.metrics = None if self.run_dir is None else MetricsRecord(self.run_dir)
        env = self.runner.env
        self.recent = RecentMetrics(
            next(iter(env.possible_agents)),
            {c.name: c.entry.agents for c in self.runner.controllers},
            _scores_goals(env),
        )
        self._stop_requested = False
        self._stream = stream if stream is not None else sys.stderr
        self._progress_mode = progress_mode(config.train.progress if progress is None else progress, self._stream)
        self._lock: ckpt.RunLock | None = None
        self._owns_lock = False
        self._loggers = open_loggers(config.train.logger if loggers is None else loggers, self.run_dir, config)
        if self.run_dir is None:
            return
        self._take_lock(lock)
        if _resuming:
            return
        try:
            if any((self.run_dir / f).exists() for f in (*METRICS_FILES, CHECKPOINT_DIR)):
                raise ValueError(
                    f"run directory {self.run_dir} already holds a run; continue it with --resume {self.run_dir} "
                    "or choose another --out"
                )
            (self.run_dir / "config.yaml").write_text(dump_yaml(config))
            self.metrics.create()
        except BaseException:
            self.close()
            raise

    # -- the run directory's lock ---------------------------------------------------------------------
    def _take_lock(self, lock: ckpt.RunLock | None) -> None:
        assert self.run_dir is not None  # only called with a run directory
        if lock is None:
            self._lock, self._owns_lock = ckpt.RunLock(self.run_dir).acquire(), True
            return
        if not lock.held or lock.run_dir.resolve() != self.run_dir.resolve():
            raise ValueError(f"lock: expected a held RunLock of {self.run_dir}, got one of {lock.run_dir}")
        self._lock = lock

    def _ensure_lock(self) -> None:
        """Before writing: hold the lock again if :meth:`run` (or :meth:`close`) released it."""
        if self._lock is None or self._lock.held:
            return
        if not self._owns_lock:
            raise ValueError(f"the lock of {self.run_dir} given to this trainer was released by its owner")
        self._lock.acquire()

    def close(self) -> None:
        """Close the loggers and release the run directory's lock (if this trainer took it); a later write
        takes it again."""
        try:
            self._loggers.close()
        finally:
            if self._owns_lock and self._lock is not None:
                self._lock.release()

    # -- resume -------------------------------------------------------------------------------------
    @classmethod
    def resume(
        cls,
        run_dir: str | Path,
        *,
        episodes: int | None = None,
        progress: bool | None = None,
        stream: TextIO | None = None,
        lock: ckpt.RunLock | None = None,
        trust_config: bool = False,
        loggers: str | Sequence[str] | None = None,
    ) -> Trainer:
        """The trainer of ``run_dir`` at its newest checkpoint (or at the start if it has none).

        ``config.yaml`` is read with :func:`agents.config.load_run_dir_config`: a ``module:callable`` env
        id in it is refused unless ``trust_config`` (``--trust-config``) or this process trusts that id.

        Under the run's lock and before it changes anything, it checks that ``config.yaml`` is the config
        the checkpoint was written with (``train.episodes`` and the display keys aside: ``--episodes``
        changes the budget) and that every metrics file is at least as long as the checkpoint recorded;
        either failing is a ValueError naming the keys or the file. Then it removes the ``.NAME.tmp-PID``
        files of a write that was killed, cuts the metrics files back to the checkpoint, and with
        ``episodes`` writes the new budget into ``config.yaml`` (it may not be below the episodes done).
        ``loggers`` replaces the run's ``train.logger`` for this process (``config.yaml`` keeps its own).
        """
        run_dir = Path(run_dir)
        config_path = run_dir / "config.yaml"
        if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0):
            raise ValueError(f"--episodes {episodes!r}: expected a total episode budget, an integer >= 0")
        config = load_run_dir_config(run_dir, trust_config=trust_config)
        trainer = cls(config, run_dir, progress=progress, stream=stream, lock=lock, loggers=loggers, _resuming=True)
        try:
            newest = latest_checkpoint(run_dir)
            state = None if newest is None else trainer._checked_state(newest)
            done = 0 if state is None else int(state["episode"])
            if episodes is not None and episodes < done:
                raise ValueError(
                    f"--episodes {episodes}: the run in {run_dir} has already trained {done} episodes ({newest})"
                )
            for directory in (run_dir, run_dir / CHECKPOINT_DIR):
                ckpt.remove_stale_temporaries(directory)
            if state is None:
                trainer._truncate_metrics(dict.fromkeys(METRICS_FILES, 0), {})
            else:
                trainer._restore(state, newest)
            trainer._loggers.resumed(trainer.episode, trainer.metrics.csv_columns.get("evaluations.csv", ()))
            if episodes is not None and episodes != config.train.episodes:
                config.train.episodes = episodes  # the run directory says what the run now is
                ckpt.write_atomic(config_path, dump_yaml(config).encode())
        except BaseException:
            trainer.close()
            raise
        return trainer

    def load_checkpoint(self, path: str | Path) -> None:
        """Continue from trainer checkpoint ``path`` of this run directory (checked as :meth:`resume` says)."""
        self._restore(self._checked_state(path), path)

    def _checked_state(self, path: str | Path) -> dict[str, Any]:
        """The checkpoint's state, once it is known to fit this run directory; nothing is changed."""
        assert self.run_dir is not None  # resume always has a run directory
        state = ckpt.check_trainer_state(ckpt.load(path), path)
        if state.get("config") is not None:
            changed = _config_changes(self.config, state["config"], path)
            if changed:
                raise ValueError(
                    f"{self.run_dir / 'config.yaml'} is not the config checkpoint {path} was written with "
                    f"(they differ in {', '.join(changed)}); put the run's config back, or start a new run"
                )
        for name in METRICS_FILES:
            file = self.run_dir / name
            size, recorded = (file.stat().st_size if file.exists() else 0), int(state["metrics_bytes"].get(name, 0))
            if size < recorded:
                raise ValueError(
                    f"{file} holds {size} bytes, fewer than the {recorded} that checkpoint {path} recorded: rows "
                    "written before the checkpoint are gone, so the run cannot continue exactly; restore the "
                    "file, or start a new run"
                )
        return state

    def _restore(self, state: Mapping[str, Any], path: str | Path) -> None:
        saved_learners = state["learners"]
        for c in self.runner.controllers:
            if c.name not in saved_learners:
                raise ValueError(f"checkpoint {path} has no learner {c.name!r}; it has {sorted(saved_learners)}")
            load_into(c.learner, saved_learners[c.name], f"checkpoint {path}: learners.{c.name}")
        self.episode = int(state["episode"])
        self._truncate_metrics(state["metrics_bytes"], state["csv_columns"])

    def _truncate_metrics(self, sizes: Mapping[str, int], csv_columns: Mapping[str, Sequence[str]]) -> None:
        """Cut the metrics files back to a checkpoint (:meth:`MetricsRecord.truncate`), reload the display."""
        assert self.metrics is not None and self.run_dir is not None  # resume always has a run directory
        self.metrics.truncate(sizes, csv_columns)
        # One pass over the rows, keeping only the display window: memory flat in the run's length.
        self.recent.clear()
        count = 0
        for row in self.metrics.rows():
            count += 1
            self.recent.add(row)
        self.history = RunHistory(self.run_dir / "metrics.jsonl", count)

    # -- the loop -----------------------------------------------------------------------------------
    def run(self) -> TrainResult:
        """Train until ``train.episodes``; Ctrl-C stops after the current episode with a checkpoint.

        The run directory's lock is released at the end (taken again by a later write).
        """
        config = self.config
        total = config.train.episodes
        self._ensure_lock()
        progress = Progress(total, self._progress_mode, config.train.progress_interval, self._stream, self.episode)
        interrupted = False
        try:
            with self._catch_interrupt():
                while self.episode < total:
                    seed = episode_seed(config.seed, self.episode)
                    options = self.curriculum.options(seed)
                    result = self.runner.play(seed, learn=True, options=options)
                    self.episode += 1
                    row = episode_row(self.episode, seed, result)
                    if self.curriculum.draw is not None:  # which start it was, for counting real-start goals
                        row["start"] = "env" if options is None else self.curriculum.name
                    self._record(row)
                    if config.eval.every and self.episode % config.eval.every == 0:
                        self.evaluate_now()
                    last = self.episode == total
                    if self.run_dir is not None and (
                        last
                        or (config.checkpoint.every and self.episode % config.checkpoint.every == 0)
                        or self.episode in config.checkpoint.keep_at
                    ):
                        self.save_checkpoint()
                    progress.update(self.episode, self.recent.text)
                    if self._stop_requested and not last:
                        interrupted = True
                        if self.run_dir is not None:
                            path = self.save_checkpoint()
                            progress.message(
                                f"interrupted after episode {self.episode}; checkpoint {path}; "
                                f"continue with: marl train --resume {self.run_dir}"
                            )
                        break
            progress.close()
        finally:
            self.close()
        return TrainResult(self.run_dir, self.episode, interrupted, self.history)

    def evaluate_now(self) -> dict[str, Any]:
        """Run the configured evaluation now and record its row."""
        self._ensure_lock()
        ev = self.config.eval
        summary = evaluate_runner(self.runner, ev.episodes, ev.seed)
        row = {"kind": "eval", "episode": self.episode, **summary}
        self._record(row)
        return row

    def _record(self, row: dict[str, Any]) -> None:
        self.recent.add(row)
        if self.metrics is None:
            self.history.append(row)  # type: ignore[attr-defined]  # a list without a run directory
            return
        self.metrics.append(row)
        self.history._appended()  # type: ignore[attr-defined]  # a RunHistory with a run directory
        self._loggers.write(row)

    def save_checkpoint(self) -> Path:
        """Write ``checkpoints/ep_<episode>.ckpt`` atomically (and drop older ones unless ``keep: all``).

        The metrics files are flushed to disk first: the checkpoint records their sizes, and a resume
        after a crash must find at least that much of them.
        """
        assert self.run_dir is not None  # callers check
        self._ensure_lock()
        for name in METRICS_FILES:
            ckpt.fsync_file(self.run_dir / name)
        self._loggers.flush()  # so the events up to the checkpoint survive a crash, as the rows do
        state = {
            "kind": "marl-trainer",
            "episode": self.episode,
            "config": to_dict(self.config),
            "learners": {c.name: c.learner.state_dict() for c in self.runner.controllers},
            "metrics_bytes": self.metrics.sizes(),
            "csv_columns": self.metrics.csv_columns,
        }
        path = ckpt.save(checkpoint_path(self.run_dir, self.episode), state)
        if self.config.checkpoint.keep == "last":
            prune_checkpoints(path.parent, path, self.config.checkpoint.keep_at)
        return path

    @contextlib.contextmanager
    def _catch_interrupt(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum: int, frame: Any) -> None:
            if self._stop_requested:  # a second Ctrl-C: stop at once
                signal.signal(signal.SIGINT, previous)
                raise KeyboardInterrupt
            self._stop_requested = True
            print(
                "\nCtrl-C: stopping after this episode (press again to abort without a checkpoint)", file=self._stream
            )

        previous = signal.signal(signal.SIGINT, handler)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def episode_row(episode: int, seed: int, result: EpisodeResult) -> dict[str, Any]:
    """The metrics row of training episode ``episode`` (1-based count after it) played from ``seed``."""
    row: dict[str, Any] = {"kind": "episode", "episode": episode, "seed": seed, "steps": result.steps}
    row["time"] = result.time
    for agent, value in result.returns.items():
        row[f"return/{agent}"] = value
    for agent, value in result.discounted.items():
        row[f"discounted/{agent}"] = value
    if result.outcome is not None:
        row["outcome"] = result.outcome
    row.update(result.stats)
    return row


def _scores_goals(env: Any) -> bool:
    """Whether the env is the free kick (its outcomes count goals): the progress display shows a goal rate."""
    from marl_envs.free_kick import FreeKickEnv

    return isinstance(getattr(env, "unwrapped", env), FreeKickEnv)


def _config_changes(config: RunConfig, saved: Mapping[str, Any], path: str | Path) -> list[str]:
    """The keys in which ``config`` differs from a checkpoint's stored config, the budget and display aside."""
    try:
        # Through the same validation as config.yaml, so both have every default filled in the same way.
        other: Any = run_config_from_dict(saved, f"checkpoint {path}")
    except ConfigError:
        other = saved  # written by other code: compare what it holds
    return config_differences(config, other, ignore=("train.episodes", *DISPLAY_KEYS))
