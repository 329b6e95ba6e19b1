"""Plugins: the worlds and learners the lab runs, found through entry points (docs/plugins.md).

Light by design (pydantic and numpy): the server, the dashboard and ``Lab`` import it to validate
settings and to size everything from a run's world; only workers import an implementation.
"""

from worker.plugins.declarations import (
    LearnerDeclaration,
    PolicySpace,
    RecordField,
    WorldDeclaration,
    WorldShape,
)
from worker.plugins.registry import (
    UnknownPluginError,
    implementation,
    installed,
    learner,
    learners,
    world,
    worlds,
)
from worker.plugins.spaces import OutcomeSpace

__all__ = [
    "LearnerDeclaration",
    "OutcomeSpace",
    "PolicySpace",
    "RecordField",
    "UnknownPluginError",
    "WorldDeclaration",
    "WorldShape",
    "implementation",
    "installed",
    "learner",
    "learners",
    "world",
    "worlds",
]
