"""The episodic memory (docs/model.md, "Memory"): every prefix of every executed policy.

An iteration executing ``n`` primitives adds ``n`` entries: entry ``k`` is the policy's first
``k + 1`` primitives, of size ``k + 1``, with the outcome of record ``k`` in each space that record
reached (docs/model.md, "Outcome spaces": record ``k`` is what the first ``k + 1`` primitives
alone give).

Entries are stored without copying policies: an executed policy is a row of primitive numbers
(``_prim_ids``, one ``int32`` a primitive), and an entry is an offset and a size into those rows.
The primitives themselves (``_primitives``, 13 floats) are stored once each: a new policy's go
there as it is executed, while a refined procedure, which chains prefixes of two stored entries
(``chain``), refers to theirs -- a third of the executed primitives, 104 bytes each, are such
copies. Each space keeps, in insertion order, the entries reaching it: their sizes and offsets
(an offset once per episode, the entries of one episode sharing it: ``entry_starts``), and a
``GroupedIndex`` of their outcomes grouped by size (for ``dn`` nearest and least-``perf``
queries), which stores them raw, once, and scales them where it reads them. An iteration's
entries are written to every space's buffers by one compiled call
(``worker.learners.memory_append``): the memory makes room in all of them first, so that the
call writes into arrays bound once per reallocation, and it alone writes to those buffers.

The interest model's distances ``D`` for the spaces of one iteration are nearest-outcome distances
in each space (``distances``), answered by the spaces' own indexes with the values a joint index
holding every space's scaled outcomes side by side (zero-padded to the widest space, plus a
coordinate ``10 * space`` keeping each search in its own space) gives, without that copy of every
entry (~1 KB an iteration). The values are the same to the last bit: a padded zero or an equal
separation adds an exact zero to a squared distance, and the one thing the joint index decides,
whether an entry's distance is summed as its trees sum it (in order) or as its tail scan does
(``einsum``'s two lanes), is replayed: the memory keeps the joint index's schedule (at a
``distances`` call, it indexes everything once more than ``max(256, 2 sqrt(n))`` entries have
arrived since it last did) and, per space, how many entries it has indexed.

A learner that nests procedures (``procedure_depth > 1``) asks the memory to keep each entry's
*origin*: the id of the stored procedure whose whole execution the entry is (its last record),
-1 for any other entry; the refinement then knows when the best entry for a subtask is a
procedure's (docs/model.md, "Procedures of any depth and arity, and credit").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, overload

import numpy as np

from worker.learners.buffers import RowBuffer
from worker.learners.distance import Metric
from worker.learners.entry_starts import EntryStarts
from worker.learners.memory_append import (
    ADDED,
    LENGTH,
    MIN_SIZE,
    OFFSET,
    RUNS,
    STARTS_LAYOUT,
    append_entries,
    append_plain_entries,
)
from worker.learners.nn.index import MIN_TAIL, GroupedIndex
from worker.numerics.array_table import ArrayTable
from worker.numerics.elementary import integer_powers
from worker.world.spaces import OutcomeSpace

_ROOM = 256  # rows made at least when the stores need room (a rebinding every few hundred adds)
_NO_TABLE = ArrayTable((), ())


class BestEntry(NamedTuple):
    """The entry of least ``perf`` for a goal: its position among the space's entries (a named
    tuple: made several times an iteration, a third of a frozen dataclass's cost)."""

    position: int
    perf: float
    dn: float
    size: int
    nearest: float  # dn to the nearest outcome of the space, any size (a by-product)


class _Bound(NamedTuple):
    """``append_entries``' arrays: every space's outcome, size and origin buffers, and the table
    of their starts' arrays."""

    points: tuple[np.ndarray, ...]
    sizes: tuple[np.ndarray, ...]
    runs: np.ndarray
    origins: tuple[np.ndarray, ...]


class DraftBounds(NamedTuple):
    """Several spaces' bounds side by side: ``lo + u * width`` is each space's
    ``Metric.denormalize`` of its part of ``u``, the parts ``u[a:b]`` for ``(a, b)`` in
    ``cuts``."""

    lo: np.ndarray
    width: np.ndarray
    cuts: tuple[tuple[int, int], ...]


