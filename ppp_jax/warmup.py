"""Compile a backend's kernels before a run's first query (or load them from the on-disk caches).

JAX: each grid bucket needs four programs per shape class (:mod:`.kernels.batch`,
:mod:`.kernels.costmap`): the port graph, the port search (IsPushable and contacts), the cost map
(backward, forward and Perturb()'s eps window alike) and the C-path; the cost kernels at the first
anchor cap (half the bucket: an open map's queries need the second cap, compiled when met) and at
the run's step costs. numba: every compiled function, once per machine (``cache=True``).
:func:`warm` asks each question once on a small synthetic query of each bucket, so a sweep's first
problem finds the programs ready; programs this process already has cost nothing, programs in the
persistent cache a load. (Compiling two programs at a time in threads was no faster here: 8.4 s
against 8.2 s idle, 12.6-13.6 against 10.9-11.3 s at load 3-4.)
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple

import numpy as np

from .port_tables import grid_bucket, supports_ports
from .queries import Costs, PushQuery
from .reference import valid_anchors
from .world import Shape

#: What this process has warmed: (backend, bucket, shape, costs).
WARMED: set[tuple] = set()


class Warmed(NamedTuple):
    """The outcome of :func:`warm`: the backend, the grid buckets warmed, the JAX programs compiled
    and loaded (a :class:`~.kernels.compiles.CompileCounts`, None for other backends), seconds."""

    backend: str
    buckets: tuple[tuple[int, int], ...]
    asked: int  # (bucket, shape) pairs this call warmed (the others were warm already)
    counts: object | None
    seconds: float

    def describe(self) -> str:
        grids = ", ".join(f"{h}x{w}" for h, w in self.buckets) or "none"
        what = f"{self.counts.describe()}, " if self.counts is not None else ""
        return f"ppp-jax: {self.backend} kernels for {grids} grids ready: {what}{self.seconds:.1f} s"


def warm_query(height: int, width: int, shape: Shape) -> PushQuery:
    """A query on a ``height x width`` grid (a whole bucket) whose movable can reach at most half the
    cells (walls around it and on its right half: the first anchor cap), with robot cells."""
    grid = np.ones((height, width), bool)
    grid[1 : height - 1, 1 : max(2, width // 2)] = False
    ok = [tuple(int(v) for v in a) for a in np.argwhere(valid_anchors(grid, shape))]
    if not ok:
        raise ValueError(f"no room for the shape {shape.cells} on a {height}x{width} warm-up grid")
    start, goal = ok[0], ok[-1]
    covered = {c for a in (start, goal) for c in shape.cells_at(a)}
    free = [tuple(int(v) for v in c) for c in np.argwhere(~grid) if tuple(int(v) for v in c) not in covered]
    return PushQuery(grid, shape, start, goal, free[0], free[-1] if len(free) > 1 else None)


def warm(
    grids: Iterable[tuple[int, int]],
    shapes: Sequence[Shape],
    costs: Costs = Costs(),
    backend: str = "jax",
    report: Callable[[str], None] | None = None,
) -> Warmed:
    """Ask the ``backend`` (a name) every question once on each grid's bucket for ``shapes`` at
    ``costs``, so that each kernel is compiled (or loaded). ``report`` gets one line before the work
    starts, when there is any (the caller prints :meth:`Warmed.describe` after)."""
    from .backends import get_backend

    t0 = time.perf_counter()
    buckets = tuple(dict.fromkeys(grid_bucket(h, w) for h, w in grids))
    todo = [(b, s) for b in buckets for s in dict.fromkeys(shapes) if (backend, b, s, costs) not in WARMED]
    if todo and report is not None:  # before the backend's imports (jax: 2 s)
        grids_text = ", ".join(f"{h}x{w}" for h, w in dict.fromkeys(b for b, _ in todo))
        where = f"the cache {cache_dir()}" if backend == "jax" else "numba's cache"
        report(
            f"ppp-jax: preparing the {backend} kernels for {grids_text} grids (compiled once per machine, "
            f"then loaded from {where})..."
        )
    counts = before = None
    if backend == "jax":
        from .kernels.compiles import COUNTS, install

        install()
        counts, before = COUNTS, COUNTS.copy()
    be = get_backend(backend)
    for (h, w), shape in todo:
        q = warm_query(h, w, shape)
        if supports_ports(shape):
            be.is_pushable([q])
            be.reachable_contacts([q])
        be.push_c_paths([q], costs)
        be.cost_maps([q], costs)
        be.neighbourhoods([q], 2.0, costs)
    WARMED.update((backend, b, s, costs) for b, s in todo)
    return Warmed(
        backend,
        buckets,
        len(todo),
        counts.since(before) if counts is not None else None,
        time.perf_counter() - t0,
    )


def cache_dir() -> str:
    """The persistent compilation cache this process uses (or "off")."""
    from .kernels.config import APPLIED, REQUESTED

    folder = (APPLIED or REQUESTED or (None, None))[1]
    return folder if folder else "off"


def stderr_line(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
