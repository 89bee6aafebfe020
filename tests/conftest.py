"""Shared test setup: headless rendering everywhere."""

import os

# SDL's dummy video driver lets "human" rendering run without a display (CI has none).
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

# MARL_DOCS_QUICK cuts the marl commands' budgets (agents/commands/__init__.py); the tests check the real
# budgets whatever the developer's shell has set. tests/test_docs_snippets.py sets it for the snippets.
os.environ.pop("MARL_DOCS_QUICK", None)
