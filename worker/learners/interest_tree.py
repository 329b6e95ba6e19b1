"""One outcome space's partition into regions of interest (learners.md, "Interest model").

A region is a box in normalized units. Leaves hold their points in arrival order, each with an
interest and the strategy that produced it. A leaf's interest for a strategy is the mean interest
of its last ``window`` points of that strategy (0 if none). A leaf holding more than
``threshold`` points is cut in two by ``choose_cut``; where no cut is allowed it waits for more
points (and is tried again at each new point).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator

import numpy as np


def choose_cut(
    coords: np.ndarray, interests: np.ndarray, lo: np.ndarray, hi: np.ndarray, min_width: float
) -> tuple[int, float] | None:
    """The spec's cut of a leaf: ``(dimension, cut)`` or ``None`` when no cut is allowed.

    Candidate cut per dimension: the median of the points' coordinates. Points ``< cut`` go left.
    A candidate is allowed when both sides hold a point and both sides are at least
    ``min_width`` wide. Among the allowed, the largest ``|mean interest left - mean interest
    right|`` wins (all the points, whatever their strategy); ties go to the lowest dimension.
    """
    n = coords.shape[0]
    cuts = np.median(coords, axis=0)
    left = coords < cuts
    n_left = left.sum(axis=0)
    n_right = n - n_left
    ok = (n_left > 0) & (n_right > 0) & (cuts - lo >= min_width) & (hi - cuts >= min_width)
    if not ok.any():
        return None
    # Not ``interests @ left``: a matrix product goes to OpenBLAS, whose per-CPU kernels sum in
    # different orders; numpy's own reduction sums in one order on every CPU.
    sum_left = np.where(left, interests[:, None], 0.0).sum(axis=0)
    total = interests.sum()
    with np.errstate(invalid="ignore", divide="ignore"):
        gap = np.abs(sum_left / n_left - (total - sum_left) / n_right)
    gap = np.where(ok, gap, -np.inf)
    dim = int(np.argmax(gap))  # first maximum: the lowest index among ties
    return dim, float(cuts[dim])


class Region:
    """A box of a space; a leaf (with points) or an inner node (with two children)."""

    __slots__ = (
        "coords",
        "cut",
        "dim",
        "hi",
        "interests",
        "left",
        "lo",
        "recent",
        "right",
        "slot",
        "strategies",
    )

    def __init__(self, lo: np.ndarray, hi: np.ndarray, n_strategies: int, window: int) -> None:
        self.lo = lo
        self.hi = hi
        self.dim = -1
        self.cut = 0.0
        self.left: Region | None = None
        self.right: Region | None = None
        self.coords: list[np.ndarray] = []
        self.interests: list[float] = []
        self.strategies: list[int] = []
        self.recent: list[deque[float]] = [deque(maxlen=window) for _ in range(n_strategies)]
        self.slot = -1  # its row in the interest model's table, for a leaf

    @property
    def is_leaf(self) -> bool:
        return self.left is None

    @property
    def n_points(self) -> int:
        return len(self.interests)

    def interest(self, strategy: int) -> float:
        r = self.recent[strategy]
        return sum(r) / len(r) if r else 0.0

    def interest_row(self) -> list[float]:
        return [self.interest(s) for s in range(len(self.recent))]

    def _push(self, x: np.ndarray, interest: float, strategy: int) -> None:
        self.coords.append(x)
        self.interests.append(interest)
        self.strategies.append(strategy)
        self.recent[strategy].append(interest)

    def best_point(self, strategy: int) -> np.ndarray | None:
        """The point of highest interest among its points of ``strategy`` (first on ties)."""
        best, best_v = None, -np.inf
        for x, v, s in zip(self.coords, self.interests, self.strategies, strict=True):
            if s == strategy and v > best_v:
                best, best_v = x, v
        return best


class RegionTree:
    """The regions of one space, from the whole space (normalized ``[0, 1]^dim``) down."""

    def __init__(
        self, dim: int, n_strategies: int, *, window: int, threshold: int, min_width: float
    ) -> None:
        self.dim = dim
        self.n_strategies = n_strategies
        self.window = window
        self.threshold = threshold
        self.min_width = min_width
        self.root = Region(np.zeros(dim), np.ones(dim), n_strategies, window)

    def leaf_for(self, x: np.ndarray) -> Region:
        node = self.root
        while node.left is not None:
            node = node.left if x[node.dim] < node.cut else node.right  # type: ignore[assignment]
        return node

    def add(
        self, x: np.ndarray, interest: float, strategy: int
    ) -> tuple[Region, tuple[Region, Region] | None]:
        """Add a point (normalized coordinates). Returns the leaf it went to and, if that leaf
        split, its two children (the leaf is then an inner node)."""
        leaf = self.leaf_for(x)
        leaf._push(x, interest, strategy)
        children = self._split(leaf) if leaf.n_points > self.threshold else None
        return leaf, children

    def _split(self, leaf: Region) -> tuple[Region, Region] | None:
        coords = np.array(leaf.coords)
        interests = np.array(leaf.interests)
        cut = choose_cut(coords, interests, leaf.lo, leaf.hi, self.min_width)
        if cut is None:
            return None
        dim, value = cut
        hi_left = leaf.hi.copy()
        hi_left[dim] = value
        lo_right = leaf.lo.copy()
        lo_right[dim] = value
        left = Region(leaf.lo, hi_left, self.n_strategies, self.window)
        right = Region(lo_right, leaf.hi, self.n_strategies, self.window)
        for x, v, s in zip(leaf.coords, leaf.interests, leaf.strategies, strict=True):
            (left if x[dim] < value else right)._push(x, v, s)
        leaf.dim, leaf.cut, leaf.left, leaf.right = dim, value, left, right
        leaf.coords, leaf.interests, leaf.strategies = [], [], []
        leaf.recent = []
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
