"""Grabbing, releasing, carrying, breaking and drawing: docs/model.md, "Contacts".

The rules are a state machine over the hand (empty, pen, joystick 1, joystick 2) that must be
walked step by step, in order, exactly as the model states them. We write that loop literally and
compile it with numba: walking "segments" of constant hand state with whole-array numpy tests
instead, a policy that touches objects (most of IM-PB's, late in a run) costs about 90 numpy
calls, ~400 us; the compiled loop costs a few microseconds and reads like the spec
(measured: bench/bench_world.py; docs/development.md, "Dependencies, and why", says why numba
is one).

The kernel also writes each primitive's outcome record. ``Contacts.simulate`` returns every
step's state, for drawing; a learner's execution reads the records alone, from one compiled
pass beside the kinematics (``worker.world.records``). Both walks take each step of the rules
from ``worker.world.rules``, where they are written once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from worker.world import rules
from worker.world.config import WorldConfig
from worker.world.spaces import N_SPACES, SPACES, TOTAL_DIM

EMPTY, PEN, JOY1, JOY2 = rules.EMPTY, rules.PEN, rules.JOY1, rules.JOY2
HAND_NAMES = ("empty", "pen", "joystick1", "joystick2")
_OFFSETS = np.array([s.offset for s in SPACES], dtype=np.int64)


@dataclass(frozen=True)
class ContactTrace:
    """Everything the objects did, step by step (``S = n * T`` steps), and the records."""

    hand: np.ndarray  # (S,) int8: what the hand holds after the step
    pen: np.ndarray  # (S, 3) pen position
    pen_functional: np.ndarray  # (S,) bool
    pen_held_ever: np.ndarray  # (S,) bool: the pen has been held in this policy
    line: np.ndarray  # (S, 4) last line (xa, ya, xb, yb), NaN before any line
    drawing: np.ndarray  # (S,) bool: this step extends (or starts) a line
    handles: np.ndarray  # (2, S, 3) normalized handle positions
    joystick_moved: np.ndarray  # (2, n) bool: joystick j moved during primitive k
    character: np.ndarray  # (n, 2): the character after each primitive
    outcomes: np.ndarray  # (n, TOTAL_DIM) records, NaN where unreached
    reached: np.ndarray  # (n, N_SPACES) bool


class Contacts:
    """The contact rules under one world configuration, its constants laid out for the kernel."""

    def __init__(self, config: WorldConfig, reset_tip: np.ndarray) -> None:
        self.config = config
        self.reset_tip = np.ascontiguousarray(reset_tip, dtype=float)
        self.pen_rest = np.asarray(config.pen_rest, dtype=float)
        self.centres = np.array([config.joystick1_centre, config.joystick2_centre], dtype=float)
        # The rules' constants, in the order ``worker.world.records.pack_constants`` takes them.
        self.kernel_args: tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float, float] = (
            self.reset_tip,
            self.pen_rest,
            self.centres,
            float(config.joystick_half_side),
            float(config.grab_radius) ** 2,
            float(config.floor),
            float(config.break_press),
        )

    def simulate(self, tips: np.ndarray, press: np.ndarray, at_floor: np.ndarray) -> ContactTrace:
        """Run the rules over ``tips`` (``(S, 3)``, every step of every primitive).

        ``press`` and ``at_floor`` are per primitive (``(n,)``), constant within a primitive.
        """
        c = self.config
        T = c.steps
        S = tips.shape[0]
        n = S // T
        trace = ContactTrace(
            hand=np.zeros(S, dtype=np.int8),
            pen=np.empty((S, 3)),
            pen_functional=np.empty(S, dtype=np.bool_),
            pen_held_ever=np.empty(S, dtype=np.bool_),
            line=np.full((S, 4), np.nan),
            drawing=np.zeros(S, dtype=np.bool_),
            handles=np.empty((2, S, 3)),
            joystick_moved=np.zeros((2, n), dtype=np.bool_),
            character=np.empty((n, 2)),
            outcomes=np.full((n, TOTAL_DIM), np.nan),
            reached=np.zeros((n, N_SPACES), dtype=np.bool_),
        )
        _walk(
            np.ascontiguousarray(tips, dtype=float),
            np.ascontiguousarray(press, dtype=float),
            np.ascontiguousarray(at_floor, dtype=np.bool_),
            T,
            self.reset_tip,
            self.pen_rest,
            self.centres,
            float(c.joystick_half_side),
            float(c.grab_radius) ** 2,
            float(c.floor),
            float(c.break_press),
            _OFFSETS,
            trace.hand,
            trace.pen,
            trace.pen_functional,
            trace.pen_held_ever,
            trace.line,
            trace.drawing,
            trace.handles,
            trace.joystick_moved,
            trace.character,
            trace.outcomes,
            trace.reached,
        )
        return trace


def simulate_contacts(
    tips: np.ndarray,
    press: np.ndarray,
    at_floor: np.ndarray,
    reset_tip: np.ndarray,
    config: WorldConfig,
) -> ContactTrace:
    """World.md's contact rules over a tip path (``(S, 3)``), e.g. one built by hand in a test."""
    return Contacts(config, reset_tip).simulate(tips, press, at_floor)


