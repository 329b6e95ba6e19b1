"""A run to its end that keeps every batch and every checkpoint it hands over, each checkpoint
taken when due (``checkpoint_cost_factor=0``: the adaptive schedule off, so the iterations of
the checkpoints are exactly the multiples of ``every``)."""

from __future__ import annotations

from worker import runner
from worker.checkpoint import Checkpoint
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings


def checkpointed_run(
    settings: RunSettings, every: int
) -> tuple[runner.RunOutput, list[EpisodeBatch], list[Checkpoint]]:
    batches: list[EpisodeBatch] = []
    cps: list[Checkpoint] = []
    out = runner.run(
        settings,
        on_batch=batches.append,
        checkpoint_every=every,
        on_checkpoint=cps.append,
        checkpoint_cost_factor=0,
    )
    return out, batches, cps
