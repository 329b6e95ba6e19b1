"""The suite's hypothesis profiles (``tests/helpers/hypothesis_profiles.py``, loaded by
``tests/conftest.py``): CI draws the same examples on every machine and every run; elsewhere
hypothesis explores."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from hypothesis import settings

from tests.helpers import hypothesis_profiles

ROOT = Path(__file__).resolve().parents[1]
PROPERTY = """
import os
from hypothesis import given, strategies as st

@given(st.integers(), st.text(max_size=5))
def test_draw(x, s):
    with open(os.environ["DRAWS"], "a") as fh:
        fh.write(f"{x!r} {s!r}\\n")
"""


def _draws(tmp_path: Path, name: str, **env: str) -> list[str]:
    test = tmp_path / "test_property.py"
    test.write_text(PROPERTY)
    out = tmp_path / f"{name}.txt"
    base = {k: v for k, v in os.environ.items() if k not in ("CI", "HYPOTHESIS_PROFILE")}
    subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "tests.conftest", str(test)],
        cwd=ROOT,
        env={**base, "DRAWS": str(out), **env},
        check=True,
        capture_output=True,
    )
    return out.read_text().splitlines()


def test_ci_draws_the_same_examples_every_run(tmp_path: Path) -> None:
    first = _draws(tmp_path, "a", CI="true")
    # A different working directory and example database location change nothing under ci.
    second = _draws(tmp_path, "b", CI="true", HYPOTHESIS_STORAGE_DIRECTORY=str(tmp_path / "db"))
    assert len(first) >= 50 and first == second
    assert not (tmp_path / "db" / "examples").exists()  # no example database written


def test_the_profile_follows_the_environment() -> None:
    assert hypothesis_profiles.PROFILE in ("ci", "dev", "explore")
    ci, dev = settings.get_profile("ci"), settings.get_profile("dev")
    assert ci.derandomize and ci.database is None and ci.print_blob
    assert not dev.derandomize and dev.database is not None
    assert ci.deadline is None and dev.deadline is None  # no timed verdicts
    expected = os.environ.get("HYPOTHESIS_PROFILE") or (
        "ci" if os.environ.get("CI") == "true" else "dev"
    )
    assert expected == hypothesis_profiles.PROFILE
    assert settings.default.derandomize == (expected == "ci")
