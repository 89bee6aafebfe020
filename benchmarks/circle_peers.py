"""The circle task: our GraWoLF self-play against RLlib PPO self-play, same budget, same seeds.

    python benchmarks/circle_peers.py --quick          # minutes: 2 seeds, 300 self-play trials
    python benchmarks/circle_peers.py                  # the paper's budget: 3 seeds x 4000 trials
    python benchmarks/circle_peers.py --seconds 60     # each self-play run stops after 60 s at most

Both sides train an attacker and a defender from scratch in self-play on ``reach_circle_v0`` for the
same number of trials (episodes) and seeds. Each trained pair is then measured by the same code, our
:func:`agents.evaluation.evaluate` and :func:`agents.evaluation.challenge`, with the RLlib modules
wrapped as frozen learners (``benchmarks/_rllib_policy.py``):

* **L v R**: learned attacker against a random defender; **R v L**: random attacker against the learned
  defender (the attacker's discounted reward, gamma 0.8 per second, over ``--eval-episodes``);
* **challenger**: a fresh GraWoLF attacker trained against the frozen learned defender for
  ``--challenge-episodes``, then evaluated: the defender's worst case, as in the paper;
* **feint v L**: the scripted latency fake (``marl_envs.reach_circle.scripted``'s ``feint``: circle while
  the line is blocked, dash once it opens) against the frozen learned defender, and **exploitability**,
  the better of the challenger and ``feint`` (a pure blocker's challenger may not find the fake that
  ``feint`` plays).

RLlib runs PPO on its new API stack through ``ParallelPettingZooEnv`` with one policy per agent, one
local env runner (one core, like ours), gamma 0.8 ** 0.1 per 0.1 s step (0.8 per second), and a
train batch of 2000 steps; it trains until its lifetime episode count reaches the budget. RLlib is an
optional peer (``pip install "ray[rllib]"``, which pins gymnasium 1.2.2): without it, or if it raises,
that side is recorded as failed with the error's first line and the run goes on (exit status 0 unless
our side failed). Results go to ``benchmarks/results/circle_peers.{json,md}`` (``--out``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))  # for _rllib_policy and _results

import numpy as np
from _cli import Deadline, add_common_arguments, out_path, pick, run_trainer
from _results import INSTALL_RLLIB, Failed, Sides, not_measured, seconds_note, write_results

from agents import registry
from agents.config import load_run_config, run_config_from_dict, to_dict
from agents.evaluation import challenge, evaluate, policy_config
from agents.trainer import Trainer

RESULTS = Path(__file__).resolve().parent / "results"
GAMMA_PER_SECOND = 0.8
RANDOM = {"type": "random", "frozen": True, "config": {"gamma": GAMMA_PER_SECOND, "time_unit": "seconds"}}
FEINT = {
    "type": "scripted",
    "frozen": True,
    "config": {"policy": "feint", "gamma": GAMMA_PER_SECOND, "time_unit": "seconds"},
}
MEASURES = ("L_v_R", "R_v_L", "challenger_v_L", "feint_v_L", "exploitability")


def grawolf_config() -> dict[str, Any]:
    """Our default GraWoLF hyperparameters (the embedded default config's)."""
    return to_dict(load_run_config(None).learners["attacker"].config)


def pair_config(name: str, seed: int, attacker: dict, defender: dict, episodes: int = 0) -> Any:
    return run_config_from_dict(
        {
            "name": name,
            "seed": seed,
            "env": {"id": "reach_circle", "kwargs": {}},
            "learners": {
                "attacker": {**attacker, "agents": ["attacker"]},
                "defender": {**defender, "agents": ["defender"]},
            },
            "train": {"episodes": episodes, "reward_at": "end", "progress": "lines", "progress_interval": 60.0},
            "eval": {"every": 0},
            "checkpoint": {"every": 0},
        },
        f"<{name}>",
    )


def measure_pair(label: str, attacker: dict, defender: dict, seed: int, args: argparse.Namespace, work: Path) -> dict:
    """L v R, R v L, the challenger and the scripted feint against the defender, for one trained pair."""
    l_v_r = evaluate(pair_config(f"{label}_LvR", seed, attacker, RANDOM), args.eval_episodes, args.eval_seed)
    r_v_l = evaluate(pair_config(f"{label}_RvL", seed, RANDOM, defender), args.eval_episodes, args.eval_seed)
    f_v_l = evaluate(pair_config(f"{label}_FvL", seed, FEINT, defender), args.eval_episodes, args.eval_seed)
    challenger = {"type": "grawolf", "config": grawolf_config()}
    config = pair_config(f"{label}_challenge", seed + 1000, challenger, defender, args.challenge_episodes)
    worst = challenge(config, args.challenge_episodes, args.eval_episodes, args.eval_seed, work / f"{label}_challenge")
    key = "discounted/attacker/mean"
    return {
        "L_v_R": l_v_r[key],
        "R_v_L": r_v_l[key],
        "challenger_v_L": worst[key],
        "feint_v_L": f_v_l[key],
        "exploitability": max(worst[key], f_v_l[key]),
    }


def ours(seed: int, args: argparse.Namespace, work: Path) -> dict:
    config = load_run_config(None, overrides=[f"seed={seed}", f"train.episodes={args.episodes}", "eval.every=0"])
    config.checkpoint.keep_at = []
    run_dir = work / f"grawolf_seed{seed}"
    start = time.perf_counter()
    trainer = Trainer(config, run_dir, progress=False)
    run_trainer(trainer, args.seconds)  # to --episodes, or until --seconds pass
    wall = time.perf_counter() - start
    frozen = {}
    cfg, _ = policy_config(run_dir)  # every learner frozen at the run's last checkpoint
    for side in ("attacker", "defender"):
        entry = cfg.learners[side]
        frozen[side] = {"type": entry.type, "frozen": True, "init": entry.init, "config": to_dict(entry.config)}
    result = measure_pair(f"grawolf_seed{seed}", frozen["attacker"], frozen["defender"], seed, args, work)
    return {**result, "train_wall_s": wall, "train_episodes": trainer.episode}


def rllib_ppo(seed: int, args: argparse.Namespace, work: Path) -> dict:
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    from marl_envs import reach_circle_v0

    register_env("marl_envs_reach_circle", lambda cfg: ParallelPettingZooEnv(reach_circle_v0.parallel_env(**cfg)))
    # No dashboard; Ray's token authentication (its default) guards the ports it opens.
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        config = (
            PPOConfig()
            .environment("marl_envs_reach_circle")
            .multi_agent(
                policies={"attacker", "defender"},
                policy_mapping_fn=lambda agent_id, episode, **kwargs: agent_id,
            )
            .rl_module(
                rl_module_spec=MultiRLModuleSpec(
                    rl_module_specs={"attacker": RLModuleSpec(), "defender": RLModuleSpec()}
                )
            )
            .env_runners(num_env_runners=0)
            .training(gamma=GAMMA_PER_SECOND**0.1, train_batch_size_per_learner=2000, minibatch_size=256, num_epochs=5)
            .debugging(seed=seed)
        )
        algo = config.build_algo()
        start = time.perf_counter()
        deadline = Deadline(args.seconds)
        episodes = 0
        while episodes < args.episodes:
            episodes = int(algo.train()["env_runners"]["num_episodes_lifetime"])
            if deadline.passed():
                break
        wall = time.perf_counter() - start
        paths = {}
        for side in ("attacker", "defender"):
            paths[side] = str(work / f"rllib_seed{seed}_{side}")
            algo.get_module(side).save_to_path(paths[side])
        algo.stop()
    finally:
        ray.shutdown()
    registry.LEARNERS["rllib_module"] = "_rllib_policy"
    frozen = {
        side: {
            "type": "rllib_module",
            "frozen": True,
            "config": {"checkpoint": paths[side], "gamma": GAMMA_PER_SECOND, "time_unit": "seconds"},
        }
        for side in paths
    }
    result = measure_pair(f"rllib_seed{seed}", frozen["attacker"], frozen["defender"], seed, args, work)
    return {**result, "train_wall_s": wall, "train_episodes": episodes}


def random_baseline(args: argparse.Namespace) -> dict:
    r_v_r = evaluate(pair_config("RvR", 0, RANDOM, RANDOM), args.eval_episodes, args.eval_seed)
    return {"R_v_R": r_v_r["discounted/attacker/mean"]}


def summarise(per_seed: list[dict]) -> dict:
    keys = [k for k in per_seed[0] if isinstance(per_seed[0][k], float | int)]
    return {
        k: {"mean": float(np.mean([r[k] for r in per_seed])), "std": float(np.std([r[k] for r in per_seed]))}
        for k in keys
    }


def markdown(results: dict) -> str:
    lines = [
        f"Circle task, {results['episodes']} self-play trials per run, seeds {results['seeds']}, "
        f"{results['eval_episodes']} evaluation episodes, challengers trained {results['challenge_episodes']} trials. "
        "Attacker's discounted reward (gamma 0.8/s), mean ± std over seeds; for the defender lower is better.",
        "",
        *seconds_note(results.get("seconds")),
        f"Random v random: {results['random']['R_v_R']:.3f}",
        "",
        "| learner (self-play) | L v R (attacker ↑) | R v L (defender ↓) | challenger v L ↓ | feint v L ↓ "
        "| exploitability: max(challenger, feint) ↓ | train wall time / run |",
        "|---|---|---|---|---|---|---|",
    ]
    for side, data in results["sides"].items():
        reason = not_measured(data)
        if reason is not None:
            lines.append(f"| {side} | {reason} | | | | | |")
            continue
        s = data["summary"]
        cells = [f"{s[k]['mean']:.3f} ± {s[k]['std']:.3f}" for k in MEASURES]
        lines.append(f"| {side} | {' | '.join(cells)} | {s['train_wall_s']['mean']:.1f} s |")
    return "\n".join(lines) + "\n"


PROTOCOL_KEYS = ("task", "measures", "seeds", "episodes", "seconds", "eval_episodes", "challenge_episodes")


def earlier_sides(out: Path, results: dict[str, Any]) -> dict[str, Any]:
    """The sides measured by an earlier run into ``out`` with the same protocol (else none)."""
    path = out.with_suffix(".json")
    if not path.exists():
        return {}
    earlier = json.loads(path.read_text())
    # An older file has no "seconds": it ran without a time cap, which reads as None here too.
    if any(earlier.get(key) != results[key] for key in PROTOCOL_KEYS):
        return {}
    sides = earlier.get("sides", {})
    for data in sides.values():
        data.setdefault("command", earlier.get("command"))
    return sides


def build_parser() -> argparse.ArgumentParser:
    """The script's options (``marl bench circle --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="default 0 1 2 (--quick: 0 1)")
    parser.add_argument("--episodes", type=int, default=None, help="self-play trials per run (default 4000)")
    parser.add_argument("--eval-episodes", type=int, default=None, help="default 1000")
    parser.add_argument("--challenge-episodes", type=int, default=None, help="default 4000")
    parser.add_argument("--eval-seed", type=int, default=2_000_000)
    parser.add_argument("--only", choices=["grawolf", "rllib_ppo"], nargs="+", default=["grawolf", "rllib_ppo"])
    add_common_arguments(
        parser,
        "circle_peers",
        quick="2 seeds, 300 self-play trials, 200 evaluation episodes, 300-trial challengers",
        seconds="caps each self-play training run: it stops after --episodes trials or S seconds, whichever "
        "comes first (ours reads the clock every 50 trials, RLlib after each training iteration), and the "
        "record has the trials trained; challengers and evaluations keep their budgets",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    quick = args.quick
    args.seeds = pick(args.seeds, quick, [0, 1], [0, 1, 2])
    args.episodes = pick(args.episodes, quick, 300, 4000)
    args.eval_episodes = pick(args.eval_episodes, quick, 200, 1000)
    args.challenge_episodes = pick(args.challenge_episodes, quick, 300, 4000)
    for flag, value in (
        ("--episodes", args.episodes),
        ("--eval-episodes", args.eval_episodes),
        ("--challenge-episodes", args.challenge_episodes),
    ):
        if value < 1:
            parser.error(f"{flag} must be at least 1, got {value}")
    out = out_path(args)
    results: dict[str, Any] = {
        "task": "reach_circle_v0",
        "measures": list(MEASURES),
        "command": " ".join(["python", "benchmarks/circle_peers.py", *(sys.argv[1:] if argv is None else argv)]),
        "seeds": args.seeds,
        "episodes": args.episodes,
        "seconds": args.seconds,
        "eval_episodes": args.eval_episodes,
        "challenge_episodes": args.challenge_episodes,
        "random": random_baseline(args),
        "sides": {},
    }
    # key -> (label, function of one seed, ours?, how to install it)
    everyone = {
        "grawolf": ("GraWoLF (ours, numpy)", ours, True, None),
        "rllib_ppo": ("RLlib PPO (new API stack)", rllib_ppo, False, INSTALL_RLLIB),
    }
    earlier = earlier_sides(out, results)
    sides = Sides()
    with tempfile.TemporaryDirectory(prefix="circle_peers_") as tmp:
        work = Path(tmp)
        for key, (label, fn, is_ours, install) in everyone.items():
            if key not in args.only:
                if label in earlier:  # `--only` reran the other side: keep this one's earlier measurement
                    results["sides"][label] = earlier[label]
                continue
            per_seed = sides.run(
                label, lambda fn=fn: [fn(seed, args, work) for seed in args.seeds], ours=is_ours, install=install
            )
            if isinstance(per_seed, Failed):
                results["sides"][label] = {**per_seed.record(), "command": results["command"]}
                continue
            summary = summarise(per_seed)
            results["sides"][label] = {"per_seed": per_seed, "summary": summary, "command": results["command"]}
            print(f"{label}: {results['sides'][label]['summary']}")
    write_results(out, results, markdown(results))
    return sides.exit_code()


if __name__ == "__main__":
    raise SystemExit(main())
