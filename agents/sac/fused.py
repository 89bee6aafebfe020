"""SAC's update through the hand-written network passes (``update_impl: fused``).

The same update as the autograd reference of :mod:`agents.sac.learner`, with every pass through a
network written out with :meth:`MLP.forward_cached` and :meth:`MLP.backward` into preallocated tensors,
as DDPG's fused update does (:mod:`agents.ddpg.update`):

- the critics' step: forward, the squared-error gradient by hand, backward into the weight gradients;
- the target's and the actor's critic values on every row's candidate actions (one per row with the
  Gaussian head, one per team choice with the macro head) in one assembled ``(rows * choices, in)``
  input, with its activations kept;
- the actor's step: each critic runs backward with the loss's gradient on the rows where it is the
  smaller of the two (zero on the others), toward its action columns only (its weight gradients are
  not needed), and the actor's own network backward into its weight gradients.

Only the policy head, a few element-wise operations on the actor's outputs (the log-softmax over the
macro actions, the reparameterised Gaussian and its ``tanh``), stays on autograd: its gradient with
respect to the actor's outputs joins the critics' gradient through one surrogate scalar,
``loss(head(z), q) + sum(actions(z) * dL/d actions)`` with ``q`` and ``dL/d actions`` held constant,
whose gradient in ``z`` is the actor loss's.

The passes are the matrix products autograd runs (``addmm`` forward, ``mm`` backward), without its
graph, its temporary tensors or the critics' unused weight gradients; ``tests/agents/test_sac_fused.py``
checks that both implementations give the same networks after a run of updates. Where the two critics'
values tie exactly, the reference's ``torch.minimum`` splits the gradient between them and this takes
the first critic's (a tie of two float32 values from different networks does not arise in practice).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

from agents.ddpg.networks import MLP, MLPWorkspace

# The actor's policy head as a loss: the actor's outputs -> (the surrogate scalar, what the caller keeps).
HeadLoss = Callable[[torch.Tensor], tuple[torch.Tensor, dict[str, torch.Tensor]]]


class FusedPasses:
    """Workspaces of the hand-written passes, allocated once per network and row count, and the passes."""

    def __init__(self, obs_size: int, action_size: int, networks: Sequence[MLP]) -> None:
        self.obs_size, self.action_size = obs_size, action_size
        self._work: dict[tuple[int, int], MLPWorkspace] = {}
        self._inputs: dict[int, torch.Tensor] = {}
        self._action_grad: dict[int, torch.Tensor] = {}
        for network in networks:
            network.zero_grads_allocated()  # backward() overwrites these; no zero_grad() between steps

    def work(self, network: MLP, rows: int) -> MLPWorkspace:
        """``network``'s workspace for batches of ``rows`` rows (one per network: passes do not share)."""
        key = (id(network), rows)
        if key not in self._work:
            self._work[key] = network.workspace(rows)
        return self._work[key]

    def inputs(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """The critics' input ``[s, a_c]`` for every row's ``C`` actions ``(N, C, n)``: ``(N * C, in)``."""
        rows, choices = actions.shape[0], actions.shape[1]
        total = rows * choices
        if total not in self._inputs:
            self._inputs[total] = torch.empty((total, self.obs_size + self.action_size), dtype=torch.float32)
        assembled = self._inputs[total].view(rows, choices, -1)
        assembled[:, :, : self.obs_size].copy_(obs[:, None, :])
        assembled[:, :, self.obs_size :].copy_(actions)
        return self._inputs[total]

    def values(self, critics: Sequence[MLP], x: torch.Tensor) -> list[torch.Tensor]:
        """Each critic's ``(rows,)`` values on ``x``, their activations kept for :meth:`action_grad`.

        The returned tensors live in the workspaces: valid until the same critic sees as many rows again.
        """
        with torch.no_grad():
            return [critic.forward_cached(x, self.work(critic, x.shape[0])).squeeze(1) for critic in critics]

    def action_grad(self, critics: Sequence[MLP], x: torch.Tensor, grad_values: Sequence[torch.Tensor]) -> torch.Tensor:
        """``sum_k dL/dQ_k * dQ_k/da`` on the rows of the last :meth:`values` call with ``x``: ``(rows, n)``.

        ``grad_values[k]`` is ``dL/dQ_k`` per row. The critics' weight gradients are left untouched.
        """
        rows = x.shape[0]
        if rows not in self._action_grad:
            self._action_grad[rows] = torch.empty((rows, self.action_size), dtype=torch.float32)
        out = self._action_grad[rows].zero_()
        with torch.no_grad():
            for critic, grad in zip(critics, grad_values, strict=True):
                grad_first = critic.backward(x, self.work(critic, rows), grad.reshape(rows, 1), write_grads=False)
                # Only the action columns of the first layer lead back to the actor.
                out.addmm_(grad_first, critic.layers[0].weight[:, self.obs_size :])
        return out

    def critic_step(
        self,
        critics: Sequence[MLP],
        optimizer: torch.optim.Optimizer,
        obs_action: torch.Tensor,
        target: torch.Tensor,
        weights: torch.Tensor | None,
    ) -> tuple[float, torch.Tensor]:
        """One Adam step of every critic on ``mean(w * (Q_k - y) ** 2)``; the mean loss and ``|Q_1 - y|``."""
        rows = obs_action.shape[0]
        losses, td_errors = [], []
        with torch.no_grad():
            for critic in critics:
                work = self.work(critic, rows)
                error = critic.forward_cached(obs_action, work).squeeze(1).sub(target)
                if not td_errors:  # the priorities follow the first critic, as the reference's do
                    td_errors.append(error.abs())
                squared = error.square()
                if weights is not None:
                    squared.mul_(weights)
                    error.mul_(weights)
                losses.append(float(squared.mean()))
                # d mean(w e^2) / dQ = 2 w e / N
                critic.backward(obs_action, work, error.mul_(2.0 / rows).unsqueeze(1), write_grads=True)
        optimizer.step()
        return sum(losses) / len(losses), td_errors[0]

    def actor_step(
        self, actor: MLP, optimizer: torch.optim.Optimizer, obs: torch.Tensor, head_loss: HeadLoss
    ) -> dict[str, torch.Tensor]:
        """One Adam step of the actor: its forward pass, ``head_loss`` on its outputs, its backward pass.

        ``head_loss(z)`` gets the actor's outputs ``z`` (a leaf of autograd) and returns the surrogate
        scalar (module docstring) and what the caller wants back from the head.
        """
        work = self.work(actor, obs.shape[0])
        with torch.no_grad():
            out = actor.forward_cached(obs, work)
        leaf = out.detach().requires_grad_(True)
        surrogate, results = head_loss(leaf)
        grad_out = torch.autograd.grad(surrogate, leaf)[0]
        with torch.no_grad():
            actor.backward(obs, work, grad_out, write_grads=True)
        optimizer.step()
        return results
