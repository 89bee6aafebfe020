"""The actor and critic: dense ReLU networks with a logistic (actor) or linear (critic) output.

Each :class:`MLP` is an ordinary ``torch.nn.Module`` (``forward`` runs through autograd, which the
reference update and anyone who wants the policy as a module use) and also carries two hand-written
paths the fast update and the acting path use:

- :meth:`MLP.forward_cached` / :meth:`MLP.backward`: the forward pass that keeps every hidden
  activation and the matching backward pass that writes the weight gradients straight into
  preallocated ``.grad`` tensors. For a batch of 4000 on one core they do the same matrix products as
  autograd without its graph bookkeeping, temporary masks and extra copies
  (``tests/agents/test_ddpg_networks.py`` checks the gradients against autograd's).
- :meth:`MLP.act_numpy`: one observation through the network in numpy, reading the live torch weights
  through shared memory (no copy after an update). One 18-value observation through the paper's actor
  takes about 9 microseconds this way, against about 44 through ``nn.Module.__call__`` (one core).

Weights are drawn from an explicit ``np.random.Generator`` with PyTorch's default ``nn.Linear``
distribution (uniform in +-1/sqrt(fan_in) for weights and biases), so a seed fixes the networks
without touching torch's global RNG.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

OUTPUTS = ("linear", "sigmoid")


def _relu_backward_(grad: torch.Tensor, activation: torch.Tensor) -> torch.Tensor:
    """``grad`` zeroed where the ReLU output ``activation`` is 0, in place and in one kernel (no bool mask)."""
    return torch.ops.aten.threshold_backward.grad_input(grad, activation, 0.0, grad_input=grad)


class MLPWorkspace:
    """The tensors one :class:`MLP`'s hand-written passes write into, allocated once per batch size.

    Reusing them matters on CPU: a 4000 x 64 float32 tensor is 1 MB, above glibc's ``mmap`` threshold, so
    a fresh one per operation costs page faults: they added about a fifth to a batch-4000 update.
    """

    def __init__(self, batch_size: int, hidden_sizes: Sequence[int], out_size: int) -> None:
        self.hidden = [torch.empty((batch_size, size), dtype=torch.float32) for size in hidden_sizes]
        self.grad_hidden = [torch.empty((batch_size, size), dtype=torch.float32) for size in hidden_sizes]
        self.output = torch.empty((batch_size, out_size), dtype=torch.float32)

    def leading(self, rows: int) -> MLPWorkspace:
        """A workspace over the first ``rows`` rows of this one's tensors (views: nothing is allocated)."""
        view = MLPWorkspace.__new__(MLPWorkspace)
        view.hidden = [tensor[:rows] for tensor in self.hidden]
        view.grad_hidden = [tensor[:rows] for tensor in self.grad_hidden]
        view.output = self.output[:rows]
        return view


