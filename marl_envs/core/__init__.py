"""The shared engine of every marl-envs task.

Nothing in here knows about a particular task: field geometry (a plain rectangle, or a soccer half-field
with its goal), the pymunk world, robot motion models (holonomic navigation, walking robots with a
heading), a rolling ball, the latency buffer, input validation and the pygame renderer. Tasks live beside
this package and import from it, never the reverse.
"""

from marl_envs.core.ball import RollingBall
from marl_envs.core.geometry import Field
from marl_envs.core.latency import DelayLine
from marl_envs.core.motion import HolonomicNavigator
from marl_envs.core.soccer_field import HalfField
from marl_envs.core.walker import WalkingRobot, clamp_position, push_apart, push_out_of_disc, walk_velocity_toward
from marl_envs.core.world import DiscRobot, make_space

__all__ = [
    "DelayLine",
    "DiscRobot",
    "Field",
    "HalfField",
    "HolonomicNavigator",
    "RollingBall",
    "WalkingRobot",
    "clamp_position",
    "make_space",
    "push_apart",
    "push_out_of_disc",
    "walk_velocity_toward",
]
