"""The free-kick paper's validation protocol: goal rate with exploration off, and convergence.

Every 200 training episodes the learned policies play 50 seeded episodes with exploration off; a run is
a *success* when a validation reaches a goal rate of 1.0, and the training episode after which that
first happened is its *convergence episode*.

Inside training this is the trainer's own evaluation schedule (``eval: {every: 200, episodes: 50}`` in
``configs/free_kick/ddpg_*.yaml``): every evaluation row the trainer records holds the outcome counts,
and :func:`validations_from_history` reads them back as :class:`Validation` records. After training,
:func:`validate_run` replays a run directory's checkpoint through the trainer's :class:`~agents.runner.Runner`
(``marl validate``). Neither has an env loop of its own.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from agents import checkpoint as ckpt

GOAL = "goal"
PERFECT = 1.0
VALIDATION_EVERY = 200  # training episodes between validations (the paper's)
VALIDATION_EPISODES = 50  # episodes per validation (the paper's)
FREE_KICK_IDS = ("free_kick", "free_kick_v0", "marl_envs/free_kick-v0", "marl_envs.free_kick_v0")


@dataclass(frozen=True)
class Validation:
    """One validation: ``episodes`` episodes with exploration off after ``episode`` training episodes."""

    episode: int  # training episodes done before it
    episodes: int  # validation episodes played
    goal_rate: float  # share of them that ended in a goal
    outcomes: dict[str, int] = field(default_factory=dict)  # infos["outcome"] counts
    mean_return: float = float("nan")  # mean undiscounted return per episode (see return_kind)
    return_kind: str = "team"  # "team": the team reward; "agent_mean": mean of the agents' own returns


def validation_from_summary(summary: Mapping[str, Any], episode: int, return_kind: str = "team") -> Validation:
    """A :class:`Validation` from a trainer evaluation summary (:func:`agents.trainer.summarise_episodes`).

    ``return_kind="team"``: every agent's return is the team reward (``reward_mode="team"``), so the
    first agent's is the team's. ``"agent_mean"``: the mean over agents of their own returns.
    """
    episodes = int(summary["episodes"])
    outcomes = {key.split("/", 1)[1]: int(value) for key, value in summary.items() if key.startswith("outcome/")}
    means = [float(v) for k, v in summary.items() if k.startswith("return/") and k.endswith("/mean")]
    if not means:
        mean_return = float("nan")
    elif return_kind == "team":
        mean_return = means[0]
    else:
        mean_return = sum(means) / len(means)
    goal_rate = outcomes.get(GOAL, 0) / episodes if episodes else 0.0
    return Validation(episode, episodes, goal_rate, outcomes, mean_return, return_kind)


def validations_from_history(rows: Iterable[Mapping[str, Any]], return_kind: str = "team") -> list[Validation]:
    """The validations in a run's metrics rows (``TrainResult.history`` or ``metrics.jsonl``)."""
    return [validation_from_summary(row, int(row["episode"]), return_kind) for row in rows if row["kind"] == "eval"]


def read_history(run_dir: str | Path) -> list[dict[str, Any]]:
    """The metrics rows of a run directory (``metrics.jsonl``): :func:`agents.plots.read_metrics`."""
    from agents.plots import read_metrics

    return read_metrics(run_dir)


def check_goal_rate(goal_rate: float) -> None:
    """Refuse a milestone goal rate outside (0, 1] (a goal rate of 0 is reached before any goal)."""
    if isinstance(goal_rate, bool) or not isinstance(goal_rate, int | float) or not 0 < goal_rate <= 1:
        raise ValueError(f"goal_rate: expected a number in (0, 1], got {goal_rate!r}")


def first_reaching(validations: Sequence[Validation], goal_rate: float) -> int | None:
    """The training episode of the first validation whose goal rate is at least ``goal_rate``, or None.

    ``goal_rate`` is in (0, 1]: 1.0 is the first perfect validation (the convergence episode), 0.5 the
    first in which half the episodes scored. For the first validation with any goal see
    :func:`first_goal`.
    """
    check_goal_rate(goal_rate)
    for validation in validations:
        if validation.goal_rate >= goal_rate:
            return validation.episode
    return None


