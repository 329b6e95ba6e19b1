"""One step of the contact rules (docs/model.md, "Contacts"), in scalars, written once.

Two walks run the rules: ``contacts._walk`` over a given tip path, writing every step's state
for drawing, and ``records.records`` beside the arm's motion, keeping only each primitive's
outcome record. Both call ``step`` at every step; it is compiled into each caller
(``inline="always"``), so the state passes as a tuple of scalars that the compiler keeps in
registers, and neither walk pays a call or an array for it.

The state, in ``step``'s tuple order: what the hand holds (``EMPTY``, ``PEN``, ``JOY1``,
``JOY2``), whether the pen still works, whether it has been held in this policy, the pen's
position, whether a line is being drawn, whether any line was, and the last line's two ends.
The joysticks' handles are the caller's: a handle moves at a step exactly when ``step`` leaves
the hand on its joystick, so each walk writes its handle where it keeps it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

EMPTY, PEN, JOY1, JOY2 = 0, 1, 2, 3

State = tuple[int, bool, bool, float, float, float, bool, bool, float, float, float, float]
"""(hand, functional, held_ever, pen x, y, z, in_progress, has_line, line xa, ya, xb, yb)"""

Constants = tuple[float, float, float, float, float, float, float, float, float, float]
"""(joystick 1's centre x, y, z, joystick 2's x, y, z, the half side, the squared grab radius,
the floor, the break press)"""


@njit(cache=True)
def in_ball(x: float, y: float, z: float, px: float, py: float, pz: float, r2: float) -> bool:
    inside: bool = (x - px) ** 2 + (y - py) ** 2 + (z - pz) ** 2 <= r2
    return inside


@njit(cache=True)
def in_cube(x: float, y: float, z: float, cx: float, cy: float, cz: float, half: float) -> bool:
    inside: bool = abs(x - cx) <= half and abs(y - cy) <= half and abs(z - cz) <= half
    return inside


@njit(cache=True, inline="always")
def start(pen_x: float, pen_y: float, pen_z: float) -> State:
    """The state at a policy's start: the hand empty, the pen working at its rest, no line."""
    nan = np.nan
    return (EMPTY, True, False, pen_x, pen_y, pen_z, False, False, nan, nan, nan, nan)


@njit(cache=True, inline="always")
def step(
    x: float,
    y: float,
    z: float,
    px: float,
    py: float,
    pz: float,
    pressing: float,
    at_floor: bool,
    state: State,
    k: Constants,
) -> tuple[State, bool]:
    """The state after the tip moves from ``(px, py, pz)`` to ``(x, y, z)`` while the primitive
    presses ``pressing`` (``at_floor``: its height is at or below the floor), and whether this
    step drew."""
    hand, functional, held_ever, pen_x, pen_y, pen_z, in_progress, has_line, la, lb, lc, ld = state
    c0x, c0y, c0z, c1x, c1y, c1z, half, r2, floor, break_press = k
    # 1. Grab or release, by what the hand holds at the start of the step.
    if hand == EMPTY:
        if (
            functional
            and in_ball(x, y, z, pen_x, pen_y, pen_z, r2)
            and not in_ball(px, py, pz, pen_x, pen_y, pen_z, r2)
        ):
            hand = PEN
            held_ever = True
        elif in_cube(x, y, z, c0x, c0y, c0z, half) and not in_cube(px, py, pz, c0x, c0y, c0z, half):
            hand = JOY1
        elif in_cube(x, y, z, c1x, c1y, c1z, half) and not in_cube(px, py, pz, c1x, c1y, c1z, half):
            hand = JOY2
    elif hand == PEN:
        if (
            in_cube(x, y, z, c0x, c0y, c0z, half) and not in_cube(px, py, pz, c0x, c0y, c0z, half)
        ) or (
            in_cube(x, y, z, c1x, c1y, c1z, half) and not in_cube(px, py, pz, c1x, c1y, c1z, half)
        ):
            hand = EMPTY
            pen_z = floor  # dropped to the floor below where it was
    else:
        if hand == JOY1:
            leaves = not in_cube(x, y, z, c0x, c0y, c0z, half)
        else:
            leaves = not in_cube(x, y, z, c1x, c1y, c1z, half)
        touches_pen = (
            functional
            and in_ball(x, y, z, pen_x, pen_y, pen_z, r2)
            and not in_ball(px, py, pz, pen_x, pen_y, pen_z, r2)
        )
        if leaves or touches_pen:
            hand = EMPTY  # the handle stays where it was; the pen is not grabbed
    # 2. Effects (a held joystick's handle: the caller's).
    drew = False
    if hand == PEN:
        if pressing > break_press:
            functional = False
            pen_z = floor
            hand = EMPTY
        else:
            pen_x, pen_y, pen_z = x, y, z
            if at_floor:
                if not in_progress:
                    la, lb = x, y
                lc, ld = x, y
                in_progress = True
                has_line = True
                drew = True
    if not drew:
        in_progress = False
    after = (hand, functional, held_ever, pen_x, pen_y, pen_z)
    return after + (in_progress, has_line, la, lb, lc, ld), drew
