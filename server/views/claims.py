"""The paper's claims per grid cell (docs/model.md, "Reading the claims", "Sensitivity study").

Each IM-PB cell is judged against, for each other algorithm, the one cell of it that agrees with
the IM-PB cell on every grid path both read: SAGG-RIAC at the same ``progress`` and
``local_noise`` (whatever paths the grid varies), and the baselines' single cells. The match is
generic over the grid's paths, so it needs no knowledge of which settings exist. Only finished
runs count.

The claims are the paper's, so they belong to the arm's experiments alone: the check is the one
the experiment's world declares (``WorldDeclaration.claims``, "module:attr", light: data in,
verdicts out, the same code ``impb reproduce`` prints), and the algorithms it compares are that
module's own ``ALGORITHMS`` (the paper's four) with the judged one its ``IM_PB``. An experiment of
a world that declares no claims has none: its claims answer 404 (``NotApplicable``).
"""

from __future__ import annotations

import importlib
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

from server.db.models import Run, RunResult
from server.db.session import Database
from server.errors import NotFound
from server.schemas.claims import CellClaims, ClaimsContext, ComparedCell, ExperimentClaims
from server.schemas.experiments import SkippedResult
from server.stores.runs import read_experiment
from server.views.cells import cached, finished_results
from worker.evaluation.claims_power import PAPER_ITERATIONS, PAPER_SEEDS, smallest_detectable
from worker.grid import cell_key
from worker.plugins import registry
from worker.plugins.declarations import WorldDeclaration
from worker.settings import DEFAULT_WORLD, RunSettings

Cell = Mapping[str, Any]


class NotApplicable(NotFound):
    """The experiment's world declares no claims check: there are no claims to judge."""


@dataclass(frozen=True)
class ClaimsCheck:
    """A world's claims check: ``check(curves, analyses)``, the algorithms it compares and the
    one whose cells it judges."""

    check: Callable[..., list[dict[str, Any]]]
    algorithms: tuple[str, ...]
    judged: str


@cache
def _load(target: str) -> ClaimsCheck:
    module_name, _, attr = target.partition(":")
    if not module_name or not attr:
        raise ValueError(f"claims must be 'module:attr', not {target!r}")
    module = importlib.import_module(module_name)
    return ClaimsCheck(getattr(module, attr), tuple(module.ALGORITHMS), str(module.IM_PB))


def claims_check(world: WorldDeclaration) -> ClaimsCheck | None:
    """The claims check ``world`` declares, imported once; None for a world without claims."""
    return None if world.claims is None else _load(world.claims)


def experiment_check(db: Database, experiment_id: int) -> ClaimsCheck:
    """The claims check of the experiment's world; ``NotFound`` for an unknown experiment,
    ``NotApplicable`` for a world without claims (or one no longer installed)."""
    exp, _ = read_experiment(db, experiment_id)
    name = (exp.settings or {}).get("world_name", DEFAULT_WORLD)
    try:
        found = claims_check(registry.world(name))
    except registry.UnknownPluginError as exc:
        raise NotApplicable(f"experiment {experiment_id}: {exc}") from None
    if found is None:
        raise NotApplicable(
            f"experiment {experiment_id} has no claims: its world {name!r} declares none "
            "(the claims are the arm's paper's)"
        )
    return found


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
    check = experiment_check(db, experiment_id)
    groups: dict[str, dict[str, dict[str, Any]]] = defaultdict(dict)
    finished, skipped = _finished(db, experiment_id)
    for algorithm, cell, curves, analysis in finished:
        g = groups[algorithm].setdefault(cell_key(cell), {"cell": cell, "curves": [], "an": []})
        g["curves"].append(curves or {})
        g["an"].append(analysis or {})
    cells = []
    for impb in groups.get(check.judged, {}).values():
        cells.append(_judge(check, impb, groups))
    return ExperimentClaims(
        experiment_id=experiment_id,
        context=claims_context(db, experiment_id),
        cells=cells,
        skipped=[SkippedResult(**k) for k in skipped],
    )


def claims_context(db: Database, experiment_id: int) -> ClaimsContext:
    """The experiment's iterations and seeds against the paper's 25,000 x 5, and the smallest
    difference its seeds let Welch's test find (the claims section says it beside the verdicts)."""
    exp, _ = read_experiment(db, experiment_id)
    grid = exp.grid or {}
    default = RunSettings.model_fields["iterations"].default  # a setting left out reads so
    lengths = grid.get("iterations") or [(exp.settings or {}).get("iterations", default)]
    iterations = sorted({int(n) for n in lengths})
    seeds = len(exp.seeds)
    return ClaimsContext(
        iterations=iterations,
        seeds=seeds,
        paper_iterations=PAPER_ITERATIONS,
        paper_seeds=PAPER_SEEDS,
        smallest_detectable=smallest_detectable(seeds),
        paper_smallest_detectable=smallest_detectable(PAPER_SEEDS) or 0.0,
        smaller_than_paper=seeds < PAPER_SEEDS or min(iterations) < PAPER_ITERATIONS,
    )


def _judge(
    check: ClaimsCheck,
    impb: dict[str, Any],
    groups: Mapping[str, Mapping[str, dict[str, Any]]],
) -> CellClaims:
    curves = {check.judged: impb["curves"]}
    compared: dict[str, ComparedCell] = {}
    for algorithm in check.algorithms:
        if algorithm == check.judged:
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
        claims=check.check(curves, impb["an"]),
    )
