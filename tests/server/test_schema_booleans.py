"""The server's own request schemas refuse a boolean where they take a number, as the run
settings do (JSON's ``true`` is not the integer 1): an experiment's seeds and iterations, a
run's or an experiment's ``max_attempts``, an extension's seeds."""

from __future__ import annotations

import pydantic
import pytest

from server.schemas.experiments import ExperimentCreate, ExperimentExtend
from server.schemas.runs import RunCreate

BASE = {"name": "x", "algorithms": ["IM-PB"], "seeds": [0]}


@pytest.mark.parametrize(
    ("model", "body", "where"),
    [
        (ExperimentCreate, {**BASE, "seeds": [True]}, ("seeds", 0)),
        (ExperimentCreate, {**BASE, "max_attempts": True}, ("max_attempts",)),
        (ExperimentCreate, {**BASE, "settings": {"iterations": False}}, ("settings", "iterations")),
        (ExperimentExtend, {"seeds": [1, True]}, ("seeds", 1)),
        (RunCreate, {"settings": {"algorithm": "IM-PB"}, "max_attempts": True}, ("max_attempts",)),
    ],
)
def test_a_boolean_is_not_taken_for_a_number(model: type, body: dict, where: tuple) -> None:
    with pytest.raises(pydantic.ValidationError) as err:
        model.model_validate(body)
    assert err.value.errors()[0]["loc"] == where
    assert "boolean" in err.value.errors()[0]["msg"]


def test_numbers_and_numeric_strings_still_pass() -> None:
    got = ExperimentCreate.model_validate({**BASE, "seeds": [0, "1"], "max_attempts": 2})
    assert got.seeds == [0, 1] and got.max_attempts == 2
