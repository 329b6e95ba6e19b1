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
from pydantic import TypeAdapter, ValidationError

from server.errors import Conflict, InvalidFields, InvalidInput
from server.schemas.workers import AnalysisIn, CurvesIn, ReadingIn, RegionIn
from worker.plugins.spaces import OutcomeSpace
from worker.protocol import (
    EXTRA_PREFIX,
    BatchLayout,
    Declared,
    EpisodeBatch,
    declared_arrays,
    layout_of,
)
from worker.settings import RunSettings, max_policy_size, run_shape

MEAN_RTOL = 1e-9  # the global error is the spaces' mean, up to rounding


def run_settings(settings: Mapping[str, Any]) -> RunSettings:
    """A stored run's settings (validated when the run was created)."""
    return RunSettings.model_validate(settings)


def read_batch(data: bytes, settings: RunSettings) -> EpisodeBatch:
    """An uploaded batch, its headers checked against the run before any array is allocated.

    Every member's declared dtype and shape (``worker.protocol.declared_arrays``) must be what a
    batch of this run has (``layout_of``: its world's widths, its learner's record fields), at
    most the run's iterations for records, at most ``max_policy_size`` primitives a record.
    Only then are the arrays read, so a hostile body costs the server about its own size, never
    what it claims to hold.
    """
    layout = layout_of(settings)
    try:
        declared = declared_arrays(data, layout)
    except ValueError as exc:
        raise InvalidInput(f"body: {exc}") from None
    check_declared(declared, settings, layout)
    try:
        return EpisodeBatch.from_bytes(data, layout)
    except ValueError as exc:
        raise InvalidInput(f"body: {exc}") from None


def check_declared(
    declared: Mapping[str, Declared], settings: RunSettings, layout: BatchLayout | None = None
) -> None:
    """Refuse declared arrays no batch of this run has (``InvalidInput`` naming the field)."""
    layout = layout_of(settings) if layout is None else layout
    for f, (dtype, want) in layout.members().items():
        d = declared[f]
        if d.dtype != dtype:
            raise InvalidInput(f"{f}: the batch's array must be {dtype}, not {d.dtype}")
        if len(d.shape) != 1 + len(want) or d.shape[1:] != want:
            if f == "policies" and len(d.shape) == 2:
                raise InvalidInput(
                    f"policies: a primitive of this run's world has {want[0]} parameters, the "
                    f"batch's have {d.shape[1]}"
                )
            if f == "outcomes" and len(d.shape) == 2:
                raise InvalidInput(
                    f"outcomes: this run's world has {want[0]} outcome components, the batch's "
                    f"rows have {d.shape[1]}"
                )
            shape = ", ".join(["records", *(str(n) for n in want)])
            raise InvalidInput(f"{f}: the batch's array has shape {d.shape}, not ({shape})")
    m = declared["iteration"].shape[0]
    if m > settings.iterations:
        raise InvalidInput(
            f"iteration: the batch declares {m} records, this run has {settings.iterations} "
            "iterations"
        )
    per_record = [*EpisodeBatch.RECORD_FIELDS, *(EXTRA_PREFIX + n for n in layout.field_names)]
    for f in per_record:
        if declared[f].shape[0] != m:
            raise InvalidInput(f"{f}: the batch declares {declared[f].shape[0]} rows, not {m}")
    rows = declared["policies"].shape[0]
    most = max_policy_size(settings)
    if rows > m * most:
        raise InvalidInput(
            f"policies: the batch declares {rows} primitives for its {m} records, and this "
            f"run's max_policy_size is {most}"
        )
    if declared["outcomes"].shape[0] != rows:
        raise InvalidInput(
            f"outcomes: the batch declares {declared['outcomes'].shape[0]} rows, its policies "
            f"{rows}"
        )


def check_batch(batch: EpisodeBatch, settings: RunSettings, stored: int) -> None:
    """Refuse a batch that is not records ``stored + 1, stored + 2, ...`` of this run.

    ``InvalidInput`` for content no run of these settings could make; ``Conflict`` for records
    that overlap the stored log or leave a gap after it (each iteration is stored exactly once).
    """
    _check_iterations(batch, settings.iterations, stored)
    shape = run_shape(settings)
    spaces = shape.spaces
    width = shape.policy.size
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
    cap = max_policy_size(settings)
    if int(batch.sizes.max()) > cap:
        raise InvalidInput(
            f"sizes: iteration {_iteration_of_record(batch, batch.sizes > cap)} has a policy of "
            f"{int(batch.sizes.max())} primitives, this run's max_policy_size is {cap}"
        )
    lo, hi = np.asarray(shape.policy.lo, float), np.asarray(shape.policy.hi, float)
    inside = (batch.policies >= lo) & (batch.policies <= hi)  # False for NaN too
    if not inside.all():
        row = int(np.argmax(~inside.all(axis=1)))
        bounds = (
            "[-1, 1]"
            if (lo == -1).all() and (hi == 1).all()
            else "the bounds of the world's policy space"
        )
        raise InvalidInput(
            f"policies: iteration {_iteration_of_row(batch, row)} has a parameter that is not a "
            f"finite number in {bounds}"
        )
    _check_outcomes(batch, spaces)
    _check_goals(batch, spaces, shape.goal_width)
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


