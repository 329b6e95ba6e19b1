"""Each contact rule of docs/model.md, "Contacts", on a tip path built by hand."""

import numpy as np

from tests.helpers.contact_scenario import CFG, RESET, path
from worker.world.contacts import EMPTY, JOY1, PEN, simulate_contacts

T = CFG.steps
PEN_AT = (0.0, 0.6, 0.0)
FLOOR = CFG.floor


def run(tips, press=None, at_floor=None):
    n = tips.shape[0] // T
    press = np.zeros(n) if press is None else np.asarray(press, float)
    at_floor = np.zeros(n, bool) if at_floor is None else np.asarray(at_floor, bool)
    return simulate_contacts(tips, press, at_floor, RESET, CFG)


def test_grab_the_pen_and_carry_it():
    tips = path((RESET, PEN_AT), (PEN_AT, (0.3, 0.3, 0.2)))
    tr = run(tips)
    grab = int(np.argmax(tr.hand == PEN))
    # Grabbed at the first step inside the ball of radius 0.15.
    assert np.linalg.norm(tips[grab] - PEN_AT) <= CFG.grab_radius
    assert np.linalg.norm(tips[grab - 1] - PEN_AT) > CFG.grab_radius
    np.testing.assert_array_equal(tr.pen[grab:], tips[grab:])  # the pen follows the tip
    np.testing.assert_array_equal(tr.pen[:grab], np.tile(PEN_AT, (grab, 1)))
    assert tr.pen_held_ever[-1] and tr.pen_functional[-1]


def test_press_too_hard_and_break_it():
    above = (0.1, 0.5, FLOOR)
    tips = path((RESET, PEN_AT), (PEN_AT, above), (above, (0.2, 0.4, FLOOR)))
    # Primitive 2 presses gently (0.1), primitive 3 too hard (0.3 > 0.2).
    tr = run(tips, press=[0.0, 0.1, 0.3], at_floor=[False, True, True])
    broke = 2 * T  # the first step of primitive 3
    assert tr.pen_functional[broke - 1] and not tr.pen_functional[broke]
    # Dropped to the floor where it was (the last tip held), and never grabbed again.
    np.testing.assert_allclose(tr.pen[broke], [*tips[broke - 1, :2], FLOOR])
    assert (tr.hand[broke:] == EMPTY).all()
    np.testing.assert_array_equal(tr.pen[-1], tr.pen[broke])


def test_draw_a_line_and_read_its_first_and_last_points():
    a, b = (0.1, 0.5, FLOOR), (0.4, 0.2, FLOOR)
    tips = path((RESET, PEN_AT), (PEN_AT, a), (a, b))
    tr = run(tips, press=[0.0, 0.05, 0.05], at_floor=[False, True, True])
    # The line starts at the first held step at the floor (primitive 2's first step).
    np.testing.assert_allclose(tr.line[-1], [*tips[T, :2], *b[:2]])
    assert tr.drawing[T:].all() and not tr.drawing[:T].any()


def test_lifting_the_pen_ends_the_line_and_a_new_one_starts():
    a, b, c = (0.1, 0.5, FLOOR), (0.2, 0.4, FLOOR), (0.3, 0.3, FLOOR)
    lift = (0.25, 0.35, 0.1)
    tips = path((RESET, PEN_AT), (PEN_AT, a), (a, b), (b, lift), (lift, c))
    tr = run(tips, press=[0, 0.05, 0.05, 0, 0.05], at_floor=[0, 1, 1, 0, 1])
    np.testing.assert_allclose(tr.line[3 * T - 1], [*tips[T, :2], *b[:2]])  # first line
    np.testing.assert_allclose(tr.line[-1], [*tips[4 * T, :2], *c[:2]])  # the last line


