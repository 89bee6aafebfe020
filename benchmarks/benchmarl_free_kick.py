"""The free-kick (independent-learner view) with BenchMARL's IDDPG and MADDPG as peers.

    .venv-benchmarl/bin/python benchmarks/benchmarl_free_kick.py --quick                 # minutes: 1 seed x 300
    .venv-benchmarl/bin/python benchmarks/benchmarl_free_kick.py --seeds 0 1 --episodes 2000

BenchMARL pins its own TorchRL, so this runs from a separate virtualenv (``.venv-benchmarl``: torch
2.13.0, benchmarl, and this package installed editable); see the report in ``benchmarks/results``.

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
budget (the overshoot, under one batch, is reported with the episodes actually run).

Validation is that of ``benchmarks/free_kick_peers.py``: 50 episodes of our env with seeds
1 000 000 + k, exploration off (TorchRL's deterministic exploration type, which drops the noise), goal
rate, outcome counts and the summed return of both attackers. Results go to
``benchmarks/results/benchmarl_free_kick{_quick}.{json,md}``. BenchMARL's own evaluation, loggers and
checkpoints are off; its output folder is a temporary directory.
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
import torch
from benchmarl.algorithms import IddpgConfig, MaddpgConfig
from benchmarl.environments import Task, TaskClass
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.experiment.callback import Callback
from benchmarl.models import MlpConfig
from benchmarl.utils import seed_everything
from pettingzoo.utils import BaseParallelWrapper
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Composite
from torchrl.envs import EnvBase, PettingZooWrapper
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marl_envs import free_kick_v0

# The free-kick peers' shared validation seed, summary and table, and the results writer.
sys.path.insert(0, str(Path(__file__).resolve().parent))
import free_kick_peers as peers
from _results import results_header, write_results

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
VALIDATION_SEED = peers.VALIDATION_SEED  # the same 50 episodes as every other free-kick peer
MAX_STEPS = 20  # free_kick_v0's default episode cap, time steps
GROUP = "attacker"
NUMERIC_INFOS = ("ready", "duration", "credited", "time", "dt", "step")
FRAMES_PER_BATCH = 200
NET = [64, 48, 32]


# -- the custom task ----------------------------------------------------------------------------------
class NumericInfos(BaseParallelWrapper):
    """Keep only the numeric info entries: TorchRL's PettingZooWrapper makes a tensor of every one."""

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        observations, infos = self.env.reset(seed=seed, options=options)
        return observations, self._numeric(infos)

    def step(self, actions: dict) -> tuple[dict, dict, dict, dict, dict]:
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        return observations, rewards, terminations, truncations, self._numeric(infos)

    @staticmethod
    def _numeric(infos: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        return {agent: {key: info[key] for key in NUMERIC_INFOS} for agent, info in infos.items()}


class FreeKickClass(TaskClass):
    """BenchMARL's view of ``free_kick_v0``: one group of the two attackers, continuous actions."""

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any):
        config = dict(self.config)
        return lambda: PettingZooWrapper(
            NumericInfos(free_kick_v0.parallel_env(**config)), use_mask=False, seed=seed, device=device
        )

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return MAX_STEPS

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def state_spec(self, env: EnvBase) -> Composite | None:
        return None

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    def observation_spec(self, env: EnvBase) -> Composite:
        return self._only(env, "observation")

    def info_spec(self, env: EnvBase) -> Composite | None:
        return self._only(env, "info")

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec

    @staticmethod
    def env_name() -> str:
        return "marl_envs"

    def _only(self, env: EnvBase, key: str) -> Composite:
        spec = env.observation_spec.clone()
        for group in self.group_map(env):
            for other in [k for k in spec[group] if k != key]:
                del spec[group][other]
        return spec


class FreeKickTask(Task):
    """The enum BenchMARL builds tasks from."""

    FREE_KICK = None

    @staticmethod
    def associated_class() -> type[TaskClass]:
        return FreeKickClass


# -- training -----------------------------------------------------------------------------------------
class EpisodeBudgetReachedError(Exception):
    """Raised by :class:`EpisodeBudget` once the run has trained on its last batch."""


class EpisodeBudget(Callback):
    """Turns BenchMARL's frame-driven loop into an episode-driven one, like our trainer's.

    After each collected batch it counts the episodes that ended in it (the group's done flag), sets the
    gradient steps of that iteration to one per finished episode (ours: one update per episode), and
    rescales the exploration noise's annealing so that sigma reaches its end value after a third of the
    *episode* budget (BenchMARL's default is a third of the frames). After training on the batch that
    reaches the budget it stops the run (by :class:`EpisodeBudgetReachedError`, caught by
    :class:`BudgetedExperiment`); the overshoot is the rest of one 200-frame batch.
    """

    def __init__(self, budget: int) -> None:
        super().__init__()
        self.budget = budget
        self.episodes = 0

    def on_batch_collected(self, batch: TensorDictBase) -> None:
        finished = int(batch.get(("next", "done")).sum())
        self.episodes += finished
        self.experiment.config.off_policy_n_optimizer_steps = max(1, finished)
        noise = self.experiment.group_policies[GROUP][-1]
        # step(frames) lowers sigma by frames * (init - end) / annealing_num_steps; make that
        # finished * (init - end) / (budget / 3).
        noise.annealing_num_steps = batch.numel() * self.budget / (3 * max(1, finished))

    def on_train_end(self, training_td: TensorDictBase, group: str) -> None:
        if self.episodes >= self.budget:
            raise EpisodeBudgetReachedError


