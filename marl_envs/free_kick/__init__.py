"""The 2 versus 2 offensive free-kick task (RoboCup SPL, NAO robots), in 2D."""

from marl_envs.free_kick.env import (
    ATTACKERS,
    OUTCOMES,
    EpisodeRecord,
    FreeKickEnv,
    KickEvent,
    env,
    parallel_env,
    raw_env,
)

__all__ = ["ATTACKERS", "OUTCOMES", "EpisodeRecord", "FreeKickEnv", "KickEvent", "env", "parallel_env", "raw_env"]
