"""Run functions for the browser tests' worker (``tests.helpers.worker_with``), chosen by seed.

The worker process, the server and the browser are real; what differs is only that two seeds
make the run fail the ways a real run can: an exception part-way through (after some batches are
stored and a warning is logged), and settings that a model's validation refuses.
"""

from __future__ import annotations

import warnings
from typing import Any

CRASH_SEED = 9001
SETTINGS_SEED = 9002
CRASH_MESSAGE = "simulated crash: the arm's controller diverged"


def by_seed(settings: Any, **kwargs: Any) -> Any:
    from worker.runner import run
    from worker.settings import RunSettings

    if settings.seed == SETTINGS_SEED:
        data = settings.model_dump()
        data["learner"]["gamma"] = -1.0  # as a stale or hand-edited settings record would
        RunSettings.model_validate(data)
    if settings.seed == CRASH_SEED:
        on_batch = kwargs["on_batch"]
        sent = [0]

        def crash_later(batch: Any) -> None:
            on_batch(batch)
            sent[0] += 1
            if sent[0] == 2:
                warnings.warn("the controller's gain is out of its tested range", stacklevel=1)
            if sent[0] >= 3:
                raise RuntimeError(CRASH_MESSAGE)

        kwargs["on_batch"] = crash_later
    return run(settings, **kwargs)
