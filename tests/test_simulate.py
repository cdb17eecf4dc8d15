from __future__ import annotations

import contextlib
import random

from ppp_jax.simulate import InvalidMove, apply_move, replay
from ppp_jax.world import Movable, Problem, Shape, occupancy

from .conftest import grid

ONE = Shape(((0, 0),))
WALLS = grid("""
#######
#     #
#     #
#     #
#######
""")


def box_problem(**kw) -> Problem:
    movables = kw.pop("movables", (Movable("A", ONE, (2, 2), (2, 4)),))
    return Problem("t", WALLS, kw.pop("robot", (2, 1)), kw.pop("robot_goal", None), movables)


def test_valid_plan_reaches_the_goal_and_counts_moves():
    r = replay(box_problem(robot_goal=(1, 1)), "RRull")
    assert r.ok, r.reason
    assert r.final.anchors == ((2, 4),) and r.final.robot == (1, 1)
    assert (r.pushes, r.transits) == (2, 3)


def test_step_into_a_wall_is_rejected_at_its_index():
    r = replay(box_problem(), "uu")
    assert r.error_index == 1 and "runs into the wall at [0, 1]" in r.reason
    r = replay(box_problem(), "RRRR")  # the box reaches column 5, then meets the wall
    assert r.error_index == 3 and "into a wall" in r.reason


def test_pull_is_rejected():
    r = replay(box_problem(), "RL")  # robot at (2,2) after one push; box at (2,3) to its right
    assert r.error_index == 1 and "pull" in r.reason


def test_inadmissible_contact_is_rejected():
    shape = Shape(((0, 0), (0, 1)), cof=(0.5, 0.2))  # only the left cell may be pushed vertically
    p = box_problem(robot=(1, 3), movables=(Movable("A", shape, (2, 2), (3, 2)),))
    assert replay(p, "D").error_index == 0
    assert "admissible contact" in replay(p, "D").reason
    assert replay(p, "lD").ok


def test_pushing_two_movables_at_once_is_rejected():
    p = box_problem(movables=(Movable("A", ONE, (2, 2), (2, 3)), Movable("B", ONE, (2, 3), (2, 4))))
    r = replay(p, "R")
    assert r.error_index == 0 and "one movable at a time" in r.reason


def test_wrong_case_letters_are_rejected():
    p = box_problem()
    assert "uppercase" in replay(p, "r").reason  # transit into a movable
    assert "lowercase" in replay(p, "U").reason  # push that touches nothing
    assert replay(p, "x").error_index == 0


def test_plan_that_stops_short_reports_goal_not_reached():
    r = replay(box_problem(robot_goal=(1, 1)), "RR")
    assert r.error_index == 2 and "robot at [2, 3]" in r.reason
    r = replay(box_problem(), "R")
    assert r.error_index == 1 and "'A'" in r.reason


def _judge_move_by_move(problem: Problem, moves: str) -> tuple:
    """The replay's verdict the slow way: the occupancy rebuilt and :func:`apply_move` asked at every move."""
    config, configs, pushes = problem.start, [problem.start], 0
    for k, move in enumerate(moves):
        try:
            config = apply_move(problem, config, move, occupancy(problem, config))
        except InvalidMove as err:
            return tuple(configs), k, str(err), pushes
        pushes += move.isupper()
        configs.append(config)
    return tuple(configs), None, None, pushes


def test_replay_agrees_with_apply_move_on_random_walks_of_odd_shapes():
    # a bar, an L with its own COF, a 2x2 and a shape with negative offsets, pushed at random (mostly
    # valid moves, then one random letter that may be invalid), near the walls and each other
    walls = grid("""
##########
#        #
#  #     #
#        #
#     #  #
#        #
##########
""")
    shapes = (
        Shape(((0, 0), (0, 1), (0, 2))),
        Shape(((0, 0), (1, 0), (1, 1)), cof=(1.0, 1.0)),
        Shape(((0, 0), (0, 1), (1, 0), (1, 1))),
        Shape(((0, 0), (1, -1), (1, 0))),
    )
    movables = tuple(
        Movable(f"M{i}", s, a, a)
        for i, (s, a) in enumerate(zip(shapes, ((1, 2), (3, 3), (4, 7), (1, 7)), strict=True))
    )
    problem = Problem("walk", walls, (5, 1), None, movables)
    rng = random.Random(7)
    letters = "udlrUDLRx"
    checked = pushes = invalid = 0
    for _ in range(150):
        config, moves = problem.start, ""
        for _ in range(rng.randrange(1, 80)):
            valid = []
            for m in letters[:8]:
                with contextlib.suppress(InvalidMove):
                    valid.append((m, apply_move(problem, config, m)))
            if not valid or rng.random() < 0.05:
                moves += rng.choice(letters)
                break
            pushing = [v for v in valid if v[0].isupper()]
            move, config = rng.choice(pushing if pushing and rng.random() < 0.7 else valid)
            moves += move
        r = replay(problem, moves, require_goal=False)
        configs, error_index, reason, pushed = _judge_move_by_move(problem, moves)
        assert (r.configs, r.error_index, r.reason, r.pushes) == (configs, error_index, reason, pushed), moves
        assert r.transits == len(r.configs) - 1 - r.pushes
        checked, pushes, invalid = (
            checked + len(moves),
            pushes + r.pushes,
            invalid + (r.error_index is not None),
        )
    assert pushes > 100 and checked > 2000 and invalid > 10, (
        pushes,
        checked,
        invalid,
    )  # the walks did push and err
