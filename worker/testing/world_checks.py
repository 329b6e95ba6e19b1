"""``check_world``: what a world plugin must satisfy for the lab to run, store and show it
(docs/plugin-testing.md). Each check raises ``ConformanceError`` naming what failed."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from worker.plugins import OutcomeSpace, PolicySpace, WorldDeclaration, WorldShape
from worker.testing.declaration_checks import check_identity
from worker.testing.errors import ConformanceError
from worker.testing.loading import load
from worker.testing.settings_checks import check_settings

SIZES = 4  # random policies of 1..this many primitives (at most the policy's max_size)


def check_world(declaration: WorldDeclaration, *, seed: int = 0, sizes: int = SIZES) -> None:
    """Check a world's declaration and engine; ``ConformanceError`` (an ``AssertionError``) on
    the first failure.

    Checked: the declaration's fields; its settings model (defaults validate, a bad value is
    refused at its field); the shape (policy bounds, spaces' dims, bounds and offsets); the
    benchmark's points (one finite ``(m, dim)`` array inside each space's bounds); the
    implementation loads and executes random policies (from ``seed``) of ``1..sizes``
    primitives into outcomes ``(n, total_dim)`` and reached ``(n, n_spaces)``, a space's
    components all NaN exactly where it is unreached; with the ``"sequences"`` feature, record
    ``k`` is what the first ``k + 1`` primitives give; the same policy gives the same bits again
    and on a second engine.
    """
    name = _world_name(declaration)
    settings = check_settings(name, declaration.settings)
    shape = check_shape(name, declaration.shape(settings))
    bad = [i for i in declaration.analysis_spaces if not 0 <= i < shape.n_spaces]
    if bad:
        raise ConformanceError(
            name, "analysis_spaces", f"{bad[0]!r} is not a space (0..{shape.n_spaces - 1})"
        )
    if declaration.claims is not None:
        load(name, declaration.claims, "claims")
    check_benchmark(name, shape, declaration.benchmark(settings))
    make = load(name, declaration.implementation)
    if not callable(make):
        raise ConformanceError(
            name,
            "implementation",
            f"{declaration.implementation!r} is not a callable (settings) -> engine",
        )
    engine, twin = make(settings), make(settings)
    rng = np.random.default_rng(seed)
    for n in range(1, min(sizes, shape.policy.max_size) + 1):
        policy = random_policy(rng, shape.policy, n)
        outcomes, reached = check_execution(name, shape, engine.execute, policy)
        check_deterministic(name, engine.execute, policy, outcomes, reached, "the same engine")
        check_deterministic(name, twin.execute, policy, outcomes, reached, "a second engine")
        if "sequences" in declaration.features:
            check_prefixes(name, engine.execute, policy, outcomes, reached)


def _world_name(declaration: WorldDeclaration) -> str:
    name = check_identity("world", declaration)
    if not isinstance(declaration.features, frozenset) or not all(
        isinstance(f, str) for f in declaration.features
    ):
        raise ConformanceError(name, "features", "must be a frozenset of strings")
    if not isinstance(declaration.cpu_independent, bool):
        raise ConformanceError(name, "cpu_independent", "must be True or False")
    return name


def random_policy(rng: np.random.Generator, space: PolicySpace, n: int) -> np.ndarray:
    """``n`` primitives, each parameter uniform in its bounds."""
    return rng.uniform(np.asarray(space.lo), np.asarray(space.hi), (n, space.size))


def check_shape(name: str, shape: Any) -> WorldShape:
    """The policy space's bounds and the spaces' dims, bounds, indices and packed offsets."""
    if not isinstance(shape, WorldShape):
        raise ConformanceError(name, "shape", f"returns {type(shape).__name__}, not WorldShape")
    p = shape.policy
    if p.size < 1 or not (len(p.lo) == len(p.hi) == p.size):
        raise ConformanceError(
            name,
            "shape",
            f"policy: {p.size} parameters but {len(p.lo)} lower and {len(p.hi)} upper bounds",
        )
    _check_bounds(name, "policy", p.lo, p.hi)
    if not isinstance(p.max_size, int) or p.max_size < 1:
        raise ConformanceError(name, "shape", f"policy: max_size {p.max_size!r} is not >= 1")
    if not shape.spaces:
        raise ConformanceError(name, "shape", "a world has at least one outcome space")
    offset = 0
    names: set[str] = set()
    for i, s in enumerate(shape.spaces):
        _check_space(name, i, s, offset)
        if s.name in names:
            raise ConformanceError(name, "shape", f"two spaces are called {s.name!r}")
        names.add(s.name)
        offset += s.dim
    return shape


def _check_space(name: str, i: int, s: Any, offset: int) -> None:
    if not isinstance(s, OutcomeSpace):
        raise ConformanceError(name, "shape", f"space {i} is {type(s).__name__}, not OutcomeSpace")
    where = f"space {i} ({s.name!r})"
    if s.index != i:
        raise ConformanceError(name, "shape", f"{where} has index {s.index}")
    if s.dim < 1 or not (len(s.lo) == len(s.hi) == s.dim):
        raise ConformanceError(
            name,
            "shape",
            f"{where}: {s.dim} components but {len(s.lo)} lower and {len(s.hi)} upper bounds",
        )
    _check_bounds(name, where, s.lo, s.hi)
    if s.offset != offset:
        raise ConformanceError(
            name, "shape", f"{where} has offset {s.offset}, not {offset} (the dims before it)"
        )


def _check_bounds(name: str, where: str, lo: tuple[float, ...], hi: tuple[float, ...]) -> None:
    low, high = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if not (np.isfinite(low).all() and np.isfinite(high).all() and (low < high).all()):
        raise ConformanceError(name, "shape", f"{where}: bounds need lo < hi, finite: {lo}, {hi}")


def check_benchmark(name: str, shape: WorldShape, points: Any) -> None:
    """One array per space, ``(m, dim)`` with ``m >= 1``, finite, inside the space's bounds."""
    if not isinstance(points, tuple) or len(points) != shape.n_spaces:
        got = len(points) if isinstance(points, tuple) else type(points).__name__
        raise ConformanceError(
            name, "benchmark", f"gives {got}, not a tuple of {shape.n_spaces} arrays"
        )
    for s, raw in zip(shape.spaces, points, strict=True):
        a = np.asarray(raw)
        if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] != s.dim:
            raise ConformanceError(
                name, "benchmark", f"space {s.name!r}: shape {a.shape}, not (m >= 1, {s.dim})"
            )
        if not np.isfinite(a).all():
            raise ConformanceError(name, "benchmark", f"space {s.name!r}: non-finite points")
        if (a < s.lo_array).any() or (a > s.hi_array).any():
            raise ConformanceError(
                name, "benchmark", f"space {s.name!r}: points outside its bounds {s.lo}..{s.hi}"
            )


