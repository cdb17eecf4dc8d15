"""Dense cost maps of ``CS_R x CS_M``: a layered (Dial) BFS over bit-packed robot planes.

The state of one query is ``(A, H, NW)`` uint32: for each of the ``A`` valid anchors (compacted,
padded to a power of two), the robot cells as packed rows. Layer ``L`` holds the states first
reached at cost ``L``. A transit step shifts the robot plane; a push in direction ``d`` shifts the
robot plane and moves the port bits to the neighbouring anchor (a row gather). Costs are written
as 16 bit planes (the low 4 from the frontiers of a block of 16 layers, the high 12 from the block's
visited-set difference) and decoded once at the end. Queries run one jitted call each: a dense map
is large, and ``vmap`` of a ``while_loop`` would make every query wait for the slowest.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from ..queries import INF, Costs, PushQuery
from ..reference import valid_anchors as np_valid_anchors
from ..reference import within_radius
from ..world import DIRECTIONS
from . import bits
from .batch import TRACES, bucket_of
from .tables import shape_tables

BLOCK = 16
PLANES = 16
#: Compacted anchor counts are padded to one of these (few compiles, at most 1.5x padding).
ANCHOR_CAPS = tuple(64 * k for k in (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64))


def _anchor_tables(query: PushQuery, height: int, width: int, within=None) -> dict[str, np.ndarray]:
    """Host-side compaction: valid anchors (optionally only those within ``(centre, radius)``),
    padded to one of :data:`ANCHOR_CAPS`, and their neighbours."""
    valid = np_valid_anchors(query.obstacles, query.shape)
    if within is not None:
        valid &= within_radius(valid.shape, *within)
    anchors = np.argwhere(valid).astype(np.int32)
    n = len(anchors)
    cap = next(c for c in ANCHOR_CAPS if c >= n) if n <= ANCHOR_CAPS[-1] else -(-n // 1024) * 1024
    index = np.full((height + 2, width + 2), cap, np.int32)  # sink row ``cap`` for missing anchors
    index[anchors[:, 0] + 1, anchors[:, 1] + 1] = np.arange(n)
    padded = np.full((cap, 2), -(10**4), np.int32)
    padded[:n] = anchors
    nbr = np.full((4, cap), cap, np.int32)
    for d, (_, (dr, dc)) in enumerate(DIRECTIONS):
        nbr[d, :n] = index[anchors[:, 0] + dr + 1, anchors[:, 1] + dc + 1]
    return {"anchors": padded, "amask": np.arange(cap) < n, "nbr": nbr, "count": np.int32(n)}


def _cells(anchors, off, h: int, w: int):
    """Packed ``(A, H, NW)`` plane with cell ``anchor + off`` set for each anchor (if inside)."""
    a = anchors.shape[0]
    rr, cc = anchors[:, 0] + off[0], anchors[:, 1] + off[1]
    inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
    plane = jnp.zeros((a, h, w), bool).at[jnp.arange(a), jnp.where(inside, rr, h), jnp.where(inside, cc, w)].set(
        True, mode="drop")
    return bits.pack(plane)


def _gather_rows(x, index):
    """``out[k] = x[index[k]]``, with index ``len(x)`` meaning an all-zero row."""
    return jnp.take(x, index, axis=0, mode="fill", fill_value=0)


def cost_map_kernel(obst, foot, foot_mask, port_off, port_dir, port_mask, anchors, amask, nbr, source,
                    robot, robot_known, stop, stop_cell, *, transit: int, push: int, backward: bool):
    """``(A, H, W) int32`` costs of the compacted states (INF where unreached) and the layer count.

    Backward: costs to reach the ``source`` anchor (robot at ``robot`` if known) from every state;
    forward: costs from it. With ``stop >= 0`` the search ends once the state (anchor ``stop``, robot
    ``stop_cell``) is reached: every cost below its cost is then final (enough for a restoration).
    """
    TRACES["cost_map"] += 1
    h, w = obst.shape
    cover = jnp.zeros((anchors.shape[0],) + bits.pack(obst).shape, jnp.uint32)
    for k in range(foot.shape[0]):
        cover = cover | jnp.where(foot_mask[k], _cells(anchors, foot[k], h, w), 0)
    free = jnp.where(amask[:, None, None], bits.pack(~obst)[None] & ~cover, jnp.uint32(0))
    masks = []  # per direction: the port bits of every anchor that may push that way
    for d in range(4):
        m = jnp.zeros_like(free)
        for p in range(port_off.shape[0]):
            m = m | jnp.where(port_mask[p] & (port_dir[p] == d), _cells(anchors, port_off[p], h, w), 0)
        masks.append(m & free)
    opposite = (1, 0, 3, 2)

    def pushes(state):
        out = jnp.zeros_like(state)
        for d in range(4):
            moved = bits.shift(state & masks[d], opposite[d] if backward else d)
            out = out | (masks[d] & _gather_rows(moved, nbr[d] if backward else nbr[opposite[d]]))
        return out

    def transits(state):
        out = jnp.zeros_like(state)
        for d in range(4):
            out = out | bits.shift(state, d)
        return out

    one = _cells(jnp.zeros((1, 2), jnp.int32), robot, h, w)[0]
    robot_plane = jnp.where(robot_known, one, jnp.uint32(0xFFFFFFFF))
    source_state = jnp.where((jnp.arange(anchors.shape[0]) == source)[:, None, None], robot_plane[None], 0) & free
    ring_size = max(transit, push)
    ring0 = jnp.zeros((ring_size,) + free.shape, jnp.uint32).at[0].set(source_state)
    planes0 = jnp.zeros((PLANES,) + free.shape, jnp.uint32)

    def layer(level, carry):
        visited, ring, frontiers = carry
        new = jnp.where(level >= transit, transits(ring[(level - transit) % ring_size]), 0)
        new = new | jnp.where(level >= push, pushes(ring[(level - push) % ring_size]), 0)
        new = jnp.where(level == 0, source_state, new & free & ~visited)  # layer 0: the source
        return visited | new, ring.at[level % ring_size].set(new), frontiers.at[level % BLOCK].set(new)

    def block(carry):
        visited, ring, planes, level, _ = carry
        before = visited
        frontiers = jnp.zeros((BLOCK,) + visited.shape, jnp.uint32)
        visited, ring, frontiers = jax.lax.fori_loop(
            0, BLOCK, lambda i, c: layer(level + i, c), (visited, ring, frontiers))
        for b in range(4):  # low bits: the layer within the block
            sel = ((jnp.arange(BLOCK) >> b) & 1) == 1
            planes = planes.at[b].set(planes[b] | jnp.bitwise_or.reduce(
                jnp.where(sel[:, None, None, None], frontiers, 0), axis=0))
        fresh = visited & ~before
        for b in range(4, PLANES):  # high bits: the block's number
            on = (((level // BLOCK) >> (b - 4)) & 1) == 1
            planes = planes.at[b].set(planes[b] | jnp.where(on, fresh, 0))
        return visited, ring, planes, level + BLOCK, jnp.any(ring != 0)

    def going(carry):
        visited, _, _, level, alive = carry
        reached = (stop >= 0) & bits.test_bit(visited[jnp.maximum(stop, 0)], stop_cell[0], stop_cell[1])
        return alive & ~reached & (level < (1 << PLANES) - BLOCK)

    init = (source_state, ring0, planes0, jnp.int32(0), jnp.bool_(True))
    visited, _, planes, levels, _ = jax.lax.while_loop(going, block, init)
    cost = jnp.zeros((anchors.shape[0], h, w), jnp.int32)
    for b in range(PLANES):
        cost = cost | (bits.unpack(planes[b], w).astype(jnp.int32) << b)
    return jnp.where(bits.unpack(visited, w), cost, INF), levels


def cost_maps(queries: Sequence[PushQuery], costs: Costs, backward: bool, cached: dict,
              eps: float | None = None, stop_at_start: bool = False) -> list[np.ndarray]:
    """Dense ``(H, W, H, W)`` cost maps of ``queries`` (see :mod:`ppp_jax.reference`); with ``eps``,
    the movable is kept within that distance of its start (Perturb()'s forward wave); with
    ``stop_at_start`` a backward map is only final below the start's cost (for restorations)."""
    out = []
    for q in queries:
        bucket = bucket_of(q)
        t = shape_tables(q.shape, bucket.sizes)
        at = _anchor_tables(q, bucket.height, bucket.width, None if eps is None else (q.start, eps))
        key = ("cost_map", costs.transit, costs.push, backward)
        if key not in cached:
            cached[key] = jax.jit(partial(cost_map_kernel, transit=costs.transit, push=costs.push,
                                          backward=backward))
        obst = np.ones((bucket.height, bucket.width), bool)
        h, w = q.obstacles.shape
        obst[:h, :w] = q.obstacles
        anchor = q.goal if backward else q.start
        cell = q.robot_goal if backward else q.robot_start
        hits = _index_of(at, anchor)
        full = np.full((h, w, h, w), INF, np.int32)
        stop = _index_of(at, q.start) if stop_at_start and q.robot_start is not None else np.zeros(0, np.int64)
        if len(hits):
            cmap, _ = cached[key](obst, t.foot, t.foot_mask, t.port_off, t.port_dir, t.port_mask,
                                  at["anchors"], at["amask"], at["nbr"], np.int32(hits[0]),
                                  np.array(cell if cell is not None else (0, 0), np.int32),
                                  np.bool_(cell is not None), np.int32(stop[0] if len(stop) else -1),
                                  np.array(q.robot_start if len(stop) else (0, 0), np.int32))
            n = int(at["count"])
            a = at["anchors"][:n]
            full[a[:, 0], a[:, 1]] = np.asarray(cmap)[:n, :h, :w]
        out.append(full)
    return out


def _index_of(at: dict[str, np.ndarray], anchor) -> np.ndarray:
    """Index of ``anchor`` in the compacted anchor table (empty if it is not a valid anchor)."""
    a = at["anchors"]
    return np.nonzero((a[:, 0] == anchor[0]) & (a[:, 1] == anchor[1]) & at["amask"])[0]