def first_goal(validations: Sequence[Validation]) -> int | None:
    """The training episode of the first validation with any goal, or None."""
    return next((v.episode for v in validations if v.goal_rate > 0), None)


def convergence_episode(validations: Sequence[Validation]) -> int | None:
    """The training episode of the first perfect validation (goal rate 1.0), or None."""
    return first_reaching(validations, PERFECT)


@dataclass(frozen=True)
class RunValidation:
    """A run judged by the protocol: success, convergence, and its validation goal rates."""

    success: bool
    convergence_episode: int | None
    final_goal_rate: float
    best_goal_rate: float
    first_goal_episode: int | None  # first validation with any goal
    validations: int
    last_episode: int
    final_return: float = float("nan")  # mean return of the last validation (its return_kind)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def judge_run(validations: Sequence[Validation]) -> RunValidation:
    """Success, convergence episode and goal rates of a run from its validations (in training order)."""
    if not validations:
        return RunValidation(False, None, 0.0, 0.0, None, 0, 0)
    converged = convergence_episode(validations)
    return RunValidation(
        success=converged is not None,
        convergence_episode=converged,
        final_goal_rate=validations[-1].goal_rate,
        best_goal_rate=max(v.goal_rate for v in validations),
        first_goal_episode=first_goal(validations),
        validations=len(validations),
        last_episode=validations[-1].episode,
        final_return=validations[-1].mean_return,
    )


def is_free_kick(env_id: str) -> bool:
    return env_id in FREE_KICK_IDS or env_id.startswith("marl_envs.free_kick")


def check_free_kick(env_id: str, run_dir: str | Path) -> None:
    """Refuse a run of another env: the protocol's goal rate and convergence mean nothing without goals
    (a circle run would be reported as "did not converge")."""
    if not is_free_kick(env_id):
        raise ValueError(
            f"run {run_dir} was trained on env {env_id!r}, not the free kick: marl validate applies the "
            "free-kick paper's protocol (goal rate, convergence); evaluate other runs with marl evaluate"
        )


def validate_run(
    run_dir: str | Path,
    checkpoint: str | Path | int | None = None,
    episodes: int = VALIDATION_EPISODES,
    seed: int | None = None,
    team_reward: bool = True,
) -> tuple[Validation, Path]:
    """Validate a run directory's checkpoint (the newest by default): ``episodes`` episodes, no exploration.

    ``checkpoint`` is a path or a training episode. With ``team_reward`` a free-kick env is built with
    ``reward_mode="team"`` for the validation (rewards do not change what the policies do), so IL and JAL
    report the same team return; the training config is otherwise used as it is. Episode ``k`` is reset
    with ``seed + k``; the default seed is the run's ``eval.seed``, that of its in-training validations.
    The policies are frozen at the checkpoint by :func:`agents.evaluation.policy_config` and played by
    :func:`agents.evaluation.evaluate`.
    """
    from agents.evaluation import evaluate, policy_config

    run_dir = Path(run_dir)
    if episodes < 1:
        raise ValueError(f"validation episodes must be at least 1, got {episodes}")
    if not (run_dir / "config.yaml").exists():
        raise FileNotFoundError(f"{run_dir} is not a run directory: it has no config.yaml")
    config, path = policy_config(run_dir, checkpoint)
    check_free_kick(config.env.id, run_dir)
    return_kind = "agent_mean"
    if team_reward and is_free_kick(config.env.id):
        config.env.kwargs = {**config.env.kwargs, "reward_mode": "team"}
    if config.env.kwargs.get("reward_mode") == "team":
        return_kind = "team"
    summary = evaluate(config, episodes, config.eval.seed if seed is None else seed)
    return validation_from_summary(summary, checkpoint_episode(path), return_kind), path


def checkpoint_episode(path: Path) -> int:
    """The training episode of a trainer checkpoint (``ep_00012000.ckpt``: from the name; else from the file)."""
    stem = path.stem
    if stem.startswith("ep_") and stem[3:].isdigit():
        return int(stem[3:])
    return int(ckpt.load(path).get("episode", 0))
