"""The port-graph kernels: IsPushable and reachable contacts for one movable, jitted and vmapped.

A *port* is a pushing contact: the robot cell ``anchor + o_p`` from which it pushes the movable in
direction ``d_p``. Reachability in ``CS_R x CS_M`` only needs the port nodes ``(anchor, p)``:
transit within one anchor joins ports whose cells are connected (computed for every anchor at once
from the boundary walk, see :mod:`.tables`), and a push moves ``(a, p)`` to ``(a + d_p, p)``, so a
run of pushes is a directional fill along the anchor grid. The search alternates the two until
nothing changes: its rounds count direction changes, not steps.

Everything here is written for ONE query with fixed padded shapes; :mod:`.batch` vmaps it.
Arrays: ``obst (H, W) bool``; anchors range over the same ``(H, W)`` grid.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import bits
from .tables import PortTables, SearchTables


def window(grid: jax.Array, off: jax.Array, h: int, w: int) -> jax.Array:
    """``(h, w)``: ``grid[r + off_r, c + off_c]`` for every anchor ``(r, c)`` of a grid padded by
    ``margin = (grid.shape[0] - h) // 2`` on every side (offsets must lie within the margin)."""
    margin = (grid.shape[0] - h) // 2
    return jax.lax.dynamic_slice(grid, (off[0] + margin, off[1] + margin), (h, w))


def windows(grid: jax.Array, offs: jax.Array, h: int, w: int) -> jax.Array:
    """``(N, h, w)``: :func:`window` for each of the ``(N, 2)`` offsets."""
    return jax.vmap(lambda o: window(grid, o, h, w))(offs)


def valid_anchors(labels: jax.Array, foot: jax.Array, foot_mask: jax.Array, h: int, w: int) -> jax.Array:
    """``(H, W) bool``: anchors whose footprint cells are all inside the grid and free."""
    blocked = windows(labels, foot, h, w) >= 0  # outside the grid is the ring component
    return ~jnp.any(blocked & foot_mask[:, None, None], axis=0)


