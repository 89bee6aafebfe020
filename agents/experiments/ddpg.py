"""``marl reproduce ddpg``: the free-kick paper's IL and JAL experiment, on a budget set in a config.

For each approach (``il``, ``jal``) and each seed, one training run of the approach's config
(``configs/free_kick/ddpg_il.yaml``, ``ddpg_jal.yaml``) with the run seed set to that seed, the budget
set to ``episodes`` and the paper's validation in the trainer's eval schedule (every 200 episodes, 50
seeded episodes, exploration off). Runs go to ``OUT/<approach>/seed_<k>/`` as ordinary run directories;
a run that is already there is resumed from its newest checkpoint (so a larger budget extends it), and a
finished one is left alone. Then :func:`summarise` writes into ``OUT``:

- ``results.json``: every run's validation history and verdict (success, convergence episode, final and
  best goal rate), and per approach the success count, mean convergence episode and final goal rates;
- ``table.md``: the success-rate table beside the paper's numbers;
- ``goal_rate.png``: validation goal rate against training episodes (mean and spread over seeds, and
  every seed thinly);
- ``training_return.png``: training return per episode (smoothed; mean and spread over seeds);
- ``trajectory_il.png``, ``trajectory_jal.png``: one validation episode of the best run of each approach,
  like the paper's figures 3b and 4b.

The paper's budget is 400 000 episodes a run, 10 runs each (``--full``): 25-28 core-hours at the
measured 80-90 training episodes per core-second, a job for a cluster. The default config
(``configs/free_kick/reproduce_ddpg.yaml``: 10 seeds x 50 000 episodes, 2 runs at a time) is sized for
about 2 hours on this 2-core machine; ``docs/results/ddpg.md`` shows what such budgets give.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import ConfigError, load_run_config, param
from agents.experiments.free_kick_validation import (
    VALIDATION_EPISODES,
    RunValidation,
    Validation,
    checkpoint_episode,
    judge_run,
    read_history,
    validate_run,
    validations_from_history,
)
from agents.experiments.jobs import check_jobs, train_job, train_run
from agents.experiments.protocol import add_common_arguments, check_ranges, default_config_path, load_experiment_config
from agents.runner import Runner
from agents.sweep import run_jobs

APPROACHES = ("il", "jal")
DEFAULT_CONFIG = Path("configs/free_kick/reproduce_ddpg.yaml")

# What the paper reports (Section 2.2), for the table and the docs.
PAPER = {
    "il": {"runs": 10, "successes": 2, "convergence": "about 200K", "finals": "8 runs: zero goals at every validation"},
    "jal": {"runs": 10, "successes": 6, "convergence": "about 300K", "finals": "two ended at 0.52 and 0.78, two at 0"},
}


@dataclass
class ReproduceConfig:
    """What ``marl reproduce ddpg`` runs. Paths are relative to the directory the command runs in."""

    il_config: str = "configs/free_kick/ddpg_il.yaml"  # the IL run config
    jal_config: str = "configs/free_kick/ddpg_jal.yaml"  # the JAL run config
    approaches: list[str] = field(default_factory=lambda: ["il", "jal"])  # which of il, jal to run
    seeds: list[int] = field(default_factory=lambda: list(range(10)))  # a run per seed and approach (paper: 10)
    episodes: int = param(50_000, low=1)  # training episodes per run (the paper: 400 000)
    jobs: int = param(1, low=1)  # runs in parallel, one process (and one torch thread) each
    checkpoint_every: int = param(5000, low=0)  # a run resumes from its newest checkpoint
    return_window: int = param(200, low=1)  # episodes averaged per point of the training-return curve
    run_overrides: list[str] = field(default_factory=list)  # --set overrides for every run config

    def validated(self, source: str = "<config>") -> ReproduceConfig:
        """This config checked: a ConfigError (a ValueError) naming the key and the value otherwise."""
        check_ranges(self, source)
        unknown = [a for a in self.approaches if a not in APPROACHES]
        if unknown or not self.approaches:
            raise ConfigError(
                f"{source}: approaches: expected a non-empty list of {list(APPROACHES)}, got {self.approaches}"
            )
        if not self.seeds or len(set(self.seeds)) != len(self.seeds) or min(self.seeds) < 0:
            raise ConfigError(f"{source}: seeds: expected distinct non-negative integers, got {self.seeds}")
        return self


def load_config(
    path: str | Path | None = None, overrides: Sequence[str] = (), values: dict[str, Any] | None = None
) -> ReproduceConfig:
    """The reproduce config from YAML (None: the defaults), ``--set`` items and flag ``values``
    (:func:`agents.experiments.protocol.load_experiment_config`), validated."""
    return load_experiment_config(ReproduceConfig, path, overrides, values, run_key="run_overrides")


def run_dir_of(out: Path, approach: str, seed: int) -> Path:
    return out / approach / f"seed_{seed}"


def _config_path(config: ReproduceConfig, approach: str) -> str:
    return config.il_config if approach == "il" else config.jal_config


def run_all(
    config: ReproduceConfig,
    out: str | Path,
    stream: Any = None,
    backend: str = "local",
    address: str | None = None,
) -> list[dict[str, Any]]:
    """Train (or resume) every run of ``config`` into ``out``, ``config.jobs`` at a time; a record per run."""
    out, stream = Path(out), stream or sys.stdout
    for approach in config.approaches:
        config_path = _config_path(config, approach)
        if not Path(config_path).exists():
            raise FileNotFoundError(f"{approach} config {config_path} not found (run from the repository root)")
    jobs = []
    # Seed by seed, both approaches each: a reproduction stopped early still compares like with like.
    for seed in config.seeds:
        for approach in config.approaches:
            run_dir = run_dir_of(out, approach, seed)
            overrides = [
                *config.run_overrides,
                f"seed={seed}",
                f"checkpoint.every={config.checkpoint_every}",
                f"name=ddpg_{approach}_seed_{seed}",
            ]
            # Each run's progress lines go to <run_dir>.log beside it, not into this command's output.
            jobs.append(
                train_job(
                    run_dir, config=_config_path(config, approach), overrides=overrides, episodes=config.episodes,
                    log=run_dir.parent / f"{run_dir.name}.log", label=f"{approach}/seed_{seed}",
                )
            )  # fmt: skip
    check_jobs(jobs)  # fail early, in this process, on a bad config or a run directory of another config
    print(f"reproduce ddpg: {len(jobs)} runs of {config.episodes} episodes, {config.jobs} at a time", file=stream)

    def report(index: int, job: dict[str, Any], record: dict[str, Any], seconds: float) -> None:
        rate = record["new"] / record["wall"] if record["new"] else 0.0
        print(
            f"  [{index + 1}/{len(jobs)}] {job['label']}: {record['episodes']} episodes ({record['new']} new in "
            f"{record['wall']:.0f} s, {rate:.1f} episodes/s; {record['cpu']:.0f} s of CPU)",
            file=stream,
            flush=True,
        )

    return run_jobs(train_run, jobs, workers=config.jobs, on_done=report, backend=backend, address=address)


def run(
    config: ReproduceConfig,
    out: str | Path,
    stream: Any = None,
    backend: str = "local",
    address: str | None = None,
    plots: bool = True,
) -> dict[str, Any]:
    """Run (or finish) every run of ``config`` under ``out``, then :func:`summarise`; returns the results."""
    config = config.validated()
    run_all(config, out, stream, backend=backend, address=address)
    return summarise(config, out, plots=plots)


# -- the summary ------------------------------------------------------------------------------------
@dataclass
class ApproachSummary:
    runs: int
    successes: int
    convergence_episodes: list[int]
    mean_convergence_episode: float | None
    final_goal_rates: list[float]
    best_goal_rates: list[float]
    first_goal_episodes: list[int | None]
    episodes: list[int]
    final_team_returns: list[float]  # each final policy's mean team return over 50 validation episodes
    final_outcomes: dict[str, int]  # their outcomes, summed over the runs


def _total_outcomes(validations: Iterable[Validation]) -> dict[str, int]:
    total: dict[str, int] = {}
    for validation in validations:
        for outcome, count in validation.outcomes.items():
            total[outcome] = total.get(outcome, 0) + count
    return dict(sorted(total.items()))


def _train_returns(rows: list[dict[str, Any]], approach: str) -> tuple[np.ndarray, np.ndarray]:
    """Training episodes and the return of each: JAL's team return, IL's mean of the attackers' own."""
    episodes = [row for row in rows if row["kind"] == "episode"]
    numbers = np.array([row["episode"] for row in episodes], dtype=np.int64)
    keys = [k for k in (episodes[0] if episodes else {}) if k.startswith("return/")]
    if approach == "jal":
        keys = keys[:1]  # every attacker's reward is the team reward
    values = np.array([np.mean([row[k] for k in keys]) for row in episodes], dtype=np.float64)
    return numbers, values


