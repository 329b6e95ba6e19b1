"""The DMP rollout as one precomputed linear map.

The canonical phase ``s`` evolves independently of the joint's start, goal and weights, so every
step of the exact Euler integration (docs/model.md, "The DMP") is a fixed linear combination of
``(q0, g, w_0, ..., w_{N-1})``. We integrate the recurrence once on the basis inputs and keep the
``T x (N + 2)`` coefficient matrix; a rollout is then a matrix product, with no loop over steps.
Running that loop literally gives the same numbers to rounding (tested).

``exp`` is ours (``worker/numerics/elementary.py``), not ``np.exp``: numpy's runs an AVX-512 loop
where the CPU has one, and the matrix's last bits would follow the machine into every rollout.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from worker.numerics.elementary import exp_array
from worker.world.config import WorldConfig


def basis(config: WorldConfig) -> tuple[np.ndarray, np.ndarray]:
    """Centres and widths of the forcing-term Gaussians (docs/model.md, "The DMP")."""
    n = config.n_basis
    centres = exp_array(-config.alpha * np.arange(n) / (n - 1))
    widths = np.empty(n)
    widths[:-1] = 1.0 / (centres[:-1] - centres[1:]) ** 2
    widths[-1] = widths[-2]
    return centres, widths


@lru_cache(maxsize=32)
def rollout_matrix(config: WorldConfig) -> np.ndarray:
    """``M`` with ``q[t] = M[t] @ (q0, g, w_0..w_{N-1})`` for the ``T`` steps of one primitive.

    Cached per configuration (configs are frozen and hashable); callers must not write to it.
    """
    n = config.n_basis
    centres, widths = basis(config)
    width = n + 2
    q = np.zeros(width)
    q[0] = 1.0  # q starts at q0
    v = np.zeros(width)
    e_goal = np.zeros(width)
    e_goal[1] = 1.0
    e_start = np.zeros(width)
    e_start[0] = 1.0
    K, D, tau, dt, alpha = config.K, config.D, config.tau, config.dt, config.alpha
    s = 1.0
    out = np.empty((config.steps, width))
    # A loop over T steps, run once per configuration and cached: the hot path never integrates.
    for t in range(config.steps):
        psi = exp_array(-widths * (s - centres) ** 2)
        f = np.zeros(width)
        f[2:] = psi * s / psi.sum()
        vdot = (K * (e_goal - q) - D * v - K * (e_goal - e_start) * s + K * f) / tau
        v = v + dt * vdot
        q = q + dt * v / tau
        s = s + dt * (-alpha * s) / tau
        out[t] = q
    out.setflags(write=False)
    return out


def rollout_reference(
    config: WorldConfig, q0: np.ndarray, goal: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """The model's integration loop, literally, for all joints at once: ``(T, n_joints)``.

    Kept as the executable statement of docs/model.md, "The DMP", against which the linear map is
    tested.
    """
    centres, widths = basis(config)
    q = np.array(q0, dtype=float)
    start = q.copy()
    v = np.zeros_like(q)
    s = 1.0
    out = np.empty((config.steps, q.size))
    for t in range(config.steps):
        psi = np.exp(-widths * (s - centres) ** 2)
        f = (weights @ psi) * s / psi.sum()
        vdot = (
            config.K * (goal - q) - config.D * v - config.K * (goal - start) * s + config.K * f
        ) / config.tau
        v = v + config.dt * vdot
        q = q + config.dt * v / config.tau
        s = s + config.dt * (-config.alpha * s) / config.tau
        out[t] = q
    return out
