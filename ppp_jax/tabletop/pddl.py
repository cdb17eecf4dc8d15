"""The task level: the paper's PDDL domain, tasks over symbolic pose references, and the planners.

:data:`DOMAIN_PDDL` holds Lee & Kim's four actions (Fig. 4): ``MoveBase``, ``PickUp``,
``PutDownGeneral`` and ``PutDownForClearance``, over their predicates. Poses, trajectories and
locations are *references*, objects of the task that the motion level instantiates later. A
:class:`Task` lists a round's objects, facts and goal; :func:`solve` reads it as a unified-planning
problem and hands it to a PDDL planner, by name:

- ``fast-downward`` gets the lifted problem (negative and universal preconditions, universal
  effects) and grounds it itself;
- ``pyperplan`` (the default) reads STRIPS only, so :func:`ground` grounds the task first: static
  preconditions (``isGrasp``, ``isMotion``, ``isPlacementLocation``) are joined over the task's
  facts, quantifiers are expanded over the task's objects, literals of atoms that can never hold
  are dropped, and the remaining negative literals become complement atoms (:func:`strips` writes
  the same as a unified-planning problem). pyperplan's search runs on that propositional task
  directly: weighted A* with h^FF restricted to the operators of the state's relaxed plan (the
  "helpful actions"; the MoveBase actions between every pair of bases make wide plateaus that the
  unrestricted search evaluates one by one), then, only if that finds nothing, the complete
  weighted A* with h^add (pyperplan's default through unified-planning), so None is a proof.

Both return the same :class:`TaskAction` sequence, or None when the task has no plan.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cache

import unified_planning.model as up_model
from unified_planning.engines import PlanGenerationResultStatus
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import (
    BoolType,
    Fluent,
    InstantaneousAction,
    Object,
    OneshotPlanner,
    get_environment,
)

from ..vocab import DEFAULT_TASK_PLANNER, TASK_PLANNERS

PLANNERS = TASK_PLANNERS
GRIPPER = "lgripper"
ACTION_NAMES = ("MoveBase", "PickUp", "PutDownGeneral", "PutDownForClearance")
PREDICATES = (
    "empty",
    "robotAt",
    "objectAt",
    "graspedBy",
    "isGrasp",
    "isMotion",
    "obstacle",
    "obstructs",
    "isPlacementLocation",
    "isClearanceLocation",
)

DOMAIN_PDDL = """\
; Lee & Kim, Task and motion planning for grasping an obstructed object (Fig. 4), on a grid.
(define (domain tabletop-grasping)
  (:requirements :strips :typing :negative-preconditions :universal-preconditions :conditional-effects)
  (:types obj gripper pose traj loc - object
          basepose armpose - pose
          basetraj armtraj - traj)
  (:predicates
    (empty ?g - gripper)
    (robotAt ?p - basepose)
    (objectAt ?o - obj ?l - loc)
    (graspedBy ?o - obj ?g - gripper)
    (isGrasp ?a - armpose ?o - obj ?l - loc)
    (isMotion ?t - traj ?p1 - basepose ?p2 - pose)
    (obstacle ?o - obj)
    (obstructs ?o - obj ?t - armtraj ?tar - obj)
    (isPlacementLocation ?l - loc ?o - obj)
    (isClearanceLocation ?l - loc ?o - obj ?tar - obj))
  (:action MoveBase
    :parameters (?p1 ?p2 - basepose ?t - basetraj)
    :precondition (and (robotAt ?p1) (isMotion ?t ?p1 ?p2))
    :effect (and (not (robotAt ?p1)) (robotAt ?p2)))
  (:action PickUp
    :parameters (?o - obj ?g - gripper ?p1 - basepose ?p2 - armpose ?t - armtraj ?l - loc)
    :precondition (and (empty ?g) (robotAt ?p1) (objectAt ?o ?l) (isGrasp ?p2 ?o ?l) (isMotion ?t ?p1 ?p2)
                       (forall (?x - obj) (not (obstructs ?x ?t ?o))))
    :effect (and (graspedBy ?o ?g) (not (empty ?g)) (not (objectAt ?o ?l))
                 (forall (?x - obj ?u - armtraj) (not (obstructs ?o ?u ?x)))))
  (:action PutDownGeneral
    :parameters (?o - obj ?g - gripper ?p1 - basepose ?p2 - armpose ?t - armtraj ?l - loc)
    :precondition (and (graspedBy ?o ?g) (robotAt ?p1) (not (obstacle ?o)) (isPlacementLocation ?l ?o)
                       (isGrasp ?p2 ?o ?l) (isMotion ?t ?p1 ?p2)
                       (forall (?x - obj) (not (obstructs ?x ?t ?o))))
    :effect (and (not (graspedBy ?o ?g)) (empty ?g) (objectAt ?o ?l)))
  (:action PutDownForClearance
    :parameters (?o ?tar - obj ?g - gripper ?p1 - basepose ?p2 - armpose ?t - armtraj ?l - loc)
    :precondition (and (graspedBy ?o ?g) (robotAt ?p1) (obstacle ?o) (isClearanceLocation ?l ?o ?tar)
                       (isGrasp ?p2 ?o ?l) (isMotion ?t ?p1 ?p2)
                       (forall (?x - obj) (not (obstructs ?x ?t ?o))))
    :effect (and (not (graspedBy ?o ?g)) (empty ?g) (objectAt ?o ?l) (not (obstacle ?o))
                 (not (isClearanceLocation ?l ?o ?tar)))))
