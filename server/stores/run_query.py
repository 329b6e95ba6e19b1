"""The run list's query: filters (experiment, algorithm, status, seed, tag, any setting), a
search over names, tags and notes, a sort on any column or setting, and a page with its total.

Settings are filtered and sorted inside the database through JSON paths (SQLite's
``json_extract``, PostgreSQL's ``#>>``), so a page of a 100,000-run table costs one indexed scan,
not a Python pass. Numbers compare as numbers: ``learner.gamma=1.2`` matches the stored ``1.2``;
a list setting compares as the whole list, item by item (``world.reset_angles=[0,0.5,1]``), and
cannot be a sort. Tags are searched as the text they decode to (the JSON column may hold
``\\u`` escapes), case-insensitively in Unicode on both databases.
"""

from __future__ import annotations

import json
import math
import typing
from dataclasses import dataclass, field
from typing import Annotated, Any

from sqlalchemy import and_, func, literal, or_, select
from sqlalchemy.orm import Session
from sqlalchemy.sql.elements import ColumnElement

from server.db.models import Experiment, Run
from server.errors import InvalidInput
from worker import grid as grids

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
MAX_LIST = 1_000
"""Items a list filter may hold (the settings' lists are short)."""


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


def _annotation(path: str) -> Any:
    info = grids.field_info(path)
    return None if info is None else info.annotation


def _checked(path: str) -> str:
    """The setting's kind (``worker.grid.setting_kind``); a path that is no setting answers 422."""
    try:
        grids.check_path(path)
    except grids.GridError:
        raise InvalidInput(
            f"{path}: not a query parameter of the run list nor a setting "
            "(settings filter as learner.gamma=1.2)"
        ) from None
    return grids.setting_kind(_annotation(path))


def _scalar(element: Any, kind: str) -> ColumnElement[Any]:
    if kind == "int":
        return element.as_integer()
    if kind == "float":
        return element.as_float()
    if kind == "bool":
        return element.as_boolean()
    return element.as_string()


def _sort_key(path: str) -> ColumnElement[Any]:
    kind = _checked(path)
    if kind.endswith("-list"):
        raise InvalidInput(
            f"sort: {path} is a list setting, and a list cannot be sorted "
            f"(filter it by the whole list instead: {path}=[...])"
        )
    return _scalar(Run.settings[tuple(path.split("."))], kind)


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


def _boolean(path: str, text: str) -> bool:
    if text.strip().lower() not in ("true", "false"):
        raise InvalidInput(f"{path}: {text!r} is not true or false")
    return text.strip().lower() == "true"


def _text(path: str, text: str) -> str:
    annotation = _annotation(path)
    while typing.get_origin(annotation) is Annotated:
        annotation = typing.get_args(annotation)[0]
    allowed = [a for a in typing.get_args(annotation) if isinstance(a, str)]
    if typing.get_origin(annotation) is typing.Literal and text not in allowed:
        raise InvalidInput(f"{path}: {text!r} is not one of {', '.join(allowed)}")
    return text


def _list(path: str, kind: str, text: str) -> list[float | int]:
    """``[0, 0.5, 1]`` or ``0,0.5,1`` (``[]`` the empty list): the whole list, in order."""
    inner = text.strip()
    if inner.startswith("[") and inner.endswith("]"):
        inner = inner[1:-1]
    parts = [p.strip() for p in inner.split(",")] if inner.strip() else []
    item = "int" if kind == "int-list" else "float"
    refused = InvalidInput(
        f"{path}: {text!r} is not a list of {'integers' if item == 'int' else 'numbers'} "
        "(write the whole list, like [0, 0.5, 1] or 0,0.5,1; [] for the empty list)"
    )
    if len(parts) > MAX_LIST or not all(parts):
        raise refused
    try:
        return [_number(path, item, p) for p in parts]
    except InvalidInput:
        raise refused from None


