"""The papers' experiments (``marl reproduce NAME``), one module each, and what they share.

:data:`EXPERIMENTS` maps an experiment's name to its module and a one-line summary; ``marl reproduce``
builds one subcommand per entry from the module's ``add_arguments(parser)`` and ``run_from_args(args)``.
Modules: :mod:`~agents.experiments.grawolf` (Bowling and Veloso 2003 on the circle task),
:mod:`~agents.experiments.ddpg` (the free-kick paper's IL and JAL) and
:mod:`~agents.experiments.free_kick_validation` (the free-kick paper's validation protocol: goal rates,
outcome counts, convergence; also ``marl validate``).

Nothing is imported here: ``marl --help`` lists the experiments without importing numpy-heavy modules,
and never torch (an optional extra).
"""

from __future__ import annotations

# Experiment name -> (module with add_arguments(parser) and run_from_args(args), one-line summary).
EXPERIMENTS: dict[str, tuple[str, str]] = {
    "grawolf": (
        "agents.experiments.grawolf",
        "GraWoLF on reach_circle_v0: wolf/slow/fast x 9 seeds, v random and challengers (Bowling & Veloso 2003)",
    ),
    "ddpg": (
        "agents.experiments.ddpg",
        "DDPG IL and JAL on free_kick_v0 over seeds with validation (the free-kick paper), on a config's budget",
    ),
}

__all__ = ["EXPERIMENTS"]
