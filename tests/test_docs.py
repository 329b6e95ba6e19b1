"""The repository documents its own model: no path into the specification kept outside it, every
``docs/model.md, "Section"`` citation names a section that exists, and the README links the
model and the architecture pages."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Written in two pieces so that this file does not match itself.
OUTSIDE_PATHS = ("shared" + "/spec", "shared" + "/paper")
SKIPPED_DIRS = {".git", ".venv", "__pycache__", "node_modules", ".pytest_cache", ".ruff_cache"}

# ``docs/model.md, "A"`` or with single quotes, maybe listing more: ``"A" and "B"``, ``"A", "B"``.
CITATION = re.compile(r"""docs/model\.md,\s*((?:["'][^"'\n]+["'](?:\s*(?:,|and|or)\s*)?)+)""")
QUOTED = re.compile(r"""["']([^"'\n]+)["']""")


def repository_files() -> list[Path]:
    """The files of the working tree: tracked or new, not ignored (git), else a walk."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
            cwd=ROOT,
            capture_output=True,
            check=True,
        ).stdout
        files = [ROOT / name for name in out.decode().split("\0") if name]
    except (OSError, subprocess.CalledProcessError):
        files = [p for p in ROOT.rglob("*") if p.is_file()]
    return [
        p
        for p in files
        if p.is_file()
        and not SKIPPED_DIRS & set(p.relative_to(ROOT).parts[:-1])
        and ".egg-info" not in str(p.relative_to(ROOT))
    ]


def text_of(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError):
        return None  # binary files (screenshots, caches) cite nothing


def model_sections() -> set[str]:
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    return {m.group(1).strip() for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*$", text, re.M)}


def test_no_file_cites_the_specification_outside_the_repository():
    offenders = []
    for path in repository_files():
        text = text_of(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            if any(p in line for p in OUTSIDE_PATHS):
                offenders.append(f"{path.relative_to(ROOT)}:{number}")
    assert offenders == []


def test_every_model_citation_names_an_existing_section():
    sections = model_sections()
    cited = 0
    missing = []
    for path in repository_files():
        text = text_of(path)
        if text is None or path == Path(__file__).resolve():
            continue  # this file's examples are not citations
        for match in CITATION.finditer(text):
            for title in QUOTED.findall(match.group(1)):
                cited += 1
                if title.strip() not in sections:
                    line = text.count("\n", 0, match.start()) + 1
                    missing.append(f"{path.relative_to(ROOT)}:{line}: {title!r}")
    assert missing == []
    assert cited >= 20  # the code does cite the model (and the pattern finds the citations)


def test_the_citation_pattern_reads_lists_and_both_quotes():
    text = """docs/model.md, "Contacts" and "Outcome spaces"; docs/model.md, 'Memory'."""
    titles = [t for m in CITATION.finditer(text) for t in QUOTED.findall(m.group(1))]
    assert titles == ["Contacts", "Outcome spaces", "Memory"]


def test_the_readme_links_the_model_and_the_architecture():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for page in ("docs/model.md", "docs/architecture.md"):
        assert f"]({page})" in readme, page
        assert (ROOT / page).is_file(), page
