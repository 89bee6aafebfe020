"""Learners for the marl-envs tasks, the one trainer that runs them, evaluations and the ``marl`` CLI.

:func:`load` (:func:`agents.load.load`) gives a trained run's frozen policies for a plain PettingZoo loop.
"""

# The function shadows its module's name on the package (agents.load is the function): import the module
# itself with `import agents.load as loading` or `from agents.load import Policies`.
from agents.load import load

__all__ = ["load"]
