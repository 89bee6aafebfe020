"""SAC's update through the hand-written network passes (``update_impl: fused``).

The same update as the autograd reference of :mod:`agents.sac.learner`, with every pass through a
network written out with :meth:`MLP.forward_cached` and :meth:`MLP.backward` into preallocated tensors,
as DDPG's fused update does (:mod:`agents.ddpg.update`):

- the critics' step: forward, the squared-error gradient by hand, backward into the weight gradients;
- the target's and the actor's critic values on every row's candidate actions (one per row with the
  Gaussian head, one per team choice with the macro head) as ``(rows * choices)`` rows, the first
  layer's observation part computed once per row, with the activations kept;
- the actor's step: each critic runs backward, on the rows where it is the smaller of the two only,
  toward its action columns only (its weight gradients are not needed), and the actor's own network
  backward into its weight gradients.

Only the policy head, a few element-wise operations on the actor's outputs (the log-softmax over the
macro actions, the reparameterised Gaussian and its ``tanh``), stays on autograd: its gradient with
respect to the actor's outputs joins the critics' gradient through one surrogate scalar,
``loss(head(z), q) + sum(actions(z) * dL/d actions)`` with ``q`` and ``dL/d actions`` held constant,
whose gradient in ``z`` is the actor loss's.

The passes are the matrix products autograd runs (``addmm`` forward, ``mm`` backward), without its
graph, its temporary tensors, the critics' unused weight gradients, the repeated observation products
and the backward products that autograd multiplies by zero; ``tests/agents/test_sac_fused.py``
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
        self._work: dict[tuple[int, int, str], MLPWorkspace] = {}
        self._scratches: dict[tuple[str, tuple[int, ...]], torch.Tensor] = {}
        for network in networks:
            network.zero_grads_allocated()  # backward() overwrites these; no zero_grad() between steps

    def work(self, network: MLP, rows: int, purpose: str = "passes") -> MLPWorkspace:
        """``network``'s workspace for batches of ``rows`` rows (one per network and ``purpose``: passes do
        not share; :meth:`action_grad` keeps its gathered rows in a second one, ``"own rows"``)."""
        key = (id(network), rows, purpose)
        if key not in self._work:
            self._work[key] = network.workspace(rows)
        return self._work[key]

    def _scratch(self, name: str, shape: tuple[int, ...]) -> torch.Tensor:
        """A preallocated float32 tensor of ``shape``, one per ``name`` and shape."""
        key = (name, shape)
        if key not in self._scratches:
            self._scratches[key] = torch.empty(shape, dtype=torch.float32)
        return self._scratches[key]

    def values(self, critics: Sequence[MLP], obs: torch.Tensor, actions: torch.Tensor) -> list[torch.Tensor]:
        """Each critic's ``(N * C,)`` values on ``[s_i, a_ic]``, every row's ``C`` actions ``(N, C, n)``, their
        activations kept for :meth:`action_grad`.

        The first layer's observation part ``W_s s_i + b`` is computed once per row and added to each of
        its ``C`` action parts ``W_a a_ic``, rather than once per action on a repeated observation: with the
        macro head's four team choices that saves three of every four products with the observation
        columns (an eighth of the critics' forward multiply-adds). The returned tensors live in the
        workspaces: valid until the same critic sees as many rows again.
        """
        rows, choices = actions.shape[0], actions.shape[1]
        flat = actions.reshape(rows * choices, self.action_size)
        values = []
        with torch.no_grad():
            for critic in critics:
                work = self.work(critic, rows * choices)
                first = critic.layers[0]
                obs_part = self._scratch("obs_part", (rows, first.out_features))
                torch.addmm(first.bias, obs, first.weight[:, : self.obs_size].t(), out=obs_part)
                hidden = torch.mm(flat, first.weight[:, self.obs_size :].t(), out=work.hidden[0])
                hidden.view(rows, choices, -1).add_(obs_part[:, None, :]).clamp_(min=0.0)
                values.append(critic.forward_cached_from_first_hidden(work).squeeze(1))
        return values

    def action_grad(self, critics: Sequence[MLP], grad_min: torch.Tensor, first: torch.Tensor) -> torch.Tensor:
        """The gradient of a loss of ``min(Q_1, Q_2)`` with respect to the actions of the last :meth:`values`
        call, ``(rows, n)``, given ``dL/d min`` per row (``grad_min``) and where the first critic is the
        minimum (``first``, bool).

        Each row's gradient comes from the one critic its minimum takes, so each critic runs backward on
        its own rows only (gathered from its workspace), not on all of them with a zero gradient on half:
        half the backward products. The critics' weight gradients are left untouched.
        """
        rows = grad_min.shape[0]
        out = self._scratch("action_grad", (rows, self.action_size))
        with torch.no_grad():
            for critic, mine in zip(critics, (first, ~first), strict=True):
                index = mine.nonzero().squeeze(1)
                count = index.shape[0]
                if count == 0:
                    continue
                work, own = self.work(critic, rows), self.work(critic, rows, "own rows").leading(count)
                for kept, gathered in zip(work.hidden, own.hidden, strict=True):
                    torch.index_select(kept, 0, index, out=gathered)
                grad = grad_min.index_select(0, index).unsqueeze(1)
                grad_first = critic.backward(None, own, grad, write_grads=False)
                # Only the action columns of the first layer lead back to the actor.
                out.index_copy_(0, index, grad_first.mm(critic.layers[0].weight[:, self.obs_size :]))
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
