"""The task level and Algorithm 1: the PDDL domain, both planners, re-planning from motion failures,
clearance locations against the Srivastava baseline, and Table 1."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from ppp_jax.tabletop.table1 import PAPER, table1, table1_markdown
from unified_planning.io import PDDLReader, PDDLWriter
from unified_planning.plans import ActionInstance, SequentialPlan
from unified_planning.shortcuts import PlanValidator

from ppp_jax.tabletop.generate import object_scene
from ppp_jax.tabletop.io import load_scene
from ppp_jax.tabletop.motion import motion_tables
from ppp_jax.tabletop.pddl import ACTION_NAMES, PREDICATES, Task, TaskAction, domain, lifted, solve, strips
from ppp_jax.tabletop.simulate import replay
from ppp_jax.tabletop.tamp import Retrieval, retrieve

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "tabletop"
SHELF = load_scene(EXAMPLES / "crowded_shelf.scene.txt")  # X behind A (3, 3) and B (4, 3)


def one_obstacle_task() -> Task:
    """The task after X's grasp failed on A: A is an obstacle with a clearance location."""
    objects = {"lgripper": "gripper", "X": "obj", "A": "obj", "loc_X": "loc", "loc_A": "loc", "clear_A": "loc"}
    facts = {("empty", "lgripper"), ("robotAt", "robot_gp_X"), ("obstacle", "A"),
             ("obstructs", "A", "larm_mp_gp_X", "X"), ("isClearanceLocation", "clear_A", "A", "X")}
    bases = ["robot_gp_X", "robot_gp_A", "robot_pdp_clear_A"]
    for obj, loc, base, arm, traj in [("X", "loc_X", "robot_gp_X", "larm_gp_X", "larm_mp_gp_X"),
                                      ("A", "loc_A", "robot_gp_A", "larm_gp_A", "larm_mp_gp_A"),
                                      ("A", "clear_A", "robot_pdp_clear_A", "larm_pdp_clear_A", "larm_mp_pdp_clear_A")]:
        objects.update({arm: "armpose", traj: "armtraj"})
        facts |= {("isGrasp", arm, obj, loc), ("isMotion", traj, base, arm)}
        if loc.startswith("loc"):
            facts.add(("objectAt", obj, loc))
    for dest in bases:
        objects.update({dest: "basepose", "robot_mp_" + dest[6:]: "basetraj"})
        facts |= {("isMotion", "robot_mp_" + dest[6:], src, dest) for src in bases if src != dest}
    return Task(tuple(objects.items()), frozenset(facts), ("graspedBy", "X", "lgripper"))


EXPECTED = [
    "MoveBase(robot_gp_X, robot_gp_A, robot_mp_gp_A)",
    "PickUp(A, lgripper, robot_gp_A, larm_gp_A, larm_mp_gp_A, loc_A)",
    "MoveBase(robot_gp_A, robot_pdp_clear_A, robot_mp_pdp_clear_A)",
    "PutDownForClearance(A, X, lgripper, robot_pdp_clear_A, larm_pdp_clear_A, larm_mp_pdp_clear_A, clear_A)",
    "MoveBase(robot_pdp_clear_A, robot_gp_X, robot_mp_gp_X)",
    "PickUp(X, lgripper, robot_gp_X, larm_gp_X, larm_mp_gp_X, loc_X)",
]


def test_domain_holds_the_papers_actions_and_predicates():
    parsed = domain()
    assert [a.name for a in parsed.actions] == [a.lower() for a in ACTION_NAMES]
    assert [f.name for f in parsed.fluents] == [p.lower() for p in PREDICATES]
    assert not parsed.all_objects


@pytest.mark.parametrize("planner", ["pyperplan", "fast-downward"])
def test_both_planners_solve_a_small_task_with_a_plan_valid_for_the_lifted_domain(planner):
    task = one_obstacle_task()
    plan = solve(task, planner)
    if planner == "pyperplan":
        assert [str(a) for a in plan] == EXPECTED
    assert [str(a) for a in plan if a.name != "MoveBase"] == [a for a in EXPECTED if not a.startswith("MoveBase")]
    problem = lifted(task)
    instances = [ActionInstance(problem.action(a.name.lower()), [problem.object(x) for x in a.args]) for a in plan]
    with PlanValidator(problem_kind=problem.kind) as validator:
        assert validator.validate(problem, SequentialPlan(instances)).status.name == "VALID"


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # unified-planning's reader, pyparsing's names
def test_the_written_pddl_parses_back_and_an_unsolvable_task_gives_none():
    problem = lifted(one_obstacle_task())
    writer = PDDLWriter(problem)
    again = PDDLReader().parse_problem_string(writer.get_domain(), writer.get_problem())
    assert len(again.actions) == 4 and len(again.all_objects) == len(problem.all_objects)
    stuck = one_obstacle_task()
    stuck = Task(stuck.objects, stuck.facts - {("isClearanceLocation", "clear_A", "A", "X")}, stuck.goal)
    assert solve(stuck, "pyperplan") is None and solve(stuck, "fast-downward") is None
    grounded, steps = strips(problem)
    assert len(grounded.actions) == len(steps) < 40 and all(not a.parameters for a in grounded.actions)
    with pytest.raises(ValueError, match="unknown planner"):
        solve(stuck, "lama")


