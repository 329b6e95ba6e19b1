"""``dn`` (docs/model.md, "Distance and performance") as a plain Euclidean distance after scaling.

``dn(a, b) = norm((a - b) / (hi - lo)) / sqrt(d)``. Mapping every outcome once to
``(x - lo) / (hi - lo) / sqrt(d)`` turns ``dn`` into the Euclidean distance of the scaled points,
so the nearest-neighbour indexes (KD-trees, brute force) work on scaled points directly and never
rescale at query time.

Two unit systems appear in the learners:
- *normalized* units: ``(x - lo) / (hi - lo)``, in ``[0, 1]`` per component (goals in the interest
  trees, the subtasks regressed by the procedural optimization, the noise ``sigma = 0.05``);
- *scaled* units: normalized divided by ``sqrt(d)``, the units of the indexes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from worker.world.spaces import OutcomeSpace


class Metric:
    """Unit conversions and ``dn`` for one outcome space."""

    def __init__(self, space: OutcomeSpace) -> None:
        self.space = space
        self.dim = space.dim
        self.lo = space.lo_array
        self.hi = space.hi_array
        self.width = self.hi - self.lo
        self.root = math.sqrt(self.dim)
        self._factor = 1.0 / (self.width * self.root)

    @property
    def factor(self) -> np.ndarray:
        """``scale(raw) = (raw - lo) * factor``."""
        return self._factor

    def scale(self, raw: np.ndarray) -> np.ndarray:
        """Raw outcome(s) -> scaled units (Euclidean distance there is ``dn``)."""
        out: np.ndarray = (raw - self.lo) * self._factor
        return out

    def normalize(self, raw: np.ndarray) -> np.ndarray:
        out: np.ndarray = (raw - self.lo) / self.width
        return out

    def denormalize(self, normalized: np.ndarray) -> np.ndarray:
        out: np.ndarray = self.lo + normalized * self.width
        return out

    def dn(self, a: np.ndarray, b: np.ndarray) -> NDArray[np.float64] | float:
        """``dn`` between raw outcomes, broadcasting over leading axes."""
        diff = (np.asarray(a, dtype=float) - np.asarray(b, dtype=float)) / self.width
        squared: NDArray[np.float64] | np.float64 = np.sum(diff * diff, axis=-1)  # a scalar for 1-D
        return np.sqrt(squared) / self.root
