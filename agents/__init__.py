"""Learners for the marl-envs tasks, the one trainer that runs them, evaluations and the ``marl`` CLI."""
