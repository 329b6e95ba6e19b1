"""Evaluation curves (docs/model.md, "Error"), computed incrementally.

The memory only grows, so the distance from a benchmark point to its nearest outcome can only go
down: the evaluator keeps, per benchmark point, the best distance so far, and at each evaluation
folds in only the outcomes added since the previous one (a k-d tree over the new outcomes, queried
at the benchmark points). The minimum over the batches is the minimum over the whole memory, so
the result equals brute force while each evaluation costs in proportion to the new outcomes, not
to the memory (which reaches ~100k entries in Omega0 at 25,000 iterations).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from worker.settings import EvaluationConfig
from worker.world.benchmark import benchmark_points
from worker.world.spaces import SPACES, OutcomeSpace


class Evaluator:
    """Incremental mean nearest-outcome distance to the benchmark, per space.

    ``add`` queues the outcomes new in memory for one space; ``evaluate`` folds the queued ones
    into the per-point best distances and returns one error per space (raw units; a space never
    reached scores ``config.unreached_error``). ``space_index`` is a position in ``spaces``.
    ``workers`` is the threads of each k-d tree query; 1 by default, as one evaluation of a
    500-iteration increment takes ~20 ms and a worker node runs one learner per core.
    """

    def __init__(
        self,
        spaces: Sequence[OutcomeSpace] = SPACES,
        config: EvaluationConfig | None = None,
        *,
        workers: int = 1,
        points: Sequence[np.ndarray] | None = None,
    ) -> None:
        self.spaces = tuple(spaces)
        self.config = config if config is not None else EvaluationConfig()
        self.workers = workers
        self.points = points
        # The run's world's benchmark (``WorldDeclaration.benchmark``); the arm's grid without one.
        self.benchmark_ = (
            tuple(np.asarray(p, dtype=float) for p in points)
            if points is not None
            else benchmark_points(self.spaces)
        )
        self.best_ = [np.full(len(points), np.inf) for points in self.benchmark_]
        self.n_outcomes_ = np.zeros(len(self.spaces), dtype=np.int64)
        self._pending: list[list[np.ndarray]] = [[] for _ in self.spaces]

    def add(self, space_index: int, outcomes_raw: np.ndarray) -> None:
        """Queue outcomes ``(k, dim)`` (raw units) newly reached in space ``space_index``."""
        if not 0 <= space_index < len(self.spaces):
            raise ValueError(f"space_index {space_index} is not in 0..{len(self.spaces) - 1}")
        dim = self.spaces[space_index].dim
        outcomes = np.asarray(outcomes_raw, dtype=float)
        if outcomes.ndim == 1 and outcomes.size == dim:
            outcomes = outcomes[None, :]
        if outcomes.ndim != 2 or outcomes.shape[1] != dim:
            raise ValueError(f"outcomes_raw must have shape (k, {dim}), got {outcomes.shape}")
        if not np.isfinite(outcomes).all():
            raise ValueError("outcomes_raw must be finite (an unreached space is not added)")
        if len(outcomes):
            self._pending[space_index].append(outcomes.copy())
            self.n_outcomes_[space_index] += len(outcomes)

    def _fold(self, space_index: int) -> None:
        """Lower the best distances of one space with its queued outcomes."""
        pending = self._pending[space_index]
        if not pending:
            return
        new = np.concatenate(pending) if len(pending) > 1 else pending[0]
        self._pending[space_index] = []
        best = self.best_[space_index]
        # No new outcome farther than the current worst point's best can improve any point (the
        # small margin keeps the pruning from dropping a rounding-level improvement).
        bound = float(best.max()) * (1.0 + 1e-9)
        dist, _ = cKDTree(new).query(
            self.benchmark_[space_index], k=1, distance_upper_bound=bound, workers=self.workers
        )
        np.minimum(best, dist, out=best)

    def state(self) -> dict[str, Any]:
        """What it has folded: per space the benchmark points' best distances and the outcome
        count (plain arrays, for a run's state: ``worker.run_state``). Taken after an
        ``evaluate`` (nothing queued), so that a restored evaluator goes on with the same bits
        that refolding the memory could only promise."""
        if any(self._pending):
            raise ValueError("evaluator state: outcomes queued and not yet folded")
        return {"best": [b.copy() for b in self.best_], "n_outcomes": self.n_outcomes_.copy()}

    def restore(self, state: dict[str, Any]) -> None:
        """Become the evaluator ``state`` was taken of (same spaces and benchmark)."""
        best = [np.asarray(b, dtype=float) for b in state["best"]]
        n = np.asarray(state["n_outcomes"], dtype=np.int64)
        if [b.shape for b in best] != [b.shape for b in self.best_] or n.shape != (
            len(self.spaces),
        ):
            raise ValueError("evaluator state: not of this run's benchmark")
        self.best_ = [b.copy() for b in best]
        self.n_outcomes_ = n.copy()
        self._pending = [[] for _ in self.spaces]

    def evaluate(self) -> np.ndarray:
        """Per-space errors ``(len(spaces),)`` of the memory added so far."""
        errors = np.empty(len(self.spaces))
        for i in range(len(self.spaces)):
            self._fold(i)
            reached = self.n_outcomes_[i] > 0
            errors[i] = self.best_[i].mean() if reached else self.config.unreached_error
        return errors


class Curves:
    """The evaluations of one run, per space and global (the mean of the spaces), as JSON.

    Format: ``{"iterations": [int], "spaces": {"Omega0": [float], ...}, "global": [float]}``.
    """

    def __init__(self, space_names: Sequence[str] | None = None) -> None:
        self.space_names = (
            tuple(s.name for s in SPACES) if space_names is None else tuple(space_names)
        )
        self.iterations: list[int] = []
        self.spaces: dict[str, list[float]] = {name: [] for name in self.space_names}
        self.global_: list[float] = []

    def append(self, iteration: int, errors: Sequence[float] | np.ndarray) -> None:
        """Record the evaluation of ``iteration`` (later than the last one recorded)."""
        values = np.asarray(errors, dtype=float)
        if values.shape != (len(self.space_names),):
            raise ValueError(
                f"errors must have shape ({len(self.space_names)},), got {values.shape}"
            )
        if self.iterations and iteration <= self.iterations[-1]:
            raise ValueError(f"iteration {iteration} is not after {self.iterations[-1]}")
        self.iterations.append(int(iteration))
        for name, value in zip(self.space_names, values, strict=True):
            self.spaces[name].append(float(value))
        self.global_.append(float(values.mean()))

    def __len__(self) -> int:
        return len(self.iterations)

    def to_dict(self) -> dict[str, Any]:
        return {
            "iterations": list(self.iterations),
            "spaces": {name: list(values) for name, values in self.spaces.items()},
            "global": list(self.global_),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Curves:
        """Rebuild from ``to_dict`` output; ``global`` is recomputed and must agree."""
        curves = cls(tuple(data["spaces"]))
        columns = [data["spaces"][name] for name in curves.space_names]
        for k, iteration in enumerate(data["iterations"]):
            curves.append(iteration, [column[k] for column in columns])
        stored = np.asarray(data.get("global", curves.global_), dtype=float)
        if not np.allclose(stored, curves.global_, rtol=1e-12, atol=0.0):
            raise ValueError("data['global'] is not the mean of data['spaces']")
        return curves

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> Curves:
        return cls.from_dict(json.loads(text))
