"""The launch form's fields, read from the settings models so the defaults shown are the code's."""

from __future__ import annotations

from typing import Any

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from server.schemas.experiments import SweepSettings
from worker.grid import section_models, setting_kind

GROUPS = (
    ("run", "Run", None),
    ("learner", "Learner", "learner"),
    ("evaluation", "Evaluation", "evaluation"),
    ("world", "World", "world"),
)
BOUNDS = {at.Ge: "ge", at.Gt: "gt", at.Le: "le", at.Lt: "lt"}


def _field(path: str, name: str, info: FieldInfo) -> dict[str, Any]:
    default = info.get_default(call_default_factory=True)
    if isinstance(default, tuple):
        default = list(default)
    bounds = {}
    for meta in info.metadata:
        for cls, key in BOUNDS.items():
            if isinstance(meta, cls):
                bounds[key] = getattr(meta, key)
    return {
        "name": f"{path}.{name}",
        "label": name,
        "kind": setting_kind(info.annotation),
        "default": default,
        "description": info.description or "",
        **bounds,
    }


def _section_fields(path: str, models: list[type[BaseModel]]) -> list[dict[str, Any]]:
    """Every field of a section's installed models (plugins'), the first model's where two
    share a name (the paper's four learners share one model)."""
    seen: dict[str, FieldInfo] = {}
    for model in models:
        for n, f in model.model_fields.items():
            seen.setdefault(n, f)
    return [_field(path, n, f) for n, f in seen.items()]


def settings_fields() -> list[dict[str, Any]]:
    """Groups of fields; a field's ``name`` is its dotted path in ``ExperimentCreate``
    (``settings.learner.gamma``), which is also where a 422's ``loc`` points."""
    fields = SweepSettings.model_fields
    groups = []
    for key, title, sub in GROUPS:
        if sub is None:
            items = [_field("settings", "iterations", fields["iterations"])]
        else:
            items = _section_fields(f"settings.{sub}", section_models(sub))
        groups.append({"key": key, "title": title, "fields": items})
    return groups
