"""The planners on hand-made problems like the paper's: classes, statuses, counters, and every plan replayed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ppp_jax.backends import get_backend
from ppp_jax.cli import main
from ppp_jax.errors import InputError
from ppp_jax.io import load_problem
from ppp_jax.planners import plan_problem
from ppp_jax.planners.exact import state_estimate
from ppp_jax.planners.geometry import reachable_movables
from ppp_jax.planners.precedence import build
from ppp_jax.simulate import replay
from ppp_jax.world import Movable, Problem, Shape, problem_errors

from .problems import TEXTS, problem

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper"


@pytest.fixture(params=["reference", "jax"])
def backend(request):
    if request.param == "jax":
        pytest.importorskip("ppp_jax.kernels")
    return get_backend(request.param)


def check(result, p, status: str, cls: str):
    """Assert the status and class, and that a solved plan replays to the goal from the problem's start."""
    assert (result.status, result.problem_class) == (status, cls), result.reason
    if status == "solved":
        run = replay(p, result.moves)
        assert run.ok, run.reason
        assert sum(s.end - s.begin for s in result.segments) == len(result.moves)
    else:
        assert result.moves == "" and result.reason
    return result


# (problem, planner, status, class)
CASES = [
    ("flat", "flat", "solved", "flat"),
    ("flat", "elplan", "solved", "linear"),
    ("dead_end", "flat", "unsolvable", "unsolved"),
    ("dead_end", "lplan", "solved", "linear"),
    ("dead_end", "elplan", "solved", "linear"),
    ("narrow_passage", "flat", "unsolvable", "unsolved"),
    ("narrow_passage", "lplan", "solved", "linear"),
    ("narrow_passage", "elplan", "solved", "linear"),
    ("one_aside", "lplan", "unsolvable", "unsolved"),
    ("one_aside", "elplan", "solved", "eps-linear"),
    ("two_aside", "lplan", "unsolvable", "unsolved"),
    ("two_aside", "elplan", "solved", "eps-linear"),
    ("corner_trap", "flat", "unsolvable", "unsolved"),
    ("corner_trap", "lplan", "unsolvable", "unsolved"),
    ("corner_trap", "elplan", "unsolvable", "unsolved"),
    ("shapes", "flat", "unsolvable", "unsolved"),
    ("shapes", "elplan", "solved", "linear"),
    ("eight", "flat", "unsolvable", "unsolved"),
    ("eight", "elplan", "solved", "linear"),
    ("parked", "flat", "solved", "flat"),
    ("parked", "elplan", "solved", "linear"),
]


@pytest.mark.parametrize(("name", "planner", "status", "cls"), CASES)
def test_problem_classes_and_plans(backend, name, planner, status, cls):
    p = problem(name)
    check(plan_problem(p, planner, backend), p, status, cls)


def test_precedence_graphs_name_the_forced_orders(backend):
    def edges(name):
        prec, calls = build(problem(name), problem(name).start, backend)
        n = len(problem(name).movables)
        assert calls == n + 2 * n * (n - 1)
        return set(prec.ipg.edges), set(prec.gpg.edges), prec.stuck

    assert edges("flat") == (set(), set(), ())
    assert edges("dead_end") == (set(), {("B", "A")}, ())  # B must be deep before A closes the mouth
    assert edges("narrow_passage") == ({("A", "B")}, set(), ())  # A sits in B's passage
    assert edges("one_aside") == ({("A", "B")}, {("B", "A")}, ())  # the 2-cycle
    ipg, gpg, stuck = edges("corner_trap")
    assert stuck == ("A",) and {("A", "B"), ("B", "A")} <= ipg | gpg


def test_linear_runs_without_backtracking_make_n_plan_calls(backend):
    for name in ("dead_end", "narrow_passage", "shapes", "eight"):
        p = problem(name)
        c = plan_problem(p, "lplan", backend).counters
        assert c["plan_calls"] == len(p.movables) and c["backtracks"] == 0, name
        assert c["push_c_path_calls"] >= c["plan_calls"]
        assert plan_problem(p, "elplan", backend).facts == {"graph_acyclic": True}


