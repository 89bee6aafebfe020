"""The ``ray`` backend of :func:`agents.sweep.run_jobs`: each job one Ray task with one CPU.

Ray is optional: this module imports it only inside :func:`run_jobs_on_ray`, and nothing else in the
package imports this module unless ``backend="ray"`` is asked for. The tasks run the same job function as
the local backend and write the same run directories, so a sweep's results do not depend on where it ran.

Where it runs:

* ``address`` (or the ``RAY_ADDRESS`` environment variable) names a running cluster, e.g.
  ``ray://head:10001`` or ``auto``; the run directories must then be on storage every node sees (the
  usual shared filesystem of a cluster), since each task writes its run directory where it runs;
* without either, a private single-machine Ray instance is started for the sweep and shut down after
  it, with as many CPUs as the local backend would use and without the dashboard (``dashboard=True``
  starts it, bound to 127.0.0.1).

Security of the private instance: no dashboard, and Ray's token authentication (on by default since
Ray 2.5x) refuses clients without the session's token. Ray itself offers no way to keep its internal
gRPC ports on the loopback interface: it resolves 127.0.0.1 to the machine's address and listens on
all interfaces. On a machine reachable from an untrusted network, firewall those ports or run the sweep
with the default local backend, which opens no port at all.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

INSTALL_HINT = "the ray backend needs Ray: pip install 'marl-envs[ray]' (or: pip install ray)"


def run_jobs_on_ray(
    fn: Callable[[Any], Any],
    jobs: Sequence[Any],
    workers: int,
    on_done: Callable[[int, Any, Any, float], None] | None = None,
    address: str | None = None,
    dashboard: bool = False,
) -> list[Any]:
    """``[fn(job) for job in jobs]`` as Ray tasks (``num_cpus=1`` each); results in the jobs' order."""
    try:
        import ray
    except ImportError as err:
        raise RuntimeError(INSTALL_HINT) from err
    from agents.config import trusted_env_ids
    from agents.sweep import job_error

    address = address or os.environ.get("RAY_ADDRESS") or None
    started_here = False
    if not ray.is_initialized():
        if address:
            try:
                ray.init(address=address, log_to_driver=False)
            except (ConnectionError, RuntimeError, ValueError, TimeoutError) as err:
                # Ray reports a missing cluster as a ConnectionError with several lines of advice.
                first = next((line.strip() for line in str(err).splitlines() if line.strip()), type(err).__name__)
                raise ValueError(
                    f"--address {address}: no Ray cluster could be reached ({first}); start one with "
                    "`ray start --head`, or leave --address out for a private local Ray"
                ) from err
        else:
            # A private head for this sweep: no dashboard unless asked, and then on loopback only.
            ray.init(num_cpus=workers, include_dashboard=dashboard, dashboard_host="127.0.0.1", log_to_driver=False)
        started_here = True
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_timed).options(name=getattr(fn, "__name__", "job"))
        trusted = sorted(trusted_env_ids())  # the tasks serve this command: they trust what it trusts
        refs = {task.remote(fn, job, trusted): index for index, job in enumerate(jobs)}
        results: list[Any] = [None] * len(jobs)
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                index = refs[ref]
                try:
                    result, seconds = ray.get(ref)
                except Exception as err:
                    for other in pending:
                        ray.cancel(other, force=True)
                    # A task's error comes back as a RayTaskError that is also an instance of the original
                    # class: bad input stays a one-line ValueError / TypeError, anything else a RuntimeError.
                    if isinstance(err, ValueError | TypeError | FileNotFoundError):
                        cause = getattr(err, "cause", None) or err
                        raise job_error(index, jobs[index], cause) from err
                    raise RuntimeError(f"job {index} ({jobs[index]!r}) failed on Ray: {err}") from err
                results[index] = result
                if on_done is not None:
                    on_done(index, jobs[index], result, seconds)
        return results
    finally:
        if started_here:
            ray.shutdown()


def _timed(fn: Callable[[Any], Any], job: Any, trusted: Sequence[str] = ()) -> tuple[Any, float]:
    import time

    from agents.config import trust_env_id

    for env_id in trusted:
        trust_env_id(env_id)
    started = time.perf_counter()
    result = fn(job)
    return result, time.perf_counter() - started
