"""The procedural memory (docs/model.md, "Memory"): every executed procedure, as refined.

A procedure of ``k`` subtasks (``procedure_arity``; the paper's are pairs) is stored as its spaces
and refined subtasks ``(space_1, t1', ..., space_k, tk')`` (the outcomes of the entries actually
chained), with the size of the executed policy and the outcomes it is credited with: per space,
the *final* record's outcome (``credit = "final"``, the paper's reading) or each distinct outcome
any of its records reached (``"every"``; the caller picks them, ``worker.learners.credit``).
A learner that nests procedures (``procedure_depth > 1``) also keeps each procedure's subtasks as
drafted (``targets``), the decomposition it re-refines when it reuses the procedure.

Choice where the spec is silent: a procedure's ``perf`` for a goal in space ``i`` is
``dn(credited outcome in i, goal) * gamma ** size`` -- the same measure as an entry's, on the whole
executed policy, the unit the procedural space optimizes. Per space, two ``GroupedIndex``es over
the procedures credited there: grouped by size (the least-``perf`` query giving the best
procedure) and by tuple of spaces (the local regression's candidates: "the procedures with the
best procedure's ``(space_a, space_b)`` that reach the goal's space"), both over one buffer of
the procedures' raw outcomes (scaled where the indexes read them).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from worker.learners.buffers import RowBuffer
from worker.learners.distance import Metric
from worker.learners.nn.index import GroupedIndex
from worker.numerics.elementary import integer_powers
from worker.world.spaces import OutcomeSpace


class BestProcedure(NamedTuple):
    """The procedure of least ``perf`` for a goal; ``procedure`` indexes the whole memory (a
    named tuple, as ``memory.BestEntry``)."""

    procedure: int
    perf: float
    dn: float
    spaces: tuple[int, ...]


class SubtaskLayout(NamedTuple):
    """The subtasks of one tuple of spaces side by side (``d1 + ... + dk`` numbers): their
    columns among a procedure's flattened NaN-padded rows, each number's space's bounds, and
    where each subtask starts and stops."""

    columns: np.ndarray
    lo: np.ndarray
    width: np.ndarray
    cuts: tuple[tuple[int, int], ...]


def _subtask_layout(
    all_spaces: Sequence[OutcomeSpace], spaces: tuple[int, ...], width: int
) -> SubtaskLayout:
    columns: list[int] = []
    cuts = []
    for j, s in enumerate(spaces):
        dim = all_spaces[s].dim
        cuts.append((len(columns), len(columns) + dim))
        columns += range(j * width, j * width + dim)
    metrics = [Metric(all_spaces[s]) for s in spaces]
    return SubtaskLayout(
        np.array(columns, dtype=np.intp),
        np.concatenate([m.lo for m in metrics]),
        np.concatenate([m.width for m in metrics]),
        tuple(cuts),
    )


def tuple_code(spaces: Sequence[int], n_spaces: int) -> int:
    """A tuple of spaces as one group number: ``a * n + b`` for a pair, and so on."""
    code = 0
    for s in spaces:
        code = code * n_spaces + int(s)
    return code


class _GoalSpaceStore:
    def __init__(self, space: OutcomeSpace, tuple_dtype: type[np.signedinteger]) -> None:
        self.metric = Metric(space)
        self.ids = RowBuffer((), np.int32)  # procedure ids, in insertion order
        scale = (self.metric.lo, self.metric.factor)  # raw outcomes stored, scaled when read
        self.by_size = GroupedIndex(space.dim, group_dtype=np.int16, scale=scale)  # sizes <= 100
        # The same points grouped by tuple of spaces: by_size's points, shared (by_size adds them).
        self.by_tuple = GroupedIndex(
            space.dim, group_dtype=tuple_dtype, points=self.by_size.points_buffer, scale=scale
        )
        self.raw = self.by_size.points_buffer


class ProceduralMemory:
    """Every executed procedure; least-``perf`` and same-tuple k-nearest queries per space."""

    def __init__(
        self,
        spaces: Sequence[OutcomeSpace],
        gamma: float,
        arity: int = 2,
        keep_targets: bool = False,
    ) -> None:
        self.spaces = tuple(spaces)
        self.gamma = gamma
        self.arity = arity
        self.n_spaces = len(self.spaces)
        self.width = max(s.dim for s in self.spaces)  # subtasks are NaN-padded to the widest
        self._metrics = [Metric(s) for s in self.spaces]
        # A procedure's spaces and size in 16 bits each (sizes <= max_policy_size <= 100; the
        # state stores both as int64, ``procedural_memory_state``).
        if self.n_spaces > np.iinfo(np.int16).max:
            raise ValueError(f"a procedural memory takes at most 32767 spaces, not {self.n_spaces}")
        self._tuples = RowBuffer((arity,), np.int16)
        # The normalized t1'..tk' side by side (d1 + ... + dk numbers), one buffer per tuple of
        # spaces (in the order the tuples first came), and each procedure's row in its tuple's:
        # padded to the widest space, a quarter of the numbers were NaN.
        self._subtasks: dict[tuple[int, ...], RowBuffer] = {}
        self._subtask_rows = RowBuffer((), np.int32)
        self._targets = RowBuffer((arity, self.width)) if keep_targets else None  # raw, padded
        self._sizes = RowBuffer((), np.int16)
        # Pairs of the arm's six spaces are < 36; wider tuples of more spaces need more bits.
        codes = self.n_spaces**arity
        tuple_dtype = np.int16 if codes <= np.iinfo(np.int16).max else np.int64
        self._stores = [_GoalSpaceStore(s, tuple_dtype) for s in self.spaces]
        self._weights = integer_powers(gamma, 16)
        self._layouts: dict[tuple[int, ...], SubtaskLayout] = {}  # derived, made as needed

    def __len__(self) -> int:
        return len(self._sizes)

    def add(
        self,
        spaces: Sequence[int],
        refined: Sequence[np.ndarray],
        credited: Sequence[tuple[int, np.ndarray]],
        size: int,
        targets: Sequence[np.ndarray] | None = None,
    ) -> int:
        """Store one executed procedure: its spaces, raw refined subtasks, the ``(space, raw
        outcome)`` points it is credited with, its size (and, when kept, its drafted raw
        subtasks); its id."""
        pid = len(self._sizes)
        # The normalized subtasks written in their tuple's buffer's next row, in place: the
        # values of ``Metric.normalize``, ``(t - lo) / width``.
        key = tuple(spaces)
        buffer = self._subtasks.get(key)
        if buffer is None:
            buffer = self._subtasks[key] = RowBuffer((int(self.layout(key).lo.shape[0]),))
        buffer.reserve(1)
        sub = buffer.data[len(buffer)]
        metrics = self._metrics
        for (a, b), space, t in zip(self.layout(key).cuts, spaces, refined, strict=True):
            m = metrics[space]
            part = sub[a:b]
            np.subtract(t, m.lo, part)
            np.divide(part, m.width, part)
        self._subtask_rows.append(len(buffer))
        buffer.grew(1)
        self._tuples.append(key)
        if self._targets is not None:
            drafted = np.full((self.arity, self.width), np.nan)
            assert targets is not None, "this memory keeps the drafted subtasks"
            for j, t in enumerate(targets):
                drafted[j, : t.shape[0]] = t
            self._targets.append(drafted)
        self._sizes.append(size)
        if size >= self._weights.shape[0]:
            self._weights = integer_powers(self.gamma, 2 * size)
        code = tuple_code(spaces, self.n_spaces)
        for i, raw in credited:
            store = self._stores[i]
            store.ids.append(pid)
            store.by_size.add_one(raw, size)  # raw: the indexes scale it
            store.by_tuple.add_one(raw, code)  # the group only: the point is by_size's
        return pid

    def best(self, i: int, goal: np.ndarray) -> BestProcedure | None:
        """The procedure of least ``perf`` for raw ``goal`` in space ``i`` (None if none)."""
        store = self._stores[i]
        perf, d, j, _, _ = store.by_size.best_raw(goal, self._weights)
        if j < 0:
            return None
        pid = int(store.ids.view[j])
        return BestProcedure(pid, perf, d, self.spaces_of(pid))

    def index_if_due(self, i: int) -> None:
        """Rebuild the index ``best`` reads in space ``i`` if ``best`` would now (a caller
        skipping a ``best`` it does not need: see ``EpisodicMemory.index_if_due``)."""
        self._stores[i].by_size.sync()

    def knn(
        self, i: int, goal: np.ndarray, k: int, spaces: Sequence[int]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ``k`` procedures of the tuple ``spaces`` credited in space ``i`` nearest to
        ``goal``: ``(dn ascending, their raw outcomes in i, their procedure ids)``."""
        store = self._stores[i]
        d, pos = store.by_tuple.knn_raw(goal, k, tuple_code(spaces, self.n_spaces))
        # ``take``: the rows fancy indexing gives, at a fraction of its cost for a few.
        return d, store.raw.view.take(pos, axis=0), store.ids.view.take(pos)

    def subtasks(self, ids: np.ndarray, spaces: tuple[int, ...]) -> np.ndarray:
        """Normalized ``(t1', ..., tk')`` of procedures of the tuple ``spaces`` (every one of
        ``ids`` is of it: the same-tuple queries give them), side by side ``(m, d1 + ... + dk)``
        (a new array)."""
        rows: np.ndarray = self._subtasks[spaces].view.take(
            self._subtask_rows.view.take(ids), axis=0
        )
        return rows

    def layout(self, spaces: tuple[int, ...]) -> SubtaskLayout:
        """Where the subtasks of a tuple ``spaces`` lie side by side (made once per tuple)."""
        layout = self._layouts.get(spaces)
        if layout is None:
            layout = self._layouts[spaces] = _subtask_layout(self.spaces, spaces, self.width)
        return layout

    def spaces_of(self, pid: int) -> tuple[int, ...]:
        return tuple(self._tuples.view[pid].tolist())

    def targets_of(self, pid: int) -> tuple[np.ndarray, ...]:
        """The raw subtasks procedure ``pid`` was drafted with (a memory keeping them)."""
        assert self._targets is not None, "this memory does not keep the drafted subtasks"
        row = self._targets.view[pid]
        return tuple(row[j, : self.spaces[s].dim].copy() for j, s in enumerate(self.spaces_of(pid)))

    def size_of(self, pid: int) -> int:
        return int(self._sizes.view[pid])

    def tuples(self) -> np.ndarray:
        return self._tuples.readonly()

    def sizes(self) -> np.ndarray:
        return self._sizes.readonly()
