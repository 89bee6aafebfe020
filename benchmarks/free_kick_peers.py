"""The free-kick: our DDPG (JAL and IL) against Stable-Baselines3 on equal episode budgets.

    python benchmarks/free_kick_peers.py --quick      # minutes: plumbing-sized budgets
    python benchmarks/free_kick_peers.py              # 3 seeds x 5000 episodes per learner (hours)
    python benchmarks/free_kick_peers.py --seconds 120   # each training run stops after 120 s at most

Every learner trains from scratch for the same number of free-kick episodes with the same seeds, and
every trained policy is validated the same way: 50 seeded episodes (seeds 1 000 000 + k) with
exploration off, the goal rate and the outcome counts, plus a validation every ``--validate-every``
episodes during training for the learning curve. Wall time is the training time of one run.

* **joint-action view** (``FreeKickJAL-v0``, team reward): our DDPG-JAL (``configs/free_kick/ddpg_jal.yaml``)
  against SB3 ``DDPG``, ``TD3``, ``SAC`` and ``PPO``. The off-policy peers get our Table 1 settings
  (64-48-32 networks, buffer 100 000, batch 4000, gamma 0.9, tau 0.01, learning rate 1e-3, one gradient
  step per episode, 4000 warm-up steps); their exploration is their own (Gaussian noise 0.1 for
  DDPG/TD3, entropy for SAC), since the paper's macro-epsilon scheme is ours. PPO keeps SB3's defaults
  apart from the network. SB3 bootstraps with ``gamma`` per decision whatever the decision's duration;
  ours uses ``gamma ** duration`` (a semi-Markov target), which is part of what is compared.
* **independent learners** (``free_kick_v0``, individual rewards, one policy shared by both attackers):
  our DDPG-IL (``configs/free_kick/ddpg_il.yaml``) against SB3 ``PPO`` and ``SAC`` through SuperSuit
  (``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``: both attackers become two rows of one
  vectorised env, so one SB3 policy acts for both). SuperSuit's vec env takes no ``seed=`` in SB3, so
  it is seeded through its ``reset``.

A peer whose package is missing, or that raises, is recorded as failed with the error's first line
and the other learners still run (exit status 0 unless one of ours failed). Results go to
``benchmarks/results/free_kick_peers.{json,md}`` (``--out``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # for _results

from _cli import Deadline, add_common_arguments, out_path, pick, run_trainer
from _results import (
    INSTALL_BENCH,
    INSTALL_RLLIB,
    Failed,
    Sides,
    not_measured,
    results_header,
    seconds_note,
    write_results,
)

import marl_envs  # noqa: F401  (registers FreeKickJAL-v0)
from agents.config import load_run_config
from agents.evaluation import evaluate, policy_config
from agents.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
VALIDATION_SEED = 1_000_000
TABLE1 = {"buffer_size": 100_000, "batch_size": 4000, "gamma": 0.9, "tau": 0.01, "learning_rate": 1e-3}
NET = [64, 48, 32]


# -- ours ---------------------------------------------------------------------------------------------
def ours(approach: str, seed: int, args: argparse.Namespace, work: Path) -> dict:
    overrides = [
        f"seed={seed}",
        f"train.episodes={args.episodes}",
        f"eval.every={args.validate_every}",
        f"eval.episodes={args.validation_episodes}",
        f"eval.seed={VALIDATION_SEED}",
        "checkpoint.every=0",
    ]
    config = load_run_config(ROOT / "configs" / "free_kick" / f"ddpg_{approach}.yaml", overrides=overrides)
    run_dir = work / f"ddpg_{approach}_seed{seed}"
    start = time.perf_counter()
    trainer = Trainer(config, run_dir, progress=False)
    result = run_trainer(trainer, args.seconds)  # to --episodes, or until --seconds pass
    wall = time.perf_counter() - start
    curve = [
        (row["episode"], row.get("outcome/goal", 0) / row["episodes"])
        for row in result.history
        if row["kind"] == "eval"
    ]
    final = evaluate(policy_config(run_dir)[0], args.validation_episodes, VALIDATION_SEED)
    # JAL: both attackers receive the team reward, count it once; IL: the two individual returns add up.
    team_return = final["return/attacker_0/mean"] + (final["return/attacker_1/mean"] if approach == "il" else 0.0)
    goal_rate = final.get("outcome/goal", 0) / final["episodes"]
    return _record(goal_rate, _outcomes(final), team_return, curve, wall, trainer.episode)


def _outcomes(summary: dict) -> dict[str, int]:
    return {k.split("/", 1)[1]: int(v) for k, v in summary.items() if k.startswith("outcome/")}


def _record(goal_rate: float, outcomes: dict, mean_return: float, curve: list, wall: float, episodes: int) -> dict:
    return {
        "goal_rate": float(goal_rate),
        "outcomes": outcomes,
        "mean_return": float(mean_return),
        "curve": curve,
        "train_wall_s": wall,
        "train_episodes": int(episodes),  # the budget, or fewer where --seconds stopped the run
    }


# -- Stable-Baselines3 --------------------------------------------------------------------------------
def _sb3_model(algo: str, env: Any, seed: int | None, train_freq: tuple[int, str] = (1, "episode")):
    import stable_baselines3 as sb3
    from stable_baselines3.common.noise import NormalActionNoise

    cls = getattr(sb3, algo)
    n_actions = env.action_space.shape[-1]
    if algo == "PPO":
        return cls("MlpPolicy", env, policy_kwargs={"net_arch": NET}, seed=seed, device="cpu", verbose=0)
    kwargs = {
        "policy_kwargs": {"net_arch": NET},
        "buffer_size": TABLE1["buffer_size"],
        "batch_size": TABLE1["batch_size"],
        "gamma": TABLE1["gamma"],
        "tau": TABLE1["tau"],
        "learning_rate": TABLE1["learning_rate"],
        "train_freq": train_freq,
        "gradient_steps": 1,
        "learning_starts": 4000,
        "seed": seed,
        "device": "cpu",
        "verbose": 0,
    }
    if algo in ("DDPG", "TD3"):
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), 0.1 * np.ones(n_actions))
    return cls("MlpPolicy", env, **kwargs)


def _episode_counter(max_episodes: int, every: int, validate, seconds: float | None = None):
    """An SB3 callback: counts finished episodes over all env rows, validates, stops at the budget (or
    at the first finished episode after ``seconds``)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeBudget(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes, self.curve = 0, []
            self.deadline = Deadline(seconds)

        def _on_step(self) -> bool:
            done = int(np.sum(self.locals["dones"]))
            for _ in range(done):
                self.episodes += 1
                if every and self.episodes % every == 0:
                    self.curve.append((self.episodes, validate(self.model)[0]))
            return self.episodes < max_episodes and not (done and self.deadline.passed())

    return EpisodeBudget()


def validate_jal(model, episodes: int) -> tuple[float, dict[str, int], float]:
    """Goal rate, outcomes and mean team return of an SB3 policy on FreeKickJAL-v0 (deterministic).

    The validation view has ``gamma=1``, so its rewards add up to the plain team return, comparable with
    our evaluation's undiscounted return.
    """
    import gymnasium as gym

    env = gym.make("marl_envs/FreeKickJAL-v0", gamma=1.0)
    outcomes: dict[str, int] = {}
    total = 0.0
    for k in range(episodes):
        obs, info = env.reset(seed=VALIDATION_SEED + k)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = terminated or truncated
        outcomes[info["outcome"]] = outcomes.get(info["outcome"], 0) + 1
    return outcomes.get("goal", 0) / episodes, outcomes, total / episodes


def validate_il(model, episodes: int) -> tuple[float, dict[str, int], float]:
    """Goal rate, outcomes and mean summed return of one SB3 policy acting for both attackers."""
    from marl_envs import free_kick_v0

    env = free_kick_v0.parallel_env(reward_mode="individual")
    outcomes: dict[str, int] = {}
    total = 0.0
    for k in range(episodes):
        obs, infos = env.reset(seed=VALIDATION_SEED + k)
        while env.agents:
            batch = np.stack([obs[a] for a in env.agents])
            actions, _ = model.predict(batch, deterministic=True)
            obs, rewards, _, _, infos = env.step(dict(zip(env.agents, actions, strict=True)))
            total += sum(rewards.values())
        outcome = next(iter(infos.values()))["outcome"]
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    return outcomes.get("goal", 0) / episodes, outcomes, total / episodes


def sb3_jal(algo: str, seed: int, args: argparse.Namespace, work: Path) -> dict:
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make("marl_envs/FreeKickJAL-v0"))
    env.reset(seed=seed)
    model = _sb3_model(algo, env, seed)
    counter = _episode_counter(
        args.episodes, args.validate_every, lambda m: validate_jal(m, args.validation_episodes), args.seconds
    )
    start = time.perf_counter()
    model.learn(total_timesteps=10**9, callback=counter)
    wall = time.perf_counter() - start
    goal_rate, outcomes, mean_return = validate_jal(model, args.validation_episodes)
    return _record(goal_rate, outcomes, mean_return, counter.curve, wall, counter.episodes)


