"""Complex policies: checking and shaping the ``n x P`` parameter array (P = 13 by default)."""

from __future__ import annotations

import numpy as np

from worker.world.config import WorldConfig


def as_policy(policy: object, config: WorldConfig) -> np.ndarray:
    """Return ``policy`` as a float ``(n, P)`` array, or raise ``ValueError`` naming the problem.

    Accepts ``(n, P)`` or a flat ``n * P`` sequence. Values must be finite and in ``[-1, 1]``.
    """
    p = config.primitive_size
    try:
        arr = np.asarray(policy, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"policy: not an array of numbers ({exc})") from None
    if arr.ndim == 1:
        if arr.size == 0:
            raise ValueError("policy: empty (a complex policy has at least one primitive)")
        if arr.size % p:
            raise ValueError(
                f"policy: flat length {arr.size} is not a multiple of {p} (one primitive)"
            )
        arr = arr.reshape(-1, p)
    elif arr.ndim == 2:
        if arr.shape[0] == 0:
            raise ValueError("policy: empty (a complex policy has at least one primitive)")
        if arr.shape[1] != p:
            raise ValueError(f"policy: rows have {arr.shape[1]} parameters, a primitive has {p}")
    else:
        raise ValueError(f"policy: expected shape (n, {p}) or (n*{p},), got {arr.shape}")
    worst = np.abs(arr).max()
    if not worst <= 1.0:  # one reduction catches NaN (comparison is False) and out of range
        if np.isnan(arr).any():
            raise ValueError("policy: contains NaN")
        bad = np.argwhere(np.abs(arr) > 1.0)[0]
        raise ValueError(
            f"policy: value {arr[tuple(bad)]!r} at primitive {bad[0]}, parameter {bad[1]} "
            "is outside [-1, 1]"
        )
    return arr
