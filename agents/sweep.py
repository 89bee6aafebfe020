"""Fan a list of independent jobs out over processes (``backend="local"``), one run directory each.

A job is a plain, picklable value (a dict of config overrides, paths and seeds) and ``fn`` a module-level
function that runs it and returns a JSON-able result; every job writes only under its own run directory,
so the jobs need nothing from each other and a finished one can be skipped on a rerun. The local backend
is a process pool over the machine's cores (``spawn`` start method: a clean interpreter per worker, no
inherited state) whose workers end with the sweep: on Linux the kernel kills a worker when its parent dies
(``prctl(PR_SET_PDEATHSIG)``), elsewhere a watchdog thread in the worker sees the parent go, and Ctrl-C
ends them from the parent; so a killed or interrupted sweep leaves no run being written behind it. The
``"ray"`` backend (:mod:`agents.ray_backend`) runs each job as a Ray task with one CPU, on a private
loopback-only Ray instance or on a cluster (``address`` / ``RAY_ADDRESS``); the jobs and the run
directories they write are the same, so callers only pass ``backend``.

The second half of the module is ``marl sweep``: :func:`run_sweep` trains one run config for every seed
and grid point, one run directory each, skipping finished runs and resuming interrupted ones (a run
directory trained with another config is refused, never reused; each run is the one training job of
:mod:`agents.experiments.jobs`, which the reproductions use too), and :func:`summarise_sweep` aggregates
their final metrics across seeds.
"""

from __future__ import annotations

import ctypes
import itertools
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, TypeVar

from agents.checkpoint import RunLockedError
from agents.experiments.jobs import check_jobs, train_job, train_run

