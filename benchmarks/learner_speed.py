"""Learner training speed, one core, each learner beside a peer measured in the same process.

    python benchmarks/learner_speed.py                       # every learner below
    python benchmarks/learner_speed.py --learner grawolf --episodes 1000
    python benchmarks/learner_speed.py --quick --out /tmp/learner_speed   # 100 episodes, one round

GraWoLF: self-play training on ``reach_circle_v0`` through the ordinary :class:`~agents.trainer.Trainer`
(the embedded default config: both sides GraWoLF, wolf variant), reported as simulated seconds per
wall-clock second; the peer is the same trainer with both sides ``random`` (the env's own cost plus the
trainer's), and frozen GraWoLF policies (acting only, as evaluations and challengers' opponents run). The
paper's 4000 trials took 6-7 hours of real time; the target is 1000x real time.

Each learner is one function ``bench_<name>(args) -> dict``; ``main`` runs the selected ones and prints
one table. Run it on an otherwise idle machine: the main numbers are wall-clock; the "per cpu s" column
divides by the process's CPU time instead, which is less sensitive to other processes on the machine.
A learner whose measurement raises is recorded as failed and the others still run (the DDPG comparison's
SB3 side can fail alone: see ``benchmarks/ddpg_speed.py``). Writes OUT.json and OUT.md (``--out``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the shared helpers (_cli, _results)
from _cli import Deadline, add_common_arguments, out_path, pick, run_trainer
from _results import Failed, Sides, write_results

from agents.config import load_run_config
from agents.runner import Runner, episode_seed
from agents.trainer import Trainer

TARGET_REALTIME = 1000  # GraWoLF self-play training, simulated seconds per wall-clock second


def _pin_one_core() -> None:
    # One core, as the target says; numpy's BLAS threads would otherwise spread the small matmuls.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def _train(overrides: list[str], episodes: int, seconds: float | None = None) -> tuple[float, float, float, int, int]:
    """(wall seconds, CPU seconds, simulated seconds, env steps, episodes) of ``episodes`` training
    episodes, or of those trained before ``seconds`` passed (checked every 50 episodes)."""
    config = load_run_config(None, [f"train.episodes={episodes}", "eval.every=0", "train.progress=off", *overrides])
    trainer = Trainer(config)
    started, cpu = time.perf_counter(), time.process_time()
    history = run_trainer(trainer, seconds).history
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    rows = [r for r in history if r["kind"] == "episode"]
    return wall, cpu, sum(r["time"] for r in rows), sum(r["steps"] for r in rows), len(rows)


def _frozen(
    trainer_overrides: list[str], train_episodes: int, episodes: int, seconds: float | None = None
) -> tuple[float, float, float, int, int]:
    """Trained GraWoLF policies acting only (no learning), as in evaluations. ``seconds`` caps the
    training of the policies and, separately, the measured acting (checked after every episode)."""
    config = load_run_config(
        None, [f"train.episodes={train_episodes}", "eval.every=0", "train.progress=off", *trainer_overrides]
    )
    trainer = Trainer(config)
    run_trainer(trainer, seconds)
    runner: Runner = trainer.runner
    deadline = Deadline(seconds)
    results = []
    started, cpu = time.perf_counter(), time.process_time()
    for k in range(episodes):
        results.append(runner.play(episode_seed(99, k), learn=False))
        if deadline.passed():
            break
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    return wall, cpu, sum(r.time for r in results), sum(r.steps for r in results), len(results)


def bench_grawolf(args: argparse.Namespace, sides: Sides) -> dict[str, Any]:
    """The three measurements in turn, ``--rounds`` times; each row is its median round (noisy machines)."""
    episodes, seconds = args.episodes, args.seconds
    random_sides = ["learners.*.type=random", "learners.*.config={}"]
    measurements = (
        ("random v random (peer: env + trainer)", lambda: _train(random_sides, episodes, seconds)),
        ("GraWoLF self-play training", lambda: _train([], episodes, seconds)),
        ("GraWoLF frozen policies (evaluation)", lambda: _frozen([], episodes, episodes, seconds)),
    )
    rounds: dict[str, list[dict[str, float]]] = {label: [] for label, _ in measurements}
    for _ in range(args.rounds):
        for label, measure in measurements:
            wall, cpu, simulated, steps, played = measure()
            rounds[label].append(
                {
                    "episodes": played,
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
    mean_trial = train["simulated_s"] / train["episodes"]
    train["projected_4000_trials_s"] = 4000 * mean_trial / train["realtime_factor"]
    train["note"] = (
        f"target {TARGET_REALTIME}x real time: {'met' if train['realtime_factor'] >= TARGET_REALTIME else 'MISSED'}; "
        f"rounds {', '.join(f'{x:.0f}' for x in train['rounds'])}"
    )
    return {"learner": "grawolf", "env": "reach_circle_v0", "rows": rows}


def bench_ddpg(args: argparse.Namespace, sides: Sides) -> dict[str, Any]:
    """DDPG-JAL training on free_kick_v0 (the paper's schedule) beside SB3's DDPG on FreeKickJAL-v0.

    The comparison of ``benchmarks/ddpg_speed.py`` (alternating rounds, one torch thread, the same
    networks, batch, buffer, gamma, tau and learning rates, one gradient step per episode), with
    ``--episodes`` split over three rounds per side (``--quick``: one round of 100). Target: 1.5x SB3's
    episodes per second. A side that fails (SB3 missing, say) gets a ``{"failed": ...}`` row.
    """
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("ddpg_speed", Path(__file__).with_name("ddpg_speed.py"))
    ddpg_speed = sys.modules["ddpg_speed"] = importlib.util.module_from_spec(spec)  # dataclasses look it up
    spec.loader.exec_module(ddpg_speed)
    if args.quick:
        episodes, rounds = 100, 1
    else:
        episodes, rounds = max(args.episodes // 3, 100), 3
    result = ddpg_speed.compare(episodes=episodes, rounds=rounds, seconds=args.seconds, sides=sides)
    rows: dict[str, dict[str, Any]] = {}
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
    for key, error in result["failed"].items():
        rows[result["names"][key]] = Failed(error).record()
    ours, paper = result["sides"].get("ours"), result["sides"].get("paper")
    if ours is not None and result["ratio"] is not None:
        row = rows[ours.name]
        row["note"] = (
            f"{row['episodes_per_s']:.1f} episodes/s: {result['ratio']:.2f}x SB3's "
            f"({result['cpu_ratio']:.2f}x in CPU time; target {ddpg_speed.TARGET_RATIO}x)"
        )
    if paper is not None:
        row = rows[paper.name]
        row["note"] = (
            f"{row['episodes_per_s']:.1f} episodes/s; a 400 000-episode run projected at "
            f"{result['projected_400k_hours']:.2f} h of one core (target < {ddpg_speed.TARGET_FULL_RUN_HOURS} h)"
        )
    return {"learner": "ddpg", "env": "free_kick_v0", "rows": rows}


def _time_sac_macro_sides(args: argparse.Namespace, sides: dict[str, list[str]]) -> dict[str, dict[str, Any]]:
    """SAC's macro head as the free kick's JAL (``configs/free_kick/sac_jal_macro.yaml``), one trainer per
    side (its config overrides), timed in the same process.

    Every trainer warms up for 200 episodes with ``learning_starts: 512`` (so every timed episode runs
    its four updates), then trains ``--episodes`` more, in three alternating rounds (``--quick``: one
    round), so all sides see the same machine load. The sides' episodes differ once their policies do,
    so the rows also give CPU time per episode.
    """
    config_path = Path(__file__).resolve().parents[1] / "configs" / "free_kick" / "sac_jal_macro.yaml"
    rounds = 1 if args.quick else 3
    per_round = max(args.episodes // rounds, 1)
    warm_up = 200
    trainers: dict[str, Trainer] = {}
    totals: dict[str, dict[str, float]] = {}
    for label, side in sides.items():
        overrides = [
            f"train.episodes={warm_up}",
            "eval.every=0",
            "train.progress=off",
            "learners.team.config.learning_starts=512",
            *side,
        ]
        trainers[label] = Trainer(load_run_config(config_path, overrides))
        run_trainer(trainers[label], args.seconds)
        totals[label] = {"episodes": 0, "wall_s": 0.0, "cpu_s": 0.0, "simulated_s": 0.0, "steps": 0}
    for _ in range(rounds):
        for label, trainer in trainers.items():
            before = len(trainer.history)
            trainer.config.train.episodes = trainer.episode + per_round
            started, cpu = time.perf_counter(), time.process_time()
            run_trainer(trainer, args.seconds)
            episodes = [r for r in trainer.history[before:] if r["kind"] == "episode"]
            total = totals[label]
            total["wall_s"] += time.perf_counter() - started
            total["cpu_s"] += time.process_time() - cpu
            total["episodes"] += len(episodes)
            total["simulated_s"] += sum(r["time"] for r in episodes)
            total["steps"] += sum(r["steps"] for r in episodes)
    rows: dict[str, dict[str, Any]] = {}
    for label, total in totals.items():
        rows[label] = {
            **total,
            "realtime_factor": total["simulated_s"] / total["wall_s"],
            "realtime_factor_cpu": total["simulated_s"] / total["cpu_s"],
            "us_per_step": 1e6 * total["wall_s"] / total["steps"],
            "ms_cpu_per_episode": 1e3 * total["cpu_s"] / total["episodes"],
        }
        speed = total["episodes"] / total["wall_s"]
        rows[label]["note"] = f"{speed:.1f} episodes/s, {rows[label]['ms_cpu_per_episode']:.1f} ms of CPU per episode"
    return rows


def bench_sac_macro_target(args: argparse.Namespace, sides: Sides) -> dict[str, Any]:
    """The macro head's critic target summed over the four team choices (``macro_target: exact``, the
    default) beside one drawn choice per row (``sampled``), in the same process (``_time_sac_macro_sides``)."""
    modes = ("exact", "sampled")
    sides_by_label = {f"SAC macro JAL, macro_target: {m}": [f"learners.team.config.macro_target={m}"] for m in modes}
    rows = _time_sac_macro_sides(args, sides_by_label)
    exact, sampled = rows.values()
    sampled["note"] += (
        f"; {exact['ms_cpu_per_episode'] / sampled['ms_cpu_per_episode']:.2f}x the exact target's speed per CPU s"
    )
    return {"learner": "sac_macro_target", "env": "free_kick_v0", "rows": rows}


def bench_sac_update_impl(args: argparse.Namespace, sides: Sides) -> dict[str, Any]:
    """The macro head's update through autograd (``update_impl: autograd``, the default) beside the
    hand-written passes (``fused``), at the config's batch of 1024 and at 256, in the same process
    (``_time_sac_macro_sides``)."""
    sides_by_label = {
        f"SAC macro JAL, batch {batch}, update_impl: {impl}": [
            f"learners.team.config.update_impl={impl}",
            f"learners.team.config.batch_size={batch}",
        ]
        for batch in (1024, 256)
        for impl in ("autograd", "fused")
    }
    rows = _time_sac_macro_sides(args, sides_by_label)
    labels = list(rows)
    for reference, fused in zip(labels[::2], labels[1::2], strict=True):
        ratio = rows[reference]["ms_cpu_per_episode"] / rows[fused]["ms_cpu_per_episode"]
        rows[fused]["note"] += f"; {ratio:.2f}x autograd's speed per CPU s at the same batch"
    return {"learner": "sac_update_impl", "env": "free_kick_v0", "rows": rows}


def bench_sac_schedule(args: argparse.Namespace, sides: Sides) -> dict[str, Any]:
    """The macro-head JAL's update schedules that could fit the free kick's two-hour ten-seed sweep
    (29 ms of one core an episode), through the fused update: one update of 1024 rows per episode, two of
    512 (the same rows per episode in twice the gradient steps), and no update at all (what the env,
    acting and replay cost without the learner's steps; its policy does not learn, so its episodes are
    not the others' and it bounds that cost only roughly), in the same process (``_time_sac_macro_sides``)."""
    schedules = {"one update of 1024": (1, 1024), "two updates of 512": (2, 512), "no update": (0, 1024)}
    sides_by_label = {
        f"SAC macro JAL, fused, {label}": [
            "learners.team.config.update_impl=fused",
            f"learners.team.config.updates_per_episode={updates}",
            f"learners.team.config.batch_size={batch}",
        ]
        for label, (updates, batch) in schedules.items()
    }
    rows = _time_sac_macro_sides(args, sides_by_label)
    one, two, _ = rows.values()
    two["note"] += f"; {two['ms_cpu_per_episode'] / one['ms_cpu_per_episode']:.2f}x one update of 1024's time"
    return {"learner": "sac_schedule", "env": "free_kick_v0", "rows": rows}


BENCHMARKS: dict[str, Callable[[argparse.Namespace, Sides], dict[str, Any]]] = {
    "grawolf": bench_grawolf,
    "ddpg": bench_ddpg,
    "sac_macro_target": bench_sac_macro_target,
    "sac_update_impl": bench_sac_update_impl,
    "sac_schedule": bench_sac_schedule,
}
COLUMNS = ("episodes", "wall_s", "cpu_s", "simulated_s", "realtime_factor", "realtime_factor_cpu", "us_per_step")


def build_parser() -> argparse.ArgumentParser:
    """The script's options (``marl bench learner-speed --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--learner", nargs="+", choices=sorted(BENCHMARKS), default=sorted(BENCHMARKS))
    parser.add_argument("--episodes", type=int, default=None, help="training episodes per measurement (1000)")
    parser.add_argument("--rounds", type=int, default=None, help="GraWoLF: repeat the measurements, report the median")
    parser.add_argument("--all-cores", action="store_true", help="do not pin the process to one core")
    add_common_arguments(
        parser,
        "learner_speed",
        quick="100 episodes, one round (DDPG: one round of 100 episodes per side after the warm-ups)",
        seconds="caps each measurement at S seconds of wall time: it stops after --episodes episodes or S "
        "seconds, whichever comes first (training reads the clock every 50 episodes), and the row reports the "
        "episodes it ran; DDPG: caps each round of each side",
        json_alias=True,
    )
    return parser


def markdown(results: dict[str, Any]) -> str:
    """One table per learner, failed rows with their error."""
    lines = [f"Learner training speed, `{results['command']}`:", ""]
    for result in results["learners"]:
        lines += [
            f"**{result['learner']}** on {result['env']}",
            "",
            "| run | episodes | wall s | cpu s | sim s | x real time | (per cpu s) | us/step |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for label, row in result["rows"].items():
            if "failed" in row:
                lines.append(f"| {label} | failed: {row['failed']} | | | | | | |")
                continue
            episodes, *rest = (row[column] for column in COLUMNS)
            cells = [f"{episodes}", *(f"{value:.2f}" for value in rest[:2]), f"{rest[2]:.1f}"]
            cells += [f"{rest[3]:.0f}", f"{rest[4]:.0f}", f"{rest[5]:.1f}"]
            lines.append(f"| {label} | {' | '.join(cells)} |")
            if "note" in row:
                lines.append(f"| | {row['note']} | | | | | | |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.episodes = pick(args.episodes, args.quick, 100, 1000)
    args.rounds = pick(args.rounds, args.quick, 1, 3)
    for flag, value in (("--episodes", args.episodes), ("--rounds", args.rounds)):
        if value < 1:
            parser.error(f"{flag} must be at least 1, got {value}")
    out = out_path(args)
    if not args.all_cores:
        _pin_one_core()
    sides = Sides()
    results = []
    for name in args.learner:
        # Our learner's measurement raising is our failure (exit 1), after the other learners ran.
        result = sides.run(name, lambda name=name: BENCHMARKS[name](args, sides), ours=True)
        if isinstance(result, Failed):
            results.append({"learner": name, "env": "", "rows": {name: result.record()}})
            continue
        results.append(result)
        print(f"\n{name} on {result['env']} (one core, {os.cpu_count()} cores on the machine)")
        print(
            f"{'run':42s} {'episodes':>8s} {'wall s':>7s} {'cpu s':>7s} {'sim s':>8s} {'x real time':>11s} "
            f"{'(per cpu s)':>11s} {'us/step':>8s}"
        )
        for label, row in result["rows"].items():
            if "failed" in row:
                print(f"{label:42s} failed: {row['failed']}")
                continue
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
    command = " ".join(["python", "benchmarks/learner_speed.py", *(sys.argv[1:] if argv is None else argv)])
    summary = {"command": command, "cores": os.cpu_count(), "learners": results}
    write_results(out, summary, markdown(summary))
    return sides.exit_code()


if __name__ == "__main__":
    sys.exit(main())
