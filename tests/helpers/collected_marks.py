"""A pytest plugin (``-p tests.helpers.collected_marks``) writing, for every collected test in
order, its marks, xdist group and fixtures as JSON lines to ``$IMPB_COLLECTED_MARKS``: what
``tests/test_markers.py`` reads of a real collection of the whole suite."""

from __future__ import annotations

import json
import os

import pytest


def pytest_collection_finish(session: pytest.Session) -> None:
    """After every ``pytest_collection_modifyitems``: the marks given, the selection made."""
    items = session.items
    with open(os.environ["IMPB_COLLECTED_MARKS"], "w", encoding="utf-8") as out:
        for item in items:
            group = item.get_closest_marker("xdist_group")
            callspec = getattr(item, "callspec", None)
            row = {
                "nodeid": item.nodeid,
                "marks": sorted({m.name for m in item.iter_markers()}),
                "group": group.args[0] if group is not None else None,
                "fixtures": sorted(item.fixturenames),
                "db_url": callspec.params.get("db_url") if callspec is not None else None,
            }
            out.write(json.dumps(row) + "\n")
