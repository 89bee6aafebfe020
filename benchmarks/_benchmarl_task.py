"""BenchMARL's side of ``benchmarks/benchmarl_free_kick.py``: the custom task, the episode budget, training
and validation.

Everything that imports BenchMARL, TorchRL or TensorDict lives here, so that the script itself imports
without them: where BenchMARL is missing, the script records its learners as failed with how to install
it instead of crashing. See the script's docstring for what is trained and how.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import free_kick_peers as peers
import numpy as np
import torch
from _cli import Deadline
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
    :class:`BudgetedExperiment`); the overshoot is the rest of one 200-frame batch. With ``seconds`` it
    also stops after the first training iteration that ends once that much wall time has passed since
    the experiment was set up (``--seconds``).
    """

    def __init__(self, budget: int, seconds: float | None = None) -> None:
        super().__init__()
        self.budget = budget
        self.seconds = seconds
        self.episodes = 0
        self.deadline = Deadline(None)

    def on_setup(self) -> None:
        # The clock starts once BenchMARL has built its envs, networks and collector, as training begins.
        self.deadline = Deadline(self.seconds)

    def on_batch_collected(self, batch: TensorDictBase) -> None:
        finished = int(batch.get(("next", "done")).sum())
        self.episodes += finished
        self.experiment.config.off_policy_n_optimizer_steps = max(1, finished)
        noise = self.experiment.group_policies[GROUP][-1]
        # step(frames) lowers sigma by frames * (init - end) / annealing_num_steps; make that
        # finished * (init - end) / (budget / 3).
        noise.annealing_num_steps = batch.numel() * self.budget / (3 * max(1, finished))

    def on_train_end(self, training_td: TensorDictBase, group: str) -> None:
        if self.episodes >= self.budget or self.deadline.passed():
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
    counter = EpisodeBudget(args.episodes, args.seconds)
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
