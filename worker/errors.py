"""The worker side's own exceptions, in one place, and how a failure is told in one line."""

from __future__ import annotations

import traceback
from pathlib import Path

from pydantic import ValidationError


class CliError(Exception):
    """A bad argument or input to a command: printed as one line, exit status 2."""


class LearnerStateError(RuntimeError):
    """A learner found its own state inconsistent (a bug, not bad input): the message says what
    was inconsistent, so the failed run's one-line reason is enough to start from."""


def one_line(exc: BaseException) -> str:
    """``Type: message (at file:line in function)``: a failed run's reason as the server stores
    and the dashboard shows it. The full traceback goes to the worker's log; the last line of a
    traceback alone ("AssertionError") says nothing, a multi-line message breaks the run list."""
    text = " ".join(str(exc).split()) or "(no message)"
    where = ""
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        last = frames[-1]
        where = f" (at {Path(last.filename).name}:{last.lineno} in {last.name})"
    return f"{type(exc).__name__}: {text}{where}"


def one_line_validation(prefix: str, exc: ValidationError) -> str:
    """``prefix: field: message; field: message``: pydantic's own text spans several lines."""
    parts = [
        f"{'.'.join(str(p) for p in e['loc']) or 'settings'}: {e['msg']}" for e in exc.errors()
    ]
    return f"{prefix}: {'; '.join(parts)}"
