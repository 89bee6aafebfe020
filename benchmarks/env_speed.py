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


# -- free kick vs VMAS football 2v2 and mpe2 simple_tag --------------------------------------------
class PeerUnavailableError(Exception):
    """A peer that cannot run here (not installed, or failing to start): reported, never faked."""


def free_kick_game_seconds_per_second(seconds: float) -> float:
    """Simulated game seconds per wall second of one free_kick_v0 env (1 s per step; the step that ends
    an episode counts only the physics it ran, ``infos[agent]["dt"]``)."""
    from marl_envs import free_kick_v0

    env = free_kick_v0.parallel_env()
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    samplers = {agent: _sampler(env.action_space(agent), rng) for agent in env.possible_agents}
    game_seconds = 0.0
    start = time.perf_counter()
    deadline = start + seconds
    while True:
        for _ in range(100):
            _, _, _, _, infos = env.step({agent: samplers[agent]() for agent in env.agents})
            game_seconds += infos["attacker_0"]["dt"]
            if not env.agents:
                env.reset()
        if time.perf_counter() >= deadline:
            return game_seconds / (time.perf_counter() - start)


VMAS_ENVS = 256  # batched envs, as the issue specifies


def vmas_football_game_seconds_per_second(seconds: float) -> float:
    """VMAS ``football`` at 2 vs 2 (two learning blue agents, VMAS's scripted red AI), ``VMAS_ENVS`` envs
    batched on the CPU with one torch thread. Game seconds = steps x envs x ``world.dt`` (0.1 s). Envs are
    not reset after a goal: VMAS keeps simulating them, so every step is still that much game time."""
    try:
        import torch
        import vmas
    except ImportError as err:
        raise PeerUnavailableError(f"vmas is not installed ({err}); pip install vmas") from err
    torch.set_num_threads(1)
    env = vmas.make_env(
        "football",
        num_envs=VMAS_ENVS,
        device="cpu",
        continuous_actions=True,
        seed=0,
        n_blue_agents=2,
        n_red_agents=2,
        ai_red_agents=True,
        ai_blue_agents=False,
    )
    env.reset()
    generator = torch.Generator().manual_seed(0)
    block = 64  # pre-drawn action blocks, like _sampler's, so sampling costs almost nothing
    draws = [
        [torch.rand(VMAS_ENVS, env.get_agent_action_size(agent), generator=generator) * 2 - 1 for agent in env.agents]
        for _ in range(block)
    ]
    steps = 0
    start = time.perf_counter()
    deadline = start + seconds
    while time.perf_counter() < deadline:
        env.step(draws[steps % block])
        steps += 1
    return steps * VMAS_ENVS * env.world.dt / (time.perf_counter() - start)


def mpe_simple_tag_game_seconds_per_second(seconds: float) -> float:
    """mpe2 ``simple_tag_v3`` (its default 3 adversaries, 1 good agent, 2 obstacles), one env; each step
    is 0.1 s of MPE time (``dt``)."""
    from mpe2 import simple_tag_v3

    env = simple_tag_v3.parallel_env(max_cycles=25)
    steps, elapsed = run_parallel_env(env, seconds)
    return steps * env.unwrapped.world.dt / elapsed


COMPARISONS: dict[str, Comparison] = {
    "free_kick": Comparison(
        name="free_kick_v0 vs VMAS football 2v2 (256 CPU envs) and mpe2 simple_tag_v3",
        metric="simulated game seconds per wall second (random actions, one core)",
        ours=("free_kick_v0 (1 env)", free_kick_game_seconds_per_second),
        peers=[
            (f"VMAS football 2v2 ({VMAS_ENVS} envs)", vmas_football_game_seconds_per_second),
            ("mpe2 simple_tag_v3 (1 env)", mpe_simple_tag_game_seconds_per_second),
        ],
        target=2.0,
    ),
    "circle": Comparison(
        name="reach_circle_v0 vs mpe2 simple_push_v3",
        metric="env steps per second (random actions, one env, one core)",
        ours=("reach_circle_v0", reach_circle_steps_per_second),
        peers=[("mpe2 simple_push_v3", mpe_simple_push_steps_per_second)],
        target=4.0,
    ),
}


def measure(comparison: Comparison, seconds: float, rounds: int) -> dict:
    """Alternate ours and the peers for ``rounds`` rounds; the median of each is its figure.

    A peer that raises :class:`PeerUnavailableError` is reported as skipped (its figure and ratio are None).
    """
    sides = [comparison.ours, *comparison.peers]
    samples: dict[str, list[float]] = {label: [] for label, _ in sides}
    skipped: dict[str, str] = {}
    for _ in range(rounds):
        for label, fn in sides:
            if label in skipped:
                continue
            try:
                samples[label].append(fn(seconds / rounds))
            except PeerUnavailableError as reason:
                skipped[label] = str(reason)
    figures = {label: statistics.median(values) if values else None for label, values in samples.items()}
    ours_label = comparison.ours[0]
    ratios = {
        label: None if figures[label] is None else figures[ours_label] / figures[label] for label, _ in comparison.peers
    }
    first_ratio = ratios[comparison.peers[0][0]]
    return {
        "name": comparison.name,
        "metric": comparison.metric,
        "figures": figures,
        "samples": samples,
        "ratio_vs": ratios,
        "skipped": skipped,
        "target": comparison.target,
        "meets_target": None if first_ratio is None else first_ratio >= comparison.target,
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
            if value is None:
                print(f"  {label:32s}      skipped: {result['skipped'][label]}")
            else:
                print(f"  {label:32s} {value:12,.0f}")
        for i, (label, ratio) in enumerate(result["ratio_vs"].items()):
            if ratio is not None:
                target = f" (target {result['target']:g}x)" if i == 0 else ""
                print(f"  ratio vs {label}: {ratio:.2f}x{target}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
