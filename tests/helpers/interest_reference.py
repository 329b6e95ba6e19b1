"""The interest model as it was before its trees were compiled: Python leaves with ``deque``
windows and lists of point numbers, and a model holding ``Region`` objects per slot.

Kept as the oracle of ``test_interest_compiled``: the compiled trees (``worker/learners/
interest_tree.py``) must give the same table, the same splits and the same choices, bit for bit
(a run's episode log depends on them). Its design is described in that module and in
``worker/learners/interest_model.py``. Its sums were Python's ``sum``; they are ``plain_sum``
here, the same bits on Python 3.11 and the order every interpreter's compiled kernels keep
(3.12's ``sum`` compensates its roundings).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from worker.learners.buffers import RowBuffer
from worker.learners.config import LearnerConfig, Progress
from worker.learners.interest_tree import (
    GOAL,
    choose_competence_cut,
    choose_cut,
    competence_interest,
    plain_sum,
)
from worker.world.spaces import OutcomeSpace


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
        return plain_sum(r) / len(r) if r else 0.0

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
            self.nov[strategy] = plain_sum(outcomes) / len(outcomes)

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
            self.nov[s] = plain_sum(outcomes) / len(outcomes) if outcomes else 0.0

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


@dataclass(frozen=True)
class Choice:
    """A goal (normalized units) in a space, a strategy (index) and the mode that chose them."""

    mode: int
    space: int
    goal: np.ndarray
    strategy: int


class InterestModel:
    """Region trees of all spaces and the choice of goal and strategy."""

    def __init__(
        self,
        spaces: Sequence[OutcomeSpace],
        strategies: Sequence[str],
        costs: Sequence[float],
        config: LearnerConfig,
    ) -> None:
        self.spaces = tuple(spaces)
        self.strategies = tuple(strategies)
        self.costs = tuple(float(c) for c in costs)
        self.config = config
        c = config
        n_s = len(self.strategies)
        self.trees = [
            RegionTree(
                s.dim,
                n_s,
                window=c.interest_window,
                threshold=c.split_threshold,
                min_width=c.min_split_width,
                progress=c.progress,
            )
            for s in self.spaces
        ]
        self._slots: list[Region] = []
        self._slot_space: list[int] = []
        self._table = np.zeros((64, n_s))
        for i, tree in enumerate(self.trees):
            self._new_slot(tree.root, i)

    def _new_slot(self, leaf: Region, space: int) -> None:
        slot = len(self._slots)
        if slot >= self._table.shape[0]:
            table = np.zeros((2 * self._table.shape[0], self._table.shape[1]))
            table[:slot] = self._table
            self._table = table
        leaf.slot = slot
        self._slots.append(leaf)
        self._slot_space.append(space)

    @property
    def n_leaves(self) -> int:
        return len(self._slots)

    def table(self) -> np.ndarray:
        """Interest of every ``(leaf slot, strategy)``."""
        return self._table[: len(self._slots)]

    # -- updating --------------------------------------------------------------------------------

    def add(self, space: int, point: np.ndarray, value: float, strategy: int, kind: int) -> None:
        """Add a point (normalized coordinates) of ``kind`` (``GOAL`` or ``OUTCOME``), storing
        ``value / K(strategy)``."""
        x = np.minimum(np.maximum(point, 0.0), 1.0)
        leaf, children = self.trees[space].add(x, value / self.costs[strategy], strategy, kind)
        if children is None:
            # Only this strategy's interest changed.
            self._table[leaf.slot, strategy] = leaf.interest(strategy)
            return
        left, right = children
        left.slot = leaf.slot
        self._slots[leaf.slot] = left
        leaf.slot = -1
        self._new_slot(right, space)
        n_s = len(self.strategies)
        self._table[left.slot] = left.interest_row(n_s)
        self._table[right.slot] = right.interest_row(n_s)

    # -- choosing --------------------------------------------------------------------------------

    def choose(self, rng: np.random.Generator) -> Choice:
        """Draw the mode, then the goal and strategy as that mode says."""
        c = self.config
        u = rng.random()
        n_s = len(self.strategies)
        if u < c.p_mode1:
            space = int(rng.integers(len(self.spaces)))
            goal = rng.random(self.spaces[space].dim)
            return Choice(1, space, goal, int(rng.integers(n_s)))
        table = self.table().ravel()
        if u < c.p_mode1 + c.p_mode2:
            total = float(table.sum())
            if total > 0:
                k = int(np.searchsorted(np.cumsum(table), rng.random() * total, side="right"))
                k = min(k, table.size - 1)
            else:
                k = int(rng.integers(table.size))
            leaf, strategy = self._slots[k // n_s], k % n_s
            goal = leaf.lo + rng.random(leaf.lo.shape[0]) * (leaf.hi - leaf.lo)
            return Choice(2, self._slot_space[k // n_s], goal, strategy)
        k = int(np.argmax(table))
        leaf, strategy = self._slots[k // n_s], k % n_s
        best = leaf.best_point(strategy)
        if best is None:
            goal = leaf.lo + rng.random(leaf.lo.shape[0]) * (leaf.hi - leaf.lo)
        else:
            noise = rng.normal(0.0, c.mode3_noise, best.shape[0])
            goal = np.clip(best + noise, leaf.lo, leaf.hi)
        return Choice(3, self._slot_space[k // n_s], goal, strategy)

    # -- reporting -------------------------------------------------------------------------------

    def regions(self) -> dict[str, Any]:
        """Every leaf of every space: raw bounds, point count, interest per strategy name
        (``policy`` and ``procedure`` always present; 0 for a strategy the model lacks)."""
        out: dict[str, Any] = {}
        for space, tree in zip(self.spaces, self.trees, strict=True):
            lo, width = space.lo_array, space.hi_array - space.lo_array
            rows = []
            for leaf in tree.leaves():
                interest = {"policy": 0.0, "procedure": 0.0}
                for s, name in enumerate(self.strategies):
                    interest[name] = float(self._table[leaf.slot, s])
                rows.append(
                    {
                        "lo": (lo + leaf.lo * width).tolist(),
                        "hi": (lo + leaf.hi * width).tolist(),
                        "points": leaf.n_points,
                        "interest": interest,
                    }
                )
            out[space.name] = rows
        return out
