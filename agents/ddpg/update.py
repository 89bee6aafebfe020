"""One DDPG update on a mini-batch: critic step, actor step, soft target updates.

In the order of Lillicrap et al.'s algorithm (and of Stable-Baselines3's ``DDPG``, which is its ``TD3``
with the twin critics, the delayed actor and the target smoothing off):

1. target ``y = r + gamma ** elapsed * (1 - terminated) * Q'(s', pi'(s'))`` from the target networks;
   ``elapsed`` is the semi-Markov transition's duration, ``terminated`` cancels the bootstrap and a
   truncation (time limit) keeps it;
2. one Adam step of the critic on ``mean((Q(s, a) - y) ** 2)``;
3. one Adam step of the actor on ``-mean(Q(s, pi(s)))`` through the just-updated critic (the critic's
   weights are not changed by it);
4. ``theta' <- tau * theta + (1 - tau) * theta'`` for both target networks (one ``torch._foreach_lerp_``).

Two implementations compute the same thing (``Config.update_impl``):

- ``"autograd"``: the reference, written with ``torch.autograd`` like any DDPG;
- ``"fused"`` (the default): the same forward and backward passes written out with ``addmm``/``mm`` into
  preallocated tensors, the critic's input ``[s, a]`` read as a column slice of the sampled batch, and the
  actor's gradient taken only through the critic's action columns. On one core and a batch of 4000 it
  spends its time in the matrix products themselves; see ``docs/agents/ddpg.md`` for the measured speed.
  ``tests/test_ddpg_update.py`` checks that both give the same networks after an update.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F  # noqa: N812 (the usual name)

from agents.ddpg.networks import MLP, soft_update
from agents.ddpg.replay import ReplayBuffer

UPDATE_IMPLS = ("fused", "autograd")


@dataclass(frozen=True)
class UpdateResult:
    """What one update measured (before its own steps): the critic's loss and the actor's mean Q."""

    critic_loss: float
    actor_q: float


class DDPGUpdate:
    """Performs updates of four networks and two optimisers on mini-batches from ``buffer``."""

    def __init__(
        self,
        actor: MLP,
        critic: MLP,
        target_actor: MLP,
        target_critic: MLP,
        actor_optimizer: torch.optim.Optimizer,
        critic_optimizer: torch.optim.Optimizer,
        buffer: ReplayBuffer,
        *,
        gamma: float,
        tau: float,
        batch_size: int,
        impl: str = "fused",
    ) -> None:
        if impl not in UPDATE_IMPLS:
            raise ValueError(f"update_impl must be one of {UPDATE_IMPLS}, got {impl!r}")
        self.actor, self.critic, self.target_actor, self.target_critic = actor, critic, target_actor, target_critic
        self.actor_optimizer, self.critic_optimizer = actor_optimizer, critic_optimizer
        self.buffer, self.gamma, self.tau, self.batch_size, self.impl = buffer, gamma, tau, batch_size, impl
        self.sources = [*actor.parameters(), *critic.parameters()]
        self.targets = [*target_actor.parameters(), *target_critic.parameters()]
        for network in (actor, critic):
            network.zero_grads_allocated()
        width = buffer.obs_size + buffer.action_size
        # Workspaces reused by every fused update (the batch, the critic's assembled input, dQ/dQ).
        self.batch = torch.empty((batch_size, buffer.width), dtype=torch.float32)
        self.critic_input = torch.empty((batch_size, width), dtype=torch.float32)
        self.actor_objective_grad = torch.full((batch_size, 1), -1.0 / batch_size, dtype=torch.float32)
        self.grad_action = torch.empty((batch_size, buffer.action_size), dtype=torch.float32)
        self.work = {
            "actor": actor.workspace(batch_size),
            "critic": critic.workspace(batch_size),
            "target_actor": target_actor.workspace(batch_size),
            "target_critic": target_critic.workspace(batch_size),
        }

    def __call__(self, indices: torch.Tensor) -> UpdateResult:
        """One update on the buffer rows ``indices`` (``batch_size`` of them)."""
        if indices.shape != (self.batch_size,):
            raise ValueError(f"update needs {self.batch_size} row indices, got shape {tuple(indices.shape)}")
        batch = self.buffer.gather(indices, out=self.batch)
        result = self._fused(batch) if self.impl == "fused" else self._autograd(batch)
        soft_update(self.targets, self.sources, self.tau)
        return result

    # -- the columns of a sampled batch ----------------------------------------------------------
    def _columns(self, batch: torch.Tensor) -> tuple[torch.Tensor, ...]:
        b = self.buffer
        return (
            batch[:, b.obs_columns],
            batch[:, b.obs_action_columns],
            batch[:, b.next_obs_columns],
            batch[:, b.reward_column],
            batch[:, b.elapsed_column],
            batch[:, b.terminated_column],
        )

    def _target(self, q_next: torch.Tensor, reward: torch.Tensor, elapsed: torch.Tensor, terminated: torch.Tensor):
        # r + gamma^elapsed * (1 - terminated) * Q'(s', pi'(s'))
        return torch.pow(self.gamma, elapsed).mul_(1.0 - terminated).mul_(q_next).add_(reward)

    # -- reference implementation -----------------------------------------------------------------
    def _autograd(self, batch: torch.Tensor) -> UpdateResult:
        obs, obs_action, next_obs, reward, elapsed, terminated = self._columns(batch)
        with torch.no_grad():
            next_action = self.target_actor(next_obs)
            q_next = self.target_critic(torch.cat([next_obs, next_action], dim=1)).squeeze(1)
            target = self._target(q_next, reward, elapsed, terminated)
        critic_loss = F.mse_loss(self.critic(obs_action).squeeze(1), target)
        self.critic_optimizer.zero_grad(set_to_none=False)
        critic_loss.backward()
        self.critic_optimizer.step()

        self.critic.requires_grad_(False)  # the actor's loss must not touch the critic's gradients
        actor_q = self.critic(torch.cat([obs, self.actor(obs)], dim=1)).mean()
        self.actor_optimizer.zero_grad(set_to_none=False)
        (-actor_q).backward()
        self.actor_optimizer.step()
        self.critic.requires_grad_(True)
        return UpdateResult(float(critic_loss.detach()), float(actor_q.detach()))

    # -- fast implementation ------------------------------------------------------------------------
    def _fused(self, batch: torch.Tensor) -> UpdateResult:
        obs, obs_action, next_obs, reward, elapsed, terminated = self._columns(batch)
        n_obs = self.buffer.obs_size
        critic_input, work = self.critic_input, self.work
        with torch.no_grad():
            critic_input[:, :n_obs].copy_(next_obs)
            critic_input[:, n_obs:].copy_(self.target_actor.forward_cached(next_obs, work["target_actor"]))
            q_next = self.target_critic.forward_cached(critic_input, work["target_critic"]).squeeze(1)
            target = self._target(q_next, reward, elapsed, terminated)

            error = self.critic.forward_cached(obs_action, work["critic"]).squeeze(1).sub_(target)
            critic_loss = float(error.square().mean())
            # d mean(err^2) / dQ = 2 err / B
            grad_q = error.mul_(2.0 / self.batch_size).unsqueeze(1)
            self.critic.backward(obs_action, work["critic"], grad_q, write_grads=True)
        self.critic_optimizer.step()

        with torch.no_grad():
            action = self.actor.forward_cached(obs, work["actor"])
            critic_input[:, :n_obs].copy_(obs)
            critic_input[:, n_obs:].copy_(action)
            actor_q = float(self.critic.forward_cached(critic_input, work["critic"]).mean())
            grad_first = self.critic.backward(critic_input, work["critic"], self.actor_objective_grad, False)
            # Only the action columns of the critic's first layer lead back to the actor.
            grad_action = torch.mm(grad_first, self.critic.layers[0].weight[:, n_obs:], out=self.grad_action)
            # Through the logistic output: d sigmoid(z) / dz = sigmoid(z) (1 - sigmoid(z)).
            grad_logits = grad_action.mul_(action).mul_(1.0 - action)
            self.actor.backward(obs, work["actor"], grad_logits, write_grads=True)
        self.actor_optimizer.step()
        return UpdateResult(critic_loss, actor_q)
