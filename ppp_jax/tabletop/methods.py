"""Where an obstacle goes down and which grasp is tried: Lee & Kim's method and Srivastava et al.'s.

A method is a name, whether it reasons about obstacles (``obstacle(o)`` and
``isClearanceLocation`` facts, ``PutDownForClearance``), a placement rule and a grasp rule. Both
placement rules choose among the same candidates: empty table cells that a free reach from a
reachable base ends at. The grasp rules (:data:`GRASP_RULES`) bind an object's grasp reference:
``fewest`` looks at every grasp and takes the one the fewest objects obstruct that are not already
known obstacles (Algorithm 1 in :mod:`ppp_jax.tabletop.tamp`); ``sampled`` takes one seeded random
valid grasp, blind to what lies on it, as Srivastava et al.'s pose generators sample pose
instantiations and learn obstructions only from the motion planner's failure.

- ``clearance`` (Lee & Kim): never inside the target's negative goal region; among the rest, the
  cell that the fewest still-needed reaches sweep (the target's and the known obstacles'), then
  the fewest reaches of any other object, then the nearest base, then row-major.
- ``srivastava`` (ICRA 2014 baseline, as Lee & Kim run it): the general put-down, at a seeded
  pseudo-random candidate on any table, which may lie in the way of the target again or of an
  object still to be grasped (the run counts those put-downs as new obstacles); grasps chosen as
  ours are (``fewest``). Lee & Kim state one difference, PutDownGeneral against
  PutDownForClearance, and their Fig. 13 shows the two methods' plans with the same grasp
  references and the same put-down slot (``TABLE6 LOC36``): only the put-down action differs.
- ``srivastava_sampled`` (a reading of Srivastava et al.'s own system, not of Lee & Kim's text):
  the same put-downs, and grasps from a blind pose generator (``sampled``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from .motion import MotionTables
from .world import Cell, Reach

#: How a method binds a grasp reference (see the module docstring).
GraspRule = Literal["fewest", "sampled"]
GRASP_RULES: tuple[GraspRule, ...] = get_args(GraspRule)


@dataclass(frozen=True)
class Placement:
    """A put-down candidate: the cell and the free reach (nearest base first) that ends there."""

    cell: Cell
    reach: Reach


@dataclass(frozen=True)
class Needs:
    """What a placement should keep clear: the target, the objects still to grasp, all objects on tables."""

    target: int
    needed: tuple[int, ...]
    others: tuple[int, ...]


Rule = Callable[[Sequence[Placement], MotionTables, Needs, np.random.Generator], Placement]


@dataclass(frozen=True)
class Method:
    name: str
    clearance: bool
    rule: Rule
    grasp: GraspRule = "fewest"


def clearance_rule(
    candidates: Sequence[Placement], tables: MotionTables, needs: Needs, rng: np.random.Generator
) -> Placement:
    """The paper's clearance location (see the module docstring); raises LookupError when none."""
    outside = [p for p in candidates if not tables.ngr[needs.target][p.cell]]
    if not outside:
        raise LookupError("every placement lies in the target's negative goal region")
    needed = tables.ngr[list(needs.needed)].sum(axis=0) if needs.needed else np.zeros(tables.shape, int)
    others = tables.ngr[list(needs.others)].sum(axis=0) if needs.others else np.zeros(tables.shape, int)
    return min(
        outside,
        key=lambda p: (int(needed[p.cell]), int(others[p.cell]), int(tables.distance[p.reach.base]), p.cell),
    )


def srivastava_rule(
    candidates: Sequence[Placement], tables: MotionTables, needs: Needs, rng: np.random.Generator
) -> Placement:
    """A pseudo-random valid placement (candidates in row-major order, ``rng`` seeded by the run)."""
    if not candidates:
        raise LookupError("no empty table cell can be reached")
    return candidates[int(rng.integers(len(candidates)))]


METHODS: dict[str, Method] = {
    "clearance": Method("clearance", True, clearance_rule),
    "srivastava": Method("srivastava", False, srivastava_rule, "fewest"),
    "srivastava_sampled": Method("srivastava_sampled", False, srivastava_rule, "sampled"),
}
