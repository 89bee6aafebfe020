"""The DDPG learner: one class for independent learners (IL) and joint-action learners (JAL).

What makes a run IL or JAL is the run config's mapping, not this class:

- **IL** (homogeneous independent learners): one learner mapped to both attackers. ``act`` is called for
  each attacker with its own observation, and ``observe`` receives both attackers' transitions, so one
  actor-critic (5 outputs) learns from the experience of both (``reward_mode="individual"``).
- **JAL**: one learner mapped to the team with ``joint: true``. The trainer calls ``act`` for the team id
  whenever either attacker is ready and hands over one transition per team decision on the team reward;
  the action space is the members' Boxes concatenated (10 outputs), and the exploration treats it as one
  block per member (``LearnerSpec.joint_members``).

Both learn off-line from a replay buffer: every ``observe`` stores a transition, and updates run on the
configured schedule (the paper's: one mini-batch of 4000 after each episode).
"""

from __future__ import annotations

import copy
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator
from agents.config import param
from agents.ddpg.actions import BoxScaling, make_exploration
from agents.ddpg.networks import MLP
from agents.ddpg.replay import ReplayBuffer
from agents.ddpg.update import DDPGUpdate


@dataclass
class Config:
    """DDPG hyperparameters. The defaults are the free-kick paper's Table 1 and its update schedule."""

    hidden_sizes: tuple[int, ...] = (64, 48, 32)  # ReLU hidden layers of the actor and of the critic
    gamma: float = param(0.9, low=0.0, high=1.0)  # discount per time unit (per 1-s step on the free-kick)
    time_unit: Literal["steps", "seconds", "auto"] = "steps"  # what the exponent of gamma ** elapsed counts
    actor_lr: float = param(1e-3, low=0.0)  # Adam step size of the actor
    critic_lr: float = param(1e-3, low=0.0)  # Adam step size of the critic
    tau: float = param(0.01, low=0.0, high=1.0)  # soft target update: theta' <- tau theta + (1 - tau) theta'
    buffer_size: int = param(100_000, low=1)  # replay capacity in transitions (a ring: the oldest go first)
    batch_size: int = param(4000, low=1)  # transitions per mini-batch, drawn uniformly with replacement
    learning_starts: int = param(4000, low=0)  # no update until the buffer holds this many transitions
    updates_per_episode: int = param(1, low=0)  # mini-batch updates after each training episode (paper: 1)
    updates_per_step: int = param(0, low=0)  # mini-batch updates after each env step of a training episode
    exploration: Literal["macro_epsilon", "gaussian", "none"] = "macro_epsilon"  # see agents.ddpg.actions
    epsilon: float = param(0.5, low=0.0, high=1.0)  # macro_epsilon: share of decisions with a random macro
    macro_selectors: int = param(2, low=2)  # macro_epsilon: selector values leading each agent's action block
    macro_noise: float = param(0.05, low=0.0)  # macro_epsilon: half-width of the uniform argument noise
    gaussian_sigma: float = param(0.1, low=0.0)  # gaussian: noise standard deviation, in Box widths
    update_impl: Literal["fused", "autograd"] = "fused"  # hand-written passes (fast) or the autograd reference
    torch_threads: int = param(1, low=0)  # torch.set_num_threads at build (process-wide); 0: leave it

    def validate(self) -> None:
        """Cross-field and direct-construction checks (the run config checks types and ranges first)."""
        self.hidden_sizes = tuple(self.hidden_sizes)
        if not self.hidden_sizes or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden_sizes
        ):
            raise ValueError(f"hidden_sizes must be a non-empty list of positive ints, got {list(self.hidden_sizes)}")
        ranges = {
            "gamma": (0.0, 1.0), "tau": (0.0, 1.0), "epsilon": (0.0, 1.0), "actor_lr": (0.0, None),
            "critic_lr": (0.0, None), "macro_noise": (0.0, None), "gaussian_sigma": (0.0, None),
        }  # fmt: skip
        for name, (low, high) in ranges.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise TypeError(f"{name} must be a finite number, got {value!r}")
            if value < low or (high is not None and value > high):
                raise ValueError(f"{name} must be in [{low:g}, {high if high is not None else 'inf'}], got {value!r}")
        if self.tau == 0.0:
            raise ValueError("tau must be positive (tau = 0 never moves the target networks)")
        minimums = {
            "buffer_size": 1, "batch_size": 1, "learning_starts": 0, "updates_per_episode": 0,
            "updates_per_step": 0, "macro_selectors": 2, "torch_threads": 0,
        }  # fmt: skip
        for name, minimum in minimums.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
        for name in ("time_unit", "exploration", "update_impl"):
            choices = typing.get_args(typing.get_type_hints(Config)[name])
            if getattr(self, name) not in choices:
                raise ValueError(f"{name} must be one of {list(choices)}, got {getattr(self, name)!r}")


