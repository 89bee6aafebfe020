"""Proportional prioritized replay (Schaul et al., 2016): a numpy sum-tree over the replay buffer's rows.

Row ``i`` is drawn with probability ``P(i) = p_i ** alpha / sum_k p_k ** alpha``, its priority
``p_i = |delta_i| + eps`` the absolute TD error of its last update (``eps`` keeps every row drawable). A
new row gets the largest priority seen so far, so it is replayed at least once soon. The bias of the
non-uniform draw is corrected by importance weights ``w_i = (N * P(i)) ** -beta``, divided by the
batch's largest so that they only scale the step down; ``beta`` is annealed linearly from
``priority_beta`` to 1 over ``priority_beta_updates`` updates (0: constant).

A batch is stratified as in the paper: the total priority is cut into ``batch_size`` equal segments and
one point is drawn uniformly in each, then found in the tree by a vectorised descent (one numpy pass per
tree level), so a batch of 4000 costs 17 passes over 4000 values for a buffer of 100 000.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch


class SumTree:
    """A complete binary tree of float64 sums over ``capacity`` non-negative leaf values.

    Node 1 is the root, node ``k`` has children ``2k`` and ``2k + 1``, and the leaves are nodes
    ``leaf_count .. leaf_count + capacity - 1`` (``leaf_count`` the next power of two; the padding leaves
    stay 0).
    """

    def __init__(self, capacity: int) -> None:
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise ValueError(f"sum-tree capacity must be a positive int, got {capacity!r}")
        self.capacity = capacity
        self.depth = (capacity - 1).bit_length()
        self.leaf_count = 1 << self.depth
        self.nodes = np.zeros(2 * self.leaf_count, dtype=np.float64)

    @property
    def total(self) -> float:
        """The sum of all leaves."""
        return float(self.nodes[1])

    @property
    def leaves(self) -> np.ndarray:
        """The leaf values (a view; write through :meth:`set` or :meth:`update`, never directly)."""
        return self.nodes[self.leaf_count : self.leaf_count + self.capacity]

    def set(self, index: int, value: float) -> None:
        """Leaf ``index`` becomes ``value``; the sums above it are recomputed (not adjusted by a delta,
        which would let rounding errors pile up over millions of writes)."""
        nodes = self.nodes
        node = index + self.leaf_count
        nodes[node] = value
        node >>= 1
        while node:
            nodes[node] = nodes[2 * node] + nodes[2 * node + 1]
            node >>= 1

    def update(self, indices: np.ndarray, values: np.ndarray) -> None:
        """Leaves ``indices`` become ``values``, in one vectorised pass per level.

        A batch drawn with replacement can repeat an index: that leaf gets one of its values. Repeated
        parents are recomputed from the same children, so they get the same sum; deduplicating them
        (``np.unique``, a sort per level) would cost more than the repeated writes.
        """
        nodes = self.nodes
        node = np.asarray(indices, dtype=np.int64) + self.leaf_count
        nodes[node] = values
        for _ in range(self.depth):
            node >>= 1
            nodes[node] = nodes[2 * node] + nodes[2 * node + 1]

    def find(self, targets: np.ndarray) -> np.ndarray:
        """For each ``t`` in ``[0, total)``, the leaf ``i`` with ``sum(leaves[:i]) <= t < sum(leaves[:i + 1])``."""
        nodes = self.nodes
        node = np.ones(len(targets), dtype=np.int64)
        rest = np.array(targets, dtype=np.float64)
        for _ in range(self.depth):
            node <<= 1  # the left child
            left = nodes[node]
            right = rest >= left
            rest -= np.where(right, left, 0.0)
            node += right
        return node - self.leaf_count

    def rebuild(self, leaves: np.ndarray) -> None:
        """All leaves at once (a loaded state), every sum recomputed bottom-up."""
        self.nodes[:] = 0.0
        self.nodes[self.leaf_count : self.leaf_count + len(leaves)] = leaves
        for level in range(self.depth - 1, -1, -1):
            first = 1 << level
            children = self.nodes[2 * first : 4 * first]
            self.nodes[first : 2 * first] = children[0::2] + children[1::2]


class PrioritizedSampler:
    """Priorities of a replay buffer's rows, batches drawn from them, and their importance weights."""

    def __init__(self, capacity: int, alpha: float, beta: float, beta_updates: int, eps: float) -> None:
        self.tree = SumTree(capacity)
        self.alpha, self.beta, self.beta_updates, self.eps = float(alpha), float(beta), int(beta_updates), float(eps)
        self.max_priority = 1.0  # the largest |delta| + eps seen; new rows start there

    def added(self, row: int) -> None:
        """Row ``row`` was just written (a new transition, or one overwriting the oldest)."""
        self.tree.set(row, self.max_priority**self.alpha)

    def beta_at(self, updates: int) -> float:
        """The importance-sampling exponent after ``updates`` updates (linear from ``beta`` to 1)."""
        if self.beta_updates <= 0:
            return self.beta
        return self.beta + (1.0 - self.beta) * min(1.0, updates / self.beta_updates)

    def sample(
        self, rng: np.random.Generator, size: int, batch_size: int, updates: int
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``batch_size`` row indices among the ``size`` written rows and their importance weights (float32)."""
        if size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        total = self.tree.total
        targets = (np.arange(batch_size) + rng.random(batch_size)) * (total / batch_size)
        # Rounding can carry a point past the last written row (onto a zero padding leaf): clamp it back.
        indices = np.minimum(self.tree.find(targets), size - 1)
        probabilities = self.tree.leaves[indices] / total
        weights = (size * probabilities) ** -self.beta_at(updates)
        weights /= weights.max()
        return torch.from_numpy(indices), torch.from_numpy(weights.astype(np.float32))

    def update(self, indices: torch.Tensor, td_errors: torch.Tensor) -> None:
        """New priorities ``|delta| + eps`` for the rows of the last batch."""
        priorities = td_errors.double().numpy() + self.eps
        self.max_priority = max(self.max_priority, float(priorities.max()))
        self.tree.update(indices.numpy(), priorities**self.alpha)

    def state_dict(self, size: int) -> dict[str, Any]:
        return {"leaves": self.tree.leaves[:size].copy(), "max_priority": self.max_priority}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        leaves = np.asarray(state["leaves"], dtype=np.float64)
        if leaves.ndim != 1 or len(leaves) > self.tree.capacity:
            raise ValueError(f"priority state has {leaves.shape} leaves; expected at most {self.tree.capacity}")
        self.tree.rebuild(leaves)
        self.max_priority = float(state["max_priority"])
