"""``free_kick_v0``: the 2 versus 2 offensive free kick (see :class:`FreeKickEnv`), its joint-action
Gymnasium view ``FreeKickJAL-v0`` (see :class:`FreeKickJALEnv`), the scripted attacking team and the
trajectory plot.

Re-exports only: the env is declared in :mod:`marl_envs.registration` and implemented in
:mod:`marl_envs.free_kick`.
"""

from marl_envs.free_kick.env import FreeKickEnv, env, parallel_env, raw_env
from marl_envs.free_kick.jal import FreeKickJALEnv
from marl_envs.free_kick.plot import plot_episode
from marl_envs.free_kick.scripted import ScriptedAttackers, scripted_policy

__all__ = [
    "FreeKickEnv",
    "FreeKickJALEnv",
    "ScriptedAttackers",
    "env",
    "parallel_env",
    "plot_episode",
    "raw_env",
    "scripted_policy",
]
