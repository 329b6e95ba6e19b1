"""The record fields of procedures beyond the paper's (docs/model.md, "Procedures of any depth
and arity, and credit"): what an episode record carries besides its core procedure fields.

The core record holds a procedure's first two subtasks (``worker.protocol.ProcedureRecord``), all
the paper's have. A learner with ``procedure_arity > 2`` adds the later subtasks' spaces, drafted
and refined values (``subtask_*``); one with ``procedure_depth > 1`` adds, per subtask, the stored
procedure that reached it (``subtask_via``, -1 for a policy) and the executed tree's levels
(``tree_depth``: 0 for no procedure, 1 for policies only). At the defaults there are none, so the
paper's batches and digests are the core fields alone.

Light by design (numpy and the declarations' dataclasses): the learners' declarations, hence the
server, import it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from worker.plugins.declarations import RecordField, WorldShape


def procedure_record_fields(section: Any, shape: WorldShape) -> tuple[RecordField, ...]:
    """The fields for a learner section with ``procedure_arity`` and ``procedure_depth``."""
    arity, depth, width = section.procedure_arity, section.procedure_depth, shape.goal_width
    out: list[RecordField] = []
    if arity > 2:
        more = arity - 2
        out += [
            RecordField("subtask_spaces", "int8", (more,), "spaces of subtasks 3.., -1: none"),
            RecordField(
                "subtask_targets", "float64", (more, width), "subtasks 3.. as drafted, raw"
            ),
            RecordField(
                "subtask_refined", "float64", (more, width), "subtasks 3.. after refinement, raw"
            ),
        ]
    if depth > 1:
        out += [
            RecordField(
                "subtask_via",
                "int32",
                (arity,),
                "stored procedure reaching each subtask, -1: a policy or no subtask",
            ),
            RecordField("tree_depth", "int8", (), "levels of the executed procedure, 0: none"),
        ]
    return tuple(out)


def procedure_field_values(
    fields: tuple[RecordField, ...],
    spaces: tuple[int, ...] | None,
    targets: tuple[np.ndarray, ...] | None,
    refined: tuple[np.ndarray, ...] | None,
    via: tuple[int, ...] | None,
    depth: int,
) -> dict[str, np.ndarray]:
    """One record's values of ``fields`` (those of ``procedure_record_fields``) for a procedure
    of these spaces, drafted and refined subtasks and sub-procedures (None: no procedure)."""
    out: dict[str, np.ndarray] = {}
    for rf in fields:
        value = np.full(rf.tail, -1 if rf.dtype.startswith("int") else np.nan, dtype=rf.dtype)
        if rf.name == "subtask_spaces" and spaces is not None:
            value[: len(spaces) - 2] = spaces[2:]
        elif rf.name in ("subtask_targets", "subtask_refined"):
            rows = targets if rf.name == "subtask_targets" else refined
            for j, row in enumerate((rows or ())[2:]):
                value[j, : row.shape[0]] = row
        elif rf.name == "subtask_via" and via is not None:
            value[: len(via)] = via
        elif rf.name == "tree_depth":
            value = np.asarray(depth, dtype=rf.dtype)
        out[rf.name] = value
    return out
