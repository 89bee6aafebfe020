"""The SAC learner: soft actor-critic (Haarnoja et al. 2018) with an automatically tuned temperature.

Mapped like :mod:`agents.ddpg`: one learner on both attackers is IL with a shared actor-critic, one
learner with ``joint: true`` is a JAL over the concatenated action Boxes. Per update, on a mini-batch
from the replay buffer (``u`` the actor's squashed sample in the unit cube, the action Box mapped onto
``[0, 1]^n`` as in DDPG):

1. target ``y = r + gamma ** elapsed * (1 - terminated) * (min(Q'_1, Q'_2)(s', u') - alpha * log pi(u'|s'))``
   with ``u' ~ pi(.|s')`` (there is no target actor, as in SAC);
2. one Adam step of each critic on ``mean(w * (Q_k(s, a) - y) ** 2)`` (``w``: importance weights with
   prioritized replay, else 1);
3. one Adam step of the actor on ``mean(alpha * log pi(u|s) - min(Q_1, Q_2)(s, u))``, ``u`` a
   reparameterised sample;
4. one Adam step of ``log alpha`` on ``-mean(log alpha * (log pi(u|s) + target_entropy))``, then
   ``log alpha <- max(log alpha, log min_alpha)`` (no floor at the default ``min_alpha: 0``);
5. ``theta' <- tau * theta + (1 - tau) * theta'`` for the two target critics.

The actor is a dense ReLU network with ``2 n`` linear outputs, the mean and the log standard deviation
(clamped to ``[-20, 2]``) of a Gaussian whose ``tanh`` is mapped onto ``[0, 1]``; ``log pi`` carries the
``tanh`` correction ``-sum log(1 - tanh(x) ** 2)``, and like Stable-Baselines3 leaves out the constant of
the affine map onto the Box (it moves every log-probability by the same amount). Acting with
``explore=True`` draws from the policy (the exploration); ``explore=False`` takes ``tanh(mean)``.

``update_impl: fused`` computes the same update through hand-written network passes
(:mod:`agents.sac.fused`); the default ``autograd`` is the reference every committed result was
measured with.

Every random draw comes from generators seeded by ``LearnerSpec.seed``: the initial weights, the acting
samples (numpy) and the update's samples (a torch generator), so a seed fixes the learning curve.
"""

from __future__ import annotations

import contextlib
import copy
import math
import typing
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from gymnasium import spaces

from agents.base import Learner, LearnerSpec, Stats, Transition, generator_state, restore_generator
from agents.config import check_params, param
from agents.ddpg.actions import BoxScaling
from agents.ddpg.features import FEATURES, FeatureMap
from agents.ddpg.networks import MLP, soft_update
from agents.ddpg.nstep import NStepWindows
from agents.ddpg.prioritized import PrioritizedSampler
from agents.ddpg.replay import ReplayBuffer
from agents.sac.fused import FusedPasses
from agents.sac.macro import MacroHead
from agents.sac.squashed import gaussian_log_density, tanh_log_jacobian

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


