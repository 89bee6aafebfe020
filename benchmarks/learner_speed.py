"""Learner training speed, one core, each learner beside a peer measured in the same process.

    python benchmarks/learner_speed.py                       # every learner below
    python benchmarks/learner_speed.py --learner grawolf --episodes 1000

GraWoLF: self-play training on ``reach_circle_v0`` through the ordinary :class:`~agents.trainer.Trainer`
(the embedded default config: both sides GraWoLF, wolf variant), reported as simulated seconds per
wall-clock second; the peer is the same trainer with both sides ``random`` (the env's own cost plus the
trainer's), and frozen GraWoLF policies (acting only, as evaluations and challengers' opponents run). The
paper's 4000 trials took 6-7 hours of real time; the target is 1000x real time.

Each learner is one function ``bench_<name>(args) -> dict``; ``main`` runs the selected ones and prints
one table. Run it on an otherwise idle machine: the main numbers are wall-clock; the "per cpu s" column
divides by the process's CPU time instead, which is less sensitive to other processes on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from agents.config import load_run_config
from agents.trainer import Runner, Trainer, episode_seed

TARGET_REALTIME = 1000  # GraWoLF self-play training, simulated seconds per wall-clock second


def _pin_one_core() -> None:
    # One core, as the target says; numpy's BLAS threads would otherwise spread the small matmuls.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def _train(overrides: list[str], episodes: int) -> tuple[float, float, float, int]:
    """(wall seconds, CPU seconds, simulated seconds, env steps) of ``episodes`` training episodes."""
    config = load_run_config(None, [f"train.episodes={episodes}", "eval.every=0", "train.progress=off", *overrides])
    trainer = Trainer(config)
    started, cpu = time.perf_counter(), time.process_time()
    history = trainer.run().history
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    rows = [r for r in history if r["kind"] == "episode"]
    return wall, cpu, sum(r["time"] for r in rows), sum(r["steps"] for r in rows)


def _frozen(trainer_overrides: list[str], train_episodes: int, episodes: int) -> tuple[float, float, float, int]:
    """Trained GraWoLF policies acting only (no learning), as in evaluations."""
    config = load_run_config(
        None, [f"train.episodes={train_episodes}", "eval.every=0", "train.progress=off", *trainer_overrides]
    )
    trainer = Trainer(config)
    trainer.run()
    runner: Runner = trainer.runner
    started, cpu = time.perf_counter(), time.process_time()
    results = [runner.play(episode_seed(99, k), learn=False) for k in range(episodes)]
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    return wall, cpu, sum(r.time for r in results), sum(r.steps for r in results)


def bench_grawolf(args: argparse.Namespace) -> dict[str, Any]:
    """The three measurements in turn, ``--rounds`` times; each row is its median round (noisy machines)."""
    episodes = args.episodes
    random_sides = ["learners.*.type=random", "learners.*.config={}"]
    measurements = (
        ("random v random (peer: env + trainer)", lambda: _train(random_sides, episodes)),
        ("GraWoLF self-play training", lambda: _train([], episodes)),
        ("GraWoLF frozen policies (evaluation)", lambda: _frozen([], episodes, episodes)),
    )
    rounds: dict[str, list[dict[str, float]]] = {label: [] for label, _ in measurements}
    for _ in range(args.rounds):
        for label, measure in measurements:
            wall, cpu, simulated, steps = measure()
            rounds[label].append(
                {
                    "episodes": episodes,
                    "wall_s": wall,
                    "cpu_s": cpu,
                    "simulated_s": simulated,
                    "steps": steps,
                    "realtime_factor": simulated / wall,
                    "realtime_factor_cpu": simulated / cpu,
                    "us_per_step": 1e6 * wall / steps,
                }
            )
    rows = {}
    for label, results in rounds.items():
        ordered = sorted(results, key=lambda r: r["realtime_factor"])
        rows[label] = {**ordered[len(ordered) // 2], "rounds": [r["realtime_factor"] for r in results]}
    train = rows["GraWoLF self-play training"]
    train["ratio_to_peer"] = train["realtime_factor"] / rows["random v random (peer: env + trainer)"]["realtime_factor"]
    # The paper's protocol: 4000 trials; at this run's mean trial length.
    mean_trial = train["simulated_s"] / episodes
    train["projected_4000_trials_s"] = 4000 * mean_trial / train["realtime_factor"]
    train["note"] = (
        f"target {TARGET_REALTIME}x real time: {'met' if train['realtime_factor'] >= TARGET_REALTIME else 'MISSED'}; "
        f"rounds {', '.join(f'{x:.0f}' for x in train['rounds'])}"
    )
    return {"learner": "grawolf", "env": "reach_circle_v0", "rows": rows}


def bench_ddpg(args: argparse.Namespace) -> dict[str, Any]:
    """DDPG-JAL training on free_kick_v0 (the paper's schedule) beside SB3's DDPG on FreeKickJAL-v0.

    The comparison of ``benchmarks/ddpg_speed.py`` (alternating rounds, one torch thread, the same
    networks, batch, buffer, gamma, tau and learning rates, one gradient step per episode), with
    ``--episodes`` split over three rounds per side. Target: 1.5x SB3's episodes per second.
    """
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("ddpg_speed", Path(__file__).with_name("ddpg_speed.py"))
    ddpg_speed = sys.modules["ddpg_speed"] = importlib.util.module_from_spec(spec)  # dataclasses look it up
    spec.loader.exec_module(ddpg_speed)
    result = ddpg_speed.compare(episodes=max(args.episodes // 3, 100), rounds=3)
    rows = {}
    for side in result["sides"].values():
        rows[side.name] = {
            "episodes": side.episodes,
            "wall_s": side.seconds,
            "cpu_s": side.cpu_seconds,
            "simulated_s": side.simulated,
            "steps": side.steps,
            "realtime_factor": side.simulated / side.seconds,
            "realtime_factor_cpu": side.simulated / side.cpu_seconds,
            "us_per_step": 1e6 * side.seconds / side.steps,
            "episodes_per_s": side.episodes / side.seconds,
        }
    ours, paper = rows[result["sides"]["ours"].name], rows[result["sides"]["paper"].name]
    ours["note"] = (
        f"{ours['episodes_per_s']:.1f} episodes/s: {result['ratio']:.2f}x SB3's "
        f"({result['cpu_ratio']:.2f}x in CPU time; target {ddpg_speed.TARGET_RATIO}x)"
    )
    paper["note"] = (
        f"{paper['episodes_per_s']:.1f} episodes/s; a 400 000-episode run projected at "
        f"{result['projected_400k_hours']:.2f} h of one core (target < {ddpg_speed.TARGET_FULL_RUN_HOURS} h)"
    )
    return {"learner": "ddpg", "env": "free_kick_v0", "rows": rows}


BENCHMARKS: dict[str, Callable[[argparse.Namespace], dict[str, Any]]] = {"grawolf": bench_grawolf, "ddpg": bench_ddpg}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--learner", nargs="+", choices=sorted(BENCHMARKS), default=sorted(BENCHMARKS))
    parser.add_argument("--episodes", type=int, default=1000, help="training episodes per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="GraWoLF: repeat the measurements, report the median")
    parser.add_argument("--json", help="also write the results to this JSON file")
    parser.add_argument("--all-cores", action="store_true", help="do not pin the process to one core")
    args = parser.parse_args(argv)
    if not args.all_cores:
        _pin_one_core()
    results = []
    for name in args.learner:
        result = BENCHMARKS[name](args)
        results.append(result)
        print(f"\n{name} on {result['env']} (one core, {os.cpu_count()} cores on the machine)")
        print(
            f"{'run':42s} {'episodes':>8s} {'wall s':>7s} {'cpu s':>7s} {'sim s':>8s} {'x real time':>11s} "
            f"{'(per cpu s)':>11s} {'us/step':>8s}"
        )
        for label, row in result["rows"].items():
            print(
                f"{label:42s} {row['episodes']:8d} {row['wall_s']:7.2f} {row['cpu_s']:7.2f} {row['simulated_s']:8.1f} "
                f"{row['realtime_factor']:11.0f} {row['realtime_factor_cpu']:11.0f} {row['us_per_step']:8.1f}"
            )
            if "note" in row:
                print(f"{'':42s} {row['note']}")
            if "ratio_to_peer" in row:
                print(
                    f"{'':42s} speed relative to the peer: {row['ratio_to_peer']:.2f}; the paper's 4000 trials "
                    f"would take {row['projected_4000_trials_s']:.0f} s (6-7 h in the paper)"
                )
    if args.json:
        with open(args.json, "w") as file:
            json.dump(results, file, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