def _setting_condition(path: str, text: str) -> ColumnElement[bool]:
    """``path`` equals the value ``text`` writes: a number as a number (``1`` matches ``1.0``),
    a list as the whole list (each item in its place, and no item after the last)."""
    kind = _checked(path)
    keys = tuple(path.split("."))
    element = Run.settings[keys]
    if kind.endswith("-list"):
        values = _list(path, kind, text)
        item = "int" if kind == "int-list" else "float"
        parts = [element.as_string().is_not(None)]
        parts += [_scalar(Run.settings[(*keys, i)], item) == v for i, v in enumerate(values)]
        parts.append(Run.settings[(*keys, len(values))].as_string().is_(None))
        return and_(*parts)
    if kind in ("int", "float"):
        return _scalar(element, kind) == _number(path, kind, text)
    if kind == "bool":
        return _scalar(element, kind) == _boolean(path, text)
    return _scalar(element, kind) == _text(path, text)


def contains_pattern(text: str) -> str:
    """A LIKE pattern (escape ``\\``) matching text containing ``text``, lower-cased."""
    escaped = text.lower().replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return f"%{escaped}%"


def fold(column: Any, dialect: str) -> ColumnElement[str]:
    """``column`` lower-cased as Python lower-cases the query (SQLite's own ``lower`` folds
    ASCII only: ``impb_lower`` is Python's, registered on each connection by the engine)."""
    return func.impb_lower(column) if dialect == "sqlite" else func.lower(column)


def _tag_rows(tags: Any, dialect: str) -> Any:
    """A JSON list of tags as rows of text, decoded from their JSON (where ``Lärm`` may be
    stored as ``L\\u00e4rm``), so a tag is compared as the text it is."""
    if dialect == "sqlite":
        return func.json_each(tags).table_valued("value")
    return func.json_array_elements_text(tags).table_valued("value")


def has_tag(tags: Any, dialect: str, test: Any) -> ColumnElement[bool]:
    """Whether one of the tags of the JSON list ``tags`` passes ``test`` (a column -> condition)."""
    rows = _tag_rows(tags, dialect)
    return select(literal(1)).select_from(rows).where(test(rows.c.value)).exists()


def tagged(tags: Any, dialect: str, tag: str) -> ColumnElement[bool]:
    """``tag`` is one of the tags, whole (case aside)."""
    return has_tag(tags, dialect, lambda value: fold(value, dialect) == tag.lower())


def search(texts: list[Any], tags: Any, dialect: str, q: str) -> ColumnElement[bool]:
    """``q`` in one of the text columns or one of the tags (a JSON list column, or None), case
    aside (LIKE's wildcards are literal)."""
    pattern = contains_pattern(q)
    like = lambda column: fold(column, dialect).like(pattern, escape="\\")  # noqa: E731
    found = [like(t) for t in texts]
    return or_(*found, *([has_tag(tags, dialect, like)] if tags is not None else []))


def conditions(query: RunQuery, dialect: str = "sqlite") -> list[ColumnElement[bool]]:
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
        out.append(tagged(Run.tags, dialect, query.tag))
    if query.q:
        named = search([Experiment.name], None, dialect, query.q)
        out.append(
            search([func.coalesce(Run.name, ""), Run.notes], Run.tags, dialect, query.q)
            | Run.experiment_id.in_(select(Experiment.id).where(named))
        )
    for path, text in query.settings.items():
        out.append(_setting_condition(path, text))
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
        column = _sort_key(name)
    key = column.desc() if desc else column.asc()
    return [key.nulls_last(), Run.id.desc() if desc else Run.id.asc()]


def page(s: Session, query: RunQuery, offset: int, limit: int) -> tuple[list[Run], int]:
    where = conditions(query, s.get_bind().dialect.name)
    ordering = order(query.sort)
    total = s.scalar(select(func.count()).select_from(Run).where(*where)) or 0
    rows = s.scalars(select(Run).where(*where).order_by(*ordering).offset(offset).limit(limit))
    return list(rows), int(total)