@dataclass
class Config:
    """SAC hyperparameters. Where the free-kick paper's Table 1 has a value (networks, gamma, learning
    rates, tau, replay size) it is the default; the rest are Stable-Baselines3's ``SAC`` defaults."""

    hidden_sizes: tuple[int, ...] = (64, 48, 32)  # ReLU hidden layers of the actor and of each critic
    gamma: float = param(0.9, low=0.0, high=1.0)  # discount per time unit (per 1-s step on the free kick)
    time_unit: Literal["steps", "seconds", "auto"] = "steps"  # what the exponent of gamma ** elapsed counts
    actor_lr: float = param(1e-3, low=0.0)  # Adam step size of the actor
    critic_lr: float = param(1e-3, low=0.0)  # Adam step size of the critics
    alpha_lr: float = param(1e-3, low=0.0)  # Adam step size of log alpha (the entropy weight)
    # a linear schedule of the actor's and the critics' step sizes (SB3's linear_schedule, by update): from
    # actor_lr / critic_lr at the first update to lr_final_fraction times them at update lr_decay_updates,
    # then constant; 0 (the default) keeps them constant. The temperature's alpha_lr never moves.
    lr_decay_updates: int = param(0, low=0)
    lr_final_fraction: float = param(1.0, low=0.0)
    initial_alpha: float = param(1.0, low=0.0)  # the entropy weight at the start (SB3's "auto_1.0")
    # a floor under the tuned weight of the continuous actions' entropy: after each temperature step
    # alpha = max(alpha, min_alpha); 0 (the default, as SB3) lets it fall freely
    min_alpha: float = param(0.0, low=0.0)
    # the entropy the temperature steers toward, per action dimension (nats): -1 is SB3's "auto" (-n in all)
    target_entropy_per_dim: float = -1.0
    tau: float = param(0.01, low=0.0, high=1.0)  # soft target update of the critics
    buffer_size: int = param(100_000, low=1)  # replay capacity in transitions
    batch_size: int = param(1024, low=1)  # transitions per mini-batch
    learning_starts: int = param(4000, low=0)  # no update until the buffer holds this many transitions
    updates_per_episode: int = param(4, low=0)  # mini-batch updates after each training episode
    updates_per_step: int = param(0, low=0)  # mini-batch updates after each env step of a training episode
    n_step: int = param(1, low=1)  # transitions summed into one target (per agent), gamma ** their durations
    prioritized: bool = False  # proportional prioritized replay (sum-tree) instead of uniform draws
    priority_alpha: float = param(0.6, low=0.0, high=1.0)  # prioritized: P(i) ~ p_i ** alpha
    priority_beta: float = param(0.4, low=0.0, high=1.0)  # prioritized: importance-weight exponent at the start
    priority_beta_updates: int = param(0, low=0)  # prioritized: updates over which beta rises to 1; 0: constant
    priority_eps: float = param(1e-6, low=0.0)  # prioritized: p_i = |TD error| + priority_eps
    # as ddpg's (agents.ddpg.features)
    observation_features: Literal[
        "none", "free_kick_egocentric", "free_kick_egocentric_teammate", "free_kick_no_time"
    ] = "none"
    # "macro": per agent block a categorical over the macro actions and a Gaussian over their arguments
    # (agents.sac.macro); "gaussian": one squashed Gaussian over every action value
    policy: Literal["gaussian", "macro"] = "gaussian"
    macro_selectors: int = param(2, low=2)  # macro: selector values leading each agent's action block
    macro_argument_options: tuple[int, ...] = (0,)  # macro: the macro actions that read the arguments (walk)
    discrete_target_entropy: float = param(0.3, low=0.0)  # macro: target entropy of each block's choice (nats)
    # macro: the critic target's expectation over the team's choices at s': "exact" sums all K ** B of
    # them; "sampled" takes one choice drawn from the policy per row (unbiased, K ** B times fewer rows
    # through the target critics)
    macro_target: Literal["exact", "sampled"] = "exact"
    # "autograd": the reference, written with torch.autograd; "fused": the same update through the
    # hand-written network passes of agents.sac.fused (preallocated tensors, no autograd graph)
    update_impl: Literal["autograd", "fused"] = "autograd"
    torch_threads: int = param(1, low=0)  # torch.set_num_threads at build (process-wide); 0: leave it

    def validate(self) -> None:
        """Every field's type and range, then the combinations that make no sense (each names its key)."""
        self.hidden_sizes = tuple(self.hidden_sizes)
        if not self.hidden_sizes or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden_sizes
        ):
            raise ValueError(f"hidden_sizes must be a non-empty list of positive ints, got {list(self.hidden_sizes)}")
        check_params(self)
        self.macro_argument_options = tuple(self.macro_argument_options)
        if self.policy == "macro":
            if not self.macro_argument_options or any(
                isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < self.macro_selectors
                for k in self.macro_argument_options
            ):
                raise ValueError(
                    f"macro_argument_options must list macro action indices in 0..{self.macro_selectors - 1}, "
                    f"got {list(self.macro_argument_options)}"
                )
            if self.discrete_target_entropy >= math.log(self.macro_selectors):
                raise ValueError(
                    f"discrete_target_entropy ({self.discrete_target_entropy}) must be below log(macro_selectors) "
                    f"= {math.log(self.macro_selectors):.4f}, the entropy of a uniform choice"
                )
        elif self.macro_target != "exact":
            raise ValueError(
                f"macro_target ({self.macro_target!r}) applies to policy: macro only (policy is {self.policy!r})"
            )
        if self.tau == 0.0:
            raise ValueError("tau must be positive (tau = 0 never moves the target critics)")
        if self.initial_alpha == 0.0:
            raise ValueError("initial_alpha must be positive (the temperature is learned as log alpha)")
        if self.min_alpha > self.initial_alpha:
            raise ValueError(
                f"min_alpha ({self.min_alpha}) must not exceed initial_alpha ({self.initial_alpha}): the floor "
                "would move the temperature before the first update"
            )
        if (self.lr_decay_updates == 0) != (self.lr_final_fraction == 1.0):
            raise ValueError(
                f"lr_final_fraction ({self.lr_final_fraction}) and lr_decay_updates ({self.lr_decay_updates}) "
                "come together: a schedule needs both a final fraction other than 1 and a positive number of "
                "updates to reach it over"
            )
        if self.learning_starts > self.buffer_size:
            raise ValueError(
                f"learning_starts ({self.learning_starts}) must not exceed buffer_size ({self.buffer_size})"
            )
        if self.n_step > self.buffer_size:
            raise ValueError(f"n_step ({self.n_step}) must not exceed buffer_size ({self.buffer_size})")
        if self.prioritized and self.priority_eps == 0.0:
            raise ValueError(
                "priority_eps must be positive with prioritized replay (a row of zero error is never drawn)"
            )


