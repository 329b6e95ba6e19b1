"""Grids over settings: an experiment is algorithms x grid cells x seeds.

A grid maps a setting's dotted path (``learner.gamma``, ``world.grab_radius``, ``iterations``) to
the values it takes; its cells are the product of those lists. Each algorithm reads only some of
the learner's settings (``worker.settings.LEARNER_READS``): cells that differ only in
settings an algorithm does not read are one run for that algorithm, not duplicates. So an
algorithm's *cell* holds only the grid's paths it reads, and the number of runs is, summed over
algorithms, the number of cells of the paths it reads, times the seeds.

An experiment's *design* says which cells its grid has (docs/grids.md): ``"grid"``, the product
of the value lists, or ``"one-at-a-time"``, the *base* cell (every path at its first value) and,
for each path, each of its other values with every other path at its first value.

The whole grid is validated before anything is queued: every cell must be a valid ``RunSettings``
and pass the cross-field checks a run would otherwise fail at its end (``cross_check``). Both the
server and ``impb sweep`` (no server) use this module; it holds settings logic only (no learner
code), so the server may import it.
"""

from __future__ import annotations

import itertools
import json
import math
import typing
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import BaseModel, TypeAdapter, ValidationError
from pydantic.fields import FieldInfo

from worker.plugins import registry
from worker.settings import EvaluationConfig, RunSettings

MAX_RUNS = 10_000
"""Runs an experiment may hold (after removing the cells an algorithm does not tell apart)."""
MAX_CELLS = 10_000
"""Cells a grid may have: each is validated before anything is queued."""
MAX_VALUES = 1_000
"""Values one path may take."""

SECTION_NAMES = ("learner", "world", "evaluation")
TOP_LEVEL = ("iterations",)


def section_models(section: str) -> list[type[BaseModel]]:
    """The settings models a section's paths may belong to: every installed learner's (or
    world's) own, in the registry's order, without repeats (the paper's four share one)."""
    if section == "evaluation":
        return [EvaluationConfig]
    if section == "learner":
        models = [d.settings for d in registry.learners().values()]
    elif section == "world":
        models = [d.settings for d in registry.worlds().values()]
    else:
        return []
    return list(dict.fromkeys(models))


def field_info(path: str) -> FieldInfo | None:
    """The field a path names (the first installed plugin's model that has it), else None."""
    if path in TOP_LEVEL:
        return RunSettings.model_fields[path]
    section, _, name = path.partition(".")
    for model in section_models(section):
        if name in model.model_fields:
            return model.model_fields[name]
    return None


Grid = dict[str, list[Any]]
Cell = dict[str, Any]

Design = Literal["grid", "one-at-a-time"]
"""Which cells a grid has: every combination of its values, or each value varied alone from
the first values."""
DESIGNS: tuple[Design, ...] = typing.get_args(Design)
DEFAULT_DESIGN: Design = "grid"


