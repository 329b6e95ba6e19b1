"""The procedural memory (docs/model.md, "Memory"): every executed procedure, as refined.

A procedure is stored as ``(space_a, t1', space_b, t2')`` where ``t1', t2'`` are the refined
subtasks (the outcomes of the two entries actually chained), with the size of the executed policy
and its outcome in each space its *final* record reached.

Choice where the spec is silent: a procedure's ``perf`` for a goal in space ``i`` is
``dn(final outcome in i, goal) * gamma ** size`` -- the same measure as an entry's, on the whole
executed policy, the unit the procedural space optimizes. Per space, two ``GroupedIndex``es over
the procedures whose final record reaches it: grouped by size (the least-``perf`` query giving the
best procedure) and by pair of spaces (the local regression's candidates: "the procedures with the
best procedure's ``(space_a, space_b)`` that reach the goal's space"), both over one buffer of
the procedures' raw outcomes (scaled where the indexes read them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from worker.learners.buffers import RowBuffer
from worker.learners.distance import Metric
from worker.learners.nn.index import GroupedIndex
from worker.numerics.elementary import integer_powers
from worker.world.spaces import OutcomeSpace

WIDTH = 4  # the widest space; subtasks are NaN-padded to it


@dataclass(frozen=True)
class BestProcedure:
    """The procedure of least ``perf`` for a goal; ``procedure`` indexes the whole memory."""

    procedure: int
    perf: float
    dn: float
    space_a: int
    space_b: int


class _GoalSpaceStore:
    def __init__(self, space: OutcomeSpace) -> None:
        self.metric = Metric(space)
        self.ids = RowBuffer((), np.int32)  # procedure ids, in insertion order
        scale = (self.metric.lo, self.metric.factor)  # raw outcomes stored, scaled when read
        self.by_size = GroupedIndex(space.dim, group_dtype=np.int16, scale=scale)  # sizes <= 100
        # The same points grouped by pair: by_size's points, shared (by_size adds them).
        self.by_pair = GroupedIndex(
            space.dim, group_dtype=np.int16, points=self.by_size.points_buffer, scale=scale
        )  # pairs < 36
        self.raw = self.by_size.points_buffer


class ProceduralMemory:
    """Every executed procedure; least-``perf`` and same-pair k-nearest queries per space."""

    def __init__(self, spaces: Sequence[OutcomeSpace], gamma: float) -> None:
        self.spaces = tuple(spaces)
        self.gamma = gamma
        self.n_spaces = len(self.spaces)
        self._metrics = [Metric(s) for s in self.spaces]
        self._pairs = RowBuffer((2,), np.int64)
        self._subtasks = RowBuffer((2, WIDTH))  # normalized t1', t2', NaN-padded
        self._sizes = RowBuffer((), np.int64)
        self._stores = [_GoalSpaceStore(s) for s in self.spaces]
        self._slices = [s.slice for s in self.spaces]
        self._weights = integer_powers(gamma, 16)

    def __len__(self) -> int:
        return len(self._sizes)

    def add(
        self,
        space_a: int,
        refined_a: np.ndarray,
        space_b: int,
        refined_b: np.ndarray,
        final_outcome: np.ndarray,
        final_reached: np.ndarray,
        size: int,
    ) -> None:
        """Store one executed procedure (raw refined subtasks, the final record, its size)."""
        pid = len(self._sizes)
        sub = np.full((2, WIDTH), np.nan)
        sub[0, : refined_a.shape[0]] = self._metrics[space_a].normalize(refined_a)
        sub[1, : refined_b.shape[0]] = self._metrics[space_b].normalize(refined_b)
        self._pairs.append((space_a, space_b))
        self._subtasks.append(sub)
        self._sizes.append(size)
        if size >= self._weights.shape[0]:
            self._weights = integer_powers(self.gamma, 2 * size)
        pair = space_a * self.n_spaces + space_b
        for i in np.flatnonzero(final_reached).tolist():
            store = self._stores[i]
            store.ids.append(pid)
            raw = final_outcome[self._slices[i]]
            store.by_size.add_one(raw, size)  # raw: the indexes scale it
            store.by_pair.add_one(raw, pair)  # the group only: the point is by_size's

    def best(self, i: int, goal: np.ndarray) -> BestProcedure | None:
        """The procedure of least ``perf`` for raw ``goal`` in space ``i`` (None if none)."""
        store = self._stores[i]
        perf, d, j, _ = store.by_size.best(store.metric.scale(goal), self._weights)
        if j < 0:
            return None
        pid = int(store.ids.view[j])
        a, b = self._pairs.view[pid].tolist()
        return BestProcedure(pid, perf, d, a, b)

    def knn(
        self, i: int, goal: np.ndarray, k: int, space_a: int, space_b: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ``k`` procedures of pair ``(space_a, space_b)`` reaching space ``i`` nearest to
        ``goal``: ``(dn ascending, their normalized outcomes in i, their procedure ids)``."""
        store = self._stores[i]
        metric = store.metric
        d, pos = store.by_pair.knn(metric.scale(goal), k, space_a * self.n_spaces + space_b)
        return d, metric.normalize(store.raw.view[pos]), store.ids.view[pos]

    def subtasks(self, ids: np.ndarray, space_a: int, space_b: int) -> np.ndarray:
        """Normalized ``(t1', t2')`` of procedures of one pair, side by side ``(m, da + db)``."""
        sub = self._subtasks.view[ids]
        da, db = self.spaces[space_a].dim, self.spaces[space_b].dim
        return np.concatenate((sub[:, 0, :da], sub[:, 1, :db]), axis=1)

    def pairs(self) -> np.ndarray:
        return self._pairs.readonly()

    def sizes(self) -> np.ndarray:
        return self._sizes.readonly()