def check(result: Retrieval) -> None:
    """The run solved the scene and its executed plan replays with the target in the gripper."""
    assert result.status == "solved", result.reason
    check_ = replay(result.scene, result.steps)
    assert check_.ok, check_.reason
    assert check_.final.held == result.scene.target_index


def test_a_motion_failure_adds_obstructs_facts_and_the_replan_removes_that_obstacle_first():
    result = retrieve(SHELF, "clearance")
    check(result)
    first = result.rounds[0]
    assert [str(a) for a in first.plan] == ["MoveBase(robot_init_loc, robot_gp_X, robot_mp_gp_X)",
                                            "PickUp(X, lgripper, robot_gp_X, larm_gp_X, larm_mp_gp_X, loc_X)"]
    assert first.executed == 1 and set(first.error.facts) == {
        ("obstructs", "A", "larm_mp_gp_X", "X"), ("obstructs", "B", "larm_mp_gp_X", "X"),
        ("obstacle", "A"), ("obstacle", "B"),
        ("isClearanceLocation", "clear_A", "A", "X"), ("isClearanceLocation", "clear_B", "B", "X")}
    for before, after in zip(result.rounds, result.rounds[1:], strict=False):
        picks = [a.args[0] for a in after.plan if a.name == "PickUp"]
        for _, obstacle, _, obj in (f for f in before.error.facts if f[0] == "obstructs"):
            assert picks.index(obstacle) < picks.index(obj)
    assert {a.name for a in result.rounds[-1].plan} == {"MoveBase", "PickUp", "PutDownForClearance"}
    objects = {name for name, kind in result.rounds[-1].task.objects if kind == "obj"}
    assert objects == {"X", "A", "B"}


def test_a_single_obstacle_is_cleared_with_the_planned_actions():
    one = replace(SHELF, objects=tuple(o for o in SHELF.objects if o.name != "B"))
    result = retrieve(one, "clearance")
    check(result)
    assert [a.name for a in result.rounds[1].plan] == ["MoveBase", "PickUp", "MoveBase", "PutDownForClearance",
                                                      "MoveBase", "PickUp"]
    assert [a.args[0] for a in result.rounds[1].plan if a.name == "PickUp"] == ["A", "X"]
    assert result.clearances == 1 and result.bound["clear_A"] not in [(3, 3), (4, 3)]


def test_clearance_avoids_the_negative_goal_region_where_the_baseline_moves_an_object_twice():
    ngr = motion_tables(SHELF, SHELF.start).ngr[SHELF.target_index]
    for seed in range(6):
        ours = retrieve(SHELF, "clearance", seed=seed)
        check(ours)
        assert not any(ngr[s.reach.cell] for s in ours.steps if s.kind == "place")
        assert ours.duplicated == 0 and max(ours.moves.values()) == 1
    baseline = retrieve(SHELF, "srivastava", seed=4)
    check(baseline)
    assert baseline.duplicated >= 1 and max(baseline.moves.values()) == 2
    assert any(ngr[s.reach.cell] for s in baseline.steps if s.kind == "place")
    assert {a.name for r in baseline.rounds for a in r.plan} == {"MoveBase", "PickUp", "PutDownGeneral"}


@pytest.mark.parametrize("planner, backend", [("pyperplan", "reference"), ("fast-downward", "reference"),
                                              ("pyperplan", "jax")])
def test_every_plan_on_a_generated_scene_replays_for_both_methods(planner, backend):
    scene = object_scene(20, seed=2)
    for method in ("clearance", "srivastava"):
        result = retrieve(scene, method, planner, backend, seed=2)
        check(result)
        assert result.clearances >= 1
        if planner == "pyperplan":
            reference = retrieve(scene, method, planner, "reference", seed=2)
            assert result.steps == reference.steps and result.bound == reference.bound


def test_runs_are_deterministic_and_reject_unknown_methods():
    a, b = retrieve(SHELF, "srivastava", seed=5), retrieve(SHELF, "srivastava", seed=5)
    assert a.steps == b.steps and [r.plan for r in a.rounds] == [r.plan for r in b.rounds]
    with pytest.raises(ValueError, match="unknown method"):
        retrieve(SHELF, "greedy")
    assert str(TaskAction("PickUp", ("A", "lgripper"))) == "PickUp(A, lgripper)"


def test_table1_reports_both_methods_beside_the_paper_with_intervals():
    table = table1(sizes=(15, 20), scenes_per_size=2, seed=0)
    assert list(table.index) == ["Object-15", "Object-20"]
    row = table.loc["Object-15"]
    assert row["clearances srivastava paper"] == PAPER["srivastava"]["clearances"][0] == 3.4
    assert row["duplicated clearance paper"] == 0 and row["clearance solved"] == "2/2"
    for method in ("srivastava", "clearance"):
        for metric in ("clearances", "duplicated"):
            lo, mean, hi = (row[f"{metric} {method} {k}"] for k in ("lo", "mean", "hi"))
            assert lo <= mean <= hi and not np.isnan(mean)
    assert row["duplicated clearance mean"] == 0
    text = table1_markdown(table)
    assert "| Object-20 |" in text and "duplicated Lee & Kim (reproduced)" in text and "clearances Srivastava (paper)" in text and "3.4" in text
