"""``matrix_game_v0``: a one-shot two-player matrix game, one round per episode (see :class:`MatrixGameEnv`).

Re-exports only: the env is declared in :mod:`marl_envs.registration` and implemented in
:mod:`marl_envs.matrix_game`.
"""

from marl_envs.matrix_game import GAMES, MatrixGameEnv, env, parallel_env, raw_env

__all__ = ["GAMES", "MatrixGameEnv", "env", "parallel_env", "raw_env"]
