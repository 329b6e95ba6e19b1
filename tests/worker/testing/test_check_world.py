"""``check_world`` passes on every installed world and fails, naming the check, on worlds that
break the contract: each broken world below is a small engine class of this module, named by its
declaration's ``implementation`` as a plugin's engine is."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel, Field

from worker.plugins import OutcomeSpace, PolicySpace, WorldDeclaration, WorldShape, registry
from worker.settings_types import FINITE, Real
from worker.testing import ConformanceError, check_world

HERE = __name__


@pytest.mark.parametrize("name", list(registry.worlds()))
def test_every_installed_world_conforms(name: str) -> None:
    check_world(registry.world(name))


class LineSettings(BaseModel):
    """A toy world's settings: how far one primitive moves."""

    model_config = FINITE

    step: Real = Field(0.5, gt=0, le=1)


def line_shape(settings: LineSettings) -> WorldShape:
    policy = PolicySpace(("dx", "lift"), (-1.0, -1.0), (1.0, 1.0), 6)
    spaces = (
        OutcomeSpace(0, "position", "position", ("x",), (-3.0,), (3.0,), 0),
        OutcomeSpace(
            1, "lifted", "where it was lifted", ("x", "height"), (-3.0, -1.0), (3.0, 1.0), 1
        ),
    )
    return WorldShape(policy, spaces)


def line_benchmark(settings: LineSettings) -> tuple[np.ndarray, ...]:
    return (np.linspace(-3, 3, 7)[:, None], np.array([[0.0, 0.5], [1.0, -0.5]]))


@dataclass(frozen=True)
class Result:
    outcomes: np.ndarray
    reached: np.ndarray


class Line:
    """A point on a line: each primitive moves it by ``step * dx``; a primitive with ``lift >
    0`` reaches the second space (where and how high); record k is after k + 1 primitives."""

    def __init__(self, settings: LineSettings) -> None:
        self.step = settings.step

    def execute(self, policy: np.ndarray) -> Any:
        policy = np.asarray(policy, dtype=float)
        n = policy.shape[0]
        outcomes = np.full((n, 3), np.nan)
        reached = np.zeros((n, 2), dtype=bool)
        x, lifted = 0.0, None
        for k, (dx, lift) in enumerate(policy):
            x = float(np.clip(x + self.step * dx, -3, 3))
            if lift > 0:
                lifted = (x, float(lift))
            outcomes[k, 0], reached[k, 0] = x, True
            if lifted is not None:
                outcomes[k, 1:], reached[k, 1] = lifted, True
        return Result(outcomes, reached)


LINE = WorldDeclaration(
    name="line",
    version="1.0",
    label="A point on a line",
    settings=LineSettings,
    shape=line_shape,
    benchmark=line_benchmark,
    implementation=f"{HERE}:Line",
    cpu_independent=True,
    features=frozenset({"sequences"}),
)


def test_a_conforming_toy_world_passes() -> None:
    check_world(LINE)


class Noisy(Line):
    """Outcomes with noise from an unseeded generator: not a function of the policy."""

    def execute(self, policy: np.ndarray) -> Any:
        r = super().execute(policy)
        return Result(
            r.outcomes + np.random.default_rng().normal(0, 1e-9, r.outcomes.shape), r.reached
        )


class Narrow(Line):
    """One outcome column short of the declared spaces."""

    def execute(self, policy: np.ndarray) -> Any:
        r = super().execute(policy)
        return Result(r.outcomes[:, :-1], r.reached)


class NanReached(Line):
    """The second space marked reached while its outcome is NaN."""

    def execute(self, policy: np.ndarray) -> Any:
        r = super().execute(policy)
        return Result(r.outcomes, np.ones_like(r.reached))


class Forgetful(Line):
    """Record k is not what the first k + 1 primitives give: the last primitive counts twice."""

    def execute(self, policy: np.ndarray) -> Any:
        r = super().execute(policy)
        out = r.outcomes.copy()
        out[-1, 0] = np.clip(out[-1, 0] + 0.01, -3, 3)
        return Result(out, r.reached)


@pytest.mark.parametrize(
    ("engine", "message"),
    [
        (
            "Noisy",
            r"world 'line': determinism: a 1-primitive policy executed again on the same engine",
        ),
        (
            "Narrow",
            r"world 'line': execute: a policy of 1 primitives gave outcomes of shape \(1, 2\)",
        ),
        (
            "NanReached",
            r"world 'line': execute: space 'lifted' is marked reached in record \d+ .* not finite",
        ),
        ("Forgetful", r"world 'line': sequences: record 0 of a 2-primitive policy differs"),
        ("Missing", r"world 'line': implementation: '.*:Missing' does not load \(AttributeError"),
    ],
)
def test_a_broken_engine_fails_naming_the_check(engine: str, message: str) -> None:
    with pytest.raises(ConformanceError, match=message):
        check_world(replace(LINE, implementation=f"{HERE}:{engine}"))


class Loose(BaseModel):
    """Settings that take anything: no bounds, unknown fields ignored."""

    step: Any = 0.5


class BadDefault(BaseModel):
    model_config = FINITE

    step: Real = Field(2.0, gt=0, le=1)


def _bent(shape: WorldShape, **policy: Any) -> WorldShape:
    return replace(shape, policy=replace(shape.policy, **policy))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"version": ""}, r"world 'line': version: must be a non-empty string"),
        ({"name": "a line"}, r"world 'a line': name: a name is 1-64 letters"),
        ({"analysis_spaces": (0, 2)}, r"world 'line': analysis_spaces: 2 is not a space \(0..1\)"),
        ({"claims": f"{HERE}:no_claims"}, r"world 'line': claims: '.*:no_claims' does not load"),
        ({"settings": Loose}, r"world 'line': settings: Loose.step accepts"),
        (
            {"settings": BadDefault},
            r"world 'line': settings: the defaults of BadDefault do not validate",
        ),
        (
            {"shape": lambda s: _bent(line_shape(s), lo=(1.0, -1.0))},
            r"world 'line': shape: policy: bounds need lo < hi",
        ),
        (
            {"shape": lambda s: _bent(line_shape(s), hi=(1.0,))},
            r"world 'line': shape: policy: 2 parameters but 2 lower and 1 upper bounds",
        ),
        (
            {
                "shape": lambda s: replace(
                    line_shape(s),
                    spaces=(line_shape(s).spaces[0], replace(line_shape(s).spaces[1], offset=0)),
                )
            },
            r"world 'line': shape: space 1 \('lifted'\) has offset 0, not 1",
        ),
        (
            {"benchmark": lambda s: (np.zeros((3, 1)),)},
            r"world 'line': benchmark: gives 1, not a tuple of 2 arrays",
        ),
        (
            {"benchmark": lambda s: (np.zeros((3, 1)), np.zeros((2, 3)))},
            r"world 'line': benchmark: space 'lifted': shape \(2, 3\), not \(m >= 1, 2\)",
        ),
        (
            {"benchmark": lambda s: (np.full((3, 1), 4.0), np.zeros((2, 2)))},
            r"world 'line': benchmark: space 'position': points outside its bounds",
        ),
    ],
)
def test_a_broken_declaration_fails_naming_the_field(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ConformanceError, match=message):
        check_world(replace(LINE, **changes))


def test_the_error_is_an_assertion_error() -> None:
    """A plugin author's test fails as a failed assertion, whatever runner they use."""
    assert issubclass(ConformanceError, AssertionError)
