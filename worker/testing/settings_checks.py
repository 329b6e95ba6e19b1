"""What every plugin's settings model must do: defaults that validate, bad values refused by
name. The server validates a run's settings with the model before anything runs (a 422 naming
the field), so a model that accepts anything lets a typo run for hours."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ValidationError

from worker.testing.errors import ConformanceError

# A value no setting's type takes: numbers, strings, literals, tuples of numbers and nested
# models all refuse a list holding a dict.
BAD_VALUE: list[dict[str, Any]] = [{"not": "a setting"}]
UNKNOWN_FIELD = "no_such_setting"


def check_defaults(plugin: str, model: Any) -> BaseModel:
    """The model's defaults, validated again from their JSON form (pydantic leaves defaults
    unvalidated): a default out of its own bounds would make every default run fail later."""
    if not (isinstance(model, type) and issubclass(model, BaseModel)):
        raise ConformanceError(plugin, "settings", f"{model!r} is not a pydantic model class")
    try:
        defaults = model()
        again = model.model_validate(defaults.model_dump(mode="json"))
    except ValidationError as exc:
        raise ConformanceError(
            plugin, "settings", f"the defaults of {model.__name__} do not validate: {exc}"
        ) from exc
    if again != defaults:
        raise ConformanceError(
            plugin, "settings", f"{model.__name__}'s defaults change when read back from JSON"
        )
    return defaults


def check_refusals(plugin: str, model: type[BaseModel], defaults: BaseModel) -> None:
    """Each field refuses ``BAD_VALUE`` with an error located at that field, and an unknown
    field is refused (``extra="forbid"``): the API's 422 must say which setting is wrong."""
    base = defaults.model_dump(mode="json")
    for name in model.model_fields:
        try:
            model.model_validate({**base, name: BAD_VALUE})
        except ValidationError as exc:
            where = {str(e["loc"][0]) if e["loc"] else "" for e in exc.errors()}
            if where != {name}:
                raise ConformanceError(
                    plugin,
                    "settings",
                    f"{model.__name__}.{name} = {BAD_VALUE!r} is refused at {sorted(where)}, "
                    f"not at {name!r}",
                ) from None
        else:
            raise ConformanceError(
                plugin, "settings", f"{model.__name__}.{name} accepts {BAD_VALUE!r}"
            )
    try:
        model.model_validate({**base, UNKNOWN_FIELD: 1})
    except ValidationError:
        return
    raise ConformanceError(
        plugin,
        "settings",
        f"{model.__name__} accepts an unknown field {UNKNOWN_FIELD!r} (a misspelt setting "
        "would be ignored): set model_config extra='forbid'",
    )


def check_settings(plugin: str, model: Any) -> BaseModel:
    """Both checks; the validated defaults."""
    defaults = check_defaults(plugin, model)
    check_refusals(plugin, type(defaults), defaults)
    return defaults
