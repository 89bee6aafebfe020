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

Options beyond the paper, all off by default (the defaults compute exactly what the paper's DDPG did):
n-step returns over the semi-Markov transitions (:mod:`agents.ddpg.nstep`), TD3's twin critics,
target-policy smoothing and delayed actor updates (:mod:`agents.ddpg.update`), proportional prioritized
replay (:mod:`agents.ddpg.prioritized`) and updates in proportion to the transitions collected
(``updates_per_transition``). ``docs/agents/ddpg.md`` documents each.
"""

from __future__ import annotations

import copy
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator
from agents.config import check_params, param
from agents.ddpg.actions import BoxScaling, make_exploration
from agents.ddpg.features import FEATURES, FeatureMap
from agents.ddpg.networks import MLP
from agents.ddpg.nstep import NStepWindows
from agents.ddpg.prioritized import PrioritizedSampler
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
    # macro_epsilon schedule: epsilon falls linearly to epsilon_final over this many observed transitions
    # (0: constant epsilon, the paper's), then stays there
    epsilon_decay_transitions: int = param(0, low=0)
    epsilon_final: float = param(0.0, low=0.0, high=1.0)  # macro_epsilon: epsilon at the end of the decay
    gaussian_sigma: float = param(0.1, low=0.0)  # gaussian: noise standard deviation, in Box widths
    update_impl: Literal["fused", "autograd"] = "fused"  # hand-written passes (fast) or the autograd reference
    torch_threads: int = param(1, low=0)  # torch.set_num_threads at build (process-wide); 0: leave it
    # -- options beyond the paper (docs/agents/ddpg.md, "Options"); the defaults are the paper's DDPG --
    n_step: int = param(1, low=1)  # transitions summed into one target (per agent), gamma ** their durations
    twin_critics: bool = False  # TD3: two critics, the target from the smaller target critic
    target_noise: float = param(0.0, low=0.0)  # TD3 smoothing: std of the target action's noise, Box widths; 0: off
    target_noise_clip: float = param(0.25, low=0.0)  # TD3 smoothing: the noise is clipped to +-this, Box widths
    policy_delay: int = param(1, low=1)  # TD3: actor and target updates every this many critic updates
    prioritized: bool = False  # proportional prioritized replay (sum-tree) instead of uniform draws
    priority_alpha: float = param(0.6, low=0.0, high=1.0)  # prioritized: P(i) ~ p_i ** alpha (0: uniform)
    priority_beta: float = param(0.4, low=0.0, high=1.0)  # prioritized: importance-weight exponent at the start
    priority_beta_updates: int = param(0, low=0)  # prioritized: updates over which beta rises to 1; 0: constant
    priority_eps: float = param(1e-6, low=0.0)  # prioritized: p_i = |TD error| + priority_eps (> 0)
    updates_per_transition: float = param(0.0, low=0.0)  # extra updates after each episode per transition it had
    # the actor's gradient through its logistic output: the exact chain rule ("logistic"), or inverting
    # gradients ("inverting", Hausknecht & Stone 2016), which saturated outputs can come back from
    actor_gradient: Literal["logistic", "inverting"] = "logistic"
    # what the networks see: the observation as the env gives it ("none", the paper's), or each bounded
    # dimension of the observation Box mapped affinely onto [-1, 1] ("box"; unbounded ones unchanged)
    observation_scaling: Literal["none", "box"] = "none"
    # input features computed from the observation (agents.ddpg.features): "none" (the paper's) feeds the
    # observation as it is; "free_kick_egocentric" appends the ball, its velocity, the posts and the
    # defender in each attacker's own frame; "free_kick_egocentric_teammate" also the other attacker;
    # "free_kick_no_time" drops the five time bits (truncated episodes bootstrap, so values need no clock)
    observation_features: Literal[
        "none", "free_kick_egocentric", "free_kick_egocentric_teammate", "free_kick_no_time"
    ] = "none"

    def validate(self) -> None:
        """Every field's type and range (:func:`agents.config.check_params`), then what one field alone
        cannot say: positive hidden sizes and the combinations that make no sense."""
        self.hidden_sizes = tuple(self.hidden_sizes)
        if not self.hidden_sizes or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden_sizes
        ):
            raise ValueError(f"hidden_sizes must be a non-empty list of positive ints, got {list(self.hidden_sizes)}")
        check_params(self)  # every field's type and param(low=, high=) range, as a YAML config gets on load
        if self.tau == 0.0:
            raise ValueError("tau must be positive (tau = 0 never moves the target networks)")
        # Combinations that cannot do what they say (each error names the key to change).
        if self.learning_starts > self.buffer_size:
            raise ValueError(
                f"learning_starts ({self.learning_starts}) must not exceed buffer_size ({self.buffer_size}): "
                "the buffer would never hold enough transitions to start updating"
            )
        if self.n_step > self.buffer_size:
            raise ValueError(f"n_step ({self.n_step}) must not exceed buffer_size ({self.buffer_size})")
        if self.target_noise > 0.0 and self.target_noise_clip == 0.0:
            raise ValueError("target_noise_clip must be positive when target_noise > 0 (a zero clip removes the noise)")
        if self.observation_features != "none" and self.observation_scaling != "none":
            raise ValueError(
                f"observation_features={self.observation_features!r} reads the observation in the env's units: "
                "use it with observation_scaling: none"
            )
        if self.prioritized and self.priority_eps == 0.0:
            raise ValueError(
                "priority_eps must be positive with prioritized replay (a row of zero error is never drawn)"
            )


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
        self.features: FeatureMap | None = None
        self.obs_size = int(np.prod(spec.observation_space.shape))
        if config.observation_features != "none":
            self.features, reads, feature_size = FEATURES[config.observation_features]
            if self.obs_size != reads:
                raise ValueError(
                    f"learner {spec.name!r}: observation_features={config.observation_features!r} needs "
                    f"{reads}-value observations, got {self.obs_size}"
                )
            self.obs_size = feature_size
        self.action_size = self.scaling.size
        self.obs_centre, self.obs_inverse_half_width = _observation_scaling(spec.observation_space, config)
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

        # Twin critic: drawn after the paper's four networks, so they start as they always did.
        self.critic2 = self.target_critic2 = self.critic2_optimizer = None
        if config.twin_critics:
            self.critic2 = MLP(self.obs_size + self.action_size, 1, hidden, "linear", init_rng)
            self.target_critic2 = copy.deepcopy(self.critic2).requires_grad_(False)
            self.critic2_optimizer = torch.optim.Adam(self.critic2.parameters(), lr=config.critic_lr, fused=True)
        # Target smoothing draws its noise from its own seeded torch generator (nothing else touches it).
        self.noise_rng = None
        if config.target_noise > 0.0:
            noise_seed = np.random.SeedSequence(spec.seed.entropy, spawn_key=(*spec.seed.spawn_key, 3))
            self.noise_rng = torch.Generator().manual_seed(int(noise_seed.generate_state(1, np.uint64)[0]))

        self.buffer = ReplayBuffer(config.buffer_size, self.obs_size, self.action_size)
        self.sampler = None
        if config.prioritized:
            self.sampler = PrioritizedSampler(
                config.buffer_size,
                config.priority_alpha,
                config.priority_beta,
                config.priority_beta_updates,
                config.priority_eps,
            )
        self.nstep = NStepWindows(config.n_step, self.gamma, self._store) if config.n_step > 1 else None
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
            critic2=self.critic2,
            target_critic2=self.target_critic2,
            critic2_optimizer=self.critic2_optimizer,
            target_noise=config.target_noise,
            target_noise_clip=config.target_noise_clip,
            noise_generator=self.noise_rng,
            actor_gradient=config.actor_gradient,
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
        self.updates = 0  # mini-batch updates done (critic updates; the actor steps on every policy_delay-th)
        self.transitions = 0  # transitions observed (also those overwritten in the buffer)
        self.update_credit = 0.0  # updates_per_transition: updates earned and not yet done (a fraction)

    # -- acting -------------------------------------------------------------------------------------
    def _input(self, obs: Any, copy: bool = False) -> np.ndarray:
        """An observation as the networks see it: flat float32, scaled if ``observation_scaling`` says so
        and mapped if ``observation_features`` does (a new array then; ``copy`` asks for one in any case)."""
        if self.features is not None:
            return self.features(np.asarray(obs, dtype=np.float32).reshape(-1))
        flat = (np.array if copy else np.asarray)(obs, dtype=np.float32).reshape(-1)
        if self.obs_centre is None:
            return flat
        return (flat - self.obs_centre) * self.obs_inverse_half_width

    def act(self, agent: str, obs: Any, explore: bool = True) -> np.ndarray:
        unit = self.actor.act_numpy(self._input(obs))
        if explore and self.exploration is not None:
            if self.config.epsilon_decay_transitions and self.config.exploration == "macro_epsilon":
                self.exploration.epsilon = self.epsilon_now()
            unit = self.exploration(unit, self.explore_rng)
        return self.scaling.to_env(unit)

    def epsilon_now(self) -> float:
        """macro_epsilon's epsilon after the transitions observed so far (its linear schedule, if any)."""
        config = self.config
        if not config.epsilon_decay_transitions:
            return config.epsilon
        done = min(1.0, self.transitions / config.epsilon_decay_transitions)
        return config.epsilon + done * (config.epsilon_final - config.epsilon)

    def policy_unit(self, obs: np.ndarray) -> np.ndarray:
        """The actor's output in actor units ``[0, 1]^n`` for one observation (no exploration)."""
        return self.actor.act_numpy(self._input(obs))

    # -- learning -----------------------------------------------------------------------------------
    def observe(self, transition: Transition) -> Stats:
        if self.nstep is None:  # one-step transitions: straight into the buffer (the paper's path)
            store = self.buffer.add if self.sampler is None else self._store  # _store: with priorities
            store(
                self._input(transition.obs),
                self.scaling.to_unit(transition.action),
                transition.reward,
                self._input(transition.next_obs),
                transition.elapsed,
                transition.terminated,
                transition.truncated,
            )
        else:
            # The window keeps the arrays past this env step, so they are copies (np.array, not asarray).
            row = (
                self._input(transition.obs, copy=True),
                self.scaling.to_unit(transition.action),
                float(transition.reward),
                self._input(transition.next_obs, copy=True),
                float(transition.elapsed),
                bool(transition.terminated),
                bool(transition.truncated),
            )
            self.nstep.push(transition.agent, row)
        self.transitions += 1
        if self.config.updates_per_transition:
            self.update_credit += self.config.updates_per_transition
        return {}

    def _store(self, *transition: Any) -> None:
        """One (n-step) transition into the buffer (the arguments of :meth:`ReplayBuffer.add`), and its
        row into the priorities."""
        row = self.buffer.position
        self.buffer.add(*transition)
        if self.sampler is not None:
            self.sampler.added(row)

    def start_episode(self, agents: typing.Sequence[str]) -> None:
        if self.nstep is not None:
            # The trainer ends every episode with a done transition, which closes the windows; an episode
            # cut off without one (an interrupted play) leaves its windows to bootstrap where they stand.
            self.nstep.flush()

    def end_step(self) -> Stats:
        return self._train(self.config.updates_per_step)

    def end_episode(self) -> Stats:
        if self.nstep is not None:
            self.nstep.flush()
        count = self.config.updates_per_episode
        if self.config.updates_per_transition:
            if len(self.buffer) < max(self.config.learning_starts, 1):
                self.update_credit = 0.0  # no backlog of updates while the buffer fills
            else:
                extra = int(self.update_credit)
                self.update_credit -= extra
                count += extra
        return self._train(count)

    def _train(self, count: int) -> Stats:
        if count == 0 or len(self.buffer) < max(self.config.learning_starts, 1):
            return {}
        config = self.config
        if self.sampler is None and config.policy_delay == 1:  # the paper's path
            critic_loss = actor_q = 0.0
            for _ in range(count):
                result = self.update(self.buffer.sample_indices(self.replay_rng, config.batch_size))
                critic_loss += result.critic_loss
                actor_q += result.actor_q
            self.updates += count
            return {"critic_loss": critic_loss / count, "actor_q": actor_q / count, "updates": float(self.updates)}
        critic_loss = actor_q = 0.0
        actor_steps = 0
        for _ in range(count):
            weights = None
            if self.sampler is None:
                indices = self.buffer.sample_indices(self.replay_rng, config.batch_size)
            else:
                size = len(self.buffer)
                indices, weights = self.sampler.sample(self.replay_rng, size, config.batch_size, self.updates)
            self.updates += 1
            actor_step = self.updates % config.policy_delay == 0
            result = self.update(indices, weights, actor_step)
            if self.sampler is not None:
                self.sampler.update(indices, result.td_error)
            critic_loss += result.critic_loss
            if actor_step:
                actor_q += result.actor_q
                actor_steps += 1
        stats = {"critic_loss": critic_loss / count, "updates": float(self.updates)}
        if actor_steps:
            stats["actor_q"] = actor_q / actor_steps
        return stats

    # -- state ----------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        # Copies, not views: torch's state dicts share memory with the live tensors, and a snapshot that
        # changed with further training (or that another learner loaded and shared) would be wrong.
        networks = {
            name: {key: value.clone() for key, value in getattr(self, name).state_dict().items()}
            for name in ("actor", "critic", "target_actor", "target_critic")
        }
        state = {
            **networks,
            "actor_optimizer": copy.deepcopy(self.actor_optimizer.state_dict()),
            "critic_optimizer": copy.deepcopy(self.critic_optimizer.state_dict()),
            "buffer": self.buffer.state_dict(),
            "explore_rng": generator_state(self.explore_rng),
            "replay_rng": generator_state(self.replay_rng),
            "updates": self.updates,
            "transitions": self.transitions,
        }
        # The options' state only where they are on: a default learner's state is what it always was.
        if self.critic2 is not None:
            for name in ("critic2", "target_critic2"):
                state[name] = {key: value.clone() for key, value in getattr(self, name).state_dict().items()}
            state["critic2_optimizer"] = copy.deepcopy(self.critic2_optimizer.state_dict())
        if self.noise_rng is not None:
            state["noise_rng"] = self.noise_rng.get_state()
        if self.sampler is not None:
            state["priorities"] = self.sampler.state_dict(len(self.buffer))
        if self.nstep is not None:
            state["nstep_windows"] = self.nstep.state_dict()
        if self.config.updates_per_transition:
            state["update_credit"] = self.update_credit
        return state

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
        try:
            if self.critic2 is not None:
                for name in ("critic2", "target_critic2"):
                    getattr(self, name).load_state_dict(state[name])
                self.critic2_optimizer.load_state_dict(copy.deepcopy(state["critic2_optimizer"]))
            if self.noise_rng is not None:
                self.noise_rng.set_state(torch.as_tensor(state["noise_rng"], dtype=torch.uint8))
            if self.sampler is not None:
                self.sampler.load_state_dict(state["priorities"])
            if self.nstep is not None:
                self.nstep.load_state_dict(state["nstep_windows"])
            if self.config.updates_per_transition:
                self.update_credit = float(state["update_credit"])
        except KeyError as err:
            raise ValueError(f"learner {self.name!r}: the state has no {err} (saved with other options?)") from err
        except RuntimeError as err:
            raise ValueError(f"learner {self.name!r}: the twin critic's weights do not fit this config: {err}") from err


def _observation_scaling(space: spaces.Box, config: Config) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(centre, 1 / half width)`` per observation dimension for ``observation_scaling: box`` (None, None
    for ``none``): a bounded dimension maps onto [-1, 1], an unbounded or constant one stays as it is."""
    if config.observation_scaling == "none":
        return None, None
    low = np.asarray(space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(space.high, dtype=np.float64).reshape(-1)
    bounded = np.isfinite(low) & np.isfinite(high) & (high > low)
    centre = np.where(bounded, (low + high) / 2, 0.0)
    inverse = np.where(bounded, 2.0 / np.where(bounded, high - low, 1.0), 1.0)
    return centre.astype(np.float32), inverse.astype(np.float32)


def build(spec: LearnerSpec, config: Config) -> DDPGLearner:
    """The learner for ``spec``; the registry's entry point for type ``ddpg``."""
    return DDPGLearner(spec, config)
