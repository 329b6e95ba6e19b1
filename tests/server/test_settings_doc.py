"""docs/configuration.md's table of the server's settings is the model's (``server.settings_doc``):
a field added, renamed or re-described without the page regenerated fails here."""

from __future__ import annotations

from pathlib import Path

from server import settings_doc
from server.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


def test_the_configuration_page_holds_the_models_table() -> None:
    assert settings_doc.current() == settings_doc.table(), (
        "docs/configuration.md is out of date: run `./dev docs`"
    )
    assert settings_doc.write() is False  # what ./dev docs runs: nothing to rewrite


def test_the_table_has_a_row_per_field_each_described() -> None:
    rows = settings_doc.table().splitlines()[2:]
    assert [r.split(" | ")[0] for r in rows] == [
        f"| `{Settings.variable(f)}`" for f in Settings.model_fields
    ]
    assert all(f.description for f in Settings.model_fields.values())
    assert rows[2].startswith("| `IMPB_LEASE_SECONDS` | number, > 0 | `60` (1 min) | seconds a ")
    log_bytes = "| `IMPB_RUN_LOG_BYTES` | integer, >= 1024 (1 KiB) and <= 67108864 (64 MiB) |"
    assert rows[-1].startswith(log_bytes)


def test_a_stale_table_is_found_and_rewritten(tmp_path: Path) -> None:
    page = tmp_path / "configuration.md"
    stale = settings_doc.table().replace("seconds between lease-expiry sweeps", "old words")
    page.write_text(f"Prose.\n\n{settings_doc.BEGIN}\n{stale}\n{settings_doc.END}\nMore.\n")
    assert settings_doc.current(page) != settings_doc.table()
    assert settings_doc.write(page) and not settings_doc.write(page)
    assert settings_doc.current(page) == settings_doc.table()
    text = page.read_text()
    assert text.startswith("Prose.\n\n") and text.endswith(f"{settings_doc.END}\nMore.\n")


def test_the_readme_points_to_the_configuration_page() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "](docs/configuration.md)" in readme
