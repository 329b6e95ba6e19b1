"""Which design a study's cells follow: the declared one, else the shape of the cells; and the
defaults read from the experiment's shared settings."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pytest

from worker.experiment.study_design import (
    DesignError,
    base_cell,
    base_values,
    design_of,
    varied,
)
from worker.grid import DESIGNS

BASE = {"learner.a": 1, "learner.b": "x"}


@dataclass(frozen=True)
class R:
    algorithm: str
    cell: tuple[tuple[str, Any], ...]


def cells(*values: tuple[int, str]) -> list[R]:
    return [R("IM-PB", (("learner.a", a), ("learner.b", b))) for a, b in values]


def test_every_combination_is_factorial() -> None:
    runs = cells((1, "x"), (2, "x"), (1, "y"), (2, "y"))
    assert design_of({}, runs, BASE) == "factorial"


def test_each_setting_alone_from_the_default_is_one_at_a_time() -> None:
    runs = cells((1, "x"), (2, "x"), (3, "x"), (1, "y"))
    assert design_of({}, runs, BASE) == "one-at-a-time"
    assert varied(runs[1].cell, BASE) == (("learner.a", 2),)
    assert base_cell(runs[3].cell, BASE) == runs[0].cell


def test_the_declared_design_wins_and_an_unknown_one_is_refused() -> None:
    runs = cells((1, "x"), (2, "x"))
    assert design_of({"design": "one-at-a-time"}, runs, BASE) == "one-at-a-time"
    with pytest.raises(DesignError, match="design 'other'"):
        design_of({"design": "other"}, runs, BASE)


def test_cells_of_neither_shape_are_refused() -> None:
    runs = cells((1, "x"), (2, "y"), (3, "x"))  # two settings changed at once, not every pair
    with pytest.raises(DesignError, match="neither"):
        design_of({}, runs, BASE)
    with pytest.raises(DesignError, match="neither"):
        design_of({}, cells((1, "x"), (2, "x"), (1, "y")), None)  # no defaults known


def test_the_defaults_are_the_shared_settings_values() -> None:
    info = {"settings": {"learner": {"a": 1, "b": "x", "c": 0}}}
    assert base_values(info, ["learner.a", "learner.b"]) == BASE
    with pytest.raises(DesignError, match=r"no value at 'learner\.d'"):
        base_values(info, ["learner.d"])


def test_every_design_an_experiment_may_declare_is_read() -> None:
    """An experiment's grid design (``worker.grid``) is the study's factorial one."""
    runs = cells((1, "x"), (2, "x"))
    for declared in DESIGNS:
        assert design_of({"design": declared}, runs, BASE) in ("factorial", "one-at-a-time")
    assert design_of({"design": "grid"}, runs, BASE) == "factorial"


def test_without_a_grid_the_one_cell_per_algorithm_is_one_at_a_time() -> None:
    runs = [R("IM-PB", ()), R("Random-PB", ())]
    assert design_of({"design": "grid"}, runs, {}) == "one-at-a-time"
