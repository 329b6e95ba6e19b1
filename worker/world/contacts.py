"""Grabbing, releasing, carrying, breaking and drawing: world.md, "Contacts, step by step".

The rules are a state machine over the hand (empty, pen, joystick 1, joystick 2), but the state
changes rarely: most random policies touch nothing. So instead of a Python loop over steps we walk
*segments* of steps during which the hand holds the same thing. Each segment is resolved with
whole-array tests (which step first enters a zone, leaves a cube, presses too hard), and what
happens inside it (the pen following the tip, a line being drawn, a handle following the tip) is
written with slice assignments. A policy with no contact costs one pass over its steps.

Every step's state is written out: the outcome records read it at the end of each primitive and
the trajectory (for drawing an execution later) is the same arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worker.world.config import WorldConfig

EMPTY, PEN, JOY1, JOY2 = 0, 1, 2, 3
HAND_NAMES = ("empty", "pen", "joystick1", "joystick2")


@dataclass(frozen=True)
class ContactTrace:
    """Everything the objects did, step by step (``S = n * T`` steps)."""

    hand: np.ndarray  # (S,) int8: what the hand holds after the step
    pen: np.ndarray  # (S, 3) pen position
    pen_functional: np.ndarray  # (S,) bool
    pen_held_ever: np.ndarray  # (S,) bool: the pen has been held in this policy
    line: np.ndarray  # (S, 4) last line (xa, ya, xb, yb), NaN before any line
    drawing: np.ndarray  # (S,) bool: this step extends (or starts) a line
    handles: np.ndarray  # (2, S, 3) normalized handle positions
    joystick_moved: np.ndarray  # (2, n) bool: joystick j moved during primitive k


def _first(mask: np.ndarray, offset: int, default: int) -> int:
    """Index (plus ``offset``) of the first True in ``mask``, or ``default``."""
    if mask.size == 0:
        return default
    i = int(mask.argmax())
    return offset + i if mask[i] else default


class Contacts:
    """The contact rules under one world configuration, with its constants precomputed."""

    def __init__(self, config: WorldConfig, reset_tip: np.ndarray) -> None:
        self.config = config
        self.reset_tip = np.asarray(reset_tip, dtype=float)
        self.centres = np.array([config.joystick1_centre, config.joystick2_centre])
        self.zones = np.vstack(([config.pen_rest], self.centres))  # pen at rest, then cubes
        d = self.reset_tip - self.zones
        self.reset_inside = np.array(
            [
                d[0] @ d[0] <= config.grab_radius**2,
                *(np.abs(d[1:]).max(-1) <= config.joystick_half_side),
            ]
        )

    def touches_nothing(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> bool:
        """True when no zone is ever entered from the reset state: then nothing else happens.

        ``x``, ``y`` are the tip at every step, ``z`` the height of each primitive. This is the
        common case; primitives whose height is outside every zone are ruled out first.
        """
        c = self.config
        T = c.steps
        half = c.joystick_half_side
        px, py, pz = c.pen_rest
        pen_room = c.grab_radius**2 - (z - pz) ** 2  # (n,) squared xy radius left at this z
        cube_z = np.abs(z[None, :] - self.centres[:, 2:3]) <= half  # (2, n)
        pen_z = pen_room >= 0
        if not (pen_z.any() or cube_z.any()):
            return True
        S = x.shape[0]
        inside = np.zeros((3, S + 1), dtype=bool)
        inside[:, 0] = self.reset_inside
        if pen_z.any():
            inside[0, 1:] = (x - px) ** 2 + (y - py) ** 2 <= np.repeat(pen_room, T)
        for j in range(2):
            if cube_z[j].any():
                cx, cy, _ = self.centres[j]
                inside[1 + j, 1:] = (
                    (np.abs(x - cx) <= half) & (np.abs(y - cy) <= half) & np.repeat(cube_z[j], T)
                )
        return not (inside[:, 1:] & ~inside[:, :-1]).any()

    def idle_trace(self, n: int) -> ContactTrace:
        """The trace of a policy that touched nothing."""
        S = n * self.config.steps
        return ContactTrace(
            hand=np.zeros(S, dtype=np.int8),
            pen=np.broadcast_to(np.asarray(self.config.pen_rest, float), (S, 3)).copy(),
            pen_functional=np.ones(S, dtype=bool),
            pen_held_ever=np.zeros(S, dtype=bool),
            line=np.full((S, 4), np.nan),
            drawing=np.zeros(S, dtype=bool),
            handles=np.zeros((2, S, 3)),
            joystick_moved=np.zeros((2, n), dtype=bool),
        )

    def simulate(self, tips: np.ndarray, press: np.ndarray, at_floor: np.ndarray) -> ContactTrace:
        """Run the rules over ``tips`` (``(S, 3)``, every step of every primitive).

        ``press`` and ``at_floor`` are per primitive (``(n,)``), constant within a primitive.
        """
        return simulate_contacts(tips, press, at_floor, self.reset_tip, self.config)


def simulate_contacts(
    tips: np.ndarray,
    press: np.ndarray,
    at_floor: np.ndarray,
    reset_tip: np.ndarray,
    config: WorldConfig,
) -> ContactTrace:
    """World.md's contact rules, segment by segment (see the module's docstring)."""
    S = tips.shape[0]
    T = config.steps
    n = S // T
    r2 = config.grab_radius**2
    half = config.joystick_half_side
    floor = config.floor
    centres = np.array([config.joystick1_centre, config.joystick2_centre])
    step_press = np.repeat(press, T)
    step_floor = np.repeat(at_floor, T)

    # Cubes never move: membership of every tip, and of every step's `prev`, computed once.
    # Per-component rows: numpy is much faster on them than on broadcasts over (S, 3).
    x, y, z = (np.ascontiguousarray(tips[:, i]) for i in range(3))
    in_cube = np.empty((2, S), dtype=bool)
    for j in range(2):
        cx, cy, cz = centres[j]
        in_cube[j] = (np.abs(x - cx) <= half) & (np.abs(y - cy) <= half) & (np.abs(z - cz) <= half)
    reset_in_cube = (np.abs(reset_tip[None] - centres) <= half).all(-1)  # (2,)
    in_cube_prev = np.concatenate((reset_in_cube[:, None], in_cube[:, :-1]), axis=1)
    entered_cube = in_cube & ~in_cube_prev

    hand = np.zeros(S, dtype=np.int8)
    pen = np.empty((S, 3))
    line = np.full((S, 4), np.nan)
    drawing = np.zeros(S, dtype=bool)
    handles = np.zeros((2, S, 3))
    moved = np.zeros((2, n), dtype=bool)

    pen_pos = np.asarray(config.pen_rest, dtype=float)
    handle_pos = [np.zeros(3), np.zeros(3)]
    last_line: np.ndarray | None = None
    functional = True
    break_step = S  # first step at which the pen is broken
    first_grab = S  # first step at which the pen is held
    state = EMPTY
    a = 0  # the current segment starts here
    check_from = 0  # first step at which the hand may change (at most one change a step)

    def in_pen_zone(lo: int, hi: int) -> np.ndarray:
        px, py, pz = pen_pos
        return (x[lo:hi] - px) ** 2 + (y[lo:hi] - py) ** 2 + (z[lo:hi] - pz) ** 2 <= r2

    def pen_entered(lo: int) -> np.ndarray:
        """Entered the pen's zone, as it is now, at steps ``lo..S-1``."""
        inside = in_pen_zone(max(lo - 1, 0), S)
        if lo == 0:
            d = reset_tip - pen_pos
            prev = np.concatenate(([float(d @ d) <= r2], inside[:-1]))
            return inside & ~prev
        return inside[1:] & ~inside[:-1]

    while a < S:
        if state == EMPTY:
            pen_e = pen_entered(check_from) if functional else np.zeros(S - check_from, bool)
            j_e = entered_cube[:, check_from:]
            s = _first(pen_e | j_e[0] | j_e[1], check_from, S)
            pen[a:s] = pen_pos
            handles[0, a:s] = handle_pos[0]
            handles[1, a:s] = handle_pos[1]
            if last_line is not None:
                line[a:s] = last_line
            if s == S:
                break
            i = s - check_from
            state = PEN if pen_e[i] else (JOY1 if j_e[0, i] else JOY2)
            a = s
        elif state == PEN:
            first_grab = min(first_grab, a)
            s_break = _first(step_press[a:] > config.break_press, a, S)
            s_release = _first(entered_cube[:, a + 1 :].any(0), a + 1, S)
            end = min(s_break, s_release)  # at a tie the release (rule 1) comes first
            hand[a:end] = PEN
            pen[a:end] = tips[a:end]
            handles[0, a:end] = handle_pos[0]
            handles[1, a:end] = handle_pos[1]
            last_line = _draw(tips, step_floor, a, end, last_line, line, drawing)
            if end == S:
                break
            if end > a:
                pen_pos = tips[end - 1].copy()
            pen_pos = np.array([pen_pos[0], pen_pos[1], floor])  # dropped to the floor below
            if s_break < s_release:
                functional = False
                break_step = end
            state = EMPTY
            a = end
            check_from = end + 1
        else:
            j = state - JOY1
            leave = ~in_cube[j, a + 1 :]
            if functional:
                leave = leave | pen_entered(a + 1)
            end = _first(leave, a + 1, S)
            hand[a:end] = state
            handles[j, a:end] = (tips[a:end] - centres[j]) / half
            handles[1 - j, a:end] = handle_pos[1 - j]
            pen[a:end] = pen_pos
            if last_line is not None:
                line[a:end] = last_line
            moved[j, a // T : (end - 1) // T + 1] = True
            handle_pos[j] = handles[j, end - 1].copy()
            if end == S:
                break
            state = EMPTY
            a = end
            check_from = end + 1

    steps = np.arange(S)
    return ContactTrace(
        hand=hand,
        pen=pen,
        pen_functional=steps < break_step,
        pen_held_ever=steps >= first_grab,
        line=line,
        drawing=drawing,
        handles=handles,
        joystick_moved=moved,
    )


def _draw(
    tips: np.ndarray,
    step_floor: np.ndarray,
    a: int,
    end: int,
    last_line: np.ndarray | None,
    line: np.ndarray,
    drawing: np.ndarray,
) -> np.ndarray | None:
    """Lines drawn while the functional pen is held over steps ``a..end-1``.

    A line runs over consecutive held steps at the floor; the step before ``a`` did not hold
    the pen, so no line continues into the segment. Returns the last line after the segment.
    """
    if end <= a:
        return last_line
    f = step_floor[a:end]
    if last_line is not None:
        line[a:end] = last_line
    if not f.any():
        return last_line
    idx = np.arange(end - a)
    starts = f & ~np.concatenate(([False], f[:-1]))
    run_start = np.maximum.accumulate(np.where(starts, idx, -1))
    run_last = np.maximum.accumulate(np.where(f, idx, -1))
    has = run_start >= 0
    seg = line[a:end]
    seg[has, 0:2] = tips[a + run_start[has], 0:2]
    seg[has, 2:4] = tips[a + run_last[has], 0:2]
    drawing[a:end] = f
    return seg[-1].copy()


def character_track(
    moved: np.ndarray, handles_at_ends: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The character after each primitive, and whether it has moved yet in this policy.

    ``moved`` is ``(2, n)`` (joystick j moved during primitive k), ``handles_at_ends`` is
    ``(2, n, 3)``. ``x`` follows joystick 1 and ``y`` joystick 2, refreshed only at the end of a
    primitive in which that joystick moved (paper); the last refresh of each axis carries
    forward, a forward-fill over primitives.
    """
    n = moved.shape[1]
    idx = np.arange(n)
    char = np.zeros((n, 2))
    for axis in range(2):
        last = np.maximum.accumulate(np.where(moved[axis], idx, -1))
        has = last >= 0
        char[has, axis] = handles_at_ends[axis, last[has], axis]
    return char, np.logical_or.accumulate(moved.any(0))
