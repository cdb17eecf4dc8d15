from __future__ import annotations

import pytest

from ppp_jax.world import Config, Movable, Problem, Shape, config_errors, freeze, problem_errors

from .conftest import grid


def test_one_by_one_is_pushable_from_every_side():
    shape = Shape(((0, 0),))
    assert shape.contacts == {"u": ((0, 0),), "d": ((0, 0),), "l": ((0, 0),), "r": ((0, 0),)}
    assert dict((d, o) for d, o in shape.pusher_offsets) == {
        "u": (1, 0),
        "d": (-1, 0),
        "l": (0, 1),
        "r": (0, -1),
    }


def test_two_by_two_even_sides_admit_both_middle_cells():
    shape = Shape(((0, 0), (0, 1), (1, 0), (1, 1)))
    assert shape.effective_cof == (1.0, 1.0)
    assert shape.contacts["d"] == ((0, 0), (0, 1))
    assert shape.contacts["r"] == ((0, 0), (1, 0))
    assert len(shape.pusher_offsets) == 8


def test_horizontal_bar_one_by_three_pushes_along_only_from_the_ends_and_across_from_the_middle():
    bar = Shape(((0, 0), (0, 1), (0, 2)))
    assert bar.effective_cof == (0.5, 1.5)
    assert bar.contacts["r"] == ((0, 0),)  # robot left of the bar
    assert bar.contacts["l"] == ((0, 2),)
    assert bar.contacts["d"] == ((0, 1),)  # only the middle cell's face meets x = 1.5
    assert bar.contacts["u"] == ((0, 1),)


def test_l_shape_contacts_follow_the_centre_of_friction():
    # X.
    # XX   cells (0,0), (1,0), (1,1); COF = mean of centres = (1.1667, 0.8333)
    ell = Shape(((0, 0), (1, 0), (1, 1)))
    cy, cx = ell.effective_cof
    assert cy == pytest.approx(7 / 6) and cx == pytest.approx(5 / 6)
    assert ell.contacts["d"] == ((0, 0),)  # the face above (0,0) spans x in [0,1] and meets x = 5/6
    assert ell.contacts["u"] == ((1, 0),)  # from below only under (1,0)
    assert ell.contacts["r"] == ((1, 0),)  # from the left: the face of (1,0) spans y in [1,2]
    assert ell.contacts["l"] == ((1, 1),)
    # a user COF moves the contacts: at the corner point (1, 1) both lower cells qualify from below
    custom = Shape(ell.cells, cof=(1.0, 1.0))
    assert custom.contacts["u"] == ((1, 0), (1, 1))
    assert custom.contacts["r"] == ((0, 0), (1, 0))


def test_off_centre_cof_removes_contacts():
    shape = Shape(((0, 0), (0, 1)), cof=(0.5, 0.2))
    assert shape.contacts["d"] == ((0, 0),)
    assert shape.contacts["u"] == ((0, 0),)


def test_freeze_turns_a_movable_into_obstacle_cells():
    walls = grid("#####\n#   #\n#   #\n#####")
    m = Movable("A", Shape(((0, 0), (0, 1))), (1, 1), (2, 1))
    p = Problem("t", walls, (2, 3), None, (m,))
    frozen = freeze(p, p.start, [0])
    assert frozen[1, 1] and frozen[1, 2] and not frozen[2, 1]
    assert not p.walls[1, 1]


def test_problem_errors_name_overlaps_walls_and_robot():
    walls = grid("#####\n#   #\n#####")
    a = Movable("A", Shape(((0, 0),)), (1, 1), (1, 2))
    b = Movable("B", Shape(((0, 0),)), (1, 1), (0, 0))
    p = Problem("t", walls, (1, 1), None, (a, b))
    errors = problem_errors(p)
    assert any("overlap" in e for e in errors)
    assert any("robot start [1, 1] is inside movable" in e for e in errors)
    assert any("covers wall cell [0, 0]" in e for e in errors)
    assert config_errors(p, Config((1, 3), ((1, 1), (1, 2)))) == []


def test_digest_ignores_the_name_and_sees_the_content():
    walls = grid("####\n#  #\n####")
    m = Movable("A", Shape(((0, 0),)), (1, 1), (1, 2))
    p1 = Problem("x", walls, (1, 2), None, (m,))
    p2 = Problem("y", walls, (1, 2), None, (m,))
    p3 = Problem("x", walls, (1, 2), (1, 1), (m,))
    assert p1.digest == p2.digest != p3.digest


def test_freeze_matches_painting_cell_by_cell_even_off_the_grid():
    # freeze's flat stores against the plain definition: walls plus each chosen footprint, clipped
    import random

    import numpy as np

    walls = grid("######\n#    #\n#  # #\n#    #\n######")
    shapes = (Shape(((0, 0),)), Shape(((0, 0), (1, -1), (1, 0))), Shape(((0, 0), (0, 1), (1, 0), (1, 1))))
    p = Problem(
        "t", walls, (1, 1), None, tuple(Movable(f"M{i}", s, (1, 1), None) for i, s in enumerate(shapes))
    )
    rng = random.Random(3)
    for _ in range(300):
        config = Config((1, 1), tuple((rng.randrange(-2, 7), rng.randrange(-2, 8)) for _ in shapes))
        chosen = [i for i in range(len(shapes)) if rng.random() < 0.6]
        expected = np.array(walls)
        for i in chosen:
            for r, c in shapes[i].cells:
                r, c = r + config.anchors[i][0], c + config.anchors[i][1]
                if 0 <= r < walls.shape[0] and 0 <= c < walls.shape[1]:
                    expected[r, c] = True
        got = freeze(p, config, chosen)
        assert got.dtype == bool and not got.flags.writeable and np.array_equal(got, expected)


def test_config_errors_read_a_covered_wall_cell_as_its_movable():
    # the first movable on a wall cell covers it; a second one there overlaps the first, and a robot
    # there is inside it (the messages config_errors has always given)
    walls = grid("#####\n#   #\n#####")
    a = Movable("A", Shape(((0, 0),)), (0, 1), None)
    b = Movable("B", Shape(((0, 0), (1, 0))), (0, 1), None)
    p = Problem("t", walls, (0, 1), None, (a, b))
    assert config_errors(p, p.start) == [
        "movable 'A' at its start covers wall cell [0, 1]",
        "movables 'A' and 'B' overlap at [0, 1] in the start",
        "robot start [0, 1] is inside movable 'B'",
    ]
    assert config_errors(p, Config((5, 1), ((1, 4), (2, 3)))) == [
        "movable 'A' at its start covers wall cell [1, 4]",
        "movable 'B' at its start [2, 3] leaves the 3x5 grid",
        "movable 'B' at its start covers wall cell [2, 3]",
        "robot start [5, 1] is outside the 3x5 grid",
    ]
