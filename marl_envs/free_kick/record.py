"""What an episode leaves behind for plots and tests: the world state after every step, and the kicks."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1, DEFENDER, KEEPER

# The world state read after every step, as one flat tuple (cheap to build and to slice):
# poses (x, y, heading) of attacker_0, attacker_1, defender, goalkeeper, then the ball (x, y, vx, vy).
State = tuple[float, ...]
POSE_AT = {ATTACKER_0: 0, ATTACKER_1: 3, DEFENDER: 6, KEEPER: 9}
BALL_AT = 12


@dataclass
class KickEvent:
    """A kick's contact moment: who kicked, when, from where, and whether the ball was in the zone."""

    agent: str
    time: float  # seconds since reset
    x: float
    y: float
    heading: float
    hit: bool


@dataclass
class EpisodeRecord:
    """One episode as the env saw it, for plots: the state after every step and every kick.

    ``states[k]`` is the :data:`State` tuple at time ``times[k]`` (time step ``k``; the last entry may
    be earlier than a whole step when the episode ended inside it); ``macros[k]`` the macro action of
    each attacker during step ``k + 1``.
    """

    times: list[float] = field(default_factory=list)
    states: list[State] = field(default_factory=list)
    macros: list[dict[str, str]] = field(default_factory=list)
    kicks: list[KickEvent] = field(default_factory=list)
    outcome: str | None = None

    def pose(self, robot: str) -> np.ndarray:
        """``(n, 3)`` array of ``(x, y, heading)`` of ``robot`` (an attacker, DEFENDER or KEEPER)."""
        i = POSE_AT[robot]
        return np.array([s[i : i + 3] for s in self.states], dtype=np.float64).reshape(-1, 3)

    def ball(self) -> np.ndarray:
        """``(n, 4)`` array of the ball's ``(x, y, vx, vy)``."""
        return np.array([s[BALL_AT : BALL_AT + 4] for s in self.states], dtype=np.float64).reshape(-1, 4)
