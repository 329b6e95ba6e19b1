"""Run settings at the boundary: finite numbers only, no boolean taken for a number, the world's
settings limited to what it can run, and the two crashes CI found as regression tests.

(The DMP's stability bound itself: ``tests/worker/world/test_dmp_stability.py``.)
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import BaseModel, ValidationError

from worker import runner
from worker.learners.config import LearnerConfig
from worker.protocol import EpisodeBatch
from worker.settings import EvaluationConfig, RunSettings
from worker.world import World
from worker.world.config import WorldConfig
from worker.world.spaces import SPACES

PARTS: dict[str, type[BaseModel]] = {
    "learner": LearnerConfig,
    "world": WorldConfig,
    "evaluation": EvaluationConfig,
}


def _numeric_fields(kind: type) -> list[tuple[str, str]]:
    """(part, field) of every field of type ``kind`` (or a tuple of it), run settings included."""
    out = [("", f) for f in ("seed", "iterations")] if kind is int else []
    for part, model in PARTS.items():
        for name, info in model.model_fields.items():
            default = info.default
            values = default if isinstance(default, tuple) else (default,)
            if values and all(type(v) is kind for v in values):
                out.append((part, name))
    return out


def _with(part: str, field: str, value: object) -> dict[str, object]:
    data: dict[str, object] = {"algorithm": "IM-PB"}
    model = PARTS.get(part)
    if model is None:
        data[field] = value
        return data
    default = model.model_fields[field].default
    data[part] = {field: [value] * len(default) if isinstance(default, tuple) else value}
    return data


def _locs(exc: ValidationError) -> list[tuple[object, ...]]:
    return [tuple(e["loc"]) for e in exc.errors()]


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf"), "NaN", "Infinity"])
@pytest.mark.parametrize(("part", "field"), _numeric_fields(float))
def test_a_non_finite_number_is_refused_naming_its_field(part: str, field: str, value: object):
    with pytest.raises(ValidationError) as err:
        RunSettings.model_validate(_with(part, field, value))
    assert any(loc[:2] == (part, field) for loc in _locs(err.value)), _locs(err.value)
    assert "finite number" in str(err.value)


@pytest.mark.parametrize("value", [True, False])
@pytest.mark.parametrize(("part", "field"), _numeric_fields(int) + _numeric_fields(float))
def test_a_boolean_is_not_taken_for_a_number(part: str, field: str, value: bool) -> None:
    with pytest.raises(ValidationError) as err:
        RunSettings.model_validate(_with(part, field, value))
    want = (field,) if not part else (part, field)
    assert any(loc[: len(want)] == want for loc in _locs(err.value)), _locs(err.value)
    assert "a boolean is not a number" in str(err.value)


def test_iterations_true_is_refused_and_numbers_still_pass() -> None:
    with pytest.raises(ValidationError, match="iterations"):
        RunSettings.model_validate({"algorithm": "IM-PB", "iterations": True})
    s = RunSettings.model_validate(
        {"algorithm": "IM-PB", "iterations": 7, "seed": "3", "learner": {"gamma": 2}}
    )
    assert (s.iterations, s.seed, s.learner.gamma) == (7, 3, 2.0)
    assert _numeric_fields(int) and len(_numeric_fields(float)) > 20  # the lists are not empty


# -- the two crashes of CI (issue 10) ---------------------------------------------------------
CRASH = {"algorithm": "IM-PB", "world": {"dt": 1.0, "steps": 4}}


@pytest.mark.parametrize("iterations", [1, 2])
def test_the_ci_crash_settings_are_refused_naming_the_bound(iterations: int) -> None:
    """``world.dt = 1.0, world.steps = 4`` made the DMP diverge: the evaluation raised
    ``ValueError: outcomes_raw must be finite`` (1 iteration) and refinement ``AssertionError:
    refine needs an entry in space a`` (2 iterations). Now refused before any run."""
    with pytest.raises(ValidationError) as err:
        RunSettings.model_validate({**CRASH, "iterations": iterations})
    assert _locs(err.value) == [("world",)]
    assert "0 < a < 2 and 2a + b < 4" in str(err.value) and "a = dt*D/tau = 20" in str(err.value)


def _unchecked(iterations: int) -> RunSettings:
    """The crash settings with validation bypassed: what a world must survive anyway."""
    world = WorldConfig.model_construct(**{**WorldConfig().model_dump(), **CRASH["world"]})
    return RunSettings.model_construct(
        algorithm="IM-PB",
        seed=0,
        iterations=iterations,
        learner=LearnerConfig(),
        world=world,
        evaluation=EvaluationConfig(early=(0, 1), every=1, analysis_goals=20),
    )


def test_non_finite_outcomes_are_never_marked_reached() -> None:
    world = World(_unchecked(1).world)
    rng = np.random.default_rng(0)
    with np.errstate(all="ignore"):
        ex = world.execute(rng.uniform(-1, 1, (4, 13)))
    columns = np.repeat(ex.reached, [s.dim for s in SPACES], axis=1)
    assert np.isfinite(ex.outcomes[columns]).all()
    assert np.isnan(ex.outcomes[~columns]).all()
    assert not ex.reached.any()  # this world's DMP overflows: nothing is reached


@pytest.mark.parametrize("iterations", [1, 2, 6])
def test_the_ci_crash_settings_run_to_the_end_when_forced_through(iterations: int) -> None:
    """A world producing non-finite outcomes leaves the learner and the evaluation working."""
    batches: list[EpisodeBatch] = []
    with np.errstate(all="ignore"):
        out = runner.run(_unchecked(iterations), on_batch=batches.append)
    assert out.complete and out.iterations_done == iterations
    log = EpisodeBatch.concatenate(batches)
    assert len(log) == iterations and not np.isinf(log.outcomes).any()


# -- huge finite values (found by the exploring schemathesis run: a 500 from an OverflowError) ---
OVERFLOWED = [
    {"world": {"link_length": 1.77e308, "dt": 2.47e16, "tau": 3.36e307}},
    {"learner": {"local_noise": 4.27e16}, "world": {"grab_radius": 1.27e39, "tau": 3.05e307}},
]


@pytest.mark.parametrize("extra", OVERFLOWED)
def test_values_that_overflowed_the_validation_are_refused(extra: dict[str, object]) -> None:
    with pytest.raises(ValidationError) as err:
        RunSettings.model_validate({"algorithm": "IM-PB", **extra})
    assert all(loc and loc[0] == "world" for loc in _locs(err.value)), _locs(err.value)


@pytest.mark.parametrize(("part", "field"), [p for p in _numeric_fields(float) if p[0] != ""])
def test_a_huge_or_tiny_value_is_refused_or_runs(part: str, field: str) -> None:
    """Every float field at 1e300, at its upper bound if it has one (``LARGE``: 1e6), and
    1e-300: a ``ValidationError`` naming the field (or its part), or a run to the end."""
    model = PARTS[part]
    bound = next((m.le for m in model.model_fields[field].metadata if hasattr(m, "le")), None)
    for value in sorted({1e300, 1e-300, *([bound] if bound is not None else [])}):
        data = _with(part, field, value)
        data.update(iterations=6, evaluation={"early": [0, 3], "every": 3, "analysis_goals": 20})
        if part == "evaluation":
            data["evaluation"] = {**data["evaluation"], field: value}  # type: ignore[dict-item]
        try:
            settings = RunSettings.model_validate(data)
        except ValidationError as exc:
            assert all(loc[0] == part for loc in _locs(exc)), (field, value, _locs(exc))
            continue
        with np.errstate(all="ignore"):
            out = runner.run(settings)
        assert out.complete, (field, value)
