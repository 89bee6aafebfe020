"""``marl validate``: the free-kick paper's validation of a trained run (goal rate, outcomes, convergence)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.commands import add_trust_config


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="goal rate of a trained run with exploration off, and when its validations converged",
        description=(
            "Validate a run directory as the free-kick paper does: play N seeded episodes (default 50) of its "
            "newest checkpoint with exploration off and report the goal rate, the outcome counts and the mean "
            "team return; and, from the validations recorded during training (eval rows), whether and when "
            "the run converged (first validation with goal rate 1.0)."
        ),
    )
    parser.add_argument("run", help="run directory (as written by `marl train --out DIR`)")
    parser.add_argument(
        "--checkpoint", help="checkpoint file, or a training episode with a checkpoint (default: the newest)"
    )
    parser.add_argument("--episodes", type=int, default=50, help="validation episodes (default 50)")
    parser.add_argument("--seed", type=int, default=None, help="first episode's seed (default: the run's eval.seed)")
    parser.add_argument(
        "--individual-rewards",
        action="store_true",
        help="keep the run's reward mode (default: a free-kick run is validated on the team reward)",
    )
    parser.add_argument("--history-only", action="store_true", help="only summarise the training's validations")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_trust_config(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from agents.config import load_run_dir_config
    from agents.experiments.free_kick_validation import (
        check_free_kick,
        judge_run,
        read_history,
        validate_run,
        validations_from_history,
    )

    run_dir = Path(args.run)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"run directory {run_dir} does not exist")
    # Before anything is read or played: the run's env must be the free kick (the protocol counts goals),
    # and a module:callable env id needs --trust-config (trusting it here covers validate_run below).
    config = load_run_dir_config(run_dir, trust_config=args.trust_config)
    check_free_kick(config.env.id, run_dir)
    result: dict = {"run": str(run_dir)}
    history_path = run_dir / "metrics.jsonl"
    if history_path.exists():
        validations = validations_from_history(read_history(run_dir), return_kind="agent_mean")
        result["training"] = judge_run(validations).as_dict()
        result["training"]["goal_rates"] = [[v.episode, v.goal_rate] for v in validations]
    if not args.history_only:
        checkpoint = args.checkpoint
        if checkpoint is not None and checkpoint.isdigit():
            checkpoint = int(checkpoint)
        validation, path = validate_run(
            run_dir, checkpoint, episodes=args.episodes, seed=args.seed, team_reward=not args.individual_rewards
        )
        result["validation"] = {"checkpoint": str(path), **validation.__dict__}
    if args.json:
        print(json.dumps(result))
        return 0
    training = result.get("training")
    if training is not None:
        if training["validations"] == 0:
            print("training: no validations recorded (eval.every was 0)")
        else:
            converged = (
                f"converged at episode {training['convergence_episode']}"
                if training["success"]
                else "did not converge (no validation with goal rate 1.0)"
            )
            print(
                f"training: {training['validations']} validations up to episode {training['last_episode']}; "
                f"{converged}; final goal rate {training['final_goal_rate']:.2f}, "
                f"best {training['best_goal_rate']:.2f}"
            )
    validation = result.get("validation")
    if validation is not None:
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(validation["outcomes"].items()))
        kind = "team return" if validation["return_kind"] == "team" else "mean agent return"
        print(
            f"validation of {validation['checkpoint']} (after {validation['episode']} episodes): "
            f"goal rate {validation['goal_rate']:.2f} over {validation['episodes']} episodes; "
            f"outcomes: {outcomes or 'none reported'}; {kind} {validation['mean_return']:.3f}"
        )
    return 0
