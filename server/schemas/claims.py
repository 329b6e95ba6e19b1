"""The claims' verdicts per IM-PB cell (``GET /api/experiments/{id}/claims``)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from server.schemas.experiments import SkippedResult


class ComparedCell(BaseModel):
    """The cell of another algorithm an IM-PB cell is compared with; None and ``why`` when no
    single cell matches."""

    cell: dict[str, Any] | None
    runs: int = Field(description="its finished runs")
    why: str | None = None


class CellClaims(BaseModel):
    cell: dict[str, Any] = Field(description="the IM-PB cell: the grid paths IM-PB reads")
    cell_key: str
    runs: int = Field(description="IM-PB's finished runs in the cell")
    compared: dict[str, ComparedCell] = Field(description="algorithm -> the cell it is judged on")
    claims: list[dict[str, Any]] = Field(
        description="the five claims (worker.evaluation.claims.check_claims): claim, text, "
        "holds (true, false or null when not judged), comparisons, detail, and the verdicts "
        "with their p; claim 2 adds readings: [{name: 'strict' | 'without <first space>', "
        "spaces, holds, fails_on, globally, p: {space or 'global': {algorithm: p}}}], the "
        "strict one its holds"
    )


class ClaimsContext(BaseModel):
    """The experiment's size against the paper's, and what its seeds let the test see: a
    verdict from 2 seeds is not one from the paper's 5 (worker.evaluation.claims_power)."""

    iterations: list[int] = Field(description="the runs' lengths (several when the grid varies it)")
    seeds: int = Field(description="seeds per (algorithm, cell)")
    paper_iterations: int
    paper_seeds: int
    smallest_detectable: float | None = Field(
        description="the least difference of means, in standard deviations, that Welch's test "
        "of this many seeds a side can find at p < 0.05 (None below 2 seeds)"
    )
    paper_smallest_detectable: float
    smaller_than_paper: bool = Field(description="fewer iterations or fewer seeds than the paper")


class ExperimentClaims(BaseModel):
    experiment_id: int
    context: ClaimsContext
    cells: list[CellClaims]
    skipped: list[SkippedResult] = []
