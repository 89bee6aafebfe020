"""The shared engine of every marl-envs task.

Nothing in here knows about a particular task: field geometry, the pymunk world, robot motion models,
the latency buffer, input validation and the pygame renderer. Tasks live beside this package and
import from it, never the reverse.
"""

from marl_envs.core.geometry import Field
from marl_envs.core.latency import DelayLine
from marl_envs.core.motion import HolonomicNavigator
from marl_envs.core.world import DiscRobot, confine, make_space, separate_discs

__all__ = ["DelayLine", "DiscRobot", "Field", "HolonomicNavigator", "confine", "make_space", "separate_discs"]
