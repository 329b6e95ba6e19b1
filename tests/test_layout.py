"""The import rules of docs/architecture.md, checked on the source and in a fresh interpreter.

The server and the dashboard import worker/ data (settings, wire format, world spaces and
config, grid and cell tables, checkpoint and journal formats, errors), never learner code. Two
computing modules are allowed: ``worker.evaluation.claims``, the claims check (numpy and scipy
only, data in, verdicts out), because the server computes the verdicts of every grid cell for
its API and must give the very verdicts ``impb reproduce`` prints, and
``worker.numerics.sample_std``; no other ``worker.evaluation`` module (the analysis, the curves,
the figures) may be imported by them. The server's commands take ``worker.cli.arguments``'s
number types (``SERVER_MAY_IMPORT``, ``ONLY_HERE``); no module of either executes a world.
Inside worker/, imports go down ``WORKER_LAYERS``.
"""

from __future__ import annotations

import ast
import re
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


# The paper's learners' light halves: their package (whose ``__init__`` loads nothing), their
# declarations (the entry points) and their settings model.
LIGHT_HALVES = [
    "worker.learners",
    "worker.learners.config",
    "worker.learners.declarations",
    "worker.learners.procedure_fields",
]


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
        "import sys, server.app, server.cli, server.views.claims, webui.install, worker.protocol; "
        "import worker.plugins.registry as r; r.learners(), r.worlds(); "
        "print(sorted(m for m in sys.modules if m.startswith('worker.learners')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    # The settings (part of the wire format) live in worker.settings; of the learners, only their
    # plugins' declarations load (through the registry's entry points), never an algorithm.
    assert out == str(LIGHT_HALVES)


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


# The test suite's own layout: fixtures in conftest.py files or the tests/fixtures/ plugins the
# root conftest registers, helpers in tests/helpers/, and the product without test-only hooks.

TESTS = ROOT / "tests"
PRODUCT = ("worker", "server", "webui", "migrations")
# The removed ``--run-fn`` and a comment saying that a thing is there for the tests.
TEST_HOOK = re.compile(r"--run-fn|\brun_fn\b.*add_argument|#.*\bfor (the )?tests\b")


def _imports_with_names(path: Path) -> set[str]:
    """Every module ``path`` imports, and ``module.name`` for each name of a ``from`` import (a
    name may be a module: ``from tests.x import test_y``)."""
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = "." * node.level + (node.module or "")
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)
    return names


def test_no_test_edits_the_import_path():
    """The root is importable as it is (pytest's rootdir); a path edit would let a test import
    a module by a second name, as ``server_fixtures`` once was beside ``tests.server``."""
    edit = "sys" + ".path"  # spelt so that this file does not find itself
    offenders = [str(p.relative_to(ROOT)) for p in TESTS.rglob("*.py") if edit in p.read_text()]
    assert offenders == []


def test_no_test_module_imports_another_test_module_a_conftest_or_a_fixture_plugin():
    """Shared code is in tests/helpers/; fixtures are requested by name, never imported (a
    fixture imported and rebound by hand is a second copy pytest does not know is the same)."""
    offenders = {}
    for p in TESTS.rglob("*.py"):
        bad = sorted(
            m
            for m in _imports_with_names(p)
            if (last := m.rsplit(".", 1)[-1]).startswith("test_")
            or last == "conftest"
            or m.lstrip(".").startswith("tests.fixtures")
        )
        if bad:
            offenders[str(p.relative_to(ROOT))] = bad
    assert offenders == {}


