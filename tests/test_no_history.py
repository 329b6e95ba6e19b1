"""The product's comments, docstrings and texts say what the code does and why, not its history.

Git holds the history; a sentence about it ("(issue 15)", "an earlier version walked ...",
"it now costs ...") tells a reader nothing about the code in front of them and turns false at
the next change. Scanned: worker/, server/, webui/ (its templates, scripts and styles; not
webui/static/vendor/), migrations/ and bench/. Rejected, case-insensitive (``HISTORY``):

- an issue number: ``issue 15``, ``Issue 2's target``, ``issue #7``, ``issues 3``;
- a version or release of the code itself: ``the first version``, ``an earlier version``,
  ``the previous version``, ``the old version``, ``the original implementation``, ``the first
  release``;
- a change: ``formerly``, ``used to be``, ``was changed``, ``before the change``, ``the old
  code``, ``is now answered``, ``now costs``, ``no longer needed``, ``were once``, ``once was``.

A benchmark states its target as ``Target: ...``; a migration's docstring says what it writes
and why, a run-time state stays as it is ("the run is no longer leased", "connected now").
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("worker", "server", "webui", "migrations", "bench", "examples")
SKIPPED = (ROOT / "webui" / "static" / "vendor",)
SUFFIXES = {".py", ".html", ".js", ".css", ".md", ".toml", ".txt"}

HISTORY: dict[str, re.Pattern[str]] = {
    "an issue number": re.compile(r"\bissues?\s*#?\d+", re.I),
    "a version of the code": re.compile(
        r"\b(previous|earlier|first|old|older|original|last)\s+"
        r"(version|release|implementation)s?\b",
        re.I,
    ),
    "a change": re.compile(
        r"\bformerly\b|\bused to be\b|(?<!nothing )\bwas changed\b"
        r"|\bbefore the change\b|\bthe old code\b"
        r"|\b(is|are|was|were)\s+now\s+(answered|computed|done|used|kept|stored|checked)\b"
        r"|\bnow costs\b|\bno longer (needed|used|required|supported)\b"
        r"|\b(were|was) once\b|\bonce (was|were)\b",
        re.I,
    ),
}


def product_files() -> list[Path]:
    files = []
    for package in SCANNED:
        for path in sorted((ROOT / package).rglob("*")):
            if (
                path.is_file()
                and path.suffix in SUFFIXES
                and "__pycache__" not in path.parts
                and not any(path.is_relative_to(skipped) for skipped in SKIPPED)
            ):
                files.append(path)
    return files


def history_hits(text: str) -> list[tuple[int, str, str]]:
    """(line, what, the matched words) of each sentence about the code's history in ``text``."""
    hits = []
    for number, line in enumerate(text.splitlines(), 1):
        for what, pattern in HISTORY.items():
            hits += [(number, what, m.group(0)) for m in pattern.finditer(line)]
    return hits


def test_no_product_file_narrates_its_history() -> None:
    files = product_files()
    assert len(files) > 100  # the scan reaches the product (a moved tree would scan nothing)
    offenders = [
        f"{path.relative_to(ROOT)}:{number}: {what}: {words!r}"
        for path in files
        for number, what, words in history_hits(path.read_text(encoding="utf-8"))
    ]
    assert offenders == []


@pytest.mark.parametrize(
    "text",
    [
        "# Live progress and failures (issue 15): what the worker is doing now",
        "Issue 2's target: at least 10,000 primitives/s on one core",
        "Target (issue #12): p95 <= 20 ms.",
        "compile it with numba: a first version walked segments",
        "(an earlier version used the best procedure's d*)",
        "or memory (D_before - D_after, the first version)",
        "1 was the first release's protocol",
        "the cache was changed from 10 s",
        "They were once answered by one more index and are now answered by the spaces' own",
        "a whole question now costs one compiled call",
        "the key formerly named foo",
    ],
)
def test_the_scan_rejects_each_kind_of_history(text: str) -> None:
    assert history_hits(text)


@pytest.mark.parametrize(
    "text",
    [
        "The run is no longer leased to us (expired and re-queued, cancelled, or finished).",
        "`${recent} workers are connected now.`",
        "Target: at least 10,000 primitives/s on one core (goal 30,000).",
        "the older half is the first ``len // 2``",
        "A claim without a version is protocol 1's, whose workers sent none",
        "the issue_token call makes a token",
        "a one-time code, exchanged once",
        "dangling rows: nothing was changed",
    ],
)
def test_the_scan_lets_the_code_as_it_is_through(text: str) -> None:
    assert history_hits(text) == []
