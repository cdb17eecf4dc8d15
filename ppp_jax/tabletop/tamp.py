"""Algorithm 1 of Lee & Kim: plan with pose references, instantiate action by action, re-plan on failure.

Each round builds a :class:`~ppp_jax.tabletop.pddl.Task` from the current state and what motion
failures taught so far, asks the task planner for a skeleton and instantiates its actions in order:

- ``MoveBase(p1, p2, t)`` binds ``p2`` when it is still a reference, by looking at the action it
  serves: ``robot_gp_<o>`` takes the base of the grasp of ``o`` that the method's grasp rule picks
  (:data:`~ppp_jax.tabletop.methods.GRASP_RULES`: ``fewest``, the grasp that the fewest objects
  obstruct which are not already known obstacles, then the fewest objects, the nearest base,
  shortest reach; or ``sampled``, a seeded random valid grasp); ``robot_pdp_<loc>`` takes the base
  of the placement the method chooses for ``loc``. ``t`` is the base's shortest floor path. A bound
  grasp stays bound across re-plans until its object is put down (Fig. 11: the revised plan keeps
  the failed grasp's references).
- ``PickUp`` succeeds when nothing lies on its grasp's swept cells; else the error adds
  ``obstructs(o', larm_mp_gp_<o>, o)`` for each object ``o'`` there and, for the clearance
  method, ``obstacle(o')`` and ``isClearanceLocation(clear_<o'>, o', target)``; the round ends and
  the planner re-plans from the state reached so far.
- ``PutDownGeneral`` / ``PutDownForClearance`` place the held object at the bound location.

Successful actions are bound, executed and appended to the plan. References are named after what
they serve (``robot_gp_A``, ``larm_gp_A``, ``clear_B``, ``robot_pdp_clear_B``, ...); an object moved
before gets a numbered set (``robot_gp_A_2``). Facts about a grasp trajectory are forgotten once
its object is picked (the paper's effect of ``PickUp``).

A run ends ``solved`` (the target in the gripper), ``unsolvable`` (the task planner proved there is
no plan, or a motion error taught nothing new) or ``limit`` (``max_rounds`` rounds), the statuses of
:data:`ppp_jax.vocab.STATUSES`. Its counters (:meth:`Retrieval.counts`, the records' columns):
clearances (put-downs), duplicated clearances (put-downs of an object put down before), distinct
objects moved, **new obstacles** (put-downs whose cell lies in the negative goal region of an object
that the run tries to grasp later, while the put-down object is still there: the put-down blocks a
grasp of the target or of another obstacle), task-planner calls, motion checks (actions whose poses
and motions were instantiated) and the time spent in each level.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..vocab import DEFAULT_TASK_PLANNER, Status
from . import pddl
from .methods import METHODS, Method, Needs, Placement
from .motion import MotionTables, motion_tables
from .pddl import GRIPPER, Fact, Task, TaskAction
from .world import Cell, Reach, Scene, State

INIT_REF = "robot_init_loc"
#: The names of :meth:`Retrieval.counts` (record columns).
TABLETOP_COUNTERS = (
    "clearances",
    "duplicated",
    "distinct_moved",
    "new_obstacles",
    "rounds",
    "steps",
    "planner_calls",
    "motion_checks",
    "planner_s",
    "motion_s",
)


@dataclass(frozen=True)
class Step:
    """One executed action: ``move`` along ``path``, or ``pick`` / ``place`` of ``obj`` by ``reach``."""

    action: TaskAction
    kind: str
    obj: str | None = None
    path: tuple[Cell, ...] = ()
    reach: Reach | None = None


@dataclass(frozen=True)
class MotionError:
    """Why an action could not be instantiated, and the facts the state learns from it.

    An error without facts (no grasp of an object, no place to put it down) ends the run:
    re-planning from an unchanged state would meet it again.
    """

    action: TaskAction
    reason: str
    facts: tuple[Fact, ...] = ()


@dataclass(frozen=True)
class Round:
    """One round: the task, its plan, how many actions were executed, the error that ended it, planner time."""

    task: Task
    plan: tuple[TaskAction, ...]
    executed: int
    error: MotionError | None
    planner_s: float


@dataclass(frozen=True)
class Retrieval:
    """The outcome of Algorithm 1 on a scene: the executed steps, every round and the bound references."""

    scene: Scene
    method: str
    planner: str
    backend: str
    seed: int
    status: Status
    reason: str | None
    steps: tuple[Step, ...]
    rounds: tuple[Round, ...]
    bound: dict[str, object] = field(compare=False)
    planner_calls: int = 0
    motion_checks: int = 0
    new_obstacles: int = 0
    planner_s: float = field(default=0.0, compare=False)
    motion_s: float = field(default=0.0, compare=False)

    @property
    def moves(self) -> dict[str, int]:
        """How often each object was put down."""
        out: dict[str, int] = {}
        for s in self.steps:
            if s.kind == "place":
                out[s.obj] = out.get(s.obj, 0) + 1  # type: ignore[index]
        return out

    @property
    def clearances(self) -> int:
        """Objects put down out of the way (every put-down: only obstacles are ever put down)."""
        return sum(self.moves.values())

    @property
    def duplicated(self) -> int:
        """Put-downs of an object that had been put down before."""
        return sum(n - 1 for n in self.moves.values())

    @property
    def distinct(self) -> int:
        """Distinct objects put down (clearances minus duplicated clearances)."""
        return len(self.moves)

    def counts(self) -> dict[str, int | float]:
        """The run's counters under their record column names (see the module docstring)."""
        values = (
            self.clearances,
            self.duplicated,
            self.distinct,
            self.new_obstacles,
            len(self.rounds),
            len(self.steps),
            self.planner_calls,
            self.motion_checks,
            self.planner_s,
            self.motion_s,
        )
        return dict(zip(TABLETOP_COUNTERS, values, strict=True))


