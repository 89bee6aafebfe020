"""A fixed delay line: what a sensor with ``delay`` frames of latency reports."""

from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

T = TypeVar("T")


class DelayLine(Generic[T]):
    """Remembers the last ``delay + 1`` values pushed and returns the one ``delay`` pushes old.

    Before ``delay`` values have been pushed since :meth:`reset`, the oldest value is the reset value:
    the world was at rest in its reset state before the episode began, so that is what a delayed
    sensor saw.
    """

    def __init__(self, delay: int) -> None:
        if not isinstance(delay, int) or delay < 0:
            raise ValueError(f"delay must be a non-negative number of frames, got {delay!r}")
        self.delay = delay
        self._values: deque[T] = deque(maxlen=delay + 1)
        #: push(value): remember ``value`` (the deque's own append, so a hot loop calls C directly).
        self.push = self._values.append

    def reset(self, value: T) -> None:
        self._values.clear()
        self._values.extend([value] * (self.delay + 1))

    @property
    def delayed(self) -> T:
        """The value pushed ``delay`` pushes ago."""
        return self._values[0]

    @property
    def latest(self) -> T:
        return self._values[-1]
