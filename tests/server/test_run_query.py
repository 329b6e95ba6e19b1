"""The run list's setting filters for the kinds no setting has yet (a choice among names, true or
false): the query is generic over ``worker.grid.setting_kind``, so a setting added later (such as
a choice of progress measure) filters and sorts without a change here. A stand-in learner
section with such fields is put in place; runs carry them in their stored settings. On SQLite
and PostgreSQL."""

from __future__ import annotations

from typing import Literal

import pytest
from sqlalchemy import update

from server.db.models import Run
from server.db.session import Database
from server.errors import InvalidInput
from server.stores import run_query
from server.stores import runs as store
from worker import grid as grids
from worker.learners.config import LearnerConfig
from worker.settings import RunSettings


class _WithChoices(LearnerConfig):
    measure: Literal["memory", "sgim-acts"] = "sgim-acts"
    greedy: bool = False


@pytest.fixture
def runs(db: Database, monkeypatch: pytest.MonkeyPatch) -> list[int]:
    ids = []
    for i, (measure, greedy) in enumerate(
        [("memory", True), ("sgim-acts", False), ("memory", False)]
    ):
        run = store.create_run(db, RunSettings(algorithm="IM-PB", seed=i), None, 1)
        with db.transaction() as s:
            stored = dict(s.get(Run, run.id).settings)
            stored["learner"] = {**stored["learner"], "measure": measure, "greedy": greedy}
            s.execute(update(Run).where(Run.id == run.id).values(settings=stored))
        ids.append(run.id)
    installed = grids.section_models
    monkeypatch.setattr(
        grids,
        "section_models",
        lambda section: [_WithChoices] if section == "learner" else installed(section),
    )
    return ids


def _ids(db: Database, **kw: object) -> list[int]:
    with db.transaction(write=False) as s:
        rows, total = run_query.page(s, run_query.RunQuery(**kw), 0, 100)  # type: ignore[arg-type]
    assert total == len(rows)
    return [r.id for r in rows]


def test_a_choice_and_a_flag_filter_and_sort(db: Database, runs: list[int]) -> None:
    a, b, c = runs
    assert _ids(db, settings={"learner.measure": "memory"}) == [a, c]
    assert _ids(db, settings={"learner.measure": "sgim-acts"}) == [b]
    assert _ids(db, settings={"learner.greedy": "true"}) == [a]
    assert _ids(db, settings={"learner.greedy": "False", "learner.measure": "memory"}) == [c]
    assert _ids(db, sort="learner.measure") == [a, c, b]
    assert _ids(db, sort="-learner.greedy") == [a, c, b]  # ties by id, down too


@pytest.mark.parametrize(
    ("given", "word"),
    [
        ({"learner.measure": "novelty"}, "memory, sgim-acts"),
        ({"learner.greedy": "yes"}, "true or false"),
    ],
)
def test_a_value_not_of_the_kind_is_refused(
    db: Database, runs: list[int], given: dict[str, str], word: str
) -> None:
    with pytest.raises(InvalidInput, match=word):
        _ids(db, settings=given)
