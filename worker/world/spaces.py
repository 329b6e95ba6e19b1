"""The arm's six outcome spaces (docs/model.md, "Outcome spaces"), as the arm world declares them.

An outcome record is packed as one vector of ``TOTAL_DIM`` numbers, the spaces side by side in
index order, NaN where a space was not reached (``worker.plugins.spaces``).
"""

from __future__ import annotations

from worker.plugins.spaces import OutcomeSpace, packed
from worker.world.config import WorldConfig

__all__ = ["N_SPACES", "SPACES", "SPACE_NAMES", "TOTAL_DIM", "OutcomeSpace", "outcome_spaces"]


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
    return packed(table)


SPACES: tuple[OutcomeSpace, ...] = outcome_spaces()
N_SPACES = len(SPACES)
TOTAL_DIM = sum(s.dim for s in SPACES)
SPACE_NAMES = tuple(s.name for s in SPACES)
