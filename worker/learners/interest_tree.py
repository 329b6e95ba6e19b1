"""One outcome space's partition into regions of interest (docs/model.md, "Interest model";
the progress measures: docs/progress.md).

A region is a box in normalized units. A tree keeps every point it was given, in arrival order:
coordinates, kind (a goal or an outcome), strategy, and value (already divided by the strategy's
cost). Leaves hold their points' arrival numbers, and what their interest needs of them, kept up
to date point by point. How a leaf's interest is computed from its points, how a full leaf is cut
and which point mode 3 aims at depend on the progress measure (``memory`` or ``sgim-acts``): the
two kinds of leaves below. A leaf holding more than ``threshold`` points is cut in two; where no
cut is allowed it waits for more points (and is tried again at each new point).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator, Sequence

import numpy as np
from numba import njit

from worker.learners.buffers import RowBuffer
from worker.settings import Progress

GOAL, OUTCOME = 0, 1
"""A point's kind: the goal of an episode, or an outcome it reached."""


def _candidates(
    coords: np.ndarray, lo: np.ndarray, hi: np.ndarray, min_width: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Candidate cut per dimension (the median of the points' coordinates; points ``< cut`` go
    left) and which are allowed: both sides hold a point and are at least ``min_width`` wide.
    Returns ``(cuts, left, n_left, n_right, ok)``, or ``None`` when no cut is allowed."""
    n = coords.shape[0]
    cuts = np.median(coords, axis=0)
    left = coords < cuts
    n_left = left.sum(axis=0)
    n_right = n - n_left
    ok = (n_left > 0) & (n_right > 0) & (cuts - lo >= min_width) & (hi - cuts >= min_width)
    if not ok.any():
        return None
    return cuts, left, n_left, n_right, ok


def _best(gap: np.ndarray, ok: np.ndarray, cuts: np.ndarray) -> tuple[int, float]:
    gap = np.where(ok, gap, -np.inf)
    dim = int(np.argmax(gap))  # first maximum: the lowest index among ties
    return dim, float(cuts[dim])


def choose_cut(
    coords: np.ndarray, interests: np.ndarray, lo: np.ndarray, hi: np.ndarray, min_width: float
) -> tuple[int, float] | None:
    """The ``memory`` measure's cut of a leaf: ``(dimension, cut)`` or ``None``.

    Among the allowed candidates, the largest ``|mean value left - mean value right|`` wins
    (all the points, whatever their kind and strategy); ties go to the lowest dimension.
    """
    found = _candidates(coords, lo, hi, min_width)
    if found is None:
        return None
    cuts, left, n_left, n_right, ok = found
    # Not ``interests @ left``: a matrix product goes to OpenBLAS, whose per-CPU kernels sum in
    # different orders; numpy's own reduction sums in one order on every CPU.
    sum_left = np.where(left, interests[:, None], 0.0).sum(axis=0)
    total = interests.sum()
    with np.errstate(invalid="ignore", divide="ignore"):
        gap = np.abs(sum_left / n_left - (total - sum_left) / n_right)
    return _best(gap, ok, cuts)


def competence_interest(goals: Sequence[float], outcomes: Sequence[float]) -> float:
    """The ``sgim-acts`` interest of one strategy in one region: ``lp + nov``.

    ``goals``: the values (competences) of its last ``window`` goal points, in arrival order;
    ``lp = |mean(newer half) - mean(older half)|`` (the older half is the first ``len // 2``),
    0 under two points. ``outcomes``: the values (novelties) of its last ``window`` outcome
    points; ``nov`` their mean, 0 if none.
    """
    n = len(goals)
    lp = 0.0
    if n >= 2:
        v = list(goals)
        h = n // 2
        lp = abs(sum(v[h:]) / (n - h) - sum(v[:h]) / h)
    m = len(outcomes)
    return lp + (sum(outcomes) / m if m else 0.0)


@njit(cache=True)
def _series_interests(
    values: np.ndarray, series: np.ndarray, groups: np.ndarray, n_strategies: int, window: int
) -> np.ndarray:
    """``group_interests``' loop, compiled: per group and strategy, the last ``window`` goals
    and outcomes gathered from the newest point back, then summed in arrival order."""
    n, n_groups = groups.shape
    out = np.zeros(n_groups)
    last = np.empty(window)  # newest first
    for g in range(n_groups):
        for s in range(n_strategies):
            terms = np.zeros(2)
            for kind in range(2):
                m = 0
                for i in range(n - 1, -1, -1):
                    if m < window and groups[i, g] and series[i] == 2 * s + kind:
                        last[m] = values[i]
                        m += 1
                if kind == 0:
                    if m >= 2:
                        h = m // 2
                        old = 0.0
                        for j in range(m - 1, m - h - 1, -1):
                            old += last[j]
                        new = 0.0
                        for j in range(m - h - 1, -1, -1):
                            new += last[j]
                        terms[0] = abs(new / (m - h) - old / h)
                elif m > 0:
                    total = 0.0
                    for j in range(m - 1, -1, -1):
                        total += last[j]
                    terms[1] = total / m
            out[g] += terms[0] + terms[1]
    return out


def group_interests(
    values: np.ndarray,
    strategies: np.ndarray,
    kinds: np.ndarray,
    groups: np.ndarray,
    n_strategies: int,
    window: int,
) -> np.ndarray:
    """``competence_interest`` summed over strategies, for several groups of points at once.

    ``groups`` is ``(n, G)`` boolean: column ``g`` selects the points (in arrival order) of group
    ``g``. Returns ``(G,)``. Compiled (numba, no fast-math): every sum runs in arrival order as
    ``competence_interest``'s do, so a group's interest has the same bits as the leaf holding
    exactly those points would have, on every CPU.
    """
    series = (2 * strategies.astype(np.int64) + kinds).astype(np.int64)
    return _series_interests(
        np.ascontiguousarray(values, dtype=np.float64),
        series,
        np.ascontiguousarray(groups, dtype=np.bool_),
        int(n_strategies),
        int(window),
    )


def choose_competence_cut(
    coords: np.ndarray,
    values: np.ndarray,
    strategies: np.ndarray,
    kinds: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    min_width: float,
    n_strategies: int,
    window: int,
) -> tuple[int, float] | None:
    """The ``sgim-acts`` measure's cut of a leaf: ``(dimension, cut)`` or ``None``.

    The same candidates as ``choose_cut``; each side's interest is the sum over strategies of
    ``competence_interest`` on that side's points of that strategy; the dimension kept is the
    allowed one where the two sides' interests differ most (ties: the lowest).
    """
    found = _candidates(coords, lo, hi, min_width)
    if found is None:
        return None
    cuts, left, _, _, ok = found
    d = coords.shape[1]
    sides = np.concatenate([left, ~left], axis=1)
    interest = group_interests(values, strategies, kinds, sides, n_strategies, window)
    return _best(np.abs(interest[:d] - interest[d:]), ok, cuts)


class _Points:
    """Every point of one tree, in arrival order: coordinates, value, strategy, kind.

    A leaf holds only the arrival numbers of its points: a point costs a few dozen bytes
    (an array object per point cost ~200), and a split or a best-point search reads the
    leaf's points in one fancy index.
    """

    def __init__(self, dim: int) -> None:
        self.coords = RowBuffer((dim,))
        self.values = RowBuffer(())
        self.strategies = RowBuffer((), np.int8)
        self.kinds = RowBuffer((), np.int8)

    def add(self, x: np.ndarray, value: float, strategy: int, kind: int) -> int:
        k = len(self.values)
        self.coords.append(x)
        self.values.append(value)
        self.strategies.append(strategy)
        self.kinds.append(kind)
        return k


class Region:
    """A box of a space; a leaf (with points) or an inner node (with two children).

    Subclasses hold what one progress measure's interest needs of a leaf's points."""

    __slots__ = ("cut", "dim", "hi", "ids", "left", "lo", "right", "slot", "store")

    def __init__(
        self, lo: np.ndarray, hi: np.ndarray, n_strategies: int, window: int, store: _Points
    ) -> None:
        self.lo = lo
        self.hi = hi
        self.dim = -1
        self.cut = 0.0
        self.left: Region | None = None
        self.right: Region | None = None
        self.store = store
        self.ids: list[int] = []  # its points' arrival numbers, in order
        self.slot = -1  # its row in the interest model's table, for a leaf

    @property
    def is_leaf(self) -> bool:
        return self.left is None

    @property
    def n_points(self) -> int:
        return len(self.ids)

    @property
    def coords(self) -> np.ndarray:
        """Its points' coordinates ``(n, dim)``, in arrival order."""
        return self.store.coords.view[self.ids]

    @property
    def values(self) -> np.ndarray:
        return self.store.values.view[self.ids]

    @property
    def strategies(self) -> np.ndarray:
        return self.store.strategies.view[self.ids]

    @property
    def kinds(self) -> np.ndarray:
        return self.store.kinds.view[self.ids]

    def interest(self, strategy: int) -> float:
        raise NotImplementedError

    def interest_row(self, n_strategies: int) -> list[float]:
        return [self.interest(s) for s in range(n_strategies)]

    def push(self, k: int, value: float, strategy: int, kind: int) -> None:
        """Take point ``k`` of the store (the newest of this leaf), interest up to date."""
        raise NotImplementedError

    def take(self, k: int, value: float, strategy: int, kind: int) -> None:
        """``push`` without bringing the interest up to date (``refresh`` does, once): a split
        hands its points to its children this way."""
        self.push(k, value, strategy, kind)

    def refresh(self) -> None:
        """Bring the interest up to date after ``take``."""

    def best_point(self, strategy: int) -> np.ndarray | None:
        """Mode 3's point for ``strategy`` (normalized coordinates), or ``None``."""
        raise NotImplementedError

    def become_inner(self) -> None:
        self.ids = []


class MemoryRegion(Region):
    """A leaf under ``memory``: its interest for a strategy is the mean value of its last
    ``window`` points of that strategy, goals and outcomes alike (0 if none)."""

    __slots__ = ("recent",)

    def __init__(
        self, lo: np.ndarray, hi: np.ndarray, n_strategies: int, window: int, store: _Points
    ) -> None:
        super().__init__(lo, hi, n_strategies, window, store)
        self.recent: list[deque[float]] = [deque(maxlen=window) for _ in range(n_strategies)]

    def interest(self, strategy: int) -> float:
        r = self.recent[strategy]
        return sum(r) / len(r) if r else 0.0

    def push(self, k: int, value: float, strategy: int, kind: int) -> None:
        self.ids.append(k)
        self.recent[strategy].append(value)

    def best_point(self, strategy: int) -> np.ndarray | None:
        """The point of highest value among all its points of ``strategy`` (first on ties)."""
        if not self.ids:
            return None
        ids = np.asarray(self.ids)
        mine = ids[self.store.strategies.view[ids] == strategy]
        if mine.size == 0:
            return None
        values = self.store.values.view[mine]
        values = np.where(np.isnan(values), -np.inf, values)  # a NaN never wins
        if not (values > -np.inf).any():
            return None
        best: np.ndarray = self.store.coords.view[mine[int(np.argmax(values))]].copy()
        return best

    def become_inner(self) -> None:
        super().become_inner()
        self.recent = []


class CompetenceRegion(Region):
    """A leaf under ``sgim-acts``: per strategy, the values of its last ``window`` goal points
    and the arrival numbers and values of its last ``window`` outcome points; its interest is
    ``competence_interest`` of those, kept as its two terms (a goal changes only ``lp``, an
    outcome only ``nov``)."""

    __slots__ = ("goals", "lp", "nov", "outcome_ids", "outcomes")

    def __init__(
        self, lo: np.ndarray, hi: np.ndarray, n_strategies: int, window: int, store: _Points
    ) -> None:
        super().__init__(lo, hi, n_strategies, window, store)
        self.goals: list[deque[float]] = [deque(maxlen=window) for _ in range(n_strategies)]
        self.outcomes: list[deque[float]] = [deque(maxlen=window) for _ in range(n_strategies)]
        self.outcome_ids: list[deque[int]] = [deque(maxlen=window) for _ in range(n_strategies)]
        self.lp = [0.0] * n_strategies
        self.nov = [0.0] * n_strategies

    def interest(self, strategy: int) -> float:
        return self.lp[strategy] + self.nov[strategy]

    def push(self, k: int, value: float, strategy: int, kind: int) -> None:
        self.ids.append(k)
        if kind == GOAL:
            goals = self.goals[strategy]
            goals.append(value)
            self.lp[strategy] = competence_interest(goals, ())
        else:
            outcomes = self.outcomes[strategy]
            outcomes.append(value)
            self.outcome_ids[strategy].append(k)
            self.nov[strategy] = sum(outcomes) / len(outcomes)

    def take(self, k: int, value: float, strategy: int, kind: int) -> None:
        self.ids.append(k)
        if kind == GOAL:
            self.goals[strategy].append(value)
        else:
            self.outcomes[strategy].append(value)
            self.outcome_ids[strategy].append(k)

    def refresh(self) -> None:
        for s, (goals, outcomes) in enumerate(zip(self.goals, self.outcomes, strict=True)):
            self.lp[s] = competence_interest(goals, ())
            self.nov[s] = sum(outcomes) / len(outcomes) if outcomes else 0.0

    def best_point(self, strategy: int) -> np.ndarray | None:
        """Among its last ``window`` outcome points of ``strategy``, the one of highest value
        (the most recent on ties; a NaN never wins)."""
        best, best_value = -1, -np.inf
        for k, v in zip(self.outcome_ids[strategy], self.outcomes[strategy], strict=True):
            if v >= best_value:  # False for a NaN
                best, best_value = k, v
        if best < 0:
            return None
        point: np.ndarray = self.store.coords.view[best].copy()
        return point

    def become_inner(self) -> None:
        super().become_inner()
        self.goals, self.outcomes, self.outcome_ids = [], [], []


class RegionTree:
    """The regions of one space, from the whole space (normalized ``[0, 1]^dim``) down."""

    def __init__(
        self,
        dim: int,
        n_strategies: int,
        *,
        window: int,
        threshold: int,
        min_width: float,
        progress: Progress,
    ) -> None:
        self.dim = dim
        self.n_strategies = n_strategies
        self.window = window
        self.threshold = threshold
        self.min_width = min_width
        self.progress = progress
        self._leaf_class = MemoryRegion if progress == "memory" else CompetenceRegion
        self.points = _Points(dim)
        self.root = self._region(np.zeros(dim), np.ones(dim))

    def _region(self, lo: np.ndarray, hi: np.ndarray) -> Region:
        return self._leaf_class(lo, hi, self.n_strategies, self.window, self.points)

    def leaf_for(self, x: np.ndarray) -> Region:
        node = self.root
        if node.left is None:
            return node
        xs = x.tolist()
        while node.left is not None:
            node = node.left if xs[node.dim] < node.cut else node.right  # type: ignore[assignment]
        return node

    def add(
        self, x: np.ndarray, value: float, strategy: int, kind: int
    ) -> tuple[Region, tuple[Region, Region] | None]:
        """Add a point (normalized coordinates). Returns the leaf it went to and, if that leaf
        split, its two children (the leaf is then an inner node)."""
        leaf = self.leaf_for(x)
        leaf.push(self.points.add(x, value, strategy, kind), value, strategy, kind)
        children = self._split(leaf) if leaf.n_points > self.threshold else None
        return leaf, children

    def _cut(self, leaf: Region, ids: np.ndarray, coords: np.ndarray) -> tuple[int, float] | None:
        values = self.points.values.view[ids]
        if self.progress == "memory":
            return choose_cut(coords, values, leaf.lo, leaf.hi, self.min_width)
        return choose_competence_cut(
            coords,
            values,
            self.points.strategies.view[ids],
            self.points.kinds.view[ids],
            leaf.lo,
            leaf.hi,
            self.min_width,
            self.n_strategies,
            self.window,
        )

    def _split(self, leaf: Region) -> tuple[Region, Region] | None:
        ids = np.asarray(leaf.ids)
        coords = self.points.coords.view[ids]
        cut = self._cut(leaf, ids, coords)
        if cut is None:
            return None
        dim, value = cut
        hi_left = leaf.hi.copy()
        hi_left[dim] = value
        lo_right = leaf.lo.copy()
        lo_right[dim] = value
        left = self._region(leaf.lo, hi_left)
        right = self._region(lo_right, leaf.hi)
        values = self.points.values.view[ids].tolist()
        strategies = self.points.strategies.view[ids].tolist()
        kinds = self.points.kinds.view[ids].tolist()
        below = (coords[:, dim] < value).tolist()
        for k, v, s, kd, b in zip(ids.tolist(), values, strategies, kinds, below, strict=True):
            (left if b else right).take(k, v, s, kd)
        left.refresh()
        right.refresh()
        leaf.dim, leaf.cut, leaf.left, leaf.right = dim, value, left, right
        leaf.become_inner()
        return left, right

    def leaves(self) -> Iterator[Region]:
        """Leaves in tree order (left before right, depth first)."""
        stack = [self.root]
        while stack:
            node = stack.pop()
            if node.left is None:
                yield node
            else:
                stack.append(node.right)  # type: ignore[arg-type]
                stack.append(node.left)
