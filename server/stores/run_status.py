"""A run's status, and which statuses each transition of the queue starts from.

The values are the strings the database stores and the API answers (the enum is a ``str``, so
``RunStatus.QUEUED == "queued"`` and a schema dumps the plain string). The predicates say what a
status allows, as Optuna's ``TrialState`` does, so that callers ask ``status.is_finished()``
instead of spelling the list of statuses again. The lifecycle (``server.stores.queue`` makes every
step): queued -> running -> succeeded | failed, a running run -> queued again (lease lost or
given back), a live run -> cancelled, a failed or cancelled run -> queued again (re-queue).

The worker never reads a status: the heartbeat answers ``cancelled`` as a boolean, so the enum is
the server's and not part of the wire format (``worker.protocol``).
"""

from __future__ import annotations

from enum import StrEnum


class RunStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"

    def is_finished(self) -> bool:
        """Succeeded, failed or cancelled: no worker holds the run and none will claim it."""
        return self in FINISHED

    def is_live(self) -> bool:
        """Queued or running: a run that may still run, hence one that can be cancelled."""
        return self in LIVE

    def is_retryable(self) -> bool:
        """Failed or cancelled: a run that can be queued again from scratch."""
        return self in RETRYABLE


FINISHED: tuple[RunStatus, ...] = (RunStatus.SUCCEEDED, RunStatus.FAILED, RunStatus.CANCELLED)
LIVE: tuple[RunStatus, ...] = (RunStatus.QUEUED, RunStatus.RUNNING)
RETRYABLE: tuple[RunStatus, ...] = (RunStatus.FAILED, RunStatus.CANCELLED)
