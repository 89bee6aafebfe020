"""Who plays the free kick and how an episode can end: the names every free-kick module shares."""

from __future__ import annotations

from marl_envs.core.soccer_field import GOAL, OUT

ATTACKER_0, ATTACKER_1 = "attacker_0", "attacker_1"
ATTACKERS = (ATTACKER_0, ATTACKER_1)
DEFENDER, KEEPER = "defender", "goalkeeper"
ROBOTS = (*ATTACKERS, DEFENDER, KEEPER)
WALK, KICK = "walk", "kick"
DEFENDER_TOUCH, KEEPER_TOUCH, TIMEOUT = "defender_touch", "keeper_touch", "timeout"
OUTCOMES = (GOAL, DEFENDER_TOUCH, KEEPER_TOUCH, OUT, TIMEOUT)
STEP_TIME = 1.0  # seconds per env step (one time step of the paper)
TIME_BITS = 5  # the time step is observed as this many bits, so at most 31 steps

__all__ = [
    "ATTACKERS",
    "ATTACKER_0",
    "ATTACKER_1",
    "DEFENDER",
    "DEFENDER_TOUCH",
    "GOAL",
    "KEEPER",
    "KEEPER_TOUCH",
    "KICK",
    "OUT",
    "OUTCOMES",
    "ROBOTS",
    "STEP_TIME",
    "TIMEOUT",
    "TIME_BITS",
    "WALK",
]
