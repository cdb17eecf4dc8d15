"""From a search's decisions to one plan: batched C-paths joined into a LURD string with segments."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..backends import Backend
from ..queries import Costs, CPath, PushQuery
from .result import Segment


@dataclass(frozen=True)
class Push:
    """One leg of a plan: the C-path of ``query`` moves movable ``movable``; ``kind`` push or perturb."""

    movable: str
    query: PushQuery
    kind: str = "push"


@dataclass(frozen=True)
class Leg:
    """A realized :class:`Push`: its movable, its moves and its kind."""

    movable: str
    moves: str
    kind: str = "push"


def stays(query: PushQuery) -> bool:
    """Whether ``query`` asks for nothing: the movable is at its goal and the robot where it must end."""
    return query.start == query.goal and query.robot_goal == query.robot_start


def realize(pushes: Sequence[Push | Leg], backend: Backend, costs: Costs) -> list[Leg]:
    """The C-paths of every push from ONE batched ``push_c_paths`` call (legs that :func:`stays` are
    empty); a :class:`Leg` already realized (a chain push, whose moves the search knows) is kept.

    Raises RuntimeError if the backend finds no path where the search proved one exists.
    """
    asked = [p for p in pushes if isinstance(p, Push) and not stays(p.query)]
    paths = iter(backend.push_c_paths([p.query for p in asked], costs) if asked else [])
    return [
        p
        if isinstance(p, Leg)
        else Leg(p.movable, "" if stays(p.query) else checked(next(paths), p).moves, p.kind)
        for p in pushes
    ]


def checked(path: CPath | None, push: Push) -> CPath:
    """``path``, or RuntimeError when the backend returned none for a push the search found feasible."""
    if path is None:
        q = push.query
        raise RuntimeError(
            f"backend found no C-path for {push.movable!r} from {list(q.start)} to {list(q.goal)} "
            f"although the search found one (inconsistent backend)"
        )
    return path


def join(legs: Sequence[Leg]) -> tuple[str, list[Segment]]:
    """The concatenated moves and one :class:`Segment` per non-empty leg."""
    moves, segments = "", []
    for leg in legs:
        if leg.moves:
            segments.append(Segment(leg.movable, len(moves), len(moves) + len(leg.moves), leg.kind))
            moves += leg.moves
    return moves, segments
