"""LPLAN and ELPLAN driven by a toy oracle: one-movable questions answered from hand-written rules.

The world's geometry is real (contacts, distances and the robot's free space come from the grid),
but no grid search runs: :class:`Toy` says what is pushable, which contacts are reachable and
which anchors a perturbation may use, and logs every question it is asked.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ppp_jax.io import parse_text
from ppp_jax.planners.elplan import plan_elplan
from ppp_jax.planners.lplan import PAPER_SEARCH, SearchOptions, plan_lplan
from ppp_jax.queries import Costs, CPath, PushQuery, Step, contact_cells
from ppp_jax.world import Cell, Problem

Frozen = frozenset[tuple[str, Cell]]

#: A 1x1 A, a 1x2 B and a 2x1 C (distinct shapes, so the toy knows who moves) in an open room.
TOY = """
; name: toy
[start]
################
#              #
#  A           #
#              #
#      BB      #
#              #
#          C   #
#          C @ #
#              #
################

[goal]
################
#              #
#     C      A #
#     C        #
#              #
#              #
#              #
#  BB          #
#              #
################
"""

#: A and B share a goal contact (5, 6): A is pushed left from it, B right.
SHARED = """
; name: shared
[start]
################
#              #
#  A           #
#              #
#      BB      #
#              #
#          C   #
#          C @ #
#              #
################

