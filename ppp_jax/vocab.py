"""The package's vocabulary: every closed list and shared constant, written once.

Statuses, problem classes, failure reasons, segment kinds, the cost maps' INF and the four step
directions are contracts (plan files, records, the CLI's output): every module, the tabletop
world's included, imports them from here. Each closed list is a ``Literal`` type for the checker
and a tuple of its values for run-time checks (``STATUSES`` is ``get_args(Status)``).
"""

from __future__ import annotations

from typing import Literal, get_args

Cell = tuple[int, int]

#: How a planning run ended (plan JSON ``status``, records ``status``), in every world.
Status = Literal["solved", "unsolvable", "limit", "error"]
STATUSES: tuple[Status, ...] = get_args(Status)

#: ``flat`` (flat planner only), ``linear`` (cycle-free MPG and LPLAN solved, or a plan that pushes
#: each movable in one run), ``eps-linear`` (solved after perturbing), ``sequential`` (solved by a
#: plan that pushes some movable in more than one run; from the exact planner it also means that no
#: linear plan exists, from the sequential planner only that its plan is not linear), ``unsolved``
#: (no plan; the result's ``reason`` says why).
ProblemClass = Literal["flat", "linear", "eps-linear", "sequential", "unsolved"]
CLASSES: tuple[ProblemClass, ...] = get_args(ProblemClass)

#: What a segment of a plan does: a non-preemptive push to the goal, or a perturbation push.
SegmentKind = Literal["push", "perturb"]
SEGMENT_KINDS: tuple[SegmentKind, ...] = get_args(SegmentKind)

#: Cost of an unreachable or invalid composite state in every cost map (int32-safe sum headroom).
INF = 2**30

#: The four step directions in their canonical order. This order is the tie-break of every search
#: and restoration in the package (every backend), and the LURD letters of the plan format.
DIRECTIONS: tuple[tuple[str, Cell], ...] = (("u", (-1, 0)), ("d", (1, 0)), ("l", (0, -1)), ("r", (0, 1)))
DIR_LETTERS = "udlr"
DIR_VECTORS: dict[str, Cell] = dict(DIRECTIONS)
#: The letters of a LURD plan: lowercase a transit step, uppercase a step that pushes a movable.
MOVE_LETTERS = "udlrUDLR"

#: How Plan() treats the reachable goal contacts of a pushed movable (planner option ``contacts``):
#: ``components`` recurses once per connected component of the robot's free space in the next
#: level's environment (its first contact in contact order stands for it); ``all`` recurses into
#: every reachable contact; ``literal`` is the paper's pseudo-code as written (``I_tmp`` is
#: refrozen inside the contact loop, so the contacts after the first recursion are asked in
#: FREEZE(I, M_c, goal)).
ContactsMode = Literal["components", "all", "literal"]
CONTACTS_MODES: tuple[ContactsMode, ...] = get_args(ContactsMode)

#: How Perturb-Configuration's Select() breaks ties among the movables of largest beta (planner
#: option ``select``; the paper: "arbitrarily selects", adding that "this selection may be replaced
#: with a more deterministic one", as LPLAN orders its candidates by distance): ``nearest``, the
#: movable nearest the robot, then problem order (the default, and paper mode's); ``random``, one
#: drawn from a generator seeded by the problem and the step (an arbitrary choice, reproducible);
#: ``best``, every tied movable in turn, depth first, until a branch's LPLAN solves the problem (an
#: upper bound over the arbitrary choices, not a policy the paper could run).
SelectMode = Literal["nearest", "random", "best"]
SELECT_MODES: tuple[SelectMode, ...] = get_args(SelectMode)

#: Why LPLAN or ELPLAN found no plan (plan JSON ``failure``, records ``failure``):
#: ``stuck alone``: a movable cannot be pushed to its goal even with no other movable present;
#: ``cyclic graph``: LPLAN only, the maximal precedence graph has a cycle (not linear);
#: ``goal-goal cycle``: Perturb-Configuration stopped at D = 0 while the goal precedence graph
#: itself has a cycle (no perturbation of a start can break it);
#: ``no reachable blocker``: D = 0 with no such goal cycle (every blocker unreachable or handled);
#: ``selected movable immovable``: the selected movable cannot be pushed at all from where it stands;
#: ``no admissible perturbation within eps``: it can be pushed, but no anchor within eps is admissible;
#: ``acyclic but LPLAN failed``: the graph is (or was made) cycle-free and Plan() exhausted the search;
#: ``limit``: Plan() reached its call limit;
#: ``perturbation budget``: ELPLAN-k visited its budget of perturbation nodes.
Failure = Literal[
    "stuck alone",
    "cyclic graph",
    "goal-goal cycle",
    "no reachable blocker",
    "selected movable immovable",
    "no admissible perturbation within eps",
    "acyclic but LPLAN failed",
    "limit",
    "perturbation budget",
]
FAILURES: tuple[Failure, ...] = get_args(Failure)

#: How a robot cell may push a movable's face (a shape's ``contact``): ``cof``, the paper's rule (the
#: line of pushing must meet the centre of friction), or ``any``, Sokoban's (any face cell).
ContactRule = Literal["cof", "any"]
CONTACT_RULES: tuple[ContactRule, ...] = get_args(ContactRule)

#: What a push moves (a problem's ``pushes``): ``single``, the paper's SP^1 (one movable per push: a
#: push into another movable is not allowed), or ``chain``, PushWorld's (the pushed movable pushes
#: every movable it would run into along the push direction, recursively; a wall blocks the whole chain).
PushRule = Literal["single", "chain"]
PUSH_RULES: tuple[PushRule, ...] = get_args(PushRule)

#: The stages of ``--planner auto``, in the order it tries them .
AutoStage = Literal["elplan", "elplan-k", "sequential"]
AUTO_STAGES: tuple[AutoStage, ...] = get_args(AutoStage)

#: What a sweep does with the records already in ``out_dir``: ``check`` resumes them and refuses
#: records of another config or an unreadable file; ``redo-corrupt`` re-runs unreadable files;
#: ``redo-errors`` re-runs the error rows and replaces a file of another config that holds only errors.
Resume = Literal["check", "redo-corrupt", "redo-errors"]
RESUME_MODES: tuple[Resume, ...] = get_args(Resume)

#: The tabletop world's PDDL task planners (``ppp-jax retrieve --planner``, ``experiment.task_planner``).
TaskPlanner = Literal["pyperplan", "fast-downward"]
TASK_PLANNERS: tuple[TaskPlanner, ...] = get_args(TaskPlanner)
DEFAULT_TASK_PLANNER: TaskPlanner = "pyperplan"

#: The paper's columns (numbers of movables) in Tables II-IV, the pushing world's default sweep.
PAPER_NS: tuple[int, ...] = tuple(range(3, 11))
#: Bootstrap replicates per table cell unless told otherwise (``tables.bootstrap``, ``--bootstrap``).
BOOTSTRAP = 1000
