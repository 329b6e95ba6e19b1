"""A running run's live state beyond the lease: its phase, its ETA, and its curves so far.

A heartbeat's extra fields (contract 3 of the worker protocol) are stored here, after the lease
is renewed by ``server.queue.heartbeat``, in a transaction of their own that again changes the
run only while ``lease_id`` is its live lease. The curves so far are stored as the run's curves
(``RunResult.curves``, with empty analysis and regions until the run completes), so
``GET /api/runs/{id}/curves`` answers while the run runs and ``complete`` replaces them with the
final ones. The experiment's aggregate counts succeeded runs only (``server.aggregate``).
"""

from __future__ import annotations

import math
from itertools import pairwise
from typing import Any

from sqlalchemy import update

from server.db.models import Run, RunResult
from server.db.session import Database
from server.errors import InvalidInput
from worker.protocol import RunSettings
from worker.world.spaces import outcome_spaces


def check_curves(curves: dict[str, Any], iteration: int, space_names: list[str]) -> None:
    """The points must be the run's: increasing iterations up to the one reported, one value
    per point for each of the world's spaces and for global, finite or null."""
    its = curves.get("iterations", [])
    if any(i < 0 or i > iteration for i in its):
        raise InvalidInput(f"curves.iterations: points must lie in 0..{iteration} (the iteration)")
    if any(b <= a for a, b in pairwise(its)):
        raise InvalidInput("curves.iterations: must be strictly increasing")
    spaces = curves.get("spaces", {})
    if sorted(spaces) != sorted(space_names):
        raise InvalidInput(f"curves.spaces: must be the world's spaces {', '.join(space_names)}")
    columns = {f"curves.spaces.{k}": v for k, v in spaces.items()}
    columns["curves.global"] = curves.get("global", [])
    for name, values in columns.items():
        if len(values) != len(its):
            raise InvalidInput(f"{name}: {len(values)} values for {len(its)} iterations")
        if any(v is not None and not math.isfinite(v) for v in values):
            raise InvalidInput(f"{name}: values must be finite numbers or null")


def record(
    db: Database,
    run_id: int,
    lease_id: str,
    *,
    iteration: int,
    phase: str | None,
    eta_seconds: float | None,
    curves: dict[str, Any] | None,
) -> bool:
    """Store a heartbeat's phase, ETA and curves; False if the lease is no longer live."""
    with db.transaction() as s:
        done = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.lease_id == lease_id, Run.status == "running")
            .values(phase=phase, eta_seconds=eta_seconds)
            .execution_options(synchronize_session=False)
        ).rowcount
        if done != 1:
            return False
        if curves is not None:
            run = s.get(Run, run_id)
            assert run is not None
            names = [
                sp.name for sp in outcome_spaces(RunSettings.model_validate(run.settings).world)
            ]
            check_curves(curves, iteration, names)
            s.merge(RunResult(run_id=run_id, curves=curves, analysis={}, regions={}))
        return True