def test_joysticks_move_the_character_only_at_the_end_of_a_primitive():
    c1 = np.array(CFG.joystick1_centre)
    c2 = np.array(CFG.joystick2_centre)
    j1_target = c1 + (0.1, -0.05, 0.0)
    j2_target = c2 + (-0.05, 0.15, 0.1)
    tips = path(
        (RESET, c1 + (0.1, 0.1, 0)),  # enter cube 1
        (c1 + (0.1, 0.1, 0), j1_target),  # move handle 1 inside the cube
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),  # leave the cube (handle 1 stays), stay away
        ((0.0, 0.0, 0.0), j2_target),  # enter cube 2
    )
    tr = run(tips)
    handles_at_ends = tr.handles[:, T - 1 :: T]
    char, moved = tr.character, tr.reached[:, 5]
    np.testing.assert_array_equal(tr.joystick_moved, [[1, 1, 0, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(handles_at_ends[0, 1], (j1_target - c1) / 0.2)
    # x follows joystick 1's x at the end of primitives 1 and 2, then stays; y follows j2 at 4.
    assert char[0, 0] == handles_at_ends[0, 0, 0] and char[0, 1] == 0
    assert char[1, 0] == handles_at_ends[0, 1, 0]
    assert char[2, 0] == char[1, 0]
    assert char[3, 0] == char[1, 0] and char[3, 1] == handles_at_ends[1, 3, 1]
    assert moved.all()
    # Within a primitive the handle moves every step but the character does not.
    assert tr.handles[0, T, 1] != tr.handles[0, 2 * T - 1, 1]
    assert char[0, 1] == 0  # joystick 1 never drives y


def test_touching_a_joystick_while_holding_the_pen_releases_both():
    c1 = np.array(CFG.joystick1_centre)
    tips = path((RESET, PEN_AT), (PEN_AT, c1))
    tr = run(tips)
    release = int(np.argmax(tr.hand[T:] == EMPTY)) + T
    assert tr.hand[release - 1] == PEN
    # Entering the cube released the pen; the joystick is not grabbed, its handle never moves.
    assert (tr.hand[release:] == EMPTY).all()
    assert not tr.joystick_moved.any()
    np.testing.assert_allclose(tr.pen[release], [*tips[release - 1, :2], FLOOR])  # dropped
    assert tr.pen_functional[-1]


def test_touching_the_pen_while_holding_a_joystick_releases_both():
    cfg_pen = np.array(PEN_AT)
    c1 = np.array(CFG.joystick1_centre)
    # A world whose pen sits inside joystick 1's cube, reached after the joystick is held.
    inside = c1 + (0.15, 0.15, 0.0)
    cfg = CFG.model_copy(update={"pen_rest": tuple(inside)})
    near = (-0.6, -0.45, 0.2)  # in the cube, 0.26 from the pen, reached away from it
    tips = path((RESET, near), (near, inside))
    tr = simulate_contacts(tips, np.zeros(2), np.zeros(2, bool), RESET, cfg)
    held = tr.hand == JOY1
    assert held.any()
    release = int(np.argmax(held[np.argmax(held) :] == 0)) + int(np.argmax(held))
    assert np.linalg.norm(tips[release] - inside) <= cfg.grab_radius
    assert (tr.hand[release:] == EMPTY).all()  # the pen is not grabbed either
    assert not tr.pen_held_ever[-1]
    np.testing.assert_array_equal(tr.handles[0, -1], tr.handles[0, release - 1])
    assert not np.array_equal(cfg_pen, inside)


def test_a_released_pen_drops_to_the_floor_and_can_be_grabbed_there():
    c1 = np.array(CFG.joystick1_centre)
    start = c1 + (0.3, 0.0, 0.0)  # outside the cube, x = -0.3
    tips = path(
        (RESET, PEN_AT),
        (PEN_AT, start),  # carry the pen next to cube 1
        (start, c1),  # enter cube 1: the pen drops at the floor below its last position
        (c1, (start[0], start[1], FLOOR)),  # go down to where the pen lies, at the floor
    )
    tr = run(tips, at_floor=[0, 0, 0, 1])
    dropped_at = tr.pen[3 * T - 1]
    assert dropped_at[2] == FLOOR
    assert tr.hand[-1] == PEN  # grabbed again where it lies
