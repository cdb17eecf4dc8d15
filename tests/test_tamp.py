"""The task level and Algorithm 1: the PDDL domain, both planners, re-planning from motion failures,
clearance locations against the Srivastava baseline, the runs' counters, and Table 1 from records."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from unified_planning.io import PDDLReader, PDDLWriter
from unified_planning.plans import ActionInstance, SequentialPlan
from unified_planning.shortcuts import PlanValidator

from ppp_jax import experiment, tables
from ppp_jax.tabletop.generate import object_scene
from ppp_jax.tabletop.io import load_scene, parse_scene_text
from ppp_jax.tabletop.motion import motion_tables
from ppp_jax.tabletop.pddl import ACTION_NAMES, PREDICATES, Task, TaskAction, domain, lifted, solve, strips
from ppp_jax.tabletop.simulate import replay
from ppp_jax.tabletop.tamp import Retrieval, retrieve

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "tabletop"
SHELF = load_scene(EXAMPLES / "crowded_shelf.scene.txt")  # X behind A (3, 3) and B (4, 3)


def one_obstacle_task() -> Task:
    """The task after X's grasp failed on A: A is an obstacle with a clearance location."""
    objects = {
        "lgripper": "gripper",
        "X": "obj",
        "A": "obj",
        "loc_X": "loc",
        "loc_A": "loc",
        "clear_A": "loc",
    }
    facts = {
        ("empty", "lgripper"),
        ("robotAt", "robot_gp_X"),
        ("obstacle", "A"),
        ("obstructs", "A", "larm_mp_gp_X", "X"),
        ("isClearanceLocation", "clear_A", "A", "X"),
    }
    bases = ["robot_gp_X", "robot_gp_A", "robot_pdp_clear_A"]
    for obj, loc, base, arm, traj in [
        ("X", "loc_X", "robot_gp_X", "larm_gp_X", "larm_mp_gp_X"),
        ("A", "loc_A", "robot_gp_A", "larm_gp_A", "larm_mp_gp_A"),
        ("A", "clear_A", "robot_pdp_clear_A", "larm_pdp_clear_A", "larm_mp_pdp_clear_A"),
    ]:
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
    assert [str(a) for a in plan if a.name != "MoveBase"] == [
        a for a in EXPECTED if not a.startswith("MoveBase")
    ]
    problem = lifted(task)
    instances = [
        ActionInstance(problem.action(a.name.lower()), [problem.object(x) for x in a.args]) for a in plan
    ]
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
    assert [str(a) for a in first.plan] == [
        "MoveBase(robot_init_loc, robot_gp_X, robot_mp_gp_X)",
        "PickUp(X, lgripper, robot_gp_X, larm_gp_X, larm_mp_gp_X, loc_X)",
    ]
    assert first.executed == 1 and set(first.error.facts) == {
        ("obstructs", "A", "larm_mp_gp_X", "X"),
        ("obstructs", "B", "larm_mp_gp_X", "X"),
        ("obstacle", "A"),
        ("obstacle", "B"),
        ("isClearanceLocation", "clear_A", "A", "X"),
        ("isClearanceLocation", "clear_B", "B", "X"),
    }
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
    assert [a.name for a in result.rounds[1].plan] == [
        "MoveBase",
        "PickUp",
        "MoveBase",
        "PutDownForClearance",
        "MoveBase",
        "PickUp",
    ]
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


@pytest.mark.parametrize(
    "planner, backend", [("pyperplan", "reference"), ("fast-downward", "reference"), ("pyperplan", "jax")]
)
def test_every_plan_on_a_generated_scene_replays_for_both_methods(planner, backend):
    scene = object_scene(15, seed=0)
    for method in ("clearance", "srivastava"):
        result = retrieve(scene, method, planner, backend, seed=0)
        check(result)
        assert result.clearances >= 1
        if backend == "jax":  # the kernels' tables give the very same run
            reference = retrieve(scene, method, planner, "reference", seed=0)
            assert result.steps == reference.steps and result.bound == reference.bound


def test_runs_are_deterministic_and_reject_unknown_methods():
    a, b = retrieve(SHELF, "srivastava", seed=5), retrieve(SHELF, "srivastava", seed=5)
    assert a.steps == b.steps and [r.plan for r in a.rounds] == [r.plan for r in b.rounds]
    with pytest.raises(ValueError, match="unknown method"):
        retrieve(SHELF, "greedy")
    assert str(TaskAction("PickUp", ("A", "lgripper"))) == "PickUp(A, lgripper)"


#: X has two grasps: from below (base (4, 1)), past C and B, and from the right (base (1, 4)), past A
#: only; the robot starts next to the first. With A in the gripper three cells are free to put it on,
#: two of them back in front of X (its negative goal region).
TWO_GRASPS = parse_scene_text(
    """\
; target: X
; reach: 3
[scene]
######
#XAT #
#BT  #
#C   #
#    #
#@   #
######
""",
    "two_grasps.scene.txt",
)


def test_the_planner_takes_the_grasp_with_fewer_obstructions_though_its_base_is_farther():
    tables_ = motion_tables(TWO_GRASPS, TWO_GRASPS.start)
    grasps = {g.base: len(tables_.blockers(g)) for g in tables_.reaches_to((1, 1))}
    assert grasps == {(4, 1): 2, (1, 4): 1}
    assert tables_.distance[4, 1] < tables_.distance[1, 4]
    for method in ("clearance", "srivastava"):
        result = retrieve(TWO_GRASPS, method)
        check(result)
        assert result.bound["robot_gp_X"] == (1, 4)
        assert set(result.rounds[0].error.facts) >= {("obstructs", "A", "larm_mp_gp_X", "X")}
        assert "B" not in result.moves and "C" not in result.moves


