"""The run list's query: filters (experiment, algorithm, status, seed, tag, any setting), a
search over names, tags and notes, a sort on any column or setting, and a page with its total.

Settings are filtered and sorted inside the database through JSON paths (SQLite's
``json_extract``, PostgreSQL's ``#>>``), so a page of a 100,000-run table costs one indexed scan,
not a Python pass. Numbers compare as numbers: ``learner.gamma=1.2`` matches the stored ``1.2``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

from sqlalchemy import String, cast, func, select
from sqlalchemy.orm import Session
from sqlalchemy.sql.elements import ColumnElement

from server.db.models import Experiment, Run
from server.errors import InvalidInput
from worker import grid as grids
from worker.settings import RunSettings

SORTABLE: dict[str, Any] = {
    "id": Run.id,
    "experiment_id": Run.experiment_id,
    "name": Run.name,
    "algorithm": Run.algorithm,
    "seed": Run.seed,
    "status": Run.status,
    "iterations": Run.iterations,
    "progress": Run.iteration,
    "worker": Run.worker,
    "attempts": Run.attempts,
    "records": Run.records,
    "created_at": Run.created_at,
    "started_at": Run.started_at,
    "finished_at": Run.finished_at,
    "duration": Run.seconds,
    "global_error": Run.global_error,
}
"""The run list's columns (``sort=global_error``, ``sort=-seed``); setting paths sort too."""


@dataclass
class RunQuery:
    experiment_id: int | None = None
    algorithm: str | None = None
    status: str | None = None
    seeds: list[int] = field(default_factory=list)
    iterations: int | None = None
    tag: str | None = None
    q: str | None = None
    sort: str = "id"
    settings: dict[str, str] = field(default_factory=dict)  # path -> value as sent


def _kind(path: str) -> str:
    """``int``, ``float`` or ``int-list`` filter; any other kind cannot."""
    if path in grids.TOP_LEVEL:
        return grids.setting_kind(RunSettings.model_fields[path].annotation)
    section, name = path.split(".", 1)
    return grids.setting_kind(grids.SECTIONS[section].model_fields[name].annotation)


def _setting(path: str) -> tuple[ColumnElement[Any], str]:
    try:
        grids.check_path(path)
    except grids.GridError:
        raise InvalidInput(
            f"{path}: not a query parameter of the run list nor a setting "
            "(settings filter as learner.gamma=1.2)"
        ) from None
    kind = _kind(path)
    element = Run.settings[tuple(path.split("."))]
    if kind == "int":
        return element.as_integer(), kind
    if kind == "float":
        return element.as_float(), kind
    if kind == "int-list":  # compared as minified JSON text (both databases' text of it)
        return func.replace(element.as_string(), " ", ""), kind
    raise InvalidInput(
        f"{path}: a {kind} setting; number settings and lists of integers filter, "
        "number settings sort"
    )


def _int_list(path: str, text: str) -> str:
    parts = [p for p in text.strip().strip("[]").replace(" ", "").split(",") if p]
    if not all(p.lstrip("-").isdigit() and len(p) < 10 for p in parts):
        raise InvalidInput(f"{path}: {text!r} is not a list of integers (like 0,1,2)")
    return json.dumps([int(p) for p in parts], separators=(",", ":"))


def _number(path: str, kind: str, text: str) -> float | int:
    try:
        value = json.loads(text)
    except ValueError:
        value = None
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and abs(value) <= 2**31 - 1  # what the columns hold
    if not ok or (kind == "int" and not float(value).is_integer()):
        raise InvalidInput(
            f"{path}: {text!r} is not a{'n integer' if kind == 'int' else ' finite number'}"
            " within the settings' range"
        )
    return int(value) if kind == "int" else float(value)


def contains_pattern(text: str) -> str:
    """A LIKE pattern (escape ``\\``) matching text containing ``text``, lower-cased."""
    escaped = text.lower().replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return f"%{escaped}%"


def conditions(query: RunQuery) -> list[ColumnElement[bool]]:
    for name, text in (("q", query.q), ("tag", query.tag), *query.settings.items()):
        if text and "\x00" in text:
            raise InvalidInput(f"{name}: must not contain the NUL character")
    out: list[ColumnElement[bool]] = []
    if query.experiment_id is not None:
        out.append(Run.experiment_id == query.experiment_id)
    if query.algorithm is not None:
        out.append(Run.algorithm == query.algorithm)
    if query.status is not None:
        out.append(Run.status == query.status)
    if query.seeds:
        out.append(Run.seed.in_(query.seeds))
    if query.iterations is not None:
        out.append(Run.iterations == query.iterations)
    if query.tag is not None:
        tagged = contains_pattern(json.dumps(query.tag))
        out.append(func.lower(cast(Run.tags, String)).like(tagged, escape="\\"))
    if query.q:
        pattern = contains_pattern(query.q)
        out.append(
            func.lower(func.coalesce(Run.name, "")).like(pattern, escape="\\")
            | func.lower(Run.notes).like(pattern, escape="\\")
            | func.lower(cast(Run.tags, String)).like(pattern, escape="\\")
            | Run.experiment_id.in_(
                select(Experiment.id).where(func.lower(Experiment.name).like(pattern, escape="\\"))
            )
        )
    for path, text in query.settings.items():
        element, kind = _setting(path)
        value = _int_list(path, text) if kind == "int-list" else _number(path, kind, text)
        out.append(element == value)
    return out


def order(sort: str) -> list[Any]:
    desc = sort.startswith("-")
    name = sort[1:] if desc else sort
    column = SORTABLE.get(name)
    if column is None:
        if "." not in name:
            raise InvalidInput(
                f"sort: {name!r} is not a column ({', '.join(SORTABLE)}) nor a setting path"
            )
        column, kind = _setting(name)
        if kind == "int-list":
            raise InvalidInput(f"sort: {name} is a list; only number settings sort")
    key = column.desc() if desc else column.asc()
    return [key.nulls_last(), Run.id.desc() if desc else Run.id.asc()]


def page(s: Session, query: RunQuery, offset: int, limit: int) -> tuple[list[Run], int]:
    where = conditions(query)
    ordering = order(query.sort)
    total = s.scalar(select(func.count()).select_from(Run).where(*where)) or 0
    rows = s.scalars(select(Run).where(*where).order_by(*ordering).offset(offset).limit(limit))
    return list(rows), int(total)
