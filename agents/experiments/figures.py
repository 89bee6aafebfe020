"""The reproductions' figures: what ``marl reproduce grawolf`` and ``marl reproduce ddpg`` draw.

GraWoLF (Bowling and Veloso): the self-play learning curves and the bar charts of figures 2 and 3.
DDPG (the free kick): every seed's validation goal rate and training return, and a trajectory of the
best run's policy beside the paper's figures 3b and 4b. matplotlib is the ``[plot]`` extra.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.free_kick_validation import Validation, checkpoint_episode
from agents.runner import Runner


# -- GraWoLF on the circle task ---------------------------------------------------------------------
def plot_self_play(out: Path, variants: Sequence[str], window: int = 200) -> Path:
    """``OUT/self_play.png``: the attacker's discounted return during self-play, mean over seeds per variant."""
    from agents.plots import _pyplot, moving_average

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for variant in variants:
        curves = []
        for run_dir in sorted((out / "train" / variant).glob("seed*")):
            with open(run_dir / "metrics.jsonl") as file:
                rows = [json.loads(line) for line in file]
            curves.append(moving_average([r["discounted/attacker"] for r in rows if r["kind"] == "episode"], window))
        if not curves:
            continue
        length = min(len(c) for c in curves)
        stacked = np.array([c[:length] for c in curves])
        x = np.arange(1, length + 1)
        mean, std = stacked.mean(axis=0), stacked.std(axis=0)
        line = ax.plot(x, mean, label=f"{variant} ({len(curves)} seeds)")
        ax.fill_between(x, mean - std, mean + std, color=line[0].get_color(), alpha=0.15)
    ax.set_xlabel("self-play trial")
    ax.set_ylabel(f"attacker's discounted return (mean of {window})")
    ax.set_title("Self-play: both sides learning (band: std over seeds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "self_play.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_summary(summary: dict[str, Any], out: Path, suffix: str = "") -> list[Path]:
    from agents.plots import bar_chart

    rvr = summary["RvR"]["mean"]

    def pair(stat: dict[str, float] | None) -> tuple[float, float]:
        return (stat["mean"], stat["std"]) if stat else (math.nan, 0.0)

    figure2 = {
        variant: {"L v R": pair(e.get("LvR")), "R v R": pair(summary["RvR"]), "R v L": pair(e.get("RvL"))}
        for variant, e in summary["variants"].items()
    }
    figure3 = {
        variant: {
            "challenger v learned defender": pair(e.get("challenger_v_defender")),
            "learned attacker v challenger": pair(e.get("challenger_v_attacker")),
        }
        for variant, e in summary["variants"].items()
    }
    return [
        bar_chart(
            figure2,
            out / f"figure2{suffix}.png",
            "Learned policies against a random opponent",
            "attacker's expected discounted reward",
            gamma=0.8,
        ),
        bar_chart(
            figure3,
            out / f"figure3{suffix}.png",
            "Learned policies against their challengers",
            "attacker's expected discounted reward",
            gamma=0.8,
            reference={"R v R": rvr},
        ),
    ]


# -- DDPG on the free kick --------------------------------------------------------------------------
def _plt():
    from agents.plots import _pyplot  # matplotlib headless, with the install hint when it is missing

    return _pyplot()


COLOURS = {"il": "tab:blue", "jal": "tab:red"}


def plot_goal_rates(histories: dict[str, dict[int, list[Validation]]], path: Path) -> None:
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


def plot_returns(returns: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]], window: int, path: Path) -> None:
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
