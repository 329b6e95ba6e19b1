"""From primitive parameters to joint and tip trajectories.

``Kinematics`` holds what a configuration lets us precompute once: the DMP's linear map with the
parameter scales folded in (worker/world/dmp.py). A learner executes tens of thousands of small
policies one at a time, and then numpy's per-call overhead, not arithmetic, is what an execution
costs (a vectorized version took ~70 us a policy, a dozen calls); the map is applied by a small
compiled loop instead (~2 us).

``sin``/``cos`` are ours (``worker/numerics/elementary.py``), not libm's: glibc picks an FMA or
an SSE2 version by CPU, and they differ in the last bit for ~0.07 % of the angles.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from worker.numerics.elementary import sincos, sincos_array
from worker.world.config import WorldConfig
from worker.world.dmp import rollout_matrix


class Kinematics:
    """Joint and tip trajectories of complex policies under one world configuration."""

    def __init__(self, config: WorldConfig) -> None:
        self.config = config
        B = config.n_basis
        M = rollout_matrix(config)  # columns: q0, g, w_0..w_{B-1}
        # Policy layout per joint is (w_0..w_{B-1}, g): reorder and scale the columns to match.
        drive = np.empty((config.steps, B + 1))
        drive[:, :B] = M[:, 2:] * config.weight_scale
        drive[:, B] = M[:, 1] * config.goal_scale
        self._drive_t = np.ascontiguousarray(drive.T)  # (B + 1, T)
        self._from_start = M[:, 0].copy()  # (T,)
        self._reset = np.asarray(config.reset_angles, dtype=float)
        # The map's constants, in the order ``worker.world.records.pack_constants`` takes them.
        self.kernel_args: tuple[np.ndarray, np.ndarray, np.ndarray, int, float, float] = (
            self._drive_t,
            self._from_start,
            self._reset,
            B,
            float(config.link_length),
            float(config.floor),
        )

    def joint_angles(self, policy: np.ndarray) -> np.ndarray:
        """Joint angles after every step, ``(n, J, T)``."""
        return self.tips(policy)[1]

    def tips(self, policy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tip ``(x, y, z)`` at every step, ``(n * T, 3)``, and the joint angles.

        Each primitive starts where the previous one ended; the height is constant per primitive.
        """
        c = self.config
        n, T = policy.shape[0], c.steps
        tips = np.empty((n * T, 3))
        angles = np.empty((n, c.n_joints, T))
        _rollout(
            np.ascontiguousarray(policy),
            self._drive_t,
            self._from_start,
            self._reset,
            c.n_basis,
            float(c.link_length),
            float(c.floor),
            tips,
            angles,
        )
        return tips, angles


@njit(cache=True)
def _rollout(
    policy: np.ndarray,
    drive_t: np.ndarray,
    from_start: np.ndarray,
    reset: np.ndarray,
    B: int,
    L: float,
    floor: float,
    tips: np.ndarray,
    angles: np.ndarray,
) -> None:
    """The linear DMP map applied primitive after primitive, then planar forward kinematics.

    A compiled loop: for one small policy, a dozen numpy calls cost more than all of this.
    """
    n, J, T = angles.shape
    q0 = reset.copy()
    for k in range(n):
        z = max(policy[k, -1], floor)
        for j in range(J):
            base = j * (B + 1)
            for t in range(T):
                acc = from_start[t] * q0[j]
                for b in range(B + 1):
                    acc += policy[k, base + b] * drive_t[b, t]
                angles[k, j, t] = acc
        for j in range(J):
            q0[j] = angles[k, j, T - 1]
        for t in range(T):
            phi = 0.0
            xs = 0.0
            ys = 0.0
            for j in range(J):
                phi += angles[k, j, t]
                sin_phi, cos_phi = sincos(phi)
                xs += cos_phi
                ys += sin_phi
            s = k * T + t
            tips[s, 0] = L * xs
            tips[s, 1] = L * ys
            tips[s, 2] = z


def tip_positions(angles: np.ndarray, link_length: float) -> np.ndarray:
    """Planar forward kinematics for angles ``(..., J)``: tip ``(..., 2)``."""
    phi = np.cumsum(angles, axis=-1)
    sin_phi, cos_phi = sincos_array(phi)
    tips: np.ndarray = link_length * np.stack((cos_phi.sum(-1), sin_phi.sum(-1)), axis=-1)
    return tips