Execute = Callable[[np.ndarray], Any]


def check_execution(
    name: str, shape: WorldShape, execute: Execute, policy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Shapes and dtypes, and NaN exactly where a space is unreached; the arrays."""
    n = policy.shape[0]
    result = execute(policy.copy())
    outcomes, reached = getattr(result, "outcomes", None), getattr(result, "reached", None)
    if not isinstance(outcomes, np.ndarray) or not isinstance(reached, np.ndarray):
        raise ConformanceError(
            name, "execute", "the result needs .outcomes and .reached numpy arrays"
        )
    if outcomes.shape != (n, shape.total_dim) or outcomes.dtype.kind != "f":
        raise ConformanceError(
            name,
            "execute",
            f"a policy of {n} primitives gave outcomes of shape {outcomes.shape} "
            f"({outcomes.dtype}), expected ({n}, {shape.total_dim}) floats",
        )
    if reached.shape != (n, shape.n_spaces) or reached.dtype != np.bool_:
        raise ConformanceError(
            name,
            "execute",
            f"a policy of {n} primitives gave reached of shape {reached.shape} "
            f"({reached.dtype}), expected ({n}, {shape.n_spaces}) booleans",
        )
    for s in shape.spaces:
        block = outcomes[:, s.slice]
        for k in range(n):
            nan = np.isnan(block[k])
            if reached[k, s.index] and not np.isfinite(block[k]).all():
                raise ConformanceError(
                    name,
                    "execute",
                    f"space {s.name!r} is marked reached in record {k} of a {n}-primitive "
                    "policy but its outcome is not finite",
                )
            if not reached[k, s.index] and not nan.all():
                raise ConformanceError(
                    name,
                    "execute",
                    f"space {s.name!r} is unreached in record {k} of a {n}-primitive policy "
                    "but its outcome is not all NaN",
                )
    return outcomes, reached


def check_prefixes(
    name: str, execute: Execute, policy: np.ndarray, outcomes: np.ndarray, reached: np.ndarray
) -> None:
    """Record ``k`` equals the last record of the first ``k + 1`` primitives alone."""
    for k in range(policy.shape[0] - 1):
        part = execute(policy[: k + 1].copy())
        if not (_same(part.outcomes[-1], outcomes[k]) and _same(part.reached[-1], reached[k])):
            raise ConformanceError(
                name,
                "sequences",
                f"record {k} of a {policy.shape[0]}-primitive policy differs from the last "
                f"record of its first {k + 1} primitives executed alone",
            )


def check_deterministic(
    name: str,
    execute: Execute,
    policy: np.ndarray,
    outcomes: np.ndarray,
    reached: np.ndarray,
    where: str,
) -> None:
    """The same policy again gives the same bits."""
    again = execute(policy.copy())
    if not (_same(again.outcomes, outcomes) and _same(again.reached, reached)):
        raise ConformanceError(
            name,
            "determinism",
            f"a {policy.shape[0]}-primitive policy executed again on {where} gave other "
            "outcomes: an execution must depend on the policy and the settings alone",
        )


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
