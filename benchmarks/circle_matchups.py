"""Is it the same game? Scripted matchups on reach_circle_v0, with and without latency.

    python benchmarks/circle_matchups.py [--episodes 1000] [--quick] [--out benchmarks/results/circle_matchups]

For each matchup of scripted players (``marl_envs.reach_circle.scripted``) and each latency (0.1 s, the
paper's, and 0), plays seeded episodes (episode k: ``reset(seed=k)``; the random players seeded 0 and 1)
and reports the attacker's mean discounted reward (0.8 per second: 1 for an instant arrival, 0 for none),
the share of episodes in which it reached the circle and the median time it took. Writes OUT.json and
OUT.md and prints the table. Beside each row: what an earlier implementation of the same task definition measured, and
what the GraWoLF paper's argument needs (a blocker beaten by a fake with latency, never without).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from marl_envs.reach_circle.scripted import play_matchup

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_results

# (attacker, defender, what the earlier implementation measured at latency 0.1 and at 0; None where it gave no figure)
MATCHUPS = (
    ("random", "random", 0.62, None),
    ("centre", "random", 0.75, None),
    ("random", "block", 0.04, None),
    ("centre", "block", None, None),
    ("feint", "block", 0.72, 0.00),
    ("feint", "lead", 0.34, None),
)
LATENCIES = (0.1, 0.0)


def play(attacker: str, defender: str, latency: float, episodes: int) -> dict[str, float | None]:
    result = play_matchup(attacker, defender, episodes, latency=latency)
    times = [t for t in result.times if t is not None]
    return {
        "discounted": result.mean,
        "reached": result.reached,
        "median_time": statistics.median(times) if times else None,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per matchup and latency (1000)")
    parser.add_argument("--quick", action="store_true", help="100 episodes each (a smoke run)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "circle_matchups")
    args = parser.parse_args(argv)
    episodes = 100 if args.quick else args.episodes
    if episodes < 1:
        parser.error(f"--episodes must be at least 1, got {episodes}")
    rows = []
    started = time.perf_counter()
    for attacker, defender, proto_lat, proto_zero in MATCHUPS:
        row = {
            "attacker": attacker,
            "defender": defender,
            "earlier_implementation": {"0.1": proto_lat, "0": proto_zero},
        }
        for latency in LATENCIES:
            row[str(latency)] = play(attacker, defender, latency, episodes)
        rows.append(row)
        print(f"  {attacker} v {defender}: done ({time.perf_counter() - started:.0f} s)", flush=True)

    def cell(result: dict) -> str:
        when = f"{result['median_time']:.1f} s" if result["median_time"] is not None else "never"
        return f"{result['discounted']:.3f} ({result['reached']:.0%}, {when})"

    def proto(value: float | None) -> str:
        return "" if value is None else f"{value:.2f}"

    command = "python benchmarks/circle_matchups.py" + (" --quick" if args.quick else f" --episodes {episodes}")
    lines = [
        f"Attacker's mean discounted reward over {episodes} seeded episodes (share reaching the circle, median "
        f"time to it), `{command}`:",
        "",
        "| attacker v defender | latency 0.1 s | latency 0 | earlier implementation, 0.1 s "
        "| earlier implementation, 0 |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['attacker']} v {row['defender']} | {cell(row['0.1'])} | {cell(row['0.0'])} | "
            f"{proto(row['earlier_implementation']['0.1'])} | {proto(row['earlier_implementation']['0'])} |"
        )
    results = {"command": command, "episodes": episodes, "latencies": list(LATENCIES), "matchups": rows}
    write_results(args.out, results, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
