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


class ExperimentClaims(BaseModel):
    experiment_id: int
    cells: list[CellClaims]
    skipped: list[SkippedResult] = []
