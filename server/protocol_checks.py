"""What a run's worker may store, checked against the run's own settings before it is stored.

The worker API's schemas (``server.schemas.workers``) check what needs no run: finite numbers,
lists of equal lengths. What depends on the run is checked here: iteration numbers within the
run's length and continuing the stored log, policy and outcome widths of the run's world, the
world's space names, the run's evaluation schedule. Everything the dashboard, the exports and the
aggregates later read is thereby what a real run would produce: a clumsy or hostile worker token
gets a 422 (or a 409 for a log it does not continue) instead of storing numbers that made the
choices endpoint allocate petabytes, the NPZ export fail on mixed widths, or the NDJSON export
write a bare NaN.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from server.errors import Conflict, InvalidInput
from worker.protocol import GOAL_WIDTH, EpisodeBatch
from worker.settings import RunSettings
from worker.world.spaces import OutcomeSpace, outcome_spaces

MEAN_RTOL = 1e-9  # the global error is the spaces' mean, up to rounding


def run_settings(settings: Mapping[str, Any]) -> RunSettings:
    """A stored run's settings (validated when the run was created)."""
    return RunSettings.model_validate(settings)


def check_batch(batch: EpisodeBatch, settings: RunSettings, stored: int) -> None:
    """Refuse a batch that is not records ``stored + 1, stored + 2, ...`` of this run.

    ``InvalidInput`` for content no run of these settings could make; ``Conflict`` for records
    that overlap the stored log or leave a gap after it (each iteration is stored exactly once).
    """
    _check_iterations(batch, settings.iterations, stored)
    spaces = outcome_spaces(settings.world)
    width = settings.world.primitive_size
    if batch.policies.shape[1] != width:
        raise InvalidInput(
            f"policies: a primitive of this run's world has {width} parameters, the batch's "
            f"have {batch.policies.shape[1]}"
        )
    total = sum(s.dim for s in spaces)
    if batch.outcomes.shape[1] != total:
        raise InvalidInput(
            f"outcomes: this run's world has {total} outcome components, the batch's rows "
            f"have {batch.outcomes.shape[1]}"
        )
    cap = settings.learner.max_policy_size
    if int(batch.sizes.max()) > cap:
        raise InvalidInput(
            f"sizes: iteration {_iteration_of_record(batch, batch.sizes > cap)} has a policy of "
            f"{int(batch.sizes.max())} primitives, this run's max_policy_size is {cap}"
        )
    if not (np.abs(batch.policies) <= 1.0).all():  # False for NaN too
        row = int(np.argmax(~(np.abs(batch.policies) <= 1.0).all(axis=1)))
        raise InvalidInput(
            f"policies: iteration {_iteration_of_row(batch, row)} has a parameter that is not a "
            "finite number in [-1, 1]"
        )
    _check_outcomes(batch, spaces)
    _check_goals(batch, spaces)
    if np.isinf(batch.proc_subtasks).any():
        raise InvalidInput(
            f"proc_subtasks: iteration "
            f"{_iteration_of_record(batch, np.isinf(batch.proc_subtasks).any(axis=(1, 2)))} "
            "has an infinite subtask (finite numbers, NaN padding)"
        )
    half = (batch.proc_spaces[:, 0] < 0) != (batch.proc_spaces[:, 1] < 0)
    if half.any():
        raise InvalidInput(
            f"proc_spaces: iteration {_iteration_of_record(batch, half)} names one space of its "
            "procedure (a procedure has two, or none)"
        )


def _check_iterations(batch: EpisodeBatch, iterations: int, stored: int) -> None:
    it = batch.iteration
    first, last = int(it[0]), int(it[-1])
    if not np.array_equal(it, np.arange(first, first + len(batch))):
        raise InvalidInput(
            "iteration: a batch holds consecutive iterations, each once (this one goes "
            f"{_short([int(v) for v in it[:9]])})"
        )
    if first < 1 or last > iterations:
        raise InvalidInput(
            f"iteration: records {first}..{last} are outside this run's iterations 1..{iterations}"
        )
    if first <= stored:
        raise Conflict(
            f"iteration: records {first}..{last} overlap the stored log (iterations 1..{stored}): "
            "each iteration is stored once"
        )
    if first != stored + 1:
        raise Conflict(
            f"iteration: records {first}..{last} leave a gap: the stored log ends at iteration "
            f"{stored}, so iteration {stored + 1} comes next"
        )


def _check_outcomes(batch: EpisodeBatch, spaces: Sequence[OutcomeSpace]) -> None:
    out = batch.outcomes
    if np.isinf(out).any():
        row = int(np.argmax(np.isinf(out).any(axis=1)))
        raise InvalidInput(
            f"outcomes: iteration {_iteration_of_row(batch, row)} has an infinite value (finite "
            "numbers, or NaN for a space not reached)"
        )
    for sp in spaces:
        nan = np.isnan(out[:, sp.slice])
        partly = nan.any(axis=1) & ~nan.all(axis=1)
        if partly.any():
            row = int(np.argmax(partly))
            raise InvalidInput(
                f"outcomes: iteration {_iteration_of_row(batch, row)} reaches {sp.name} only in "
                "part (a space is reached, all its components finite, or not, all NaN)"
            )