def walk_bits(lab: jax.Array, walk_len: jax.Array) -> jax.Array:
    """``(NB, M, H, W) uint32``: one bit per obstacle component at each walk position of every
    anchor (the bit of its first position on the walk, in word ``first // 32``), 0 on free cells and
    past ``walk_len``. ``lab (M, H, W)``: the walk cells' obstacle labels."""
    m = lab.shape[0]
    pos = jnp.arange(m)
    lab = jnp.where((pos < walk_len)[:, None, None], lab, -1)
    same = lab[:, None] == lab[None, :]  # (M, M, H, W)
    first = jnp.min(jnp.where(same, pos[None, :, None, None], m), axis=1)
    nb = -(-m // 32)
    bit = jnp.left_shift(jnp.uint32(1), (first % 32).astype(jnp.uint32))
    word = (first // 32)[None] == jnp.arange(nb)[:, None, None, None]
    return jnp.where(word & (lab >= 0)[None], bit[None], jnp.uint32(0))


def port_separations(bits: jax.Array, walk_len: jax.Array, rank_walk: jax.Array) -> jax.Array:
    """``(P (P - 1) / 2 + 1, H, W) bool``: entry ``pair_index(P)[L, a]`` says a component separates
    the ports of ranks ``a`` and ``a + L`` (walk order) at each anchor, for ``L >= 1`` and
    ``a + L < P``; the last plane (where every other pair points) is False.

    Ports are separated exactly when one obstacle component touches the footprint on both walk
    ranges between them (the port cells themselves are free, so closed and open ranges agree, and
    a port not free is masked off later). Ranks cut the walk into pieces ``[rank_walk[j],
    rank_walk[j+1])`` (the last one wraps around), so the range between ranks a < b is pieces
    a..b-1 and the other range a suffix plus a prefix of the pieces: for each length L every range
    OR is a static slice, with no gather by anchor.
    """
    nb, m, h, w = bits.shape
    p = rank_walk.shape[0]
    pos = jnp.arange(m)
    hi = jnp.concatenate([rank_walk[1:], walk_len[None]])
    in_piece = (pos[None] >= rank_walk[:, None]) & (pos[None] < hi[:, None])
    in_piece = in_piece.at[p - 1].set(in_piece[p - 1] | (pos < rank_walk[0]))  # (P, M)
    pieces = jnp.zeros((nb, p, h, w), jnp.uint32)
    for i in range(m):  # unrolled: XLA's reduction over a middle axis was 2x slower
        pieces = pieces | jnp.where(in_piece[None, :, i, None, None], bits[:, i, None], jnp.uint32(0))
    incl = jax.lax.associative_scan(jnp.bitwise_or, pieces, axis=1)
    before = jnp.concatenate([jnp.zeros_like(pieces[:, :1]), incl[:, :-1]], axis=1)  # pieces < a
    after = jax.lax.associative_scan(jnp.bitwise_or, pieces, axis=1, reverse=True)  # pieces >= b
    run = pieces[:, : p - 1]  # run[a]: pieces a .. a + L - 1
    out = []  # only the pairs that exist: half the planes of a (P, P) table, so half the packing
    for length in range(1, p):
        if length > 1:
            run = run[:, :-1] | pieces[:, length - 1 : p - 1]
        shared = run & (after[:, length:] | before[:, : p - length])
        out.append(functools.reduce(jnp.logical_or, [shared[k] != 0 for k in range(nb)]))
    return jnp.concatenate([*out, jnp.zeros((1, h, w), bool)])


def pair_index(p: int) -> np.ndarray:
    """``(P, P) int32``: the plane of :func:`port_separations` for ranks ``a`` and ``a + L`` at
    ``[L, a]`` (the False plane where ``L = 0`` or ``a + L >= P``)."""
    n = p * (p - 1) // 2
    out = np.full((p, p), n, np.int32)
    at = 0
    for length in range(1, p):
        out[length, : p - length] = np.arange(at, at + p - length)
        at += p - length
    return out


class PortPlanes(NamedTuple):
    """A grid's port graph for one shape as packed bit planes: the per-grid half of the kernels,
    built once per ``(grid, shape)`` by :func:`port_planes` and shared by every query on that grid.

    ``valid (H, NW)``: valid anchors; ``port_ok (P, H, NW)``: port p usable at the anchor (free);
    ``slot_conn (P, P, H, NW)``: transit joins the ports in slots p and q at the anchor.
    """

    valid: jax.Array
    port_ok: jax.Array
    slot_conn: jax.Array


def port_planes(tables: PortTables) -> PortPlanes:
    """The port graph of one grid and shape (no start or goal: cached per grid by :mod:`.batch`)."""
    t = tables
    h, w = t.obst.shape
    valid = valid_anchors(t.labels, t.foot, t.foot_mask, h, w)
    port_ok = bits.pack((windows(t.labels, t.port_off, h, w) < 0) & valid[None] & t.port_mask[:, None, None])
    sep = port_separations(walk_bits(windows(t.labels, t.walk, h, w), t.walk_len), t.walk_len, t.rank_walk)
    sep = bits.pack(jax.lax.optimization_barrier(sep))  # fused into the packing it ran 2x slower
    lo = jnp.minimum(t.port_rank[:, None], t.port_rank[None, :])
    gap = jnp.abs(t.port_rank[:, None] - t.port_rank[None, :])
    conn = ~sep[jnp.asarray(pair_index(len(t.port_rank)))[gap, lo]]  # (P, P, H, NW) by slot: a gather of packed planes
    return PortPlanes(bits.pack(valid), port_ok, conn & port_ok[:, None] & port_ok[None, :])


class PortGraph:
    """One query's view of a grid's :class:`PortPlanes`, with the grid and shape geometry
    (:class:`~.tables.SearchTables`) where the search needs the robot's own cells (contacts).
    Without them the width is the planes' words' (``32 NW``): cells past the grid are never valid."""

    def __init__(self, planes: PortPlanes, search: SearchTables | None = None) -> None:
        self.valid, self.port_ok, self.slot_conn = planes
        self.h = self.valid.shape[-2]
        self.w = search.obst.shape[1] if search is not None else bits.WORD * self.valid.shape[-1]
        if search is not None:
            self.obst = search.obst
            self.foot, self.foot_mask = search.foot, search.foot_mask
            self.port_off, self.port_slot = search.port_off, search.port_slot

    def valid_at(self, anchor: jax.Array) -> jax.Array:
        """Whether ``anchor`` is a valid anchor."""
        return bits.test_bit(self.valid, anchor[0], anchor[1])

    def close(self, reach: jax.Array) -> jax.Array:
        """Join every port reached at an anchor with the ports transit connects it to."""
        return reach | jnp.bitwise_or.reduce(reach[:, None] & self.slot_conn, axis=0)

    def push(self, reach: jax.Array) -> jax.Array:
        """Every port node reached by runs of pushes from ``reach`` (``(P, H, NW)``, by slot: each
        direction's slots are filled in that direction only)."""
        g = reach.shape[0] // 4
        out = [bits.fill(reach[d * g : (d + 1) * g], self.valid[None], d, self.h if d < 2 else self.w)
               for d in range(4)]
        return jnp.concatenate(out) & self.port_ok

    def footprint_free(self, anchor: jax.Array) -> jax.Array:
        """``(H, NW)`` packed robot-free cells with the movable at ``anchor``."""
        h, w = self.h, self.w
        rows = anchor[0] + self.foot[:, 0]
        cols = anchor[1] + self.foot[:, 1]
        inside = self.foot_mask & (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        cover = jnp.zeros((h, w), bool).at[jnp.where(inside, rows, h), jnp.where(inside, cols, w)].set(
            True, mode="drop")
        return bits.pack(~self.obst & ~cover)

    def port_cells(self, anchor: jax.Array) -> tuple[jax.Array, jax.Array]:
        """``(P,)`` rows and cols of the port cells at ``anchor``."""
        return anchor[0] + self.port_off[:, 0], anchor[1] + self.port_off[:, 1]

    def cell_bits(self, rows: jax.Array, cols: jax.Array, on: jax.Array) -> jax.Array:
        """``(H, NW)`` packed plane with the cells ``(rows, cols)`` where ``on`` set (others dropped)."""
        h, w = self.h, self.w
        ok = on & (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        plane = jnp.zeros((h, w), bool).at[jnp.where(ok, rows, h), jnp.where(ok, cols, w)].set(
            True, mode="drop")
        return bits.pack(plane)

    def test_cells(self, plane: jax.Array, rows: jax.Array, cols: jax.Array) -> jax.Array:
        """Bits of a packed plane at ``(rows, cols)``; False outside the grid."""
        h, w = self.h, self.w
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        return inside & bits.test_bit(plane, jnp.clip(rows, 0, h - 1), jnp.clip(cols, 0, w - 1))

    def start_ports(self, start: jax.Array, region: jax.Array | None) -> jax.Array:
        """``(P, H, NW)`` initial reach: the ports at ``start`` inside the robot's packed ``region``,
        or every usable port there when the robot may start anywhere (None)."""
        ok = bits.test_bit(self.port_ok, start[0], start[1])
        if region is not None:
            pr, pc = self.port_cells(start)
            ok = ok & self.test_cells(region, pr, pc)
        plane = self.cell_bits(start[0:1], start[1:2], jnp.ones(1, bool))
        return jnp.where(ok[:, None, None], plane[None], jnp.uint32(0))

    def robot_region(self, anchor: jax.Array, robot: jax.Array) -> jax.Array:
        """Packed cells the robot reaches by transit from ``robot`` with the movable at ``anchor``."""
        seed = self.cell_bits(robot[0:1], robot[1:2], jnp.ones(1, bool))
        return bits.flood(seed, self.footprint_free(anchor), self.h, self.w)

    def reached(self, reach: jax.Array, anchor: jax.Array) -> jax.Array:
        """``(P,)``: which ports are reached at ``anchor``."""
        return bits.test_bit(reach, anchor[0], anchor[1])

    def search(self, reach: jax.Array, goal: jax.Array, stop_at_goal: bool) -> jax.Array:
        """Alternate transit closure and push runs until nothing changes, or until the goal is met
        (``stop_at_goal``: some port there reached) or cannot gain more (every usable port there
        reached: the contacts need no more)."""
        usable = bits.test_bit(self.port_ok, goal[0], goal[1])

        def body(state):
            cur, _ = state
            new = self.close(self.push(cur))
            return new, jnp.any(new != cur)

        def cond(state):
            cur, changed = state
            at_goal = self.reached(cur, goal)
            return changed & ~(jnp.any(at_goal) if stop_at_goal else jnp.all(at_goal == usable))

        out, _ = jax.lax.while_loop(cond, body, (self.close(reach), jnp.bool_(True)))
        return out


def is_pushable(planes, start, goal):
    """IsPushable of one query: some push plan takes the movable from ``start`` to ``goal``."""
    graph = PortGraph(planes)
    reach = graph.search(graph.start_ports(start, None), goal, stop_at_goal=True)
    same = jnp.all(start == goal) & graph.valid_at(start)
    return same | jnp.any(graph.reached(reach, goal))


def goal_contacts(planes, search, start, goal, robot, robot_goal, goal_known, robot_known):
    """From the robot at ``robot`` (anywhere unless ``robot_known``) and the movable at ``start``:
    ``(P,)`` ports at ``goal`` the robot can end in (port order), and whether it can end at ``robot_goal`` (False
    unless ``goal_known``)."""
    graph = PortGraph(planes, search)
    # conds, not selects: a call of one query (a planner's usual contacts call) skips the flood it
    # does not need; vmapped, they turn into selects as before
    region = jax.lax.cond(robot_known, lambda: graph.robot_region(start, robot),
                          lambda: graph.footprint_free(start))
    region = jnp.where(graph.valid_at(start), region, jnp.uint32(0))  # no state at all
    reach = graph.search(graph.start_ports(start, region), goal, stop_at_goal=False)
    at_goal = graph.reached(reach, goal)

    def robot_ends_at_goal():
        pr, pc = graph.port_cells(goal)
        seeds = graph.cell_bits(pr, pc, at_goal)
        seeds = seeds | jnp.where(jnp.all(start == goal), region, jnp.uint32(0))
        final = bits.flood(seeds, graph.footprint_free(goal), graph.h, graph.w)
        return graph.test_cells(final, robot_goal[0:1], robot_goal[1:2])[0]

    robot_ok = jax.lax.cond(goal_known, robot_ends_at_goal, lambda: jnp.bool_(False))
    return at_goal[graph.port_slot], robot_ok