def summarise(config: ReproduceConfig, out: str | Path, plots: bool = True) -> dict[str, Any]:
    """Read every run under ``out``; write results.json, table.md and (``plots``) the figures."""
    out = Path(out)
    results: dict[str, Any] = {"config": asdict(config), "approaches": {}, "runs": {}}
    histories: dict[str, dict[int, list[Validation]]] = {}
    returns: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]] = {}
    verdicts: dict[str, dict[int, RunValidation]] = {}
    team_returns: dict[str, dict[int, Validation]] = {}
    for approach in config.approaches:
        histories[approach], returns[approach], verdicts[approach], team_returns[approach] = {}, {}, {}, {}
        for seed in config.seeds:
            run_dir = run_dir_of(out, approach, seed)
            if not (run_dir / "metrics.jsonl").exists():
                continue
            rows = read_history(run_dir)
            kind = "team" if approach == "jal" else "agent_mean"
            validations = validations_from_history(rows, return_kind=kind)
            verdict = judge_run(validations)
            histories[approach][seed], verdicts[approach][seed] = validations, verdict
            returns[approach][seed] = _train_returns(rows, approach)
            # The final policy once more on the team reward: IL and JAL compared on the same return.
            final, _ = validate_run(run_dir, episodes=VALIDATION_EPISODES)
            team_returns[approach][seed] = final
            results["runs"][f"{approach}/seed_{seed}"] = {
                **verdict.as_dict(),
                "final_team_validation": asdict(final),
                "goal_rates": [[v.episode, v.goal_rate] for v in validations],
                "validation_returns": [[v.episode, v.mean_return] for v in validations],
            }
        found = verdicts[approach]
        if not found:
            continue
        converged = [v.convergence_episode for v in found.values() if v.convergence_episode is not None]
        summary = ApproachSummary(
            runs=len(found),
            successes=sum(v.success for v in found.values()),
            convergence_episodes=converged,
            mean_convergence_episode=float(np.mean(converged)) if converged else None,
            final_goal_rates=[v.final_goal_rate for v in found.values()],
            best_goal_rates=[v.best_goal_rate for v in found.values()],
            first_goal_episodes=[v.first_goal_episode for v in found.values()],
            # The table's "runs x episodes" label: each run's own budget from its config.yaml, not its last
            # validation's episode (a 300-episode run validated every 200 last validated at 200).
            episodes=[
                load_run_config(run_dir_of(out, approach, seed) / "config.yaml").train.episodes for seed in found
            ],
            final_team_returns=[team_returns[approach][seed].mean_return for seed in found],
            final_outcomes=_total_outcomes(team_returns[approach][seed] for seed in found),
        )
        results["approaches"][approach] = asdict(summary)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    (out / "table.md").write_text(format_table(results))
    if plots:
        _plot_goal_rates(histories, out / "goal_rate.png")
        _plot_returns(returns, config.return_window, out / "training_return.png")
        for approach in config.approaches:
            best = best_run(verdicts.get(approach, {}), team_returns.get(approach))
            if best is not None:
                path = plot_best_trajectory(run_dir_of(out, approach, best), out / f"trajectory_{approach}.png")
                results["approaches"][approach]["trajectory"] = {"seed": best, "plot": str(path)}
        (out / "results.json").write_text(json.dumps(results, indent=1))
    return results


