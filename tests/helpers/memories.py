"""Hand-built memories: policies with chosen outcomes, no world involved."""

from __future__ import annotations

import numpy as np

from worker.learners.memory import EpisodicMemory
from worker.world.spaces import N_SPACES, SPACES, TOTAL_DIM

P = 13


def policy_of(value: float, size: int) -> np.ndarray:
    """A recognisable policy: primitive k is filled with ``value + k / 100``."""
    return np.full((size, P), value) + np.arange(size)[:, None] / 100


def add_entry(memory: EpisodicMemory, policy: np.ndarray, space: int, outcome, row=None) -> None:
    """Add ``policy``; only its record ``row`` (default: the last) reaches ``space`` (besides
    Omega0 at the origin-ish point far away in every record)."""
    n = policy.shape[0]
    row = n - 1 if row is None else row
    outcomes = np.full((n, TOTAL_DIM), np.nan)
    reached = np.zeros((n, N_SPACES), dtype=bool)
    outcomes[:, SPACES[0].slice] = (0.9, 0.9, 0.9)
    reached[:, 0] = True
    outcomes[row, SPACES[space].slice] = outcome
    reached[row, space] = True
    memory.add(policy, outcomes, reached)


def new_memory(gamma: float = 1.2) -> EpisodicMemory:
    return EpisodicMemory(SPACES, gamma, P)
