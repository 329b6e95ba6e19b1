"""A run's iterations per second, from its warm-up on.

A run's first iteration pays for its kernels' compilation (numba, a first call's caches) and,
resumed, for the replay of its log: counted in, they make the rate of a short run a fraction of
its true one and its ETA many times too long. The rate is therefore measured
from a mark the runner sets after its first executed iteration: iterations since the mark over
the seconds since it. Before the mark there is no rate (0.0, which the ETA reads as unknown).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class RateClock:
    """``mark(done)`` once warm; ``rate(done)`` then, iterations per second since the mark."""

    clock: Callable[[], float] = time.perf_counter
    _mark: tuple[int, float] | None = field(default=None, init=False)

    @property
    def marked(self) -> bool:
        return self._mark is not None

    def mark(self, done: int) -> None:
        """The run is warm after ``done`` iterations: measure from here."""
        self._mark = (done, self.clock())

    def rate(self, done: int) -> float:
        if self._mark is None:
            return 0.0
        base, since = self._mark
        elapsed = self.clock() - since
        return (done - base) / elapsed if elapsed > 0 and done > base else 0.0


def eta_seconds(done: int, total: int, rate: float) -> float | None:
    """Seconds left at ``rate``; None when unknown (no rate yet) or nothing is left."""
    left = total - done
    return left / rate if rate > 0 and left > 0 else None


def format_seconds(seconds: float) -> str:
    """``42s``, ``13m 24s``, ``2h 05m``: what a person reads at a glance."""
    s = round(seconds)
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m {s % 60:02d}s"
    return f"{s // 3600}h {s % 3600 // 60:02d}m"
