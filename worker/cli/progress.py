"""A one-line progress bar for the terminal (no dependency: a carriage return and a line)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from worker.rate_clock import eta_seconds, format_seconds
from worker.runner import Progress


class ProgressBar:
    """Redraws at most every ``interval`` seconds; a non-terminal gets a line per update."""

    def __init__(self, label: str, stream: TextIO | None = None, interval: float = 0.2) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self._last = 0.0
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def __call__(self, p: Progress) -> None:
        now = time.monotonic()
        final = p.iteration >= p.iterations
        if not final and now - self._last < self.interval:
            return
        self._last = now
        line = self.render(p)
        self.stream.write(f"\r{line}" if self._tty else f"{line}\n")
        self.stream.flush()

    def render(self, p: Progress, width: int = 30) -> str:
        frac = p.iteration / p.iterations if p.iterations else 1.0
        filled = round(frac * width)
        bar = f"{self.label} [{'#' * filled}{'.' * (width - filled)}] {p.iteration}/{p.iterations}"
        if p.phase == "replaying":
            return f"{bar} replaying the log to the checkpoint (no world executed)"
        err = "-" if p.global_error is None else f"{p.global_error:.4f}"
        eta = eta_seconds(p.iteration, p.iterations, p.rate)
        left = "" if eta is None else f", about {format_seconds(eta)} left"
        speed = "warming up" if p.rate <= 0 else f"{p.rate:,.0f} it/s"
        return f"{bar} {speed}{left} global error {err}"

    def close(self) -> None:
        if self._tty:
            self.stream.write("\n")
            self.stream.flush()
