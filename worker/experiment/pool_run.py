"""One run of an experiment in a pool process: run it, write its result directory.

Why a module of its own: a spawned pool process imports the module of the function it runs
before running it. This one imports only the settings at import time (the run path when called),
not the summary's statistics and figures (``worker.experiment.reproduce`` imports scipy.stats
and the claims, about a second of CPU per process that no run needs).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from worker.settings import RunSettings


def run_into(settings_json: str, directory: str) -> dict[str, Any]:
    """The run of ``settings_json``, written to ``directory``; what the parent prints of it."""
    from worker.experiment.results import write_run
    from worker.protocol import EpisodeBatch, layout_of
    from worker.runner import run

    settings = RunSettings.model_validate_json(settings_json)
    batches: list[EpisodeBatch] = []
    output = run(settings, on_batch=batches.append)
    write_run(
        Path(directory), settings, output, EpisodeBatch.concatenate(batches, layout_of(settings))
    )
    return {
        "algorithm": settings.algorithm,
        "seed": settings.seed,
        "seconds": output.seconds,
        "global": output.curves["global"][-1],
    }
