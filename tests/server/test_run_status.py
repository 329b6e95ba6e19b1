"""The run statuses: the strings stored, and the predicates agreeing with what the queue does."""

from __future__ import annotations

import pytest
from sqlalchemy import text, update

from server.db.models import Run
from server.db.session import Database
from server.errors import Conflict
from server.stores import queue
from server.stores import runs as store
from server.stores.run_status import RunStatus
from worker.settings import RunSettings


def _run_in(db: Database, status: RunStatus) -> int:
    """A run brought to ``status`` the way the queue brings runs there."""
    run_id = store.create_run(
        db, RunSettings(algorithm="RandomPolicy", seed=1, iterations=5), None, 2
    ).id
    if status == RunStatus.QUEUED:
        return run_id
    claimed = queue.claim(db, "w", 30)
    assert claimed is not None and claimed.run_id == run_id
    if status == RunStatus.FAILED:
        queue.fail(db, run_id, claimed.lease_id, "boom")
    elif status == RunStatus.CANCELLED:
        queue.cancel(db, run_id)
    elif status == RunStatus.SUCCEEDED:
        with db.transaction() as s:  # the stored log a completion needs is not the point here
            s.execute(update(Run).where(Run.id == run_id).values(status=RunStatus.SUCCEEDED))
    return run_id


def test_the_values_are_the_strings_the_database_and_the_api_always_had() -> None:
    assert [s.value for s in RunStatus] == ["queued", "running", "succeeded", "failed", "cancelled"]
    assert RunStatus.RUNNING == "running" and str(RunStatus.FAILED) == "failed"


def test_every_status_is_finished_or_live_never_both() -> None:
    for status in RunStatus:
        assert status.is_finished() != status.is_live(), status
        assert not status.is_retryable() or status.is_finished(), status


@pytest.mark.parametrize("status", list(RunStatus))
def test_a_run_cancels_exactly_when_its_status_is_live(db: Database, status: RunStatus) -> None:
    run_id = _run_in(db, status)
    if status.is_live():
        assert queue.cancel(db, run_id).status == RunStatus.CANCELLED
    else:
        with pytest.raises(Conflict, match=f"run {run_id} is {status.value}: only queued or"):
            queue.cancel(db, run_id)


@pytest.mark.parametrize("status", list(RunStatus))
def test_a_run_requeues_exactly_when_its_status_is_retryable(
    db: Database, status: RunStatus
) -> None:
    run_id = _run_in(db, status)
    if status.is_retryable():
        assert queue.requeue(db, run_id).status == RunStatus.QUEUED
    else:
        with pytest.raises(Conflict, match=f"run {run_id} is {status.value}: only failed or"):
            queue.requeue(db, run_id)


def test_the_column_stores_the_plain_string_and_refuses_any_other(db: Database) -> None:
    run_id = _run_in(db, RunStatus.RUNNING)
    with db.transaction(write=False) as s:
        raw = s.execute(text("SELECT status FROM runs WHERE id = :id"), {"id": run_id}).scalar()
        assert type(raw) is str and raw == "running"
        assert s.get(Run, run_id).status is RunStatus.RUNNING  # type: ignore[union-attr]
    with (
        pytest.raises(Exception, match="'paused' is not a valid RunStatus"),
        db.transaction() as s,
    ):
        s.execute(update(Run).where(Run.id == run_id).values(status="paused"))


def test_a_transition_reports_who_won(db: Database) -> None:
    run_id = _run_in(db, RunStatus.QUEUED)
    with db.transaction() as s:
        won = queue.transition(s, Run.id == run_id, start=RunStatus.QUEUED, to=RunStatus.CANCELLED)
        again = queue.transition(
            s, Run.id == run_id, start=RunStatus.QUEUED, to=RunStatus.CANCELLED
        )
    assert (won, again) == (1, 0)
