"""Which outcomes of an episode the learner credits (``credit``; docs/model.md, "Procedures of
any depth and arity, and credit").

The episodic memory keeps every record of an episode whatever this setting; the interest model's
outcome points and the procedural memory's entries take either the final record's outcome in
each space it reached (``"final"``, the paper's reading of "the outcomes reached") or each
distinct outcome any record reached (``"every"``): a pen grabbed by a procedure's first half and
dropped by its second is then credited to that procedure, where the pen was when it held it.
"Distinct" drops a record whose outcome in a space repeats the previous credited one exactly (a
pen lying still), so that a resting object does not count once per later primitive.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from worker.learners.config import Credit
from worker.world.spaces import OutcomeSpace


def credited(
    outcomes: np.ndarray,
    reached: np.ndarray,
    spaces: Sequence[OutcomeSpace],
    credit: Credit,
    positions: list[int] | None = None,
) -> list[tuple[int, np.ndarray]]:
    """The ``(space, raw outcome)`` points an episode is credited with, by space then record.

    ``positions``, if given, receives each point's place among the episode's records reaching
    its space (-1 for the last of them): with the space's entry count before the episode is
    stored, the point's row in the episodic memory (``credited_rows``)."""
    if credit == "final":
        final = outcomes[-1]
        last = reached[-1].tolist()
        # ``final[s.slice]``, without the two properties' calls (every iteration, each space).
        out = [
            (i, final[s.offset : s.offset + len(s.components)])
            for i, s in enumerate(spaces)
            if last[i]
        ]
        if positions is not None:
            positions.extend([-1] * len(out))
        return out
    out = []
    for i in np.flatnonzero(reached.any(axis=0)).tolist():
        values = outcomes[reached[:, i], spaces[i].slice]
        keep = np.ones(values.shape[0], dtype=bool)
        keep[1:] = np.any(values[1:] != values[:-1], axis=1)
        out.extend((i, v) for v in values[keep])
        if positions is not None:
            positions.extend(np.flatnonzero(keep).tolist())
    return out


def credited_rows(
    points: Sequence[tuple[int, np.ndarray]],
    positions: Sequence[int],
    before: Sequence[int],
    after: Sequence[int],
) -> list[int]:
    """Each credited point's row in its space's episodic memory, from ``credited``'s
    ``positions`` and the spaces' entry counts before and after the episode was stored (the
    memory stores every record reaching a space, in order: ``EpisodicMemory.add``)."""
    return [
        after[i] - 1 if p < 0 else before[i] + p
        for (i, _), p in zip(points, positions, strict=True)
    ]
