"""Env throughput on one core, side by side with peer libraries in the same process.

    python benchmarks/env_speed.py                 # every comparison
    python benchmarks/env_speed.py --only circle   # one comparison
    python benchmarks/env_speed.py --json out.json # also write the figures as JSON

Each measurement plays random actions (pre-drawn from a seeded numpy RNG, so sampling costs the same
for every library) for a fixed wall-clock time, resetting whenever an episode ends, and the peers run
in alternating rounds with ours so machine noise hits both alike. Absolute figures drift on a shared
machine; the ratios are the result.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

# One core: keep numpy/torch from spreading over threads (set before they are imported).
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402


def run_parallel_env(env, seconds: float, seed: int = 0) -> tuple[int, float]:
    """Step a PettingZoo ParallelEnv with random actions for ``seconds``; returns (steps, elapsed)."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    agents = list(env.possible_agents)
    samplers = {agent: _sampler(env.action_space(agent), rng) for agent in agents}
    steps = 0
    start = time.perf_counter()
    deadline = start + seconds
    while True:
        for _ in range(100):  # check the clock every 100 steps only
            env.step({agent: samplers[agent]() for agent in env.agents})
            steps += 1
            if not env.agents:
                env.reset()
        if time.perf_counter() >= deadline:
            return steps, time.perf_counter() - start


def _sampler(space, rng: np.random.Generator) -> Callable[[], object]:
    """A cheap random-action function: pre-drawn blocks, so every library pays the same for sampling."""
    from gymnasium import spaces

    block = 4096
    if isinstance(space, spaces.Discrete):
        draws = (rng.integers(space.n, size=block) + space.start).tolist()
    elif isinstance(space, spaces.Box):
        draws = list(rng.uniform(space.low, space.high, size=(block, *space.shape)).astype(space.dtype))
    else:
        draws = [space.sample() for _ in range(block)]
    index = [0]

    def sample() -> object:
        index[0] = (index[0] + 1) % block
        return draws[index[0]]

    return sample


@dataclass
class Comparison:
    """Ours against a peer, the ratio of a throughput metric, and the issue's target for it."""

    name: str
    metric: str
    ours: tuple[str, Callable[[float], float]]
    peers: list[tuple[str, Callable[[float], float]]]
    target: float  # ours / first peer must reach this


# -- circle task vs MPE simple_push -----------------------------------------------------------------
def reach_circle_steps_per_second(seconds: float) -> float:
    from marl_envs import reach_circle_v0

    steps, elapsed = run_parallel_env(reach_circle_v0.parallel_env(), seconds)
    return steps / elapsed


def mpe_simple_push_steps_per_second(seconds: float) -> float:
    from mpe2 import simple_push_v3

    steps, elapsed = run_parallel_env(simple_push_v3.parallel_env(max_cycles=100), seconds)
    return steps / elapsed


COMPARISONS: dict[str, Comparison] = {
    "circle": Comparison(
        name="reach_circle_v0 vs mpe2 simple_push_v3",
        metric="env steps per second (random actions, one env, one core)",
        ours=("reach_circle_v0", reach_circle_steps_per_second),
        peers=[("mpe2 simple_push_v3", mpe_simple_push_steps_per_second)],
        target=4.0,
    ),
}


def measure(comparison: Comparison, seconds: float, rounds: int) -> dict:
    """Alternate ours and the peers for ``rounds`` rounds; the median of each is its figure."""
    sides = [comparison.ours, *comparison.peers]
    samples: dict[str, list[float]] = {label: [] for label, _ in sides}
    for _ in range(rounds):
        for label, fn in sides:
            samples[label].append(fn(seconds / rounds))
    figures = {label: statistics.median(values) for label, values in samples.items()}
    ours_label = comparison.ours[0]
    ratios = {label: figures[ours_label] / figures[label] for label, _ in comparison.peers}
    return {
        "name": comparison.name,
        "metric": comparison.metric,
        "figures": figures,
        "samples": samples,
        "ratio_vs": ratios,
        "target": comparison.target,
        "meets_target": ratios[comparison.peers[0][0]] >= comparison.target,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", default=",".join(COMPARISONS), help=f"comma list of {sorted(COMPARISONS)}")
    parser.add_argument("--seconds", type=float, default=6.0, help="wall time per side per comparison")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds per comparison")
    parser.add_argument("--json", help="write the results to this JSON file")
    args = parser.parse_args(argv)
    selected = [name.strip() for name in args.only.split(",") if name.strip()]
    unknown = [name for name in selected if name not in COMPARISONS]
    if unknown:
        parser.error(f"unknown comparison(s) {unknown}; choose from {sorted(COMPARISONS)}")
    results = {"machine": f"{platform.processor() or platform.machine()}, python {platform.python_version()}"}
    for name in selected:
        result = measure(COMPARISONS[name], args.seconds, args.rounds)
        results[name] = result
        print(f"{result['name']}  [{result['metric']}]")
        for label, value in result["figures"].items():
            print(f"  {label:32s} {value:12,.0f}")
        for label, ratio in result["ratio_vs"].items():
            print(f"  ratio vs {label}: {ratio:.2f}x (target {result['target']:g}x)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