class BudgetedExperiment(Experiment):
    """An :class:`Experiment` whose run ends when :class:`EpisodeBudget` says so."""

    def run(self) -> None:
        seed_everything(self.seed)
        try:
            self._collection_loop()
        except EpisodeBudgetReachedError:
            self.close()
        except BaseException:
            self.close()
            raise


def experiment_config(episodes: int, folder: str) -> ExperimentConfig:
    config = ExperimentConfig.get_from_yaml()
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.gamma = 0.9
    config.lr = 1e-3
    config.polyak_tau = 0.01
    config.off_policy_memory_size = 100_000
    config.off_policy_train_batch_size = 2000
    config.off_policy_init_random_frames = 2000
    config.off_policy_collected_frames_per_batch = FRAMES_PER_BATCH
    config.off_policy_n_envs_per_worker = 1
    config.off_policy_n_optimizer_steps = FRAMES_PER_BATCH // MAX_STEPS  # reset per batch by EpisodeBudget
    config.max_n_frames = episodes * MAX_STEPS
    config.max_n_iters = None
    config.evaluation = False
    config.render = False
    config.loggers = []
    config.create_json = False
    config.checkpoint_interval = 0
    config.checkpoint_at_end = False
    config.save_folder = folder
    return config


def model_config() -> MlpConfig:
    model = MlpConfig.get_from_yaml()
    model.num_cells = NET
    model.activation_class = torch.nn.ReLU
    return model


def train(algo: str, seed: int, args: argparse.Namespace, work: Path) -> dict:
    algorithm = (IddpgConfig if algo == "IDDPG" else MaddpgConfig).get_from_yaml()
    folder = work / f"{algo.lower()}_seed{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    counter = EpisodeBudget(args.episodes)
    experiment = BudgetedExperiment(
        task=FreeKickTask.FREE_KICK.get_task(config={"reward_mode": "individual"}),
        algorithm_config=algorithm,
        model_config=model_config(),
        critic_model_config=model_config(),
        seed=seed,
        config=experiment_config(args.episodes, str(folder)),
        callbacks=[counter],
    )
    start = time.perf_counter()
    experiment.run()
    wall = time.perf_counter() - start
    goal_rate, outcomes, mean_return = validate(experiment.policy, args.validation_episodes)
    return {
        "goal_rate": goal_rate,
        "outcomes": outcomes,
        "mean_return": mean_return,
        "train_episodes": counter.episodes,
        "train_frames": experiment.total_frames,
        "train_wall_s": wall,
    }


def validate(policy: Any, episodes: int) -> tuple[float, dict[str, int], float]:
    """Goal rate, outcomes and mean summed return of the group policy on our env (exploration off)."""
    env = free_kick_v0.parallel_env(reward_mode="individual")
    low, high = env.action_space("attacker_0").low, env.action_space("attacker_0").high
    outcomes: dict[str, int] = {}
    total = 0.0
    for k in range(episodes):
        obs, infos = env.reset(seed=VALIDATION_SEED + k)
        while env.agents:
            agents = list(env.agents)
            observation = torch.as_tensor(np.stack([obs[a] for a in agents]), dtype=torch.float32)
            td = TensorDict({GROUP: TensorDict({"observation": observation}, batch_size=[len(agents)])})
            with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
                actions = policy(td).get((GROUP, "action")).numpy()
            # The tanh mapping can round onto a bound; clip so float error never leaves the Box.
            step = {a: np.clip(act, low, high).astype(np.float32) for a, act in zip(agents, actions, strict=True)}
            obs, rewards, _, _, infos = env.step(step)
            total += sum(rewards.values())
        outcome = next(iter(infos.values()))["outcome"]
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    return outcomes.get("goal", 0) / episodes, outcomes, total / episodes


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
    lines = [
        f"Free-kick, {results['episodes']} training episodes per run, seeds {results['seeds']}; validation goal "
        f"rate over {results['validation_episodes']} seeded episodes with exploration off, mean ± std over seeds.",
        "",
        *peers.learner_table("Independent learners (free_kick_v0), BenchMARL / TorchRL", results["learners"]),
        "Episodes actually trained per run (the budget plus the rest of the last 200-frame batch): "
        + ", ".join(
            f"{label.split(' (')[0]} {data['summary']['train_episodes_mean']:.0f}"
            for label, data in results["learners"].items()
            if "summary" in data
        )
        + ".",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="1 seed, 300 episodes")
    parser.add_argument("--seeds", type=int, nargs="+")
    parser.add_argument("--episodes", type=int, help="training episodes per run (default 2000)")
    parser.add_argument("--validation-episodes", type=int, default=50)
    parser.add_argument("--only", nargs="+", choices=sorted(LEARNERS), help="default: both")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    args.seeds = args.seeds or ([0] if args.quick else [0, 1])
    args.episodes = args.episodes or (300 if args.quick else 2000)
    if args.episodes < 1:
        raise ValueError(f"--episodes={args.episodes}: expected a positive episode budget")
    out = args.out or RESULTS / ("benchmarl_free_kick_quick" if args.quick else "benchmarl_free_kick")
    results: dict[str, Any] = {
        **results_header(
            "benchmarks/benchmarl_free_kick.py", argv, args.seeds, args.episodes, args.validation_episodes
        ),
        "learners": {},
    }
    with tempfile.TemporaryDirectory(prefix="benchmarl_free_kick_") as tmp:
        for key, (label, algo) in LEARNERS.items():
            if args.only and key not in args.only:
                continue
            per_seed = [train(algo, seed, args, Path(tmp)) for seed in args.seeds]
            results["learners"][label] = {"per_seed": per_seed, "summary": summarise(per_seed)}
            print(f"{label}: {results['learners'][label]['summary']}", flush=True)
    write_results(out, results, markdown(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
