"""``worker.runner.run`` (the real learners), slowed by a sleep after each episode batch.

For the fault tests that must catch a worker in mid-run: ``python -m tests.helpers.worker_with
tests.helpers.slow_runner:run worker ...`` with ``$IMPB_TEST_BATCH_DELAY`` seconds per batch. The
sleep is in the upload callback only, so the run's records and curves are exactly the runner's.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

from worker.protocol import EpisodeBatch
from worker.settings import RunSettings


def run(
    settings: RunSettings,
    *,
    on_batch: Callable[[EpisodeBatch], None] | None = None,
    **kwargs: Any,
) -> Any:
    from worker.runner import run as real_run

    delay = float(os.environ.get("IMPB_TEST_BATCH_DELAY", "0"))

    def slow(batch: EpisodeBatch) -> None:
        if on_batch is not None:
            on_batch(batch)
        time.sleep(delay)

    return real_run(settings, on_batch=slow, **kwargs)