"""

#: A ground atom: the predicate (as in :data:`PREDICATES`) and its argument names.
Fact = tuple[str, ...]
_Atom = tuple[str, tuple[str, ...]]
#: A ground literal: the atom and whether it is positive.
_Literal = tuple[_Atom, bool]


@dataclass(frozen=True)
class TaskAction:
    """One step of a task plan: an action of :data:`ACTION_NAMES` and its argument names."""

    name: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.name}({', '.join(self.args)})"


@dataclass(frozen=True)
class Task:
    """A task-planning problem: typed objects ``(name, type)``, the true facts and one goal fact."""

    objects: tuple[tuple[str, str], ...]
    facts: frozenset[Fact]
    goal: Fact


@cache
def domain() -> up_model.Problem:
    """:data:`DOMAIN_PDDL` parsed by unified-planning (a problem without objects)."""
    get_environment().credits_stream = None
    with warnings.catch_warnings():  # unified-planning's reader calls pyparsing's deprecated names
        warnings.simplefilter("ignore", DeprecationWarning)
        return PDDLReader().parse_problem_string(DOMAIN_PDDL)


def lifted(task: Task) -> up_model.Problem:
    """``task`` as a unified-planning problem over the parsed domain."""
    problem = domain().clone()
    types = {t.name: t for t in problem.user_types}
    problem.add_objects([Object(name, types[kind]) for name, kind in task.objects])
    for fact in sorted(task.facts):
        problem.set_initial_value(_fluent_exp(problem, fact), True)
    problem.add_goal(_fluent_exp(problem, task.goal))
    return problem


def solve(task: Task, planner: str = DEFAULT_TASK_PLANNER) -> list[TaskAction] | None:
    """A plan for ``task`` from the named planner, or None when the planner proves there is none."""
    if planner not in PLANNERS:
        raise ValueError(f"unknown planner {planner!r}: expected one of {', '.join(PLANNERS)}")
    problem = lifted(task)
    if planner == "fast-downward":
        result = _run(problem, "fast-downward")
        if result is None:
            return None
        return [
            TaskAction(_display(a.action.name), tuple(str(p) for p in a.actual_parameters))
            for a in result.actions
        ]
    return _pyperplan(*ground(problem))


def _run(problem: up_model.Problem, name: str):
    with OneshotPlanner(name=name) as planner:
        result = planner.solve(problem)
    solved = (PlanGenerationResultStatus.SOLVED_SATISFICING, PlanGenerationResultStatus.SOLVED_OPTIMALLY)
    if result.status in solved:
        return result.plan
    if result.status in (
        PlanGenerationResultStatus.UNSOLVABLE_PROVEN,
        PlanGenerationResultStatus.UNSOLVABLE_INCOMPLETELY,
    ):
        return None
    raise RuntimeError(f"{name} failed on the task: {result.status.name}")


def _display(name: str) -> str:
    return {a.lower(): a for a in ACTION_NAMES}[name.lower()]


def _fluent_exp(problem: up_model.Problem, fact: Fact):
    return problem.fluent(fact[0].lower())(*(problem.object(a) for a in fact[1:]))


# ----------------------------------------------------------------------------------- STRIPS


@dataclass(frozen=True)
class _Ground:
    """One ground action: its task action, positive and negative preconditions, adds and deletes."""

    step: TaskAction
    pre: tuple[_Atom, ...]
    negative: tuple[_Atom, ...]
    add: tuple[_Atom, ...]
    delete: tuple[_Atom, ...]


def ground(problem: up_model.Problem) -> tuple[frozenset[_Atom], list[_Ground], _Atom]:
    """The lifted ``problem`` ground: its initial atoms, its ground actions and its goal atom."""
    grounder = _Grounder(problem)
    candidates = [g for action in problem.actions for g in grounder.groundings(action)]
    possible = grounder.init | {a for g in candidates for a in g.add}  # atoms that can ever hold
    grounds = [
        _Ground(
            g.step,
            g.pre,
            tuple(a for a in g.negative if a in possible),
            g.add,
            tuple(a for a in g.delete if a in possible and a not in g.add),
        )
        for g in candidates
    ]
    return frozenset(grounder.init), grounds, _atom(problem.goals[0])


def _pyperplan(init: frozenset[_Atom], grounds: list[_Ground], goal: _Atom) -> list[TaskAction] | None:
    """pyperplan's search on the ground task (see the module docstring): helpful actions first, then complete."""
    from pyperplan.heuristics.relaxation import hAddHeuristic, hFFHeuristic
    from pyperplan.search.a_star import weighted_astar_search
    from pyperplan.task import Operator
    from pyperplan.task import Task as StripsTask

    negated = {a for g in grounds for a in g.negative}
    ops = [
        Operator(
            str(k),
            [repr(a) for a in g.pre] + [f"not {a!r}" for a in g.negative],
            [repr(a) for a in g.add] + [f"not {a!r}" for a in g.delete if a in negated],
            [repr(a) for a in g.delete] + [f"not {a!r}" for a in g.add if a in negated],
        )
        for k, g in enumerate(grounds)
    ]
    facts = {f for op in ops for f in (*op.preconditions, *op.add_effects, *op.del_effects)} | {repr(goal)}
    start = frozenset({repr(a) for a in init} | {f"not {a!r}" for a in negated if a not in init}) & facts
    task = StripsTask("tabletop", facts, start, frozenset({repr(goal)}), ops)
    found = weighted_astar_search(task, hFFHeuristic(task), use_relaxed_plan=True)
    if found is None:
        found = weighted_astar_search(task, hAddHeuristic(task))
    return None if found is None else [grounds[int(op.name)].step for op in found]


