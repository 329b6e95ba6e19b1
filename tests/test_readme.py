"""The README is a newcomer's page: at most 200 lines, the two set-up commands exactly as they
are (``./dev serve``, ``./dev test``), every page and picture it links there; the five-minute
walk-through itself is a browser test (tests/webui/test_readme_walkthrough.py)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SET_UP = [
    "./dev serve      # the main job: the server on 127.0.0.1:8000, SQLite in ./data, "
    "local workers",
    "./dev test       # the whole test suite (ruff and mypy, then pytest; starts PostgreSQL "
    "if present)",
]


def test_the_readme_is_at_most_200_lines() -> None:
    assert len(README.read_text(encoding="utf-8").splitlines()) <= 200


def test_the_set_up_is_exactly_the_two_commands() -> None:
    text = README.read_text(encoding="utf-8")
    section = text.split("## Set-up on a fresh machine", 1)[1].split("\n## ", 1)[0]
    commands = [line.strip() for line in section.splitlines() if line.startswith("    ")]
    assert commands == SET_UP
    assert "Two commands" in section
    for script in ("serve", "test"):
        assert f"{script})" in (ROOT / "dev").read_text(), script  # ./dev still has them


def test_every_link_of_the_readme_is_there() -> None:
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)", text)
    assert len(targets) > 10
    missing = [t for t in targets if not t.startswith("http") and not (ROOT / t).exists()]
    assert missing == []