def test_eps_linear_counters_and_perturb_segments(backend):
    for name, k in (("one_aside", 1), ("two_aside", 2)):
        p = problem(name)
        result = check(plan_problem(p, "elplan", backend), p, "solved", "eps-linear")
        c = result.counters
        assert c["perturbed_movables"] == k and c["perturbation_pushes"] >= k
        perturbs = [s for s in result.segments if s.kind == "perturb"]
        assert len(perturbs) == k and all(s.movable in ("A", "C") for s in perturbs)
        assert result.segments[0].kind == "perturb" and result.segments[0].begin == 0
        assert set(result.timings) == {"precedence_s", "perturb_s", "search_s", "paths_s", "kernel_s"}
        assert 0 < result.timings["kernel_s"] <= sum(result.timings.values()) - result.timings["kernel_s"]
        assert result.facts == {"graph_acyclic": False}


def test_unsolvable_corner_trap_names_the_stuck_movable(backend):
    result = plan_problem(problem("corner_trap"), "elplan", backend)
    assert "'A' cannot be pushed to its goal even alone" in result.reason


def test_shapes_end_with_the_robot_at_its_goal(backend):
    p = problem("shapes")
    result = check(plan_problem(p, "elplan", backend), p, "solved", "linear")
    assert replay(p, result.moves).final.robot == p.robot_goal
    assert [s.movable for s in result.segments] == ["A", "X"]  # X's goal covers A's start


def test_a_movable_at_its_goal_stays_put(backend):
    p = problem("parked")
    for planner in ("flat", "lplan"):
        result = plan_problem(p, planner, backend)
        assert [s.movable for s in result.segments] == ["B"], planner
        assert replay(p, result.moves).ok


def test_null_graph_lplan_solves_a_linear_problem_with_more_search(backend):
    p = problem("eight")
    guided = plan_problem(p, "lplan", backend).counters
    result = check(plan_problem(p, "lplan", backend, null_graph=True), p, "solved", "linear")
    assert result.counters["is_pushable_calls"] == 0
    assert result.counters["plan_calls"] >= guided["plan_calls"]


def test_a_tight_limit_reports_limit(backend):
    p = problem("eight")
    result = plan_problem(p, "lplan", backend, null_graph=True, limit=3)
    assert result.status == "limit" and result.counters["plan_calls"] == 3


def test_a_tiny_eps_leaves_no_room_to_perturb(backend):
    result = plan_problem(problem("one_aside"), "elplan", backend, eps=0.5)
    assert (
        result.status == "unsolvable" and "no admissible perturbation of 'A' within eps=0.5" in result.reason
    )


def test_exact_agrees_with_lplan_on_a_small_linear_problem(backend):
    p = problem("tiny_linear")
    exact = check(plan_problem(p, "exact", backend), p, "solved", "linear")
    lplan = check(plan_problem(p, "lplan", backend), p, "solved", "linear")
    assert len(exact.moves) <= len(lplan.moves)  # unit costs: the exact plan is optimal


def test_exact_solves_a_small_non_linear_problem_that_lplan_cannot(backend):
    p = problem("tiny_nonlinear")
    exact = check(plan_problem(p, "exact", backend), p, "solved", "sequential")
    check(plan_problem(p, "lplan", backend), p, "unsolvable", "unsolved")
    elplan = check(plan_problem(p, "elplan", backend), p, "solved", "eps-linear")
    assert len(exact.moves) <= len(elplan.moves)
    assert [s.movable for s in exact.segments] == ["A", "B", "A"]


def test_exact_proves_the_corner_trap_unsolvable():
    p = problem("corner_trap")
    assert state_estimate(p) < 2_000_000
    result = plan_problem(p, "exact")
    assert result.status == "unsolvable" and "no SP^1 plan" in result.reason


def test_exact_refuses_a_too_big_instance():
    with pytest.raises(InputError, match="above its budget of 2,000,000"):
        plan_problem(problem("eight"), "exact")
    with pytest.raises(InputError, match="above its budget of 100"):
        plan_problem(problem("tiny_linear"), "exact", state_budget=100)


def test_reachable_movables_floods_the_robot_free_space():
    p = problem("narrow_passage")  # A plugs the passage: B is in the robot's room, A reachable from it
    assert reachable_movables(p, p.start) == [0, 1]
    sealed = p.with_start(p.start._replace(robot=(3, 10)))  # robot in the right room: only A's side
    assert reachable_movables(sealed, sealed.start) == [1]


