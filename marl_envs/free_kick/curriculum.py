"""Receiver starts: a training curriculum that changes the free kick's start distribution.

This is a change of the paper's problem, and only for training: a run config that names it
(``train.curriculum``, see ``docs/training.md``) resets some training episodes to one of these starts
instead of the free-kick spot; validation and evaluation always start from the paper's layout.

A receiver start is where the paper's task would be after a pass: the ball in the second attacker's
half of the field, at rest or rolling toward it, attacker_1 near it with any heading, and everyone
else where the free kick puts them (attacker_0 beside the free-kick spot, the defender 0.75 m from the
spot and waiting for the first touch, the goalkeeper in the middle of its line). The goal needs a chain
of a pass, a reception and a shot, and the shot is the link random exploration does not find (a receiver
kicking at random never hit the ball in 5 000 random episodes): these starts put the learner in front of
that link directly, with the same rewards, scripted opponents and observations. Nothing here comes from
the scripted team; the draws are uniform over the stated ranges.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1

# Where the ball is placed: the part of the field a pass from the free-kick spot (1, 2) toward the
# second attacker's start (x in [1, 2], y = -2.5) ends up in, and on toward the goal.
BALL_X = (1.0, 3.5)
BALL_Y = (-2.5, -0.5)
RECEIVER_DISTANCE = (0.25, 1.0)  # attacker_1's centre from the ball, m (the ball's edge is 0.05 m further in)
ROLLING_SHARE = 0.5  # share of the starts with the ball rolling toward attacker_1
ROLL_ANGLE = 0.3  # the rolling ball heads within +-this of attacker_1's centre, rad
ROLL_DISTANCE = (1.0, 3.0)  # how far up its line the rolling ball starts from attacker_1, m


def receiver_start(rng: np.random.Generator, env: Any) -> dict[str, Any]:
    """A ``reset(options={"scenario": ...})`` placement of the ball and attacker_1 (module docstring).

    ``env`` is the free-kick env (its ball friction, robot radius and field); every draw comes from
    ``rng``. Draws that would put attacker_1 off the field retry, so the result is always a valid
    scenario.
    """
    env = getattr(env, "unwrapped", env)
    margin = env.robot_radius
    while True:
        rolling = bool(rng.random() < ROLLING_SHARE)
        rest = np.array([rng.uniform(*BALL_X), rng.uniform(*BALL_Y)])
        bearing = rng.uniform(-math.pi, math.pi)
        distance = rng.uniform(*RECEIVER_DISTANCE)
        receiver = rest + distance * np.array([math.cos(bearing), math.sin(bearing)])
        heading = float(rng.uniform(-math.pi, math.pi))
        scenario: dict[str, Any] = {ATTACKER_1: (float(receiver[0]), float(receiver[1]), heading)}
        if rolling:
            # Start the ball further up a line toward attacker_1, fast enough to stop near it.
            angle = bearing + math.pi + rng.uniform(-ROLL_ANGLE, ROLL_ANGLE)  # from the receiver out
            run = rng.uniform(*ROLL_DISTANCE)
            ball = receiver + run * np.array([math.cos(angle), math.sin(angle)])
            speed = min(math.sqrt(2.0 * env.ball_friction * max(run - distance, 0.1)), env.kick_speed)
            to_receiver = (receiver - ball) / np.linalg.norm(receiver - ball)
            velocity = speed * to_receiver
            scenario["ball"] = (float(ball[0]), float(ball[1]))
            scenario["ball_velocity"] = (float(velocity[0]), float(velocity[1]))
        else:
            ball = rest
            scenario["ball"] = (float(ball[0]), float(ball[1]))
        area = env.field.area
        inside = area.shrunk(margin).contains(*receiver) and area.shrunk(env.ball_radius + 0.05).contains(*ball)
        # On attacker_1's side, away from the defender's spot, and clear of the goalkeeper's line.
        keeper_clear = receiver[0] < env.field.length - 4 * env.robot_radius and ball[0] < BALL_X[1] + 0.3
        if inside and keeper_clear and ball[1] < 0.5:
            return scenario


# The kicker angles the learners fail from (below 12 degrees attacker_0 stands nearly straight behind the
# ball, and the pass to attacker_1 needs two walks around it before the kick).
SMALL_KICKER_ANGLE = math.radians(12.0)


def small_kicker_angle_start(rng: np.random.Generator, env: Any) -> dict[str, Any]:
    """A ``reset(options={"scenario": ...})`` placement of attacker_0 at a small kicker angle.

    The paper's start with the kicker's angle ``b`` drawn uniformly from the lowest 12 degrees of the
    env's ``kicker_angle_range`` instead of all of it: attacker_0 ``kicker_distance`` from the ball at
    ``ball + d (-cos b, sin b)``, facing it. Everything else (attacker_1's x, the defender, the
    goalkeeper) is the env's own draw, so this only re-weights the paper's starts toward the ones where
    the pass needs the longest chain; no start outside the paper's range is ever made.
    """
    layout = getattr(env, "unwrapped", env)._layout  # the env's own start rules (its arguments)
    low, high = layout.kicker_angle_range
    beta = float(rng.uniform(low, min(high, low + SMALL_KICKER_ANGLE)))
    return {ATTACKER_0: layout.kicker_pose(beta)}
