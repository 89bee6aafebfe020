"""The training progress display: episodes done, episodes per second, time left and each task's key metric.

A bar on a terminal, one line per ``train.progress_interval`` seconds otherwise (``train.progress``:
``auto``, ``bar``, ``lines`` or ``off``). The metric is the first agent's discounted return over the
last 100 episodes and at the latest evaluation; for the free kick, each learner's return and the
latest validation goal rate.
"""

from __future__ import annotations

import math
import time as walltime
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TextIO

import numpy as np

RECENT_ROWS = 5  # metrics rows the progress display looks back over for the latest evaluation
RECENT_EPISODES = 100  # training episodes whose mean return the progress display shows


class RecentMetrics:
    """The display's window on a run's metrics rows: bounded, so memory stays flat in the run's length.

    ``learner_agents`` maps each learner to the agents it controls (its return is their mean);
    ``scores_goals`` selects the free kick's text (:meth:`text`).
    """

    def __init__(self, first_agent: str, learner_agents: Mapping[str, Sequence[str]], scores_goals: bool) -> None:
        self.first_agent = first_agent
        self.learner_agents = {name: tuple(agents) for name, agents in learner_agents.items()}
        self.scores_goals = scores_goals
        self.headline: deque[float] = deque(maxlen=RECENT_EPISODES)  # first discounted return per episode
        self.by_learner: dict[str, deque[float]] = {name: deque(maxlen=RECENT_EPISODES) for name in learner_agents}
        self.tail: deque[dict[str, Any]] = deque(maxlen=RECENT_ROWS)

    def clear(self) -> None:
        self.headline.clear()
        for recent in self.by_learner.values():
            recent.clear()
        self.tail.clear()

    def add(self, row: dict[str, Any]) -> None:
        """One metrics row (an episode or an evaluation)."""
        self.tail.append(row)
        if row["kind"] != "episode":
            return
        self.headline.append(_headline(row))
        for name, agents in self.learner_agents.items():
            values = [row[f"discounted/{a}"] for a in agents if f"discounted/{a}" in row]
            if values:
                self.by_learner[name].append(float(np.mean(values)))

    def text(self) -> str:
        """The metric part of a progress line ("" before the first episode)."""
        if not self.headline:
            return ""
        if self.scores_goals:
            return self._goal_text()
        agent = self.first_agent
        text = f"{agent} discounted {np.mean(self.headline):.3f} (last {len(self.headline)})"
        evals = [row for row in self.tail if row["kind"] == "eval"]
        if evals:
            text += f", eval {evals[-1].get(f'discounted/{agent}/mean', float('nan')):.3f}"
        return text

    def _goal_text(self) -> str:
        """The free kick: each learner's team return (one entry per learner, not per agent) and the latest
        validation goal rate (``outcome/goal`` out of ``episodes`` of the newest evaluation row)."""
        entries = []
        for name, recent in self.by_learner.items():
            if recent:
                entries.append(f"{name} discounted {np.mean(recent):.3f}")
        text = ", ".join(entries) + f" (last {len(self.headline)})"
        evals = [row for row in self.tail if row["kind"] == "eval"]
        if evals:
            row = evals[-1]
            rate = row.get("outcome/goal", 0) / max(row.get("episodes", 0), 1)
            text += f", validation goal rate {rate:.2f}"
        return text


def _headline(row: Mapping[str, Any]) -> float:
    for key, value in row.items():
        if key.startswith("discounted/"):
            return float(value)
    return float("nan")


def progress_mode(setting: Any, stream: TextIO) -> str:
    """``train.progress`` as a display mode: ``bar`` on a terminal and ``lines`` elsewhere for True/auto."""
    if setting is True:
        return "bar" if _isatty(stream) else "lines"
    if setting is False:
        return "off"
    if setting == "auto":
        return "bar" if _isatty(stream) else "lines"
    return str(setting)


def _isatty(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class Progress:
    """Episodes done, episodes per second and the current metric: a bar on a terminal, lines otherwise."""

    def __init__(self, total: int, mode: str, interval: float, stream: TextIO, start: int) -> None:
        self.total, self.mode, self.interval, self.stream = total, mode, interval, stream
        self.start_episode = start
        self.started = self.last_print = walltime.perf_counter()
        self.shown = False

    def update(self, episode: int, text: Callable[[], str]) -> None:
        """Show progress after ``episode`` if it is time to; ``text()`` (the current metric) only then."""
        if self.mode == "off":
            return
        now = walltime.perf_counter()
        done = episode == self.total
        if self.mode == "bar" and (now - self.last_print > 0.2 or done):
            frac = episode / self.total if self.total else 1.0
            bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
            print(f"\r[{bar}] {self._line(episode, now, text())}", end="", file=self.stream, flush=True)
            self.last_print, self.shown = now, True
        elif self.mode == "lines" and (now - self.last_print >= self.interval or done):
            print(self._line(episode, now, text()), file=self.stream, flush=True)
            self.last_print = now

    def _line(self, episode: int, now: float, text: str) -> str:
        rate = (episode - self.start_episode) / max(now - self.started, 1e-9)
        left = (self.total - episode) / rate if rate > 0 else math.inf
        eta = f"{left:.0f} s left" if math.isfinite(left) else ""
        return f"episode {episode}/{self.total}  {rate:.1f} ep/s  {eta}  {text}"

    def message(self, text: str) -> None:
        """A line of its own (after the bar, if one is shown)."""
        if self.shown:
            print(file=self.stream)
            self.shown = False
        print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.shown:
            print(file=self.stream, flush=True)