[goal]
################
#              #
#           C  #
#           C  #
#              #
#    A BB      #
#              #
#              #
#              #
################
"""


def toy_problem(text: str = TOY, robot: Cell | None = None) -> Problem:
    problem = parse_text(text, "toy.txt")
    if robot is not None:
        problem = problem.with_start(problem.start._replace(robot=robot))
    return problem


class Toy:
    """A Backend answering from rules: ``pushable(moving, start, frozen)``, ``dead(moving, robot, contact)``
    and ``hoods[name]`` (the neighbourhood of each movable). ``log`` records every question."""

    name = "toy"

    def __init__(
        self,
        problem: Problem,
        pushable: Callable[[str, Cell, Frozen], bool] = lambda *_: True,
        dead: Callable[[str, Cell, Cell], bool] = lambda *_: False,
        hoods: dict[str, dict[Cell, int]] | None = None,
    ) -> None:
        self.problem = problem
        self.pushable = pushable
        self.dead = dead
        self.hoods = hoods or {}
        self.log: dict[str, list] = {
            "is_pushable": [],
            "reachable_contacts": [],
            "push_c_paths": [],
            "neighbourhoods": [],
        }

    def moving(self, q: PushQuery) -> str:
        return next(m.name for m in self.problem.movables if m.shape == q.shape)

    def frozen(self, q: PushQuery) -> Frozen:
        """Which movables ``q`` freezes where, decoded from its obstacles at the places the toy knows."""
        cells = q.obstacles & ~self.problem.walls
        out = set()
        for m in self.problem.movables:
            if m.shape == q.shape:
                continue
            for a in {m.start, m.goal, *self.hoods.get(m.name, {})}:
                fp = m.shape.footprint(a)
                if cells[fp[:, 0], fp[:, 1]].all():
                    out.add((m.name, a))
        return frozenset(out)

    def is_pushable(self, queries: Sequence[PushQuery]) -> np.ndarray:
        self.log["is_pushable"].append(len(queries))
        return np.array([self.pushable(self.moving(q), q.start, self.frozen(q)) for q in queries], dtype=bool)

    def reachable_contacts(self, queries: Sequence[PushQuery]) -> list[tuple[Cell, ...]]:
        out = []
        for q in queries:
            name = self.moving(q)
            self.log["reachable_contacts"].append((name, q.robot_start, self.frozen(q), q.robot_goal))
            cells = (q.robot_goal,) if q.robot_goal is not None else self.free_contacts(q)
            out.append(tuple(c for c in cells if not self.dead(name, q.robot_start, c)))
        return out

    def push_c_paths(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[CPath | None]:
        out = []
        for q in queries:
            end = q.robot_goal if q.robot_goal is not None else self.free_contacts(q)[0]
            self.log["push_c_paths"].append(
                (self.moving(q), q.start, q.goal, q.robot_start, q.robot_goal, end)
            )
            steps = () if (q.start == q.goal and end == q.robot_start) else (Step("U", q.goal, end),)
            out.append(CPath(q.start, q.robot_start, steps, len(steps)))
        return out

    def neighbourhoods(self, queries: Sequence[PushQuery], eps: float, costs: Costs = Costs()) -> list[dict]:
        self.log["neighbourhoods"].extend((self.moving(q), q.start, q.robot_start) for q in queries)
        return [dict(self.hoods.get(self.moving(q), {})) for q in queries]

    @staticmethod
    def free_contacts(q: PushQuery) -> tuple[Cell, ...]:
        h, w = q.obstacles.shape
        return tuple(
            c
            for c in contact_cells(q.shape, q.goal)
            if 0 <= c[0] < h and 0 <= c[1] < w and not q.obstacles[c]
        )


def moved_names(toy: Toy) -> list[str]:
    return [entry[0] for entry in toy.log["reachable_contacts"]]


# ----------------------------------------------------------------------------------------- LPLAN


def test_candidates_are_tried_closest_first_with_one_contact_query_each():
    problem = toy_problem()
    toy = Toy(problem)
    result = plan_lplan(problem, toy)
    # robot (7,13): C is 2 away, B 8, A 15; after C the robot stands at C's first goal contact (4,6),
    # 1 from B and 5 from A.
    assert result.status == "solved" and result.problem_class == "linear"
    assert moved_names(toy) == ["C", "B", "A"]
    assert [s.movable for s in result.segments] == ["C", "B", "A"]
    c = result.counters
    assert (c["plan_calls"], c["backtracks"], c["push_c_path_calls"], c["contact_queries"]) == (3, 0, 3, 3)
    assert toy.log["is_pushable"] == [3 + 2 * 3 * 2]  # n alone + 2n(n-1) pairs in ONE batch
    assert c["is_pushable_calls"] == 15
    assert len(toy.log["push_c_paths"]) == 3  # all legs in one batch, after the search


def test_only_zero_in_degree_movables_are_candidates():
    problem = toy_problem()
    start_b = problem.movables[problem.index("B")].start
    # C cannot reach its goal while B sits at its start: IPG edge B -> C, so C waits although closest.
    toy = Toy(problem, pushable=lambda m, s, fr: not (m == "C" and ("B", start_b) in fr))
    result = plan_lplan(problem, toy)
    assert result.status == "solved"
    assert moved_names(toy)[0] == "B"
    assert moved_names(toy).index("B") < moved_names(toy).index("C")


def test_a_dead_end_backtracks_once_and_counts_every_contact_tried():
    problem = toy_problem()
    first = contact_cells(
        problem.movables[problem.index("C")].shape, problem.movables[problem.index("C")].goal
    )[0]
    assert first == (4, 6)
    # From C's first goal contact nothing else can be reached: Plan() at level 2 fails, level 1 tries
    # C's second contact.
    toy = Toy(problem, dead=lambda m, robot, c: robot == first and m != "C")
    result = plan_lplan(problem, toy, options=PAPER_SEARCH)  # the toy's dead end ignores components
    c = result.counters
    assert result.status == "solved"
    assert c["plan_calls"] == 4 and c["backtracks"] == c["plan_calls"] - 3 == 1
    # C's 1st contact, then all 6 + 4 contacts of B and A in the failing Plan(), C's 2nd, then one each
    assert c["push_c_path_calls"] == 1 + 10 + 1 + 1 + 1


def test_literal_contacts_ask_the_later_contacts_in_the_refrozen_environment():
    problem = toy_problem()
    first = (4, 6)  # C's first goal contact, a dead end as above
    toy = Toy(problem, dead=lambda m, robot, c: robot == first and m != "C")
    result = plan_lplan(problem, toy, options=SearchOptions("literal", False))
    asked = [(e[2], e[3]) for e in toy.log["reachable_contacts"] if e[0] == "C"]
    starts = frozenset((m.name, m.start) for m in problem.movables if m.name != "C")
    # first with A and B frozen where they stand; after the failed recursion FREEZE(I, C, goal):
    # nothing else frozen (the toy ignores that C's own goal is now an obstacle, and answers)
    assert asked == [(starts, None), (frozenset(), None)]
    assert result.status == "solved" and result.counters["branches"] == 3


def shared_dead(m: str, robot: Cell, contact: Cell) -> bool:
    return m == "C" or contact != (5, 6)


def test_repeated_questions_are_memoized_and_exhaustion_is_unsolvable():
    problem = toy_problem(SHARED)
    toy = Toy(problem, dead=shared_dead)
    result = plan_lplan(problem, toy, null_graph=True, options=PAPER_SEARCH)
    assert result.status == "unsolvable" and result.problem_class == "unsolved"
    assert result.failure == "acyclic but LPLAN failed"
    c = result.counters
    # A then B and B then A both leave the robot at (5,6) with C left: that Plan() call asks again.
    assert c["plan_calls"] == 5 and c["backtracks"] == 5
    log = toy.log["reachable_contacts"]
    assert len(log) == len(set(log)) == c["contact_queries"]
    assert c["is_pushable_calls"] == 0 and toy.log["is_pushable"] == []


def test_the_dead_end_memo_skips_a_failed_node_reached_again():
    problem = toy_problem(SHARED)
    result = plan_lplan(problem, Toy(problem, dead=shared_dead), null_graph=True)
    c = result.counters
    # B then A reaches the node {C left, robot at (5,6)} that failed after A then B: skipped.
    assert result.status == "unsolvable" and c["dead_end_skips"] == 1
    assert c["plan_calls"] == 4 and c["branches"] == 3


def test_the_call_limit_stops_the_search():
    problem = toy_problem(SHARED)
    result = plan_lplan(problem, Toy(problem, dead=shared_dead), limit=2, null_graph=True)
    assert result.status == "limit" and "limit of 2" in result.reason and result.failure == "limit"
    assert result.counters["plan_calls"] == 2


def test_a_cycle_is_not_linear_but_the_null_graph_searches_anyway():
    problem = toy_problem()
    goals = {m.name: m.goal for m in problem.movables}

    def pushable(m: str, s: Cell, fr: Frozen) -> bool:  # A and B each need the other out of the way
        return not ((m == "A" and ("B", goals["B"]) in fr) or (m == "B" and ("A", goals["A"]) in fr))

    toy = Toy(problem, pushable)
    result = plan_lplan(problem, toy)
    assert result.status == "unsolvable" and "cycle" in result.reason and result.failure == "cyclic graph"
    assert result.counters["plan_calls"] == 0 and toy.log["reachable_contacts"] == []
    result = plan_lplan(problem, Toy(problem, pushable), null_graph=True)
    assert result.status == "solved" and result.counters["is_pushable_calls"] == 0


def test_a_movable_stuck_even_alone_is_reported():
    problem = toy_problem()
    toy = Toy(problem, pushable=lambda m, s, fr: m != "B" or bool(fr))
    result = plan_lplan(problem, toy)
    assert result.status == "unsolvable" and "'B' cannot be pushed to its goal even alone" in result.reason
    assert result.failure == "stuck alone"
    elplan = plan_elplan(problem, Toy(problem, pushable=lambda m, s, fr: m != "B" or bool(fr)))
    assert (elplan.status, elplan.failure) == ("unsolvable", "stuck alone")


# ---------------------------------------------------------------------------------------- ELPLAN

C1, C2 = (6, 8), (5, 11)
A1, A2 = (1, 3), (3, 3)


def blockers(problem: Problem) -> Callable[[str, Cell, Frozen], bool]:
    """A and C each block B at their starts (IPG A -> B, C -> B) and B needs to reach its goal before
    them (GPG B -> A, B -> C): two 2-cycles through B. A pushed from A1 is blocked by C wherever C is
    frozen (IPG C -> A and GPG A -> C)."""
    m = {x.name: x for x in problem.movables}

    def pushable(name: str, start: Cell, frozen: Frozen) -> bool:
        places = dict(frozen)
        if name == "B":
            return all(places.get(o) not in (m[o].start, m[o].goal) for o in "AC")
        if name == "A" and start == A1:
            return "C" not in places
        return True

    return pushable


def hoods(problem: Problem) -> dict[str, dict[Cell, int]]:
    m = {x.name: x for x in problem.movables}
    return {"A": {m["A"].start: 0, A1: 1, A2: 2}, "C": {m["C"].start: 0, C1: 3, C2: 4}}


def test_elplan_perturbs_the_closest_blocker_then_rejects_a_two_cycle_with_a_handled_one():
    problem = toy_problem()
    toy = Toy(problem, blockers(problem), hoods=hoods(problem))
    result = plan_elplan(problem, toy)
    assert result.status == "solved" and result.problem_class == "eps-linear"
    # beta(A) = beta(C) = 1; C is closer to the robot. Then A: A1 would make a 2-cycle with the handled C.
    assert [e[0] for e in toy.log["neighbourhoods"]] == ["C", "A"]
    legs = toy.log["push_c_paths"]
    assert [(e[0], e[2]) for e in legs[:2]] == [("C", C1), ("A", A2)]
    kinds = [(s.movable, s.kind) for s in result.segments]
    assert kinds[:2] == [("C", "perturb"), ("A", "perturb")] and kinds[2] == ("B", "push")
    assert sorted(k[0] for k in kinds[2:]) == ["A", "B", "C"]
    c = result.counters
    assert c["perturbed_movables"] == 2 and c["perturbation_pushes"] == 2
    # graphs 15; C: 2 candidates x (2 others + trap) then one edge update (4); A: 6, then 4 for A1 and 4 for A2
    assert toy.log["is_pushable"] == [15, 6, 4, 6, 4, 4] and c["is_pushable_calls"] == 39
    assert c["plan_calls"] == 3 and c["backtracks"] == 0


def test_select_breaks_a_beta_tie_by_problem_order_and_elplan_does_not_backtrack():
    problem = toy_problem(robot=(3, 8))  # 6 from A and 6 from C
    toy = Toy(problem, blockers(problem), hoods=hoods(problem))
    result = plan_elplan(problem, toy)
    # A goes first and takes A1 (nothing handled yet), where C blocks it wherever C stands: C then
    # has no admissible anchor, and ELPLAN gives up rather than revisit its choice.
    assert [e[0] for e in toy.log["neighbourhoods"]] == ["A", "C"]
    assert result.status == "unsolvable" and "no admissible perturbation of 'C'" in result.reason
    assert result.counters["perturbed_movables"] == 1


def test_elplan_does_not_perturb_a_cycle_free_problem():
    problem = toy_problem()
    toy = Toy(problem, hoods=hoods(problem))
    result = plan_elplan(problem, toy)
    assert result.status == "solved" and result.problem_class == "linear"
    assert toy.log["neighbourhoods"] == [] and result.counters["perturbed_movables"] == 0


def test_elplan_fails_without_an_admissible_candidate():
    problem = toy_problem()
    pushable = blockers(problem)
    # every candidate of C is a trap point (C cannot reach its goal alone from it)
    toy = Toy(
        problem,
        lambda m, s, fr: pushable(m, s, fr) and not (m == "C" and s != problem.movables[2].start),
        hoods=hoods(problem),
    )
    result = plan_elplan(problem, toy)
    assert result.status == "unsolvable" and "no admissible perturbation of 'C'" in result.reason
    assert result.failure == "no admissible perturbation within eps"
    assert result.counters["plan_calls"] == 0


def test_every_leg_starts_where_the_previous_one_left_the_robot():
    problem = toy_problem()
    toy = Toy(problem, blockers(problem), hoods=hoods(problem))
    assert plan_elplan(problem, toy).status == "solved"
    legs = toy.log["push_c_paths"]
    assert len(legs) == 5 and legs[0][3] == problem.robot_start
    for before, after in zip(legs, legs[1:], strict=False):
        assert after[3] == before[5]


# ------------------------------------------------------------------------------ ELPLAN's failures

#: TOY with the robot walled into a one-cell pocket at (1, 1): it reaches no movable.
POCKET = """
; name: pocket
[start]
################
#@#            #
## A           #
#              #
#      BB      #
#              #
#          C   #
#          C   #
#              #
################