def sb3_il(algo: str, seed: int, args: argparse.Namespace, work: Path) -> dict:
    import supersuit as ss

    from marl_envs import free_kick_v0

    vec = ss.pettingzoo_env_to_vec_env_v1(free_kick_v0.parallel_env(reward_mode="individual"))
    vec = ss.concat_vec_envs_v1(vec, 1, base_class="stable_baselines3")
    # SuperSuit's SB3 wrapper cannot take a seed (its reset(seed=) calls a missing seed()): seed the
    # underlying vec env's reset once; SB3's later unseeded resets continue that env's seeded RNG.
    vec.venv.reset(seed=seed)
    from stable_baselines3.common.utils import set_random_seed

    set_random_seed(seed)  # SB3's own seeding of torch/numpy/random, which model(seed=) would do
    # SB3 trains per episode only with a single env row; with two rows, one gradient step every 20
    # vec steps is one per free-kick episode at most (episodes last at most 20 steps).
    model = _sb3_model(algo, vec, seed=None, train_freq=(20, "step"))
    model.action_space.seed(seed)
    # Each free-kick episode ends both attackers' rows at once: two row-dones make one episode.
    counter = _episode_counter(
        2 * args.episodes, 2 * args.validate_every, lambda m: validate_il(m, args.validation_episodes), args.seconds
    )
    start = time.perf_counter()
    model.learn(total_timesteps=10**9, callback=counter)
    wall = time.perf_counter() - start
    goal_rate, outcomes, mean_return = validate_il(model, args.validation_episodes)
    curve = [(episodes // 2, rate) for episodes, rate in counter.curve]
    return _record(goal_rate, outcomes, mean_return, curve, wall, counter.episodes // 2)


# -- RLlib --------------------------------------------------------------------------------------------
def rllib_il(algo: str, seed: int, args: argparse.Namespace, work: Path) -> dict:
    """RLlib (new API stack) PPO or SAC with one policy shared by both attackers, ``ParallelPettingZooEnv``."""
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.algorithms.sac import SACConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    from marl_envs import free_kick_v0

    register_env(
        "marl_envs_free_kick", lambda cfg: ParallelPettingZooEnv(free_kick_v0.parallel_env(reward_mode="individual"))
    )
    # No dashboard; Ray's token authentication (its default) guards the ports it opens.
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        config = (
            (SACConfig() if algo == "SAC" else PPOConfig())
            .environment("marl_envs_free_kick")
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, episode, **kwargs: "shared")
            # SAC: sample about one episode (20 steps) per iteration, then one batch-4000 update, like ours.
            .env_runners(num_env_runners=0, rollout_fragment_length=20 if algo == "SAC" else "auto")
            .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=NET))
            .reporting(min_time_s_per_iteration=0, min_sample_timesteps_per_iteration=0)
            .debugging(seed=seed)
        )
        if algo == "SAC":
            config = config.training(
                gamma=TABLE1["gamma"],
                actor_lr=TABLE1["learning_rate"],
                critic_lr=TABLE1["learning_rate"],
                alpha_lr=TABLE1["learning_rate"],
                tau=TABLE1["tau"],
                train_batch_size_per_learner=TABLE1["batch_size"],
                replay_buffer_config={"type": "MultiAgentEpisodeReplayBuffer", "capacity": TABLE1["buffer_size"]},
                num_steps_sampled_before_learning_starts=4000,
            )
        else:
            config = config.training(gamma=TABLE1["gamma"], train_batch_size_per_learner=2000, minibatch_size=256)
        trainer = config.build_algo()
        curve, episodes, next_validation = [], 0, args.validate_every
        start = time.perf_counter()
        deadline = Deadline(args.seconds)
        validating = 0.0
        while episodes < args.episodes and not deadline.passed():
            episodes = int(trainer.train()["env_runners"].get("num_episodes_lifetime", 0))
            if args.validate_every and episodes >= next_validation:
                t0 = time.perf_counter()
                curve.append((episodes, validate_rllib(trainer.get_module("shared"), args.validation_episodes)[0]))
                validating += time.perf_counter() - t0
                next_validation += args.validate_every
        wall = time.perf_counter() - start - validating
        goal_rate, outcomes, mean_return = validate_rllib(trainer.get_module("shared"), args.validation_episodes)
        trainer.stop()
    finally:
        ray.shutdown()
    return _record(goal_rate, outcomes, mean_return, curve, wall, episodes)


