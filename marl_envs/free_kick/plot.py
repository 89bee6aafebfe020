"""Trajectory plot of one free-kick episode, in the style of the paper's figures 3b and 4b.

The paths of the four robots and the ball over the half-field; at every time step (1 s) a chevron
on each moving path, pointing where it goes; a triangle where each kick's foot met the ball (filled)
or missed it (hollow), pointing along the kicker's heading; a circle wherever the ball was at rest
at a time step. matplotlib is the optional ``[plot]`` extra, so it is imported only here.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from marl_envs.core.soccer_field import HalfField
from marl_envs.free_kick.env import FreeKickEnv
from marl_envs.free_kick.record import EpisodeRecord
from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1, DEFENDER, KEEPER

STYLE = {
    ATTACKER_0: ("#d7301f", "attacker_0"),
    ATTACKER_1: ("#f08c28", "attacker_1"),
    DEFENDER: ("#2c62d6", "defender"),
    KEEPER: ("#3fa9d9", "goalkeeper"),
    "ball": ("#222222", "ball"),
}


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - depends on the installed extras
        raise ImportError(
            "the free-kick trajectory plot needs matplotlib, the [plot] extra: pip install -e '.[plot]' in a clone"
        ) from err
    return plt


def plot_episode(
    episode: EpisodeRecord | FreeKickEnv,
    path: str | os.PathLike[str] | None = None,
    *,
    field: HalfField | None = None,
    trace: list[tuple[float, tuple[float, ...]]] | None = None,
    title: str | None = None,
    ax: Any = None,
) -> Any:
    """Draw one episode; returns the matplotlib figure (and saves it to ``path`` if given).

    Args:
        episode: an :class:`EpisodeRecord`, or the env whose current (or last) episode to draw.
        path: where to save the picture (format from the suffix, e.g. ``.png``).
        field: the field geometry (taken from the env when ``episode`` is one; SPL by default).
        trace: finer ``(time, state)`` samples for smoother paths (the env's ``trace`` with
            ``trace_hz`` set); the markers always use the per-step states.
        title: the title (default: the outcome and the episode's length).
        ax: draw into this matplotlib axes instead of a new figure.
    """
    if isinstance(episode, FreeKickEnv):
        field = field or episode.field
        if trace is None and episode.trace:
            trace = episode.trace
        episode = episode.episode_record()
    if not isinstance(episode, EpisodeRecord):
        raise TypeError(f"plot_episode takes an EpisodeRecord or a FreeKickEnv, got {type(episode).__name__}")
    if not episode.states:
        raise ValueError("plot_episode: the episode has no states (call reset() and step() first)")
    field = field or HalfField()
    plt = _pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.markers import MarkerStyle
    from matplotlib.path import Path
    from matplotlib.transforms import Affine2D

    if ax is None:
        fig, ax = plt.subplots(figsize=(5.2, 6.2), dpi=110)
    else:
        fig = ax.figure
    _draw_field(ax, field)
    chevron = Path([(-0.6, 0.7), (0.5, 0.0), (-0.6, -0.7)], [Path.MOVETO, Path.LINETO, Path.LINETO])
    # A slim triangle pointing along +x (the kicker's heading once rotated).
    wedge = Path([(1.0, 0.0), (-0.7, 0.55), (-0.7, -0.55), (1.0, 0.0)], closed=True)

    def rotated(marker: Any, angle: float) -> MarkerStyle:
        return MarkerStyle(marker, transform=Affine2D().rotate(angle))

    samples = {name: episode.pose(name)[:, :2] for name in (ATTACKER_0, ATTACKER_1, DEFENDER, KEEPER)}
    samples["ball"] = episode.ball()[:, :2]
    fine = None
    if trace:
        states = np.array([state for _, state in trace], dtype=np.float64)
        fine = {ATTACKER_0: states[:, 0:2], ATTACKER_1: states[:, 3:5], DEFENDER: states[:, 6:8]}
        fine[KEEPER] = states[:, 9:11]
        fine["ball"] = states[:, 12:14]
    for name, points in samples.items():
        colour, _ = STYLE[name]
        line = fine[name] if fine is not None else points
        ax.plot(line[:, 0], line[:, 1], color=colour, lw=1.6 if name == "ball" else 2.0, alpha=0.85, zorder=2)
        for k in range(1, len(points)):
            dx, dy = points[k] - points[k - 1]
            if math.hypot(dx, dy) > 1e-3:
                ax.scatter(
                    *points[k],
                    marker=rotated(chevron, math.atan2(dy, dx)),
                    s=70,
                    facecolors="none",
                    edgecolors=colour,
                    linewidths=1.6,
                    zorder=4,
                )
    ball = episode.ball()
    at_rest = np.hypot(ball[:, 2], ball[:, 3]) == 0.0
    rest_points = np.unique(np.round(ball[at_rest, :2], 3), axis=0)
    ax.scatter(rest_points[:, 0], rest_points[:, 1], marker="o", s=60, facecolors="white", edgecolors="black", zorder=5)
    for kick in episode.kicks:
        colour, _ = STYLE[kick.agent]
        ax.scatter(
            kick.x,
            kick.y,
            marker=rotated(wedge, kick.heading),
            s=150,
            facecolors=colour if kick.hit else "white",
            edgecolors="black",
            linewidths=1.0,
            zorder=6,
        )
        ax.annotate(f"{kick.time:.0f} s", (kick.x, kick.y), xytext=(6, -12), textcoords="offset points", fontsize=7)
    handles = [Line2D([], [], color=STYLE[name][0], lw=2, label=STYLE[name][1]) for name in STYLE]
    handles.append(Line2D([], [], ls="", marker=chevron, mfc="none", mec="grey", ms=8, label="direction, every 1 s"))
    handles.append(Line2D([], [], ls="", marker=wedge, mfc="grey", mec="black", ms=9, label="kick (hollow: missed)"))
    handles.append(Line2D([], [], ls="", marker="o", mfc="white", mec="black", ms=7, label="ball at rest"))
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.9)
    if title is None:
        length = episode.times[-1] if episode.times else 0.0
        title = f"free kick: {episode.outcome or 'running'} after {length:.1f} s"
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig


def _draw_field(ax: Any, field: HalfField) -> None:
    import matplotlib.patches as patches

    half = field.width / 2
    ax.set_facecolor("#e8f2e8")
    ax.add_patch(patches.Rectangle((0.0, -half), field.length, field.width, fill=False, lw=1.5, ec="#555555"))
    goal = field.goal_box
    ax.add_patch(
        patches.Rectangle((goal.x_min, goal.y_min), goal.width, goal.height, fill=False, lw=1.2, ec="#777777", ls="--")
    )
    ax.add_patch(patches.Arc((0.0, 0.0), 1.5, 1.5, theta1=-90, theta2=90, lw=1.2, ec="#555555"))
    for px, py in (field.left_post, field.right_post):
        ax.add_patch(patches.Circle((px, py), field.post_radius, color="#333333"))
    ax.set_xlim(-0.2, field.length + field.goal_depth + 0.1)
    ax.set_ylim(-half - 0.2, half + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
