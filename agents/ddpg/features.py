"""Input features: what the DDPG networks see, computed from the observation and nothing else.

The default (``observation_features: none``) feeds the observation as the env gives it, as the paper
did. ``free_kick_egocentric`` adds, for the free kick's 18-value observation, the geometry a kick
depends on in each attacker's own frame. The free kick's kick zone is a region *in front of the robot*
(within ``kick_reach`` of its edge and ``kick_cone`` of its heading), so whether a kick can hit is a
rotation of the world coordinates away from a simple box; a 64-48-32 ReLU network has to learn that
rotation from the raw ``(x, y, theta)`` values, and the angle's jump at +-pi on top. The features hand it
the rotated values instead. They are a deterministic function of the same 18 values (no information
the observation lacks, no state the env hides), so the task is the paper's; only the learner's input
layer changes.

``free_kick_egocentric`` keeps the 18 values and appends, for the observing attacker and then its
teammate (pose ``(x, y, theta)``):

- ``cos theta, sin theta`` (2)
- the ball's position and velocity in the robot's frame, forward then left (4)
- the distance from the robot's centre to the ball (1)
- the goal's left post, right post and the defender in the robot's frame (6)

That is 13 per attacker, 44 values in all. The goal posts are the default field's (``HalfField()``).

``free_kick_egocentric_teammate`` is the same with the other attacker's position appended in each
attacker's frame (forward, left; 2 more per attacker, 48 values in all). A pass leaves along the kicker's
heading, so where the receiver stands *relative to that heading* is what the pass depends on, and
``free_kick_egocentric`` leaves that rotation to the network.

``free_kick_no_time`` goes the other way: the first 13 values as the env gives them, without the five
time bits (the clock, 0-20 s). The bits make the state Markov with respect to the 20-s limit, but the
learners do not need them for that: an episode cut off by the limit is *truncated*, and the critics'
targets bootstrap from its last state (partial-episode bootstrapping, as in Pardo, Tavakoli, Levdik
and Kormushev, "Time Limits in Reinforcement Learning", ICML 2018), so the value of a state is that of
the task without a clock. A policy that sees the clock can do something the task does not reward: key a
sequence of macro actions to it. A macro-head JAL policy of the budget schedule walks around the ball at
0 s and kicks at 1 s whatever the walk left it facing, and the same state read with its clock at 0, 2 or
3 s gives another walk instead (``docs/results/ddpg_efficient.md``, round eighteen); where the kicker
stands nearly straight behind the ball, a second walk is the one that lines up the pass. Without the
bits the choice can only come from the geometry.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from marl_envs.core.soccer_field import HalfField

FeatureMap = Callable[[np.ndarray], np.ndarray]

FREE_KICK_OBS_SIZE = 18
_FIELD = HalfField()
_POSTS = np.array([_FIELD.left_post, _FIELD.right_post], dtype=np.float64)


def _in_frame(points: np.ndarray, pose: np.ndarray, translate: bool = True) -> np.ndarray:
    """``points`` (``(..., k, 2)``) in the frame of ``pose`` (``(..., 3)``): forward, left."""
    cos, sin = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    d = points - pose[..., None, :2] if translate else points
    return np.stack([d[..., 0] * cos + d[..., 1] * sin, -d[..., 0] * sin + d[..., 1] * cos], axis=-1)


def free_kick_egocentric(obs: np.ndarray) -> np.ndarray:
    """The 18 values followed by 13 egocentric values for each attacker (module docstring), float32.

    Accepts one observation (18,) or a batch (n, 18).
    """
    return _egocentric(obs, "free_kick_egocentric", with_teammate=False)


def free_kick_egocentric_teammate(obs: np.ndarray) -> np.ndarray:
    """``free_kick_egocentric`` with the other attacker's position in each attacker's frame: 15 values each.

    Per attacker: the 13 of ``free_kick_egocentric``, then the teammate's position (forward, left).
    Accepts one observation (18,) or a batch (n, 18).
    """
    return _egocentric(obs, "free_kick_egocentric_teammate", with_teammate=True)


def _egocentric(obs: np.ndarray, name: str, with_teammate: bool) -> np.ndarray:
    obs = np.asarray(obs, dtype=np.float64)
    if obs.shape[-1] != FREE_KICK_OBS_SIZE:
        raise ValueError(
            f"observation_features {name!r} needs the free kick's {FREE_KICK_OBS_SIZE}-value "
            f"observation, got one of shape {obs.shape}"
        )
    ball, ball_velocity, defender = obs[..., 6:8], obs[..., 8:10], obs[..., 10:12]
    parts = [obs]
    own, mate = obs[..., 0:3], obs[..., 3:6]
    for pose, other in ((own, mate), (mate, own)):
        landmarks = np.concatenate(
            [ball[..., None, :], np.broadcast_to(_POSTS, (*obs.shape[:-1], 2, 2)), defender[..., None, :]], axis=-2
        )
        local = _in_frame(landmarks, pose)
        velocity = _in_frame(ball_velocity[..., None, :], pose, translate=False)
        parts += [
            np.cos(pose[..., 2:3]),
            np.sin(pose[..., 2:3]),
            local[..., 0, :],
            velocity[..., 0, :],
            np.linalg.norm(ball - pose[..., :2], axis=-1, keepdims=True),
            local[..., 1:, :].reshape(*obs.shape[:-1], 6),
        ]
        if with_teammate:
            parts.append(_in_frame(other[..., None, :2], pose)[..., 0, :])
    return np.concatenate(parts, axis=-1).astype(np.float32)


FREE_KICK_TIME_BITS = 5  # the observation's last values: the time step as bits, most significant first


def free_kick_no_time(obs: np.ndarray) -> np.ndarray:
    """The free kick's observation without its five time bits: the first 13 values, float32.

    Accepts one observation (18,) or a batch (n, 18).
    """
    obs = np.asarray(obs)
    if obs.shape[-1] != FREE_KICK_OBS_SIZE:
        raise ValueError(
            f"observation_features 'free_kick_no_time' needs the free kick's {FREE_KICK_OBS_SIZE}-value "
            f"observation, got one of shape {obs.shape}"
        )
    return np.array(obs[..., : FREE_KICK_OBS_SIZE - FREE_KICK_TIME_BITS], dtype=np.float32)


# Names a config may use (a config names a map, it never imports code): the map, the observation size
# it reads and the feature size it gives.
FEATURES: dict[str, tuple[FeatureMap, int, int]] = {
    "free_kick_egocentric": (free_kick_egocentric, FREE_KICK_OBS_SIZE, FREE_KICK_OBS_SIZE + 2 * 13),
    "free_kick_egocentric_teammate": (free_kick_egocentric_teammate, FREE_KICK_OBS_SIZE, FREE_KICK_OBS_SIZE + 2 * 15),
    "free_kick_no_time": (free_kick_no_time, FREE_KICK_OBS_SIZE, FREE_KICK_OBS_SIZE - FREE_KICK_TIME_BITS),
}
