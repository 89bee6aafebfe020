"""How a free-kick run's training episodes end, window by window.

Every free-kick episode ends one way: a goal, the ball out, a touch by the defender or the goalkeeper,
or the time limit. The trainer writes each training episode's ending and length to ``RUN/episodes.csv``
(columns ``outcome`` and ``steps``); this script reads them back and reports, per run, the first
training goal, the goals in the first ``--early`` episodes, and per window of ``--window`` consecutive
episodes the share of each ending and the mean decisions per episode: a markdown table on stdout and,
with ``--plot``, the shares stacked, one panel per run.

    python benchmarks/free_kick_outcomes.py runs/fk/repro_macro_budget/jal/seed_2 \
        runs/fk/repro_macro_budget/jal/seed_4 --upto 10000 --window 2500 --plot outcomes.png

A run that never scores shows it here thousands of episodes before its validations can: in the
budget preset's runs measured so far, the runs that went on to learn had, by episodes 5 000-7 500,
stopped running out the clock and split their shots between the ball out and the defender, in
episodes of 7-10 decisions, while the stuck ones still ran out the clock in a third or more of their
episodes or shot the ball out from the spot in nearly all of them, in episodes of under 4 decisions
(docs/results/ddpg_efficient.md, round twenty-five). Nothing is trained, replayed or timed: it reads
CSV files, one core, well under a second per run.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from agents.experiments.ddpg import EARLY_EPISODES, training_goals

OUTCOMES = ("goal", "out", "defender_touch", "keeper_touch", "timeout")
EPISODES_FILE = "episodes.csv"


@dataclass(frozen=True)
class Window:
    """The training episodes ``start + 1`` to ``end`` of a run and how many ended each way."""

    start: int
    end: int
    counts: Counter[str]
    mean_steps: float  # decisions per episode: a run stuck on the shot that runs out plays short ones

    @property
    def episodes(self) -> int:
        return sum(self.counts.values())

    def share(self, outcome: str) -> float:
        return self.counts[outcome] / self.episodes if self.episodes else 0.0


@dataclass(frozen=True)
class EpisodeLog:
    """A run's training episodes in order: how each ended and how many decisions it took."""

    outcomes: list[str]
    steps: list[int]


def read_episodes(run_dir: str | Path) -> EpisodeLog:
    """The ending and length of each training episode of ``run_dir``, from its ``episodes.csv``."""
    path = Path(run_dir) / EPISODES_FILE
    if not path.is_file():
        raise ValueError(f"{run_dir}: no {EPISODES_FILE}; expected a training run directory (marl train --out)")
    with path.open(newline="") as file:
        reader = csv.DictReader(file)
        missing = [column for column in ("outcome", "steps") if column not in (reader.fieldnames or ())]
        if missing:
            raise ValueError(f"{path}: no {missing[0]!r} column; expected a free-kick run's episode log")
        rows = list(reader)
    return EpisodeLog([row["outcome"] for row in rows], [int(row["steps"]) for row in rows])


def windows(log: EpisodeLog, size: int, upto: int | None = None) -> list[Window]:
    """``log`` cut into consecutive windows of ``size`` episodes (the last may be shorter), up to
    episode ``upto`` (default: all)."""
    if size < 1:
        raise ValueError(f"window size {size}: expected a positive number of episodes")
    stop = len(log.outcomes) if upto is None else min(upto, len(log.outcomes))
    cut = []
    for start in range(0, stop, size):
        end = min(start + size, stop)
        steps = log.steps[start:end]
        cut.append(Window(start, end, Counter(log.outcomes[start:end]), sum(steps) / len(steps)))
    return cut


def first_and_early_goals(outcomes: Sequence[str], early: int = EARLY_EPISODES) -> tuple[int | None, int]:
    """The 1-based training episode of the first goal (``None`` without one) and the goals in the first
    ``early`` episodes, counted as the reproduction's per-run table counts them."""
    rows = ({"kind": "episode", "episode": episode, "outcome": outcome} for episode, outcome in enumerate(outcomes, 1))
    return training_goals(rows, early)


