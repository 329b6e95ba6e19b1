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


PROPERTIES = """
import os
from pathlib import Path
from hypothesis import given, strategies as st

def _record(name, x, s):
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    with open(Path(os.environ["DRAWS"]) / f"{name}.{worker}", "a") as fh:
        fh.write(f"{x!r} {s!r}\\n")
""" + "".join(
    f"""
@given(st.integers(), st.text(max_size=5))
def test_draw_{i}(x, s):
    _record("test_draw_{i}", x, s)
"""
    for i in range(6)
)


def _draws_by_test(tmp_path: Path, name: str, *args: str) -> dict[str, tuple[str, list[str]]]:
    """Each test's draws and the xdist worker that ran it, under ``CI=true``."""
    test = tmp_path / "test_properties.py"
    test.write_text(PROPERTIES)
    out = tmp_path / name
    out.mkdir()
    # Not this process' own xdist worker name (when the suite itself runs under xdist).
    base = {
        k: v
        for k, v in os.environ.items()
        if k not in ("CI", "HYPOTHESIS_PROFILE") and not k.startswith("PYTEST_XDIST_")
    }
    subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "tests.conftest", *args, str(test)],
        cwd=ROOT,
        env={**base, "DRAWS": str(out), "CI": "true"},
        check=True,
        capture_output=True,
    )
    by_test = {}
    for f in out.iterdir():
        test_name, worker = f.name.split(".")
        by_test[test_name] = (worker, f.read_text().splitlines())
    return by_test


def test_ci_draws_the_same_examples_in_every_xdist_worker(tmp_path: Path) -> None:
    """``./dev test`` runs the suite in xdist workers: each loads the ``ci`` profile, and a test
    draws what it draws in one process, whichever worker runs it."""
    serial = _draws_by_test(tmp_path, "serial", "-n", "0")
    spread = _draws_by_test(tmp_path, "spread", "-n", "2", "--dist", "load")
    assert {w for w, _ in serial.values()} == {"main"}
    assert {w for w, _ in spread.values()} == {"gw0", "gw1"}  # both workers drew
    assert sorted(serial) == sorted(spread) == [f"test_draw_{i}" for i in range(6)]
    for name, (_, draws) in serial.items():
        assert len(draws) >= 50 and spread[name][1] == draws, name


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
