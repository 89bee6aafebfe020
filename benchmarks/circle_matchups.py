"""Is it the same game? Scripted matchups on reach_circle_v0, with and without latency.

    python benchmarks/circle_matchups.py [--episodes 1000] [--quick] [--seconds S] [--out PATH]

For each matchup of scripted players (``marl_envs.reach_circle.scripted``) and each latency (0.1 s, the
paper's, and 0), plays seeded episodes (episode k: ``reset(seed=k)``; the random players seeded 0 and 1)
and reports the attacker's mean discounted reward (0.8 per second: 1 for an instant arrival, 0 for none),
the share of episodes in which it reached the circle and the median time it took. Writes OUT.json and
OUT.md and prints the table. Beside each row: what an earlier implementation of the same task definition measured, and
what the GraWoLF paper's argument needs (a blocker beaten by a fake with latency, never without).
There are no peer libraries here: every player is ours.

``--seconds S`` caps each matchup-and-latency cell: it plays episodes in chunks of 50 and stops at
``--episodes`` or once S seconds have passed; each chunk starts at its first episode's seed (so the
env's episodes are those of an uncapped run, while a ``random`` player is reseeded per chunk), and each
cell records the episodes it played.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from marl_envs.reach_circle.scripted import Matchup, play_matchup

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent))
from _cli import Deadline, add_common_arguments, out_path, pick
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
CHUNK = 50  # episodes between two reads of the clock under --seconds


def play(
    attacker: str, defender: str, latency: float, episodes: int, seconds: float | None = None
) -> dict[str, float | None]:
    """One cell: ``episodes`` seeded episodes, or the chunks of them played before ``seconds`` passed."""
    if seconds is None:
        result = play_matchup(attacker, defender, episodes, latency=latency)
    else:
        deadline = Deadline(seconds)
        discounted: list[float] = []
        times: list[float | None] = []
        while len(discounted) < episodes and not deadline.passed():
            start = len(discounted)
            chunk = play_matchup(attacker, defender, min(CHUNK, episodes - start), seed=start, latency=latency)
            discounted += chunk.discounted
            times += chunk.times
        result = Matchup(tuple(discounted), tuple(times))
    arrivals = [t for t in result.times if t is not None]
    return {
        "discounted": result.mean,
        "reached": result.reached,
        "median_time": statistics.median(arrivals) if arrivals else None,
        "episodes": len(result.times),
    }


def build_parser() -> argparse.ArgumentParser:
    """The script's options (``marl bench matchups --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=None, help="episodes per matchup and latency (1000)")
    add_common_arguments(
        parser,
        "circle_matchups",
        quick="100 episodes per matchup and latency",
        seconds="caps each matchup-and-latency cell: it stops after --episodes episodes or S seconds, whichever "
        "comes first (read every 50 episodes), and records the episodes it played",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    episodes = pick(args.episodes, args.quick, 100, 1000)
    if episodes < 1:
        parser.error(f"--episodes must be at least 1, got {episodes}")
    out = out_path(args)
    rows = []
    started = time.perf_counter()
    for attacker, defender, proto_lat, proto_zero in MATCHUPS:
        row = {
            "attacker": attacker,
            "defender": defender,
            "earlier_implementation": {"0.1": proto_lat, "0": proto_zero},
        }
        for latency in LATENCIES:
            row[str(latency)] = play(attacker, defender, latency, episodes, args.seconds)
        rows.append(row)
        print(f"  {attacker} v {defender}: done ({time.perf_counter() - started:.0f} s)", flush=True)

    def cell(result: dict) -> str:
        when = f"{result['median_time']:.1f} s" if result["median_time"] is not None else "never"
        played = "" if result["episodes"] == episodes else f", {result['episodes']} episodes"
        return f"{result['discounted']:.3f} ({result['reached']:.0%}, {when}{played})"

    def proto(value: float | None) -> str:
        return "" if value is None else f"{value:.2f}"

    flags = ["--quick"] if args.quick else []
    if args.episodes is not None or not args.quick:
        flags.append(f"--episodes {episodes}")
    if args.seconds is not None:
        flags.append(f"--seconds {args.seconds:g}")
    command = " ".join(["python benchmarks/circle_matchups.py", *flags])
    lines = [
        f"Attacker's mean discounted reward over {'up to ' if args.seconds else ''}{episodes} seeded episodes "
        "(share reaching the circle, median "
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
    results = {
        "command": command,
        "episodes": episodes,
        "seconds": args.seconds,
        "latencies": list(LATENCIES),
        "matchups": rows,
    }
    write_results(out, results, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
