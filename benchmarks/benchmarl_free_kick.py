"""The free-kick (independent-learner view) with BenchMARL's IDDPG and MADDPG as peers.

    .venv-benchmarl/bin/python benchmarks/benchmarl_free_kick.py --quick                 # minutes: 1 seed x 300
    .venv-benchmarl/bin/python benchmarks/benchmarl_free_kick.py --seeds 0 1 --episodes 2000

BenchMARL pins its own TorchRL, so this runs from a separate virtualenv, made in the checkout with

    python -m venv .venv-benchmarl
    .venv-benchmarl/bin/pip install -c constraints.txt torch==2.13.0   # the CPU build first
    .venv-benchmarl/bin/pip install torch==2.13.0 benchmarl            # keeps that torch
    .venv-benchmarl/bin/pip install -c constraints.txt -e .

Run elsewhere (``marl bench benchmarl`` in the project's own venv, say), each learner is recorded as
failed with that recipe and the run exits 0. The BenchMARL side (custom task, training, validation) is
in ``benchmarks/_benchmarl_task.py``, imported only when a learner runs.

``free_kick_v0`` (``reward_mode="individual"``) is plugged into BenchMARL as a custom task: a
:class:`benchmarl.environments.TaskClass` whose env is ``torchrl.envs.PettingZooWrapper`` around our
ParallelEnv, with both attackers in one group ``"attacker"`` (TorchRL groups agents by name prefix) and
no mask (both attackers always end together). TorchRL turns every info entry into a tensor, so the
string/``None``/dict entries of our infos (``outcome``, ``macro_action``, ``kick``, ``reward_terms``) are
dropped by a thin wrapper; the numeric ones pass through.

Both algorithms share the actor within the group (BenchMARL's ``share_policy_params``) and the critic
(``share_param_critic``); IDDPG's critic sees one attacker's observation and action, MADDPG's the
group's. Settings follow Table 1 as far as BenchMARL has them: 64-48-32 ReLU networks, gamma 0.9,
learning rate 1e-3 (actor and critic), polyak tau 0.01, replay 100 000 frames. A BenchMARL frame is one
env step of the whole group (two agent transitions), so the batch of 2000 frames and the 2000 random
warm-up frames are the paper's 4000 agent transitions. Exploration is BenchMARL's own (additive
Gaussian noise on the tanh-mapped action, sigma 0.8 annealed to 0.01), as the SB3/RLlib peers keep theirs.

BenchMARL's loop is driven by frames; ours and the peers' by episodes, and free-kick episodes are
often far shorter than their 20-step cap (a first kick into the defender ends one after a few steps).
So the run collects 200-frame batches under a cap of ``episodes * 20`` frames and a callback
(:class:`EpisodeBudget`) makes it episode-driven: one gradient step per episode finished, the noise
annealed over the first third of the episode budget, and a stop after the batch that reaches the
budget (the overshoot, under one batch, is reported with the episodes actually run). ``--seconds S``
also stops a run at the first training iteration that ends after S seconds.

Validation is that of ``benchmarks/free_kick_peers.py``: 50 episodes of our env with seeds
1 000 000 + k, exploration off (TorchRL's deterministic exploration type, which drops the noise), goal
rate, outcome counts and the summed return of both attackers. Results go to
``benchmarks/results/benchmarl_free_kick{_quick}.{json,md}`` (``--out``). BenchMARL's own evaluation, loggers and
checkpoints are off; its output folder is a temporary directory.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

# The free-kick peers' shared summary and table, the shared flags and the results writer.
sys.path.insert(0, str(Path(__file__).resolve().parent))
import free_kick_peers as peers
from _cli import add_common_arguments, out_path, pick
from _results import Failed, Sides, results_header, write_results

# BenchMARL pins its own TorchRL: how to get it, in the line of a run where it is missing.
INSTALL_BENCHMARL = (
    "in a venv of its own, as BenchMARL pins TorchRL: python -m venv .venv-benchmarl && "
    ".venv-benchmarl/bin/pip install -c constraints.txt torch==2.13.0 && "
    ".venv-benchmarl/bin/pip install torch==2.13.0 benchmarl && .venv-benchmarl/bin/pip install -c constraints.txt "
    "-e ., then run .venv-benchmarl/bin/python benchmarks/benchmarl_free_kick.py"
)


# -- driver -------------------------------------------------------------------------------------------
LEARNERS = {
    "iddpg": ("BenchMARL IDDPG (shared actor, per-agent critic)", "IDDPG"),
    "maddpg": ("BenchMARL MADDPG (shared actor, centralised critic)", "MADDPG"),
}


def summarise(per_seed: list[dict]) -> dict:
    return {
        **peers.summarise(per_seed),
        "train_episodes_mean": float(np.mean([r["train_episodes"] for r in per_seed])),
    }


def markdown(results: dict) -> str:
    """The learners' table (failed ones with their error) and the episodes each actually trained."""
    lines = [
        f"Free-kick, {results['episodes']} training episodes per run, seeds {results['seeds']}; validation goal "
        f"rate over {results['validation_episodes']} seeded episodes with exploration off, mean ± std over seeds.",
        "",
        *peers.learner_table("Independent learners (free_kick_v0), BenchMARL / TorchRL", results["learners"]),
    ]
    trained = [
        f"{label.split(' (')[0]} {data['summary']['train_episodes_mean']:.0f}"
        for label, data in results["learners"].items()
        if "summary" in data
    ]
    if trained:
        lines += [
            "Episodes actually trained per run (the budget plus the rest of the last 200-frame batch, or fewer "
            f"where --seconds stopped it): {', '.join(trained)}.",
            "",
        ]
    return "\n".join(lines)


