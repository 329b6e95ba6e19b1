"""Why a queued run waits: no connected worker has its world and learner at its versions.

A worker is connected while it has claimed or reported within the lease time (its row's
``last_seen_at``: every claim, empty or not, and every heartbeat renews it; an idle worker
claims every few seconds). The reason reads what the connected workers' last claims said they
can run (``workers.plugins``); a run that one of them can take has none (it waits its turn).
"""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from server.db.models import Run, Worker
from server.db.session import Database, utcnow
from server.stores.plugin_versions import Installed
from server.stores.run_status import RunStatus

MAX_WORKERS = 10_000  # the connected workers read for one answer, the most recently seen first


def _connected(s: Session, window: float, now: datetime | None = None) -> list[Installed]:
    """What each connected worker can run (workers whose claims said nothing are left out)."""
    since = (now or utcnow()) - timedelta(seconds=window)
    rows = s.scalars(
        select(Worker.plugins)
        .where(Worker.last_seen_at >= since)
        .order_by(Worker.last_seen_at.desc())
        .limit(MAX_WORKERS)
    )
    return [p for p in rows if p is not None]


def _has(plugins: Installed, kind: str, name: str, version: str) -> bool:
    return (plugins.get(kind) or {}).get(name) == version


def reason(run: Any, workers: list[Installed], window: float) -> str | None:
    """Why ``run`` waits, given the connected workers' plugins; None if it does not wait on one
    (not queued, or some connected worker can take it)."""
    if RunStatus(run.status) != RunStatus.QUEUED:
        return None
    if not workers:
        return f"no worker is connected (none claimed or reported in the last {window:g} s)"
    needs = (
        ("worlds", "world", run.world, run.world_version),
        ("learners", "learner", run.algorithm, run.learner_version),
    )
    missing = []
    for kind, label, name, version in needs:
        if any(_has(w, kind, name, version) for w in workers):
            continue
        others = sorted({(w.get(kind) or {})[name] for w in workers if name in (w.get(kind) or {})})
        text = f"no connected worker has {label} {name} at {version}"
        missing.append(f"{text} (connected: {', '.join(others)})" if others else text)
    if missing:
        return "; ".join(missing)
    if any(all(_has(w, k, n, v) for k, _, n, v in needs) for w in workers):
        return None
    return (
        f"no connected worker has both world {run.world} at {run.world_version} and learner "
        f"{run.algorithm} at {run.learner_version}"
    )


def reasons(db: Database, runs: list[Run], window: float) -> dict[int, str | None]:
    """Each run's waiting reason, the connected workers read once."""
    if not any(RunStatus(r.status) == RunStatus.QUEUED for r in runs):
        return {r.id: None for r in runs}
    with db.transaction(write=False) as s:
        workers = _connected(s, window)
    return {r.id: reason(r, workers, window) for r in runs}
