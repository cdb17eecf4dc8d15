"""Shared benchmark fixtures: rooms-and-corridors mazes and one-movable queries on them."""

from __future__ import annotations

import resource
import statistics
import time
from collections.abc import Callable

import numpy as np

from ppp_jax.generate import rooms_and_corridors
from ppp_jax.queries import PushQuery
from ppp_jax.reference import valid_anchors
from ppp_jax.world import Shape, paint

SHAPES = {"1x1": Shape(((0, 0),)), "2x2": Shape(((0, 0), (0, 1), (1, 0), (1, 1)))}


def maze(size: int, seed: int = 0) -> np.ndarray:
    rooms = (3, 3) if size <= 32 else (4, 4)
    return rooms_and_corridors(np.random.default_rng(seed), size, size, rooms=rooms, corridor_width=2)


def pair_queries(walls: np.ndarray, shape: Shape, n: int, seed: int = 0) -> list[PushQuery]:
    """``n`` queries like a precedence graph's: push ``shape`` between random anchors with one other
    2x2 movable frozen at a random place (half the time on the straight line between them)."""
    rng = np.random.default_rng(seed)
    anchors = np.argwhere(valid_anchors(walls, shape))
    block = SHAPES["2x2"]
    out = []
    while len(out) < n:
        s, g = (tuple(int(v) for v in anchors[i]) for i in rng.choice(len(anchors), 2, replace=False))
        fr = anchors[rng.integers(len(anchors))]
        frozen = paint(walls, block, (int(fr[0]), int(fr[1])))
        if not (valid_anchors(frozen, shape)[s] and valid_anchors(frozen, shape)[g]):
            continue
        free = np.argwhere(~frozen)
        robot = tuple(int(v) for v in free[rng.integers(len(free))])
        out.append(PushQuery(frozen, shape, s, g, robot_start=robot))
    return out


def timed(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Median wall time of ``repeats`` calls, and all the times."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
