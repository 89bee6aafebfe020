"""The free-kick reward terms (eq. 9-19 of the paper), each a small pure function of 2D positions.

Positions are ``(x, y)`` pairs in metres; ``before`` is the time step ``t - 1``, ``after`` the time
step ``t``. Positive terms mean progress: an attacker closer to the ball, a ball closer to a teammate
or to the goal. :func:`step_rewards` assembles them into each attacker's reward of one env step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from marl_envs.free_kick.record import BALL_AT, POSE_AT, State
from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1, ATTACKERS

Point = tuple[float, float]


def distance(p: Point, q: Point) -> float:
    """Eq. 14: the Euclidean distance between two points, metres."""
    return math.hypot(p[0] - q[0], p[1] - q[1])


def goal_distance(ball: Point, left_post: Point, right_post: Point) -> float:
    """Eq. 15, ``d_goal``: how far the ball is from being able to enter the goal, metres.

    Above the left post's line (``y >= y_L``) it is the distance to the left post; below the right
    post's line (``y <= y_R``) the distance to the right post; in between, the distance to the goal
    line ``|x - x_P|``.
    """
    x, y = ball
    if y >= left_post[1]:
        return distance(ball, left_post)
    if y <= right_post[1]:
        return distance(ball, right_post)
    return abs(x - left_post[0])


def approach_ball(ball_after: Point, agent_before: Point, agent_after: Point) -> float:
    """Eq. 10 and 17, ``D_A^B``: how much closer to the (current) ball the agent got this step."""
    return distance(ball_after, agent_before) - distance(ball_after, agent_after)


def ball_to_player(ball_before: Point, ball_after: Point, player_after: Point) -> float:
    """Eq. 11 and 18, ``D_B^T``: how much closer the ball got to a player (at its current position)."""
    return distance(ball_before, player_after) - distance(ball_after, player_after)


def ball_to_goal(ball_before: Point, ball_after: Point, left_post: Point, right_post: Point) -> float:
    """Eq. 12 and 19, ``D_B^G``: how much ``d_goal`` shrank this step."""
    return goal_distance(ball_before, left_post, right_post) - goal_distance(ball_after, left_post, right_post)


def goal_bonus(scored: bool, reward: float = 20.0) -> float:
    """Eq. 13, ``G``: ``reward`` on the step a goal is scored, else 0."""
    return reward if scored else 0.0


def individual_reward(approach: float, pass_term: float, shot_term: float, goal: float) -> float:
    """Eq. 9: ``R_A = D_A^B + max(D_B^T, D_B^G) + G`` (pass and shot terms are 0 when A has no credit)."""
    return approach + max(pass_term, shot_term) + goal


def team_reward(approaches: Sequence[float], passes: Sequence[float], shot_term: float, goal: float) -> float:
    """Eq. 16: ``R = sum_i D_{A_i}^B + max({D_B^{A_i}}_i, D_B^G) + G``."""
    return sum(approaches) + max([*passes, shot_term]) + goal


def zero_terms(reward_mode: str) -> dict[str, float]:
    """The reward terms of ``infos[agent]["reward_terms"]`` before anything happened (at reset)."""
    if reward_mode == "team":
        return {"approach_ball": 0.0, "pass_attacker_0": 0.0, "pass_attacker_1": 0.0, "shoot": 0.0, "goal": 0.0}
    return {"approach_ball": 0.0, "pass": 0.0, "shoot": 0.0, "goal": 0.0}


def step_rewards(
    before: State,
    after: State,
    scored: bool,
    agents: Sequence[str],
    *,
    reward_mode: str,
    credited: Mapping[str, bool],
    left_post: Point,
    right_post: Point,
    goal_reward: float,
) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
    """Each live attacker's reward of one env step from the world ``before`` and ``after`` it.

    ``credited[agent]`` says whether the attacker pushed the ball (the env's ``credit`` rule); it
    gates the pass and shot terms of the individual reward (eq. 9) and is ignored by the team's
    (eq. 16). Returns the rewards and, per attacker, the terms they were summed from.
    """
    b, a = BALL_AT, BALL_AT + 1
    ball_before, ball_after = (before[b], before[a]), (after[b], after[a])
    goal = goal_bonus(scored, goal_reward)
    shot = ball_to_goal(ball_before, ball_after, left_post, right_post)
    position = {
        agent: ((before[i], before[i + 1]), (after[i], after[i + 1]))
        for agent, i in ((ATTACKER_0, POSE_AT[ATTACKER_0]), (ATTACKER_1, POSE_AT[ATTACKER_1]))
    }
    approach = {agent: approach_ball(ball_after, position[agent][0], position[agent][1]) for agent in ATTACKERS}
    passes = {agent: ball_to_player(ball_before, ball_after, position[agent][1]) for agent in ATTACKERS}
    if reward_mode == "team":
        total = team_reward(list(approach.values()), list(passes.values()), shot, goal)
        team_terms = {
            "approach_ball": approach[ATTACKER_0] + approach[ATTACKER_1],
            "pass_attacker_0": passes[ATTACKER_0],
            "pass_attacker_1": passes[ATTACKER_1],
            "shoot": shot,
            "goal": goal,
        }
        return dict.fromkeys(agents, total), {agent: dict(team_terms) for agent in agents}
    out, terms = {}, {}
    for agent in agents:
        mate = ATTACKER_1 if agent == ATTACKER_0 else ATTACKER_0
        pass_term = passes[mate] if credited[agent] else 0.0
        shot_term = shot if credited[agent] else 0.0
        out[agent] = individual_reward(approach[agent], pass_term, shot_term, goal)
        terms[agent] = {"approach_ball": approach[agent], "pass": pass_term, "shoot": shot_term, "goal": goal}
    return out, terms
