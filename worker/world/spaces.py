"""The six outcome spaces, described once as data (docs/model.md, "Outcome spaces").

Every other part of the project (learners, evaluation, benchmark, server, dashboard) reads names,
dimensions, bounds and component names from here. An outcome record is packed as one vector of
``TOTAL_DIM`` numbers, the spaces side by side in index order, NaN where a space was not reached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from worker.world.config import WorldConfig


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


def outcome_spaces(config: WorldConfig | None = None) -> tuple[OutcomeSpace, ...]:
    """The spaces for a world configuration (the floor sets the lower ``z`` bound)."""
    config = config or WorldConfig()
    f = config.floor
    table = (
        ("Omega0", "arm tip", ("x", "y", "z"), (-1.0, -1.0, f), (1.0, 1.0, 1.0)),
        ("Omega1", "pen", ("x", "y", "z"), (-1.0, -1.0, f), (1.0, 1.0, 1.0)),
        ("Omega2", "drawing", ("xa", "ya", "xb", "yb"), (-1.0,) * 4, (1.0,) * 4),
        ("Omega3", "joystick 1", ("x", "y", "z"), (-1.0,) * 3, (1.0,) * 3),
        ("Omega4", "joystick 2", ("x", "y", "z"), (-1.0,) * 3, (1.0,) * 3),
        ("Omega5", "video-game character", ("x", "y"), (-1.0,) * 2, (1.0,) * 2),
    )
    spaces = []
    offset = 0
    for index, (name, label, comps, lo, hi) in enumerate(table):
        spaces.append(OutcomeSpace(index, name, label, comps, lo, hi, offset))
        offset += len(comps)
    return tuple(spaces)


SPACES: tuple[OutcomeSpace, ...] = outcome_spaces()
N_SPACES = len(SPACES)
TOTAL_DIM = sum(s.dim for s in SPACES)
SPACE_NAMES = tuple(s.name for s in SPACES)
