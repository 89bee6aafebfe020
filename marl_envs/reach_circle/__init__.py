"""The attacker/defender circle task of Bowling & Veloso (IJCAI 2003)."""

from marl_envs.reach_circle.env import ReachCircleEnv, action_point, env, parallel_env, raw_env

__all__ = ["ReachCircleEnv", "action_point", "env", "parallel_env", "raw_env"]
