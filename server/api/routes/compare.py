"""Comparison: ``GET /api/compare?runs=3,8,21`` or ``?experiments=1,2``."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query

from server.api.deps import AnyToken, DbDep
from server.errors import InvalidInput
from server.http.strict_query import reject_unknown_query
from server.schemas.common import MAX_INT
from server.views import compare

router = APIRouter(tags=["compare"], dependencies=[Depends(reject_unknown_query)])
IDS = r"^\d{1,10}(,\d{1,10})*$"


def _ids(text: str, what: str, most: int) -> list[int]:
    ids = list(dict.fromkeys(int(x) for x in text.split(",")))
    if any(i < 1 or i > MAX_INT for i in ids):
        raise InvalidInput(f"{what}: ids lie in 1..{MAX_INT}")
    if len(ids) > most:
        raise InvalidInput(f"{what}: at most {most} to compare, got {len(ids)}")
    return ids


@router.get("/compare")
def compare_items(
    db: DbDep,
    _: AnyToken,
    runs: Annotated[str | None, Query(pattern=IDS, description="run ids, comma-separated")] = None,
    experiments: Annotated[
        str | None, Query(pattern=IDS, description="experiment ids, comma-separated")
    ] = None,
) -> dict[str, Any]:
    """The items' curves (a run's own; an experiment's mean and std per algorithm) and their
    settings side by side, one row per setting path, ``differs`` where values are not all equal.
    """
    if (runs is None) == (experiments is None):
        raise InvalidInput("runs: give either runs=1,2,... or experiments=1,2,...")
    if runs is not None:
        return compare.runs(db, _ids(runs, "runs", compare.MAX_RUNS))
    assert experiments is not None
    return compare.experiments(db, _ids(experiments, "experiments", compare.MAX_EXPERIMENTS))
