"""What kind of failure ended a run, and the one line that says why.

A run is deterministic: a failure of its *settings* (refused by the worker's validation, or by a
model's own checks when the run starts) will repeat on every attempt, so the dashboard does not
offer Re-queue for it and the API refuses to re-queue it (409). Other kinds:

- ``error``: an exception while the run executed (the traceback is the run's ``error``);
- ``lost``: its worker stopped reporting and the run ran out of attempts.
"""

from __future__ import annotations

from typing import Literal

FailureKind = Literal["settings", "error", "lost"]
NOT_REQUEUEABLE: frozenset[str] = frozenset({"settings"})
TRACEBACK_HEAD = "Traceback (most recent call last):"
SUMMARY_CHARS = 300


def summary(error: str | None) -> str | None:
    """One line for a run's ``error``: a worker puts it first; for a bare traceback it is the
    exception line at the end (the last line not indented), never the ``Traceback`` header."""
    if not error:
        return None
    lines = [ln.rstrip() for ln in error.strip().splitlines() if ln.strip()]
    if not lines:
        return None
    line = lines[0]
    if line == TRACEBACK_HEAD:
        tail = [ln for ln in lines[1:] if not ln[:1].isspace()]
        line = tail[-1] if tail else line
    return line if len(line) <= SUMMARY_CHARS else line[: SUMMARY_CHARS - 1] + "…"
