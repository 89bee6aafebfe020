"""``marl rollout``: play episodes with simple policies, report returns, optionally write a GIF or a plot."""

from __future__ import annotations

import argparse
import importlib
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from marl_envs.registration import ENVS, find_env

POLICIES = ("random", "scripted")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "rollout",
        help="play episodes with random or scripted policies and optionally write a GIF or a trajectory plot",
        description=(
            "Play N episodes of an env with uniformly random actions (seeded) or with the env's scripted "
            "team, print each episode's length, returns and outcome, and with --render gif OUT write every "
            "frame to an animated GIF, with --plot OUT.png the trajectory plot of the first episode."
        ),
    )
    parser.add_argument("env", help="env name (see `marl envs`), e.g. reach_circle")
    parser.add_argument("--episodes", type=int, default=1, help="number of episodes (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode and of the policy")
    parser.add_argument(
        "--policy",
        choices=POLICIES,
        default="random",
        help="random: uniform actions; scripted: the env's hand-written team (free_kick) (default random)",
    )
    parser.add_argument(
        "--render",
        nargs=2,
        metavar=("FORMAT", "OUT"),
        help="write the episodes as FORMAT (only 'gif') to the file OUT",
    )
    parser.add_argument("--fps", type=float, default=None, help="GIF frame rate (default: real time)")
    parser.add_argument(
        "--plot", metavar="OUT.png", help="write the trajectory plot of the first episode (envs that have one)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    gif_path = None
    if args.render is not None:
        fmt, out = args.render
        if fmt != "gif":
            raise ValueError(f"--render format must be 'gif', got {fmt!r}")
        gif_path = Path(out)
    entry = find_env(args.env)
    module = importlib.import_module(entry.module)
    plot = None
    if args.plot is not None:
        plot = getattr(module, "plot_episode", None)
        if plot is None:
            raise ValueError(
                f"env {entry.name!r} has no trajectory plot (--plot); envs with one: {_having('plot_episode')}"
            )
    make_policy = None
    if args.policy == "scripted":
        make_policy = getattr(module, "scripted_policy", None)
        if make_policy is None:
            raise ValueError(
                f"env {entry.name!r} has no scripted policy; use --policy random "
                f"(envs with a scripted team: {_having('scripted_policy')})"
            )
    kwargs: dict[str, Any] = {"render_mode": "rgb_array" if gif_path else None}
    if plot is not None:
        kwargs.update(getattr(module, "PLOT_ENV_KWARGS", {}))  # what the env records for its plot
    env = module.parallel_env(**kwargs)
    policy = make_policy(env) if make_policy is not None else None
    frames: list[np.ndarray] = []
    rng = np.random.default_rng(args.seed)
    outcomes: Counter[str] = Counter()
    for episode in range(args.episodes):
        result = play_episode(env, rng, seed=args.seed + episode, frames=frames if gif_path else None, policy=policy)
        summary = ", ".join(f"{agent} {value:+.3f}" for agent, value in result["returns"].items())
        outcome = f", outcome {result['outcome']}" if result.get("outcome") else ""
        print(f"episode {episode}: {result['steps']} steps, {result['time']:.2f} s, returns {summary}{outcome}")
        if result.get("outcome"):
            outcomes[result["outcome"]] += 1
        if episode == 0 and plot is not None:
            plot_path = Path(args.plot)
            plot_path.parent.mkdir(parents=True, exist_ok=True)
            plot(env, plot_path)
            print(f"wrote the trajectory plot of episode 0 to {plot_path}")
    if outcomes:
        counts = ", ".join(f"{name} {count}" for name, count in outcomes.most_common())
        print(f"outcomes over {args.episodes} episodes: {counts}")
    if gif_path is not None:
        from marl_envs.core.rendering import write_gif

        gif_path.parent.mkdir(parents=True, exist_ok=True)
        fps = args.fps or getattr(env, "render_fps", None) or env.metadata["render_fps"]
        write_gif(frames, gif_path, fps)
        print(f"wrote {len(frames)} frames to {gif_path}")
    env.close()
    return 0


def play_episode(
    env: Any,
    rng: np.random.Generator,
    seed: int,
    frames: list | None = None,
    policy: Callable[[dict, dict], dict] | None = None,
) -> dict[str, Any]:
    """One episode of ``policy(observations, infos) -> actions`` (uniformly random actions drawn from
    ``rng`` when None); collects rendered frames if given a list."""
    observations, infos = env.reset(seed=seed)
    for agent in env.possible_agents:
        env.action_space(agent).seed(int(rng.integers(2**31)))
    returns = dict.fromkeys(env.possible_agents, 0.0)
    steps, elapsed = 0, 0.0
    # Envs whose steps are long (free_kick: 1 s) hand over the frames in between for a smooth GIF.
    step_frames = getattr(env, "render_step_frames", None)
    if frames is not None:
        frames.extend(step_frames() if step_frames else [env.render()])
    while env.agents:
        if policy is None:
            actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        else:
            actions = policy(observations, infos)
        observations, rewards, _, _, infos = env.step(actions)
        for agent, reward in rewards.items():
            returns[agent] += float(reward)
        steps += 1
        elapsed = max((info.get("time", steps) for info in infos.values()), default=steps)
        if frames is not None:
            frames.extend(step_frames() if step_frames else [env.render()])
    outcomes = {info.get("outcome") for info in infos.values()} - {None}
    return {
        "returns": returns,
        "steps": steps,
        "time": float(elapsed),
        "outcome": outcomes.pop() if len(outcomes) == 1 else None,
    }


def _having(attribute: str) -> str:
    names = [e.name for e in ENVS if hasattr(importlib.import_module(e.module), attribute)]
    return ", ".join(names) or "none"