def best_run(verdicts: dict[int, RunValidation], team: dict[int, Validation] | None = None) -> int | None:
    """The seed of the best run: converged (earliest first), then the highest final and best goal rate,
    then (when no run scores) the highest final team return in ``team``, the policy that came closest."""
    if not verdicts:
        return None

    def key(seed: int) -> tuple:
        v = verdicts[seed]
        closest = team[seed].mean_return if team and seed in team else v.final_return
        converged = -(v.convergence_episode if v.convergence_episode is not None else math.inf)
        return (v.success, v.final_goal_rate, v.best_goal_rate, converged, closest, -seed)

    return max(verdicts, key=key)


def format_table(results: dict[str, Any]) -> str:
    """The success-rate table (Markdown), measured beside the paper."""
    lines = [
        "| approach | runs x episodes | perfect validation (goal rate 1.0) | mean convergence episode "
        "| final goal rates | final policies' team return (50 episodes) | their outcomes | paper (10 x 400 000) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for approach, s in results["approaches"].items():
        paper = PAPER[approach]
        conv = f"{s['mean_convergence_episode']:.0f}" if s["mean_convergence_episode"] is not None else "-"
        finals = ", ".join(f"{x:.2f}" for x in s["final_goal_rates"])
        team = np.array(s["final_team_returns"])
        outcomes = ", ".join(f"{k} {v}" for k, v in s["final_outcomes"].items())
        episodes = "/".join(map(str, sorted(set(s["episodes"]))))
        lines.append(
            f"| {approach.upper()} | {s['runs']} x {episodes} | {s['successes']}/{s['runs']} | {conv} | {finals} "
            f"| {team.mean():.2f} ± {team.std():.2f} | {outcomes} | {paper['successes']}/{paper['runs']} perfect, "
            f"converged after {paper['convergence']} episodes; {paper['finals']} |"
        )
    return "\n".join(lines) + "\n"


def _plt():
    from agents.plots import _pyplot  # matplotlib headless, with the install hint when it is missing

    return _pyplot()


COLOURS = {"il": "tab:blue", "jal": "tab:red"}


def _plot_goal_rates(histories: dict[str, dict[int, list[Validation]]], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for approach, runs in histories.items():
        if not runs:
            continue
        length = min(len(v) for v in runs.values())
        episodes = np.array([v.episode for v in next(iter(runs.values()))[:length]])
        rates = np.array([[v.goal_rate for v in run[:length]] for run in runs.values()])
        for row in rates:
            ax.plot(episodes, row, color=COLOURS[approach], alpha=0.2, linewidth=0.7)
        mean, std = rates.mean(axis=0), rates.std(axis=0)
        ax.plot(episodes, mean, color=COLOURS[approach], label=f"{approach.upper()} mean of {len(runs)} seeds")
        ax.fill_between(
            episodes, np.clip(mean - std, 0, 1), np.clip(mean + std, 0, 1), color=COLOURS[approach], alpha=0.15
        )
    ax.set_xlabel("training episodes")
    ax.set_ylabel("validation goal rate (50 episodes, no exploration)")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_returns(returns: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]], window: int, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(returns), figsize=(6 * len(returns), 4), squeeze=False)
    labels = {"il": "mean attacker return (individual reward, eq. 9)", "jal": "team return (eq. 16)"}
    for ax, (approach, runs) in zip(axes[0], returns.items(), strict=True):
        if not runs:
            continue
        length = min(len(values) for _, values in runs.values()) // window * window
        if length == 0:
            continue
        curves = np.array([values[:length].reshape(-1, window).mean(axis=1) for _, values in runs.values()])
        x = (np.arange(curves.shape[1]) + 1) * window
        for row in curves:
            ax.plot(x, row, color=COLOURS[approach], alpha=0.2, linewidth=0.7)
        mean, std = curves.mean(axis=0), curves.std(axis=0)
        ax.plot(x, mean, color=COLOURS[approach], label=f"mean of {len(runs)} seeds")
        ax.fill_between(x, mean - std, mean + std, color=COLOURS[approach], alpha=0.15)
        ax.set_title(f"{approach.upper()}: training return per episode ({window}-episode means)")
        ax.set_xlabel("training episodes")
        ax.set_ylabel(labels[approach])
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_best_trajectory(run_dir: Path, path: Path, seed: int | None = None) -> Path:
    """The first validation episode (seed ``eval.seed``) of the run's newest checkpoint, drawn to ``path``.

    Drawn with the env's own trajectory plot (:func:`marl_envs.free_kick.plot.plot_episode`): paths of
    the four robots and the ball, a chevron per time step, triangles at kicks, circles where the ball
    rested, as in the paper's figures 3b and 4b.
    """
    from agents.evaluation import policy_config
    from marl_envs.free_kick.plot import plot_episode

    config, checkpoint = policy_config(run_dir)  # every learner frozen at the newest checkpoint
    config.env.kwargs = {**config.env.kwargs, "trace_hz": 10}  # smoother paths; the play is the same
    runner = Runner(config)
    episode_seed = config.eval.seed if seed is None else seed
    result = runner.play(episode_seed, learn=False, explore=False)
    title = (
        f"{config.name}: after {checkpoint_episode(checkpoint)} episodes, validation seed {episode_seed}\n"
        f"{result.outcome} after {result.time:.1f} s"
    )
    figure = plot_episode(runner.env, path, title=title)
    _plt().close(figure)
    runner.env.close()
    return path


