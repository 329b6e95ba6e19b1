"""The launch form's fields: the kind of each setting, shared with the run list's filters."""

from __future__ import annotations

from webui.forms import settings_fields
from worker import grid as grids


def test_setting_kinds_see_through_the_strict_number_types() -> None:
    """A tuple of strict integers (``Annotated`` items, which pydantic keeps) is a list of
    integers for the launch form and the run list alike; the form once took it for floats."""
    kinds = {f["name"]: f["kind"] for g in settings_fields() for f in g["fields"]}
    assert kinds["settings.evaluation.early"] == "int-list"
    assert kinds["settings.evaluation.analysis_spaces"] == "int-list"
    assert kinds["settings.world.reset_angles"] == "float-list"
    assert kinds["settings.iterations"] == "int" and kinds["settings.learner.gamma"] == "float"
    assert grids.setting_kind(bool) == "bool" and grids.setting_kind(str) == "text"


def test_a_setting_of_named_values_is_a_choice() -> None:
    """``learner.progress`` takes one of two names: the form offers them, not a text box."""
    fields = {f["name"]: f for g in settings_fields() for f in g["fields"]}
    progress = fields["settings.learner.progress"]
    assert progress["kind"] == "choice"
    assert [o["value"] for o in progress["options"]] == ["memory", "sgim-acts"]
    assert progress["default"] in {"memory", "sgim-acts"}
    assert fields["settings.learner.gamma"]["kind"] == "float"  # numbers stay typed in
