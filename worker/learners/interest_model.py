"""The interest model (docs/model.md, "Interest model"; the progress measures: docs/progress.md;
paper: SGIM-ACTS): region trees over every space, the points of each episode, and the three
modes choosing the next goal and strategy.

Every leaf of every space has a row (its *slot*) in one ``(leaves, strategies)`` table of
interests, kept up to date as points arrive, so that choosing a ``(leaf, strategy)`` in modes 2
and 3 is a couple of vectorized operations rather than a walk over all trees. When a leaf splits,
its left child takes its slot and its right child a new one. What a leaf's interest is, how it is
cut and where mode 3 aims in it are the progress measure's (``interest_tree``); the choice below
is the same for both measures.

Choices where the spec is silent:
- The ``(leaf, strategy)`` pairs are ordered by slot, then strategy; mode 3 takes the first of
  equal maxima in that order.
- Mode 3 in a leaf holding no point of the chosen strategy that it could aim at (possible only
  when every interest is 0 under ``memory``) draws the goal uniformly in the leaf, as mode 2
  would.
- Mode 1's "random strategy" is uniform over the model's strategies.
"""

from __future__ import annotations

from array import array
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from worker.learners.buffers import RowBuffer
from worker.learners.config import LearnerConfig
from worker.learners.interest_tree import GOAL, OUTCOME, SLOT, RegionTree, pick, total
from worker.world.spaces import OutcomeSpace


