"""Facts stated once: each list of names, each statistic and each schema construction has one
source in the product, which the rest imports or derives from (checked on the source, with
``ast``). A second copy would drift from the first without a test noticing."""

from __future__ import annotations

import ast
import typing
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from worker.evaluation import claims
from worker.learners.algorithms import LEARNERS
from worker.learners.declarations import ALGORITHMS
from worker.numerics.sample_std import sample_std
from worker.plugins import registry
from worker.protocol import BATCH_LAYOUT, STRATEGIES, EpisodeBatch, Strategy

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("worker", "server", "webui", "bench", "migrations")


def product_files() -> Iterator[Path]:
    for package in SOURCES:
        yield from sorted((ROOT / package).rglob("*.py"))


def rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def string_collections(tree: ast.AST, dicts: bool = True) -> Iterator[tuple[ast.AST, set[str]]]:
    """Every tuple, list, set (and dict, unless ``dicts`` is False) display with the string
    constants among its items (a dict's: its keys)."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            items = node.elts
        elif isinstance(node, ast.Dict) and dicts:
            items = [k for k in node.keys if k is not None]
        else:
            continue
        yield (
            node,
            {i.value for i in items if isinstance(i, ast.Constant) and isinstance(i.value, str)},
        )


# The claims check imports numpy, scipy, the standard library and numpy-only numerics
# (tests/test_layout.py, ``test_the_claims_check_is_pure_data``): it cannot import the
# settings, so it names the four algorithms the paper compares itself.
CLAIMS = "worker/evaluation/claims.py"


def test_the_algorithms_are_listed_once():
    """The paper's learners' declarations (worker/learners/declarations.py), registered as
    plugins; ``ALGORITHMS`` is derived from them. (A mapping with an entry per algorithm, such
    as ``LEARNER_READS``, says something of each.)"""
    assert set(ALGORITHMS) <= set(registry.learners())
    assert set(LEARNERS) == set(ALGORITHMS)
    assert claims.ALGORITHMS == ALGORITHMS  # its own copy (see CLAIMS), kept equal
    names = set(ALGORITHMS)
    listings = {}
    for path in product_files():
        found = [
            node.lineno
            for node, strings in string_collections(ast.parse(path.read_text()), dicts=False)
            if names <= strings
        ]
        if found:
            listings[rel(path)] = found
    # The literal itself, the claims check's names, and an order of its own: that of the cost
    # table of ``impb reproduce``.
    allowed = {CLAIMS: 1, "worker/experiment/reproduce.py": 1}
    assert {k: len(v) for k, v in listings.items()} == allowed, listings


def test_the_record_strategies_and_explorations_are_their_literals():
    assert typing.get_args(Strategy) == STRATEGIES
    assigned: dict[str, list[str]] = {}
    for path in product_files():
        for node in ast.parse(path.read_text()).body:
            targets = (
                node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
            )
            for t in targets:
                if isinstance(t, ast.Name) and t.id in {"STRATEGIES", "EXPLORATIONS", "ALGORITHMS"}:
                    assigned.setdefault(t.id, []).append(rel(path))
    assert assigned == {
        "STRATEGIES": ["worker/protocol.py"],
        "EXPLORATIONS": ["worker/protocol.py"],
        "ALGORITHMS": [CLAIMS, "worker/learners/declarations.py"],
    }


def test_the_episode_batch_fields_are_declared_once():
    """The dataclass's fields, each with its layout: no other list of every field to keep in
    step (their order is the arrays' and the digest's, guarded by tests/worker/test_golden.py)."""
    fields = EpisodeBatch.FIELDS
    assert tuple(BATCH_LAYOUT) == fields
    assert fields == EpisodeBatch.RECORD_FIELDS + EpisodeBatch.PRIMITIVE_FIELDS
    assert EpisodeBatch.PRIMITIVE_FIELDS == ("policies", "outcomes")
    listings = [
        node.lineno
        for path in product_files()
        for node, strings in string_collections(ast.parse(path.read_text()))
        if set(fields) <= strings
    ]
    assert listings == []


def _std_calls(tree: ast.AST) -> list[int]:
    """Lines that compute a standard deviation or a variance with numpy or ``statistics``."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else ""
            if name in {"std", "nanstd", "var", "nanvar", "stdev", "pstdev", "variance"} or any(
                k.arg == "ddof" for k in node.keywords
            ):
                out.append(node.lineno)
    return out


def test_the_sample_std_is_computed_in_one_function():
    """``worker.numerics.sample_std``: sample std over runs, 0 for one run, everywhere."""
    found = {
        rel(p): lines for p in product_files() if (lines := _std_calls(ast.parse(p.read_text())))
    }
    assert set(found) == {"worker/numerics/sample_std.py"}, found
    assert len(found["worker/numerics/sample_std.py"]) == 1
    # The claims check's histograms take their spread from it.
    readings = [{"spaces": {"Omega0": {"counts": c}}} for c in ([1, 3], [2, 2], [4, 0, 1])]
    shares = np.array([[0.25, 0.75, 0.0], [0.5, 0.5, 0.0], [0.8, 0.0, 0.2]])
    got = claims.pooled_histogram(readings, "Omega0")["share_std"]
    assert got == sample_std(shares).tolist()
    assert claims.pooled_histogram(readings[:1], "Omega0")["share_std"] == [0.0, 0.0]


def test_a_run_detail_is_built_by_one_function():
    """``RunDetail.of`` (a ``RunPublic`` with the run's settings): the routes call it."""
    built = []
    for path in (ROOT / "server").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and isinstance(node.func.value, ast.Name)
                and node.func.value.id == "RunDetail"
                and node.func.attr != "of"
            ) or (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id == "RunDetail"
            ):
                built.append(f"{rel(path)}:{node.lineno}")
    assert built == []
