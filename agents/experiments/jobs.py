"""The one training job of sweeps and reproductions: train a run, resume it, or skip it if it finished.

A job is a plain dict (picklable, so it travels to a pool worker or a Ray task), best built with
:func:`train_job`:

- ``run_dir``: the run directory it writes, and nothing else;
- ``config``: the run config, a YAML path, a raw config mapping (what :func:`agents.config.to_dict`
  gives) or None for the embedded default;
- ``overrides``: ``--set`` items applied to it;
- ``episodes``: the episode budget (``train.episodes``), applied after the overrides; None keeps the
  config's;
- ``log``: a file the run's progress lines are appended to, or None for no progress output;
- ``label`` and any other keys (a sweep's ``point`` and ``seed``, a reproduction's ``variant``): carried
  into the result untouched, for the caller's bookkeeping.

:func:`train_run` runs one. It holds the run directory's :class:`~agents.checkpoint.RunLock` for the whole
job, so its look at the directory and its writes are one step and a second writer is refused rather than
interleaved; :func:`run_state` decides between a new run, a resumed one and a skipped one, and refuses a
directory trained with another config. ``marl sweep`` (:func:`agents.sweep.run_sweep`) and both
reproductions (:mod:`agents.experiments.grawolf`, :mod:`agents.experiments.ddpg`) run their training
through it.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

# The job's own keys; every other key of a job dict is the caller's and comes back in the result.
JOB_KEYS = ("run_dir", "config", "overrides", "episodes", "log")
# What train_run says it did, in its result's "status".
TRAINED, RESUMED, SKIPPED = "trained", "resumed", "skipped (finished)"


def train_job(
    run_dir: str | Path,
    config: str | Path | Mapping[str, Any] | None = None,
    overrides: Sequence[str] = (),
    episodes: int | None = None,
    log: str | Path | None = None,
    label: str | None = None,
    **extra: Any,
) -> dict[str, Any]:
    """A job for :func:`train_run`, of plain values; the arguments are described in the module's docstring.

    Raises TypeError or ValueError for a value of the wrong kind, naming it (the run config itself is
    validated when the job runs, or earlier by :func:`check_jobs`).
    """
    if isinstance(config, Path):
        config = str(config)
    elif config is not None and not isinstance(config, str | Mapping):
        raise TypeError(f"config: expected a YAML path, a config mapping or None, got {config!r}")
    if isinstance(overrides, str) or not all(isinstance(item, str) for item in overrides):
        raise TypeError(f"overrides: expected a sequence of 'key=value' strings, got {overrides!r}")
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0):
        raise ValueError(f"episodes: expected an integer >= 0 or None, got {episodes!r}")
    clash = sorted(set(extra) & set(JOB_KEYS))
    if clash:
        raise ValueError(f"extra keys {clash} are the job's own keys {list(JOB_KEYS)}")
    return {
        "label": str(run_dir) if label is None else label,
        **extra,
        "run_dir": str(run_dir),
        "config": dict(config) if isinstance(config, Mapping) else config,
        "overrides": list(overrides),
        "episodes": episodes,
        "log": None if log is None else str(log),
    }


def planned_config(job: Mapping[str, Any]) -> Any:
    """The validated :class:`~agents.config.RunConfig` a job trains: its config, overrides and budget."""
    from agents.config import load_run_config

    overrides = list(job.get("overrides", ()))
    if job.get("episodes") is not None:
        overrides.append(f"train.episodes={job['episodes']}")  # the budget wins over every override
    config = job.get("config")
    if isinstance(config, Mapping):
        return load_run_config(overrides=overrides, data=config)
    return load_run_config(config, overrides=overrides)


def run_state(run_dir: str | Path, config: Any) -> str:
    """What a job does with ``run_dir`` for the planned run ``config``: ``"new"``, ``"finished"`` or ``"resume"``.

    A run directory is reused only for the config it was trained with: if its ``config.yaml`` differs in
    any key but the display ones, or it has trained past ``train.episodes``, this is a ValueError naming
    the keys. A run of the same config with a smaller budget than planned resumes up to the planned one
    (the resumed run ends exactly as a fresh one would); a finished run is skipped.
    """
    from agents.config import recorded_differences
    from agents.run_dir import latest_checkpoint

    run_dir = Path(run_dir)
    recorded = recorded_differences(run_dir, config)
    if recorded is None:
        return "new"
    existing, changed = recorded
    if changed:
        raise ValueError(
            f"{run_dir} holds a run of another config (it differs in {', '.join(changed)}); a sweep never reuses "
            "it: choose another --out, or remove that run directory"
        )
    newest = latest_checkpoint(run_dir)
    done = int(newest.stem.split("_")[1]) if newest is not None else 0
    planned = config.train.episodes
    if done > planned:
        raise ValueError(
            f"{run_dir} has trained {done} episodes, more than the planned train.episodes={planned}; choose "
            "another --out, or remove that run directory"
        )
    if done == planned and existing.train.episodes == planned:
        return "finished"
    return "resume"


def check_jobs(jobs: Iterable[Mapping[str, Any]]) -> None:
    """Validate every job's run config and check its run directory (:func:`run_state`) in this process.

    Called before any job starts, so that a bad key or a run directory of another config fails at once,
    naming the key, instead of after the jobs before it have trained.
    """
    for job in jobs:
        run_state(job["run_dir"], planned_config(job))


def run_is_finished(run_dir: str | Path) -> bool:
    """True when the run directory holds the checkpoint of its last training episode."""
    from agents.config import read_yaml, run_config_from_dict
    from agents.run_dir import latest_checkpoint

    run_dir = Path(run_dir)
    path = run_dir / "config.yaml"
    newest = latest_checkpoint(run_dir)
    if newest is None or not path.exists():
        return False
    return int(newest.stem.split("_")[1]) >= run_config_from_dict(read_yaml(path), str(path)).train.episodes


def train_run(job: Mapping[str, Any]) -> dict[str, Any]:
    """Run one job (see the module's docstring): train a new run, resume one, or skip a finished one.

    Returns the job's extra keys (``label``, ...) with ``run_dir``; ``status`` (``"trained"``,
    ``"resumed"`` or ``"skipped (finished)"``); ``episodes`` (the run's episodes now) and ``new`` (those
    trained by this job); ``final`` (:func:`final_metrics`); ``wall`` and ``cpu``, this job's seconds of
    wall time and of this process's CPU time (a shared machine's load shows in the first, not the
    second). A run that Ctrl-C stopped raises KeyboardInterrupt: the caller stops too instead of going
    on to the next run.
    """
    from agents.checkpoint import RunLock
    from agents.trainer import Trainer

    started, cpu_started = time.perf_counter(), time.process_time()
    run_dir = Path(job["run_dir"])
    config = planned_config(job)
    log_path = job.get("log")
    log = None
    if log_path is not None:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        log = open(log_path, "a")  # noqa: SIM115 - closed in the finally below, after the run
    progress: str | bool = "lines" if log is not None else False
    try:
        with RunLock(run_dir) as lock:
            state = run_state(run_dir, config)
            if state == "finished":
                status, episodes, new = SKIPPED, config.train.episodes, 0
            else:
                if state == "resume":
                    # run_state found config.yaml to be this job's config, which the caller named: trusted.
                    trainer = Trainer.resume(
                        run_dir, episodes=config.train.episodes, progress=progress, stream=log, lock=lock,
                        trust_config=True,
                    )  # fmt: skip
                    status = RESUMED
                else:
                    trainer = Trainer(config, run_dir, progress=progress, stream=log, lock=lock)
                    status = TRAINED
                before = trainer.episode
                result = trainer.run()
                if result.interrupted:
                    raise KeyboardInterrupt
                episodes, new = result.episodes, result.episodes - before
            final = final_metrics(run_dir)
    finally:
        if log is not None:
            log.close()
    return {
        **{key: value for key, value in job.items() if key not in JOB_KEYS},
        "run_dir": str(run_dir),
        "status": status,
        "episodes": episodes,
        "new": new,
        "final": final,
        "wall": time.perf_counter() - started,
        "cpu": time.process_time() - cpu_started,
    }


def final_metrics(run_dir: str | Path, window: int = 100) -> dict[str, float]:
    """A run's headline numbers: its last evaluation (``eval/...``) and the mean of its last ``window``
    training episodes (``train/...``), numeric metrics only."""
    from agents.plots import iter_metrics

    episodes: deque[dict[str, Any]] = deque(maxlen=window)  # one pass, the last window rows kept
    last_eval = None
    for row in iter_metrics(run_dir):
        if row["kind"] == "episode":
            episodes.append(row)
        elif row["kind"] == "eval":
            last_eval = row
    final: dict[str, float] = {}
    if last_eval is not None:
        final.update({f"eval/{k}": float(v) for k, v in last_eval.items() if _is_number(v) and k != "episode"})
    keys = {k for r in episodes for k, v in r.items() if _is_number(v) and k not in ("episode", "seed")}
    for key in sorted(keys):
        values = [float(r[key]) for r in episodes if key in r]
        final[f"train/{key}"] = sum(values) / len(values)
    return final


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


__all__ = ["check_jobs", "final_metrics", "planned_config", "run_is_finished", "run_state", "train_job", "train_run"]