# -- command line -----------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(
        parser,
        out="runs/reproduce_ddpg",
        config_help=f"the reproduce config (default: {DEFAULT_CONFIG} if present, else the built-in)",
        config_aliases=("--config",),
    )
    parser.add_argument("--workers", type=int, default=None, help="runs in parallel (key jobs; default: the config's)")
    parser.add_argument(
        "--full",
        action="store_true",
        help="the paper's budget: 400000 episodes per run, 10 seeds (keys episodes, seeds)",
    )
    parser.add_argument("--summarise-only", action="store_true", help="only rebuild the table and plots from OUT")
    parser.add_argument("--no-plots", action="store_true", help="write results.json and table.md only")


def config_from_args(args: argparse.Namespace) -> ReproduceConfig:
    """The reproduce config the command line asks for: the file, then ``--set``, then the named flags."""
    path = args.reproduce_config if args.reproduce_config is not None else default_config_path(DEFAULT_CONFIG)
    values: dict[str, Any] = {"jobs": args.workers}
    if args.full:
        values.update(episodes=400_000, seeds=list(range(10)))
    return load_config(path, args.overrides, values)


def run_from_args(args: argparse.Namespace, stream: Any = None) -> int:
    stream = stream or sys.stdout
    config = config_from_args(args)
    out = Path(args.out)
    if args.summarise_only:
        results = summarise(config, out, plots=not args.no_plots)
    else:
        results = run(config, out, stream, backend=args.backend, address=args.address, plots=not args.no_plots)
    print(format_table(results), file=stream)
    print(f"results in {out}/ (results.json, table.md{', figures' if not args.no_plots else ''})", file=stream)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m agents.experiments.ddpg", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())