def validate_rllib(module: Any, episodes: int) -> tuple[float, dict[str, int], float]:
    """Goal rate, outcomes and summed return of an RLlib module acting for both attackers (deterministic)."""
    import torch
    from ray.rllib.core.columns import Columns
    from ray.rllib.utils.spaces.space_utils import unsquash_action

    from marl_envs import free_kick_v0

    env = free_kick_v0.parallel_env(reward_mode="individual")
    space = env.action_space("attacker_0")
    dist_cls = module.get_inference_action_dist_cls()
    outcomes: dict[str, int] = {}
    total = 0.0
    for k in range(episodes):
        obs, infos = env.reset(seed=VALIDATION_SEED + k)
        while env.agents:
            batch = torch.as_tensor(np.stack([obs[a] for a in env.agents]))
            with torch.no_grad():
                inputs = module.forward_inference({Columns.OBS: batch})[Columns.ACTION_DIST_INPUTS]
            raw = dist_cls.from_logits(inputs).to_deterministic().sample().numpy()
            # RLlib's env runner maps the module's [-1, 1] actions onto the Box and clips: do the same.
            actions = {
                agent: np.clip(unsquash_action(a, space), space.low, space.high).astype(np.float32)
                for agent, a in zip(env.agents, raw, strict=True)
            }
            obs, rewards, _, _, infos = env.step(actions)
            total += sum(rewards.values())
        outcome = next(iter(infos.values()))["outcome"]
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    return outcomes.get("goal", 0) / episodes, outcomes, total / episodes


