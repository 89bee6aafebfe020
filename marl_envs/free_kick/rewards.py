"""The free-kick reward terms (eq. 9-19 of the paper), each a small pure function of 2D positions.

Positions are ``(x, y)`` pairs in metres; ``before`` is the time step ``t - 1``, ``after`` the time
step ``t``. Positive terms mean progress: an attacker closer to the ball, a ball closer to a teammate
or to the goal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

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
