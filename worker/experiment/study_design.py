"""Which design a study's cells follow, and each algorithm's default (base) cell.

A study is *factorial* (every combination of the values each algorithm reads, the sensitivity
study of docs/model.md) or *one-at-a-time* (each setting varied alone from the default, every
other at its default). The experiment says which (``"design"`` in its ``experiment.json``);
an older export that does not is read from the shape of its cells: factorial when each
algorithm's cells are the full product of the values they take, else one-at-a-time when each
cell differs from its algorithm's default in one setting at most. The default of a setting is
the experiment's shared settings' value at its path.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from worker.grid import field_info

FACTORIAL = "factorial"
ONE_AT_A_TIME = "one-at-a-time"
DESIGNS = (FACTORIAL, ONE_AT_A_TIME)
EXPERIMENT_DESIGNS: dict[str, str] = {
    "grid": FACTORIAL,
    FACTORIAL: FACTORIAL,
    ONE_AT_A_TIME: ONE_AT_A_TIME,
}
"""An experiment's ``design`` (``worker.grid.DESIGNS``: a grid is every combination of its
values, a factorial design) and the study's name for it."""

Cell = tuple[tuple[str, Any], ...]


class HasCell(Protocol):
    @property
    def algorithm(self) -> str: ...

    @property
    def cell(self) -> Cell: ...


class DesignError(ValueError):
    """The export's design is unknown, or its cells follow neither design."""


def setting_at(settings: Mapping[str, Any], path: str) -> Any:
    """The value at ``path`` of stored settings; a setting a dump leaves out at its default
    (``worker.learners.config.OMITTED_AT_DEFAULT``) reads as that default."""
    node: Any = settings
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            info = field_info(path)
            if info is None or info.is_required():
                raise KeyError(path)
            return info.get_default(call_default_factory=True)
        node = node[part]
    return node


def base_values(info: Mapping[str, Any], paths: Sequence[str]) -> dict[str, Any]:
    """Each grid path's default: the experiment's shared settings' value there (a setting a
    dump leaves out at its default reads as that default)."""
    out = {}
    for path in paths:
        try:
            out[path] = setting_at(info.get("settings") or {}, path)
        except KeyError:
            raise DesignError(f"experiment.json: settings have no value at {path!r}") from None
    return out


def base_cell(cell: Cell, base: Mapping[str, Any]) -> Cell:
    """The default cell of the algorithm ``cell`` belongs to: the same paths at their defaults."""
    return tuple((p, base[p]) for p, _ in cell)


def varied(cell: Cell, base: Mapping[str, Any]) -> Cell:
    """The paths where ``cell`` leaves the default, with their values."""
    return tuple((p, v) for p, v in cell if v != base[p])


def cells_by_algorithm(runs: Sequence[HasCell]) -> dict[str, set[Cell]]:
    out: dict[str, set[Cell]] = defaultdict(set)
    for r in runs:
        out[r.algorithm].add(r.cell)
    return dict(out)


def is_full_product(cells: set[Cell]) -> bool:
    """Whether ``cells`` (of one algorithm, same paths) are every combination of their values."""
    first = next(iter(cells))
    values = [sorted({dict(c)[p] for c in cells}, key=repr) for p, _ in first]
    return len(cells) == len(list(itertools.product(*values)))


def design_of(
    info: Mapping[str, Any], runs: Sequence[HasCell], base: Mapping[str, Any] | None
) -> str:
    """The experiment's declared design, else the one its cells' shape shows (``base``: the
    defaults, None when the settings lack one, which only the one-at-a-time shape needs).
    Without a grid (every cell empty) each algorithm's one cell is its default: one-at-a-time,
    whatever the experiment declares (a confirmation at chosen settings)."""
    if runs and all(not run.cell for run in runs):
        return ONE_AT_A_TIME
    declared = info.get("design")
    if declared is not None:
        design = EXPERIMENT_DESIGNS.get(declared)
        if design is None:
            raise DesignError(
                f"experiment.json: design {declared!r} is not one of {tuple(EXPERIMENT_DESIGNS)}"
            )
        return design
    by_algorithm = cells_by_algorithm(runs)
    if all(is_full_product(cells) for cells in by_algorithm.values()):
        return FACTORIAL
    if base is not None and all(
        len(varied(c, base)) <= 1 for cells in by_algorithm.values() for c in cells
    ):
        return ONE_AT_A_TIME
    raise DesignError(
        "the cells are neither every combination of their values nor each one setting away "
        "from the default"
    )