Job = TypeVar("Job")
BACKENDS = ("local", "ray")


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_jobs(
    fn: Callable[[Job], Any],
    jobs: Sequence[Job],
    workers: int | None = None,
    backend: str = "local",
    on_done: Callable[[int, Job, Any, float], None] | None = None,
    address: str | None = None,
) -> list[Any]:
    """``[fn(job) for job in jobs]``, run in parallel; results in the jobs' order.

    Args:
        fn: a module-level function (it is pickled by reference).
        jobs: picklable job descriptions.
        workers: processes (default: every core); 1 runs the jobs in this process, in order.
        backend: ``"local"`` (a process pool on this machine) or ``"ray"`` (Ray tasks, one CPU each).
        on_done: called in this process as ``on_done(index, job, result, seconds)`` when a job finishes.
        address: the Ray cluster for ``backend="ray"`` (default ``RAY_ADDRESS``, else a private local Ray
            with ``workers`` CPUs).

    A job that raises stops the sweep: the remaining queued jobs are cancelled and the error is re-raised
    with the job named, as a RuntimeError; one that failed on bad input (ValueError, TypeError,
    FileNotFoundError: an env's refusal of its ``env.kwargs``) as a :class:`JobValueError` or
    :class:`JobTypeError`, also a ValueError or TypeError, so the CLI reports it in one line (a
    RunLockedError stays one). Ctrl-C (KeyboardInterrupt) cancels the queued jobs, ends
    the running ones and is re-raised. The workers trust the ``module:callable`` env ids this process
    trusts (:func:`agents.config.trusted_env_ids`): they serve the same command.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    workers = default_workers() if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if backend == "ray":
        from agents.ray_backend import run_jobs_on_ray

        return run_jobs_on_ray(fn, jobs, workers, on_done=on_done, address=address)
    results: list[Any] = [None] * len(jobs)
    if workers == 1 or len(jobs) <= 1:
        for index, job in enumerate(jobs):
            started = time.perf_counter()
            results[index] = fn(job)
            if on_done is not None:
                on_done(index, job, results[index], time.perf_counter() - started)
        return results
    from agents.config import trusted_env_ids

    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(jobs)),
        mp_context=context,
        initializer=_worker_start,
        initargs=(os.getpid(), sorted(trusted_env_ids())),
    )
    with pool:
        started: dict[Future, tuple[int, float]] = {}
        try:
            for index, job in enumerate(jobs):
                started[pool.submit(fn, job)] = (index, time.perf_counter())
            pending = set(started)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    index, t0 = started[future]
                    try:
                        results[index] = future.result()
                    except KeyboardInterrupt:  # a worker's run was stopped by Ctrl-C
                        raise
                    except RunLockedError as err:  # another process writes that run: say who, as one line
                        for other in pending:
                            other.cancel()
                        raise RunLockedError(f"job {index} ({_label(jobs[index])}): {err}") from err
                    except (ValueError, TypeError, FileNotFoundError) as err:  # bad input, not a bug: one line
                        for other in pending:
                            other.cancel()
                        raise job_error(index, jobs[index], err) from err
                    except BaseException as err:
                        for other in pending:
                            other.cancel()
                        raise RuntimeError(f"job {index} ({jobs[index]!r}) failed: {err}") from err
                    if on_done is not None:
                        on_done(index, jobs[index], results[index], time.perf_counter() - t0)
        except KeyboardInterrupt:
            _end_workers(pool, list(started))
            raise
    return results


def _label(job: Any) -> Any:
    return job.get("label", job) if isinstance(job, dict) else job


class JobValueError(ValueError, RuntimeError):
    """A job failed on bad input: a ValueError, so the CLI prints it as one line, and still the
    RuntimeError that :func:`run_jobs` raises for every failed job."""


class JobTypeError(TypeError, RuntimeError):
    """As :class:`JobValueError`, for a TypeError (a wrong type in the job's config or env kwargs)."""


def job_error(index: int, job: Any, err: BaseException) -> RuntimeError:
    """The error of a job that failed on bad input (ValueError, TypeError, FileNotFoundError), the job named."""
    message = f"job {index} ({_label(job)}) failed: {err}"
    return JobTypeError(message) if isinstance(err, TypeError) else JobValueError(message)


def _worker_start(parent: int, trusted: Sequence[str] = ()) -> None:
    """A pool worker's initializer: end this worker when the sweep that started it ends, and trust the
    ``module:callable`` env ids the sweep's process trusts.

    Without it, ``kill -9`` of a sweep leaves its workers training (and writing run directories) with
    nobody to collect their results, and a rerun of the sweep would find those runs locked.
    """
    from agents.config import trust_env_id

    for env_id in trusted:
        trust_env_id(env_id)
    # Ctrl-C is the parent's to handle (it ends the workers); a trainer running in the worker still
    # installs its own handler for the run, so a run stops cleanly after its episode if it gets one.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            pr_set_pdeathsig = 1  # <linux/prctl.h>
            libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            _watch_parent(parent)
    else:
        _watch_parent(parent)
    if os.getppid() != parent:  # the parent died before the line above took effect
        os._exit(1)


def _watch_parent(parent: int, interval: float = 0.5) -> None:
    """A daemon thread that ends this process once its parent is gone (re-parented: a new PPID)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _end_workers(pool: ProcessPoolExecutor, futures: Sequence[Future], grace: float = 5.0) -> None:
    """Cancel the queued jobs, give the running ones ``grace`` seconds, then end their workers.

    A Ctrl-C at a terminal reaches the workers too, and each one's trainer then stops after its episode
    with a checkpoint: the grace lets that finish. Whatever still runs after it is terminated; its run
    resumes from its last checkpoint, which a kill cannot damage.
    """
    pool.shutdown(wait=False, cancel_futures=True)
    running = [future for future in futures if not future.done()]
    if running:
        wait(running, timeout=grace)
    # ProcessPoolExecutor has no public way to stop a running job before Python 3.14 (terminate_workers).
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=10)


def print_progress(total: int, stream: Any = None) -> Callable[[int, Any, Any, float], None]:
    """An ``on_done`` callback printing ``[done/total] label, seconds since the start`` lines.

    The label is the job's ``"label"`` (a dict job, or the dict inside a ``(kind, dict)`` job), else its index.
    """
    stream = stream or sys.stderr
    count = {"done": 0}
    started = time.perf_counter()

    def report(index: int, job: Any, result: Any, seconds: float) -> None:
        count["done"] += 1
        described = job[-1] if isinstance(job, tuple) and job and isinstance(job[-1], dict) else job
        label = described.get("label", index) if isinstance(described, dict) else index
        elapsed = time.perf_counter() - started
        print(f"[{count['done']}/{total}] {label} done, {elapsed:.0f} s since the start", file=stream, flush=True)

    return report


# -- seed and grid sweeps of a training config (`marl sweep`) ------------------------------------------
MAX_SEEDS = 100_000  # seeds one sweep may list: each is a training run


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"0-9"``, ``"0,3,7"``, ``"5"`` or a mix (``"0-2,7"``), in order, without repeats.

    Linear in the number of seeds (a set remembers the ones seen); a text listing more than
    :data:`MAX_SEEDS` (repeats included) is refused before its seeds are enumerated, so ``0-100000000`` is an
    error at once, not a parse that never ends.
    """
    seeds: list[int] = []
    seen: set[int] = set()
    listed = 0
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                first, last = (int(v) for v in part.split("-", 1))
                if last < first:
                    raise ValueError
                values = range(first, last + 1)
            else:
                values = range(int(part), int(part) + 1)
        except ValueError:
            raise ValueError(f"--seeds: {part!r} is not a seed or a range like 0-9 (in {text!r})") from None
        if values.start < 0:
            raise ValueError(f"--seeds: seeds must be non-negative, got {text!r}")
        listed += len(values)  # repeats count too: the work below is bounded by what the text lists
        if listed > MAX_SEEDS:
            raise ValueError(f"--seeds: {text!r} lists more than {MAX_SEEDS} seeds; each seed is a training run")
        for value in values:
            if value not in seen:
                seen.add(value)
                seeds.append(value)
    return seeds


def parse_grid(items: Sequence[str]) -> list[tuple[str, list[str]]]:
    """``["key=v1,v2", ...]`` as ``[(key, [v1, v2]), ...]`` (values stay YAML text, as ``--set`` takes them)."""
    grid = []
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key.strip() or not values.strip():
            raise ValueError(f"--grid: expected key=value1,value2,..., got {item!r}")
        if key == "seed":
            raise ValueError("--grid: sweep seeds with --seeds, not --grid seed=...")
        grid.append((key.strip(), [v.strip() for v in values.split(",")]))
    return grid


def plan_sweep(
    config: str | None, seeds: Sequence[int], grid: Sequence[tuple[str, list[str]]], out: str | Path,
    overrides: Sequence[str] = (),
) -> list[dict[str, Any]]:  # fmt: skip
    """One job per grid point and seed: ``out/<key=value,...>/seed_<n>`` (``out/seed_<n>`` without a grid).

    The config is validated here, once per grid point, so a bad key fails before any run starts.
    """
    from agents.config import load_run_config

    out = Path(out)
    jobs = []
    for point in itertools.product(*[[(key, value) for value in values] for key, values in grid]):
        assignments = [f"{key}={value}" for key, value in point]
        load_run_config(config, overrides=[*overrides, *assignments])
        folder = out / ",".join(assignments) if assignments else out
        for seed in seeds:
            jobs.append(
                train_job(
                    (folder / f"seed_{seed}").resolve(),
                    config=None if config is None else str(Path(config).resolve()),
                    overrides=[*overrides, *assignments, f"seed={seed}"],
                    label="/".join([*assignments, f"seed {seed}"]),
                    point=",".join(assignments),
                    seed=seed,
                )
            )
    return jobs


def summarise_sweep(results: Sequence[dict[str, Any]], out: str | Path) -> dict[str, Any]:
    """Mean and std over seeds of every final metric per grid point; writes ``summary.json``, ``summary.md``
    and, with matplotlib, ``learning_curves.png`` into ``out``."""
    out = Path(out)
    points: dict[str, list[dict[str, Any]]] = {}
    for result in results:
        points.setdefault(result["point"], []).append(result)
    summary: dict[str, Any] = {"points": {}}
    for point, runs in points.items():
        keys = sorted({k for r in runs for k in r["final"]})
        stats = {}
        for key in keys:
            values = [r["final"][key] for r in runs if key in r["final"]]
            mean = sum(values) / len(values)
            stats[key] = {"mean": mean, "std": (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5}
        summary["points"][point or "(base config)"] = {
            "seeds": [r["seed"] for r in runs],
            "stats": stats,
            "per_seed": {str(r["seed"]): r["final"] for r in runs},
            "run_dirs": {str(r["seed"]): r["run_dir"] for r in runs},
        }
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.md").write_text(_summary_markdown(summary))
    _plot_sweep(summary, out / "learning_curves.png")
    return summary


def _headline_keys(stats: dict[str, Any]) -> list[str]:
    """The metrics a summary table shows first: evaluation returns and goal counts, then training returns."""
    keys = [k for k in stats if k.startswith("eval/discounted/") and k.endswith("/mean")]
    keys += [k for k in stats if k.startswith("eval/outcome/")]
    keys += [k for k in stats if k.startswith("train/discounted/")]
    return keys or sorted(stats)[:6]


def _summary_markdown(summary: dict[str, Any]) -> str:
    lines = []
    for point, data in summary["points"].items():
        keys = _headline_keys(data["stats"])
        lines += [f"### {point} (seeds {', '.join(map(str, data['seeds']))})", ""]
        lines += ["| metric | mean | std | " + " | ".join(f"seed {s}" for s in data["seeds"]) + " |"]
        lines += ["|---|---|---|" + "---|" * len(data["seeds"])]
        for key in keys:
            stat = data["stats"][key]
            per_seed = " | ".join(f"{data['per_seed'][str(s)].get(key, float('nan')):.4g}" for s in data["seeds"])
            lines.append(f"| {key} | {stat['mean']:.4g} | {stat['std']:.4g} | {per_seed} |")
        lines.append("")
    return "\n".join(lines)


def _plot_sweep(summary: dict[str, Any], path: Path, window: int = 100) -> None:
    """Training curves (moving mean of each run's first agent's discounted return), mean ± std per point."""
    from agents.plots import _pyplot, iter_metrics, moving_average

    try:
        plt = _pyplot()
    except ValueError:  # no matplotlib ([plot] extra): the tables are written regardless
        return
    import numpy as np

    fig, ax = plt.subplots(figsize=(7, 4))
    for point, data in summary["points"].items():
        curves, key = [], None
        for run_dir in data["run_dirs"].values():
            values = []  # only the curve's column, not the rows
            for row in iter_metrics(run_dir):
                if row["kind"] != "episode":
                    continue
                if key is None:
                    key = next((k for k in row if k.startswith("discounted/")), None)
                    if key is None:
                        break
                values.append(row[key])
            if key is not None and values:
                curves.append(moving_average(values, window))
        if not curves:
            continue
        length = min(len(c) for c in curves)
        stack = np.stack([c[:length] for c in curves])
        mean, std = stack.mean(axis=0), stack.std(axis=0)
        x = np.arange(1, length + 1)
        ax.plot(x, mean, label=f"{point} ({key})")
        ax.fill_between(x, mean - std, mean + std, alpha=0.2)
    ax.set_xlabel("training episode")
    ax.set_ylabel(f"discounted return, moving mean of {window}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_sweep(
    config: str | None, seeds: Sequence[int], grid: Sequence[tuple[str, list[str]]], out: str | Path,
    backend: str = "local", address: str | None = None, workers: int | None = None,
    overrides: Sequence[str] = (), stream: Any = None,
) -> dict[str, Any]:  # fmt: skip
    """Plan, run (skipping finished runs, resuming interrupted ones) and summarise a sweep.

    Every run is one :func:`agents.experiments.jobs.train_run` job. Every existing run directory is
    checked against its planned config before any run starts (:func:`agents.experiments.jobs.check_jobs`),
    so a sweep rerun with a changed config fails at once, naming the keys.
    """
    jobs = plan_sweep(config, seeds, grid, out, overrides)
    check_jobs(jobs)
    stream = stream or sys.stderr
    done = {"count": 0}

    def report(index: int, job: dict[str, Any], result: dict[str, Any], seconds: float) -> None:
        done["count"] += 1
        print(f"[{done['count']}/{len(jobs)}] {job['label']}: {result['status']} in {seconds:.0f} s", file=stream,
              flush=True)  # fmt: skip

    results = run_jobs(train_run, jobs, workers=workers, backend=backend, address=address, on_done=report)
    return summarise_sweep(results, out)