def test_fixtures_are_defined_only_in_conftests_plugins_and_test_modules():
    """A fixture in a helper module would have to be imported to be seen: not allowed above."""
    offenders = []
    for p in (TESTS / "helpers").rglob("*.py"):
        tree = ast.parse(p.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and any(
                "fixture" in ast.unparse(d) for d in node.decorator_list
            ):
                offenders.append(f"{p.relative_to(ROOT)}:{node.name}")
    assert offenders == []


def _hidden_options(path: Path) -> list[str]:
    """``add_argument`` calls whose help is ``argparse.SUPPRESS``: options --help never shows."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "add_argument":
            for kw in node.keywords:
                if kw.arg == "help" and ast.unparse(kw.value).endswith("SUPPRESS"):
                    flags = [ast.unparse(a) for a in node.args]
                    out.append(f"{path.relative_to(ROOT)}: {' '.join(flags)}")
    return out


def test_the_product_has_no_hidden_or_test_only_options():
    """Every command-line option is documented (--help shows it) and none exists for the tests:
    a test that needs a worker to run another function starts ``tests.helpers.worker_with``,
    which hands it to the agent in-process."""
    hidden, test_hooks = [], []
    for package in PRODUCT:
        for p in (ROOT / package).rglob("*.py"):
            hidden += _hidden_options(p)
            text = p.read_text()
            test_hooks += [f"{p.relative_to(ROOT)}: {m.group(0)}" for m in TEST_HOOK.finditer(text)]
    assert hidden == [] and test_hooks == []


# The computing modules they may import: the claims check and its power (both pure data).
SERVER_EVALUATION = {"worker.evaluation.claims", "worker.evaluation.claims_power"}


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
        "import sys, server.app, server.views.claims as c, webui.install, "
        "worker.plugins.registry as r; r.learners(); c.claims_check(r.world('arm')); "
        "print(sorted(m for m in sys.modules if m.startswith(('worker.evaluation', "
        "'worker.runner', 'worker.learners', 'worker.remote', 'worker.experiment'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    # The learners' light halves, which the registry loads (LIGHT_HALVES), the claims check
    # (imported through the arm's declaration, ``WorldDeclaration.claims``, when first used) and
    # its power (the claims view sets an experiment's size against the paper's).
    assert out == str(
        sorted(
            ["worker.evaluation", "worker.evaluation.claims", "worker.evaluation.claims_power"]
            + LIGHT_HALVES
        )
    )


# What the claims check (which the server imports) may import of the worker: numpy-only
# numerics, never the worker's runtime.
CLAIMS_MAY_IMPORT = {"worker.numerics.sample_std"}


def test_the_claims_check_is_pure_data():
    """numpy, scipy, the standard library and numpy-only numerics: nothing of the worker's
    runtime."""
    path = ROOT / "worker" / "evaluation" / "claims.py"
    modules = imported_modules(path) - CLAIMS_MAY_IMPORT
    third_party = {m.split(".")[0] for m in modules} - set(sys.stdlib_module_names)
    assert third_party <= {"numpy", "scipy"}, third_party
    for name in CLAIMS_MAY_IMPORT:
        allowed = ROOT / Path(*name.split(".")).with_suffix(".py")
        libraries = {m.split(".")[0] for m in imported_modules(allowed)}
        assert libraries - set(sys.stdlib_module_names) <= {"numpy"}, (name, libraries)


# The nearest-neighbour index (worker/learners/nn/): which of its modules each may import, at
# module or function level. The searches import none of the others; the build writes the
# searches' node table (its column numbers come from ``search``); the searches' table entries
# call the searches; the grouped index builds trees and asks the searches, most through those
# entries. The package itself imports none of them.
NN = ROOT / "worker" / "learners" / "nn"
NN_PACKAGE = "worker.learners.nn"
NN_MAY_IMPORT: dict[str, set[str]] = {
    "__init__": set(),
    "search": set(),
    "build": {"search"},
    "search_entry": {"search"},  # the searches called with one table of the index's arrays
    "index": {"search", "build", "search_entry"},
    "index_state": {"index"},  # a GroupedIndex's state (its levels rebuilt through index)
}


def _nn_modules_imported(path: Path) -> set[str]:
    """The modules of the index ``path`` imports, wherever the import statement is."""
    found = set()
    for name in _imports_with_names(path):
        assert not name.startswith("."), f"{path.relative_to(ROOT)}: relative import {name}"
        if name.startswith(NN_PACKAGE + "."):
            found.add(name[len(NN_PACKAGE) + 1 :].split(".")[0])
    return found


def test_the_nearest_neighbour_index_imports_one_way():
    modules = {p.stem: p for p in NN.glob("*.py")}
    assert set(modules) == set(NN_MAY_IMPORT), "a new module of the index needs its place here"
    offenders = {
        name: sorted(extra)
        for name, path in modules.items()
        if (extra := _nn_modules_imported(path) - NN_MAY_IMPORT[name])
    }
    assert offenders == {}


# Inside worker/, its packages and top-level modules in layers, top to bottom
# (docs/architecture.md, "Packages and imports"): a module imports only from the layers below its
# own, never up, never sideways into another unit of its layer (remote/ and experiment/ never
# import each other, nor do learners/ and evaluation/).
WORKER_LAYERS: tuple[frozenset[str], ...] = (
    frozenset({"cli", "warm", "testing"}),
    frozenset({"remote", "experiment"}),
    frozenset({"runner"}),
    frozenset({"run_state"}),
    frozenset({"learners", "evaluation"}),
    frozenset({"state_container"}),
    frozenset({"checkpoint", "journal", "cells"}),
    frozenset({"protocol", "grid"}),
    frozenset({"settings"}),
    frozenset({"world"}),
    frozenset({"plugins"}),
    frozenset({"numerics", "settings_types", "errors", "platform_info", "rate_clock"}),
    frozenset({"__init__"}),
)
# The one import that goes up: ``from worker import Lab`` (the notebook client's public name),
# loaded by the package's ``__getattr__`` on first use.
WORKER_UPWARD = {("worker/__init__.py", "remote")}


def _modules_imported(path: Path) -> set[str]:
    """The modules ``path`` imports, at any level: ``from a import b`` is ``a.b`` where ``b`` is a
    module of the repository, else ``a``."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = ROOT / Path(*node.module.split("."), alias.name)
                is_module = sub.with_suffix(".py").is_file() or (sub / "__init__.py").is_file()
                found.add(f"{node.module}.{alias.name}" if is_module else node.module)
    return found


def _worker_unit(module: str) -> str | None:
    """The top-level package or module of worker/ that ``module`` is in (``__init__``: the
    package itself, its ``__version__``); None outside worker/."""
    parts = module.split(".")
    if parts[0] != "worker":
        return None
    return parts[1] if len(parts) > 1 else "__init__"


def test_inside_the_worker_imports_go_down_the_layers():
    layer = {unit: i for i, units in enumerate(WORKER_LAYERS) for unit in units}
    units = {p.stem for p in (ROOT / "worker").glob("*.py")} | {
        p.parent.name for p in (ROOT / "worker").glob("*/__init__.py")
    }
    assert units == set(layer), "a new module of worker/ needs its layer here"
    offenders = []
    for path in (ROOT / "worker").rglob("*.py"):
        rel = path.relative_to(ROOT)
        source = _worker_unit(".".join(rel.with_suffix("").parts))
        assert source is not None
        for module in _modules_imported(path):
            target = _worker_unit(module)
            if target is None or target == source or (str(rel), target) in WORKER_UPWARD:
                continue
            if layer[target] <= layer[source]:
                offenders.append(f"{rel}: {module}")
    assert sorted(offenders) == []


# What server/ and webui/ may import of worker/: its data, three numpy-only computations (the
# claims check, its power and the sample standard deviation), the exceptions the command line
# and the forms report with; and, for each package, what only it may import.
SERVER_MAY_IMPORT = {
    "worker",
    "worker.settings",
    "worker.settings_types",
    "worker.protocol",
    "worker.grid",
    "worker.cells",
    "worker.checkpoint",
    "worker.state_container",
    "worker.journal",
    "worker.errors",
    "worker.world.spaces",
    "worker.world.config",
    "worker.plugins",
    "worker.plugins.registry",
    "worker.plugins.declarations",
    "worker.plugins.spaces",
    "worker.evaluation.claims",
    "worker.evaluation.claims_power",
    "worker.numerics.sample_std",
}
ONLY_HERE = {
    # the argparse number types every ``impb`` command shares (``serve``, ``token``, ``db``)
    "server": {"worker.cli.arguments"},
}


def test_server_and_dashboard_import_of_the_worker_only_what_the_architecture_lists():
    offenders = []
    for package in ("server", "webui"):
        for path in (ROOT / package).rglob("*.py"):
            rel = path.relative_to(ROOT)
            allowed = (
                SERVER_MAY_IMPORT | ONLY_HERE.get(package, set()) | ONLY_HERE.get(str(rel), set())
            )
            offenders += [
                f"{rel}: {m}"
                for m in _modules_imported(path)
                if _worker_unit(m) is not None and m not in allowed
            ]
    assert sorted(offenders) == []


PARSER_CALLS = {
    "ArgumentParser",
    "add_argument",
    "add_parser",
    "add_subparsers",
    "add_argument_group",
    "add_mutually_exclusive_group",
}


def _parser_calls(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            name = getattr(node.func, "attr", None) or getattr(node.func, "id", None)
            if name in PARSER_CALLS:
                out.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name}")
    return out


def test_command_line_parsers_live_in_the_command_packages():
    """worker/'s parsers are in worker/cli/ (its modules read the parsed options, never build
    them); the server's sub-commands in its ``cli`` module; webui/ and migrations/ have none."""
    offenders = []
    for package in PRODUCT:
        for path in (ROOT / package).rglob("*.py"):
            rel = path.relative_to(ROOT)
            if rel.parts[:2] == ("worker", "cli") or (package == "server" and path.stem == "cli"):
                continue
            offenders += _parser_calls(path)
    assert offenders == []
    assert _parser_calls(ROOT / "worker" / "cli" / "worker.py")  # the scan sees a parser


def test_the_product_never_imports_the_benchmarks_or_the_tests():
    """bench/ and tests/ import the product; nothing of the product imports them, and the
    benchmarks import no test code."""
    offenders = []
    for package in (*PRODUCT, "bench"):
        banned = {"tests"} if package == "bench" else {"tests", "bench"}
        for path in (ROOT / package).rglob("*.py"):
            offenders += [
                f"{path.relative_to(ROOT)}: {m}"
                for m in _modules_imported(path)
                if m.split(".")[0] in banned
            ]
    assert offenders == []


# The server's rooms (server/http, server/stores, server/views; their docstrings and
# docs/architecture.md, "The server's rooms"): which of the server's packages each may import,
# at module or function level. ``server.errors`` and ``server.settings`` are shared by all.
SERVER = ROOT / "server"
ROOM_MAY_IMPORT: dict[str, set[str]] = {
    "http": {"server.errors", "server.settings", "server.http"},
    "stores": {"server.errors", "server.settings", "server.db", "server.schemas", "server.stores"},
    "views": {
        "server.errors",
        "server.settings",
        "server.db",
        "server.schemas",
        "server.stores",
        "server.views",
    },
}
# The modules that answer HTTP requests: they call stores and views, never the ORM.
ROUTE_MODULES = [*sorted((SERVER / "api" / "routes").glob("*.py")), ROOT / "webui" / "api.py"]
ROUTE_MODULES.append(ROOT / "webui" / "pages.py")
ORM_NAMES = {"select", "Session", "sessionmaker", "transaction", "session", "scalars", "scalar"}


def _server_modules(path: Path) -> set[str]:
    """The ``server`` (and ``webui``) modules ``path`` imports, anywhere in it."""
    found = set()
    for name in _imports_with_names(path):
        assert not name.startswith("."), f"{path.relative_to(ROOT)}: relative import {name}"
        if name.split(".")[0] in {"server", "webui"}:
            found.add(name)
    return found


def _allowed(name: str, allowed: set[str]) -> bool:
    return any(name == a or name.startswith(a + ".") for a in allowed) or name == "server"


def test_each_room_imports_only_what_its_docstring_allows():
    offenders = {}
    for room, allowed in ROOM_MAY_IMPORT.items():
        package = SERVER / room
        doc = ast.get_docstring(ast.parse((package / "__init__.py").read_text())) or ""
        assert "import" in doc, f"server/{room}/__init__.py must say what the room may import"
        for p in package.rglob("*.py"):
            bad = sorted(m for m in _server_modules(p) if not _allowed(m, allowed))
            if bad:
                offenders[str(p.relative_to(ROOT))] = bad
    assert offenders == {}


def test_no_loose_store_view_or_plumbing_module_beside_the_rooms():
    """What is left at the top of server/: the factory, the commands, the settings, the errors
    every room raises, and ``impb serve``'s local workers."""
    top = {p.stem for p in SERVER.glob("*.py")}
    assert top == {"__init__", "app", "cli", "errors", "local_workers", "settings", "settings_doc"}


def _orm_uses(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Name) and node.id in ORM_NAMES:
            found.append(node.id)
        elif isinstance(node, ast.Attribute) and node.attr in ORM_NAMES:
            found.append(f".{node.attr}")
    for name in _imports_with_names(path):
        if name.split(".")[0] == "sqlalchemy" or name.startswith("server.db.models"):
            found.append(name)
    return found


def test_routes_call_stores_and_views_never_the_orm():
    """No query, session or transaction in a route: the store or view it calls owns that."""
    offenders = {str(p.relative_to(ROOT)): uses for p in ROUTE_MODULES if (uses := _orm_uses(p))}
    assert offenders == {}


def test_views_only_read():
    """Every transaction a read model opens is a read (``write=False``)."""
    offenders = []
    for p in (SERVER / "views").rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "transaction"
                and not any(
                    k.arg == "write" and ast.unparse(k.value) == "False" for k in node.keywords
                )
            ):
                offenders.append(f"{p.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


CACHE_METHODS = {"clear", "drop", "pop", "put"}


def _cache_uses(tree: ast.Module) -> set[str]:
    """The names bound at module level to a ``CacheUse(...)``: the caches this module owns."""
    owned = set()
    for node in tree.body:
        target, value = None, None
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            target, value = node.target.id, node.value
        elif (
            isinstance(node, ast.Assign)
            and len(node.targets) == 1
            and isinstance(node.targets[0], ast.Name)
        ):
            target, value = node.targets[0].id, node.value
        if target and isinstance(value, ast.Call) and ast.unparse(value.func) == "CacheUse":
            owned.add(target)
    return owned


def test_each_cache_is_changed_only_by_the_module_that_owns_it():
    """A module fills, evicts or clears only the caches it declares: ``db.cache_of(X).clear()``
    with ``X`` its own module-level ``CacheUse``. Nothing clears every cache at once."""
    offenders, names = [], []
    for package in ("server", "webui"):
        for p in (ROOT / package).rglob("*.py"):
            tree = ast.parse(p.read_text())
            owned = _cache_uses(tree)
            names += [
                ast.literal_eval(n.args[0])
                for n in ast.walk(tree)
                if isinstance(n, ast.Call) and ast.unparse(n.func) == "CacheUse"
            ]
            for node in ast.walk(tree):
                if not (isinstance(node, ast.Attribute) and node.attr in CACHE_METHODS):
                    continue
                base = node.value
                # ``cache = db.cache_of(X)`` then ``cache.clear()``: follow the local name.
                if isinstance(base, ast.Name):
                    base = _bound_to(tree, base.id) or base
                if isinstance(base, ast.Call) and ast.unparse(base.func).endswith("cache_of"):
                    use = base.args[0]
                    if not (isinstance(use, ast.Name) and use.id in owned):
                        offenders.append(f"{p.relative_to(ROOT)}:{node.lineno} {ast.unparse(use)}")
                elif isinstance(base, ast.Attribute) and base.attr == "cache":
                    offenders.append(f"{p.relative_to(ROOT)}:{node.lineno} a shared cache")
    assert offenders == []
    assert len(names) >= 4 and len(names) == len(set(names)), names  # one name per use


def _bound_to(tree: ast.Module, name: str) -> ast.expr | None:
    """The value ``name`` is assigned anywhere in ``tree`` (the first such assignment)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            return node.value
    return None


# The stores' public helpers that take a ``Session`` rather than the ``Database``: lookups that
# compose inside a caller's transaction (another store's, a view's). Every other public store
# function opens its own.
SESSION_HELPERS = {
    "runs.get_run",
    "runs.get_experiment",
    "runs.status_counts",
    "run_query.page",
    "queue.leased_run",
    "queue.transition",
    "queue.touch_worker",
    "run_states.keep_only",
    "run_states.drop",
}


def test_public_store_functions_own_their_transaction():
    found = set()
    for p in (SERVER / "stores").glob("*.py"):
        for node in ast.parse(p.read_text()).body:
            if (
                isinstance(node, ast.FunctionDef)
                and not node.name.startswith("_")
                and node.args.args
            ):
                first = node.args.args[0].annotation
                if first is not None and ast.unparse(first) == "Session":
                    found.add(f"{p.stem}.{node.name}")
    assert found == SESSION_HELPERS, "a public function takes the Database, a helper a Session"
