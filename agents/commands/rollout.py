"""``marl rollout``: play episodes with simple policies, report returns, optionally write a GIF."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import Any

import numpy as np

from marl_envs.registration import find_env


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "rollout",
        help="play episodes with random policies and optionally write a GIF",
        description=(
            "Play N episodes of an env with uniformly random actions (seeded), print each episode's "
            "length and returns, and with --render gif OUT write every frame to an animated GIF."
        ),
    )
    parser.add_argument("env", help="env name (see `marl envs`), e.g. reach_circle")
    parser.add_argument("--episodes", type=int, default=1, help="number of episodes (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode and of the policy")
    parser.add_argument(
        "--render",
        nargs=2,
        metavar=("FORMAT", "OUT"),
        help="write the episodes as FORMAT (only 'gif') to the file OUT",
    )
    parser.add_argument("--fps", type=float, default=None, help="GIF frame rate (default: real time)")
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
    env = module.parallel_env(render_mode="rgb_array" if gif_path else None)
    frames: list[np.ndarray] = []
    rng = np.random.default_rng(args.seed)
    for episode in range(args.episodes):
        returns = play_episode(env, rng, seed=args.seed + episode, frames=frames if gif_path else None)
        summary = ", ".join(f"{agent} {value:+.3f}" for agent, value in returns["returns"].items())
        print(f"episode {episode}: {returns['steps']} steps, {returns['time']:.2f} s, returns {summary}")
    if gif_path is not None:
        from marl_envs.core.rendering import write_gif

        gif_path.parent.mkdir(parents=True, exist_ok=True)
        fps = args.fps or env.metadata["render_fps"]
        write_gif(frames, gif_path, fps)
        print(f"wrote {len(frames)} frames to {gif_path}")
    env.close()
    return 0


def play_episode(env: Any, rng: np.random.Generator, seed: int, frames: list | None = None) -> dict[str, Any]:
    """One episode of uniformly random actions drawn from ``rng``; collects frames if given a list."""
    env.reset(seed=seed)
    for agent in env.possible_agents:
        env.action_space(agent).seed(int(rng.integers(2**31)))
    returns = dict.fromkeys(env.possible_agents, 0.0)
    steps, elapsed = 0, 0.0
    if frames is not None:
        frames.append(env.render())
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        _, rewards, _, _, infos = env.step(actions)
        for agent, reward in rewards.items():
            returns[agent] += float(reward)
        steps += 1
        elapsed = max((info.get("time", steps) for info in infos.values()), default=steps)
        if frames is not None:
            frames.append(env.render())
    return {"returns": returns, "steps": steps, "time": float(elapsed)}