def test_the_sampled_baseline_takes_grasps_blind_to_what_lies_on_them():
    taken = set()
    for seed in range(6):
        result = retrieve(TWO_GRASPS, "srivastava_sampled", seed=seed)
        check(result)
        base = result.bound["robot_gp_X"]
        taken.add(base)
        first = set(result.rounds[0].error.facts)
        if base == (4, 1):  # the grasp past C and B: both are moved, and A, never in that way, is not
            assert first >= {("obstructs", "B", "larm_mp_gp_X", "X"), ("obstructs", "C", "larm_mp_gp_X", "X")}
            assert {"B", "C"} <= set(result.moves) and result.distinct >= 2
        else:
            assert ("obstructs", "A", "larm_mp_gp_X", "X") in first
    assert taken == {(4, 1), (1, 4)}  # either grasp, whatever its obstructions


def test_a_baseline_put_down_creates_a_new_obstacle_that_the_clearance_location_avoids():
    ngr = motion_tables(TWO_GRASPS, TWO_GRASPS.start).ngr[TWO_GRASPS.target_index]
    blocked = []
    for seed in range(4):  # the baseline takes the same grasp as ours: only the put-down differs
        ours = retrieve(TWO_GRASPS, "clearance", seed=seed)
        check(ours)
        places = [s.reach.cell for s in ours.steps if s.kind == "place"]
        assert ours.counts()["new_obstacles"] == 0 and ours.clearances == 1 and places == [(2, 2)]
        baseline = retrieve(TWO_GRASPS, "srivastava", seed=seed)
        check(baseline)
        first = next(s.reach.cell for s in baseline.steps if s.kind == "place")
        assert baseline.new_obstacles == sum(
            bool(ngr[s.reach.cell]) for s in baseline.steps if s.kind == "place"
        )
        if ngr[first]:  # A went back in front of X: X's grasp fails on it again and A moves twice
            blocked.append(seed)
            assert baseline.duplicated >= 1 and baseline.clearances >= 2 and baseline.new_obstacles >= 1
            assert any(
                ("obstructs", "A", "larm_mp_gp_X", "X") in r.error.facts
                for r in baseline.rounds[1:]
                if r.error
            )
        counts = baseline.counts()
        assert counts["distinct_moved"] == baseline.clearances - baseline.duplicated
        assert counts["planner_calls"] == len(baseline.rounds) and counts["motion_checks"] >= len(
            baseline.steps
        )
    assert blocked  # some seed's random put-down lands in X's negative goal region


def test_table1_is_built_by_the_shared_tables_code_from_the_sweeps_records(tmp_path):
    cfg = {
        "out_dir": str(tmp_path),
        "progress": False,
        "backend": {"name": "reference"},
        "planner": {"name": "elplan"},
        "experiment": {
            "name": "t1",
            "kind": "tabletop",
            "n_values": [15],
            "problems_per_n": 2,
            "chunks": 1,
            "modes": ["srivastava", "clearance"],
            "seed": 0,
            "task_planner": "pyperplan",
            "room": {"spread": 1.5},
        },
    }
    records = experiment.run(cfg)
    assert len(records) == 4 and (records["status"] == "solved").all() and records["plan_valid"].all()
    assert (records["distinct_moved"] == records["clearances"] - records["duplicated"]).all()
    assert (records["planner_calls"] >= records["rounds"]).all() and (
        records["motion_checks"] >= records["steps"]
    ).all()
    built = tables.build_tables(records, bootstrap=50)
    ours, baseline = built["table1_clearance"], built["table1_srivastava"]
    assert ours.loc[("Average duplicated clearances", "ours"), 15] == 0
    assert baseline.loc[("Average clearances", "paper"), 15] == 3.4
    assert (
        baseline.loc[("Average distinct objects moved", "paper"), 15] == 3.1
    )  # 3.4 - 0.3, implied by the paper
    assert np.isnan(baseline.loc[("Average new obstacles created", "paper"), 15])
    for label in ("Average clearances", "Average distinct objects moved", "Average new obstacles created"):
        low, mean, high = (baseline.loc[(label, q), 15] for q in ("ci_low", "ours", "ci_high"))
        assert low <= mean <= high
    expected = records[records["mode"] == "srivastava"]["distinct_moved"].mean()
    assert baseline.loc[("Average distinct objects moved", "ours"), 15] == pytest.approx(expected)
    old = records.drop(columns=["distinct_moved", "new_obstacles"])  # records from before those columns
    again = tables.build_tables(old, bootstrap=50)["table1_srivastava"]
    assert pd.isna(again.loc[("Average new obstacles created", "ours"), 15])
    assert again.loc[("Average clearances", "ours"), 15] == baseline.loc[("Average clearances", "ours"), 15]
    assert "Average new obstacles created" in tables.markdown_report(built)


@pytest.mark.slow
def test_crowded_six_table_scenes_replay_and_the_clearance_method_never_duplicates():
    for seed in range(4):
        scene = object_scene(40 if seed < 3 else 15, seed)
        for method in ("clearance", "srivastava") if seed < 3 else ("clearance", "srivastava_sampled"):
            result = retrieve(scene, method, seed=seed)
            check(result)
            counts = result.counts()
            assert counts["distinct_moved"] == result.clearances - result.duplicated
            if method == "clearance":
                assert result.duplicated == 0 and not any(
                    motion_tables(scene, scene.start).ngr[scene.target_index][s.reach.cell]
                    for s in result.steps
                    if s.kind == "place"
                )