class PolicyView(Sequence[np.ndarray]):
    """Read access to the policies of one space's entries: item ``j`` is ``(size_j, P)``."""

    def __init__(
        self, primitives: np.ndarray, prim_ids: np.ndarray, starts: EntryStarts, sizes: np.ndarray
    ) -> None:
        self._primitives = primitives
        self._prim_ids = prim_ids
        self._starts = starts
        self._sizes = sizes

    def __len__(self) -> int:
        return int(self._sizes.shape[0])

    @overload
    def __getitem__(self, j: int) -> np.ndarray: ...
    @overload
    def __getitem__(self, j: slice) -> list[np.ndarray]: ...
    def __getitem__(self, j: int | slice) -> np.ndarray | list[np.ndarray]:
        if isinstance(j, slice):
            return [self[i] for i in range(*j.indices(len(self)))]
        size = int(self._sizes[j])  # an index out of range raises here
        a = self._starts.start_of(j, len(self))
        rows: np.ndarray = self._primitives[self._prim_ids[a : a + size]]
        return rows


class _SpaceStore:
    """The entries reaching one space (their sizes are the groups of ``index``)."""

    def __init__(self, space: OutcomeSpace, track_origins: bool) -> None:
        self.metric = Metric(space)
        self.starts = EntryStarts()  # where each entry's policy begins, once per episode
        # Raw outcomes, searched in scaled units; sizes (<= 100) as the groups.
        self.index = GroupedIndex(
            space.dim, group_dtype=np.int16, scale=(self.metric.lo, self.metric.factor)
        )
        self.raw = self.index.points_buffer
        self.sizes = self.index.group_buffer  # the same object for the index's life
        self.origins = RowBuffer((), np.int32) if track_origins else None
        # The buffers of one row per entry: the same objects for the store's life (a restore
        # refills them in place), so listed once; with the starts', every buffer the append
        # writes (at most one row of each per entry).
        rows = (self.raw, self.sizes)
        self._rows = rows if self.origins is None else (*rows, self.origins)
        self._buffers = (*self._rows, *self.starts.buffers())

    def __len__(self) -> int:
        return len(self.sizes)

    def buffers(self) -> tuple[RowBuffer, ...]:
        """Every buffer ``append_entries`` writes: an entry adds at most one row to each."""
        return self._buffers

    def grew(self, m: int, length: int) -> None:
        """``m`` entries (one episode's) were written past the filled rows, which are now
        ``length`` (one call an episode and space: the starts' run written in line)."""
        for buffer in self._rows:
            buffer.grew(m)
        self.starts.grew(length - m, m)


