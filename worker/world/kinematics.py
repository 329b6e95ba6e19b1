"""From primitive parameters to joint and tip trajectories, vectorized over every step.

``Kinematics`` holds what a configuration lets us precompute once (the DMP's linear map with the
parameter scales folded in, the chain of primitive start points for each policy size), because a
learner executes tens of thousands of small policies and numpy's per-call overhead, not
arithmetic, is what a single execution costs.
"""

from __future__ import annotations

import numpy as np

from worker.world.config import WorldConfig
from worker.world.dmp import rollout_matrix


class Kinematics:
    """Joint and tip trajectories of complex policies under one world configuration."""

    def __init__(self, config: WorldConfig) -> None:
        self.config = config
        J, B = config.n_joints, config.n_basis
        M = rollout_matrix(config)  # columns: q0, g, w_0..w_{B-1}
        # Policy layout per joint is (w_0..w_{B-1}, g): reorder and scale the columns to match.
        drive = np.empty((config.steps, B + 1))
        drive[:, :B] = M[:, 2:] * config.weight_scale
        drive[:, B] = M[:, 1] * config.goal_scale
        self._drive_t = np.ascontiguousarray(drive.T)  # (B + 1, T)
        self._from_start = M[:, 0].copy()  # (T,)
        self._decay = float(M[-1, 0])
        self._reset = np.asarray(config.reset_angles, dtype=float)
        self._n_dof = J * (B + 1)
        self._chains: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _chain(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """For ``n`` primitives: ``starts = base + chain @ ends_of_drive`` (see joint_angles)."""
        cached = self._chains.get(n)
        if cached is None:
            k = np.arange(n)
            expo = k[:, None] - 1 - k[None, :]
            chain = np.where(expo >= 0, self._decay ** np.maximum(expo, 0), 0.0)
            base = (self._decay**k)[:, None] * self._reset[None, :]
            cached = self._chains[n] = (chain, base)
        return cached

    def joint_angles(self, policy: np.ndarray) -> np.ndarray:
        """Joint angles after every step, ``(n, J, T)``.

        Each primitive starts where the previous ended: ``start_{k+1} = a * start_k + u_k`` with a
        scalar ``a``, so the starts are ``a^k * reset + sum_m a^(k-1-m) u_m``, one matrix product.
        """
        c = self.config
        n = policy.shape[0]
        dof = policy[:, : self._n_dof].reshape(n, c.n_joints, c.n_basis + 1)
        drive = dof @ self._drive_t  # (n, J, T)
        chain, base = self._chain(n)
        starts = base + chain @ drive[:, :, -1]  # (n, J)
        drive += starts[:, :, None] * self._from_start
        return drive

    def tip_rows(self, policy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip ``x`` and ``y`` at every step as flat ``(n * T,)`` rows, and the joint angles.

        Rows rather than an ``(S, 3)`` array because every later test is per component and numpy
        is several times faster on contiguous rows; the height is constant per primitive.
        """
        angles = self.joint_angles(policy)  # (n, J, T)
        J = angles.shape[1]
        phi = angles.copy()
        for j in range(1, J):  # cumulative angles; J is 3, a loop beats np.cumsum's overhead
            phi[:, j] += phi[:, j - 1]
        c, s = np.cos(phi), np.sin(phi)
        x, y = c[:, 0], s[:, 0]
        for j in range(1, J):
            x = x + c[:, j]
            y = y + s[:, j]
        L = self.config.link_length
        return (x * L).ravel(), (y * L).ravel(), angles

    def heights(self, policy: np.ndarray) -> np.ndarray:
        """The arm's height during each primitive: ``z = max(z_cmd, floor)``."""
        return np.maximum(policy[:, -1], self.config.floor)


def tip_positions(angles: np.ndarray, link_length: float) -> np.ndarray:
    """Planar forward kinematics for angles ``(..., J)``: tip ``(..., 2)``."""
    phi = np.cumsum(angles, axis=-1)
    return link_length * np.stack((np.cos(phi).sum(-1), np.sin(phi).sum(-1)), axis=-1)
