"""The dashboard's own JSON endpoints (mounted under ``/api`` next to the server's routes).

    GET  /api/ui/settings-schema        the launch form's fields with their defaults
    GET  /api/ui/spaces                 the six outcome spaces (names, labels, bounds)
    GET  /api/runs/{id}/choices?window=  goals per space and strategies per window of iterations
    GET  /api/runs/{id}/scatter?space=&x=&y=&max_points=   reached outcomes, thinned server-side
    POST /api/runs/{id}/reach {space, goal}   the entry the learner would execute, re-executed in
                                        the world with its whole trajectory (for the arm view)

Read-only over the server's storage. Of the worker it imports data (the settings, the wire
format, the world's config and spaces) and, for ``reach`` alone, the world itself: the one route
that executes ``worker.world.World`` inside a request (docs/architecture.md).
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from starlette.concurrency import run_in_threadpool

from server.api.deps import AnyToken, DbDep
from server.db.session import Database
from server.errors import Conflict, InvalidInput, NotFound
from server.schemas.common import RunId
from server.stores import runs as store
from webui import episodes
from webui.forms import launch_choices, settings_fields
from worker.errors import one_line_validation
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings
from worker.settings_types import Integer
from worker.world import World
from worker.world.config import WorldConfig
from worker.world.spaces import OutcomeSpace, outcome_spaces

api_router = APIRouter(tags=["dashboard"])


def _run_context(db: Database, run_id: int) -> tuple[RunSettings, int]:
    run = store.read_run(db, run_id)
    stored, records = run.settings, run.records
    try:
        return RunSettings.model_validate(stored), records
    except ValidationError as exc:  # stored before a check was added (e.g. an unstable DMP)
        raise Conflict(one_line_validation(f"run {run_id}: its stored settings", exc)) from None


def _space(settings: RunSettings, name: str) -> OutcomeSpace:
    spaces = outcome_spaces(settings.world)
    for sp in spaces:
        if sp.name == name or str(sp.index) == name:
            return sp
    names = ", ".join(s.name for s in spaces)
    raise InvalidInput(f"space: {name!r} is not one of {names}")


def _log(db: Database, run_id: int) -> tuple[RunSettings, EpisodeBatch]:
    settings, records = _run_context(db, run_id)
    if records == 0:
        raise NotFound(f"run {run_id} has no episode records yet")
    return settings, episodes.load_log(db, run_id, records)


@api_router.get("/ui/settings-schema")
def settings_schema(_: AnyToken) -> dict[str, Any]:
    """The launch form's fields, grouped, each with its default, bounds and description (a
    learner field with the learners that have it and read it, a world field with its worlds),
    and the installed learners (what each reads, what it needs of a world) and worlds."""
    choices = launch_choices()
    return {
        "groups": settings_fields(),
        "learners": choices["learners"],
        "worlds": choices["worlds"],
    }


@api_router.get("/ui/spaces")
def spaces(_: AnyToken) -> list[dict[str, Any]]:
    return [s.to_dict() for s in outcome_spaces(WorldConfig())]


@api_router.get("/runs/{run_id}/choices")
async def choices(
    run_id: RunId,
    db: DbDep,
    _: AnyToken,
    window: Annotated[Integer | None, Query(ge=1, le=1_000_000)] = None,
) -> dict[str, Any]:
    """Shares per window; the default window makes about 25 windows."""

    def work() -> dict[str, Any]:
        settings, batch = _log(db, run_id)
        w = window or max(1, -(-settings.iterations // 25))
        names = [s.name for s in outcome_spaces(settings.world)]
        return episodes.choices(batch, names, w)

    return await run_in_threadpool(work)


@api_router.get("/runs/{run_id}/scatter")
async def scatter(
    run_id: RunId,
    db: DbDep,
    _: AnyToken,
    space: str = "Omega0",
    x: Annotated[Integer, Query(ge=0, le=3)] = 0,
    y: Annotated[Integer, Query(ge=0, le=3)] = 1,
    max_points: Annotated[Integer, Query(ge=10, le=50_000)] = 5000,
) -> dict[str, Any]:
    def work() -> dict[str, Any]:
        settings, batch = _log(db, run_id)
        sp = _space(settings, space)
        try:
            return episodes.scatter(batch, sp, x, y, max_points)
        except ValueError as exc:
            raise InvalidInput(str(exc)) from None

    return await run_in_threadpool(work)


class ReachRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    space: str = Field(min_length=1, max_length=32)
    goal: list[float | None] = Field(min_length=1, max_length=4)


@api_router.post("/runs/{run_id}/reach")
async def reach(run_id: RunId, body: ReachRequest, db: DbDep, _: AnyToken) -> dict[str, Any]:
    """The stored entry of least ``dn * gamma ** size`` for the goal, and the world executing it."""

    def work() -> dict[str, Any]:
        settings, batch = _log(db, run_id)
        sp = _space(settings, body.space)
        try:
            best = episodes.best_entry(batch, sp, body.goal, settings.learner.gamma)
        except ValueError as exc:
            raise InvalidInput(str(exc)) from None
        if best is None:
            raise NotFound(f"run {run_id} never reached {sp.name}")
        policy = best.pop("policy")
        execution = World(settings.world).execute(policy, trajectory=True)
        assert execution.trajectory is not None
        reached = execution.outcomes[-1, sp.slice]
        return {
            "space": sp.to_dict(),
            "goal": body.goal,
            "entry": best,
            "policy": policy.tolist(),
            "reached": [None if v != v else float(v) for v in reached],  # NaN: not reached
            "world": {
                "link_length": settings.world.link_length,
                "floor": settings.world.floor,
                "pen_rest": list(settings.world.pen_rest),
                "joystick_centres": [
                    list(settings.world.joystick1_centre),
                    list(settings.world.joystick2_centre),
                ],
                "joystick_half_side": settings.world.joystick_half_side,
            },
            "trajectory": execution.trajectory.to_dict(),
        }

    return await run_in_threadpool(work)
