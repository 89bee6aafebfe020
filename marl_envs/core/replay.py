"""Pickling and copying an env by replaying its episode: exact copies of a pymunk simulation.

A pymunk space cannot be pickled once the env has moved it into a raw Chipmunk space (what the fast
path does), and even pymunk's own space pickling would not make an exact copy: Chipmunk keeps contact
impulses between steps (its warm start) and the broad phase's tree depends on the order things moved,
so a space rebuilt from positions and velocities steps differently from the original while robots
touch. What is plain, small and exact is how the state came about: the arguments the env was built
with, the random generator's state when the episode began, the reset options and the actions since.
A copy rebuilds the env from those and replays the episode, which gives the same Chipmunk state bit for
bit (the simulation is deterministic). That is what :mod:`pickle`, :func:`copy.deepcopy` and with them
process-based vector envs (SuperSuit's ``concat_vec_envs_v1``, Gymnasium's ``AsyncVectorEnv``) use.

A copy costs one replay of the running episode (a few milliseconds for the circle task, more for a long
free kick); stepping pays one dict copy per step to keep the log.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np


class ReplayCopy:
    """Mixin for the envs: ``__getstate__``/``__setstate__`` that rebuild the env and replay its episode.

    The env calls :meth:`_remember_construction` at the top of ``__init__``, :meth:`_remember_reset`
    in ``reset`` once its generator is seeded and before it draws, and :meth:`_remember_step` at the
    end of every successful ``step``.
    """

    _construction: dict[str, Any]
    _replay: tuple[dict[str, Any], Any, list[dict[str, Any]]] | None = None
    np_random: np.random.Generator
    render_mode: str | None

    def _remember_construction(self, arguments: dict[str, Any]) -> None:
        self._construction = {k: v for k, v in arguments.items() if k not in ("self", "__class__")}
        self._replay = None

    def _remember_reset(self, options: Any, generator_state: dict[str, Any] | None = None) -> None:
        """Start the log: the generator's state before the reset drew (default: ``np_random``'s now)."""
        state = self.np_random.bit_generator.state if generator_state is None else generator_state
        self._replay = (copy.deepcopy(state), copy.deepcopy(options), [])

    def _remember_step(self, actions: dict[str, Any]) -> None:
        if self._replay is not None:
            # Copy what a caller may mutate and reuse (arrays, lists); numbers are immutable.
            self._replay[2].append(
                {a: (v.copy() if isinstance(v, np.ndarray | list) else v) for a, v in actions.items()}
            )

    def __getstate__(self) -> dict[str, Any]:
        return {
            "construction": self._construction,
            "replay": self._replay,
            "np_random": self.np_random.bit_generator.state,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["construction"])  # type: ignore[misc]
        replay = state["replay"]
        if replay is not None:
            rng_state, options, actions = replay
            self.np_random.bit_generator.state = rng_state
            # Replay without opening a window: trails and records are kept as in rgb_array mode.
            mode = self.render_mode
            if mode == "human":
                self.render_mode = "rgb_array"
            try:
                self.reset(options=options)  # type: ignore[attr-defined]
                for step_actions in actions:
                    self.step(step_actions)  # type: ignore[attr-defined]
            finally:
                self.render_mode = mode
        self.np_random.bit_generator.state = state["np_random"]
