"""The backend switch: every planner asks its one-movable questions through a :class:`Backend`.

``reference`` answers with NumPy/SciPy (the ground truth); ``jax`` with the batched kernels;
``numba`` (optional extra) with compiled one-core kernels, the CPU yardstick. All take whole batches of queries and return NumPy, so planners never cross a device boundary
per search node, and any result can be recomputed on the reference.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Protocol

import numpy as np

from . import reference
from .queries import Costs, CPath, PushQuery
from .world import Cell

#: Every backend, fastest on a CPU first: the pushing world's, in the order ``auto`` tries them there
#: (:func:`ppp_jax.budget.preference`).
BACKENDS = ("numba", "jax", "reference")
#: The methods of the :class:`Backend` protocol that answer a batch of queries (first argument), the
#: ones a proxy (timing, counting) wraps.
QUERY_METHODS = (
    "is_pushable",
    "cost_maps",
    "iter_cost_maps",
    "forward_maps",
    "reachable_contacts",
    "neighbourhoods",
    "push_c_paths",
)


class Backend(Protocol):
    name: str

    def is_pushable(self, queries: Sequence[PushQuery]) -> np.ndarray:
        """``(B,)`` bool: IsPushable of each query (robot start and end ignored)."""
        ...

    def cost_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[np.ndarray]:
        """Backward cost maps, each ``(H, W, H, W)`` int32 (see :mod:`ppp_jax.reference`); treat
        them as read-only (a backend may hand out arrays it shares or caches)."""
        ...

    def iter_cost_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> Iterator[np.ndarray]:
        """The maps of :meth:`cost_maps`, one at a time, in order: a long batch need not hold them
        all (a dense map is 4 MiB at 32x32, 21 MiB at 48x48)."""
        ...

    def forward_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[np.ndarray]:
        """Forward cost maps from each query's start, each ``(H, W, H, W)`` int32."""
        ...

    def reachable_contacts(self, queries: Sequence[PushQuery]) -> list[tuple[Cell, ...]]:
        """Per query, the goal contact cells the robot can end in after the push (PPP's contacts),
        in the order of :func:`~ppp_jax.queries.contact_cells`; only ``robot_goal`` when it is set."""
        ...

    def neighbourhoods(
        self, queries: Sequence[PushQuery], eps: float, costs: Costs = Costs()
    ) -> list[dict[Cell, int]]:
        """Per query, the anchors within ``eps`` of the start reachable by pushing, with costs."""
        ...

    def push_c_paths(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[CPath | None]:
        """Per query, an optimal pushing C-path from ``(robot_start, start)`` to the goal, or None."""
        ...


class BackendBase:
    """What every backend shares: the map lists are their streams collected, and a C-path query
    must name the robot's start. A backend defines ``iter_cost_maps`` and ``_c_paths``."""

    name: str

    def iter_cost_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> Iterator[np.ndarray]:
        raise NotImplementedError

    def cost_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[np.ndarray]:
        return list(self.iter_cost_maps(queries, costs))

    def push_c_paths(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[CPath | None]:
        for q in queries:
            if q.robot_start is None:
                raise ValueError("push_c_path needs the robot's start cell")
        return self._c_paths(queries, costs)

    def _c_paths(self, queries: Sequence[PushQuery], costs: Costs) -> list[CPath | None]:
        raise NotImplementedError


class ReferenceBackend(BackendBase):
    """NumPy/SciPy, one query at a time."""

    name = "reference"

    def is_pushable(self, queries: Sequence[PushQuery]) -> np.ndarray:
        return np.array([reference.is_pushable(q) for q in queries], dtype=bool)

    def iter_cost_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> Iterator[np.ndarray]:
        return (reference.cost_map(q, costs) for q in queries)

    def forward_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[np.ndarray]:
        return [reference.forward_map(q, costs) for q in queries]

    def reachable_contacts(self, queries: Sequence[PushQuery]) -> list[tuple[Cell, ...]]:
        return [reference.reachable_contacts(q) for q in queries]

    def neighbourhoods(
        self, queries: Sequence[PushQuery], eps: float, costs: Costs = Costs()
    ) -> list[dict[Cell, int]]:
        return [reference.neighbourhood(q, eps, costs) for q in queries]

    def _c_paths(self, queries: Sequence[PushQuery], costs: Costs) -> list[CPath | None]:
        return [reference.push_c_path(q, costs) for q in queries]


class MemoBackend:
    """A backend that remembers IsPushable answers, so a job can ask for many problems' precedence
    graphs in ONE batch (:meth:`prefetch`) and the planners then read them one problem at a time.
    Every other question goes straight to the wrapped backend."""

    def __init__(self, inner: Backend) -> None:
        self.inner = inner
        self.name = inner.name
        self.answers: dict[tuple, bool] = {}

    @staticmethod
    def key(query: PushQuery) -> tuple:
        grid = np.packbits(query.obstacles).tobytes()
        return (query.obstacles.shape, grid, query.shape, query.start, query.goal)

    def prefetch(self, queries: Sequence[PushQuery]) -> list[tuple]:
        """Answer ``queries`` in one batch (those not known yet); returns their keys."""
        keys = [self.key(q) for q in queries]
        todo: dict[tuple, PushQuery] = {}
        for k, q in zip(keys, queries, strict=True):
            if k not in self.answers:
                todo.setdefault(k, q)
        if todo:
            for k, ok in zip(todo, self.inner.is_pushable(list(todo.values())), strict=True):
                self.answers[k] = bool(ok)
        return keys

    def is_pushable(self, queries: Sequence[PushQuery]) -> np.ndarray:
        return np.array([self.answers[k] for k in self.prefetch(queries)], dtype=bool)

    def __getattr__(self, name: str):
        return getattr(self.inner, name)


#: One instance per backend name and process: a sweep's jobs share its compiled kernels.
_SHARED: dict[str, Backend] = {}


def get_backend(name: str) -> Backend:
    """The process's backend called ``name`` (one of :data:`BACKENDS`); ImportError when its
    optional extra is missing. (The numba backend says on stderr when its first calls compile:
    :func:`ppp_jax.numba_kernels.backend.announced`.)"""
    if name not in _SHARED:
        _SHARED[name] = _new_backend(name)
    return _SHARED[name]


def _new_backend(name: str) -> Backend:
    if name == "reference":
        return ReferenceBackend()
    if name == "jax":
        from .kernels import JaxBackend

        return JaxBackend()
    if name == "numba":
        from .numba_kernels import NumbaBackend

        return NumbaBackend()
    raise ValueError(f"unknown backend {name!r}: expected one of {', '.join(BACKENDS)}")
