"""``ddpg``: deep deterministic policy gradient (torch), as independent learners or a joint-action learner.

The registry's entry point (``learners.<name>.type: ddpg`` in a run config): :class:`Config` and
:func:`build`. Modules: :mod:`~agents.ddpg.networks` (actor and critic), :mod:`~agents.ddpg.replay`
(the replay buffer), :mod:`~agents.ddpg.actions` (the map onto the action Box and exploration),
:mod:`~agents.ddpg.update` (one mini-batch update, with TD3's corrections as options),
:mod:`~agents.ddpg.nstep` (n-step returns over semi-Markov transitions), :mod:`~agents.ddpg.prioritized`
(proportional prioritized replay on a sum-tree) and :mod:`~agents.ddpg.learner` (the learner). The
algorithm and every parameter are described in ``docs/agents/ddpg.md``. Task knowledge (a paper's
validation protocol, its reproduction: ``marl reproduce ddpg``) lives in :mod:`agents.experiments`, not
here; results in ``docs/results/ddpg.md``.
"""

from typing import Any

__all__ = ["Config", "DDPGLearner", "build"]


def __getattr__(name: str) -> Any:
    # Lazy, so that importing the package or a torch-free submodule (e.g. for `marl --help`) needs no torch:
    # torch is an optional extra, and the envs, GraWoLF and the CLI work without it.
    if name in __all__:
        from agents.ddpg import learner

        return getattr(learner, name)
    raise AttributeError(f"module 'agents.ddpg' has no attribute {name!r}")