class EpisodicMemory:
    """Every entry of every executed policy, queryable per outcome space."""

    def __init__(
        self,
        spaces: Sequence[OutcomeSpace],
        gamma: float,
        primitive_size: int,
        track_origins: bool = False,
    ) -> None:
        self.spaces = tuple(spaces)
        self.gamma = gamma
        self.primitive_size = primitive_size
        self._primitives = RowBuffer((primitive_size,))  # each primitive once
        self._prim_ids = RowBuffer((), np.int32)  # the executed policies, primitive by primitive
        self._chained: tuple[np.ndarray, np.ndarray] | None = None  # (policy, its primitives)
        self._stores = [_SpaceStore(s, track_origins) for s in self.spaces]
        self._keep_origins = track_origins
        self._slices = [s.slice for s in self.spaces]
        self._n_entries = 0
        self._weights = integer_powers(gamma, 16)
        # The schedule of the joint index these distances replay (see the module's docstring).
        self._joint_n = 0
        self._joint_sync_at = MIN_TAIL
        self._joint_indexed = [0] * len(self.spaces)
        # append_entries' view of the stores: their buffers' arrays, bound by _make_room (the
        # buffers are written by add only), their lengths, their entries' least size, and the
        # rows left before any of them reallocates (0: bind again before the next add).
        # Its counters are one table (one array to unbox a call), the rows named below views.
        self._counts = np.zeros((5, len(self.spaces)), dtype=np.int64)
        self._counts[OFFSET] = [s.offset for s in self.spaces]
        self._lengths = self._counts[LENGTH]
        self._min_sizes = self._counts[MIN_SIZE]  # 0 while empty
        self._added = self._counts[ADDED]
        self._room = 0
        self._bound: _Bound | None = None
        self._starts_table = _NO_TABLE  # holds the arrays whose addresses ``_bound`` passes
        self._draft_bounds: dict[tuple[int, ...], DraftBounds] = {}  # derived, made as needed

    # -- writing ---------------------------------------------------------------------------------

    def add(
        self, policy: np.ndarray, outcomes: np.ndarray, reached: np.ndarray, origin: int = -1
    ) -> None:
        """Store the ``n`` entries of one executed policy (``(n, P)``, ``(n, 18)``, ``(n, 6)``);
        ``origin``: the id of the procedure it executes (-1 if none), for a memory keeping
        origins."""
        n = policy.shape[0]
        start = len(self._prim_ids)
        chained = self._chained
        self._chained = None
        if chained is not None and chained[0] is policy:
            self._prim_ids.extend(chained[1])
        else:
            first = len(self._primitives)
            self._primitives.extend(policy)
            self._prim_ids.extend(np.arange(first, first + n, dtype=np.int32))
        self._n_entries += n
        if n >= self._weights.shape[0]:
            self._weights = integer_powers(self.gamma, 2 * n)
        if n > self._room:
            self._make_room(n)
        assert self._bound is not None  # bound by _make_room, which the room test calls
        points, sizes, runs, origins = self._bound
        if self._keep_origins:
            self._joint_n += append_entries(
                outcomes, reached, start, origin, points, sizes, runs, origins, self._counts
            )
        else:
            self._joint_n += append_plain_entries(
                outcomes, reached, start, points, sizes, runs, self._counts
            )
        self._room -= n
        lengths = self._lengths.tolist()
        for store, m, length in zip(self._stores, self._added.tolist(), lengths, strict=True):
            if m:
                store.grew(m, length)

    def _make_room(self, n: int) -> None:
        """Room for ``n`` more entries in every store, and ``append_entries`` bound to the
        buffers' arrays as they now are. The bindings go first: a buffer referred to by nothing
        else gives its old rows back as it copies them (``buffers.grow``)."""
        self._bound = None
        need = max(n, _ROOM)
        # The starts' table is kept unless one of its arrays is about to be replaced (then it
        # goes first, as the bindings do: it refers to them).
        starts_grow = any(b.room < need for st in self._stores for b in st.starts.buffers())
        kept = None if starts_grow else self._starts_table
        self._starts_table = _NO_TABLE
        for store in self._stores:
            buffers = store.buffers()
            if any(buffer.room < need for buffer in buffers):
                store.index.rebind()  # its table holds the buffers' arrays too
            for buffer in buffers:
                buffer.reserve(need)
        self._room = min(b.room for store in self._stores for b in store.buffers())
        self._lengths[:] = [len(store) for store in self._stores]
        self._counts[RUNS] = [len(store.starts.runs) for store in self._stores]
        points = tuple(store.raw.data for store in self._stores)
        sizes = tuple(store.sizes.data for store in self._stores)
        starts = tuple(b.data for store in self._stores for b in store.starts.buffers())
        held = () if kept is None else kept.arrays
        if (
            kept is None
            or len(held) != len(starts)
            or any(a is not b for a, b in zip(held, starts, strict=True))
        ):  # grown, or replaced by a restore
            kept = ArrayTable(STARTS_LAYOUT * len(self._stores), starts)
        self._starts_table = kept
        origins = tuple(
            sizes[i] if store.origins is None else store.origins.data
            for i, store in enumerate(self._stores)
        )
        self._bound = _Bound(points, sizes, self._starts_table.table, origins)

    # -- the required read API -------------------------------------------------------------------

    def __len__(self) -> int:
        return self._n_entries

    def distinct_primitives(self) -> int:
        """How many primitives are stored (a chained policy's are its entries', not new)."""
        return len(self._primitives)

    def space_outcomes(self, i: int) -> np.ndarray:
        """Raw outcomes ``(m_i, dim_i)`` of every entry reaching space ``i``, insertion order."""
        return self._stores[i].raw.readonly()

    def outcome_rows(self, i: int) -> RowBuffer:
        """The buffer of space ``i``'s raw outcomes (the rows of ``space_outcomes``): the same
        object for the memory's life, its written rows never changed (a restore refills it in
        place), so that another structure can keep row numbers into it instead of copies (the
        interest trees, ``InterestModel.attach``)."""
        return self._stores[i].raw

    def space_sizes(self, i: int) -> np.ndarray:
        """Sizes ``(m_i,)`` of those entries."""
        return self._stores[i].sizes.readonly()

    def space_policies(self, i: int) -> PolicyView:
        """Those entries' policies: item ``j`` is ``(size_j, P)``."""
        s = self._stores[i]
        return PolicyView(self._primitives.view, self._prim_ids.view, s.starts, s.sizes.view)

    def space_count(self, i: int) -> int:
        return len(self._stores[i].sizes)

    def space_counts(self) -> list[int]:
        """Every space's entry count (``space_count``), in the spaces' order."""
        return [len(s.sizes) for s in self._stores]

    def reached_spaces(self) -> list[int]:
        """Indices of the spaces some entry reaches, ascending (a space's least entry size is
        0 while it has none)."""
        return [i for i, m in enumerate(self._min_sizes.tolist()) if m]

    def reaches_any(self) -> bool:
        """Whether some entry reaches some space (``bool(reached_spaces())``): the stores'
        entries are counted as they are written, so no list is built to be tested."""
        return self._joint_n > 0

    def draft_bounds(self, spaces: tuple[int, ...]) -> DraftBounds:
        """The bounds of a tuple of spaces side by side (made once per tuple), for
        denormalizing their subtasks in one operation."""
        bounds = self._draft_bounds.get(spaces)
        if bounds is None:
            metrics = [self._stores[s].metric for s in spaces]
            cuts, at = [], 0
            for m in metrics:
                cuts.append((at, at + m.dim))
                at += m.dim
            bounds = DraftBounds(
                np.concatenate([m.lo for m in metrics]),
                np.concatenate([m.width for m in metrics]),
                tuple(cuts),
            )
            self._draft_bounds[spaces] = bounds
        return bounds

    def min_size(self, i: int) -> int:
        """The smallest size of an entry reaching space ``i`` (0 if none)."""
        return int(self._min_sizes[i])

    def metric(self, i: int) -> Metric:
        return self._stores[i].metric

    def index_if_due(self, i: int) -> None:
        """Rebuild space ``i``'s index if a query of it would now: what a caller skipping a
        query whose answer it does not need does instead, since the rebuild schedule decides
        the tie order of later queries (``GroupedIndex.sync``)."""
        self._stores[i].index.sync()

    def origin(self, i: int, position: int) -> int:
        """The procedure whose whole execution entry ``position`` of space ``i`` is, -1 if
        none (a memory keeping origins)."""
        origins = self._stores[i].origins
        assert origins is not None, "this memory does not keep origins"
        return int(origins.view[position])

    def weights(self) -> np.ndarray:
        """``gamma ** size``, indexed by size."""
        return self._weights

    # -- queries ---------------------------------------------------------------------------------

    def best(self, i: int, goal: np.ndarray, max_size: int | None = None) -> BestEntry | None:
        """The entry of least ``perf = dn * gamma ** size`` for raw ``goal`` in space ``i``,
        among entries of size ``<= max_size``; ``None`` when there is none."""
        perf, d, j, near, size = self._stores[i].index.best_raw(goal, self._weights, max_size)
        if j < 0:
            return None
        return BestEntry(j, perf, d, size, near)

    def nearest_distance(self, i: int, point: np.ndarray) -> float:
        """``dn`` from raw ``point`` to the nearest outcome of space ``i`` (inf if none)."""
        store = self._stores[i]
        return store.index.nearest(store.metric.scale(point))[0]

    def distances(self, spaces: Sequence[int], points: Sequence[np.ndarray]) -> np.ndarray:
        """``D`` of the interest model for several (space, raw point) pairs at once: the ``dn``
        to the nearest outcome of that space, 1 where the space has none (capped at 1)."""
        return np.array(self.distance_list(spaces, points), dtype=float)

    def distance_list(self, spaces: Sequence[int], points: Sequence[np.ndarray]) -> list[float]:
        """``distances`` as a list of floats (what a learner reads: no array made and read
        back)."""
        if self._joint_n > self._joint_sync_at:
            n = self._joint_n
            self._joint_sync_at = n + max(MIN_TAIL, int(2 * math.sqrt(n)))
            self._joint_indexed = [len(store.raw) for store in self._stores]
        stores = self._stores
        indexed = self._joint_indexed
        out: list[float] = []
        for i, p in zip(spaces, points, strict=True):
            d = stores[i].index.nearest_mixed_raw(p, indexed[i])
            out.append(d if d < 1.0 else 1.0)
        return out

    def knn(self, i: int, goal: np.ndarray, k: int, size: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` entries of size ``size`` reaching space ``i`` nearest to ``goal`` by ``dn``:
        ``(dn ascending, positions)``."""
        return self._stores[i].index.knn_raw(goal, k, size)

    # The gathers below index with ``take``, a copy as fancy indexing makes, at a fraction of its
    # cost for a few rows. Positions are read from the filled rows' views (one out of range
    # raises); the primitives' arrays are read whole, at the rows those entries refer to.

    def policies(self, i: int, positions: np.ndarray, size: int) -> np.ndarray:
        """Policies of entries of one size, stacked ``(m, size, P)`` (a new array)."""
        store = self._stores[i]
        starts = store.starts.starts_at(positions, len(store))
        ids = self._prim_ids.data.take(starts[:, None] + np.arange(size))
        rows: np.ndarray = self._primitives.data.take(ids, axis=0)
        return rows

    def _entry_ids(self, i: int, position: int) -> np.ndarray:
        store = self._stores[i]
        size = store.sizes.view.item(position)  # a position out of range raises here
        a = store.starts.start_of(position, len(store))
        ids: np.ndarray = self._prim_ids.data[a : a + size]
        return ids

    def policy(self, i: int, position: int) -> np.ndarray:
        """The policy of one entry ``(size, P)`` (a new array)."""
        rows: np.ndarray = self._primitives.data.take(self._entry_ids(i, position), axis=0)
        return rows

    def chain(self, parts: Sequence[tuple[int, int]]) -> np.ndarray:
        """The policies of entries ``(space, position)`` one after the other, ``(n, P)``.

        The next ``add`` of this very array (a refined procedure executed) stores it as
        references to those entries' primitives, not as copies. The array is read-only so that
        it stays what it refers to."""
        rows: list[int] = []  # the entries' rows of _prim_ids, in order
        stores = self._stores
        for i, j in parts:
            store = stores[i]
            size = store.sizes.view.item(j)
            a = store.starts.start_of(j, len(store))
            rows += range(a, a + size)
        ids = self._prim_ids.data.take(rows)
        policy: np.ndarray = self._primitives.data.take(ids, axis=0)
        policy.flags.writeable = False
        self._chained = (policy, ids)
        return policy

    def entry_arrays(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Space ``i``'s raw outcomes, the policies' primitive ids and the primitives: the
        buffers whole (their rows past the filled ones too), for a compiled reader of entries
        at positions in range (``regression.gathered_prediction``, with ``entry_starts``).
        Valid until the next ``add``."""
        store = self._stores[i]
        return store.raw.data, self._prim_ids.data, self._primitives.data

    def entry_starts(self, i: int, positions: np.ndarray) -> np.ndarray:
        """Where the policies of space ``i``'s entries ``positions`` begin among the primitive
        ids (``entry_arrays``), int64."""
        store = self._stores[i]
        return store.starts.starts_at(positions, len(store))

    def outcomes_at(self, i: int, positions: np.ndarray | int) -> np.ndarray:
        """Raw outcomes of entries of space ``i``: one ``(dim,)`` or stacked ``(m, dim)``; a new
        array."""
        rows: np.ndarray = self._stores[i].raw.view.take(positions, axis=0)
        return rows

    # -- batched queries for the evaluation (exact) -----------------------------------------------

    def nearest_many(self, i: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For raw ``points (m, dim_i)``: ``dn`` to the nearest outcome and its position."""
        store = self._stores[i]
        return store.index.nearest_many(store.metric.scale(np.asarray(points, dtype=float)))

    def best_many(self, i: int, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For raw ``goals (m, dim_i)``: least ``perf`` and the chosen entry's position
        (``space_sizes(i)[position]`` is its size); ``(inf, -1)`` when the space is empty."""
        store = self._stores[i]
        return store.index.best_many(
            store.metric.scale(np.asarray(goals, dtype=float)), self._weights
        )
