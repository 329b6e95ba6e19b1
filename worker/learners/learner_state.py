"""A core learner's state (``Learner.state()`` / ``Learner.restore(state)``): everything that
makes it what it is after some iterations, as a versioned dict of plain numpy arrays, numbers,
strings and lists/dicts of them (docs/plugins.md, "State, optionally"), never live objects.

What it holds: the iteration, the generator's state, the episodic memory with its indexes
(``memory_state``), the procedural memory (``procedural_memory_state``) and the interest model
with its trees (``interest_model_state``). Everything else a learner has (its configuration,
spaces, world, record fields) is built from the run's settings by ``reset()``, so ``restore``
on a fresh learner of the same settings is ``reset()`` and then these pieces, in place.

A subclass (a plugin's learner) that keeps attributes of its own beyond these has state this
module does not know: ``state()`` then raises ``StateUnsupported`` and a resumed run replays its
log instead, unless the subclass overrides ``state``/``restore`` to add its own.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from worker.checkpoint import rng_state_from_json, rng_state_to_json, settings_digest
from worker.learners.interest_model_state import interest_model_state, restore_interest_model
from worker.learners.memory_state import memory_state, restore_memory
from worker.learners.procedural_memory_state import (
    procedural_memory_state,
    restore_procedural_memory,
)

if TYPE_CHECKING:
    from worker.learners.algorithms import Learner

FORMAT = "impb-learner-state"
VERSION = 1

# The attributes ``__init__`` and ``reset`` give a core learner; any other is state unknown here.
KNOWN_ATTRIBUTES = frozenset(
    {
        "settings",
        "world",
        "config_",
        "world_",
        "spaces_",
        "rng_",
        "primitive_size_",
        "arity_",
        "memory_",
        "procedures_",
        "fields_",
        "interest_",
        "iteration_",
    }
)


class StateUnsupported(NotImplementedError):  # noqa: N818 - says what it is
    """This learner keeps state that ``state()`` cannot capture: resume by replaying."""


class StateRefused(ValueError):  # noqa: N818 - a kind of ValueError
    """A state that is not this learner's (another format, version, algorithm or run)."""


def learner_state(learner: Learner) -> dict[str, Any]:
    learner._ensure()
    unknown = sorted(set(vars(learner)) - KNOWN_ATTRIBUTES)
    if unknown:
        raise StateUnsupported(
            f"{type(learner).__name__} keeps {', '.join(unknown)}, which its state() does not "
            "capture"
        )
    return {
        "format": FORMAT,
        "version": VERSION,
        "algorithm": learner.algorithm,
        "settings_sha256": settings_digest(learner.settings),
        "iteration": int(learner.iteration_),
        "rng": rng_state_to_json(learner.rng_.bit_generator.state),
        "memory": memory_state(learner.memory_),
        "procedures": procedural_memory_state(learner.procedures_),
        "interest": None if learner.interest_ is None else interest_model_state(learner.interest_),
    }


def restore_learner(learner: Learner, state: dict[str, Any]) -> None:
    """``reset()``, then the state's pieces in place; ``StateRefused`` (the learner is then
    as after ``reset()``) when the state is not one of this learner's run."""
    learner.reset()
    try:
        _restore(learner, state)
    except StateRefused:
        learner.reset()
        raise
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        learner.reset()
        raise StateRefused(f"learner state: malformed ({type(exc).__name__}: {exc})") from None


def _restore(learner: Learner, state: dict[str, Any]) -> None:
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise StateRefused("learner state: not an impb learner state")
    if state.get("version") != VERSION:
        raise StateRefused(
            f"learner state: version {state.get('version')!r}, this worker reads {VERSION}"
        )
    if state.get("algorithm") != learner.algorithm:
        raise StateRefused(
            f"learner state: of {state.get('algorithm')!r}, not of {learner.algorithm!r}"
        )
    if state.get("settings_sha256") != settings_digest(learner.settings):
        raise StateRefused("learner state: of a run with other settings")
    if (state["interest"] is None) != (learner.interest_ is None):
        raise StateRefused("learner state: an interest model where the learner has none")
    learner.rng_.bit_generator.state = rng_state_from_json(state["rng"])
    restore_memory(learner.memory_, state["memory"])
    restore_procedural_memory(learner.procedures_, state["procedures"])
    if learner.interest_ is not None:
        restore_interest_model(learner.interest_, state["interest"])
    learner.iteration_ = int(state["iteration"])
