"""A small pygame renderer in world coordinates (metres), for ``rgb_array`` and ``human`` modes.

pygame is imported on first use, so envs that never render never load it. ``rgb_array`` draws on an
off-screen surface and needs no display at all; ``human`` opens a window, and falls back to SDL's dummy
video driver when the machine has no display, so it also runs (invisibly) on a headless server.

Frames explain themselves: the envs draw a header with a legend (:meth:`Renderer.legend`: each agent's
colour and name), the clock and the step (:meth:`Renderer.text_px`), and at the end of an episode its
outcome (:meth:`Renderer.banner`). :func:`title_frame` makes the card ``marl rollout`` shows between
episodes; :func:`write_gif` and :func:`write_video` (MP4, the ``[video]`` extra) write the frames.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from marl_envs.core.geometry import Field

Color = tuple[int, int, int]

HEADER_COLOUR: Color = (20, 24, 28)  # the strip above the field that holds the legend and the clock
TEXT_COLOUR: Color = (245, 245, 245)
VIDEO_EXTRA = "video"  # the optional extra with imageio and imageio-ffmpeg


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
        self._fonts: dict[int, Any] = {}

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
        self._surface.blit(self._font(size_px).render(message, True, color), self.to_pixels(x, y))

    # -- overlays in pixels: legends, clocks, banners --------------------------------------------------
    def fill_px(self, rect: tuple[int, int, int, int], color: Color, alpha: int = 255) -> None:
        """Fill the pixel rectangle ``(left, top, width, height)``; ``alpha`` < 255 lets the frame show through."""
        if alpha >= 255:
            self._pg.draw.rect(self._surface, color, self._pg.Rect(rect))
            return
        patch = self._pg.Surface(rect[2:], self._pg.SRCALPHA)
        patch.fill((*color, alpha))
        self._surface.blit(patch, rect[:2])

    def text_px(
        self, message: str, x: int, y: int, color: Color = TEXT_COLOUR, size_px: int = 16, anchor: str = "topleft"
    ) -> tuple[int, int, int, int]:
        """Text at pixel ``(x, y)``; ``anchor`` says which point of its box that is (``"topleft"``,
        ``"topright"``, ``"center"``, ``"midleft"``, ...). Returns the box ``(left, top, width, height)``."""
        image = self._font(size_px).render(message, True, color)
        box = image.get_rect(**{anchor: (x, y)})
        self._surface.blit(image, box)
        return (box.left, box.top, box.width, box.height)

    def legend(
        self, entries: Sequence[tuple[str, Color]], x: int, y: int, size_px: int = 16, color: Color = TEXT_COLOUR
    ) -> int:
        """One row of ``(name, colour)`` entries from pixel ``(x, y)`` (its left end, vertical middle): a
        disc of each colour followed by the name. Returns the row's right end."""
        radius = max(3, size_px // 3)
        for name, swatch in entries:
            self._pg.draw.circle(self._surface, swatch, (x + radius, y), radius)
            self._pg.draw.circle(self._surface, color, (x + radius, y), radius, 1)
            left, _, width, _ = self.text_px(name, x + 2 * radius + 4, y, color, size_px, anchor="midleft")
            x = left + width + 12
        return x - 12

    def banner(
        self, message: str, detail: str = "", color: Color = TEXT_COLOUR, size_px: int = 34, at: float = 0.5
    ) -> None:
        """A large ``message`` (and a smaller ``detail`` line) on a dark band across the frame, its middle at
        ``at`` of the frame's height from the top: how the episode ended."""
        if not 0.0 <= at <= 1.0:
            raise ValueError(f"at must be a fraction of the frame's height in [0, 1], got {at!r}")
        width, height = self.size
        big = self._font(size_px).render(message, True, color)
        small = self._font(max(12, size_px // 2)).render(detail, True, color) if detail else None
        band = big.get_height() + (small.get_height() + 4 if small else 0) + 16
        top = min(max(0, round(at * height - band / 2)), height - band)
        self.fill_px((0, top, width, band), (0, 0, 0), alpha=170)
        self._surface.blit(big, big.get_rect(midtop=(width // 2, top + 8)))
        if small is not None:
            self._surface.blit(small, small.get_rect(midtop=(width // 2, top + 12 + big.get_height())))

    def _font(self, size_px: int) -> Any:
        if size_px not in self._fonts:
            self._pg.font.init()
            self._fonts[size_px] = self._pg.font.Font(None, size_px)
        return self._fonts[size_px]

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


def title_frame(
    size: tuple[int, int],
    title: str,
    lines: Sequence[str] = (),
    background: Color = HEADER_COLOUR,
    color: Color = TEXT_COLOUR,
) -> np.ndarray:
    """A card of ``size`` (width, height) pixels with ``title`` and a few ``lines`` under it, as an HxWx3
    uint8 array: what ``marl rollout`` shows before each episode, so that episodes are told apart."""
    width, height = (int(v) for v in size)
    if width < 1 or height < 1:
        raise ValueError(f"size must be (width, height) in pixels, both at least 1, got {size!r}")
    pg = _pygame()
    pg.font.init()
    surface = pg.Surface((width, height))
    surface.fill(background)
    big, small = pg.font.Font(None, max(16, height // 9)), pg.font.Font(None, max(12, height // 18))
    rows = [big.render(title, True, color)] + [small.render(line, True, color) for line in lines]
    total = sum(row.get_height() for row in rows) + 6 * (len(rows) - 1) + (8 if lines else 0)
    top = (height - total) // 2
    for index, row in enumerate(rows):
        surface.blit(row, row.get_rect(midtop=(width // 2, top)))
        top += row.get_height() + 6 + (8 if index == 0 else 0)
    return np.ascontiguousarray(pg.surfarray.array3d(surface).transpose(1, 0, 2))


def write_video(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: float) -> None:
    """Write HxWx3 uint8 frames as an H.264 MP4 (imageio with its ffmpeg plugin: the ``[video]`` extra).

    Frames of odd width or height are padded by one black row or column (H.264 needs even sizes).
    """
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401  (imageio finds ffmpeg through it)
    except ImportError as err:
        raise ImportError(
            f"writing MP4 needs imageio and imageio-ffmpeg, the [{VIDEO_EXTRA}] extra: in a clone, "
            f"pip install -e '.[{VIDEO_EXTRA}]' (or pip install 'imageio>=2.30' 'imageio-ffmpeg>=0.5')"
        ) from err
    if not frames:
        raise ValueError(f"no frames to write to {os.fspath(path)!r}")
    if not fps > 0:
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    with imageio.get_writer(
        os.fspath(path), format="FFMPEG", mode="I", fps=float(fps), codec="libx264", macro_block_size=1
    ) as writer:
        for frame in frames:
            frame = np.asarray(frame, dtype=np.uint8)
            pad = ((0, frame.shape[0] % 2), (0, frame.shape[1] % 2), (0, 0))
            writer.append_data(np.pad(frame, pad) if any(p[1] for p in pad[:2]) else frame)