def _check_goals(batch: EpisodeBatch, spaces: Sequence[OutcomeSpace], width: int) -> None:
    dims = np.array([s.dim for s in spaces] + [0])  # index -1 (no goal): no component
    want = np.arange(width)[None, :] < dims[batch.goal_space.astype(np.int64)][:, None]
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
    check_space_keys(f"{field}.spaces", list(curves["spaces"]), run_shape(settings).spaces)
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
    spaces = run_shape(settings).spaces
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


Loc = tuple[str | int, ...]


def _fields(loc: Loc, exc: ValidationError) -> InvalidFields:
    return InvalidFields(
        [
            {"loc": [*loc, *e["loc"]], "msg": e["msg"], "type": e["type"]}
            for e in exc.errors(include_url=False, include_input=False)
        ]
    )


def _invalid(loc: Loc, msg: str) -> InvalidFields:
    return InvalidFields([{"loc": list(loc), "msg": msg, "type": "value_error"}])


def check_analysis(analysis: Any, settings: RunSettings, loc: Loc = ("analysis",)) -> None:
    """A complete run's analysis (``worker.runner.RunOutput.analysis``), or ``{}`` for none:
    histograms of the world's spaces, sizes within ``1..max_policy_size``, and counts that are
    the analysis' goals (a space without entries counts none). ``InvalidFields`` otherwise."""
    if analysis == {}:
        return
    try:
        parsed = AnalysisIn.model_validate(analysis)
    except ValidationError as exc:
        raise _fields(loc, exc) from None
    names = [sp.name for sp in run_shape(settings).spaces]
    cap = max_policy_size(settings)
    readings: list[tuple[Loc, ReadingIn]] = [(loc, parsed)]
    readings += [((*loc, "readings", k), r) for k, r in enumerate(parsed.readings)]
    for where, reading in readings:
        for name, h in reading.spaces.items():
            at = (*where, "spaces", name)
            if name not in names:
                raise _invalid(at, f"not one of this run's spaces ({', '.join(names)})")
            if h.sizes and h.sizes[-1] > cap:
                raise _invalid(
                    (*at, "sizes"),
                    f"size {h.sizes[-1]} is over this run's max_policy_size ({cap})",
                )
            total = sum(h.counts)
            if total not in (0, reading.goals):
                raise _invalid(
                    (*at, "counts"),
                    f"the counts sum to {total}, not the analysis' {reading.goals} goals (nor 0, "
                    "a space without entries)",
                )


_REGIONS = TypeAdapter(list[RegionIn])


def check_regions(regions: Any, settings: RunSettings, loc: Loc = ("regions",)) -> None:
    """A complete run's interest regions: per space of the world, its leaves with bounds of the
    space's dimension (``lo <= hi``), at most one leaf per primitive the run executed."""
    if not isinstance(regions, dict):
        raise _invalid(loc, "an object keyed by the run's spaces")
    spaces = {sp.name: sp for sp in run_shape(settings).spaces}
    bound = settings.iterations * max_policy_size(settings) + 1
    for name, leaves in regions.items():
        at = (*loc, name)
        if name not in spaces:
            raise _invalid(at, f"not one of this run's spaces ({', '.join(spaces)})")
        if isinstance(leaves, list) and len(leaves) > bound:
            raise _invalid(at, f"{len(leaves)} regions, more than this run can make ({bound})")
        try:
            parsed = _REGIONS.validate_python(leaves)
        except ValidationError as exc:
            raise _fields(at, exc) from None
        dim = spaces[name].dim
        for k, leaf in enumerate(parsed):
            if len(leaf.lo) != dim or len(leaf.hi) != dim:
                raise _invalid((*at, k), f"lo and hi have {dim} components in {name}")
            if any(a > b for a, b in zip(leaf.lo, leaf.hi, strict=True)):
                raise _invalid((*at, k), "lo must not exceed hi")


def stored_problem(
    settings: Any,
    *,
    curves: Any = None,
    analysis: Any = None,
    regions: Any = None,
    check: tuple[str, ...] = (),
) -> str | None:
    """Why a stored result (a finished run's ``curves``, ``analysis`` and/or ``regions``, named
    in ``check``) fails what a completion is checked against, or None if it passes.

    The views skip such a result (stored before these checks, or written by hand) and say so,
    rather than answer 500 for every later reader."""
    try:
        rs = run_settings(settings)
    except ValidationError:
        # Settings stored before a world check existed (e.g. ``world.D = 0``): the results' checks
        # read the world's spaces only, whose names and dimensions no world setting changes.
        try:
            rs = run_settings({**settings, "world": {}})
        except (ValidationError, TypeError):
            return "settings: the run's stored settings are not valid run settings"
    try:
        if "curves" in check:
            try:
                parsed = CurvesIn.model_validate(curves)
            except ValidationError as exc:
                raise _fields(("curves",), exc) from None
            check_curves("curves", parsed.model_dump(by_alias=True), rs, None)
        if "analysis" in check:
            check_analysis(analysis, rs)
        if "regions" in check:
            check_regions(regions, rs)
    except InvalidInput as exc:
        return exc.message[:300]
    return None
