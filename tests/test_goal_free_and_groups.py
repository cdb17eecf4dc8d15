"""Movables without a goal, interchangeable movables (groups) and the ``any`` contact rule: in every
file format, the simulator, the renderer and every planner; every plan replayed."""

from __future__ import annotations

import numpy as np
import pytest

from ppp_jax import io, render
from ppp_jax.errors import InputError
from ppp_jax.planners import plan_problem
from ppp_jax.simulate import replay
from ppp_jax.world import Config, Movable, Problem, Shape, at_goal, misplaced

# X has no goal: it stands in the doorway and must be pushed aside for A to reach its goal.
DOORWAY = """
; name: doorway_obstacle
[start]
###########
#    #    #
# @A X    #
#    #    #
###########

[goal]
###########
#    #    #
#       A #
#    #    #
###########
"""

# Two interchangeable boxes (one group): either may end on either goal.
SWAP = """
; name: swap
[start]
########
#@     #
# A  B #
#      #
########

[goal]
########
#      #
#      #
# B  A #
########

[groups]
boxes A B
"""


def test_a_movable_absent_from_the_goal_grid_has_no_goal_in_every_format(tmp_path):
    problem = io.parse_text(DOORWAY, "doorway.txt")
    assert problem.movables[1].goal is None and problem.placed == (0,)
    assert problem.to_dict()["movables"][1]["goal"] is None
    for ext in (".json", ".txt"):
        io.save_problem(problem, tmp_path / f"p{ext}")
        assert io.load_problem(tmp_path / f"p{ext}").to_dict() == problem.to_dict()
    with pytest.raises(InputError, match="has no goal, which XSB cannot say"):
        io.save_problem(problem, tmp_path / "p.xsb")
    assert "X: 1x1 start [2, 5] goal none" in render.ascii_art(problem)
    render.problem_png(problem, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 0


def test_the_goal_test_ignores_a_movable_without_a_goal():
    problem = io.parse_text(DOORWAY, "doorway.txt")
    done = Config((2, 2), ((2, 8), (1, 5)))
    assert at_goal(problem, done) and misplaced(problem, done) == []


@pytest.mark.parametrize("planner", ["elplan", "elplan-k", "lplan", "flat", "exact", "sequential", "auto"])
def test_every_planner_handles_a_movable_without_a_goal(planner):
    problem = io.parse_text(DOORWAY, "doorway.txt")
    result = plan_problem(problem, planner, "reference")
    if planner in ("lplan", "flat"):  # they never move a movable that has no goal: the doorway stays shut
        assert result.status == "unsolvable"
    else:
        assert result.status == "solved", result.reason
        assert replay(problem, result.moves).ok


def test_groups_round_trip_and_any_member_may_take_any_goal_of_its_group(tmp_path):
    problem = io.parse_text(SWAP, "swap.txt")
    assert problem.groups == {"boxes": (0, 1)}
    for ext in (".json", ".txt", ".xsb"):
        io.save_problem(problem, tmp_path / f"p{ext}")
        back = io.load_problem(tmp_path / f"p{ext}")
        assert back.groups == {"boxes": (0, 1)}
    assert at_goal(problem, Config((1, 1), ((3, 2), (3, 5))))  # A on B's goal, B on A's
    assert not at_goal(problem, Config((1, 1), ((3, 2), (3, 3))))
    assert misplaced(problem, Config((1, 1), ((3, 2), (3, 3)))) == [1]
    exact = plan_problem(problem, "exact", "reference")
    sequential = plan_problem(problem, "sequential", "reference")
    elplan = plan_problem(problem, "elplan", "reference")  # plans the assigned goals: also a valid end
    for result in (exact, sequential, elplan):
        assert result.status == "solved" and replay(problem, result.moves).ok
    # the exact and sequential planners honour the set (no crossing); ELPLAN aims at the assignment
    assert len(exact.moves) <= len(sequential.moves) < len(elplan.moves)


def test_xsb_boxes_form_one_group():
    (level,) = io.parse_xsb("#####\n#@$.#\n#$. #\n#####\n", "l.xsb")
    assert level.groups == {"boxes": (0, 1)}


def test_a_group_needs_goals_and_one_shape():
    walls = np.zeros((3, 6), dtype=bool)
    box, bar = Shape(((0, 0),)), Shape(((0, 0), (0, 1)))
    no_goal = Problem(
        "p",
        walls,
        (0, 0),
        None,
        (Movable("A", box, (1, 1), None, "g"), Movable("B", box, (1, 3), (2, 3), "g")),
    )
    with pytest.raises(InputError, match="of group 'g' has no goal"):
        plan_problem(no_goal, "elplan", "reference")
    shapes = Problem(
        "p",
        walls,
        (0, 0),
        None,
        (Movable("A", box, (1, 1), (2, 1), "g"), Movable("B", bar, (1, 3), (2, 3), "g")),
    )
    with pytest.raises(InputError, match="differ in shape"):
        plan_problem(shapes, "elplan", "reference")


def test_the_any_contact_rule_lets_every_face_cell_push(tmp_path):
    cof = Shape(((0, 0), (0, 1), (0, 2)))  # a 1x3 bar: the COF rule pushes it sideways only at its middle
    any_ = Shape(((0, 0), (0, 1), (0, 2)), contact="any")
    assert cof.contacts["d"] == ((0, 1),) and any_.contacts["d"] == ((0, 0), (0, 1), (0, 2))
    text = "; contact: any\n[start]\n#######\n#@    #\n# AAA #\n#     #\n#######\n[goal]\n#######\n#     #\n#     #\n# AAA #\n#######\n"
    problem = io.parse_text(text, "bar.txt")
    assert problem.contact == "any" and problem.to_dict()["contact"] == "any"
    for ext in (".json", ".txt"):
        io.save_problem(problem, tmp_path / f"p{ext}")
        assert io.load_problem(tmp_path / f"p{ext}").to_dict() == problem.to_dict()
    result = plan_problem(problem, "elplan", "reference")
    assert result.status == "solved" and replay(problem, result.moves).ok
    assert result.moves.startswith("rD")  # from the robot's cell it pushes the bar's end cell down at once
