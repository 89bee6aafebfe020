"""Shared test setup: headless rendering everywhere."""

import os

# SDL's dummy video driver lets "human" rendering run without a display (CI has none).
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