def train(algo: str, seed: int, args: argparse.Namespace, work: Path) -> dict:
    """One BenchMARL training run and its validation (imports BenchMARL: ImportError where it is missing)."""
    from _benchmarl_task import train as train_benchmarl

    return train_benchmarl(algo, seed, args, work)


def build_parser() -> argparse.ArgumentParser:
    """The script's options (``marl bench benchmarl --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", help="default 0 1 (--quick: 0)")
    parser.add_argument("--episodes", type=int, help="training episodes per run (default 2000)")
    parser.add_argument("--validation-episodes", type=int, default=50)
    parser.add_argument("--only", nargs="+", choices=sorted(LEARNERS), help="default: both")
    add_common_arguments(
        parser,
        "benchmarl_free_kick",
        quick="1 seed, 300 episodes",
        seconds="caps each training run: it stops after --episodes episodes or at the first training "
        "iteration that ends after S seconds, whichever comes first; the record has the episodes trained",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.seeds = pick(args.seeds, args.quick, [0], [0, 1])
    args.episodes = pick(args.episodes, args.quick, 300, 2000)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    if args.validation_episodes < 1:
        parser.error(f"--validation-episodes must be at least 1, got {args.validation_episodes}")
    out = out_path(args)
    results: dict[str, Any] = {
        **results_header(
            "benchmarks/benchmarl_free_kick.py", argv, args.seeds, args.episodes, args.validation_episodes
        ),
        "seconds": args.seconds,
        "learners": {},
    }
    sides = Sides()  # every learner here is a peer: failures are recorded, the exit status stays 0
    with tempfile.TemporaryDirectory(prefix="benchmarl_free_kick_") as tmp:
        for key, (label, algo) in LEARNERS.items():
            if args.only and key not in args.only:
                continue
            per_seed = sides.run(
                label,
                lambda algo=algo: [train(algo, seed, args, Path(tmp)) for seed in args.seeds],
                install=INSTALL_BENCHMARL,
            )
            if isinstance(per_seed, Failed):
                results["learners"][label] = per_seed.record()
                continue
            results["learners"][label] = {"per_seed": per_seed, "summary": summarise(per_seed)}
            print(f"{label}: {results['learners'][label]['summary']}", flush=True)
    write_results(out, results, markdown(results))
    return sides.exit_code()


if __name__ == "__main__":
    raise SystemExit(main())
