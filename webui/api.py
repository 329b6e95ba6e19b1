"""The dashboard's own JSON endpoints (mounted under ``/api`` next to the server's routes).

    GET  /api/ui/settings-schema        the launch form's fields with their defaults
    GET  /api/ui/spaces?world=          a world's outcome spaces at its default settings (names,
                                        labels, bounds; default world: the arm)
    GET  /api/runs/{id}/choices?window=  goals per space and strategies per window of iterations
    GET  /api/runs/{id}/scatter?space=&x=&y=&max_points=   reached outcomes, thinned server-side
    POST /api/runs/{id}/reach {space, goal}   the entry the learner would execute: its policy and
                                        stored outcomes, with the run's world settings (the
                                        world's dashboard view replays it in the browser)

Read-only over the server's storage. Of the worker it imports data only (the settings, the wire
format, the world's config and spaces): no route executes a world, every answer is computed from
stored data (docs/architecture.md; the replay is the world's view, docs/world-views.md).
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
from worker.plugins import registry
from worker.plugins.spaces import OutcomeSpace
from worker.protocol import EpisodeBatch
from worker.settings import DEFAULT_WORLD, RunSettings, run_shape
from worker.settings_types import Integer

api_router = APIRouter(tags=["dashboard"])
MAX_COMPONENT = 63  # a component's index in a space (the space's own dimension bounds it too)


def _run_context(db: Database, run_id: int) -> tuple[RunSettings, int]:
    run = store.read_run(db, run_id)
    stored, records = run.settings, run.records
    try:
        return RunSettings.model_validate(stored), records
    except ValidationError as exc:  # stored before a check was added (e.g. an unstable DMP)
        raise Conflict(one_line_validation(f"run {run_id}: its stored settings", exc)) from None


def _space(settings: RunSettings, name: str) -> OutcomeSpace:
    spaces = run_shape(settings).spaces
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
def spaces(
    _: AnyToken, world: Annotated[str, Query(min_length=1, max_length=64)] = DEFAULT_WORLD
) -> list[dict[str, Any]]:
    """The world's spaces at its default settings; a run's own are in its data (its world's
    settings may move a bound, e.g. the arm's floor)."""
    try:
        decl = registry.world(world)
    except registry.UnknownPluginError as exc:
        raise InvalidInput(f"world: {exc}") from None
    return [s.to_dict() for s in decl.shape(decl.settings()).spaces]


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
        names = [s.name for s in run_shape(settings).spaces]
        return episodes.choices(batch, names, w)

    return await run_in_threadpool(work)


@api_router.get("/runs/{run_id}/scatter")
async def scatter(
    run_id: RunId,
    db: DbDep,
    _: AnyToken,
    space: str = "Omega0",
    x: Annotated[Integer, Query(ge=0, le=MAX_COMPONENT)] = 0,
    y: Annotated[Integer, Query(ge=0, le=MAX_COMPONENT)] = 1,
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
    goal: list[float | None] = Field(
        min_length=1, max_length=MAX_COMPONENT + 1
    )  # and the space's own dimension


@api_router.post("/runs/{run_id}/reach")
async def reach(run_id: RunId, body: ReachRequest, db: DbDep, _: AnyToken) -> dict[str, Any]:
    """The stored entry of least ``dn * gamma ** size`` for the goal, as stored, with what the
    world's view needs to replay it: the run's world (its name and settings)."""

    def work() -> dict[str, Any]:
        settings, batch = _log(db, run_id)
        sp = _space(settings, body.space)
        try:
            gamma = float(getattr(settings.learner, "gamma", 1.0))  # docs/plugins.md
            best = episodes.best_entry(batch, sp, body.goal, gamma)
        except ValueError as exc:
            raise InvalidInput(str(exc)) from None
        if best is None:
            raise NotFound(f"run {run_id} never reached {sp.name}")
        policy, outcomes = best.pop("policy"), best.pop("outcomes")
        return {
            "space": sp.to_dict(),
            "goal": body.goal,
            "entry": best,
            "policy": policy.tolist(),
            "outcomes": [[None if v != v else float(v) for v in row] for row in outcomes],
            "reached": best["outcome"],  # the entry's stored outcome in the space
            "world_name": settings.world_name,
            "world": settings.world.model_dump(),
        }

    return await run_in_threadpool(work)
