"""Fixed-policy matchups on reach_circle_v0: the spec's sanity numbers for the game.

    python benchmarks/circle_matchups.py [--episodes 1000] [--latency 0.1]

Prints the attacker's mean discounted reward (0.8 per second) for random/centre attackers against
random/blocking defenders, and the median time to reach the circle. The spec's prototype reported
random v random 0.62, centre v random 0.75 and random v blocker 0.04.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from marl_envs import reach_circle_v0

CENTRE = 3  # the action naming the circle's centre (for the defender: block the straight line)


def play(policy_a, policy_d, episodes: int, latency: float, seed: int = 0) -> tuple[float, float | None]:
    env = reach_circle_v0.parallel_env(latency=latency)
    rng = np.random.default_rng(seed)
    returns, times = [], []
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        while env.agents:
            _, rewards, terminations, _, infos = env.step({"attacker": policy_a(rng), "defender": policy_d(rng)})
        returns.append(rewards["attacker"] * 0.8 ** infos["attacker"]["time"])
        if terminations["attacker"]:
            times.append(infos["attacker"]["time"])
    return float(np.mean(returns)), (statistics.median(times) if times else None)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--latency", type=float, default=0.1)
    args = parser.parse_args(argv)
    rand = lambda rng: int(rng.integers(7))  # noqa: E731
    centre = lambda rng: CENTRE  # noqa: E731
    print(f"attacker discounted reward over {args.episodes} episodes, latency {args.latency} s")
    for name, a, d in (
        ("random v random", rand, rand),
        ("centre v random", centre, rand),
        ("random v blocker", rand, centre),
        ("centre v blocker", centre, centre),
    ):
        value, median_time = play(a, d, args.episodes, args.latency)
        when = f"median {median_time:.1f} s to the circle" if median_time is not None else "never reached"
        print(f"  {name:18s} {value:.3f}  ({when})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
