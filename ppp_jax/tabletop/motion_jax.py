"""JAX motion tables of the tabletop world: every base pose, reach and candidate location in one call.

The same arrays as :func:`ppp_jax.tabletop.motion.reference_tables` (see
:class:`~ppp_jax.tabletop.motion.MotionTables` for their meaning), computed on a padded grid with
whole-array shifts: the base's floor distances by a ``lax.while_loop`` of four-neighbour dilations,
reaches, swept objects, placements and negative goal regions by shifts over static offsets. Grids are
padded with wall cells up to a multiple of :data:`GRID_QUANTUM` and the object axis up to one of
:data:`OBJECT_SIZES`, so a sweep over scenes compiles once per padded size (and reach). Padding is
exact: a wall cell is neither floor nor table, just like the outside of the grid.

The tabletop world's own kernel, beside the world it reads (under ``kernels/`` it lifted ``kernels/``
above ``tabletop/``); it is jitted through :func:`ppp_jax.kernels.batch.jit_kernel`, the one place
that jits, and counted in its one trace counter.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from ..kernels.batch import KernelTraces, jit_kernel
from ..vocab import INF
from .world import FLOOR, TABLE, VECTORS, WALL, Cell

GRID_QUANTUM = 8
OBJECT_SIZES = (8, 16, 32, 64, 128, 256)
#: How often the kernel was traced, per ``(padded H, padded W, reach, padded N)`` (its share of the
#: one counter :data:`ppp_jax.kernels.batch.TRACES`).
TRACES = KernelTraces("motion_tables")


def padded_size(h: int, w: int, n: int) -> tuple[int, int, int]:
    """The padded ``(H, W, N)`` a scene of ``h x w`` cells and ``n`` objects is computed at."""
    size = next((s for s in OBJECT_SIZES if s >= n), None)
    if size is None:
        raise ValueError(f"{n} objects: the kernel handles at most {OBJECT_SIZES[-1]}")
    return (-(-h // GRID_QUANTUM) * GRID_QUANTUM, -(-w // GRID_QUANTUM) * GRID_QUANTUM, size)


def motion_tables(
    kinds: np.ndarray, occupant: np.ndarray, base: Cell, reach: int, n: int
) -> dict[str, np.ndarray]:
    """The motion tables of a map (``(H, W)`` FLOOR/TABLE/WALL), its occupants (-1 none) and base."""
    h, w = kinds.shape
    hp, wp, n_pad = padded_size(h, w, n)
    kinds_p = np.full((hp, wp), WALL, dtype=np.int8)
    kinds_p[:h, :w] = kinds
    occupant_p = np.full((hp, wp), -1, dtype=np.int32)
    occupant_p[:h, :w] = occupant
    out = _tables(kinds_p, occupant_p, np.asarray(base, dtype=np.int32), reach=reach, n=n_pad)
    distance, valid, obstructs, placeable, ngr = (np.asarray(a) for a in out)
    return {
        "distance": distance[:h, :w],
        "valid": valid[:, :, :h, :w],
        "obstructs": obstructs[:, :, :h, :w, :n],
        "placeable": placeable[:h, :w],
        "ngr": ngr[:n, :h, :w],
    }


def _shift(x: Array, dr: int, dc: int) -> Array:
    """``out[r, c] = x[r + dr, c + dc]`` over the first two axes, zero outside (static offsets)."""
    h, w = x.shape[:2]
    pr, pc = abs(dr), abs(dc)
    padded = jnp.pad(x, [(pr, pr), (pc, pc)] + [(0, 0)] * (x.ndim - 2))
    return padded[pr + dr : pr + dr + h, pc + dc : pc + dc + w]


def _dilate(mask: Array) -> Array:
    return _shift(mask, 1, 0) | _shift(mask, -1, 0) | _shift(mask, 0, 1) | _shift(mask, 0, -1)


def _distances(floor: Array, base: Array) -> Array:
    """``(H, W)`` int32 breadth-first distances on the ``(H, W)`` bool ``floor`` from the ``(2,)``
    ``base``: one dilation of the frontier per step, ``INF`` where the base cannot go."""
    h, w = floor.shape
    seed = (jnp.arange(h)[:, None] == base[0]) & (jnp.arange(w)[None, :] == base[1]) & floor
    start = (seed, jnp.where(seed, 0, INF).astype(jnp.int32), jnp.int32(0))

    def grow(carry):
        frontier, distance, step = carry
        new = _dilate(frontier) & floor & (distance == INF)
        return new, jnp.where(new, step + 1, distance), step + 1

    _, distance, _ = jax.lax.while_loop(lambda carry: carry[0].any(), grow, start)
    return distance


def _tables_body(kinds: Array, occupant: Array, base: Array, reach: int, n: int):
    """Motion tables of ``(H, W)`` int8 kinds, ``(H, W)`` int32 occupants and the ``(2,)`` base:
    distance ``(H, W)``, valid ``(4, R, H, W)``, obstructs ``(4, R, H, W, N)``, placeable ``(H, W)``,
    ngr ``(N, H, W)``. Traced once per padded shape, ``reach`` and ``n`` (counted in :data:`TRACES`)."""
    h, w = kinds.shape
    table = kinds == TABLE
    distance = _distances(kinds == FLOOR, base)
    onehot = occupant[..., None] == jnp.arange(n)
    valid, obstructs = [], []
    for dr, dc in VECTORS:
        on_table = distance < INF
        swept = jnp.zeros((h, w, n), dtype=bool)
        valid_d, obstructs_d = [], []
        for k in range(1, reach + 1):
            on_table = on_table & _shift(table, k * dr, k * dc)
            valid_d.append(on_table)
            obstructs_d.append(swept & on_table[..., None])
            swept = swept | _shift(onehot, k * dr, k * dc)
        valid.append(jnp.stack(valid_d))
        obstructs.append(jnp.stack(obstructs_d))
    valid_a = jnp.stack(valid)
    obstructs_a = jnp.stack(obstructs)
    free = valid_a & ~obstructs_a.any(axis=-1)
    placeable = jnp.zeros((h, w), dtype=bool)
    ngr = jnp.zeros((h, w, n), dtype=bool)
    for d, (dr, dc) in enumerate(VECTORS):
        ends = [onehot & _shift(valid_a[d, k - 1], -k * dr, -k * dc)[..., None] for k in range(1, reach + 1)]
        for k in range(1, reach + 1):
            placeable = placeable | _shift(free[d, k - 1], -k * dr, -k * dc)
        for m in range(1, reach):
            longer = jnp.stack(ends[m:]).any(axis=0)  # an object's reach of length > m sweeps cell m back
            ngr = ngr | _shift(longer, m * dr, m * dc)
    placeable = placeable & table & (occupant < 0)
    return distance, valid_a, obstructs_a, placeable, jnp.moveaxis(ngr, -1, 0)


_tables = jit_kernel(
    "motion_tables",
    _tables_body,
    static_argnames=("reach", "n"),
    sizes=lambda kinds, occupant, base, reach, n: (*kinds.shape, reach, n),
)