def retrieve(
    scene: Scene,
    method: str = "clearance",
    planner: str = DEFAULT_TASK_PLANNER,
    backend: str = "reference",
    seed: int = 0,
    max_rounds: int = 200,
) -> Retrieval:
    """Run Algorithm 1 until the target is in the gripper, the planner gives up, or ``max_rounds``."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}: expected one of {', '.join(METHODS)}")
    run = _Run(scene, METHODS[method], backend, np.random.default_rng(seed))
    status: Status = "limit"
    reason: str | None = f"no grasp after {max_rounds} rounds"
    planner_s = motion_s = 0.0
    for _ in range(max_rounds):
        task = run.task()
        t0 = time.perf_counter()
        plan = pddl.solve(task, planner)
        t1 = time.perf_counter()
        planner_s += t1 - t0
        run.planner_calls += 1
        if plan is None:
            status, reason = "unsolvable", "the task planner proved that the task has no plan"
            break
        error, executed = run.execute(plan)
        motion_s += time.perf_counter() - t1
        run.rounds.append(Round(task, tuple(plan), executed, error, t1 - t0))
        if run.state.held == scene.target_index:
            status, reason = "solved", None
            break
        if error is not None and not error.facts:  # re-planning would meet the same error
            status, reason = "unsolvable", error.reason
            break
    return Retrieval(
        scene,
        method,
        planner,
        backend,
        seed,
        status,
        reason,
        tuple(run.steps),
        tuple(run.rounds),
        dict(run.bound),
        run.planner_calls,
        run.motion_checks,
        len(run.blocking),
        planner_s,
        motion_s,
    )


class _Run:
    """The mutable state of one run of Algorithm 1 (state, knowledge, bindings, executed steps)."""

    def __init__(self, scene: Scene, method: Method, backend: str, rng: np.random.Generator) -> None:
        self.scene, self.method, self.backend, self.rng = scene, method, backend, rng
        self.state = scene.start
        self.target = scene.target
        self.robot_ref = INIT_REF
        self.obstacles: set[str] = set()
        self.obstructs: set[tuple[str, str, str]] = set()
        self.clearance: set[tuple[str, str, str]] = set()
        self.location = {o.name: f"loc_{o.name}" for o in scene.objects}
        self.placed = {o.name: 0 for o in scene.objects}
        self.bound: dict[str, object] = {INIT_REF: scene.robot}
        self.steps: list[Step] = []
        self.rounds: list[Round] = []
        self.serves: dict[str, tuple[str, str | None]] = {}
        self._tables: dict[State, MotionTables] = {}
        self.planner_calls = self.motion_checks = 0
        #: Put-downs still in place, ``(step index, object index, cell)``, and those that block a grasp tried later.
        self.put_downs: list[tuple[int, int, Cell]] = []
        self.blocking: set[int] = set()

    # ------------------------------------------------------------------ references

    def _suffix(self, obj: str) -> str:
        return "" if self.placed[obj] == 0 else f"_{self.placed[obj] + 1}"

    def grasp_refs(self, obj: str) -> tuple[str, str, str]:
        """``(base pose, arm pose, arm trajectory)`` references of the next grasp of ``obj``."""
        s = self._suffix(obj)
        return f"robot_gp_{obj}{s}", f"larm_gp_{obj}{s}", f"larm_mp_gp_{obj}{s}"

    def location_ref(self, obj: str) -> str:
        """The reference of the next location ``obj`` goes down at: its clearance location if it has one."""
        clear = next((f[0] for f in sorted(self.clearance) if f[1] == obj), None)
        return clear or f"place_{obj}{self._suffix(obj)}"

    @staticmethod
    def put_refs(loc: str) -> tuple[str, str, str]:
        return f"robot_pdp_{loc}", f"larm_pdp_{loc}", f"larm_mp_pdp_{loc}"

    @staticmethod
    def base_traj(dest: str) -> str:
        return "robot_mp_" + dest.removeprefix("robot_")

    # ------------------------------------------------------------------ task

    def task_objects(self) -> list[str]:
        involved = {self.target} | {o for fact in self.obstructs for o in (fact[0], fact[2])}
        if self.state.held is not None:
            involved.add(self.scene.objects[self.state.held].name)
        return [n for n in self.scene.names if n in involved]

    def task(self) -> Task:
        """The round's task: the target, the held object, the known obstacles and their references.

        Also records which object and action each base pose reference serves (``self.serves``).
        """
        objects: dict[str, str] = {GRIPPER: "gripper"}
        held = None if self.state.held is None else self.scene.objects[self.state.held].name
        facts: set[Fact] = {("graspedBy", held, GRIPPER) if held else ("empty", GRIPPER)}
        self.serves = {}
        names = self.task_objects()
        for obj in names:
            objects[obj] = "obj"
            if obj != held:
                base, arm, traj = self.grasp_refs(obj)
                loc = self.location[obj]
                objects.update({base: "basepose", arm: "armpose", traj: "armtraj", loc: "loc"})
                facts |= {("objectAt", obj, loc), ("isGrasp", arm, obj, loc), ("isMotion", traj, base, arm)}
                self.serves[base] = (obj, None)
            if obj != self.target:
                loc = self.location_ref(obj)
                base, arm, traj = self.put_refs(loc)
                objects.update({loc: "loc", base: "basepose", arm: "armpose", traj: "armtraj"})
                facts |= {("isGrasp", arm, obj, loc), ("isMotion", traj, base, arm)}
                if not loc.startswith("clear_"):
                    facts.add(("isPlacementLocation", loc, obj))
                self.serves[base] = (obj, loc)
        facts |= {("obstacle", o) for o in names if o in self.obstacles}
        facts |= {("isClearanceLocation", *f) for f in self.clearance if f[1] in names}
        facts |= {("obstructs", *f) for f in self.obstructs}
        facts.add(("robotAt", self.robot_ref))
        bases = sorted({self.robot_ref, *self.serves})
        for dest in bases:
            objects.update({dest: "basepose", self.base_traj(dest): "basetraj"})
            facts |= {("isMotion", self.base_traj(dest), src, dest) for src in bases if src != dest}
        return Task(tuple(objects.items()), frozenset(facts), ("graspedBy", self.target, GRIPPER))

    # ------------------------------------------------------------------ motion level

    def tables(self, state: State | None = None) -> MotionTables:
        state = self.state if state is None else state
        if state not in self._tables:
            self._tables[state] = motion_tables(self.scene, state, self.backend)
        return self._tables[state]

    def execute(self, plan: list[TaskAction]) -> tuple[MotionError | None, int]:
        """Instantiate and execute ``plan`` until an action fails: the error and how many succeeded."""
        for k, action in enumerate(plan):
            outcome = self.instantiate(action)
            if isinstance(outcome, MotionError):
                self.learn(outcome)
                return outcome, k
            self.apply(outcome)
        return None, len(plan)

    def instantiate(self, action: TaskAction) -> Step | MotionError:
        """generatePoses + MotionPlanning for one action."""
        self.motion_checks += 1
        if action.name == "MoveBase":
            return self.move(action)
        if action.name == "PickUp":
            return self.pick(action)
        return self.put(action)

    def move(self, action: TaskAction) -> Step | MotionError:
        _, dest, traj = action.args
        if dest not in self.bound:
            obj, loc = self.serves[dest]
            if loc is None:
                reach = self.best_grasp(obj) if self.method.grasp == "fewest" else self.sampled_grasp(obj)
                if reach is None:
                    return MotionError(action, f"no reachable grasp of {obj!r}")
                self.bound[self.grasp_refs(obj)[1]] = reach
            else:
                try:
                    placement = self.choose_placement(obj)
                except LookupError as err:
                    return MotionError(action, f"no location to put {obj!r} down: {err}")
                reach = placement.reach
                self.bound[loc] = placement.cell
                self.bound[self.put_refs(loc)[1]] = reach
            self.bound[dest] = reach.base
        path = self.tables().base_path(self.bound[dest])  # type: ignore[arg-type]
        self.bound[traj] = path
        return Step(action, "move", path=path)

    def best_grasp(self, obj: str) -> Reach | None:
        """The grasp of ``obj`` that the fewest objects not yet known to be in the way obstruct (those
        are moved anyway); then the fewest objects, the nearest base, the shortest reach."""
        tables = self.tables()
        cell = self.state.cells[self.scene.index(obj)]
        grasps = tables.reaches_to(cell) if cell is not None else []
        known = {self.scene.index(f[0]) for f in self.obstructs}

        def key(r: Reach) -> tuple:
            blockers = tables.blockers(r)
            return (
                len(set(blockers) - known),
                len(blockers),
                int(tables.distance[r.base]),
                r.length,
                r.direction,
                r.base,
            )

        return min(grasps, default=None, key=key)

    def sampled_grasp(self, obj: str) -> Reach | None:
        """A seeded random valid grasp of ``obj``, whatever lies on it (Srivastava et al.'s pose generator)."""
        cell = self.state.cells[self.scene.index(obj)]
        grasps = self.tables().reaches_to(cell) if cell is not None else []
        return grasps[int(self.rng.integers(len(grasps)))] if grasps else None

    def choose_placement(self, obj: str) -> Placement:
        """The method's placement for ``obj``, with ``obj`` off the table (it is, or will be, held)."""
        index = self.scene.index(obj)
        state = (
            self.state
            if self.state.held == index
            else State(
                self.state.base,
                tuple(None if i == index else c for i, c in enumerate(self.state.cells)),
                index,
            )
        )
        tables = self.tables(state)
        candidates = []
        for r, c in np.argwhere(tables.placeable):
            free = [x for x in tables.reaches_to((int(r), int(c))) if not tables.blockers(x)]
            best = min(free, key=lambda x: (int(tables.distance[x.base]), x.length, x.direction, x.base))
            candidates.append(Placement((int(r), int(c)), best))
        needed = set(self.task_objects()) - {obj, self.target}
        on_table = [i for i, c in enumerate(state.cells) if c is not None]
        needs = Needs(
            self.scene.target_index,
            tuple(i for i in on_table if self.scene.names[i] in needed),
            tuple(i for i in on_table if self.scene.names[i] not in needed | {self.target}),
        )
        return self.method.rule(candidates, tables, needs, self.rng)

    def pick(self, action: TaskAction) -> Step | MotionError:
        obj, _, base, arm, traj, _ = action.args
        if arm not in self.bound:
            return MotionError(action, f"{arm} is unbound: the robot did not move to {base}")
        reach: Reach = self.bound[arm]  # type: ignore[assignment]
        self.note_blocking(obj)
        blockers = self.tables().blockers(reach)
        if blockers:
            names = [self.scene.names[i] for i in blockers]
            facts: list[Fact] = [("obstructs", o, traj, obj) for o in names]
            if self.method.clearance:
                for o in names:
                    facts += [
                        ("obstacle", o),
                        ("isClearanceLocation", f"clear_{o}{self._suffix(o)}", o, self.target),
                    ]
            verb = "obstructs" if len(names) == 1 else "obstruct"
            return MotionError(
                action,
                f"{', '.join(names)} {verb} the grasp of {obj!r} from {list(reach.base)}",
                tuple(f for f in facts if not self.knows(f)),
            )
        self.bound[traj] = reach
        return Step(action, "pick", obj=obj, reach=reach)

    def put(self, action: TaskAction) -> Step | MotionError:
        obj, base, arm, traj, loc = action.args[0], *action.args[-4:]
        if arm not in self.bound:
            return MotionError(action, f"{arm} is unbound: the robot did not move to {base}")
        reach: Reach = self.bound[arm]  # type: ignore[assignment]
        tables = self.tables()
        if not tables.placeable[reach.cell] or tables.blockers(reach):
            return MotionError(action, f"{loc} at {list(reach.cell)} is no longer free")
        self.bound[traj] = reach
        return Step(action, "place", obj=obj, reach=reach)

    def note_blocking(self, obj: str) -> None:
        """Mark the put-downs still in place that lie in the negative goal region of ``obj`` (a new obstacle)."""
        ngr = self.tables().ngr[self.scene.index(obj)]
        self.blocking |= {k for k, i, cell in self.put_downs if self.state.cells[i] == cell and ngr[cell]}

    # ------------------------------------------------------------------ state updates

    def knows(self, fact: Fact) -> bool:
        if fact[0] == "obstructs":
            return fact[1:] in self.obstructs
        if fact[0] == "obstacle":
            return fact[1] in self.obstacles
        return fact[1:] in self.clearance

    def learn(self, error: MotionError) -> None:
        """updateStateFromError: add the error's facts to what the task level knows."""
        for fact in error.facts:
            if fact[0] == "obstructs":
                self.obstructs.add(fact[1:])  # type: ignore[arg-type]
            elif fact[0] == "obstacle":
                self.obstacles.add(fact[1])
            else:
                self.clearance.add(fact[1:])  # type: ignore[arg-type]

    def apply(self, step: Step) -> None:
        """updateStateFromAction: the step's effects on the world and on the facts."""
        self.steps.append(step)
        if step.kind == "move":
            self.state = self.state.moved(step.path[-1])
            self.robot_ref = step.action.args[1]
        elif step.kind == "pick":
            self.state = self.state.picked(self.scene.index(step.obj))  # type: ignore[arg-type]
            self.obstructs = {f for f in self.obstructs if step.obj not in (f[0], f[2])}
        else:
            loc = step.action.args[-1]
            self.put_downs.append((len(self.steps) - 1, self.state.held, step.reach.cell))  # type: ignore[arg-type, union-attr]
            self.state = self.state.placed(step.reach.cell)  # type: ignore[union-attr]
            self.location[step.obj] = loc  # type: ignore[index]
            self.placed[step.obj] += 1  # type: ignore[index]
            self.obstacles.discard(step.obj)  # type: ignore[arg-type]
            self.clearance = {f for f in self.clearance if f[0] != loc}
