"""What a plugin declares of itself: the light half that the server, the dashboard and ``Lab``
load (docs/plugins.md, "Two halves").

A declaration holds data (names, versions, settings models, shapes, labels) and callables that use
pydantic and numpy only; its ``implementation`` names, as ``"module:attr"``, the half that only a
worker imports (the world's engine, the learner's algorithm). The server validates a run's
settings and sizes its checks, storage, exports and views from declarations, so a bad setting is
a 422 naming the field and no engine module ever loads in a request.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel

from worker.plugins.spaces import OutcomeSpace

__all__ = [
    "LearnerDeclaration",
    "PolicySpace",
    "RecordField",
    "WorldDeclaration",
    "WorldShape",
]


@dataclass(frozen=True)
class PolicySpace:
    """A primitive's parameters (names and bounds) and the most primitives a policy chains."""

    parameters: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    max_size: int

    @property
    def size(self) -> int:
        """Parameters of one primitive: a policy of ``n`` primitives is ``(n, size)``."""
        return len(self.parameters)

    def to_dict(self) -> dict[str, object]:
        return {
            "parameters": list(self.parameters),
            "lo": list(self.lo),
            "hi": list(self.hi),
            "max_size": self.max_size,
            "size": self.size,
        }


@dataclass(frozen=True)
class WorldShape:
    """Everything whose width depends on a world: the policy's columns and the outcome spaces.

    The wire format, the server's checks, storage, exports and views take their widths from the
    run's shape, never from a global.
    """

    policy: PolicySpace
    spaces: tuple[OutcomeSpace, ...]

    @property
    def n_spaces(self) -> int:
        return len(self.spaces)

    @property
    def total_dim(self) -> int:
        """Columns of a packed outcome record (the spaces side by side)."""
        return sum(s.dim for s in self.spaces)

    @property
    def goal_width(self) -> int:
        """The widest space: goals and subtasks are NaN-padded to it in a batch."""
        return max(s.dim for s in self.spaces)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.spaces)

    def space(self, name: str) -> OutcomeSpace:
        """The space called ``name``; ``ValueError`` naming the known ones otherwise."""
        for s in self.spaces:
            if s.name == name:
                return s
        raise ValueError(f"space: unknown {name!r}; expected one of {', '.join(self.names)}")

    def to_dict(self) -> dict[str, object]:
        return {"policy": self.policy.to_dict(), "spaces": [s.to_dict() for s in self.spaces]}


@dataclass(frozen=True)
class RecordField:
    """A field a learner adds to its episode records, carried as one more batch member.

    ``tail`` is the trailing shape of one record's row (``()`` for a scalar); the batch member is
    ``(records, *tail)`` of ``dtype``. The core learners add none, so their batches and digests
    are the core fields alone.
    """

    name: str
    dtype: str
    tail: tuple[int, ...] = ()
    description: str = ""


@dataclass(frozen=True)
class WorldDeclaration:
    """A world: the body a learner acts with and the task spaces it is evaluated on."""

    name: str
    version: str
    label: str
    settings: type[BaseModel]
    # The policy space and outcome spaces for given settings (an arm's floor bounds its z).
    shape: Callable[[Any], WorldShape]
    # The benchmark's test points per space, raw units, in space order, for given settings.
    benchmark: Callable[[Any], tuple[np.ndarray, ...]]
    # "module:attr" of a callable (settings) -> engine with ``execute(policy)``; workers only.
    implementation: str
    # Whether a run gives the same bits on any CPU (docs/reliability.md). A world that cannot
    # promise it (one calling glibc's per-CPU maths, MuJoCo's) says False: its attempts record
    # their CPU and a resume on another kind of CPU is refused.
    cpu_independent: bool
    description: str = ""
    # What the world offers a learner: "sequences" (record k of a policy is what its first k + 1
    # primitives give), "procedures" (at least two spaces a procedure can chain).
    features: frozenset[str] = frozenset()
    # The spaces the policy-size analysis reads when the run's settings do not say.
    analysis_spaces: tuple[int, ...] = ()
    # "package:path/view.js": the world's dashboard view, an ES module served from its package.
    view: str | None = None
    # "module:attr" of the paper-specific claims check (light: the server imports it), if any.
    claims: str | None = None
    # Modules of the engine: a test checks the server process never imports them.
    engine_modules: tuple[str, ...] = ()
    order: int = 100


@dataclass(frozen=True)
class LearnerDeclaration:
    """A learner: an algorithm's name, settings and record fields; its code is loaded by workers."""

    name: str
    version: str
    label: str
    settings: type[BaseModel]
    # "module:attr" of the learner class (settings: RunSettings, world) -> learner; workers only.
    implementation: str
    # The settings it reads: grid cells differing only elsewhere are one run for it.
    reads: frozenset[str]
    description: str = ""
    # World features it requires (``WorldDeclaration.features``).
    needs: frozenset[str] = frozenset()
    # The strategies its records may hold (``worker.protocol.STRATEGIES``), for the views.
    strategies: tuple[str, ...] = ("random",)
    record_fields: tuple[RecordField, ...] = field(default=())
    # Record fields that depend on the run's settings: (learner section, world shape) -> fields,
    # in place of ``record_fields`` (the paper's IM-PB adds some for longer or nested procedures).
    record_fields_for: Callable[[Any, WorldShape], tuple[RecordField, ...]] | None = None
    # A colour for the charts ("#rrggbb"); None lets the dashboard pick from its palette.
    colour: str | None = None
    # Reads a ``learner`` section whose runs predate one of its settings: that setting
    # gets the value those runs ran with, not today's default (docs/plugins.md).
    stored: Callable[[dict[str, Any]], dict[str, Any]] | None = None
    order: int = 100

    def fields_for(self, section: Any, shape: WorldShape) -> tuple[RecordField, ...]:
        """The record fields of a run with this learner section in a world of this shape."""
        if self.record_fields_for is None:
            return self.record_fields
        return tuple(self.record_fields_for(section, shape))