def strips(problem: up_model.Problem) -> tuple[up_model.Problem, dict[str, TaskAction]]:
    """A propositional STRIPS problem equivalent to the lifted ``problem``, and the step of each action."""
    init, grounds, goal = ground(problem)
    atoms = sorted({a for g in grounds for a in (*g.pre, *g.add, *g.delete)} | {goal})
    negated = sorted({a for g in grounds for a in g.negative})
    env = problem.environment
    out = up_model.Problem(f"{problem.name}_strips", env)
    fluents = {a: Fluent(f"p{i}", BoolType(), environment=env) for i, a in enumerate(atoms)}
    complements = {a: Fluent(f"n{i}", BoolType(), environment=env) for i, a in enumerate(negated)}
    for atom, fluent in fluents.items():
        out.add_fluent(fluent, default_initial_value=atom in init)
    for atom, fluent in complements.items():
        out.add_fluent(fluent, default_initial_value=atom not in init)
    steps = {}
    for i, g in enumerate(grounds):
        action = InstantaneousAction(f"a{i}", _env=env)
        for atom in g.pre:
            action.add_precondition(fluents[atom]())
        for atom in g.negative:
            action.add_precondition(complements[atom]())
        for atoms_, value in ((g.delete, False), (g.add, True)):
            for atom in atoms_:
                action.add_effect(fluents[atom](), value)
                if atom in complements:
                    action.add_effect(complements[atom](), not value)
        out.add_action(action)
        steps[action.name] = g.step
    out.add_goal(fluents[goal]())
    return out, steps


def _atom(node) -> _Atom:
    return (node.fluent().name, tuple(arg.object().name for arg in node.args))


