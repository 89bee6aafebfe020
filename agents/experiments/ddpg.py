"""``marl reproduce ddpg``: the free-kick paper's IL and JAL experiment, on a budget set in a config.

For each approach (``il``, ``jal``) and each seed, one training run of the approach's config
(``configs/free_kick/ddpg_il.yaml``, ``ddpg_jal.yaml``; with ``--approach efficient`` their
``_efficient`` versions) with the run seed set to that seed, the budget set to ``episodes`` and the
paper's validation in the trainer's eval schedule (every 200 episodes, 50 seeded episodes, exploration
off). Runs go to ``OUT/<approach>/seed_<k>/`` as ordinary run directories; a run that is already there
is resumed from its newest checkpoint (so a larger budget extends it), a finished one is left alone, and
one trained with another config is refused. Then :func:`summarise` writes into ``OUT``:

- ``results.json``: every run's validation history and verdict (success, convergence episode, final and
  best goal rate), and per approach the success count, the episodes to each milestone and the final goal
  rates;
- ``results.md`` (also written as ``table.md``): per approach the runs reaching a perfect validation,
  the episodes to the first validation goal, to a validation goal rate of 0.5 and to the first perfect
  validation (median and range over seeds, and how many did not get there), the final goal rate, beside
  the paper's numbers; then one row per run: its first training goal and its training goals in the
  first 10 000 episodes (a run with none rarely learns later), its first validation at a goal rate of
  0.8 and how many reached it, its best validation, the mean of its last ten, its final goal rate and
  team return;
- ``goal_rate.png``: validation goal rate against training episodes (mean and spread over seeds, and
  every seed thinly);
- ``training_return.png``: training return per episode (smoothed; mean and spread over seeds);
- ``trajectory_il.png``, ``trajectory_jal.png``: one validation episode of the best run of each approach,
  like the paper's figures 3b and 4b.

The config's keys (``configs/free_kick/reproduce_ddpg.yaml``, or ``reproduce_ddpg_efficient.yaml`` with
``--approach efficient``) are set with ``--set KEY=VALUE``. The paper's budget is 400 000 episodes a
run, 10 runs each (``--full``): 25-28 core-hours at the measured 80-90 training episodes per
core-second, a job for a cluster (``--backend ray``). The default config (10 seeds x 50 000 episodes, 2
runs at a time) is sized for about 2 hours on this 2-core machine; ``docs/results/ddpg.md`` shows what
such budgets give.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import ConfigError, load_run_config, param
from agents.experiments.figures import plot_best_trajectory, plot_goal_rates, plot_returns
from agents.experiments.free_kick_validation import (
    VALIDATION_EPISODES,
    RunValidation,
    Validation,
    check_goal_rate,
    first_reaching,
    judge_run,
    read_history,
    validate_run,
    validations_from_history,
)
from agents.experiments.jobs import check_jobs, train_job, train_run
from agents.experiments.protocol import add_common_arguments, check_ranges, default_config_path, load_experiment_config
from agents.sweep import run_jobs

APPROACHES = ("il", "jal")
DEFAULT_CONFIG = Path("configs/free_kick/reproduce_ddpg.yaml")


@dataclass(frozen=True)
class Preset:
    """What ``--approach NAME`` selects: the reproduce config file, the built-in keys used when that file
    is not there (beside the dataclass's defaults), and the default output directory."""

    config_file: Path
    built_in: dict[str, Any]
    out: str


# The run configs each approach trains: the paper's (Table 1), or the same with the options that found
# the first goals on a budget (docs/results/ddpg_efficient.md: n-step returns, prioritized replay,
# several updates per episode, inverting gradients).
PRESETS = {
    "paper": Preset(DEFAULT_CONFIG, {}, "runs/reproduce_ddpg"),
    "efficient": Preset(
        Path("configs/free_kick/reproduce_ddpg_efficient.yaml"),
        {
            "il_config": "configs/free_kick/ddpg_il_efficient.yaml",
            "jal_config": "configs/free_kick/ddpg_jal_efficient.yaml",
        },
        "runs/reproduce_ddpg_efficient",
    ),
    # The same protocol with soft actor-critic (agents/sac) in place of DDPG: the learner that scored in
    # most runs on this budget (docs/results/ddpg_efficient.md).
    "sac": Preset(
        Path("configs/free_kick/reproduce_sac_efficient.yaml"),
        {
            "il_config": "configs/free_kick/sac_il_efficient.yaml",
            "jal_config": "configs/free_kick/sac_jal_efficient.yaml",
        },
        "runs/reproduce_sac_efficient",
    ),
    # Soft actor-critic with the macro head (policy: macro): a categorical walk-or-kick choice and a
    # Gaussian over the walk's arguments (docs/agents/sac.md).
    "sac_macro": Preset(
        Path("configs/free_kick/reproduce_sac_macro.yaml"),
        {
            "il_config": "configs/free_kick/sac_il_macro.yaml",
            "jal_config": "configs/free_kick/sac_jal_macro.yaml",
        },
        "runs/reproduce_sac_macro",
    ),
    # The macro head on the schedule that fits ten JAL runs of 50 000 episodes into about two hours of two
    # cores: one update per episode, step sizes falling from 0.004 to 0.001, and the networks reading the
    # observation without its clock (sac_jal_macro_budget.yaml, for IL sac_il_macro_budget.yaml).
    "sac_macro_budget": Preset(
        Path("configs/free_kick/reproduce_sac_macro_budget.yaml"),
        {
            "il_config": "configs/free_kick/sac_il_macro_budget.yaml",
            "jal_config": "configs/free_kick/sac_jal_macro_budget.yaml",
            "approaches": ["jal"],
        },
        "runs/reproduce_sac_macro_budget",
    ),
}

# What the paper reports (Section 2.2), for the table and the docs.
PAPER = {
    "il": {"runs": 10, "successes": 2, "convergence": "about 200K", "finals": "the other 8 scored at no validation"},
    "jal": {
        "runs": 10,
        "successes": 6,
        "convergence": "about 300K",
        "finals": "of the other 4, two ended at 0.52 and 0.78, two at 0",
    },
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
    path: str | Path | None = None,
    overrides: Sequence[str] = (),
    values: dict[str, Any] | None = None,
    defaults: dict[str, Any] | None = None,
) -> ReproduceConfig:
    """The reproduce config from YAML (None: the dataclass's defaults updated by ``defaults``, e.g. a
    :data:`PRESETS` entry's ``built_in``), ``--set`` items and flag ``values``
    (:func:`agents.experiments.protocol.load_experiment_config`), validated."""
    return load_experiment_config(ReproduceConfig, path, overrides, values, run_key="run_overrides", defaults=defaults)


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
HALF = 0.5  # the middle milestone of the table: the first validation in which half the episodes scored
# The per-run table's bar: a goal rate short of the paper's perfect validation that a run on this
# machine's budget can be asked to reach (docs/results/ddpg_efficient.md sets its target with it).
HIGH = 0.8
LAST_VALIDATIONS = 10  # the per-run table's "mean of the last" window: one validation alone is noisy
# The per-run table's early window: on the budget preset's sweeps, runs with no training goal in their
# first 10 000 episodes (a fifth of the budget) rarely reached 0.8 later (3 of 11) and runs with one
# mostly did (29 of 32; docs/results/ddpg_efficient.md, rounds twenty-two and twenty-three): a
# diagnostic worth a column.
EARLY_EPISODES = 10_000


@dataclass
class ApproachSummary:
    """One approach's runs, judged by the paper's validation protocol; the lists are per run, seed order."""

    runs: int
    successes: int  # runs with a perfect validation (goal rate 1.0)
    convergence_episodes: list[int]  # the first perfect validation of each run that had one
    mean_convergence_episode: float | None  # their mean (the paper reports a mean)
    final_goal_rates: list[float]
    best_goal_rates: list[float]
    first_goal_episodes: list[int | None]  # the first validation with any goal (None: none scored)
    episodes: list[int]  # each run's budget (train.episodes of its config.yaml)
    final_team_returns: list[float]  # each final policy's mean team return over 50 validation episodes
    final_outcomes: dict[str, int]  # their outcomes, summed over the runs
    seeds: list[int] = field(default_factory=list)
    half_goal_rate_episodes: list[int | None] = field(default_factory=list)  # first validation goal rate >= 0.5
    perfect_episodes: list[int | None] = field(default_factory=list)  # first perfect validation (None: none)
    final_goal_rate_mean: float = 0.0  # over the runs (numpy's std, ddof=0)
    final_goal_rate_std: float = 0.0


def summarise_approach(
    histories: Mapping[int, Sequence[Validation]],
    episodes: Mapping[int, int] | None = None,
    team: Mapping[int, Validation] | None = None,
) -> ApproachSummary:
    """An approach's summary from each seed's validations in training order (pure: nothing is read).

    ``episodes``: each seed's budget (default: its last validation's episode); ``team``: each seed's final
    policy validated on the team reward (default: none, and the table says so).
    """
    if not histories:
        raise ValueError("histories: expected the validations of at least one run, got none")
    seeds = list(histories)
    verdicts = {seed: judge_run(histories[seed]) for seed in seeds}
    converged = [v.convergence_episode for v in verdicts.values() if v.convergence_episode is not None]
    finals = np.array([v.final_goal_rate for v in verdicts.values()], dtype=np.float64)
    team = team or {}
    return ApproachSummary(
        runs=len(seeds),
        successes=sum(v.success for v in verdicts.values()),
        convergence_episodes=converged,
        mean_convergence_episode=float(np.mean(converged)) if converged else None,
        final_goal_rates=[float(x) for x in finals],
        best_goal_rates=[v.best_goal_rate for v in verdicts.values()],
        first_goal_episodes=[v.first_goal_episode for v in verdicts.values()],
        episodes=[(episodes or {}).get(seed, verdicts[seed].last_episode) for seed in seeds],
        final_team_returns=[team[seed].mean_return for seed in seeds if seed in team],
        final_outcomes=_total_outcomes(team[seed] for seed in seeds if seed in team),
        seeds=seeds,
        half_goal_rate_episodes=[first_reaching(histories[seed], HALF) for seed in seeds],
        perfect_episodes=[v.convergence_episode for v in verdicts.values()],
        final_goal_rate_mean=float(finals.mean()),
        final_goal_rate_std=float(finals.std()),
    )


def milestone_cell(episodes: Sequence[int | None]) -> str:
    """A table cell for the training episodes at which each run first reached a milestone (None: never).

    The median over the runs that reached it, its range when more than one did, and how many did not:
    ``"9800 (4200-12000); not reached (3 of 10)"``, or ``"not reached (10 of 10)"``.
    """
    n = len(episodes)
    if n == 0:
        return "-"
    reached = sorted(e for e in episodes if e is not None)
    if not reached:
        return f"not reached ({n} of {n})"
    text = f"{float(np.median(reached)):.0f}"
    if len(reached) > 1:
        text += f" ({reached[0]}-{reached[-1]})"
    if len(reached) < n:
        text += f"; not reached ({n - len(reached)} of {n})"
    return text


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


def training_goals(rows: Iterable[Mapping[str, Any]], early: int = EARLY_EPISODES) -> tuple[int | None, int]:
    """The first training episode that ended in a goal (None: none did) and how many of the first
    ``early`` episodes did, from a run's history rows in training order (a resume cuts the history
    back to its checkpoint, so no episode appears twice); exploration on, as trained."""
    goals = [int(row["episode"]) for row in rows if row.get("kind") == "episode" and row.get("outcome") == "goal"]
    return (goals[0] if goals else None), sum(episode <= early for episode in goals)


def summarise(config: ReproduceConfig, out: str | Path, plots: bool = True) -> dict[str, Any]:
    """Read every run under ``out``; write results.json, results.md (also as table.md) and (``plots``) the
    figures."""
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
            first_training_goal, early_training_goals = training_goals(rows)
            results["runs"][f"{approach}/seed_{seed}"] = {
                **verdict.as_dict(),
                "first_training_goal": first_training_goal,
                "early_training_goals": early_training_goals,
                "final_team_validation": asdict(final),
                "goal_rates": [[v.episode, v.goal_rate] for v in validations],
                "validation_returns": [[v.episode, v.mean_return] for v in validations],
            }
        found = verdicts[approach]
        if not found:
            continue
        summary = summarise_approach(
            histories[approach],
            # The table's "runs x episodes" label: each run's own budget from its config.yaml, not its last
            # validation's episode (a 300-episode run validated every 200 last validated at 200).
            episodes={
                seed: load_run_config(run_dir_of(out, approach, seed) / "config.yaml").train.episodes for seed in found
            },
            team=team_returns[approach],
        )
        results["approaches"][approach] = asdict(summary)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    table = format_table(results) + "\n" + format_run_table(results)
    (out / "results.md").write_text(table)
    (out / "table.md").write_text(table)  # the name earlier versions wrote, for scripts that read it
    if plots:
        plot_goal_rates(histories, out / "goal_rate.png")
        plot_returns(returns, config.return_window, out / "training_return.png")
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
    """The summary table (Markdown): per approach our runs, and beneath them the paper's numbers."""
    lines = [
        "| approach | runs x episodes | perfect validation (goal rate 1.0) | episodes to the first validation goal "
        "| to a validation goal rate ≥ 0.5 | to the first perfect validation | final goal rate "
        "| final policies' team return (50 episodes) | their outcomes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for approach, s in results["approaches"].items():
        paper = PAPER[approach]
        team = np.array(s["final_team_returns"])
        returns = f"{team.mean():.2f} ± {team.std():.2f}" if team.size else "-"
        outcomes = ", ".join(f"{k} {v}" for k, v in s["final_outcomes"].items()) or "-"
        episodes = "/".join(map(str, sorted(set(s["episodes"]))))
        lines.append(
            f"| {approach.upper()} | {s['runs']} x {episodes} | {s['successes']}/{s['runs']} "
            f"| {milestone_cell(s['first_goal_episodes'])} | {milestone_cell(s['half_goal_rate_episodes'])} "
            f"| {milestone_cell(s['perfect_episodes'])} "
            f"| {s['final_goal_rate_mean']:.2f} ± {s['final_goal_rate_std']:.2f} | {returns} | {outcomes} |"
        )
        lines.append(
            f"| {approach.upper()}, paper | {paper['runs']} x 400000 | {paper['successes']}/{paper['runs']} "
            f"| not reported | not reported | {paper['convergence']} (mean) | {paper['finals']} "
            "| not reported | not reported |"
        )
    lines += [
        "",
        "Episodes: the training episodes before the first validation (exploration off; the paper validates on "
        "50 seeded episodes every 200) that reached the milestone: the median over the runs that reached it, "
        "its range, and how many did not. Final goal rate: the last validation's, mean ± standard deviation "
        "over the runs. Team return: each run's final policy replayed on the team reward.",
    ]
    return "\n".join(lines) + "\n"


def format_run_table(results: dict[str, Any], high: float = HIGH) -> str:
    """The per-run table (Markdown), one row per approach and seed, from ``results["runs"]``.

    Each row: the first training episode that scored and how many of the first ``EARLY_EPISODES`` did
    (a run with none rarely learns later: the count is a diagnostic), the first validation with a goal
    rate of at least ``high``, how many validations reached it (of how many), the best validation and its
    episode, the mean of the last ten validations, the final goal rate and the final policy's team
    return; beneath, per approach, how many runs reached ``high``. Results written before the training
    goals were recorded show ``-`` in their columns.
    """
    check_goal_rate(high)
    lines = [
        f"| run | first training goal | training goals in the first {EARLY_EPISODES} episodes "
        f"| first validation ≥ {high:g} | validations ≥ {high:g} | best validation (episode) "
        f"| mean of the last {LAST_VALIDATIONS} | final goal rate | final policy's team return |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    reached: dict[str, list[bool]] = {}
    for name, run in results["runs"].items():
        rates = [(int(episode), float(rate)) for episode, rate in run["goal_rates"]]
        if not rates:
            continue
        first = next((episode for episode, rate in rates if rate >= high), None)
        best_episode, best = max(rates, key=lambda pair: (pair[1], -pair[0]))  # the earliest of equal bests
        last = np.mean([rate for _, rate in rates[-LAST_VALIDATIONS:]])
        team = run.get("final_team_validation", {}).get("mean_return")
        approach, seed = name.split("/")
        reached.setdefault(approach, []).append(first is not None)
        first_training = run.get("first_training_goal")
        early = run.get("early_training_goals")
        lines.append(
            f"| {approach.upper()} {seed.replace('_', ' ')} "
            f"| {first_training if first_training is not None else '-'} | {early if early is not None else '-'} "
            f"| {first if first is not None else '-'} "
            f"| {sum(rate >= high for _, rate in rates)} of {len(rates)} | {best:.2f} ({best_episode}) "
            f"| {last:.2f} | {rates[-1][1]:.2f} | {f'{team:.2f}' if team is not None else '-'} |"
        )
    lines.append("")
    lines += [
        f"{approach.upper()}: {sum(runs)} of {len(runs)} runs reach {high:g}." for approach, runs in reached.items()
    ]
    return "\n".join(lines) + "\n"


# -- command line -----------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(
        parser,
        out=None,
        out_help="output directory (default runs/reproduce_ddpg; runs/reproduce_ddpg_efficient with "
        "--approach efficient, runs/reproduce_sac_efficient with --approach sac, runs/reproduce_sac_macro "
        "with --approach sac_macro, runs/reproduce_sac_macro_budget with --approach sac_macro_budget)",
        config_help="the reproduce config (default: the --approach's, configs/free_kick/reproduce_ddpg.yaml, "
        "reproduce_ddpg_efficient.yaml, reproduce_sac_efficient.yaml, reproduce_sac_macro.yaml or "
        "reproduce_sac_macro_budget.yaml, if "
        "present, else its built-in)",
        config_aliases=("--config",),
    )
    parser.add_argument(
        "--approach",
        choices=tuple(PRESETS),
        default="paper",
        help="which run configs: the paper's (ddpg_il.yaml, ddpg_jal.yaml; default), the efficient DDPG ones "
        "(ddpg_il_efficient.yaml, ddpg_jal_efficient.yaml), soft actor-critic's (sac_il_efficient.yaml, "
        "sac_jal_efficient.yaml), soft actor-critic's with the macro head (sac_il_macro.yaml, "
        "sac_jal_macro.yaml) or the macro head on one update per episode with falling step sizes, without "
        "the clock (sac_il_macro_budget.yaml, sac_jal_macro_budget.yaml; JAL only by default); it picks the "
        "default reproduce config and --out",
    )
    parser.add_argument("--workers", type=int, default=None, help="runs in parallel (key jobs; default: the config's)")
    parser.add_argument(
        "--full",
        action="store_true",
        help="the paper's budget: 400000 episodes per run, 10 seeds (keys episodes, seeds)",
    )
    parser.add_argument("--summarise-only", action="store_true", help="only rebuild the table and plots from OUT")
    parser.add_argument("--no-plots", action="store_true", help="write results.json and results.md only")


def config_from_args(args: argparse.Namespace) -> ReproduceConfig:
    """The reproduce config the command line asks for: the file (the ``--approach``'s by default, else its
    built-in keys), then ``--set``, then the named flags."""
    preset = PRESETS[args.approach]
    path = args.reproduce_config if args.reproduce_config is not None else default_config_path(preset.config_file)
    values: dict[str, Any] = {"jobs": args.workers}
    if args.full:
        values.update(episodes=400_000, seeds=list(range(10)))
    return load_config(path, args.overrides, values, defaults=preset.built_in)


def run_from_args(args: argparse.Namespace, stream: Any = None) -> int:
    stream = stream or sys.stdout
    config = config_from_args(args)
    out = Path(args.out if args.out is not None else PRESETS[args.approach].out)
    if args.summarise_only:
        results = summarise(config, out, plots=not args.no_plots)
    else:
        results = run(config, out, stream, backend=args.backend, address=args.address, plots=not args.no_plots)
    print(format_table(results), file=stream)
    print(format_run_table(results), file=stream)
    print(f"results in {out}/ (results.json, results.md{', figures' if not args.no_plots else ''})", file=stream)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m agents.experiments.ddpg", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())
