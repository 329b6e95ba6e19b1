"""A run's state at a checkpoint: its learner's (``Learner.state()``) and its evaluator's, in
one container (``worker.state_container``), so that a resumed run restores them instead of
replaying its log (``worker.runner``; ``worker.checkpoint``'s docstring).

The evaluator is in it because folding outcomes is not free to redo (it is what the replay
repeats at each schedule point) and because its best distances are exactly what it had, which no
reasoning about refolding needs to promise. The curves are the checkpoint's own.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from worker.checkpoint import CheckpointError
from worker.state_container import Encoded, decode, encode

if TYPE_CHECKING:
    from worker.evaluation.curves import Evaluator
    from worker.learners.algorithms import Learner

FORMAT = "impb-run-state"
VERSION = 1


def has_state(learner: Any) -> bool:
    """Whether a learner offers ``state()`` and ``restore(state)`` (a plugin's may not)."""
    return callable(getattr(learner, "state", None)) and callable(getattr(learner, "restore", None))


def take(learner: Learner, evaluator: Evaluator, folded: list[int]) -> Encoded:
    """The run's state, encoded (the learner's ``state()`` may raise ``StateUnsupported``)."""
    return encode(
        {
            "format": FORMAT,
            "version": VERSION,
            "learner": learner.state(),
            "evaluator": evaluator.state(),
            "folded": [int(k) for k in folded],
        }
    )


def restore(
    data: bytes | memoryview, sha256: str, learner: Learner, evaluator: Evaluator
) -> list[int]:
    """Restore a fresh learner and evaluator from a verified container (the one ``sha256``
    names); returns ``folded``. Raises ``CheckpointError`` saying why it cannot."""
    doc = decode(data, sha256)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CheckpointError("state: not a run's state")
    if doc.get("version") != VERSION:
        raise CheckpointError(f"state: version {doc.get('version')!r}, this worker reads {VERSION}")
    try:
        learner.restore(doc["learner"])
        evaluator.restore(doc["evaluator"])
        folded = [int(k) for k in doc["folded"]]
    except (KeyError, TypeError, ValueError) as exc:  # StateRefused is a ValueError
        raise CheckpointError(f"state: {exc}") from None
    return folded