def tiny_random(seed: int) -> Problem:
    """Two boxes off the walls (and half the time a robot goal) in a 7x8 room with a few random walls."""
    rng = np.random.default_rng(seed)
    walls = rng.random((7, 8)) < 0.06
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    inner = [(int(r), int(c)) for r, c in np.argwhere(~walls) if 1 < r < 5 and 1 < c < 6]
    starts, goals = rng.permutation(len(inner)), rng.permutation(len(inner))
    movables = tuple(
        Movable(n, Shape(((0, 0),)), inner[starts[i]], inner[goals[i]]) for i, n in enumerate("AB")
    )
    robot_goal = inner[goals[2]] if rng.random() < 0.5 else None
    return Problem(f"tiny{seed}", walls, inner[starts[2]], robot_goal, movables)


@pytest.mark.parametrize("seed", range(8, 20))
def test_planners_never_contradict_the_exact_planner(seed):
    p = tiny_random(seed)
    if problem_errors(p):
        pytest.skip("the random goals overlap the robot's goal")
    exact = plan_problem(p, "exact")
    guided = plan_problem(p, "lplan", limit=10**6)
    unguided = plan_problem(p, "lplan", limit=10**6, null_graph=True)
    # every contact mode without the dead-end memo, and the default (components + memo), agree
    every = plan_problem(p, "lplan", limit=10**6, null_graph=True, contacts="all", dead_ends=False)
    merged = plan_problem(p, "lplan", limit=10**6, null_graph=True, contacts="components", dead_ends=False)
    others = [guided, unguided, every, merged, plan_problem(p, "elplan"), plan_problem(p, "flat")]
    for result in (exact, *others):
        assert result.status in ("solved", "unsolvable"), result.reason
        if result.status == "solved":
            assert replay(p, result.moves).ok
            assert len(exact.moves) <= len(result.moves)  # unit costs: exact is optimal
    if exact.status == "unsolvable":
        assert all(r.status == "unsolvable" for r in others)
    # the precedence graph only prunes orders that cannot work: guided and exhaustive LPLAN agree
    linear = "solved" if exact.problem_class == "linear" else "unsolvable"
    assert guided.status == unguided.status == every.status == merged.status == linear
    assert every.counters["branches"] >= merged.counters["branches"]


def test_components_solve_within_the_limit_what_all_contacts_do_not():
    backend = get_backend("reference")  # the jax backend's plans are the same (both-backends test below)
    p = problem("fan_out")
    # without precedence, the wrong orders come first; "all" recurses into every contact of them
    merged = plan_problem(
        p, "lplan", backend, limit=20, null_graph=True, contacts="components", dead_ends=False
    )
    every = plan_problem(p, "lplan", backend, limit=20, null_graph=True, contacts="all", dead_ends=False)
    check(merged, p, "solved", "linear")
    assert (every.status, every.failure, every.counters["plan_calls"]) == ("limit", "limit", 20)
    assert merged.counters["plan_calls"] < 20
    # the paper counts every contact examined; the recursions are fewer than the contacts
    assert (
        merged.counters["branches"]
        == merged.counters["plan_calls"] - 1
        < merged.counters["push_c_path_calls"]
    )
    # with no limit both find a plan; the default mode (with the dead-end memo) needs no more calls
    unlimited = plan_problem(
        p, "lplan", backend, limit=10**4, null_graph=True, contacts="all", dead_ends=False
    )
    default = plan_problem(p, "lplan", backend, null_graph=True)
    check(unlimited, p, "solved", "linear")
    check(default, p, "solved", "linear")
    assert default.counters["plan_calls"] <= merged.counters["plan_calls"] < unlimited.counters["plan_calls"]


@pytest.mark.parametrize("contacts", ["components", "all", "literal"])
def test_the_doorway_is_linear_by_a_loop_push(contacts):
    backend = get_backend("reference")  # the jax backend's plans are the same (both-backends test below)
    p = problem("doorway")
    assert plan_problem(p, "flat", backend).status == "unsolvable"
    result = check(
        plan_problem(p, "lplan", backend, contacts=contacts, dead_ends=False), p, "solved", "linear"
    )
    # A, at its goal in the doorway, is pushed into the far room and back: one segment that ends with
    # A at its goal and the robot beyond the doorway; then B
    assert [s.movable for s in result.segments] == ["A", "B"]
    run = replay(p, result.moves, require_goal=False)
    a = p.index("A")
    end_a = run.configs[result.segments[0].end]
    assert end_a.anchors[a] == p.movables[a].goal and end_a.robot[1] > p.movables[a].goal[1]
    assert any(c.anchors[a] != p.movables[a].goal for c in run.configs[: result.segments[0].end])
    exact = plan_problem(p, "exact", backend)
    assert (exact.status, exact.problem_class) == ("solved", "linear")


