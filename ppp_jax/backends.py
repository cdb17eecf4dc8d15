"""The backend switch: every planner asks its one-movable questions through a :class:`Backend`.

``reference`` answers with NumPy/SciPy (the ground truth); ``jax`` with the batched kernels;
``numba`` (optional extra) with compiled one-core kernels, the CPU yardstick. All take whole batches of queries and return NumPy, so planners never cross a device boundary
per search node, and any result can be recomputed on the reference.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from . import reference
from .backend_base import QUERY_METHODS, Backend, BackendBase
from .backend_registry import BackendEntry, BackendRegistry
from .queries import Costs, CPath, PushQuery
from .world import Cell

__all__ = [
    "BACKENDS",
    "QUERY_METHODS",
    "Backend",
    "BackendBase",
    "MemoBackend",
    "ReferenceBackend",
    "get_backend",
]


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


def _jax() -> Backend:
    from .kernels import JaxBackend

    return JaxBackend()


def _numba() -> Backend:
    from .numba_kernels import NumbaBackend

    return NumbaBackend()


#: The pushing world's backends, fastest on a CPU first: the order ``auto`` tries them there
#: (:func:`ppp_jax.budget.preference`). A sequence of their names.
BACKENDS = BackendRegistry(
    "pushing",
    (
        BackendEntry("numba", _numba, module="numba", extra="numba"),
        BackendEntry("jax", _jax, module="jax"),
        BackendEntry("reference", ReferenceBackend),
    ),
)


def get_backend(name: str) -> Backend:
    """The process's backend called ``name`` (one of :data:`BACKENDS`; one instance per name and
    process: a sweep's jobs share its compiled kernels); ImportError when its optional extra is
    missing. (The numba backend says on stderr when its first calls compile:
    :func:`ppp_jax.numba_kernels.backend.announced`.)"""
    return BACKENDS.get(name)