class Choice(NamedTuple):
    """A goal (normalized units) in a space, a strategy (index) and the mode that chose them
    (a named tuple: made every iteration, a third of a frozen dataclass's cost)."""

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
        # A slot's leaf: its node in its space's tree, and the space (machine ints, 4 bytes a
        # leaf, where a list held a pointer and an int object: ~5 bytes an IM-PB iteration).
        self._slot_node = array("i")
        self._slot_space = array("i")
        # Metric.normalize's operands, for the raw outcome points (``add_episode``).
        self._bounds = [np.stack([s.lo_array, s.hi_array - s.lo_array]) for s in self.spaces]
        self._dims = tuple(s.dim for s in self.spaces)
        self._set_table(np.zeros((64, n_s)))
        for i in range(len(self.trees)):
            self._new_slot(0, i)

    def _set_table(self, table: np.ndarray) -> None:
        """Make ``table`` (rows past the leaves' zero) the interest table, with its flat view
        (modes 2 and 3 read it whole, ``(slot, strategy)`` in order) and mode 2's scratch."""
        self._table = table
        self._flat = table.ravel()
        self._sums = np.empty(table.size)  # mode 2's running sums (``pick``)

    def _new_slot(self, node: int, space: int) -> int:
        slot = len(self._slot_node)
        if slot >= self._table.shape[0]:
            table = np.zeros((2 * self._table.shape[0], self._table.shape[1]))
            table[:slot] = self._table
            self._set_table(table)
        self.trees[space].set_slot(node, slot)
        self._slot_node.append(node)
        self._slot_space.append(space)
        return slot

    @property
    def n_leaves(self) -> int:
        return len(self._slot_node)

    def table(self) -> np.ndarray:
        """Interest of every ``(leaf slot, strategy)``."""
        return self._table[: len(self._slot_node)]

    # -- updating --------------------------------------------------------------------------------

    def add(self, space: int, point: np.ndarray, value: float, strategy: int, kind: int) -> None:
        """Add a point (normalized coordinates) of ``kind`` (``GOAL`` or ``OUTCOME``), storing
        ``value / K(strategy)``."""
        tree = self.trees[space]
        # The leaf's new interest for this strategy goes straight to the table.
        leaf, children = tree.insert(
            point, value / self.costs[strategy], strategy, kind, self._table
        )
        if children is not None:
            self._split(space, leaf, children)

    def add_episode(
        self,
        goal_space: int,
        goal: np.ndarray,
        value: float,
        strategy: int,
        points: Sequence[tuple[int, np.ndarray]],
        novelties: Sequence[float],
        rows: Sequence[int] | None = None,
    ) -> None:
        """An iteration's points: its goal (normalized) valued ``value``, then each credited
        ``(space, raw outcome)`` point valued its novelty, all of ``strategy``; the same as
        ``add`` of each in that order, with each outcome normalized by ``Metric.normalize``.
        ``rows``: each outcome's row in its space's source (``attach``), which then holds it:
        the trees keep the row's number, not a copy.

        One call an iteration; each point is a single compiled call that also normalizes it,
        with no numpy call of its own (an insert's cost is mostly per-call overhead)."""
        cost = self.costs[strategy]
        leaf, children = self.trees[goal_space].insert(
            goal, value / cost, strategy, GOAL, self._table
        )
        if children is not None:
            self._split(goal_space, leaf, children)
        bounds, trees = self._bounds, self.trees
        if rows is None:
            for (space, raw), novelty in zip(points, novelties, strict=True):
                # ``self._table`` read at each point: a split may have grown it.
                leaf, children = trees[space].insert(
                    raw, novelty / cost, strategy, OUTCOME, self._table, bounds[space]
                )
                if children is not None:
                    self._split(space, leaf, children)
            return
        for (space, _), novelty, row in zip(points, novelties, rows, strict=True):
            leaf, children = trees[space].insert_row(
                row, novelty / cost, strategy, OUTCOME, self._table
            )
            if children is not None:
                self._split(space, leaf, children)

    def attach(self, sources: Sequence[RowBuffer]) -> None:
        """Take each space's raw outcome rows (an episodic memory's, ``EpisodicMemory.
        outcome_rows``) as where ``add_episode``'s ``rows`` are, normalized with the space's
        bounds."""
        if len(sources) != len(self.trees):
            raise ValueError(f"interest model: {len(sources)} sources for {len(self.trees)} spaces")
        for tree, source, bounds in zip(self.trees, sources, self._bounds, strict=True):
            tree.attach(source, bounds)

    def _split(self, space: int, leaf: int, children: tuple[int, int]) -> None:
        """Give a leaf's slot to its left child and a new slot to its right child."""
        tree = self.trees[space]
        slot = int(tree.nodes[leaf, SLOT])
        left, right = children
        tree.set_slot(leaf, -1)
        tree.set_slot(left, slot)
        self._slot_node[slot] = left
        right_slot = self._new_slot(right, space)
        rows = tree.split_rows  # the children's interests, computed by the split
        self._table[slot] = rows[0]
        self._table[right_slot] = rows[1]

    # -- choosing --------------------------------------------------------------------------------

    def choose(self, rng: np.random.Generator) -> Choice:
        """Draw the mode, then the goal and strategy as that mode says."""
        c = self.config
        u = rng.random()
        n_s = len(self.strategies)
        if u < c.p_mode1:
            space = int(rng.integers(len(self.spaces)))
            goal = rng.random(self._dims[space])
            return Choice(1, space, goal, int(rng.integers(n_s)))
        table = self._flat[: len(self._slot_node) * n_s]  # ``table().ravel()``
        if u < c.p_mode1 + c.p_mode2:
            summed = total(table)  # ``table.sum()``, bit for bit
            if summed > 0:
                k = min(pick(table, rng.random() * summed, self._sums), table.size - 1)
            else:
                k = int(rng.integers(table.size))
            space, strategy = self._slot_space[k // n_s], k % n_s
            tree, node = self.trees[space], self._slot_node[k // n_s]
            return Choice(2, space, tree.point_in(node, rng.random(tree.dim)), strategy)
        k = int(table.argmax())
        space, strategy = self._slot_space[k // n_s], k % n_s
        tree, node = self.trees[space], self._slot_node[k // n_s]
        best = tree.best_index(node, strategy)
        if best < 0:
            goal = tree.point_in(node, rng.random(tree.dim))
        else:
            goal = tree.aim(node, best, rng.normal(0.0, c.mode3_noise, tree.dim))
        return Choice(3, space, goal, strategy)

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
