"""The launch form's fields, read from the settings models so the defaults shown are the code's.

The learner and world sections are the installed plugins' (docs/plugins.md): every learner's
fields, each saying which learners have it (their settings models) and which read it (their
``reads``), and every world's fields, each saying which worlds have it. The form sends a field
only when one of the chosen algorithms (or the chosen world) has it: the server refuses a
learner setting that none of a sweep's algorithms has (``worker.settings.shared_learner_section``).
"""

from __future__ import annotations

import typing
from typing import Any

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from server.schemas.experiments import SweepSettings
from worker.grid import setting_kind
from worker.plugins import registry
from worker.settings import EvaluationConfig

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
    field = {
        "name": f"{path}.{name}",
        "label": name,
        "kind": setting_kind(info.annotation),
        "default": default,
        "description": info.description or "",
        **bounds,
    }
    # A setting of a few named values (a Literal, like learner.progress) is a choice among
    # them, not free text that only the server's 422 would correct.
    if typing.get_origin(info.annotation) is typing.Literal:
        values = typing.get_args(info.annotation)
        field["kind"] = "choice"
        field["options"] = [{"value": v, "label": str(v)} for v in values]
    return field


def _owned_fields(
    owners: dict[str, type[BaseModel]],
) -> tuple[dict[str, FieldInfo], dict[str, list[str]]]:
    """Every field of the owners' models (the first model's where two share a name: the paper's
    four learners share one) and, per field, the owners whose model has it."""
    seen: dict[str, FieldInfo] = {}
    has: dict[str, list[str]] = {}
    for owner, model in owners.items():
        for n, f in model.model_fields.items():
            seen.setdefault(n, f)
            has.setdefault(n, []).append(owner)
    return seen, has


def learner_fields() -> list[dict[str, Any]]:
    """Every installed learner's fields; ``learners``: the learners having it, ``read_by``: those
    of them that read it (a grid's cells differing only in it are one run for the others)."""
    found = registry.learners()
    seen, has = _owned_fields({n: d.settings for n, d in found.items()})
    out = []
    for n, f in seen.items():
        read_by = [a for a in has[n] if n in found[a].reads]
        out.append({**_field("settings.learner", n, f), "learners": has[n], "read_by": read_by})
    return out


def world_fields() -> list[dict[str, Any]]:
    """Every installed world's fields; ``worlds``: the worlds having it."""
    seen, has = _owned_fields({n: d.settings for n, d in registry.worlds().items()})
    return [{**_field("settings.world", n, f), "worlds": has[n]} for n, f in seen.items()]


def _run_fields() -> list[dict[str, Any]]:
    fields = SweepSettings.model_fields
    items = [_field("settings", "iterations", fields["iterations"])]
    worlds = registry.worlds()
    if len(worlds) > 1:  # a choice only when there is one to make
        items.append(
            {
                **_field("settings", "world_name", fields["world_name"]),
                "kind": "choice",
                "label": "world",
                "options": [{"value": n, "label": d.label} for n, d in worlds.items()],
            }
        )
    return items


def settings_fields() -> list[dict[str, Any]]:
    """Groups of fields; a field's ``name`` is its dotted path in ``ExperimentCreate``
    (``settings.learner.gamma``), which is also where a 422's ``loc`` points."""
    groups = []
    for key, title, sub in GROUPS:
        if sub is None:
            items = _run_fields()
        elif sub == "learner":
            items = learner_fields()
        elif sub == "world":
            items = world_fields()
        else:
            evaluation = EvaluationConfig.model_fields
            items = [_field("settings.evaluation", n, f) for n, f in evaluation.items()]
        groups.append({"key": key, "title": title, "fields": items})
    return groups


def launch_choices() -> dict[str, Any]:
    """The launch form's algorithms (what each reads and needs of a world) and worlds (what each
    offers), from the registry: every installed plugin, none named here."""
    learners = registry.learners()
    return {
        "reads": {a: sorted(d.reads) for a, d in learners.items()},
        "learners": [
            {"name": d.name, "label": d.label, "reads": sorted(d.reads), "needs": sorted(d.needs)}
            for d in learners.values()
        ],
        "worlds": [
            {
                "name": d.name,
                "label": d.label,
                "features": sorted(d.features),
                "analysis_spaces": list(d.analysis_spaces),
            }
            for d in registry.worlds().values()
        ],
    }