class GridError(ValueError):
    """A grid that cannot be run; ``path`` names the offending entry (``grid.learner.gamma``)."""

    def __init__(self, path: str, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = path
        self.message = message


def setting_paths() -> list[str]:
    """Every path a grid (or a run-list filter) may name."""
    out = list(TOP_LEVEL)
    for section in SECTION_NAMES:
        names = dict.fromkeys(n for m in section_models(section) for n in m.model_fields)
        out.extend(f"{section}.{name}" for name in names)
    return out


def _bare(annotation: Any) -> Any:
    """The type under ``Annotated[...]`` (the settings' strict and finite number types); pydantic
    strips it from a field's own annotation, not from a tuple's items."""
    while typing.get_origin(annotation) is Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def setting_kind(annotation: Any) -> str:
    """What a setting holds, for the forms that enter it and the queries that filter on it:
    ``bool``, ``int``, ``float``, ``int-list``, ``float-list`` or ``text``."""
    ann = _bare(annotation)
    if ann in (bool, int, float):
        return str(ann.__name__)
    if typing.get_origin(ann) in (tuple, list):
        items = [_bare(a) for a in typing.get_args(ann) if a is not Ellipsis]
        return "int-list" if items and all(a is int for a in items) else "float-list"
    return "text"


def check_path(path: str) -> None:
    if path in TOP_LEVEL:
        return
    if field_info(path) is None:
        raise GridError(
            f"grid.{path}",
            "not a setting (paths look like learner.gamma, world.grab_radius, "
            "evaluation.every or iterations; algorithm and seed are axes of their own)",
        )


def reads(algorithm: str, path: str) -> bool:
    """Whether ``algorithm`` reads the setting at ``path`` (world, evaluation and iterations are
    read by all; a learner setting only by the algorithms that declare it)."""
    section, _, name = path.partition(".")
    if section != "learner":
        return True
    return name in registry.learner(algorithm).reads


def cell_key(cell: Mapping[str, Any]) -> str:
    """A cell's canonical text: the same settings, the same key (grouping, de-duplication)."""
    return json.dumps(cell, sort_keys=True, separators=(",", ":"))


def apply(base: Mapping[str, Any], cell: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` (shared settings as JSON) with the cell's values set at their paths."""
    data: dict[str, Any] = json.loads(json.dumps(dict(base)))
    for path, value in cell.items():
        if "." in path:
            section, name = path.split(".", 1)
            data.setdefault(section, {})[name] = value
        else:
            data[path] = value
    return data


def for_algorithm(data: Mapping[str, Any], algorithm: str) -> dict[str, Any]:
    """A run's settings JSON for ``algorithm``: the shared learner section restricted to the
    fields of the algorithm's own settings model (a sweep of learners of other plugins shares
    one section; ``check_learner_section`` refuses a field none of them has)."""
    out = {**data, "algorithm": algorithm}
    section = data.get("learner")
    if isinstance(section, Mapping):
        own = registry.learner(algorithm).settings.model_fields
        out["learner"] = {k: v for k, v in section.items() if k in own}
    return out


def check_learner_section(data: Mapping[str, Any], algorithms: Sequence[str]) -> None:
    """Refuse a shared learner setting that none of the sweep's algorithms has."""
    section = data.get("learner")
    if not isinstance(section, Mapping):
        return
    known: set[str] = set()
    for a in algorithms:
        known.update(registry.learner(a).settings.model_fields)
    for name in section:
        if name not in known:
            raise GridError(
                f"settings.learner.{name}",
                f"not a setting of {', '.join(algorithms)}",
            )


def cross_check(settings: RunSettings) -> None:
    """Rules across fields that the models alone do not see; raises ``GridError``."""
    n = len(settings.world_plugin().shape(settings.world).spaces)
    spaces = settings.evaluation.analysis_spaces
    bad = [i for i in spaces if not 0 <= i < n]
    if bad:
        raise GridError(
            "evaluation.analysis_spaces",
            f"space {bad[0]} does not exist: the world has spaces 0..{n - 1}",
        )
    if len(set(spaces)) != len(spaces):
        raise GridError("evaluation.analysis_spaces", "a space is listed twice")


def validation_message(exc: ValidationError) -> str:
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "settings"
    more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
    return f"{where}: {first['msg']}{more}"


def _error_path(cell: Mapping[str, Any], exc: ValidationError) -> str:
    """The grid path a cell's validation error points at, if it is one of the grid's."""
    loc = ".".join(str(p) for p in exc.errors()[0]["loc"])
    for path in cell:
        if loc == path or loc.startswith(path + "."):
            return f"grid.{path}"
    section = loc.split(".")[0]
    varied = [p for p in cell if p.split(".")[0] == section]
    return f"grid.{varied[0]}" if varied else f"settings.{loc}" if loc else "settings"


@dataclass(frozen=True)
class PlannedRun:
    """One run of an experiment: its algorithm, seed, cell (the grid paths it reads) and
    settings."""

    algorithm: str
    seed: int
    cell: Cell
    settings: RunSettings

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.algorithm, cell_key(self.cell), self.seed)


def normalize(grid: Mapping[str, Sequence[Any]] | None) -> Grid:
    """Checked paths and value lists (non-empty, no repeats); raises ``GridError``."""
    out: Grid = {}
    for path, values in (grid or {}).items():
        check_path(path)
        if not isinstance(values, list | tuple) or isinstance(values, str):
            raise GridError(f"grid.{path}", "expected a list of values")
        if not values:
            raise GridError(f"grid.{path}", "give at least one value")
        if len(values) > MAX_VALUES:
            raise GridError(f"grid.{path}", f"{len(values)} values, at most {MAX_VALUES}")
        adapter = _adapter(path)
        seen: set[str] = set()
        coerced = []
        for i, v in enumerate(values):
            try:
                value = adapter.dump_python(adapter.validate_python(v), mode="json")
            except ValidationError as exc:
                msg = exc.errors()[0]["msg"]
                raise GridError(f"grid.{path}[{i}]", f"{json.dumps(v)}: {msg}") from None
            k = json.dumps(value, sort_keys=True)
            if k in seen:
                raise GridError(f"grid.{path}[{i}]", f"the value {k} is listed twice")
            seen.add(k)
            coerced.append(value)
        out[path] = coerced
    return out


def _adapter(path: str) -> TypeAdapter[Any]:
    """The field's own type and bounds, to check and coerce one value alone (the model-level
    rules across fields are checked on whole cells)."""
    info = field_info(path)
    assert info is not None and info.annotation is not None  # every settings field is annotated
    if not info.metadata:
        return TypeAdapter(info.annotation)
    built: Any = Annotated[info.annotation, *info.metadata]  # a type built at run time
    return TypeAdapter(built)


def count_cells(grid: Grid, design: Design = DEFAULT_DESIGN) -> int:
    """The grid's cells under ``design``, without enumerating them."""
    if design == "one-at-a-time":
        return 1 + sum(len(v) - 1 for v in grid.values())
    return math.prod(len(v) for v in grid.values())


def count_runs(
    grid: Grid, algorithms: Sequence[str], seeds: int, design: Design = DEFAULT_DESIGN
) -> int:
    """Runs after de-duplication, computed without expanding the grid."""
    return seeds * sum(
        count_cells({p: v for p, v in grid.items() if reads(a, p)}, design) for a in algorithms
    )


def cells(grid: Grid, design: Design = DEFAULT_DESIGN) -> Iterator[Cell]:
    """Every cell of the grid under ``design``, in order: for ``"grid"`` the product (the first
    path varies slowest); for ``"one-at-a-time"`` the base cell (every path at its first value),
    then each path's other values in turn, in the grid's order, the other paths at their first."""
    paths = list(grid)
    if design == "one-at-a-time":
        base = {p: grid[p][0] for p in paths}
        yield dict(base)
        for p in paths:
            for value in grid[p][1:]:
                yield {**base, p: value}
        return
    for values in itertools.product(*(grid[p] for p in paths)):
        yield dict(zip(paths, values, strict=True))


def check_design(design: object) -> Design:
    """``design`` if it is one of ``DESIGNS``; raises ``GridError`` naming ``design``."""
    for known in DESIGNS:
        if design == known:
            return known
    raise GridError("design", f"{design!r} is not a design (one of {', '.join(DESIGNS)})")


def validate(
    base: Mapping[str, Any],
    grid: Grid,
    algorithms: Sequence[str],
    seeds: int,
    design: Design = DEFAULT_DESIGN,
) -> None:
    """Raise ``GridError`` unless every cell of ``design`` is a valid ``RunSettings`` that
    passes ``cross_check`` and the experiment's runs are at most ``MAX_RUNS`` (the cells one
    at a time leaves out are not run, so not checked)."""
    design = check_design(design)
    for name in algorithms:  # an unknown algorithm is the error to report first
        try:
            registry.learner(name)
        except registry.UnknownPluginError as exc:
            raise GridError("algorithms", str(exc)) from None
    n_cells = count_cells(grid, design)
    if n_cells > MAX_CELLS:
        if design == "one-at-a-time":
            sizes = "1 + " + " + ".join(str(len(v) - 1) for v in grid.values())
        else:
            sizes = " x ".join(str(len(v)) for v in grid.values())
        raise GridError("grid", f"{sizes} = {n_cells:,} cells, at most {MAX_CELLS:,}")
    runs = count_runs(grid, algorithms, seeds, design)
    if runs > MAX_RUNS:
        raise GridError(
            "grid",
            f"{runs:,} runs (algorithms x cells x seeds, without duplicates), "
            f"at most {MAX_RUNS:,} an experiment: fewer seeds, values or algorithms",
        )
    check_learner_section(base, algorithms)
    # One algorithm per distinct settings model validates every cell (the paper's four share one).
    by_model = {registry.learner(a).settings: a for a in reversed(algorithms)}
    for cell in cells(grid, design):
        data = apply(base, cell)
        for algorithm in by_model.values():
            _validate_cell(data, cell, algorithm)


def _validate_cell(data: dict[str, Any], cell: Cell, algorithm: str) -> None:
    try:
        settings = RunSettings.model_validate({**for_algorithm(data, algorithm), "seed": 0})
    except ValidationError as exc:
        where = _error_path(cell, exc)
        values = ", ".join(f"{p}={json.dumps(v)}" for p, v in cell.items())
        raise GridError(
            where, f"{validation_message(exc)} (in the cell {values or 'of no factor'})"
        ) from None
    try:
        cross_check(settings)
    except GridError as exc:
        path = f"grid.{exc.path}" if exc.path in cell else f"settings.{exc.path}"
        raise GridError(path, exc.message) from None


def plan(
    base: Mapping[str, Any],
    grid: Grid,
    algorithms: Sequence[str],
    seeds: Sequence[int],
    design: Design = DEFAULT_DESIGN,
) -> list[PlannedRun]:
    """The experiment's runs, algorithm-major, then cell, then seed; validated first.

    A run's settings take, for a path its algorithm does not read, the path's first value (so
    they are those of the first cell it stands for). One at a time, an algorithm's cells are
    the base and the variations of the paths it reads: a variation of a path it does not read
    is its base cell again."""
    grid = normalize(grid)
    validate(base, grid, algorithms, len(seeds), design)
    out = []
    for algorithm in algorithms:
        read = {p: v for p, v in grid.items() if reads(algorithm, p)}
        fixed = {p: v[0] for p, v in grid.items() if p not in read}
        for cell in cells(read, design):
            data = apply(base, {**fixed, **cell})
            for seed in seeds:
                settings = RunSettings.model_validate(
                    {**for_algorithm(data, algorithm), "seed": seed}
                )
                out.append(PlannedRun(algorithm, seed, cell, settings))
    return out


def merge(old: Grid, more: Mapping[str, Sequence[Any]]) -> Grid:
    """An experiment's grid extended by more values of its paths (new values appended, so
    every path's first value, and the base cell of one at a time, stays). The design is the
    experiment's: planned again with it, a new value adds its combinations with the other
    paths' values in a grid, and its variation alone one at a time."""
    out = {p: list(v) for p, v in old.items()}
    for path, values in more.items():
        if path not in out:
            check_path(path)
            raise GridError(
                f"grid.{path}",
                "not a factor of this experiment (its factors: "
                f"{', '.join(out) or 'none'}); launch a new experiment to vary it",
            )
        known = {json.dumps(v, sort_keys=True) for v in out[path]}
        for v in values:
            k = json.dumps(v, sort_keys=True)
            if k not in known:
                known.add(k)
                out[path].append(v)
    return out
