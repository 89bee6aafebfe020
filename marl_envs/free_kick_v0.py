"""``free_kick_v0``: the 2 versus 2 offensive free kick (see :class:`FreeKickEnv`), and its joint-action
Gymnasium view ``FreeKickJAL-v0`` (see :class:`FreeKickJALEnv`)."""

from marl_envs.free_kick.env import FreeKickEnv, env, parallel_env, raw_env
from marl_envs.free_kick.jal import FreeKickJAL, FreeKickJALEnv
from marl_envs.free_kick.scripted import ScriptedAttackers, scripted_policy

# Keyword arguments `marl rollout --plot` adds when it builds the env: a 10 Hz trace for smooth paths.
PLOT_ENV_KWARGS = {"trace_hz": 10}


def plot_episode(*args, **kwargs):
    """The trajectory plot of one episode (matplotlib, the ``[plot]`` extra): see
    :func:`marl_envs.free_kick.plot.plot_episode`."""
    from marl_envs.free_kick.plot import plot_episode as plot

    return plot(*args, **kwargs)


__all__ = [
    "PLOT_ENV_KWARGS",
    "FreeKickEnv",
    "FreeKickJAL",
    "FreeKickJALEnv",
    "ScriptedAttackers",
    "env",
    "parallel_env",
    "plot_episode",
    "raw_env",
    "scripted_policy",
]