def outcome_table(runs: dict[str, EpisodeLog], size: int, early: int, upto: int | None = None) -> str:
    """Markdown: per run its first training goal and early goals, then one row per window with the
    share of each ending in percent and the mean decisions per episode."""
    shares_head = " | ".join(f"{outcome} %" for outcome in OUTCOMES)
    lines = [f"| run | episodes | first training goal | goals in the first {early} | {shares_head} | steps |"]
    lines.append("|---" * (5 + len(OUTCOMES)) + "|")
    for name, log in runs.items():
        goal, early_goals = first_and_early_goals(log.outcomes, early)
        for index, window in enumerate(windows(log, size, upto)):
            head = [name, "—" if goal is None else f"{goal}", f"{early_goals}"] if index == 0 else ["", "", ""]
            cells = [*head[:1], f"{window.start + 1}-{window.end}", *head[1:]]
            cells += [f"{100 * window.share(outcome):.1f}" for outcome in OUTCOMES] + [f"{window.mean_steps:.1f}"]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(runs: dict[str, EpisodeLog], size: int, path: Path, upto: int | None = None) -> None:
    """One panel per run: the share of each ending per window of ``size`` episodes up to episode
    ``upto`` (default: all), stacked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {
        "goal": "#2e7d32", "out": "#c62828", "defender_touch": "#1565c0", "keeper_touch": "#6a1b9a",
        "timeout": "#9e9e9e",
    }  # fmt: skip
    fig, axes = plt.subplots(1, len(runs), figsize=(3.6 * len(runs), 3.2), sharey=True, squeeze=False)
    for ax, (name, log) in zip(axes[0], runs.items(), strict=True):
        cut = windows(log, size, upto)
        # Each window's shares hold from its first episode to its last: the last value is repeated at
        # the run's end so that step="post" draws the last window too.
        edges = [window.start for window in cut] + [cut[-1].end] if cut else [0, 1]
        shares = [[window.share(o) for window in cut] for o in OUTCOMES]
        shares = [row + row[-1:] if row else [0.0, 0.0] for row in shares]
        ax.stackplot(edges, shares, colors=[colours[o] for o in OUTCOMES], labels=OUTCOMES, step="post")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("training episode")
        ax.set_xlim(edges[0], edges[-1])
        ax.set_ylim(0, 1)
    axes[0][0].set_ylabel(f"share of episodes (windows of {size})")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=len(OUTCOMES), frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_names(run_dirs: Sequence[str]) -> list[str]:
    """The shortest tails of ``run_dirs`` (two path parts at least) that tell every run apart."""
    parts = [Path(run).absolute().parts for run in run_dirs]
    for depth in range(2, max(len(p) for p in parts) + 1):
        names = ["/".join(p[-depth:]) for p in parts]
        if len(set(names)) == len(names):
            return names
    return [str(Path(run).absolute()) for run in run_dirs]  # the same directory named twice


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="free-kick training run directories (each has episodes.csv)")
    parser.add_argument("--window", type=int, default=5000, help="episodes per window (default 5000)")
    parser.add_argument(
        "--early",
        type=int,
        default=EARLY_EPISODES,
        help=f"count the goals of this many first episodes (default {EARLY_EPISODES})",
    )
    parser.add_argument(
        "--upto", type=int, help="tabulate and plot the windows up to this episode (default: the whole run)"
    )
    parser.add_argument("--plot", type=Path, help="write the stacked shares of every run here (a PNG)")
    args = parser.parse_args(argv)
    for flag in ("window", "early", "upto"):
        value = getattr(args, flag)
        if value is not None and value < 1:
            parser.error(f"--{flag} {value}: expected a positive number of episodes")
    try:
        runs = {name: read_episodes(run) for name, run in zip(run_names(args.runs), args.runs, strict=True)}
    except ValueError as error:
        parser.error(str(error))
    print(outcome_table(runs, args.window, args.early, args.upto))
    if args.plot is not None:
        plot(runs, args.window, args.plot, args.upto)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
