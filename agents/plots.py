"""Plots of a run directory (learning curves) and bar charts with standard deviations (the papers' figures).

matplotlib is an optional dependency (``pip install marl-envs[plot]``); it is imported here only, with the
non-interactive Agg backend, so plotting works headless.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _pyplot():
    try:
        import matplotlib
    except ImportError as err:
        raise ValueError("plots need matplotlib: pip install 'marl-envs[plot]'") from err
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def iter_metrics(run_dir: str | Path) -> Iterator[dict[str, Any]]:
    """The metrics rows of a run directory, streamed from its ``metrics.jsonl`` one line at a time."""
    path = Path(run_dir) / "metrics.jsonl"
    if not path.exists():
        raise FileNotFoundError(f"{run_dir} is not a run directory: it has no metrics.jsonl")
    with open(path, encoding="utf-8") as file:
        for line in file:
            if line.strip():
                yield json.loads(line)


def read_metrics(run_dir: str | Path) -> list[dict[str, Any]]:
    """Every metrics row of a run directory, as a list (:func:`iter_metrics` to stream them)."""
    return list(iter_metrics(run_dir))


def moving_average(values: Sequence[float], window: int) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return values
    window = max(1, min(window, len(values)))
    cumulative = np.cumsum(np.insert(values, 0, 0.0))
    head = cumulative[1:window] / np.arange(1, window)  # the first points average what there is
    return np.concatenate([head, (cumulative[window:] - cumulative[:-window]) / window])


# Reference levels drawn as dashed horizontal lines on the learning curves.
# Circle task: random v random's attacker discounted reward, measured with
# `python benchmarks/circle_matchups.py` (1000 episodes; 0.620 at latency 0.1).
CIRCLE_RANDOM_ATTACKER = 0.626
# Free kick (docs/results/ddpg_efficient.md): the scripted team and random play, as validation goal
# rate and discounted team return.
FREE_KICK_REFERENCES = {
    "scripted team": {"goal_rate": 1.0, "discounted": 10.17},
    "random play": {"goal_rate": 0.0, "discounted": 0.64},
}
LEARNER_NAMES = {"grawolf": "GraWoLF", "ddpg": "DDPG", "random": "random", "scripted": "scripted"}


def _run_learners(run_dir: Path) -> tuple[str, dict[str, tuple[str, list[str]]]]:
    """The env id and ``{learner: (legend label, agents)}`` of a run directory's ``config.yaml``.

    Read as plain data (no env is built); a run directory without a readable config gives ``("", {})``.
    """
    try:
        import yaml

        raw = yaml.safe_load((run_dir / "config.yaml").read_text(encoding="utf-8"))
    except (OSError, ValueError, ImportError, AttributeError):
        return "", {}
    if not isinstance(raw, dict):
        return "", {}
    env = raw.get("env")
    env_id = str(env.get("id", "")) if isinstance(env, dict) else ""
    learners: dict[str, tuple[str, list[str]]] = {}
    entries = raw.get("learners")
    for name, entry in (entries if isinstance(entries, dict) else {}).items():
        if not isinstance(entry, dict) or not isinstance(entry.get("agents"), list):
            continue
        kind = str(entry.get("type", "?"))
        label = LEARNER_NAMES.get(kind, kind)
        if entry.get("joint") and len(entry["agents"]) > 1:
            label += " JAL"
        learners[str(name)] = (f"{name} ({label})", [str(a) for a in entry["agents"]])
    return env_id, learners


def _curve_groups(agents: Sequence[str], learners: Mapping[str, tuple[str, list[str]]]) -> list[tuple[str, list[str]]]:
    """One ``(label, agents)`` per learner (its agents' returns averaged), then any agent no learner covers."""
    groups: list[tuple[str, list[str]]] = []
    covered: set[str] = set()
    for label, members in learners.values():
        present = [a for a in members if a in agents]
        if present:
            groups.append((label, present))
            covered.update(present)
    groups.extend((agent, [agent]) for agent in agents if agent not in covered)
    return groups


def learning_curve_figure(run_dir: str | Path, window: int = 100) -> tuple[Any, list[int], dict[str, list[float]]]:
    """The learning-curve figure of a run directory (not saved), its episodes and their learner shares.

    One line per learner (a joint or parameter-shared learner's agents averaged into one), labelled
    ``name (Type)``, with its evaluations as points and the task's reference levels as dashed lines; a
    free kick with validation rows gets a second panel, the validation goal rate.
    """
    plt = _pyplot()
    run_dir = Path(run_dir)
    # One pass over the file keeping only the plotted columns, not the rows: memory grows by a few
    # numbers per episode whatever else the rows hold.
    x: list[int] = []
    curves: dict[str, list[float]] = {}  # discounted/<agent> of each episode
    shares: dict[str, list[float]] = {}  # <learner>/<...>_share of each episode (nan where absent)
    points: dict[str, list[tuple[int, float]]] = {}  # evaluations' discounted/<agent>/mean
    goal_rate: list[tuple[int, float]] = []  # validation rows' outcome/goal out of episodes
    for row in iter_metrics(run_dir):
        if row["kind"] == "eval":
            for key, value in row.items():
                if key.startswith("discounted/") and key.endswith("/mean"):
                    points.setdefault(key, []).append((row["episode"], value))
            if row.get("episodes"):
                goal_rate.append((row["episode"], row.get("outcome/goal", 0) / row["episodes"]))
            continue
        if row["kind"] != "episode":
            continue
        if not x:
            curves = {k: [] for k in row if k.startswith("discounted/")}
        for key in [k for k in row if k.endswith("_share") and k not in shares]:
            shares[key] = [math.nan] * len(x)  # a statistic first logged late: nothing before it
        x.append(row["episode"])
        for key, values in curves.items():
            values.append(row[key])
        for key, values in shares.items():
            values.append(row.get(key, math.nan))
    if not x:
        raise ValueError(f"{run_dir}: no episodes recorded yet")
    env_id, learners = _run_learners(run_dir)
    free_kick = "free_kick" in env_id
    with_goals = free_kick and bool(goal_rate)
    if with_goals:
        fig, (ax, goal_ax) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, height_ratios=(2, 1))
    else:
        fig, ax = plt.subplots(figsize=(7, 4))
    agents = [k.split("/", 1)[1] for k in curves]
    for label, members in _curve_groups(agents, learners):
        values = np.mean([curves[f"discounted/{a}"] for a in members], axis=0)
        line = ax.plot(x, moving_average(values, window), label=f"{label}, mean of {window}")
        evaluated = [points.get(f"discounted/{a}/mean") for a in members]
        if all(evaluated):
            ex = [e for e, _ in evaluated[0]]
            ey = np.mean([[v for _, v in e] for e in evaluated], axis=0)
            ax.plot(ex, ey, "o", color=line[0].get_color(), label=f"{label}, evaluation")
    if "reach_circle" in env_id:
        level = CIRCLE_RANDOM_ATTACKER
        ax.axhline(level, linestyle="--", color="grey", linewidth=1, label=f"random v random attacker ({level:.3f})")
    if free_kick:
        for (name, levels), colour in zip(FREE_KICK_REFERENCES.items(), ("green", "grey"), strict=True):
            level = levels["discounted"]
            ax.axhline(level, linestyle="--", color=colour, linewidth=1, label=f"{name} ({level:.2f})")
    ax.set_ylabel("discounted return")
    ax.set_title(run_dir.name)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if with_goals:
        gx, gy = zip(*goal_rate, strict=True)
        goal_ax.plot(gx, gy, "o-", label="validation goal rate")
        for (name, levels), colour in zip(FREE_KICK_REFERENCES.items(), ("green", "grey"), strict=True):
            level = levels["goal_rate"]
            goal_ax.axhline(level, linestyle="--", color=colour, linewidth=1, label=f"{name} ({level:.2f})")
        goal_ax.set_ylabel("goal rate")
        goal_ax.set_ylim(-0.05, 1.05)
        goal_ax.grid(alpha=0.3)
        goal_ax.legend(fontsize=8)
        goal_ax.set_xlabel("training episode")
    else:
        ax.set_xlabel("training episode")
    fig.tight_layout()
    return fig, x, shares


