"""Drives one run: learner steps, the evaluation schedule, batches of records, the analysis.

This is the one place that glues learners and evaluation together; ``impb run``, ``impb
reproduce`` and ``impb worker`` all call ``run``.

CONTRACT (fixed; the server and the worker loop are written against it):

    run(settings, *, on_batch=None, on_progress=None, should_stop=None, batch_size=500)
        -> RunOutput

- ``on_batch(batch: EpisodeBatch)`` is called with consecutive records, in order, at most
  ``batch_size`` at a time, and once more at the end with the rest.
- ``on_progress(progress: Progress)`` is called after every evaluation and at least every
  ``batch_size`` iterations.
- ``should_stop()`` is polled between iterations; when it returns True the run stops early and
  ``RunOutput.complete`` is False.
- ``RunOutput.curves``, ``.analysis`` and ``.regions`` are JSON-ready dicts (formats below).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from worker.protocol import EpisodeBatch, RunSettings


@dataclass(frozen=True)
class Progress:
    """What a heartbeat carries."""

    iteration: int  # iterations done
    iterations: int  # iterations asked for
    rate: float  # iterations per second so far
    errors: dict[str, float] | None  # latest evaluation per space name, or None
    global_error: float | None  # latest global evaluation


@dataclass
class RunOutput:
    """What a finished (or stopped) run hands over besides its episode batches.

    curves:   {"iterations": [int], "spaces": {"Omega0": [float], ...}, "global": [float]}
    analysis: {"gamma": float, "goals": int,
               "spaces": {"Omega0": {"sizes": [1..max], "counts": [int]}, ...}}  ({} if none)
    regions:  {"Omega0": [{"lo": [..], "hi": [..], "points": int,
               "interest": {"policy": float, "procedure": float}}, ...], ...}  ({} if none)
    """

    complete: bool
    iterations_done: int
    seconds: float
    curves: dict[str, Any] = field(default_factory=dict)
    analysis: dict[str, Any] = field(default_factory=dict)
    regions: dict[str, Any] = field(default_factory=dict)


def run(
    settings: RunSettings,
    *,
    on_batch: Callable[[EpisodeBatch], None] | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    batch_size: int = 500,
) -> RunOutput:
    raise NotImplementedError("filled in once the learners and the evaluation exist")