# -- driver -------------------------------------------------------------------------------------------
def learners() -> dict[str, dict[str, tuple[str, Any]]]:
    return {
        "jal": {
            "ddpg_jal": ("DDPG-JAL (ours)", lambda s, a, w: ours("jal", s, a, w)),
            **{
                f"sb3_{n.lower()}": (f"SB3 {n}", lambda s, a, w, n=n: sb3_jal(n, s, a, w))
                for n in ("DDPG", "TD3", "SAC", "PPO")
            },
        },
        "il": {
            "ddpg_il": ("DDPG-IL (ours, shared actor-critic)", lambda s, a, w: ours("il", s, a, w)),
            **{
                f"sb3_{n.lower()}_ss": (f"SB3 {n} + SuperSuit (shared policy)", lambda s, a, w, n=n: sb3_il(n, s, a, w))
                for n in ("PPO", "SAC")
            },
            **{
                f"rllib_{n.lower()}": (
                    f"RLlib {n} (new API stack, shared policy)",
                    lambda s, a, w, n=n: rllib_il(n, s, a, w),
                )
                for n in ("PPO", "SAC")
            },
        },
    }


def summarise(per_seed: list[dict]) -> dict:
    rates = [r["goal_rate"] for r in per_seed]
    returns = [r["mean_return"] for r in per_seed]
    return {
        "goal_rate_mean": float(np.mean(rates)),
        "goal_rate_std": float(np.std(rates)),
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "wall_s_mean": float(np.mean([r["train_wall_s"] for r in per_seed])),
    }


def learner_table(title: str, learners: dict[str, dict]) -> list[str]:
    """Markdown lines: a bold title, then one row per learner (also used by benchmarl_free_kick.py)."""
    lines = [
        f"**{title}**",
        "",
        "| learner | final goal rate | per seed | validation return | most common outcome | train wall / run |",
        "|---|---|---|---|---|---|",
    ]
    for label, data in learners.items():
        if "summary" not in data:  # failed (or "skipped" in older results), with the reason
            lines.append(f"| {label} | {not_measured(data) or 'no result'} | | | | |")
            continue
        s = data["summary"]
        per_seed = ", ".join(f"{r['goal_rate']:.2f}" for r in data["per_seed"])
        outcomes: dict[str, int] = {}
        for r in data["per_seed"]:
            for name, count in r["outcomes"].items():
                outcomes[name] = outcomes.get(name, 0) + count
        common = max(outcomes, key=outcomes.get) if outcomes else "-"
        lines.append(
            f"| {label} | {s['goal_rate_mean']:.2f} ± {s['goal_rate_std']:.2f} | {per_seed} | "
            f"{s['return_mean']:.2f} ± {s['return_std']:.2f} | {common} | {s['wall_s_mean']:.0f} s |"
        )
    return [*lines, ""]