class MLP(nn.Module):
    """``in_size -> hidden... (ReLU) -> out_size`` with a ``"linear"`` or ``"sigmoid"`` (logistic) output.

    The paper's actor is ``MLP(18, 5 or 10, (64, 48, 32), "sigmoid")`` and its critic
    ``MLP(18 + 5 or 18 + 10, 1, (64, 48, 32), "linear")``.
    """

    def __init__(
        self, in_size: int, out_size: int, hidden_sizes: Sequence[int], output: str, rng: np.random.Generator
    ) -> None:
        super().__init__()
        if output not in OUTPUTS:
            raise ValueError(f"MLP output must be one of {OUTPUTS}, got {output!r}")
        sizes = [in_size, *hidden_sizes, out_size]
        for size in sizes:
            if isinstance(size, bool) or not isinstance(size, int) or size < 1:
                raise ValueError(f"MLP layer sizes must be positive ints, got {sizes}")
        self.in_size, self.out_size, self.output = in_size, out_size, output
        self.hidden_sizes = tuple(hidden_sizes)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(sizes))
        with torch.no_grad():
            for layer in self.layers:
                bound = 1.0 / np.sqrt(layer.in_features)
                layer.weight.copy_(torch.from_numpy(rng.uniform(-bound, bound, layer.weight.shape).astype(np.float32)))
                layer.bias.copy_(torch.from_numpy(rng.uniform(-bound, bound, layer.bias.shape).astype(np.float32)))
        self._numpy_views: list[tuple[np.ndarray, np.ndarray]] | None = None

    # -- autograd path -------------------------------------------------------------------------
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.logits(x)
        return torch.sigmoid(x) if self.output == "sigmoid" else x

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        """The last layer's linear output (before the logistic function of a ``"sigmoid"`` network)."""
        for layer in self.layers[:-1]:
            x = torch.relu(layer(x))
        return self.layers[-1](x)

    # -- hand-written training path ------------------------------------------------------------
    def workspace(self, batch_size: int) -> MLPWorkspace:
        """Preallocated activation and gradient tensors for batches of ``batch_size`` rows."""
        return MLPWorkspace(batch_size, self.hidden_sizes, self.out_size)

    def forward_cached(self, x: torch.Tensor, work: MLPWorkspace) -> torch.Tensor:
        """The output for a batch ``x`` (no autograd), keeping every hidden ReLU output in ``work``.

        Call under ``torch.no_grad()``. The output activation (sigmoid) is applied, as in :meth:`forward`.
        The returned tensor is ``work.output``: it stays valid until ``work`` is used again.
        """
        hidden = x
        for layer, out in zip(self.layers[:-1], work.hidden, strict=True):
            hidden = torch.addmm(layer.bias, hidden, layer.weight.t(), out=out).clamp_(min=0.0)
        return self._output_cached(hidden, work)

    def forward_cached_from_first_hidden(self, work: MLPWorkspace) -> torch.Tensor:
        """:meth:`forward_cached` from the first hidden layer on, whose ReLU output the caller has written
        into ``work.hidden[0]`` (computed its own way: see :class:`agents.sac.fused.FusedPasses`)."""
        if not self.hidden_sizes:
            raise ValueError("forward_cached_from_first_hidden needs an MLP with at least one hidden layer")
        hidden = work.hidden[0]
        for layer, out in zip(self.layers[1:-1], work.hidden[1:], strict=True):
            hidden = torch.addmm(layer.bias, hidden, layer.weight.t(), out=out).clamp_(min=0.0)
        return self._output_cached(hidden, work)

    def _output_cached(self, hidden: torch.Tensor, work: MLPWorkspace) -> torch.Tensor:
        last = self.layers[-1]
        output = torch.addmm(last.bias, hidden, last.weight.t(), out=work.output)
        return output.sigmoid_() if self.output == "sigmoid" else output

    def backward(
        self, x: torch.Tensor | None, work: MLPWorkspace, grad_out: torch.Tensor, write_grads: bool
    ) -> torch.Tensor:
        """Back-propagate ``grad_out`` (the loss gradient w.r.t. the last layer's *linear* output).

        ``x`` and ``work`` are what the preceding :meth:`forward_cached` saw and kept (``x`` is read only
        for the first layer's weight gradient: ``None`` will do without ``write_grads``). With
        ``write_grads`` the weight and bias gradients overwrite each parameter's preallocated ``.grad``.
        Returns the gradient w.r.t. the first layer's linear output (``dL/d(x W1^T + b1)``): the caller
        multiplies it by slices of ``layers[0].weight`` for whichever input columns it needs.
        """
        grad = grad_out
        for index in range(len(self.layers) - 1, -1, -1):
            layer = self.layers[index]
            layer_input = work.hidden[index - 1] if index > 0 else x
            if write_grads:
                if layer_input is None:
                    raise ValueError("MLP.backward with write_grads needs the input x of the forward pass")
                torch.mm(grad.t(), layer_input, out=layer.weight.grad)
                torch.sum(grad, dim=0, out=layer.bias.grad)
            if index > 0:
                below = torch.mm(grad, layer.weight, out=work.grad_hidden[index - 1])
                grad = _relu_backward_(below, work.hidden[index - 1])
        return grad

    def zero_grads_allocated(self) -> None:
        """Give every parameter a zero ``.grad`` tensor that :meth:`backward` then overwrites in place."""
        for parameter in self.parameters():
            parameter.grad = torch.zeros_like(parameter)

    # -- acting path ---------------------------------------------------------------------------
    def act_numpy(self, x: np.ndarray) -> np.ndarray:
        """The output for one input vector (float32), computed in numpy on the live weights."""
        if self._numpy_views is None:
            # .numpy() shares memory with the parameter, and optimiser steps, soft updates and
            # load_state_dict all write in place, so these views never go stale.
            self._numpy_views = [(layer.weight.detach().numpy(), layer.bias.detach().numpy()) for layer in self.layers]
        hidden = x
        for weight, bias in self._numpy_views[:-1]:
            hidden = np.maximum(weight @ hidden + bias, 0.0)
        weight, bias = self._numpy_views[-1]
        out = weight @ hidden + bias
        # The tanh form of the logistic function cannot overflow, unlike 1 / (1 + exp(-z)).
        return 0.5 * (1.0 + np.tanh(0.5 * out)) if self.output == "sigmoid" else out

    def __setstate__(self, state: dict) -> None:  # deepcopy: views must point at the copy's weights
        super().__setstate__(state)
        self._numpy_views = None

    def extra_repr(self) -> str:
        return f"output={self.output}"


def soft_update(targets: Sequence[torch.Tensor], sources: Sequence[torch.Tensor], tau: float) -> None:
    """``target <- target + tau * (source - target)`` for every pair, in place, in one foreach call."""
    with torch.no_grad():
        torch._foreach_lerp_(list(targets), list(sources), tau)
