"""``sac``: soft actor-critic (torch) over a bounded ``Box`` action space, IL or JAL like ``ddpg``.

The registry's entry point (``learners.<name>.type: sac`` in a run config): :class:`Config` and
:func:`build`, in :mod:`agents.sac.learner`. It shares the DDPG learner's parts (replay buffer, n-step
windows over semi-Markov transitions, prioritized replay, input features, the map onto the action Box)
and differs where SAC differs: a squashed-Gaussian actor whose samples are the exploration, twin critics
without a target actor, and an entropy bonus whose weight is tuned to a target entropy. The algorithm
and every parameter are described in ``docs/agents/sac.md``.
"""

from typing import Any

__all__ = ["Config", "SACLearner", "build"]


def __getattr__(name: str) -> Any:
    # Lazy, as agents.ddpg: importing the package needs no torch.
    if name in __all__:
        from agents.sac import learner

        return getattr(learner, name)
    raise AttributeError(f"module 'agents.sac' has no attribute {name!r}")