def markdown(results: dict) -> str:
    lines = [
        f"Free-kick, {results['episodes']} training episodes per run, seeds {results['seeds']}; validation goal rate "
        f"over {results['validation_episodes']} seeded episodes with exploration off, mean ± std over seeds.",
        "",
        *seconds_note(results.get("seconds")),
    ]
    for view, title in (
        ("jal", "Joint-action view (FreeKickJAL-v0, team reward)"),
        ("il", "Independent learners (free_kick_v0)"),
    ):
        if view in results["views"]:
            lines += learner_table(title, results["views"][view])
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The script's options (``marl bench free-kick --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", help="default 0 1 2 (--quick: 0)")
    parser.add_argument("--episodes", type=int, help="training episodes per run (default 5000)")
    parser.add_argument("--validate-every", type=int, help="episodes between validations (default 1000)")
    parser.add_argument("--validation-episodes", type=int, help="default 50")
    parser.add_argument("--views", nargs="+", choices=["jal", "il"], default=["jal", "il"])
    parser.add_argument("--only", nargs="+", help="learner keys, e.g. ddpg_jal sb3_ddpg (default: all)")
    add_common_arguments(
        parser,
        "free_kick_peers",
        quick="1 seed, 300 episodes, a validation every 100, 20 validation episodes",
        seconds="caps each training run: it stops after --episodes episodes or S seconds, whichever comes first "
        "(ours reads the clock every 50 episodes, SB3 at each finished episode, RLlib after each training "
        "iteration), and the record has the episodes trained; the final validation keeps its budget",
    )
    return parser


# Which of the learner keys are ours (their failure is ours: exit 1) and how to get the peers.
OURS = ("ddpg_jal", "ddpg_il")


def install_hint(key: str) -> str:
    return INSTALL_RLLIB if key.startswith("rllib_") else INSTALL_BENCH


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.seeds = pick(args.seeds, args.quick, [0], [0, 1, 2])
    args.episodes = pick(args.episodes, args.quick, 300, 5000)
    args.validate_every = pick(args.validate_every, args.quick, 100, 1000)
    args.validation_episodes = pick(args.validation_episodes, args.quick, 20, 50)
    for flag, value in (("--episodes", args.episodes), ("--validation-episodes", args.validation_episodes)):
        if value < 1:
            parser.error(f"{flag} must be at least 1, got {value}")
    if args.validate_every < 0:
        parser.error(f"--validate-every must be 0 (none) or more, got {args.validate_every}")
    known = {key for view in learners().values() for key in view}
    unknown = sorted(set(args.only or ()) - known)
    if unknown:
        parser.error(f"--only: unknown learner key(s) {unknown}; choose from {sorted(known)}")
    out = out_path(args)
    results: dict[str, Any] = {
        **results_header("benchmarks/free_kick_peers.py", argv, args.seeds, args.episodes, args.validation_episodes),
        "seconds": args.seconds,
        "views": {},
    }
    sides = Sides()
    with tempfile.TemporaryDirectory(prefix="free_kick_peers_") as tmp:
        for view in args.views:
            results["views"][view] = {}
            for key, (label, fn) in learners()[view].items():
                if args.only and key not in args.only:
                    continue
                per_seed = sides.run(
                    label,
                    lambda fn=fn: [fn(seed, args, Path(tmp)) for seed in args.seeds],
                    ours=key in OURS,
                    install=install_hint(key),
                )
                if isinstance(per_seed, Failed):
                    results["views"][view][label] = per_seed.record()
                    continue
                results["views"][view][label] = {"per_seed": per_seed, "summary": summarise(per_seed)}
                print(f"{label}: {results['views'][view][label]['summary']}", flush=True)
    write_results(out, results, markdown(results))
    return sides.exit_code()


if __name__ == "__main__":
    raise SystemExit(main())