def legend_labels(fig: Any) -> list[list[str]]:
    """The legend texts of each axes of a figure (axes without a legend: an empty list)."""
    return [[t.get_text() for t in ax.get_legend().get_texts()] if ax.get_legend() else [] for ax in fig.axes]


def plot_run(run_dir: str | Path, window: int = 100) -> list[Path]:
    """``plots/learning_curve.png`` (and ``plots/learner_stats.png`` where learners log shares); the paths."""
    plt = _pyplot()
    run_dir = Path(run_dir)
    fig, x, shares = learning_curve_figure(run_dir, window)
    out_dir = run_dir / "plots"
    out_dir.mkdir(exist_ok=True)
    written = []
    path = out_dir / "learning_curve.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)
    if shares:
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for key, values in shares.items():
            ax.plot(x, values, label=key)
        ax.set_xlabel("training episode")
        ax.set_ylabel("share of updates (cumulative)")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out_dir / "learner_stats.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def bar_chart(
    groups: Mapping[str, Mapping[str, tuple[float, float]]],
    path: str | Path,
    title: str,
    ylabel: str,
    gamma: float | None = None,
    reference: Mapping[str, float] | None = None,
) -> Path:
    """Grouped bars of ``{group: {bar: (mean, std)}}`` with std error bars, like the papers' figures.

    With ``gamma``, a right axis shows the equivalent time ``log(value) / log(gamma)`` (seconds for a
    reward ``gamma ** T``). ``reference`` draws dashed horizontal lines (e.g. random v random).
    """
    plt = _pyplot()
    group_names = list(groups)
    bar_names = list(dict.fromkeys(b for g in groups.values() for b in g))
    width = 0.8 / max(1, len(bar_names))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 + 0.65 * len(group_names) * max(1, len(bar_names))), 4.4))
    for i, bar in enumerate(bar_names):
        xs = [j + (i - (len(bar_names) - 1) / 2) * width for j in range(len(group_names))]
        means = [groups[g].get(bar, (math.nan, 0.0))[0] for g in group_names]
        stds = [groups[g].get(bar, (math.nan, 0.0))[1] for g in group_names]
        ax.bar(xs, means, width * 0.95, yerr=stds, capsize=3, label=bar)
    for label, value in (reference or {}).items():
        ax.axhline(value, linestyle="--", color="grey", linewidth=1, label=f"{label} ({value:.2f})")
    ax.set_xticks(range(len(group_names)), group_names)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.set_ylim(0, 1)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3, frameon=False)
    if gamma is not None:
        log_gamma = math.log(gamma)

        def to_seconds(v):
            return np.log(np.clip(v, 1e-6, None)) / log_gamma

        def to_value(s):
            return np.exp(np.asarray(s) * log_gamma)

        right = ax.secondary_yaxis("right", functions=(to_seconds, to_value))
        right.set_ylabel("equivalent time to reach the circle (s)")
        right.set_yticks([0.5, 1, 1.5, 2, 3, 4, 6, 10])
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
