"""Comparing episode records bit for bit, saying where two logs first differ."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np


def same_value(a: Any, b: Any) -> bool:
    """Equal, with arrays and tuples of floats compared by their bits (NaN equals NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        return x.shape == y.shape and x.dtype == y.dtype and x.tobytes() == y.tobytes()
    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        return type(a) is type(b) and all(
            same_value(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return bool(type(a) is type(b) and a == b)


def first_difference(a: Sequence[Any], b: Sequence[Any]) -> str | None:
    """Where two record lists first differ (``"record 3 (iteration 3): policy"``), None when
    they are the same bit for bit."""
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        for f in dataclasses.fields(x):
            if not same_value(getattr(x, f.name), getattr(y, f.name, None)):
                return f"record {i} (iteration {getattr(x, 'iteration', '?')}): {f.name}"
    if len(a) != len(b):
        return f"{len(a)} records against {len(b)}"
    return None
