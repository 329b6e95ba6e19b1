"""A run's worker log: stored with the run, bounded in size, its tail kept.

The worker sends the log of the run's attempt (its own lines, warnings, the traceback of a
failure) while it runs and before its final report; each upload replaces the stored text. Only the
last ``Settings.run_log_bytes`` bytes are kept (cut at a line start), and how many were dropped is
recorded, so a chatty run cannot fill the database and the end (where a failure is) survives.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from server.db.models import RunLog
from server.db.session import Database, utcnow
from server.errors import NotFound
from server.stores.queue import LeaseOwner, leased_run
from server.stores.runs import get_run


@dataclass(frozen=True)
class LogTail:
    text: str
    dropped_bytes: int
    updated_at: datetime


def tail(text: str, max_bytes: int) -> tuple[str, int]:
    """The last ``max_bytes`` bytes of ``text`` (UTF-8), from a line start when one is in reach,
    and the number of bytes dropped."""
    data = text.encode("utf-8", errors="replace")
    if len(data) <= max_bytes:
        return text, 0
    cut = data[-max_bytes:]
    newline = cut.find(b"\n")
    if 0 <= newline < len(cut) - 1:
        cut = cut[newline + 1 :]
    kept = cut.decode("utf-8", errors="ignore")  # a character cut in two is dropped whole
    return kept, len(data) - len(kept.encode("utf-8"))


def store(
    db: Database,
    run_id: int,
    lease_id: str,
    text: str,
    max_bytes: int,
    owner: LeaseOwner | None = None,
) -> LogTail:
    """Replace the run's log with (the tail of) ``text``; only the lease holder may."""
    kept, dropped = tail(text, max_bytes)
    with db.transaction() as s:
        leased_run(s, run_id, lease_id, owner)
        now = utcnow()
        s.merge(RunLog(run_id=run_id, text=kept, dropped_bytes=dropped, updated_at=now))
        return LogTail(kept, dropped, now)


def load(db: Database, run_id: int) -> LogTail:
    with db.transaction(write=False) as s:
        run = get_run(s, run_id)
        row = s.get(RunLog, run_id)
        if row is None:
            raise NotFound(f"run {run_id} has no worker log yet (status {run.status})")
        return LogTail(row.text, row.dropped_bytes, row.updated_at)
