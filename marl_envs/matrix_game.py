"""A repeated two-player matrix game as a PettingZoo ``ParallelEnv``: a small test bed for learners.

Each episode is one round: both players pick a row / column at once and receive their payoffs, and the
episode terminates. The observation is always ``0`` (``Discrete(1)``): a single-state game, where WoLF's
effect (converging to a mixed equilibrium where fixed-rate gradient play circles around it) shows within a
few thousand rounds. It is registered as ``matrix_game`` (``marl_envs/matrix_game-v0``): use it from a run
config as ``env: {id: matrix_game, kwargs: {game: matching_pennies}}``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from marl_envs.core import validation


def zero_sum(row_payoffs: Any) -> np.ndarray:
    """(rows, columns, 2) payoffs of a zero-sum game from the row player's payoffs."""
    row = np.asarray(row_payoffs, dtype=np.float64)
    return np.stack([row, -row], axis=-1)


# payoff[i, j] = (row player's reward, column player's reward).
GAMES: dict[str, np.ndarray] = {
    "matching_pennies": zero_sum([[1, -1], [-1, 1]]),  # the row player wins on a match
    "rock_paper_scissors": zero_sum([[0, -1, 1], [1, 0, -1], [-1, 1, 0]]),
}


class MatrixGameEnv(ParallelEnv):
    """## Description

    A one-shot two-player matrix game, repeated once per episode. ``payoffs[i, j]`` holds the rewards of
    (row player, column player) when the row player picks ``i`` and the column player ``j``.

    ## Action Space

    ``Discrete(rows)`` for ``row``, ``Discrete(columns)`` for ``column``.

    ## Observation Space

    ``Discrete(1)``: always 0 (one state).

    ## Rewards

    The payoff pair of the chosen cell.

    ## Starting State

    The only state.

    ## Episode End

    * Termination: after the one round.

    ## Arguments

    | Argument  | Default            | Meaning                                                    |
    |-----------|--------------------|------------------------------------------------------------|
    | `game`    | "matching_pennies" | a name in ``GAMES``                                        |
    | `payoffs` | None               | an array (rows, columns, 2) instead of a named game        |

    ## Version History

    * v0: initial release.
    """

    metadata = {"name": "matrix_game_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, game: str = "matching_pennies", payoffs: Any = None, render_mode: str | None = None):
        if payoffs is None:
            validation.check_choice("game", game, GAMES)
            payoffs = GAMES[game]
        table = np.asarray(payoffs, dtype=np.float64)
        if table.ndim != 3 or table.shape[2] != 2 or min(table.shape[:2]) < 1:
            raise ValueError(f"payoffs must have shape (rows, columns, 2), got {table.shape}")
        self.payoffs = table
        self.possible_agents = ["row", "column"]
        self.agents: list[str] = []
        self._action_spaces = {"row": spaces.Discrete(table.shape[0]), "column": spaces.Discrete(table.shape[1])}
        self._observation_space = spaces.Discrete(1)
        self.render_mode = render_mode

    def observation_space(self, agent: str) -> spaces.Discrete:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        self.agents = self.possible_agents[:]
        return dict.fromkeys(self.agents, 0), {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        validation.check_step_agents(self.metadata["name"], self.agents, actions)
        i = validation.discrete_action("row", actions["row"], self.payoffs.shape[0])
        j = validation.discrete_action("column", actions["column"], self.payoffs.shape[1])
        row_reward, column_reward = self.payoffs[i, j]
        agents, self.agents = self.agents, []
        rewards = {"row": float(row_reward), "column": float(column_reward)}
        return (
            dict.fromkeys(agents, 0),
            rewards,
            dict.fromkeys(agents, True),
            dict.fromkeys(agents, False),
            {agent: {} for agent in agents},
        )


def parallel_env(**kwargs: Any) -> MatrixGameEnv:
    """The PettingZoo ``ParallelEnv`` (see :class:`MatrixGameEnv` for the keyword arguments)."""
    return MatrixGameEnv(**kwargs)


raw_env = parallel_env


def env(**kwargs: Any) -> AECEnv:
    """The AEC form of the env, through PettingZoo's parallel-to-AEC conversion."""
    return parallel_to_aec(parallel_env(**kwargs))
