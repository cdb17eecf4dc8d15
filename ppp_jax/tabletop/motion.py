"""Motion-level queries of the tabletop world, NumPy reference (the ground truth of the JAX kernels).

One call answers every motion question of a state at once, as :class:`MotionTables`: the base's
floor distances, which reaches stay on the table, which objects each reach sweeps, where an object
can be put down, and every object's **negative goal region** (the cells its grasps would sweep).
``backend="jax"`` computes the same arrays with :mod:`.motion_jax`; the two agree exactly. The helpers below read grasps, placements and base paths off the tables.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..backend_registry import BackendEntry, BackendRegistry

#: Floor distance of a cell the base cannot reach.
from ..vocab import INF
from .world import FLOOR, TABLE, VECTORS, Cell, Reach, Scene, State, inside


@dataclass(frozen=True, eq=False)
class MotionTables:
    """Every motion-level answer for one state (``R`` the scene's reach, ``N`` its objects).

    ``distance``: ``(H, W)`` int32 floor steps from the base, :data:`INF` where it cannot go.
    ``valid``: ``(4, R, H, W)`` bool, reach ``(base=(r, c), direction d, length k + 1)`` starts on a
    reachable floor cell and stays on table cells. ``obstructs``: ``(4, R, H, W, N)`` bool, object
    ``i`` lies on that valid reach's swept cells. ``placeable``: ``(H, W)`` bool, an empty table cell
    that some valid reach with nothing swept ends at. ``ngr``: ``(N, H, W)`` bool, the swept cells of
    every valid reach that ends at object ``i`` (all False for a held object).
    """

    distance: np.ndarray
    valid: np.ndarray
    obstructs: np.ndarray
    placeable: np.ndarray
    ngr: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.distance.shape  # type: ignore[return-value]

    def reaches_to(self, cell: Cell) -> list[Reach]:
        """Every valid reach that ends at ``cell``, in the order (direction, length)."""
        out = []
        for d, (dr, dc) in enumerate(VECTORS):
            for k in range(1, self.valid.shape[1] + 1):
                base = (cell[0] - k * dr, cell[1] - k * dc)
                if inside(self.shape, base) and self.valid[d, k - 1][base]:
                    out.append(Reach(base, d, k))
        return out

    def blockers(self, reach: Reach) -> tuple[int, ...]:
        """Indices of the objects on the swept cells of a valid ``reach``."""
        return tuple(
            int(i) for i in np.flatnonzero(self.obstructs[reach.direction, reach.length - 1][reach.base])
        )

    def base_path(self, goal: Cell) -> tuple[Cell, ...]:
        """The base's shortest floor path from its cell to ``goal`` (both included).

        Walks back from ``goal`` to the cell one step nearer, first in the order u, d, l, r.
        """
        if self.distance[goal] >= INF:
            raise ValueError(f"the base cannot reach {list(goal)}")
        path = [goal]
        while self.distance[path[-1]] > 0:
            r, c = path[-1]
            here = self.distance[r, c]
            path.append(
                next(
                    (r + dr, c + dc)
                    for dr, dc in VECTORS
                    if inside(self.shape, (r + dr, c + dc)) and self.distance[r + dr, c + dc] == here - 1
                )
            )
        return tuple(reversed(path))


def motion_tables(scene: Scene, state: State, backend: str = "reference") -> MotionTables:
    """The :class:`MotionTables` of ``state`` (the held object is on no cell)."""
    tables = BACKENDS.get(backend)
    return tables(scene.kinds, state.occupant(scene.shape), state.base, scene.reach, len(scene.objects))


def reference_tables(kinds: np.ndarray, occupant: np.ndarray, base: Cell, reach: int, n: int) -> MotionTables:
    """NumPy :class:`MotionTables` of a map, its occupants (-1 none) and the base cell."""
    h, w = kinds.shape
    table = kinds == TABLE
    distance = floor_distances(kinds == FLOOR, base)
    onehot = occupant[..., None] == np.arange(n)
    valid = np.zeros((4, reach, h, w), dtype=bool)
    obstructs = np.zeros((4, reach, h, w, n), dtype=bool)
    for d, (dr, dc) in enumerate(VECTORS):
        on_table = distance < INF
        swept = np.zeros((h, w, n), dtype=bool)
        for k in range(1, reach + 1):
            on_table = on_table & shifted(table, k * dr, k * dc)
            valid[d, k - 1] = on_table
            obstructs[d, k - 1] = swept & on_table[..., None]
            swept = swept | shifted(onehot, k * dr, k * dc)
    free = valid & ~obstructs.any(axis=-1)
    placeable = np.zeros((h, w), dtype=bool)
    for d, (dr, dc) in enumerate(VECTORS):
        for k in range(1, reach + 1):
            placeable |= shifted(free[d, k - 1], -k * dr, -k * dc)
    placeable &= table & (occupant < 0)
    ngr = np.zeros((n, h, w), dtype=bool)
    for i, (r, c) in zip(occupant[occupant >= 0], np.argwhere(occupant >= 0), strict=True):
        for d, (dr, dc) in enumerate(VECTORS):
            for k in range(1, reach + 1):
                b = (r - k * dr, c - k * dc)
                if inside((h, w), b) and valid[d, k - 1][b]:
                    for m in range(1, k):
                        ngr[i, r - m * dr, c - m * dc] = True
    return MotionTables(distance, valid, obstructs, placeable, ngr)


def _jax_tables() -> Callable[..., MotionTables]:
    from . import motion_jax

    return lambda *args: MotionTables(**motion_jax.motion_tables(*args))


#: The motion level's backends, fastest on a CPU first: the scenes are small (14x20), so JAX's
#: dispatch costs more than NumPy's work there (a 40-object scene: 1.6 s on the reference, 6.2 s
#: on JAX, one CPU core each). Each builds the function ``(kinds, occupant, base, reach, n) ->
#: MotionTables``; a sequence of their names (``backend=auto`` resolves among these only).
BACKENDS = BackendRegistry(
    "tabletop",
    (BackendEntry("reference", lambda: reference_tables), BackendEntry("jax", _jax_tables, module="jax")),
)


def floor_distances(floor: np.ndarray, start: Cell) -> np.ndarray:
    """``(H, W)`` int32 breadth-first step counts on ``floor`` from ``start``, :data:`INF` elsewhere."""
    h, w = floor.shape
    distance = np.full((h, w), INF, dtype=np.int32)
    if not (inside((h, w), start) and floor[start]):
        return distance
    distance[start] = 0
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in VECTORS:
            nxt = (r + dr, c + dc)
            if inside((h, w), nxt) and floor[nxt] and distance[nxt] == INF:
                distance[nxt] = distance[r, c] + 1
                queue.append(nxt)
    return distance


def shifted(x: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """``out[r, c] = x[r + dr, c + dc]`` over the first two axes, False (zero) outside the grid."""
    h, w = x.shape[:2]
    out = np.zeros_like(x)
    rows = slice(max(0, -dr), min(h, h - dr))
    cols = slice(max(0, -dc), min(w, w - dc))
    src_rows = slice(max(0, dr), min(h, h + dr))
    src_cols = slice(max(0, dc), min(w, w + dc))
    if rows.start < rows.stop and cols.start < cols.stop:
        out[rows, cols] = x[src_rows, src_cols]
    return out
