"""An outcome space, as data: what a world declares of each of its task spaces (docs/plugins.md).

Every part of the lab (learners, evaluation, benchmark, server, dashboard) reads names,
dimensions, bounds and component names from a run's world's spaces. An outcome record is packed
as one vector of the spaces' summed dimensions, the spaces side by side in index order, NaN where
a space was not reached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class OutcomeSpace:
    """One task space: its index, name, bounds and the names of its components."""

    index: int
    name: str
    label: str
    components: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    offset: int  # where its components start in a packed outcome vector

    @property
    def dim(self) -> int:
        return len(self.components)

    @property
    def slice(self) -> slice:
        return slice(self.offset, self.offset + self.dim)

    @property
    def lo_array(self) -> NDArray[np.float64]:
        return np.asarray(self.lo, dtype=float)

    @property
    def hi_array(self) -> NDArray[np.float64]:
        return np.asarray(self.hi, dtype=float)

    def normalize(self, values: np.ndarray) -> NDArray[np.float64]:
        """Map raw values to ``[0, 1]`` per component (the learners' normalized units)."""
        out: NDArray[np.float64] = (np.asarray(values, dtype=float) - self.lo_array) / (
            self.hi_array - self.lo_array
        )
        return out

    def denormalize(self, values: np.ndarray) -> NDArray[np.float64]:
        out: NDArray[np.float64] = self.lo_array + np.asarray(values, dtype=float) * (
            self.hi_array - self.lo_array
        )
        return out

    def to_dict(self) -> dict[str, object]:
        return {
            "index": self.index,
            "name": self.name,
            "label": self.label,
            "components": list(self.components),
            "lo": list(self.lo),
            "hi": list(self.hi),
            "dim": self.dim,
        }


def packed(
    table: tuple[tuple[str, str, tuple[str, ...], tuple[float, ...], tuple[float, ...]], ...],
) -> tuple[OutcomeSpace, ...]:
    """Spaces from ``(name, label, components, lo, hi)`` rows, their offsets in row order."""
    spaces = []
    offset = 0
    for index, (name, label, comps, lo, hi) in enumerate(table):
        spaces.append(OutcomeSpace(index, name, label, tuple(comps), tuple(lo), tuple(hi), offset))
        offset += len(comps)
    return tuple(spaces)
