"""The import rules of the design card, checked on the source and in a fresh interpreter.

The server and the dashboard import worker/ data only (settings, wire format, world spaces,
grid and cell tables, checkpoint and journal formats), never learner code. One computing module
is allowed: ``worker.evaluation.claims``, the claims check (numpy and scipy only, data in,
verdicts out), because the server computes the verdicts of every grid cell for its API and must
give the very verdicts ``impb reproduce`` prints; no other ``worker.evaluation`` module (the
analysis, the curves, the figures) may be imported by them.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_worker_never_imports_server_or_webui():
    offenders = {
        str(p.relative_to(ROOT)): sorted(
            m for m in imported_modules(p) if m.split(".")[0] in {"server", "webui", "migrations"}
        )
        for p in (ROOT / "worker").rglob("*.py")
    }
    assert {k: v for k, v in offenders.items() if v} == {}


def test_server_and_dashboard_import_no_learner_code():
    """The server may import the world, the spaces and the wire format, never the learners."""
    for package in ("server", "webui"):
        for p in (ROOT / package).rglob("*.py"):
            bad = [
                m
                for m in imported_modules(p)
                if m == "worker.learners" or m.startswith("worker.learners.")
            ]
            assert not bad, f"{p.relative_to(ROOT)} imports {bad}"
    code = (
        "import sys, server.app, server.cli, server.claims, webui.install, worker.protocol; "
        "print(sorted(m for m in sys.modules if m.startswith('worker.learners')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    # The settings (part of the wire format) live in worker.settings: no learner module loads.
    assert out == "[]"


def test_a_compute_node_loads_no_web_or_database_code():
    code = (
        "import sys, worker.remote.agent, worker.runner, worker.learners.factory; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & "
        "{'server', 'webui', 'fastapi', 'sqlalchemy', 'alembic', 'uvicorn'}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    assert out == "[]"


def test_the_server_never_imports_the_dashboard():
    """webui imports the server's deps; the server finds the dashboard through the ``impb.apps``
    entry points (pyproject.toml) and never imports it back: no cycle between the two."""
    offenders = {
        str(p.relative_to(ROOT)): sorted(
            m for m in imported_modules(p) if m.split(".")[0] == "webui"
        )
        for p in (ROOT / "server").rglob("*.py")
    }
    assert {k: v for k, v in offenders.items() if v} == {}


SERVER_EVALUATION = {"worker.evaluation.claims"}  # the one computing module they may import


def test_server_and_dashboard_import_only_the_claims_check_of_the_evaluation():
    for package in ("server", "webui"):
        for p in (ROOT / package).rglob("*.py"):
            bad = [
                m
                for m in imported_modules(p)
                if (m == "worker.evaluation" or m.startswith("worker.evaluation."))
                and m not in SERVER_EVALUATION
            ]
            assert not bad, f"{p.relative_to(ROOT)} imports {bad}"
    code = (
        "import sys, server.app, server.claims, webui.install; "
        "print(sorted(m for m in sys.modules if m.startswith(('worker.evaluation', "
        "'worker.runner', 'worker.learners', 'worker.remote', 'worker.experiment'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    assert out == "['worker.evaluation', 'worker.evaluation.claims']"


def test_the_claims_check_is_pure_data():
    """numpy, scipy and the standard library only: nothing of the worker's runtime."""
    path = ROOT / "worker" / "evaluation" / "claims.py"
    third_party = {m.split(".")[0] for m in imported_modules(path)} - set(sys.stdlib_module_names)
    assert third_party <= {"numpy", "scipy"}, third_party
