"""``reach_circle_v0``: the attacker/defender circle task (see :class:`ReachCircleEnv`).

Re-exports only: the env is declared in :mod:`marl_envs.registration` and implemented in
:mod:`marl_envs.reach_circle`.
"""

from marl_envs.reach_circle.env import ReachCircleEnv, env, parallel_env, raw_env

__all__ = ["ReachCircleEnv", "env", "parallel_env", "raw_env"]
