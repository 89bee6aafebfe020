"""Env throughput on one core, side by side with peer libraries in the same process.

    python benchmarks/env_speed.py                 # every comparison, 6 s per side
    python benchmarks/env_speed.py --only circle   # one comparison
    python benchmarks/env_speed.py --quick --out /tmp/env_speed   # 1 s per side, one round

Each measurement plays random actions (pre-drawn from a seeded numpy RNG, so sampling costs the same
for every library) for a fixed wall-clock time, resetting whenever an episode ends, and the peers run
in alternating rounds with ours so machine noise hits both alike. Absolute figures drift on a shared
machine; the ratios are the result. A peer that fails (not installed, or raising) is recorded as
failed and the other sides still run. Writes OUT.json and OUT.md (``--out``).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

# One core: keep numpy/torch from spreading over threads (set before they are imported).
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the shared helpers (_cli, _results)
from _cli import add_common_arguments, out_path, pick  # noqa: E402
from _results import INSTALL_BENCH, Failed, Sides, write_results  # noqa: E402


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
    import torch
    import vmas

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


def measure(comparison: Comparison, seconds: float, rounds: int, sides: Sides | None = None) -> dict:
    """Alternate ours and the peers for ``rounds`` rounds; the median of each is its figure.

    A side that raises is recorded under ``"failed"`` with its error's first line (by ``sides``) and
    left out of the later rounds; its figure and ratio are None.
    """
    sides = sides if sides is not None else Sides()
    ours_label = comparison.ours[0]
    everyone = [comparison.ours, *comparison.peers]
    samples: dict[str, list[float]] = {label: [] for label, _ in everyone}
    failed: dict[str, str] = {}
    for _ in range(rounds):
        for label, fn in everyone:
            if label in failed:
                continue
            value = sides.run(
                label, lambda fn=fn: fn(seconds / rounds), ours=label == ours_label, install=INSTALL_BENCH
            )
            if isinstance(value, Failed):
                failed[label] = value.error
            else:
                samples[label].append(value)
    figures = {
        label: statistics.median(values) if values and label not in failed else None
        for label, values in samples.items()
    }
    ratios = {
        label: None if figures[label] is None or figures[ours_label] is None else figures[ours_label] / figures[label]
        for label, _ in comparison.peers
    }
    first_ratio = ratios[comparison.peers[0][0]]
    return {
        "name": comparison.name,
        "metric": comparison.metric,
        "figures": figures,
        "samples": samples,
        "ratio_vs": ratios,
        "failed": failed,
        "target": comparison.target,
        "meets_target": None if first_ratio is None else first_ratio >= comparison.target,
    }


def _verdict(meets: bool | None) -> str:
    return "not measured" if meets is None else ("met" if meets else "missed")


def markdown(results: dict) -> str:
    """One table per comparison: each side's figure (or why it has none) and its ratio."""
    lines = [f"Env throughput, `{results['command']}` ({results['machine']}).", ""]
    for name, result in ((n, r) for n, r in results.items() if n in COMPARISONS):
        lines += [
            f"**{name}**: {result['name']}, {result['metric']}; target: ours at least {result['target']:g}x the "
            f"first peer ({_verdict(result['meets_target'])})",
            "",
            "| side | figure | ours / side |",
            "|---|---|---|",
        ]
        for label, value in result["figures"].items():
            if label in result["failed"]:
                lines.append(f"| {label} | failed: {result['failed'][label]} | |")
                continue
            ratio = result["ratio_vs"].get(label)
            cell = "ours" if label not in result["ratio_vs"] else ("" if ratio is None else f"{ratio:.2f}x")
            lines.append(f"| {label} | {value:,.0f} | {cell} |")
        lines.append("")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The script's options (``marl bench env-speed --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", default=",".join(COMPARISONS), help=f"comma list of {sorted(COMPARISONS)}")
    parser.add_argument("--rounds", type=int, default=None, help="alternating rounds per comparison (3; --quick 1)")
    add_common_arguments(
        parser,
        "env_speed",
        quick="1 s per side and comparison, one round",
        seconds="wall time per side per comparison, split over the rounds (default 6)",
        json_alias=True,
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.seconds = pick(args.seconds, args.quick, 1.0, 6.0)
    args.rounds = pick(args.rounds, args.quick, 1, 3)
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, got {args.rounds}")
    out = out_path(args)
    selected = [name.strip() for name in args.only.split(",") if name.strip()]
    unknown = [name for name in selected if name not in COMPARISONS]
    if unknown:
        parser.error(f"unknown comparison(s) {unknown}; choose from {sorted(COMPARISONS)}")
    command = " ".join(["python", "benchmarks/env_speed.py", *(sys.argv[1:] if argv is None else argv)])
    results: dict = {
        "command": command,
        "machine": f"{platform.processor() or platform.machine()}, python {platform.python_version()}",
        "seconds": args.seconds,
        "rounds": args.rounds,
    }
    sides = Sides()
    for name in selected:
        result = measure(COMPARISONS[name], args.seconds, args.rounds, sides)
        results[name] = result  # top-level keys, as the json has always had them
        print(f"{result['name']}  [{result['metric']}]")
        for label, value in result["figures"].items():
            if value is None:
                print(f"  {label:32s}      failed: {result['failed'][label]}")
            else:
                print(f"  {label:32s} {value:12,.0f}")
        for i, (label, ratio) in enumerate(result["ratio_vs"].items()):
            if ratio is not None:
                target = f" (target {result['target']:g}x)" if i == 0 else ""
                print(f"  ratio vs {label}: {ratio:.2f}x{target}")
    write_results(out, results, markdown(results))
    return sides.exit_code()


if __name__ == "__main__":
    raise SystemExit(main())
