"""The judge of every tabletop plan: replays executed steps one by one, checking every precondition.

A move walks the base along its path: it starts where the base is and every next cell is a
four-neighbour floor cell. A pick needs an empty gripper, the base at the reach's base, a reach of
at most the scene's length along table cells, the object at its end and nothing on its swept
cells. A place needs the object in the gripper and the same reach to an empty table cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .tamp import Step
from .world import FLOOR, Scene, State, inside, reach_errors


@dataclass(frozen=True)
class TabletopReplay:
    """Outcome of a replay: ``states[k]`` after ``k`` valid steps; ``error_index`` the first invalid
    step (``len(steps)`` when all were valid but the target is not in the gripper), else None."""

    states: tuple[State, ...]
    error_index: int | None
    reason: str | None

    @property
    def ok(self) -> bool:
        return self.error_index is None

    @property
    def final(self) -> State:
        return self.states[-1]


class InvalidStep(Exception):
    """A step the world does not allow; ``str()`` says why."""


def apply_step(scene: Scene, state: State, step: Step) -> State:
    """The state after ``step``, or raise :class:`InvalidStep` with the reason."""
    if step.kind == "move":
        return _move(scene, state, step.path)
    if step.kind not in ("pick", "place") or step.reach is None or step.obj not in scene.names:
        raise InvalidStep(
            f"a {step.kind!r} step of object {step.obj!r} is not a move, pick or place of an object"
        )
    index = scene.index(step.obj)
    placing = step.kind == "place"
    if placing and state.held != index:
        raise InvalidStep(f"the gripper does not hold {step.obj!r}")
    if not placing and state.held is not None:
        raise InvalidStep(f"the gripper already holds {scene.names[state.held]!r}")
    errors = reach_errors(scene, state, step.reach, placing)
    if errors:
        raise InvalidStep(errors[0])
    if placing:
        return state.placed(step.reach.cell)
    if state.cells[index] != step.reach.cell:
        raise InvalidStep(f"object {step.obj!r} is not at {list(step.reach.cell)}")
    return state.picked(index)


def replay(scene: Scene, steps: Sequence[Step], require_goal: bool = True) -> TabletopReplay:
    """Replay ``steps`` from the scene's start; with ``require_goal`` the target must end in the gripper."""
    states = [scene.start]
    for k, step in enumerate(steps):
        try:
            states.append(apply_step(scene, states[-1], step))
        except InvalidStep as err:
            return TabletopReplay(tuple(states), k, str(err))
    if require_goal and states[-1].held != scene.target_index:
        return TabletopReplay(tuple(states), len(steps), f"the target {scene.target!r} is not in the gripper")
    return TabletopReplay(tuple(states), None, None)


def _move(scene: Scene, state: State, path: Sequence) -> State:
    if not path or tuple(path[0]) != state.base:
        raise InvalidStep(f"the path does not start at the base {list(state.base)}")
    for a, b in zip(path, path[1:], strict=False):
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
            raise InvalidStep(f"the path jumps from {list(a)} to {list(b)}")
        if not inside(scene.shape, b) or scene.kinds[tuple(b)] != FLOOR:
            raise InvalidStep(f"the path leaves the floor at {list(b)}")
    return state.moved(tuple(path[-1]))
