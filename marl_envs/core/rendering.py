"""A small pygame renderer in world coordinates (metres), for ``rgb_array`` and ``human`` modes.

pygame is imported on first use, so envs that never render never load it. ``rgb_array`` draws on an
off-screen surface and needs no display at all; ``human`` opens a window, and falls back to SDL's dummy
video driver when the machine has no display, so it also runs (invisibly) on a headless server.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from marl_envs.core.geometry import Field

Color = tuple[int, int, int]


def _pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


class Renderer:
    """Draws shapes given in metres onto a pixel canvas whose y axis points up.

    Args:
        view: the world rectangle to show, metres.
        render_mode: ``"rgb_array"`` (:meth:`finish` returns an HxWx3 uint8 array) or ``"human"``
            (:meth:`finish` shows the frame in a window at ``fps`` frames per second).
        pixels_per_metre: scale of the picture.
        fps: frame rate of the human window.
        caption: the window title.
    """

    def __init__(
        self,
        view: Field,
        render_mode: str,
        pixels_per_metre: float = 120.0,
        fps: float = 30.0,
        caption: str = "marl-envs",
    ) -> None:
        if render_mode not in ("rgb_array", "human"):
            raise ValueError(f"render_mode must be 'rgb_array' or 'human', got {render_mode!r}")
        self.view = view
        self.render_mode = render_mode
        self.scale = pixels_per_metre
        self.fps = fps
        self.caption = caption
        self.size = (round(view.width * pixels_per_metre), round(view.height * pixels_per_metre))
        self._pg = _pygame()
        self._surface = self._pg.Surface(self.size)
        self._window = None
        self._clock = None
        self._font = None

    def to_pixels(self, x: float, y: float) -> tuple[int, int]:
        return (
            round((x - self.view.x_min) * self.scale),
            round((self.view.y_max - y) * self.scale),
        )

    def clear(self, color: Color) -> None:
        self._surface.fill(color)

    def rect(self, area: Field, color: Color, width_m: float = 0.0) -> None:
        left, top = self.to_pixels(area.x_min, area.y_max)
        rect = self._pg.Rect(left, top, round(area.width * self.scale), round(area.height * self.scale))
        self._pg.draw.rect(self._surface, color, rect, self._px_width(width_m) if width_m else 0)

    def disc(self, x: float, y: float, radius: float, color: Color, width_m: float = 0.0) -> None:
        r = max(1, round(radius * self.scale))
        self._pg.draw.circle(self._surface, color, self.to_pixels(x, y), r, self._px_width(width_m) if width_m else 0)

    def line(self, start: Sequence[float], end: Sequence[float], color: Color, width_m: float = 0.01) -> None:
        self._pg.draw.line(self._surface, color, self.to_pixels(*start), self.to_pixels(*end), self._px_width(width_m))

    def polyline(self, points: Iterable[Sequence[float]], color: Color, width_m: float = 0.01) -> None:
        pixels = [self.to_pixels(*p) for p in points]
        if len(pixels) >= 2:
            self._pg.draw.lines(self._surface, color, False, pixels, self._px_width(width_m))

    def polygon(self, points: Iterable[Sequence[float]], color: Color) -> None:
        self._pg.draw.polygon(self._surface, color, [self.to_pixels(*p) for p in points])

    def arrow(self, start: Sequence[float], vector: Sequence[float], color: Color, width_m: float = 0.015) -> None:
        """A line from ``start`` along ``vector`` (metres) with a small head at its end."""
        sx, sy = start
        vx, vy = vector
        length = float(np.hypot(vx, vy))
        if length < 1e-6:
            return
        ex, ey = sx + vx, sy + vy
        self.line((sx, sy), (ex, ey), color, width_m)
        ux, uy = vx / length, vy / length
        head = min(0.06, 0.5 * length)
        left = (ex - head * (ux - 0.5 * uy), ey - head * (uy + 0.5 * ux))
        right = (ex - head * (ux + 0.5 * uy), ey - head * (uy - 0.5 * ux))
        self.polygon([(ex, ey), left, right], color)

    def text(self, message: str, x: float, y: float, color: Color, size_px: int = 16) -> None:
        """Text whose top-left corner is at world point ``(x, y)``."""
        if self._font is None:
            self._pg.font.init()
            self._font = self._pg.font.Font(None, size_px)
        self._surface.blit(self._font.render(message, True, color), self.to_pixels(x, y))

    def finish(self) -> np.ndarray | None:
        """End the frame: return it (``rgb_array``) or show it (``human``)."""
        if self.render_mode == "rgb_array":
            # surfarray is indexed [x, y]; images are [row, column].
            return np.ascontiguousarray(self._pg.surfarray.array3d(self._surface).transpose(1, 0, 2))
        if self._window is None:
            if "DISPLAY" not in os.environ and "WAYLAND_DISPLAY" not in os.environ:
                os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
            self._pg.display.init()
            self._pg.display.set_caption(self.caption)
            self._window = self._pg.display.set_mode(self.size)
            self._clock = self._pg.time.Clock()
        self._pg.event.pump()
        self._window.blit(self._surface, (0, 0))
        self._pg.display.flip()
        self._clock.tick(self.fps)
        return None

    def close(self) -> None:
        if self._window is not None:
            self._pg.display.quit()
            self._window = None

    def _px_width(self, width_m: float) -> int:
        return max(1, round(width_m * self.scale))


def write_gif(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: float) -> None:
    """Write HxWx3 uint8 frames as a looping GIF (Pillow)."""
    from PIL import Image

    if not frames:
        raise ValueError(f"no frames to write to {os.fspath(path)!r}")
    images = [Image.fromarray(np.asarray(frame, dtype=np.uint8)) for frame in frames]
    duration_ms = max(20, round(1000.0 / fps))
    images[0].save(path, save_all=True, append_images=images[1:], duration=duration_ms, loop=0)
