"""Feature maps for linear learners over (observation, action): tile coding (CMAC) and one-hot.

Both give, for one observation, the active features of *every* action in one vectorised call, in a
factored form the learner exploits. The table has ``num_cells`` cells of ``slots`` rows each (row
``cell * slots + slot``); an observation activates one cell per tiling, and action ``a``'s feature in
tiling ``t`` is that cell's row of slot ``slot[t, a]``::

    cells = features.cells(obs)   # (num_tilings,) the active cell of every tiling
    phi(obs, a) = the rows cells[t] * slots + slot[t, a] for t in range(num_tilings)

so ``table.reshape(num_cells, slots, -1)[cells]`` gathers every action's rows at once. Two observations
have the same features exactly when their ``cells`` are equal, so the cells also serve as the state's
key (GraWoLF's decision rule compares them).

**Tile coding.** ``num_tilings`` grids over the observation, each cell ``widths[d]`` wide in dimension
``d`` (metres or metres per second: scaling is the caller's job, like Sutton's ``tiles3``), plus one more
dimension for the action index ``0..n-1`` whose tile width is the whole action line (``n - 1``). Tiling
``t`` is shifted by ``t * k_d / num_tilings`` of a width in dimension ``d``, with ``k_d = 1, 3, 5, ...``
the odd numbers (Miller and Glanz's asymmetric displacement), so that the tilings do not line up along
any diagonal. On the action dimension this puts a tile boundary into every gap between neighbouring
actions in some tilings: neighbouring actions share most tiles, the two extreme actions (exactly one
width apart) share none, and each tiling splits the actions into two groups, so every tiling has exactly
two action slots.

A cell (its integer coordinates) is hashed into its tiling's part of the table by multiply-shift hashing
with odd 64-bit multipliers drawn once from a fixed seed: deterministic, the same in every process and on every machine,
independent of visit order (unlike ``tiles3``'s hash table), so a saved learner needs only the
constructor arguments, which it saves with its weights.

**One-hot.** For a ``Discrete`` observation: one "tiling", one cell per observation, one slot per
action, row ``obs * n + a``: the tabular case, for matrix games and other small games.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

# Keeps every shifted coordinate positive so that truncation to an integer is a floor, for observations
# up to 2**20 widths below zero (float64 keeps 2**-32 of a width of resolution there).
_COORDINATE_SHIFT = 2.0**20
_HASH_SEED = 20030809  # fixes the hash multipliers; never change it, or saved tables no longer line up


class TileCoder:
    """Hashed tile coding over a ``dims``-dimensional observation plus a discrete action dimension.

    Args:
        widths: tile width per observation dimension, in that dimension's unit (e.g. 0.8 m, 1.6 m/s).
        num_actions: the actions ``0..num_actions-1`` (the action dimension spans ``num_actions - 1``).
        num_tilings: number of offset tilings (16 in the paper).
        table_size: rows of the hashed table at most (at least ``2 * num_tilings``).

    Each tiling owns ``P`` cells (``P`` the largest power of two with ``2 * num_tilings * P <= table_size``),
    cells ``t * P .. t * P + P - 1``, and each cell holds its two action slots as adjacent rows. So the
    ``2 * num_tilings`` rows of one observation are always distinct (updates never need unbuffered
    ``np.add.at`` adds), and each tiling hashes with its own random odd multipliers (multiply-shift), so
    that collisions in one tiling are independent of those in the others.
    """

    def __init__(self, widths: Sequence[float], num_actions: int, num_tilings: int = 16, table_size: int = 2**16):
        widths_array = np.asarray(widths, dtype=np.float64)
        if widths_array.ndim != 1 or widths_array.size == 0 or not np.all(widths_array > 0):
            raise ValueError(f"tile widths must be a non-empty list of positive numbers, got {list(widths)}")
        if isinstance(num_actions, bool) or not isinstance(num_actions, int) or num_actions < 2:
            raise ValueError(f"num_actions must be an integer >= 2, got {num_actions!r}")
        if isinstance(num_tilings, bool) or not isinstance(num_tilings, int) or num_tilings < 1:
            raise ValueError(f"num_tilings must be a positive integer, got {num_tilings!r}")
        if isinstance(table_size, bool) or not isinstance(table_size, int) or table_size < 2 * num_tilings:
            raise ValueError(f"table_size must be an integer >= 2 * num_tilings, got {table_size!r}")
        self.widths = widths_array
        self.num_actions = num_actions
        self.num_tilings = num_tilings
        dims = widths_array.size
        self._inverse_widths = 1.0 / widths_array
        odd = 2 * np.arange(dims + 1) + 1  # displacement 1, 3, 5, ... per dimension, the action last
        # Offsets as fractions of a width: tiling t is shifted by t * k_d / n (mod 1) in dimension d.
        fractions = (np.arange(num_tilings)[:, None] * odd[None, :] / num_tilings) % 1.0
        self._offsets = fractions[:, :dims] + _COORDINATE_SHIFT  # (tilings, dims), in widths
        # The action dimension: action a sits at a / (n - 1) widths plus the tiling's offset, so its tile
        # is one of two, the same two in every state: the tiling's "slot" 0 or 1.
        action_coordinate = np.arange(num_actions)[None, :] / (num_actions - 1) + fractions[:, dims : dims + 1]
        action_tile = np.floor(action_coordinate + 1e-12).astype(np.int64)  # (tilings, actions)
        #: slot[t, a]: which of tiling t's two action tiles action a falls in.
        self.slot = (action_tile - action_tile[:, :1]).astype(np.intp)
        self.slots = 2
        cells_log2 = int(table_size // (2 * num_tilings)).bit_length() - 1
        cells = 1 << cells_log2  # cells per tiling
        self.num_cells = num_tilings * cells
        self.table_size = self.slots * self.num_cells
        seed = np.random.SeedSequence([_HASH_SEED, num_tilings, dims])
        draws = np.random.default_rng(seed).integers(0, 2**64, (num_tilings, dims), dtype=np.uint64, endpoint=False)
        # Odd multipliers per tiling and dimension, as int64: the products wrap modulo 2**64 exactly as
        # unsigned ones would, and the cells come out as intp, which numpy indexes with fastest.
        self._multipliers = (draws | np.uint64(1)).view(np.int64)
        self._shift = 64 - cells_log2
        # The arithmetic shift leaves the hash's top bits as a signed number in [-P/2, P/2); adding P/2
        # maps it onto the tiling's cells.
        self._cell_base = np.arange(num_tilings, dtype=np.int64) * cells + cells // 2
        self._coordinates = np.empty((num_tilings, dims), dtype=np.int64)  # scratch for cells()

    def cells(self, obs: Any) -> np.ndarray:
        """The active cell of every tiling, ``(num_tilings,)`` indices into the table's cells.

        Five numpy calls: this runs at every step of every agent. (The float coordinates are truncated
        to integers as the sum is written: they are positive, so that is the floor.)
        """
        if self._shift == 64:  # one cell per tiling: every observation shares it
            return self._cell_base.copy()
        np.add(obs * self._inverse_widths, self._offsets, out=self._coordinates, casting="unsafe")
        cells = np.vecdot(self._coordinates, self._multipliers)
        cells >>= self._shift
        cells += self._cell_base
        return cells

    def action_indices(self, obs: Any, action: int) -> np.ndarray:
        """The table rows of ``phi(obs, action)``, one per tiling (for tests and inspection)."""
        return self.cells(obs) * self.slots + self.slot[:, action]

    def describe(self) -> dict[str, Any]:
        """Everything that determines the features (saved with a learner's weights)."""
        return {
            "kind": "tiles",
            "widths": self.widths.tolist(),
            "num_actions": self.num_actions,
            "num_tilings": self.num_tilings,
            "table_size": self.table_size,
            "hash": "multiply-shift-v4",
        }


class OneHot:
    """One feature per (observation, action) pair of a ``Discrete`` observation: the tabular case."""

    def __init__(self, num_observations: int, num_actions: int) -> None:
        if not isinstance(num_observations, int) or num_observations < 1:
            raise ValueError(f"num_observations must be a positive integer, got {num_observations!r}")
        if not isinstance(num_actions, int) or num_actions < 1:
            raise ValueError(f"num_actions must be a positive integer, got {num_actions!r}")
        self.num_observations = num_observations
        self.num_actions = num_actions
        self.num_tilings = 1
        self.slots = num_actions
        self.num_cells = num_observations
        self.table_size = num_observations * num_actions
        self.slot = np.arange(num_actions, dtype=np.intp)[None, :]

    def cells(self, obs: Any) -> np.ndarray:
        """``[obs]``: the observation is its own cell, whose rows are ``obs * n + a``."""
        value = int(obs)
        if not 0 <= value < self.num_observations:
            raise ValueError(f"observation {obs!r} outside Discrete({self.num_observations})")
        return np.array([value], dtype=np.intp)

    def action_indices(self, obs: Any, action: int) -> np.ndarray:
        return self.cells(obs) * self.slots + action

    def describe(self) -> dict[str, Any]:
        return {"kind": "onehot", "num_observations": self.num_observations, "num_actions": self.num_actions}