[goal]
################
# #            #
##    C      A #
#     C        #
#              #
#              #
#              #
#  BB          #
#              #
################
"""


def goal_cycle(problem: Problem) -> Callable[[str, Cell, Frozen], bool]:
    """A and B each need the other away from its goal (GPG A -> B and B -> A); nothing blocks a start."""
    goals = {m.name: m.goal for m in problem.movables}
    return lambda m, s, fr: (
        not ((m == "A" and ("B", goals["B"]) in fr) or (m == "B" and ("A", goals["A"]) in fr))
    )


def test_elplan_names_a_goal_goal_cycle():
    problem = toy_problem()
    result = plan_elplan(problem, Toy(problem, goal_cycle(problem), hoods=hoods(problem)))
    assert (result.status, result.failure) == ("unsolvable", "goal-goal cycle")
    assert (
        "goal precedence graph has the cycle" in result.reason and result.counters["perturbed_movables"] == 0
    )


def test_elplan_names_a_cycle_whose_blockers_it_cannot_reach():
    problem = toy_problem(POCKET)
    assert problem.walls[1, 2] and problem.walls[2, 1] and problem.robot_start == (1, 1)
    start_a = problem.movables[problem.index("A")].start
    goal_a = problem.movables[problem.index("A")].goal
    # A at its start blocks B (IPG A -> B, beta(A) = 1) and B must precede A (GPG B -> A): a cycle
    # that perturbing A would break, but the robot reaches no movable
    toy = Toy(
        problem, lambda m, s, fr: m != "B" or not ({("A", start_a), ("A", goal_a)} & fr), hoods=hoods(problem)
    )
    result = plan_elplan(problem, toy)
    assert (result.status, result.failure) == ("unsolvable", "no reachable blocker")
    assert toy.log["neighbourhoods"] == []


def test_elplan_names_a_selected_movable_that_cannot_move():
    problem = toy_problem()
    # as in the blockers' problem, but C (selected first) has no anchor but its own within eps
    toy = Toy(problem, blockers(problem), hoods={**hoods(problem), "C": {problem.movables[2].start: 0}})
    result = plan_elplan(problem, toy)
    assert (result.status, result.failure) == ("unsolvable", "selected movable immovable")
    assert "'C' cannot be pushed at all" in result.reason


def test_elplan_names_an_acyclic_graph_that_lplan_cannot_solve():
    problem = toy_problem()
    result = plan_elplan(problem, Toy(problem, dead=lambda m, robot, c: m == "B", hoods=hoods(problem)))
    assert (result.status, result.failure, result.problem_class) == (
        "unsolvable",
        "acyclic but LPLAN failed",
        "unsolved",
    )
    assert result.facts["graph_acyclic"] and result.counters["plan_calls"] > 0


def test_elplan_names_the_call_limit():
    problem = toy_problem()
    result = plan_elplan(problem, Toy(problem, dead=lambda m, robot, c: m == "B"), limit=2)
    assert (result.status, result.failure) == ("limit", "limit")
