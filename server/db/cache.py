"""Bounded, typed caches of what the service derives from the database, one per use.

Each use (the token checks, the experiment curves, the by-cell answers, the dashboard's parsed
episode logs) is declared once as a ``CacheUse``: its name, key and value types and its size.
``Database.cache_of(use)`` gives that use its own ``BoundedCache``, so filling or clearing one
never evicts another's entries (a burst of curve polls cannot make every token be queried
again), and each use keeps its own keys and invalidation.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

K = TypeVar("K")
V = TypeVar("V")


@dataclass(frozen=True)
class CacheUse(Generic[K, V]):
    """What one cache holds: ``max_size`` entries at most (the least recently used is dropped
    first) and, when ``max_age`` is set, none older than that many seconds."""

    name: str
    max_size: int
    max_age: float | None = None

    def __post_init__(self) -> None:
        if self.max_size < 1:
            raise ValueError(f"max_size: must be at least 1, got {self.max_size}")
        if self.max_age is not None and self.max_age <= 0:
            raise ValueError(f"max_age: must be positive, got {self.max_age}")


class BoundedCache(Generic[K, V]):
    """A thread-safe LRU map with a size bound and, per entry, an optional deadline
    (``time.monotonic()``): routes run in a thread pool, and an entry past its deadline is
    never answered."""

    def __init__(self, use: CacheUse[K, V]) -> None:
        self.use = use
        self._entries: OrderedDict[K, tuple[V, float | None]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: K) -> V | None:
        with self._lock:
            hit = self._entries.get(key)
            if hit is None:
                return None
            value, until = hit
            if until is not None and until <= time.monotonic():
                del self._entries[key]
                return None
            self._entries.move_to_end(key)
            return value

    def put(self, key: K, value: V, until: float | None = None) -> None:
        """Keep ``value`` under ``key`` until ``until`` (the use's ``max_age`` bounds it)."""
        if self.use.max_age is not None:
            oldest = time.monotonic() + self.use.max_age
            until = oldest if until is None else min(until, oldest)
        with self._lock:
            self._entries[key] = (value, until)
            self._entries.move_to_end(key)
            while len(self._entries) > self.use.max_size:
                self._entries.popitem(last=False)

    def deadline(self, key: K) -> float | None:
        """When ``key``'s entry stops being answered (None: when evicted); KeyError if absent."""
        with self._lock:
            return self._entries[key][1]

    def pop(self, key: K) -> None:
        with self._lock:
            self._entries.pop(key, None)

    def drop(self, stale: Callable[[K, V], bool]) -> int:
        """Remove the entries ``stale`` picks; how many it removed."""
        with self._lock:
            gone = [k for k, (v, _) in self._entries.items() if stale(k, v)]
            for k in gone:
                del self._entries[k]
            return len(gone)

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()

    def __len__(self) -> int:
        with self._lock:
            return len(self._entries)

    def keys(self) -> Iterator[K]:
        with self._lock:
            return iter(list(self._entries))
