"""``marl evaluate``: play fixed policies of a run for N episodes and report their returns."""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from agents.commands import add_trust_config, quick_cap, rollout
from agents.config import RunConfig
from agents.evaluation import evaluate, policy_config


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate",
        help="evaluate a run's learned policies (or random ones) over N episodes",
        description=(
            "Load every learner of RUN_DIR at a checkpoint (default: the newest), freeze it, play N seeded "
            "episodes without learning and print the mean and standard deviation of each agent's discounted "
            "return (and outcome counts where the env reports them). --random replaces learners by the "
            "uniform random policy: e.g. --random defender is the paper's 'L v R'. --scripted replaces them "
            "by one of the env's scripted policies: e.g. --scripted attacker=feint plays the latency fake "
            "against the learned defender."
        ),
        epilog=(
            "examples:\n  marl evaluate runs/grawolf_reach_circle --random defender --episodes 1000\n"
            "  marl evaluate runs/grawolf_reach_circle --scripted attacker=feint\n"
            "  marl evaluate runs/grawolf_reach_circle --random defender --render mp4 eval.mp4"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("run_dir", help="a run directory written by marl train")
    parser.add_argument("--checkpoint", help="episode number or checkpoint file (default: the newest)")
    parser.add_argument("--random", nargs="+", default=[], metavar="NAME", help="learners or agents to play randomly")
    parser.add_argument(
        "--scripted",
        nargs="+",
        default=[],
        metavar="NAME=POLICY",
        help="learners or agents to play by a scripted policy of the env (reach_circle: random, centre, block, "
        "feint, lead; free_kick: pass, direct)",
    )
    parser.add_argument("--episodes", type=int, default=1000, help="episodes (default 1000)")
    parser.add_argument("--seed", type=int, default=2_000_000, help="episode k is reset with SEED + k")
    parser.add_argument("--json", dest="json_out", help="also write the result as JSON to this file")
    parser.add_argument(
        "--render",
        nargs=2,
        metavar=("FORMAT", "OUT"),
        help="also write the first --render-episodes evaluation episodes (the same seeds and players) as FORMAT "
        "('gif', or 'mp4' with the [video] extra) to OUT, through marl rollout",
    )
    parser.add_argument(
        "--render-episodes", type=int, default=3, metavar="K", help="episodes in the --render video (default 3)"
    )
    add_trust_config(parser)
    parser.set_defaults(func=run)


def parse_scripted(items: list[str]) -> dict[str, str]:
    """``["attacker=feint", ...]`` as ``{"attacker": "feint"}``, or a ValueError naming the bad item."""
    pairs = {}
    for item in items:
        name, sep, policy = item.partition("=")
        if not sep or not name or not policy:
            raise ValueError(f"--scripted {item!r}: expected NAME=POLICY, e.g. attacker=feint")
        pairs[name] = policy
    return pairs


def run(args: argparse.Namespace) -> int:
    scripted = parse_scripted(args.scripted)
    if args.render is not None:
        if args.render_episodes < 1:
            raise ValueError(f"--render-episodes must be at least 1, got {args.render_episodes}")
        fmt, _ = rollout.render_target(args.render)  # a bad format or a missing extra fails before the evaluation
        if fmt == "mp4":
            try:
                rollout.check_video_extra()
            except ImportError as err:
                print(f"marl evaluate: error: {err}", file=sys.stderr)
                return 2
    config, path = policy_config(
        args.run_dir, args.checkpoint, random=args.random, scripted=scripted, trust_config=args.trust_config
    )
    episodes = quick_cap(args.episodes, "--episodes")  # MARL_DOCS_QUICK: see agents/commands/__init__.py
    summary = evaluate(config, episodes, args.seed)
    summary["checkpoint"] = str(path)
    summary["random"] = list(args.random)
    summary["scripted"] = scripted
    print(format_summary(summary))
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(summary, indent=1))
    if args.render is not None:
        return rollout.run(_rollout_args(args, config, path, scripted, min(args.render_episodes, episodes)))
    return 0


def _rollout_args(
    args: argparse.Namespace, config: RunConfig, checkpoint: Path, scripted: dict[str, str], episodes: int
) -> argparse.Namespace:
    """``marl rollout``'s arguments for the evaluation's first ``episodes`` episodes: the same env, the run
    at the same checkpoint, the same random and scripted players (learner names as their agents), the same
    seeds. Both play through the Runner without exploration, so the video shows the evaluated episodes."""
    match = re.fullmatch(r"ep_(\d+)\.ckpt", checkpoint.name)
    if match is None:
        raise ValueError(f"--render: checkpoint {checkpoint} is not a run's ep_NNNNNNNN.ckpt, which rollout loads")
    agents_of = {name: entry.agents for name, entry in config.learners.items()}
    scripted_agents = [f"{agent}={policy}" for who, policy in scripted.items() for agent in agents_of.get(who, [who])]
    return argparse.Namespace(
        env=config.env.id,
        episodes=episodes,
        seed=args.seed,
        policy=f"{args.run_dir}@{int(match.group(1))}",
        random=list(args.random),
        scripted=scripted_agents,
        render=list(args.render),
        fps=None,
        no_title=False,
        plot=None,
    )


def format_summary(summary: dict) -> str:
    lines = [f"{summary['episodes']} episodes, mean length {summary.get('time/mean', float('nan')):.2f}"]
    agents = sorted({k.split("/")[1] for k in summary if k.startswith("discounted/")})
    for agent in agents:
        discounted = f"{summary[f'discounted/{agent}/mean']:+.4f} ± {summary[f'discounted/{agent}/std']:.4f}"
        lines.append(
            f"  {agent}: discounted {discounted}"
            f", return {summary[f'return/{agent}/mean']:+.4f} ± {summary[f'return/{agent}/std']:.4f}"
        )
    outcomes = {k.split("/", 1)[1]: v for k, v in summary.items() if k.startswith("outcome/")}
    if outcomes:
        lines.append("  outcomes: " + ", ".join(f"{k} {v}" for k, v in outcomes.items()))
    return "\n".join(lines)
