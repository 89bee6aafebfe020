"""Which free-kick starts a trained policy scores from.

The free kick draws two things at every reset: the kicker's angle ``b`` around the ball (uniform in
[0, 45] degrees; at 0 attacker_0 stands straight behind the ball and faces along the goal line's
normal, at 45 it faces down the field toward the receiver's side) and the receiver's x on its line
(uniform in [1, 2] m). This script replays the validation episodes (the paper's protocol: the run's
``eval.seed``, 1000000 in the free-kick configs, then 1000001, ...; exploration off) of each run's newest
checkpoint, reads both draws from
attacker_0's first observation, and reports the outcomes per band of ``b``: a table on stdout and,
with ``--plot``, a scatter of every episode over the two draws, one panel per run.

    python benchmarks/free_kick_starts.py runs/fk/repro_sac/jal/seed_0 runs/fk/repro_sac/jal/seed_3 \
        --plot starts.png

Nothing is trained and nothing is timed: it is a diagnostic of learned policies, one core, about a
second per run.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import agents
from agents.experiments.free_kick_validation import VALIDATION_EPISODES, check_free_kick

OUTCOMES = ("goal", "out", "defender_touch", "keeper_touch", "timeout")
BANDS = ((0.0, 6.0), (6.0, 12.0), (12.0, 23.0), (23.0, 34.0), (34.0, 45.0))  # kicker angle b, degrees


def kicker_angle(observation: Sequence[float]) -> float:
    """``b`` in degrees from attacker_0's observation: own position (0, 1) around the ball (6, 7)."""
    own_x, own_y, ball_x, ball_y = observation[0], observation[1], observation[6], observation[7]
    return math.degrees(math.atan2(own_y - ball_y, ball_x - own_x))


def replay(run_dir: str, episodes: int, seed: int | None = None) -> list[tuple[float, float, str]]:
    """``(b in degrees, receiver x, outcome)`` of each validation episode of ``run_dir``'s policy.

    Episode ``k`` is reset with ``seed + k``; the default seed is the run's ``eval.seed``, that of its
    in-training validations (as ``marl validate``)."""
    policies = agents.load(run_dir)
    check_free_kick(policies.env_id, run_dir)
    if seed is None:
        seed = policies.config.eval.seed
    env = policies.make_env()
    rows = []
    for k in range(episodes):
        observations, infos = env.reset(seed=seed + k)
        policies.reset()
        first = observations["attacker_0"]
        outcome = None
        while env.agents:
            observations, _, _, _, infos = env.step(policies.act(observations, infos))
            outcome = next(iter(infos.values()))["outcome"] if infos else outcome
        rows.append((kicker_angle(first), float(first[3]), str(outcome)))
    return rows


def band_table(runs: dict[str, list[tuple[float, float, str]]]) -> str:
    """Markdown: per run and band of ``b``, the goals out of the episodes, then the other outcomes."""
    lines = ["| run | " + " | ".join(f"b in [{lo:g}, {hi:g})°" for lo, hi in BANDS) + " | all |"]
    lines.append("|---" * (len(BANDS) + 2) + "|")
    for name, rows in runs.items():
        cells = []
        for lo, hi in BANDS:
            inside = [outcome for b, _, outcome in rows if lo <= b < hi or (hi == BANDS[-1][1] and b == hi)]
            counts = Counter(inside)
            others = ", ".join(f"{o} {counts[o]}" for o in OUTCOMES[1:] if counts[o])
            cells.append(f"{counts['goal']}/{len(inside)}" + (f" ({others})" if others else ""))
        goals = sum(outcome == "goal" for _, _, outcome in rows)
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {goals}/{len(rows)} |")
    return "\n".join(lines)


def plot(runs: dict[str, list[tuple[float, float, str]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"goal": "#2e7d32", "out": "#c62828", "defender_touch": "#1565c0", "keeper_touch": "#6a1b9a"}
    fig, axes = plt.subplots(1, len(runs), figsize=(3.6 * len(runs), 3.4), sharey=True, squeeze=False)
    for ax, (name, rows) in zip(axes[0], runs.items(), strict=True):
        for outcome in OUTCOMES:
            points = [(b, x) for b, x, o in rows if o == outcome]
            if points:
                bs, xs = zip(*points, strict=True)
                ax.scatter(bs, xs, s=22, color=colours.get(outcome, "#757575"), label=outcome)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("kicker angle b (degrees)")
        ax.set_xlim(-1, 46)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("receiver start x (m)")
    # One legend for every outcome any panel shows (a panel's own handles miss the others' outcomes).
    shown = [o for o in OUTCOMES if any(outcome == o for rows in runs.values() for _, _, outcome in rows)]
    handles = [plt.Line2D([], [], marker="o", linestyle="", color=colours.get(o, "#757575")) for o in shown]
    axes[0][-1].legend(handles, shown, fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def replay_parser(description: str) -> argparse.ArgumentParser:
    """The arguments of a script that replays runs' validation episodes: the runs, ``--episodes``, ``--seed``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("runs", nargs="+", help="free-kick run directories (their newest checkpoint plays)")
    parser.add_argument(
        "--episodes", type=int, default=VALIDATION_EPISODES, help=f"episodes per run (default {VALIDATION_EPISODES})"
    )
    parser.add_argument("--seed", type=int, help="first episode seed (default: each run's eval.seed)")
    return parser


def parse_replay_args(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """``parser``'s arguments, a non-positive ``--episodes`` refused by name."""
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: expected a positive number of episodes")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    parser = replay_parser(__doc__.split("\n\n")[0])
    parser.add_argument("--plot", type=Path, help="write the scatter of outcomes over the two draws here")
    args = parse_replay_args(parser, argv)
    runs = {"/".join(Path(run).parts[-2:]): replay(run, args.episodes, args.seed) for run in args.runs}
    print(band_table(runs))
    if args.plot is not None:
        plot(runs, args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
