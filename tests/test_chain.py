"""Pushes that push others (``pushes: chain``): the simulator, the formats, the planners, every plan replayed."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ppp_jax.cli import main
from ppp_jax.errors import InputError
from ppp_jax.io import format_json, format_text, format_xsb, load_problem, parse_json, parse_text
from ppp_jax.planners import plan_problem
from ppp_jax.simulate import InvalidMove, apply_move, replay
from ppp_jax.world import Config, Movable, Problem, Shape, problem_errors

from .test_planners import tiny_random

CHAIN = Path(__file__).resolve().parent.parent / "examples" / "chain"
PUZZLES = sorted(p.stem for p in CHAIN.glob("*.txt"))
ONE = Shape(((0, 0),))


def row(*movables: Movable, pushes: str = "chain") -> Problem:
    """A 1x8 corridor inside walls, the robot at its left end."""
    walls = np.ones((3, 10), bool)
    walls[1, 1:9] = False
    return Problem("row", walls, (1, 1), None, movables, pushes=pushes)


def test_a_chain_push_moves_every_movable_in_the_line_and_a_wall_blocks_them_all():
    p = row(Movable("A", ONE, (1, 2), None), Movable("B", ONE, (1, 3), None), Movable("C", ONE, (1, 5), None))
    after = apply_move(p, p.start, "R")
    assert after == Config((1, 2), ((1, 3), (1, 4), (1, 5)))
    run = replay(p, "RRRRR", require_goal=False)  # C joins the chain, then the wall stops all three
    assert [c.anchors for c in run.configs[-2:]] == [((1, 5), (1, 6), (1, 7)), ((1, 6), (1, 7), (1, 8))]
    assert run.error_index == 4 and "moves movable 'C' into a wall (pushed along by 'A')" in run.reason
    single = replace(p, pushes="single")
    with pytest.raises(InvalidMove, match="would push 'B' as well: one movable at a time"):
        apply_move(single, single.start, "R")


def test_a_pushed_movable_pushes_another_on_any_face_while_the_robot_keeps_the_cof_rule():
    walls = np.zeros((6, 6), bool)
    bar = Shape(((0, 0), (0, 1)), cof=(0.5, 0.3))  # pushed up or down through its left cell only
    p = Problem(
        "bar",
        walls,
        (0, 3),
        None,
        (Movable("C", ONE, (1, 3), None), Movable("B", bar, (2, 2), None)),
        pushes="chain",
    )
    assert apply_move(p, p.start, "D").anchors == ((2, 3), (3, 2))  # C pushes B on its right cell
    with pytest.raises(InvalidMove, match="not an admissible contact"):
        apply_move(p, Config((1, 3), ((0, 0), (2, 2))), "D")  # the robot itself may not


@pytest.mark.parametrize("name", PUZZLES)
def test_chain_puzzles_are_solved_by_exact_sequential_and_auto_and_unsolvable_with_single_pushes(name):
    p = load_problem(CHAIN / f"{name}.txt")
    assert p.pushes == "chain"
    for planner in ("exact", "sequential", "auto"):
        result = plan_problem(p, planner)
        assert result.status == "solved", (planner, result.reason)
        run = replay(p, result.moves)
        assert run.ok, run.reason
        assert sum(s.end - s.begin for s in result.segments) == len(result.moves)
        assert not replay(replace(p, pushes="single"), result.moves).ok  # it needs a chain push
    single = replace(p, pushes="single")
    for planner in ("exact", "sequential"):
        assert plan_problem(single, planner).status == "unsolvable"


@pytest.mark.parametrize("planner", ["lplan", "elplan", "elplan-k"])
def test_the_precedence_graph_planners_refuse_chain_problems_as_sp1_only(planner, capsys):
    p = load_problem(CHAIN / "corridor.txt")
    with pytest.raises(InputError, match=f"the {planner} planner is SP\\^1-only"):
        plan_problem(p, planner)
    assert main(["plan", str(CHAIN / "corridor.txt"), "--planner", planner, "--backend", "reference"]) == 2
    assert "SP^1-only" in capsys.readouterr().err


def test_flat_plans_sp1_pushes_which_chain_rules_accept():
    walls = np.zeros((5, 8), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    p = Problem(
        "room",
        walls,
        (2, 1),
        None,
        (Movable("A", ONE, (1, 2), (1, 4)), Movable("B", ONE, (3, 2), (3, 5))),
        pushes="chain",
    )
    result = plan_problem(p, "flat")
    assert (
        result.status == "solved"
        and replay(p, result.moves).ok
        and replay(replace(p, pushes="single"), result.moves).ok
    )


def test_the_push_rule_round_trips_through_json_and_text_and_absent_means_single(tmp_path):
    p = load_problem(CHAIN / "tool.txt")
    assert parse_json(format_json(p)).pushes == "chain" and parse_text(format_text(p)).pushes == "chain"
    assert json.loads(format_json(p))["pushes"] == "chain" and "; pushes: chain" in format_text(p)
    single = replace(p, pushes="single")
    assert "pushes" not in single.to_dict() and "pushes" not in format_text(single)
    assert parse_json(format_json(single)).pushes == "single" and single.digest != p.digest
    with pytest.raises(InputError, match="pushes are 'chain'"):
        format_xsb([replace(load_problem(CHAIN / "corridor.txt"), movables=())])


def test_a_bad_push_rule_names_its_field_or_line():
    body = json.loads(format_json(load_problem(CHAIN / "tool.txt")))
    with pytest.raises(InputError, match="pushes.*expected one of single, chain"):
        parse_json(json.dumps({**body, "pushes": "all"}), "p.json")
    text = format_text(load_problem(CHAIN / "tool.txt")).replace("; pushes: chain", "; pushes: many")
    with pytest.raises(InputError) as err:
        parse_text(text, "p.txt")
    assert (err.value.line, err.value.col) == (2, 10)
    assert problem_errors(replace(load_problem(CHAIN / "tool.txt"), pushes="many"))


def tiny_chain(seed: int) -> Problem:
    return replace(tiny_random(seed), pushes="chain")


def agree_with_exact(seed: int) -> None:
    """The sequential planner's chain search finds a plan exactly when the exact planner does."""
    p = tiny_chain(seed)
    if problem_errors(p):
        pytest.skip("the random goals overlap the robot's goal")
    exact, seq = plan_problem(p, "exact"), plan_problem(p, "sequential")
    assert seq.status == exact.status, seq.reason
    for result in (exact, seq):
        if result.status == "solved":
            assert replay(p, result.moves).ok


