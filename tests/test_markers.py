"""The suite's markers and xdist groups (``tests/fixtures/markers.py``) on a real collection of
the whole suite: each follows from a test's place and fixtures, ``./dev test --quick``'s
selection leaves out all four marks, and what one process must hold stays in one group."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.helpers.slow_tests import SLOW

ROOT = Path(__file__).resolve().parents[1]
QUICK = "not browser and not postgres and not slurm and not slow"


def _collected(tmp_path: Path, *args: str) -> list[dict[str, Any]]:
    out = tmp_path / "marks.jsonl"
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q"]
        + ["-p", "tests.helpers.collected_marks", *args],
        cwd=ROOT,
        env={**os.environ, "IMPB_COLLECTED_MARKS": str(out)},
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return [json.loads(line) for line in out.read_text().splitlines()]


@pytest.fixture(scope="module")
def collected(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    return _collected(tmp_path_factory.mktemp("marks"))


def _path(row: dict[str, Any]) -> str:
    return str(row["nodeid"]).split("::", 1)[0]


def test_the_marks_follow_from_the_place_and_the_fixtures(collected):
    by_mark: dict[str, set[str]] = {"browser": set(), "postgres": set(), "slurm": set()}
    for row in collected:
        marks, path = set(row["marks"]), _path(row)
        browser = path.startswith(("tests/webui/", "examples/")) and "browser" in row["fixtures"]
        assert ("browser" in marks) == browser, row["nodeid"]
        assert ("slurm" in marks) == path.startswith("tests/slurm/"), row["nodeid"]
        if row["db_url"] is not None:
            assert ("postgres" in marks) == (row["db_url"] == "postgresql"), row["nodeid"]
        for name in by_mark:
            if name in marks:
                by_mark[name].add(row["nodeid"])
    # Each mark is on tests of the kind it names (the suite has them all).
    assert "tests/webui/test_browser.py::test_launch_sweep_and_follow_it" in by_mark["browser"]
    # A plugin's view test under examples/ is one too: it shares the dashboard's Chromium session
    # and is left out of the quick selection with the others.
    assert any(n.startswith("examples/") for n in by_mark["browser"])
    assert any(
        row["db_url"] == "postgresql" and row["nodeid"] in by_mark["postgres"] for row in collected
    )
    assert any(n.startswith("tests/reliability/test_reap_race.py::") for n in by_mark["postgres"])
    assert len(by_mark["slurm"]) >= 4


def test_the_slow_list_names_collected_tests_and_their_module_groups_follow(collected):
    functions = {str(row["nodeid"]).split("[", 1)[0] for row in collected}
    assert set(SLOW) <= functions  # a renamed or removed test leaves the list
    for row in collected:
        if str(row["nodeid"]).split("[", 1)[0] in SLOW:
            assert "slow" in row["marks"], row["nodeid"]
    # The cross-CPU module fixture runs nine subprocesses: both of its tests are slow.
    cross = [r for r in collected if _path(r) == "tests/worker/test_cross_cpu.py"]
    assert cross and all("slow" in r["marks"] for r in cross)


def test_shared_state_stays_in_one_group_in_its_order(collected):
    nodeids = [str(row["nodeid"]) for row in collected]
    for name in ("slurm", "browser"):
        members = [i for i, row in enumerate(collected) if row["group"] == name]
        assert members and members == list(range(members[0], members[-1] + 1)), name
    browser = [nodeids[i] for i, row in enumerate(collected) if row["group"] == "browser"]
    in_file = [n for n in browser if n.startswith("tests/webui/test_browser.py::")]
    assert in_file == sorted(in_file, key=nodeids.index)
    # A module-scoped fixture: its module is one group (set up once, its tests in order).
    for path in ("tests/worker/test_cross_cpu.py", "tests/security/test_schemathesis.py"):
        groups = {row["group"] for row in collected if _path(row) == path}
        assert groups == {path}, (path, groups)


def test_the_quick_selection_leaves_out_all_four_marks(tmp_path: Path):
    quick = _collected(tmp_path, "-m", QUICK)
    assert quick  # the inner loop runs something
    for row in quick:
        assert not {"browser", "postgres", "slurm", "slow"} & set(row["marks"]), row["nodeid"]
