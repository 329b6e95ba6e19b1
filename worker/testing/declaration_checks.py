"""What every declaration, world or learner, must hold: a registrable name and the strings that
identify it (its version, label and implementation)."""

from __future__ import annotations

from worker.plugins import LearnerDeclaration, WorldDeclaration
from worker.plugins.registry import NAME
from worker.testing.errors import ConformanceError


def check_identity(kind: str, declaration: WorldDeclaration | LearnerDeclaration) -> str:
    """The name and identifying strings of a ``kind`` ("world", "learner") declaration; the
    plugin's name as the messages say it (``world 'arm'``)."""
    raw = getattr(declaration, "name", None)
    name = f"{kind} {raw!r}"
    if not isinstance(raw, str) or not NAME.match(raw):
        raise ConformanceError(
            name, "name", "a name is 1-64 letters, digits or _.+- (a letter first)"
        )
    for field in ("version", "label", "implementation"):
        value = getattr(declaration, field, None)
        if not isinstance(value, str) or not value.strip():
            raise ConformanceError(name, field, f"must be a non-empty string, not {value!r}")
    return name
