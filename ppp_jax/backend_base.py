"""What every backend of the pushing world is: the :class:`Backend` protocol and :class:`BackendBase`.

Its own module, below :mod:`ppp_jax.backends` (the switch that builds them), so that a backend's
package (``kernels/``, ``numba_kernels/``) imports what it implements without importing the switch
that imports it.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Protocol

import numpy as np

from .queries import Costs, CPath, PushQuery
from .world import Cell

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
