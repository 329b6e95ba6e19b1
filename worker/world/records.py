"""A learner's execution in one compiled pass: the DMP map, the tip and the contact rules, step
after step, with no per-step array.

``World.execute`` without a trajectory needs each primitive's outcome record and nothing of the
steps. The step-by-step path (``Kinematics.tips``, then ``Contacts.simulate``) writes the joint
angles, the tips and every object's state at every step, for drawing; this pass computes the
same quantities with the same operations in the same order (each angle is the same sum of the
same products, each tip the same sums of the same ``sincos``, each rule the same comparisons)
and keeps the walk's state in scalars, so a call allocates its two results and two vectors (the
joints' starts, one primitive's angles), and the records are those of that path bit for bit
(tested against it).

The configuration's constants are one array (``constants``, which ``pack_constants`` lays out): a
compiled call unboxes each array argument at a cost of several hundred instructions, more than
a short policy's arithmetic by the rules.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from worker.numerics.elementary import sincos
from worker.world import rules
from worker.world.spaces import N_SPACES, SPACES, TOTAL_DIM

# ``records``' verdicts: every outcome of a reached space finite and none other, not so, or not
# executed because a policy value is NaN or outside [-1, 1].
CLEAN, NOT_FINITE, OUT_OF_RANGE = 0, 1, 2

# Where ``records`` writes each space's outcome (columns), and their widths.
assert [(s.offset, s.dim) for s in SPACES] == [(0, 3), (3, 3), (6, 4), (10, 3), (13, 3), (16, 2)]

# The scalars after the DMP's columns and the reset angles, in ``constants``' order.
_SCALARS = 18


def pack_constants(
    kinematics: tuple[np.ndarray, np.ndarray, np.ndarray, int, float, float],
    contacts: tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float, float],
) -> np.ndarray:
    """``Kinematics.kernel_args`` and ``Contacts.kernel_args`` in one float array: the drive
    ``(B + 1, T)`` row after row, the start's column ``(T,)``, the reset angles ``(J,)``, then the
    reset tip, the pen's rest, the two joystick centres, the link length, the arm's floor, the
    joysticks' half side, the squared grab radius, the contacts' floor and the break press."""
    drive_t, from_start, reset_angles, _, L, floor = kinematics
    reset_tip, pen_rest, centres, half, r2, contact_floor, break_press = contacts
    tail = [L, floor, half, r2, contact_floor, break_press]
    parts = [drive_t.ravel(), from_start, reset_angles, reset_tip, pen_rest, centres.ravel(), tail]
    table = np.concatenate([np.asarray(p, dtype=float) for p in parts])
    assert table.size == drive_t.size + from_start.size + reset_angles.size + _SCALARS
    return table


@njit(cache=True)
def records(
    policy: np.ndarray, constants: np.ndarray, T: int, B: int, J: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """The outcome records ``(n, TOTAL_DIM)``, ``reached`` ``(n, N_SPACES)`` and the verdict:
    ``as_policy``'s test of the values first (``OUT_OF_RANGE``: nothing executed), then the
    tips (``kinematics._rollout``), the rules (``rules.step``, docs/model.md, "Contacts" and
    "Outcome spaces") and ``only_finite_reached``'s test (``CLEAN`` when it holds)."""
    n = policy.shape[0]
    last = policy.shape[1] - 1
    for k in range(n):
        for col in range(last + 1):
            if not abs(policy[k, col]) <= 1.0:  # False for NaN too
                return np.empty((0, 0)), np.empty((0, 0), dtype=np.bool_), OUT_OF_RANGE
    c = constants
    start = (B + 1) * T  # the start's column, then the reset angles, then the scalars
    e = start + T + J
    rx, ry, rz = c[e], c[e + 1], c[e + 2]
    pen_x, pen_y, pen_z = c[e + 3], c[e + 4], c[e + 5]
    c0x, c0y, c0z = c[e + 6], c[e + 7], c[e + 8]
    c1x, c1y, c1z = c[e + 9], c[e + 10], c[e + 11]
    L, arm_floor, half, r2 = c[e + 12], c[e + 13], c[e + 14], c[e + 15]
    floor, break_press = c[e + 16], c[e + 17]
    q0 = c[start + T : e].copy()  # each joint's angle where the primitive starts
    angles = np.empty(J * T)  # the primitive's, joint after joint
    outcomes = np.full((n, TOTAL_DIM), np.nan)
    reached = np.zeros((n, N_SPACES), dtype=np.bool_)
    h0x = h0y = h0z = h1x = h1y = h1z = 0.0  # the handles
    ever0 = ever1 = False
    char0 = char1 = 0.0
    char_moved = False
    rules_k = (c0x, c0y, c0z, c1x, c1y, c1z, half, r2, floor, break_press)
    state = rules.start(pen_x, pen_y, pen_z)
    px, py, pz = rx, ry, rz  # `prev`: the reset tip, then the last tip
    x = y = z = 0.0
    for k in range(n):
        zk = policy[k, last]
        z = max(zk, arm_floor)
        v = floor - zk
        pressing = 0.0 if v <= 0.0 else v  # np.maximum(0.0, v)
        floor_k = zk <= floor
        moved0 = moved1 = False
        # The DMP map, each step's angle the same products added in the same order as
        # ``_rollout``'s, a step after another in the innermost loop (which then vectorizes).
        for j in range(J):
            row = j * T
            q = q0[j]
            for t in range(T):
                angles[row + t] = c[start + t] * q
            for b in range(B + 1):
                weight = policy[k, j * (B + 1) + b]
                col = b * T
                for t in range(T):
                    angles[row + t] += weight * c[col + t]
            q0[j] = angles[row + T - 1]
        for t in range(T):
            phi = 0.0
            xs = 0.0
            ys = 0.0
            for j in range(J):
                phi += angles[j * T + t]
                sin_phi, cos_phi = sincos(phi)
                xs += cos_phi
                ys += sin_phi
            x = L * xs
            y = L * ys
            state, _ = rules.step(x, y, z, px, py, pz, pressing, floor_k, state, rules_k)
            hand = state[0]
            if hand == rules.JOY1:
                h0x = (x - c0x) / half
                h0y = (y - c0y) / half
                h0z = (z - c0z) / half
                moved0 = ever0 = True
            elif hand == rules.JOY2:
                h1x = (x - c1x) / half
                h1y = (y - c1y) / half
                h1z = (z - c1z) / half
                moved1 = ever1 = True
            px, py, pz = x, y, z
        # 3. End of the primitive: the character, then the record.
        if moved0:
            char0 = h0x
            char_moved = True
        if moved1:
            char1 = h1y
            char_moved = True
        _, functional, held_ever, pen_x, pen_y, pen_z, _, has_line, la, lb, lc, ld = state
        out = outcomes[k]
        out[0], out[1], out[2] = x, y, z
        reached[k, 0] = True
        if held_ever and functional:
            out[3], out[4], out[5] = pen_x, pen_y, pen_z
            reached[k, 1] = True
        if has_line and functional:
            out[6], out[7], out[8], out[9] = la, lb, lc, ld
            reached[k, 2] = True
        if ever0:
            out[10], out[11], out[12] = h0x, h0y, h0z
            reached[k, 3] = True
        if ever1:
            out[13], out[14], out[15] = h1x, h1y, h1z
            reached[k, 4] = True
        if char_moved:
            out[16], out[17] = char0, char1
            reached[k, 5] = True
    finite = 0
    for k in range(n):
        for col in range(TOTAL_DIM):
            if np.isfinite(outcomes[k, col]):
                finite += 1
    width = 0
    for k in range(n):
        width += 3
        if reached[k, 1]:
            width += 3
        if reached[k, 2]:
            width += 4
        if reached[k, 3]:
            width += 3
        if reached[k, 4]:
            width += 3
        if reached[k, 5]:
            width += 2
    return outcomes, reached, CLEAN if finite == width else NOT_FINITE
