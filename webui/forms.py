"""The launch form's fields, read from the settings models so the defaults shown are the code's."""

from __future__ import annotations

from typing import Any

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from server.schemas.experiments import SweepSettings
from worker.grid import setting_kind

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


def _model_fields(path: str, model: type[BaseModel]) -> list[dict[str, Any]]:
    return [_field(path, n, f) for n, f in model.model_fields.items()]


def settings_fields() -> list[dict[str, Any]]:
    """Groups of fields; a field's ``name`` is its dotted path in ``ExperimentCreate``
    (``settings.learner.gamma``), which is also where a 422's ``loc`` points."""
    fields = SweepSettings.model_fields
    groups = []
    for key, title, sub in GROUPS:
        if sub is None:
            items = [_field("settings", "iterations", fields["iterations"])]
        else:
            model = fields[sub].annotation
            assert isinstance(model, type) and issubclass(model, BaseModel)
            items = _model_fields(f"settings.{sub}", model)
        groups.append({"key": key, "title": title, "fields": items})
    return groups
