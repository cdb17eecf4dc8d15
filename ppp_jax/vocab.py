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

#: ``flat`` (flat planner only), ``linear`` (cycle-free MPG and LPLAN solved), ``eps-linear``
#: (solved after perturbing), ``sequential`` (solvable, but by no linear plan), ``unsolved``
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

#: The stages of ``--planner auto``, in the order it tries them (``elplan-k``: a hook, not built yet).
AutoStage = Literal["elplan", "elplan-k", "sequential"]
AUTO_STAGES: tuple[AutoStage, ...] = get_args(AutoStage)