class SACLearner(Learner):
    """Soft actor-critic over a bounded ``Box`` action space, from a replay buffer (module docstring)."""

    def __init__(self, spec: LearnerSpec, config: Config) -> None:
        if not isinstance(spec.observation_space, spaces.Box):
            raise TypeError(f"learner {spec.name!r}: SAC needs a Box observation space, got {spec.observation_space}")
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
        self.features: FeatureMap | None = None
        if config.observation_features != "none":
            self.features, reads, feature_size = FEATURES[config.observation_features]
            if self.obs_size != reads:
                raise ValueError(
                    f"learner {spec.name!r}: observation_features={config.observation_features!r} needs "
                    f"{reads}-value observations, got {self.obs_size}"
                )
            self.obs_size = feature_size
        n = self.action_size = self.scaling.size
        self.target_entropy = float(config.target_entropy_per_dim) * n
        self.macro: MacroHead | None = None
        actor_outputs = 2 * n
        if config.policy == "macro":
            blocks = len(spec.joint_members) if spec.joint_members else 1
            try:
                self.macro = MacroHead(n, blocks, config.macro_selectors, config.macro_argument_options)
            except ValueError as err:
                raise ValueError(f"learner {spec.name!r}: {err}") from err
            actor_outputs = self.macro.output_size
            self.discrete_target = float(config.discrete_target_entropy) * blocks
        init_seed, explore_seed, replay_seed, sample_seed = (
            np.random.SeedSequence(spec.seed.entropy, spawn_key=(*spec.seed.spawn_key, k)) for k in range(4)
        )
        init_rng = np.random.default_rng(init_seed)
        self.explore_rng = np.random.default_rng(explore_seed)
        self.replay_rng = np.random.default_rng(replay_seed)
        self.sample_rng = torch.Generator().manual_seed(int(sample_seed.generate_state(1, np.uint64)[0]))

        hidden = config.hidden_sizes
        self.actor = MLP(self.obs_size, actor_outputs, hidden, "linear", init_rng)
        self.critics = [MLP(self.obs_size + n, 1, hidden, "linear", init_rng) for _ in range(2)]
        self.target_critics = [copy.deepcopy(c).requires_grad_(False) for c in self.critics]
        self.log_alpha = torch.tensor(math.log(config.initial_alpha), dtype=torch.float32, requires_grad=True)
        self._critic_params = [p for c in self.critics for p in c.parameters()]
        self._target_params = [p for c in self.target_critics for p in c.parameters()]
        # Fused Adam (one kernel per step). Both critics share one optimiser and one backward pass of the
        # summed losses: Adam works parameter by parameter, so this is exactly two separate steps.
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
        self.critic_optimizer = torch.optim.Adam(self._critic_params, lr=config.critic_lr, fused=True)
        self.alpha_optimizer = torch.optim.Adam([self.log_alpha], lr=config.alpha_lr)
        self._log_min_alpha = math.log(config.min_alpha) if config.min_alpha > 0.0 else None
        # The macro head's discrete choice has its own temperature (a different scale of entropy).
        self.log_alpha_discrete = torch.tensor(math.log(config.initial_alpha), dtype=torch.float32, requires_grad=True)
        self.alpha_discrete_optimizer = torch.optim.Adam([self.log_alpha_discrete], lr=config.alpha_lr)

        self.buffer = ReplayBuffer(config.buffer_size, self.obs_size, n)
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
        self.fused: FusedPasses | None = None
        if config.update_impl == "fused":
            self.fused = FusedPasses(self.obs_size, n, [self.actor, *self.critics])
        self._update_step = self._update if self.macro is None else self._update_macro
        self.agents = tuple(spec.agents)
        self.updates = 0
        self.transitions = 0

    # -- acting -------------------------------------------------------------------------------------
    def _input(self, obs: Any) -> np.ndarray:
        flat = np.asarray(obs, dtype=np.float32).reshape(-1)
        return self.features(flat) if self.features is not None else np.array(flat)

    def act(self, agent: str, obs: Any, explore: bool = True) -> np.ndarray:
        out = self.actor.act_numpy(self._input(obs))
        if self.macro is not None:
            return self.scaling.to_env(self.macro.act(out, explore, self.explore_rng))
        mean, log_std = out[: self.action_size], np.clip(out[self.action_size :], LOG_STD_MIN, LOG_STD_MAX)
        x = mean + np.exp(log_std) * self.explore_rng.standard_normal(self.action_size) if explore else mean
        return self.scaling.to_env((np.tanh(x) + 1.0) / 2.0)

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    # -- learning -----------------------------------------------------------------------------------
    def observe(self, transition: Transition) -> Stats:
        unit = self.scaling.to_unit(transition.action)
        row = (
            self._input(transition.obs),
            self.macro.canonical(unit) if self.macro is not None else unit,
            float(transition.reward),
            self._input(transition.next_obs),
            float(transition.elapsed),
            bool(transition.terminated),
            bool(transition.truncated),
        )
        if self.nstep is None:
            self._store(*row)
        else:
            self.nstep.push(transition.agent, row)
        self.transitions += 1
        return {}

    def _store(self, *transition: Any) -> None:
        row = self.buffer.position
        self.buffer.add(*transition)
        if self.sampler is not None:
            self.sampler.added(row)

    def start_episode(self, agents: typing.Sequence[str]) -> None:
        if self.nstep is not None:
            self.nstep.flush()

    def end_step(self) -> Stats:
        return self._train(self.config.updates_per_step)

    def end_episode(self) -> Stats:
        if self.nstep is not None:
            self.nstep.flush()
        return self._train(self.config.updates_per_episode)

    def _train(self, count: int) -> Stats:
        if count == 0 or len(self.buffer) < max(self.config.learning_starts, 1):
            return {}
        totals = {"critic_loss": 0.0, "actor_q": 0.0, "entropy": 0.0}
        if self.macro is not None:
            totals["discrete_entropy"] = 0.0
        for _ in range(count):
            weights = None
            if self.sampler is None:
                indices = self.buffer.sample_indices(self.replay_rng, self.config.batch_size)
            else:
                size = len(self.buffer)
                indices, weights = self.sampler.sample(self.replay_rng, size, self.config.batch_size, self.updates)
            if self.config.lr_decay_updates:
                self._schedule_step_sizes()
            self.updates += 1
            result = self._update_step(self.buffer.gather(indices), weights)
            if self.sampler is not None:
                self.sampler.update(indices, result.pop("td_error"))
            for key in totals:
                totals[key] += result[key]
        stats = {key: value / count for key, value in totals.items()}
        if self.macro is not None:
            stats["alpha_discrete"] = float(self.log_alpha_discrete.detach().exp())
        return {**stats, "alpha": self.alpha, "updates": float(self.updates)}

    def _schedule_step_sizes(self) -> None:
        """Set the actor's and the critics' Adam step sizes for the next update from the update count
        (``lr_decay_updates``): a function of ``self.updates`` alone, so a resumed run continues the
        schedule where the checkpoint left it."""
        progress = min(self.updates / self.config.lr_decay_updates, 1.0)
        factor = 1.0 + (self.config.lr_final_fraction - 1.0) * progress
        for optimizer, base in (
            (self.actor_optimizer, self.config.actor_lr),
            (self.critic_optimizer, self.config.critic_lr),
        ):
            for group in optimizer.param_groups:
                group["lr"] = base * factor

    def _step_alpha(self) -> None:
        """One Adam step of ``log alpha`` on the gradient set by the caller, then the ``min_alpha`` floor.
        The floor clamps the value only: Adam's moments keep what the steps below it asked for, so the
        temperature leaves the floor once the entropy falls under its target for long enough."""
        self.alpha_optimizer.step()
        if self._log_min_alpha is not None:
            with torch.no_grad():
                self.log_alpha.clamp_(min=self._log_min_alpha)

    def _sample(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action in the unit cube and its log-probability (tanh-corrected), per row,
        from the actor's outputs ``out`` for a batch."""
        mean, log_std = out[:, : self.action_size], out[:, self.action_size :].clamp(LOG_STD_MIN, LOG_STD_MAX)
        std = log_std.exp()
        noise = torch.randn(mean.shape, generator=self.sample_rng)
        x = mean + std * noise
        log_prob = gaussian_log_density(noise, log_std).sum(1) - tanh_log_jacobian(x).sum(1)
        return (torch.tanh(x) + 1.0) / 2.0, log_prob

    def _update(self, batch: torch.Tensor, weights: torch.Tensor | None) -> dict[str, Any]:
        obs, obs_action, next_obs, reward, elapsed, terminated = self.buffer.columns(batch)
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            next_action, next_log_prob = self._sample(self.actor(next_obs))
            q_next = self._choice_values(self.target_critics, next_obs, next_action[:, None, :]).squeeze(1)
            target = reward + torch.pow(self.gamma, elapsed) * (1.0 - terminated) * (q_next - alpha * next_log_prob)
        critic_loss, td_error = self._critic_step(obs_action, target, weights)

        if self.fused is None:
            with self._critics_frozen():
                action, log_prob = self._sample(self.actor(obs))
                q = self._choice_values(self.critics, obs, action[:, None, :]).squeeze(1)
                _step(self.actor_optimizer, (alpha * log_prob - q).mean())
        else:
            fused = self.fused

            def head_loss(out: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
                action, log_prob = self._sample(out)
                q, grad_action = self._fused_actor_values(fused, obs, action[:, None, :], None)
                surrogate = (alpha * log_prob).mean() + (action * grad_action.squeeze(1)).sum()
                return surrogate, {"q": q.squeeze(1), "log_prob": log_prob}

            now = fused.actor_step(self.actor, self.actor_optimizer, obs, head_loss)
            q, log_prob = now["q"], now["log_prob"]

        # The temperature's loss -mean(log alpha * (log pi + target)) has the gradient -mean(log pi + target)
        # with respect to log alpha: set it directly rather than run autograd for one scalar.
        self.log_alpha.grad = -(log_prob.detach().mean() + self.target_entropy).reshape(())
        self._step_alpha()
        soft_update(self._target_params, self._critic_params, self.config.tau)
        return {
            "critic_loss": critic_loss,
            "actor_q": float(q.detach().mean()),
            "entropy": float(-log_prob.detach().mean()),
            "td_error": td_error,
        }

    def _fused_actor_values(
        self, fused: FusedPasses, obs: torch.Tensor, actions: torch.Tensor, p: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """For the fused actor step: ``min_k Q_k(s, a_c)`` ``(N, C)`` on every row's ``C`` actions, and the
        gradient of the actor loss's ``-mean_rows sum_c p_c min_k Q_k(s, a_c)`` with respect to those
        actions ``(N, C, n)`` (``p`` None: one action per row, weight 1)."""
        rows, choices = actions.shape[0], actions.shape[1]
        q1, q2 = (v.view(rows, choices) for v in fused.values(self.critics, obs, actions.detach()))
        first = q1 <= q2  # the critic the minimum takes, row by row
        grad_q = torch.full((rows, choices), -1.0 / rows) if p is None else p.detach() * (-1.0 / rows)
        grad_action = fused.action_grad(self.critics, grad_q.reshape(-1), first.reshape(-1))
        return torch.where(first, q1, q2), grad_action.view(rows, choices, -1)

    def _critic_step(
        self, obs_action: torch.Tensor, target: torch.Tensor, weights: torch.Tensor | None
    ) -> tuple[float, torch.Tensor]:
        """One Adam step of both critics toward ``target``; the mean of their losses and ``|TD error|``."""
        if self.fused is not None:
            return self.fused.critic_step(self.critics, self.critic_optimizer, obs_action, target, weights)
        errors = [critic(obs_action).squeeze(1) - target for critic in self.critics]
        losses = [e.square().mean() if weights is None else (weights * e.square()).mean() for e in errors]
        _step(self.critic_optimizer, losses[0] + losses[1])
        return float(losses[0].detach() + losses[1].detach()) / 2, errors[0].detach().abs()

    @contextlib.contextmanager
    def _critics_frozen(self) -> Iterator[None]:
        """The actor's step: gradients flow through the critics into the actions, not into their weights."""
        for critic in self.critics:
            critic.requires_grad_(False)
        try:
            yield
        finally:
            for critic in self.critics:
                critic.requires_grad_(True)

    def _choice_values(self, critics: typing.Sequence[MLP], obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``min_k Q_k(s, a_c)`` for every row's ``C`` canonical actions ``(N, C, n)``: ``(N, C)``."""
        rows, choices = actions.shape[0], actions.shape[1]
        if self.fused is not None and not torch.is_grad_enabled():
            q1, q2 = (v.view(rows, choices) for v in self.fused.values(critics, obs, actions))
            return torch.minimum(q1, q2)
        inputs = torch.cat([obs[:, None, :].expand(-1, choices, -1), actions], dim=2).reshape(rows * choices, -1)
        return torch.minimum(*(c(inputs).reshape(rows, choices) for c in critics))

    def _next_choice_value(
        self, next_obs: torch.Tensor, nxt: dict[str, torch.Tensor], alpha_d: torch.Tensor
    ) -> torch.Tensor:
        """The target's ``E_c~pi_d(.|s') [min Q'(s', a_c) - alpha_d log pi_d(c|s')]`` per row: the exact sum
        over the team choices, or with ``macro_target: sampled`` one choice drawn per row (an unbiased
        sample of it, with ``K ** B`` times fewer rows through the target critics)."""
        if self.config.macro_target == "exact":
            q_next = self._choice_values(self.target_critics, next_obs, nxt["actions"])
            return (nxt["p"] * (q_next - alpha_d * nxt["log_p"])).sum(1)
        rows = torch.arange(next_obs.shape[0])
        drawn = torch.multinomial(nxt["p"], 1, generator=self.sample_rng).squeeze(1)
        q_drawn = self._choice_values(self.target_critics, next_obs, nxt["actions"][rows, drawn][:, None])
        return q_drawn.squeeze(1) - alpha_d * nxt["log_p"][rows, drawn]

    def _update_macro(self, batch: torch.Tensor, weights: torch.Tensor | None) -> dict[str, Any]:
        """One update of the macro head (agents.sac.macro): as :meth:`_update`, with the expectations
        over the discrete choice summed exactly (the target's sampled with ``macro_target: sampled``)
        and two temperatures."""
        macro = typing.cast(MacroHead, self.macro)  # only called with the macro head
        obs, obs_action, next_obs, reward, elapsed, terminated = self.buffer.columns(batch)
        alpha = self.log_alpha.detach().exp()
        alpha_d = self.log_alpha_discrete.detach().exp()
        with torch.no_grad():
            nxt = macro.policy(self.actor(next_obs), self.sample_rng)
            value = self._next_choice_value(next_obs, nxt, alpha_d) - alpha * nxt["continuous_log_prob"]
            target = reward + torch.pow(self.gamma, elapsed) * (1.0 - terminated) * value
        critic_loss, td_error = self._critic_step(obs_action, target, weights)

        if self.fused is None:
            with self._critics_frozen():
                now = macro.policy(self.actor(obs), self.sample_rng)
                q = self._choice_values(self.critics, obs, now["actions"])
                p, log_p = now["p"], now["log_p"]
                actor_loss = (p * (alpha_d * log_p - q)).sum(1) + alpha * now["continuous_log_prob"]
                _step(self.actor_optimizer, actor_loss.mean())
        else:
            fused = self.fused

            def head_loss(out: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
                now = macro.policy(out, self.sample_rng)
                p, log_p = now["p"], now["log_p"]
                q, grad_actions = self._fused_actor_values(fused, obs, now["actions"], p)
                actor_loss = ((p * (alpha_d * log_p - q)).sum(1) + alpha * now["continuous_log_prob"]).mean()
                return actor_loss + (now["actions"] * grad_actions).sum(), {**now, "q": q}

            now = fused.actor_step(self.actor, self.actor_optimizer, obs, head_loss)
            q, p, log_p = now["q"], now["p"], now["log_p"]

        # Temperatures as in _update: the continuous target counts the read arguments only.
        discrete_entropy = -(p * log_p).sum(1).detach()
        continuous = now["continuous_log_prob"].detach()
        per_argument_target = self.config.target_entropy_per_dim * macro.arguments
        self.log_alpha.grad = -(continuous + per_argument_target * now["reading"].detach()).mean().reshape(())
        self._step_alpha()
        self.log_alpha_discrete.grad = (discrete_entropy.mean() - self.discrete_target).reshape(())
        self.alpha_discrete_optimizer.step()
        soft_update(self._target_params, self._critic_params, self.config.tau)
        return {
            "critic_loss": critic_loss,
            "actor_q": float((p.detach() * q.detach()).sum(1).mean()),
            "entropy": float(-continuous.mean()),
            "discrete_entropy": float(discrete_entropy.mean()),
            "td_error": td_error,
        }

    # -- state ----------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        def weights(net: torch.nn.Module) -> dict[str, torch.Tensor]:
            return {key: value.clone() for key, value in net.state_dict().items()}

        state = {
            "actor": weights(self.actor),
            "critics": [weights(c) for c in self.critics],
            "target_critics": [weights(c) for c in self.target_critics],
            "log_alpha": float(self.log_alpha.detach()),
            "actor_optimizer": copy.deepcopy(self.actor_optimizer.state_dict()),
            "critic_optimizer": copy.deepcopy(self.critic_optimizer.state_dict()),
            "alpha_optimizer": copy.deepcopy(self.alpha_optimizer.state_dict()),
            "log_alpha_discrete": float(self.log_alpha_discrete.detach()),
            "alpha_discrete_optimizer": copy.deepcopy(self.alpha_discrete_optimizer.state_dict()),
            "buffer": self.buffer.state_dict(),
            "explore_rng": generator_state(self.explore_rng),
            "replay_rng": generator_state(self.replay_rng),
            "sample_rng": self.sample_rng.get_state(),
            "updates": self.updates,
            "transitions": self.transitions,
        }
        if self.sampler is not None:
            state["priorities"] = self.sampler.state_dict(len(self.buffer))
        if self.nstep is not None:
            state["nstep_windows"] = self.nstep.state_dict()
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        try:
            self.actor.load_state_dict(state["actor"])
            for nets, key in ((self.critics, "critics"), (self.target_critics, "target_critics")):
                for net, weights in zip(nets, state[key], strict=True):
                    net.load_state_dict(weights)
            with torch.no_grad():
                self.log_alpha.fill_(float(state["log_alpha"]))
            self.actor_optimizer.load_state_dict(copy.deepcopy(state["actor_optimizer"]))
            self.critic_optimizer.load_state_dict(copy.deepcopy(state["critic_optimizer"]))
            self.alpha_optimizer.load_state_dict(copy.deepcopy(state["alpha_optimizer"]))
            if self.macro is not None:
                with torch.no_grad():
                    self.log_alpha_discrete.fill_(float(state["log_alpha_discrete"]))
                self.alpha_discrete_optimizer.load_state_dict(copy.deepcopy(state["alpha_discrete_optimizer"]))
            self.buffer.load_state_dict(state["buffer"])
            restore_generator(self.explore_rng, state["explore_rng"])
            restore_generator(self.replay_rng, state["replay_rng"])
            self.sample_rng.set_state(torch.as_tensor(state["sample_rng"], dtype=torch.uint8))
            self.updates, self.transitions = int(state["updates"]), int(state["transitions"])
            if self.sampler is not None:
                self.sampler.load_state_dict(state["priorities"])
            if self.nstep is not None:
                self.nstep.load_state_dict(state["nstep_windows"])
        except KeyError as err:
            raise ValueError(f"learner {self.name!r}: the state has no {err} (saved by another learner?)") from err
        except RuntimeError as err:  # torch's shape mismatch
            raise ValueError(f"learner {self.name!r}: weights do not fit this config: {err}") from err


def _step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()


def build(spec: LearnerSpec, config: Config) -> SACLearner:
    """The learner for ``spec``; the registry's entry point for type ``sac``."""
    return SACLearner(spec, config)