@njit(cache=True)
def _walk(
    tips: np.ndarray,
    press: np.ndarray,
    at_floor: np.ndarray,
    T: int,
    reset: np.ndarray,
    pen_rest: np.ndarray,
    centres: np.ndarray,
    half: float,
    r2: float,
    floor: float,
    break_press: float,
    offsets: np.ndarray,
    out_hand: np.ndarray,
    out_pen: np.ndarray,
    out_functional: np.ndarray,
    out_held_ever: np.ndarray,
    out_line: np.ndarray,
    out_drawing: np.ndarray,
    out_handles: np.ndarray,
    out_moved: np.ndarray,
    out_character: np.ndarray,
    outcomes: np.ndarray,
    reached: np.ndarray,
) -> None:
    """The step loop (docs/model.md, "Contacts" and "Outcome spaces"), each step the rules'
    ``rules.step``, its state written to the ``out_*`` step arrays (``(S, ...)``)."""
    S = tips.shape[0]
    n = S // T
    rules_k = (
        centres[0, 0],
        centres[0, 1],
        centres[0, 2],
        centres[1, 0],
        centres[1, 1],
        centres[1, 2],
        half,
        r2,
        floor,
        break_press,
    )
    state = rules.start(pen_rest[0], pen_rest[1], pen_rest[2])
    handle = np.zeros((2, 3))
    ever_moved = np.zeros(2, dtype=np.bool_)
    char = np.zeros(2)
    char_moved = False
    px, py, pz = reset[0], reset[1], reset[2]  # `prev`: the reset tip, then the last tip
    for k in range(n):
        pressing = press[k]
        floor_k = at_floor[k]
        for t in range(T):
            s = k * T + t
            x, y, z = tips[s, 0], tips[s, 1], tips[s, 2]
            state, drew = rules.step(x, y, z, px, py, pz, pressing, floor_k, state, rules_k)
            hand, functional, held_ever, pen_x, pen_y, pen_z, _, has_line, la, lb, lc, ld = state
            if hand >= rules.JOY1:
                j = hand - rules.JOY1
                handle[j, 0] = (x - centres[j, 0]) / half
                handle[j, 1] = (y - centres[j, 1]) / half
                handle[j, 2] = (z - centres[j, 2]) / half
                out_moved[j, k] = True
                ever_moved[j] = True
            out_hand[s] = hand
            out_pen[s, 0], out_pen[s, 1], out_pen[s, 2] = pen_x, pen_y, pen_z
            out_functional[s] = functional
            out_held_ever[s] = held_ever
            if has_line:
                out_line[s, 0], out_line[s, 1], out_line[s, 2], out_line[s, 3] = la, lb, lc, ld
            out_drawing[s] = drew
            out_handles[:, s, :] = handle
            px, py, pz = x, y, z
        # 3. End of the primitive: the character, then the record.
        if out_moved[0, k]:
            char[0] = handle[0, 0]
            char_moved = True
        if out_moved[1, k]:
            char[1] = handle[1, 1]
            char_moved = True
        out_character[k, :] = char
        _, functional, held_ever, pen_x, pen_y, pen_z, _, has_line, la, lb, lc, ld = state
        e = k * T + T - 1
        o = offsets
        outcomes[k, o[0] : o[0] + 3] = tips[e]
        reached[k, 0] = True
        if held_ever and functional:
            outcomes[k, o[1]], outcomes[k, o[1] + 1], outcomes[k, o[1] + 2] = pen_x, pen_y, pen_z
            reached[k, 1] = True
        if has_line and functional:
            p = o[2]
            outcomes[k, p], outcomes[k, p + 1], outcomes[k, p + 2], outcomes[k, p + 3] = (
                la,
                lb,
                lc,
                ld,
            )
            reached[k, 2] = True
        for j in range(2):
            if ever_moved[j]:
                outcomes[k, o[3 + j] : o[3 + j] + 3] = handle[j]
                reached[k, 3 + j] = True
        if char_moved:
            outcomes[k, o[5] : o[5] + 2] = char
            reached[k, 5] = True
