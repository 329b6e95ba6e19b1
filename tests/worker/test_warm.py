"""``worker.warm``, the worker's one warm-up (``./dev`` runs it): every module of the worker with
a compiled kernel is warmed by it, through its own ``warm`` or a module that calls it."""

from __future__ import annotations

import ast
from pathlib import Path

from worker.warm import WARM_UPS

ROOT = Path(__file__).resolve().parents[2]


def _module(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def _sources() -> dict[str, ast.Module]:
    return {_module(p): ast.parse(p.read_text()) for p in (ROOT / "worker").rglob("*.py")}


def _imports(tree: ast.Module, modules: set[str]) -> set[str]:
    """The worker modules ``tree`` imports (``from a import b`` counts ``a.b`` when a module)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out & modules


def _compiles(tree: ast.Module) -> bool:
    return any(
        isinstance(node, ast.FunctionDef)
        and any("njit" in ast.unparse(d) for d in node.decorator_list)
        for node in ast.walk(tree)
    )


def _defines_warm(tree: ast.Module) -> bool:
    return any(isinstance(n, ast.FunctionDef) and n.name == "warm" for n in tree.body)


def test_every_warm_up_of_the_worker_is_run():
    sources = _sources()
    listed = {f.__module__ for f in WARM_UPS}
    assert all(f.__name__ == "warm" for f in WARM_UPS)
    assert listed == {m for m, tree in sources.items() if _defines_warm(tree)} - {"worker.warm"}


def test_every_compiled_kernel_is_reached_from_a_warm_up():
    sources = _sources()
    modules = set(sources)
    reached: set[str] = set()
    todo = [f.__module__ for f in WARM_UPS]
    while todo:
        m = todo.pop()
        if m not in reached:
            reached.add(m)
            todo.extend(_imports(sources[m], modules))
    compiled = {m for m, tree in sources.items() if _compiles(tree)}
    assert compiled - reached == set()
    # A module with kernels and no warm-up of its own is one its warmed caller calls.
    assert compiled - {f.__module__ for f in WARM_UPS} <= {
        "worker.world.kinematics",
        "worker.world.contacts",
        "worker.numerics.elementary",
        "worker.numerics.symmetric_solve",
        "worker.learners.nn.search",
        "worker.learners.nn.search_entry",
        "worker.world.records",
        "worker.world.rules",
        "worker.numerics.array_table",
    }