class Broken:
    """A backend whose every answer fails."""

    name = "broken"

    def __getattr__(self, attr):
        def fail(*args, **kwargs):
            raise RuntimeError(f"{attr} exploded")

        return fail


def test_an_unexpected_exception_becomes_status_error():
    result = plan_problem(problem("flat"), "elplan", Broken())
    assert result.status == "error" and "exploded" in result.reason


def test_bad_arguments_are_input_errors():
    with pytest.raises(InputError, match="one movable"):
        plan_problem(problem("flat"), "basic")
    with pytest.raises(InputError, match="--limit: must be an integer >= 1, got 0"):
        plan_problem(problem("flat"), "lplan", limit=0)


@pytest.mark.parametrize("name", sorted(p.stem for p in PAPER.glob("*.txt")))
def test_paper_examples_match_the_test_problems(name):
    assert load_problem(PAPER / f"{name}.txt").to_dict() == problem(name).to_dict()


def test_cli_plan_reports_class_and_exit_codes(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", str(PAPER / "one_aside.txt"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "class: eps-linear" in text and "perturbed_movables=1" in text and "perturb_s=" in text
    assert main(["validate", str(PAPER / "one_aside.txt"), str(out)]) == 0
    assert main(["plan", str(PAPER / "one_aside.txt"), "--planner", "lplan"]) == 1
    assert "cycle" in capsys.readouterr().out
    assert main(["plan", str(PAPER / "eight.txt"), "--planner", "exact"]) == 2
    assert main(["plan", str(PAPER / "eight.txt"), "--planner", "lplan", "--null-graph", "--limit", "2"]) == 1
    assert "limit" in capsys.readouterr().out
    assert main(["plan", str(PAPER / "one_aside.txt"), "--eps", "-1"]) == 2
    assert (
        main(
            [
                "plan",
                str(PAPER / "one_aside.txt"),
                "--planner",
                "lplan",
                "--contacts",
                "all",
                "--no-dead-ends",
                "--out",
                str(out),
            ]
        )
        == 1
    )
    assert "failure: cyclic graph" in capsys.readouterr().out
    assert json.loads(out.read_text())["failure"] == "cyclic graph"
    with pytest.raises(SystemExit) as err:
        main(["plan", str(PAPER / "one_aside.txt"), "--contacts", "some"])
    assert err.value.code == 2


NAMES = sorted(n for n in TEXTS if not n.startswith("tiny"))


def test_both_backends_agree_on_classes_statuses_and_counters():
    pytest.importorskip("ppp_jax.kernels")
    ref, jax = get_backend("reference"), get_backend("jax")
    for name in NAMES:
        for planner in ("flat", "elplan"):
            a, b = plan_problem(problem(name), planner, ref), plan_problem(problem(name), planner, jax)
            assert (a.status, a.problem_class, a.counters) == (b.status, b.problem_class, b.counters), (
                name,
                planner,
            )
            assert (a.moves, a.failure) == (b.moves, b.failure), (name, planner)


@pytest.mark.parametrize("backend_name", ["reference", "numba", pytest.param("jax", marks=pytest.mark.slow)])
@pytest.mark.parametrize("cells", [81, 150])
def test_a_movable_of_any_number_of_cells_is_planned_on_every_backend(backend_name, cells):
    """A 9x9 (81 cells) and a notched 10x15 movable (150 cells, past the old 64-entry shape tables)
    with a goal-free 1x1 beside them: the flat, ELPLAN and sequential planners solve it, plans replayed."""
    if backend_name != "reference":
        pytest.importorskip("numba" if backend_name == "numba" else "ppp_jax.kernels")
    h, w = (9, 9) if cells == 81 else (10, 16)
    body = tuple((r, c) for r in range(h) for c in range(w) if cells == 81 or not (r < 5 and c >= w - 2))
    assert len(body) == cells
    walls = np.zeros((h + 6, w + 8), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    p = Problem(
        f"big{cells}",
        walls,
        (1, 1),
        None,
        (Movable("A", Shape(body), (2, 2), (3, 5)), Movable("o", Shape(((0, 0),)), (h + 4, 1), None)),
    )
    assert not problem_errors(p)
    for planner in ("flat", "elplan", "sequential"):
        result = plan_problem(p, planner, backend_name)
        assert result.status == "solved", (planner, result.reason)
        assert replay(p, result.moves).ok