class DDPGLearner(Learner):
    """Deep deterministic policy gradient over a bounded ``Box`` action space, from a replay buffer.

    Networks (see :mod:`agents.ddpg.networks`): actor ``obs -> hidden (ReLU) -> n_actions`` (logistic,
    mapped onto the action Box), critic ``[obs, action] -> hidden (ReLU) -> 1`` (linear), their target
    copies, and one Adam optimiser each. Every random draw (initial weights, exploration, mini-batches)
    comes from generators seeded by ``LearnerSpec.seed``.
    """

    def __init__(self, spec: LearnerSpec, config: Config) -> None:
        if not isinstance(spec.observation_space, spaces.Box):
            raise TypeError(f"learner {spec.name!r}: DDPG needs a Box observation space, got {spec.observation_space}")
        try:
            config.validate()
        except (TypeError, ValueError) as err:
            raise type(err)(f"learner {spec.name!r}: {err}") from err
        if config.torch_threads:
            torch.set_num_threads(config.torch_threads)
        self.name, self.config = spec.name, config
        self.gamma, self.time_unit = float(config.gamma), config.time_unit
        self.scaling = BoxScaling(spec.action_space)
        self.obs_size = int(np.prod(spec.observation_space.shape))
        self.action_size = self.scaling.size
        init_seed, explore_seed, replay_seed = (
            np.random.SeedSequence(spec.seed.entropy, spawn_key=(*spec.seed.spawn_key, k)) for k in range(3)
        )
        init_rng = np.random.default_rng(init_seed)
        self.explore_rng = np.random.default_rng(explore_seed)
        self.replay_rng = np.random.default_rng(replay_seed)

        hidden = config.hidden_sizes
        self.actor = MLP(self.obs_size, self.action_size, hidden, "sigmoid", init_rng)
        self.critic = MLP(self.obs_size + self.action_size, 1, hidden, "linear", init_rng)
        # Targets start as copies; they never get gradients.
        self.target_actor = copy.deepcopy(self.actor).requires_grad_(False)
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        # Fused Adam: one kernel per step for all of a network's tensors.
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr, fused=True)

        self.buffer = ReplayBuffer(config.buffer_size, self.obs_size, self.action_size)
        self.update = DDPGUpdate(
            self.actor,
            self.critic,
            self.target_actor,
            self.target_critic,
            self.actor_optimizer,
            self.critic_optimizer,
            self.buffer,
            gamma=self.gamma,
            tau=config.tau,
            batch_size=config.batch_size,
            impl=config.update_impl,
        )
        blocks = len(spec.joint_members) if spec.joint_members else 1
        self.exploration = make_exploration(
            config.exploration,
            self.scaling,
            epsilon=config.epsilon,
            selectors=config.macro_selectors,
            noise=config.macro_noise,
            sigma=config.gaussian_sigma,
            blocks=blocks,
        )
        self.agents = tuple(spec.agents)
        self.updates = 0  # mini-batch updates done
        self.transitions = 0  # transitions observed (also those overwritten in the buffer)

    # -- acting -------------------------------------------------------------------------------------
    def act(self, agent: str, obs: Any, explore: bool = True) -> np.ndarray:
        unit = self.actor.act_numpy(np.asarray(obs, dtype=np.float32).reshape(-1))
        if explore and self.exploration is not None:
            unit = self.exploration(unit, self.explore_rng)
        return self.scaling.to_env(unit)

    def policy_unit(self, obs: np.ndarray) -> np.ndarray:
        """The actor's output in actor units ``[0, 1]^n`` for one observation (no exploration)."""
        return self.actor.act_numpy(np.asarray(obs, dtype=np.float32).reshape(-1))

    # -- learning -----------------------------------------------------------------------------------
    def observe(self, transition: Transition) -> Stats:
        self.buffer.add(
            np.asarray(transition.obs, dtype=np.float32).reshape(-1),
            self.scaling.to_unit(transition.action),
            transition.reward,
            np.asarray(transition.next_obs, dtype=np.float32).reshape(-1),
            transition.elapsed,
            transition.terminated,
            transition.truncated,
        )
        self.transitions += 1
        return {}

    def end_step(self) -> Stats:
        return self._train(self.config.updates_per_step)

    def end_episode(self) -> Stats:
        return self._train(self.config.updates_per_episode)

    def _train(self, count: int) -> Stats:
        if count == 0 or len(self.buffer) < max(self.config.learning_starts, 1):
            return {}
        critic_loss = actor_q = 0.0
        for _ in range(count):
            result = self.update(self.buffer.sample_indices(self.replay_rng, self.config.batch_size))
            critic_loss += result.critic_loss
            actor_q += result.actor_q
        self.updates += count
        return {"critic_loss": critic_loss / count, "actor_q": actor_q / count, "updates": float(self.updates)}

    # -- state ----------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        # Copies, not views: torch's state dicts share memory with the live tensors, and a snapshot that
        # changed with further training (or that another learner loaded and shared) would be wrong.
        networks = {
            name: {key: value.clone() for key, value in getattr(self, name).state_dict().items()}
            for name in ("actor", "critic", "target_actor", "target_critic")
        }
        return {
            **networks,
            "actor_optimizer": copy.deepcopy(self.actor_optimizer.state_dict()),
            "critic_optimizer": copy.deepcopy(self.critic_optimizer.state_dict()),
            "buffer": self.buffer.state_dict(),
            "explore_rng": generator_state(self.explore_rng),
            "replay_rng": generator_state(self.replay_rng),
            "updates": self.updates,
            "transitions": self.transitions,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        for name in ("actor", "critic", "target_actor", "target_critic"):
            try:
                getattr(self, name).load_state_dict(state[name])
            except RuntimeError as err:  # torch's shape mismatch: another config's networks
                raise ValueError(f"learner {self.name!r}: {name} weights do not fit this config: {err}") from err
        # Optimizer.load_state_dict keeps the given tensors when dtype and device match: copy them first.
        self.actor_optimizer.load_state_dict(copy.deepcopy(state["actor_optimizer"]))
        self.critic_optimizer.load_state_dict(copy.deepcopy(state["critic_optimizer"]))
        self.buffer.load_state_dict(state["buffer"])
        restore_generator(self.explore_rng, state["explore_rng"])
        restore_generator(self.replay_rng, state["replay_rng"])
        self.updates, self.transitions = int(state["updates"]), int(state["transitions"])


def build(spec: LearnerSpec, config: Config) -> DDPGLearner:
    """The learner for ``spec``; the registry's entry point for type ``ddpg``."""
    return DDPGLearner(spec, config)