@pytest.mark.parametrize("seed", [9, 33, 37, 98])
def test_sequential_chain_search_agrees_with_the_exact_planner(seed):
    agree_with_exact(seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(100, 160))
def test_sequential_chain_search_agrees_with_the_exact_planner_on_more_seeds(seed):
    agree_with_exact(seed)


def tiny_shapes(seed: int) -> Problem:
    """A bar or an L (some with a COF that admits one cell of a side) and a 1x1 box (half the time
    goal-free), chain pushes, in a 7x8 room with a few random walls."""
    rng = np.random.default_rng(seed)
    walls = rng.random((7, 8)) < 0.04
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    bar = (
        Shape(((0, 0), (0, 1))),
        Shape(((0, 0), (0, 1)), cof=(0.5, 0.3)),
        Shape(((0, 0), (1, 0), (1, 1)), cof=(1.0, 1.0)),
    )[seed % 3]
    free = [(int(r), int(c)) for r, c in np.argwhere(~walls)]
    for _ in range(100):
        picks = [free[k] for k in rng.permutation(len(free))[:5]]
        box_goal = picks[4] if rng.random() < 0.5 else None
        p = Problem(
            f"shapes{seed}",
            walls,
            picks[0],
            None,
            (Movable("B", bar, picks[1], picks[2]), Movable("c", ONE, picks[3], box_goal)),
            pushes="chain",
        )
        if not problem_errors(p):
            return p
    raise AssertionError("no valid problem drawn")


@pytest.mark.parametrize("seed", range(12))
def test_sequential_chain_search_agrees_with_exact_on_random_shapes(seed):
    """Bars and Ls under chain pushes (the dead test with any-face contacts): same verdict, plans replayed."""
    p = tiny_shapes(seed)
    exact, seq = plan_problem(p, "exact"), plan_problem(p, "sequential")
    assert seq.status == exact.status, seq.reason
    for result in (exact, seq):
        if result.status == "solved":
            assert replay(p, result.moves).ok


def test_the_renderer_names_the_rule_and_animates_a_chain_plan(tmp_path, capsys):
    from ppp_jax.render import ascii_art, plan_gif

    p = load_problem(CHAIN / "tool.txt")
    assert ascii_art(p).splitlines()[-1].startswith("pushes: chain")
    assert "pushes" not in ascii_art(replace(p, pushes="single"))
    run = plan_gif(p, "rrD", tmp_path / "plan.gif")
    assert run.ok and (tmp_path / "plan.gif").stat().st_size > 0
    assert main(["show", str(CHAIN / "tool.txt")]) == 0
    assert "chain_tool: 6x7, 2 movables, chain pushes" in capsys.readouterr().out


#: Random 7x8 rooms (a target of 1-3 cells, two goal-free movables) that the exact planner proves
#: unsolvable with single pushes and solvable with chain pushes: 5 of 600 seeds drawn.
CHAIN_ONLY = sorted((Path(__file__).parent / "fixtures" / "chain").glob("*.json"))


@pytest.mark.parametrize("path", CHAIN_ONLY, ids=lambda p: p.stem)
def test_random_chain_only_rooms_are_solved_by_sequential_and_auto(path):
    p = load_problem(path)
    assert p.pushes == "chain"
    for planner in ("sequential", "auto"):
        result = plan_problem(p, planner)
        assert result.status == "solved", result.reason
        assert replay(p, result.moves).ok and not replay(replace(p, pushes="single"), result.moves).ok
    assert plan_problem(replace(p, pushes="single"), "sequential").status == "unsolvable"
