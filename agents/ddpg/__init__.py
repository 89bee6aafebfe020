"""``ddpg``: deep deterministic policy gradient (torch), as independent learners or a joint-action learner.

The registry's entry point (``learners.<name>.type: ddpg`` in a run config): :class:`Config` and
:func:`build`. Modules: :mod:`~agents.ddpg.networks` (actor and critic), :mod:`~agents.ddpg.replay`
(the replay buffer), :mod:`~agents.ddpg.actions` (the map onto the action Box and exploration),
:mod:`~agents.ddpg.update` (one mini-batch update), :mod:`~agents.ddpg.learner` (the learner). The
algorithm and every parameter are described in ``docs/agents/ddpg.md``.
"""

from agents.ddpg.learner import Config, DDPGLearner, build

__all__ = ["Config", "DDPGLearner", "build"]
