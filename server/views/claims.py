"""The paper's claims per grid cell (docs/model.md, "Reading the claims", "Sensitivity study").

Each IM-PB cell is judged against, for each other algorithm, the one cell of it that agrees with
the IM-PB cell on every grid path both read: SAGG-RIAC at the same ``progress`` and
``local_noise`` (whatever paths the grid varies), and the baselines' single cells. The match is
generic over the grid's paths, so it needs no knowledge of which settings exist. Only finished
runs count. The verdicts themselves come from ``worker.evaluation.claims`` (data in, verdicts
out), the same code ``impb reproduce`` prints, so the server loads no learner.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

from server.db.models import Run, RunResult
from server.db.session import Database
from server.schemas.claims import CellClaims, ComparedCell, ExperimentClaims
from server.schemas.experiments import SkippedResult
from server.views.cells import cached, finished_results
from worker.evaluation.claims import ALGORITHMS, IM_PB, check_claims
from worker.grid import cell_key

Cell = Mapping[str, Any]


def agrees(cell: Cell, other: Cell) -> bool:
    """Whether two cells hold the same value on every path both have."""
    return all(cell[k] == other[k] for k in cell.keys() & other.keys())


def match(cell: Cell, candidates: Sequence[Cell]) -> tuple[Cell | None, str | None]:
    """The one candidate agreeing with ``cell``, or None and why not."""
    found = [c for c in candidates if agrees(cell, c)]
    if len(found) == 1:
        return found[0], None
    if not found:
        return None, "no finished run in a matching cell"
    return None, f"{len(found)} cells match (the grid varies a setting IM-PB does not read)"


def _finished(
    db: Database, experiment_id: int
) -> tuple[list[tuple[str, dict[str, Any], Any, Any]], list[dict[str, Any]]]:
    rows, skipped = finished_results(
        db,
        experiment_id,
        Run.algorithm,
        Run.cell,
        RunResult.curves,
        RunResult.analysis,
        check=("curves", "analysis"),
    )
    return [(a, dict(c or {}), cv, an) for a, c, cv, an in rows], skipped


def experiment_claims_json(db: Database, experiment_id: int) -> bytes:
    """``experiment_claims`` serialized, cached like the table by cell (``server.views.cells``):
    until a run of the experiment changes status or gains results. The dashboard polls it."""
    return cached(
        db, "claims", experiment_id, lambda: experiment_claims(db, experiment_id).model_dump()
    )


def experiment_claims(db: Database, experiment_id: int) -> ExperimentClaims:
    """The claims' verdicts for each IM-PB cell of the experiment (the one cell without a
    grid); an experiment without finished IM-PB runs has no cell to judge."""
    groups: dict[str, dict[str, dict[str, Any]]] = defaultdict(dict)
    finished, skipped = _finished(db, experiment_id)
    for algorithm, cell, curves, analysis in finished:
        g = groups[algorithm].setdefault(cell_key(cell), {"cell": cell, "curves": [], "an": []})
        g["curves"].append(curves or {})
        g["an"].append(analysis or {})
    cells = []
    for impb in groups.get(IM_PB, {}).values():
        cells.append(_judge(impb, groups))
    return ExperimentClaims(
        experiment_id=experiment_id,
        cells=cells,
        skipped=[SkippedResult(**k) for k in skipped],
    )


def _judge(impb: dict[str, Any], groups: Mapping[str, Mapping[str, dict[str, Any]]]) -> CellClaims:
    curves = {IM_PB: impb["curves"]}
    compared: dict[str, ComparedCell] = {}
    for algorithm in ALGORITHMS:
        if algorithm == IM_PB:
            continue
        members = list(groups.get(algorithm, {}).values())
        found, why = match(impb["cell"], [m["cell"] for m in members])
        if found is None:
            compared[algorithm] = ComparedCell(cell=None, runs=0, why=why)
            continue
        member = next(m for m in members if m["cell"] is found)
        curves[algorithm] = member["curves"]
        compared[algorithm] = ComparedCell(cell=dict(found), runs=len(member["curves"]))
    return CellClaims(
        cell=impb["cell"],
        cell_key=cell_key(impb["cell"]),
        runs=len(impb["curves"]),
        compared=compared,
        claims=check_claims(curves, impb["an"]),
    )
