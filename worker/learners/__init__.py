"""The learners: IM-PB and its three baselines (docs/model.md, "The learners").

``make_learner(settings, world=None)`` is the one entry point the runner uses::

    learner = make_learner(settings)
    record = learner.step()        # one iteration -> EpisodeRecord
    records = learner.run(n)       # n more
    learner.iteration_, learner.memory_, learner.regions()

Names are imported lazily: the wire format (``worker.protocol``) needs only
``worker.learners.config``, and importing it must not pull in the algorithms (the server
imports the wire format and must never load the learners).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_WHERE = {
    "IMPB": "algorithms",
    "LEARNERS": "algorithms",
    "Learner": "algorithms",
    "RandomPB": "algorithms",
    "RandomPolicy": "algorithms",
    "SaggRiac": "algorithms",
    "ALGORITHMS": "config",
    "LearnerConfig": "config",
    "EpisodicMemory": "memory",
    "make_learner": "factory",
}


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'worker.learners' has no attribute {name!r}")
    return getattr(import_module(f"worker.learners.{module}"), name)


__all__ = sorted(_WHERE)