class _Grounder:
    """Grounds the actions of one lifted problem: joins over its static facts, expands quantifiers."""

    def __init__(self, problem: up_model.Problem) -> None:
        self.statics = {f.name for f in problem.get_static_fluents()}
        self.init = {_atom(f) for f, v in problem.explicit_initial_values.items() if v.is_true()}
        self.table: dict[str, list[tuple[str, ...]]] = {}
        for name, args in sorted(self.init):
            self.table.setdefault(name, []).append(args)
        self.names = {t: tuple(o.name for o in problem.objects(t)) for t in problem.user_types}
        self.members = {t: frozenset(names) for t, names in self.names.items()}

    def groundings(self, action) -> Iterator[_Ground]:
        """Every ground instance of ``action`` whose static preconditions hold."""
        conjuncts = _conjuncts(action.preconditions)
        joins = [c for c in conjuncts if c.is_fluent_exp() and c.fluent().name in self.statics]
        for binding in self._join(action.parameters, joins, 0, {}):
            pre = [lit for c in conjuncts for lit in self._literals(c, binding)]
            if any((atom in self.init) != positive for atom, positive in pre if atom[0] in self.statics):
                continue
            dynamic = [(atom, positive) for atom, positive in pre if atom[0] not in self.statics]
            effects = [lit for e in action.effects for lit in self._effect(e, binding)]
            yield _Ground(
                TaskAction(_display(action.name), tuple(binding[p] for p in action.parameters)),
                tuple(a for a, pos in dynamic if pos),
                tuple(a for a, pos in dynamic if not pos),
                tuple(a for a, pos in effects if pos),
                tuple(a for a, pos in effects if not pos),
            )

    def _join(self, parameters: Sequence, atoms: list, i: int, binding: dict) -> Iterator[dict]:
        """Bindings (parameter -> object name) satisfying the static ``atoms[i:]``, by backtracking;
        parameters no static atom mentions range over their type."""
        if i == len(atoms):
            rest = [p for p in parameters if p not in binding]
            for names in itertools.product(*(self.names[p.type] for p in rest)):
                yield {**binding, **dict(zip(rest, names, strict=True))}
            return
        params = [arg.parameter() if arg.is_parameter_exp() else None for arg in atoms[i].args]
        for args in self.table.get(atoms[i].fluent().name, ()):
            new = dict(binding)
            if all(self._bind(new, p, value) for p, value in zip(params, args, strict=True)):
                yield from self._join(parameters, atoms, i + 1, new)

    def _bind(self, binding: dict, parameter, value: str) -> bool:
        if parameter is None:
            return True
        if parameter in binding:
            return binding[parameter] == value
        if value not in self.members[parameter.type]:
            return False
        binding[parameter] = value
        return True

    def _literals(self, node, binding: dict) -> list[_Literal]:
        """Ground literals of a precondition conjunct: an atom, a negated atom or a ``forall`` of those."""
        if node.is_forall():
            variables = node.variables()
            return [
                lit
                for names in itertools.product(*(self.names[v.type] for v in variables))
                for c in _conjuncts([node.arg(0)])
                for lit in self._literals(c, {**binding, **dict(zip(variables, names, strict=True))})
            ]
        if node.is_not():
            return [(atom, not positive) for atom, positive in self._literals(node.arg(0), binding)]
        if node.is_fluent_exp():
            return [(_ground_atom(node, binding), True)]
        raise ValueError(f"unsupported precondition {node}")

    def _effect(self, effect, binding: dict) -> list[_Literal]:
        if not effect.condition.is_true():
            raise ValueError(f"unsupported conditional effect {effect}")
        variables = effect.forall
        return [
            (
                _ground_atom(effect.fluent, {**binding, **dict(zip(variables, names, strict=True))}),
                effect.value.is_true(),
            )
            for names in itertools.product(*(self.names[v.type] for v in variables))
        ]


def _conjuncts(conditions) -> list:
    out = []
    for c in conditions:
        out += _conjuncts(c.args) if c.is_and() else [c]
    return out


def _ground_atom(node, binding: dict) -> _Atom:
    args = []
    for arg in node.args:
        if arg.is_parameter_exp():
            args.append(binding[arg.parameter()])
        elif arg.is_variable_exp():
            args.append(binding[arg.variable()])
        else:
            args.append(arg.object().name)
    return (node.fluent().name, tuple(args))
