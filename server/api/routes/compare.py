"""Comparison: ``GET /api/compare?runs=3,8,21``, ``?experiments=1,2``, or both at once."""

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
    reference: Annotated[
        str | None,
        Query(
            max_length=2000,
            description="the line the differences are taken from (a line's key: 'run 3', "
            "'experiment 1 IM-PB {\"learner.gamma\":1.2}'); default the first line",
        ),
    ] = None,
) -> dict[str, Any]:
    """The items side by side: one line per run and per (experiment, algorithm, grid cell),
    never pooling a grid's cells; each line's curves for every space and global (an
    experiment's: mean, std, count, min and max over the cell's finished runs); its final errors
    (mean, std, n and the runs' values); each line's difference from the reference line with
    Welch's two-sided p; and the items' settings, one row per path, ``differs`` where values are
    not all equal."""
    if runs is None and experiments is None:
        raise InvalidInput("runs: give runs=1,2,..., experiments=1,2,... or both")
    return compare.compare(
        db,
        _ids(runs, "runs", compare.MAX_RUNS) if runs is not None else [],
        _ids(experiments, "experiments", compare.MAX_EXPERIMENTS) if experiments else [],
        reference,
    )
