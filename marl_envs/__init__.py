"""marl-envs: multi-robot reinforcement learning tasks as PettingZoo envs simulated with pymunk.

Importing the package registers every env in PettingZoo's registry (and the Gymnasium views in
Gymnasium's), so ``pettingzoo.make("parallel", "marl_envs/reach_circle-v0")`` works after
``import marl_envs``. Nothing heavy is imported here: each env module loads on first use.
"""

from marl_envs import free_kick_v0, matrix_game_v0, reach_circle_v0
from marl_envs.registration import ENVS, register_all

__version__ = "0.1.0"

register_all()

__all__ = ["ENVS", "__version__", "free_kick_v0", "matrix_game_v0", "reach_circle_v0"]
