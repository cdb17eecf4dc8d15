"""The ``jax`` backend: the Backend protocol answered by the batched kernels."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from .. import reference
from ..backend_base import BackendBase
from ..port_tables import contacts_of_ports, supports_ports
from ..queries import Costs, CPath, PushQuery
from ..world import Cell
from .batch import search_ports
from .config import ensure_configured


class JaxBackend(BackendBase):
    """Answers whole batches with jitted, vmapped kernels; returns NumPy."""

    name = "jax"

    def __init__(self) -> None:
        ensure_configured()  # library users who never called kernels.configure get the defaults
        self._compiled: dict = {}

    def _split(self, queries: Sequence[PushQuery]) -> tuple[list[int], list[int]]:
        """Indices the port kernels handle, and the rest (footprints that are not simple disks)."""
        ok = [supports_ports(q.shape) for q in queries]
        return [i for i, f in enumerate(ok) if f], [i for i, f in enumerate(ok) if not f]

    def is_pushable(self, queries: Sequence[PushQuery]) -> np.ndarray:
        out = np.zeros(len(queries), dtype=bool)
        fast, slow = self._split(queries)
        if fast:
            out[fast] = [
                bool(row[0]) for row in search_ports([queries[i] for i in fast], True, self._compiled)
            ]
        for i in slow:  # documented fallback: footprints with holes or corner-only joints
            out[i] = reference.is_pushable(queries[i])
        return out

    def reachable_contacts(self, queries: Sequence[PushQuery]) -> list[tuple[Cell, ...]]:
        out: list[tuple[Cell, ...]] = [()] * len(queries)
        fast, slow = self._split(queries)
        if fast:
            res = search_ports([queries[i] for i in fast], False, self._compiled)
            for i, row in zip(fast, res, strict=True):
                out[i] = contacts_of_ports(queries[i], row[2:], bool(row[1]))
        for i in slow:
            out[i] = reference.reachable_contacts(queries[i])
        return out

    def iter_cost_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> Iterator[np.ndarray]:
        from .costmap import iter_cost_maps

        return iter_cost_maps(queries, costs, backward=True, cached=self._compiled)

    def forward_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[np.ndarray]:
        from .costmap import cost_maps

        return cost_maps(queries, costs, backward=False, cached=self._compiled)

    # the next two read each map as it streams in: a batch never holds more than the maps in flight
    def neighbourhoods(
        self, queries: Sequence[PushQuery], eps: float, costs: Costs = Costs()
    ) -> list[dict[Cell, int]]:
        from .costmap import iter_cost_maps

        maps = iter_cost_maps(queries, costs, backward=False, cached=self._compiled, eps=eps)
        return [reference.neighbourhood_from_forward(q, m, eps) for q, m in zip(queries, maps, strict=True)]

    def _c_paths(self, queries: Sequence[PushQuery], costs: Costs) -> list[CPath | None]:
        from .costmap import c_paths

        return c_paths(queries, costs, self._compiled)
