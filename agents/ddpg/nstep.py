"""n-step returns over semi-Markov transitions, built per agent before they reach the replay buffer.

A semi-Markov transition ``j`` carries a reward ``r_j`` that is already discounted inside it (the
trainer sums the rewards of the steps it covered, each weighted from the decision) and a duration
``e_j``. The n-step transition that starts at transition ``k`` covers transitions ``k .. k + n - 1``::

    R = sum_j gamma ** (e_k + ... + e_{j-1}) * r_j          (j = k .. k + n - 1)
    elapsed = e_k + ... + e_{k+n-1}

with the observation and action of transition ``k`` and the next observation and end flags of the last
one. It is itself a semi-Markov transition: the target ``R + gamma ** elapsed * Q'(s', pi'(s'))`` of
the unchanged update is exactly the n-step target, so the buffer and the update need nothing new.

An episode end cuts the windows short: when a transition is ``terminated`` or ``truncated``, every
window still open for that agent is emitted up to it (the last one of a single transition), carrying
its flags, so a terminated window does not bootstrap and a truncated one bootstraps from the last
``next_obs``. Windows are kept per ``Transition.agent``: an independent learner shared by several agents
(IL) gets one window per agent, a joint learner (JAL) one for its team.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

# obs, action (actor units), reward, next_obs, elapsed, terminated, truncated: what ReplayBuffer.add takes.
Row = tuple[np.ndarray, np.ndarray, float, np.ndarray, float, bool, bool]


class NStepWindows:
    """Per-agent windows of the last ``n`` transitions; every complete or cut window goes to ``emit``."""

    def __init__(self, n: int, gamma: float, emit: Callable[..., None]) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"n_step must be a positive int, got {n!r}")
        self.n, self.gamma, self.emit = n, float(gamma), emit
        self.windows: dict[str, deque[Row]] = {}

    def push(self, agent: str, row: Row) -> None:
        """Add one transition of ``agent`` (its arrays already copies), emitting what it completes."""
        window = self.windows.setdefault(agent, deque())
        window.append(row)
        if row[5] or row[6]:  # terminated or truncated: the episode goes no further for this agent
            self._drain(window)
            del self.windows[agent]
        elif len(window) == self.n:
            self._emit(window)
            window.popleft()

    def flush(self) -> None:
        """Emit every open window as it stands (they bootstrap from their last ``next_obs``)."""
        for window in self.windows.values():
            self._drain(window)
        self.windows.clear()

    def pending(self) -> int:
        """Transitions held in open windows."""
        return sum(len(window) for window in self.windows.values())

    def _drain(self, window: deque[Row]) -> None:
        while window:
            self._emit(window)
            window.popleft()

    def _emit(self, window: deque[Row]) -> None:
        reward, elapsed = 0.0, 0.0
        for row in window:
            # Transition j's own (internally discounted) reward, discounted by the time before it.
            reward += self.gamma**elapsed * row[2]
            elapsed += row[4]
        first, last = window[0], window[-1]
        self.emit(first[0], first[1], reward, last[3], elapsed, last[5], last[6])

    # -- state ---------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            agent: [[row[0], row[1], row[2], row[3], row[4], row[5], row[6]] for row in window]
            for agent, window in self.windows.items()
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.windows = {
            agent: deque(
                (
                    np.asarray(obs, np.float32),
                    np.asarray(action, np.float32),
                    float(reward),
                    np.asarray(next_obs, np.float32),
                    float(elapsed),
                    bool(terminated),
                    bool(truncated),
                )
                for obs, action, reward, next_obs, elapsed, terminated, truncated in rows
            )
            for agent, rows in state.items()
        }