def _check_goals(batch: EpisodeBatch, spaces: Sequence[OutcomeSpace]) -> None:
    dims = np.array([s.dim for s in spaces] + [0])  # index -1 (no goal): no component
    want = np.arange(GOAL_WIDTH)[None, :] < dims[batch.goal_space.astype(np.int64)][:, None]
    goal = batch.goal
    bad = (want & ~np.isfinite(goal)) | (~want & ~np.isnan(goal))
    if bad.any():
        rows = bad.any(axis=1)
        i = int(np.argmax(rows))
        code = int(batch.goal_space[i])
        what = "no goal (all NaN)" if code < 0 else f"{dims[code]} finite components (then NaN)"
        raise InvalidInput(
            f"goal: iteration {int(batch.iteration[i])}'s goal must have {what} for its goal "
            f"space {spaces[code].name if code >= 0 else 'none'}"
        )


def _iteration_of_row(batch: EpisodeBatch, row: int) -> int:
    """The iteration of primitive row ``row`` of ``policies``/``outcomes``."""
    return int(batch.iteration[int(np.searchsorted(batch.offsets, row, side="right")) - 1])


def _iteration_of_record(batch: EpisodeBatch, mask: np.ndarray) -> int:
    return int(batch.iteration[int(np.argmax(mask))])


def check_space_keys(field: str, keys: Sequence[str], spaces: Sequence[OutcomeSpace]) -> None:
    want = [s.name for s in spaces]
    if sorted(keys) != sorted(want):
        missing = [n for n in want if n not in keys]
        extra = [k for k in keys if k not in want]
        parts = []
        if missing:
            parts.append(f"missing {', '.join(missing)}")
        if extra:
            parts.append(f"unknown {', '.join(repr(k)[:40] for k in extra[:5])}")
        raise InvalidInput(
            f"{field}: keyed by this run's spaces ({', '.join(want)}): {'; '.join(parts)}"
        )


def check_curves(field: str, curves: Mapping[str, Any], settings: RunSettings, upto: int | None):
    """Curves keyed by the run's spaces, on its evaluation schedule.

    ``upto`` None: a complete run's, the whole schedule. Otherwise a running run's: the schedule
    points up to iteration ``upto``, the point at ``upto`` itself being optional (a worker may
    report the iteration before it has evaluated it)."""
    check_space_keys(f"{field}.spaces", list(curves["spaces"]), outcome_spaces(settings.world))
    schedule = settings.evaluation.schedule(settings.iterations)
    got = list(curves["iterations"])
    if upto is None:
        if got != schedule:
            raise InvalidInput(
                f"{field}.iterations: a complete run's curves have its whole evaluation "
                f"schedule ({_short(schedule)}), not {_short(got)}"
            )
        return
    done = [t for t in schedule if t <= upto]
    if got != done and got != [t for t in done if t < upto]:
        raise InvalidInput(
            f"{field}.iterations: at iteration {upto} the curves have the evaluation schedule's "
            f"points up to it ({_short(done)}), not {_short(got)}"
        )


def check_progress(
    settings: RunSettings,
    current: int,
    *,
    iteration: int | None,
    errors: Mapping[str, float] | None,
    global_error: float | None,
    curves: Mapping[str, Any] | None,
) -> None:
    """A heartbeat's progress: within the run, not going backwards, keyed by its spaces."""
    if iteration is not None:
        if iteration > settings.iterations:
            raise InvalidInput(
                f"iteration: {iteration} is beyond this run's {settings.iterations} iterations"
            )
        if iteration < current:
            raise Conflict(
                f"iteration: {iteration} goes backwards (this attempt reported {current} already)"
            )
    spaces = outcome_spaces(settings.world)
    if errors is not None:
        check_space_keys("errors", list(errors), spaces)
        if global_error is not None:
            mean = float(np.mean([errors[s.name] for s in spaces]))
            if not np.isclose(global_error, mean, rtol=MEAN_RTOL, atol=0.0):
                raise InvalidInput(
                    f"global_error: {global_error!r} is not the mean of errors ({mean!r})"
                )
    if curves is not None:
        if iteration is None:
            raise InvalidInput("curves: sent without the iteration they reach")
        check_curves("curves", curves, settings, iteration)


def _short(points: Sequence[int]) -> str:
    items = [str(p) for p in points]
    return "[" + (", ".join(items) if len(items) <= 8 else ", ".join(items[:8]) + ", ...") + "]"
