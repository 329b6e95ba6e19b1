"""``make_learner``: the one entry point the runner uses."""

from __future__ import annotations

from worker.learners.algorithms import LEARNERS, Learner
from worker.learners.buffers import return_freed_memory
from worker.settings import ALGORITHMS, RunSettings
from worker.world import World


def make_learner(settings: RunSettings, world: World | None = None) -> Learner:
    """The learner of ``settings.algorithm``, reset and ready to step.

    Raises ``ValueError`` naming ``algorithm`` for an unknown one.
    """
    return_freed_memory()  # a long run's memory stays what its data need (buffers.py)
    cls = LEARNERS.get(settings.algorithm)
    if cls is None:
        raise ValueError(
            f"algorithm: unknown {settings.algorithm!r}; expected one of {', '.join(ALGORITHMS)}"
        )
    return cls(settings, world).reset()
