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

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..port_tables import PortTables
from . import bits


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


def component_spans(lab: jax.Array, walk_len: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``lo, hi (M, H, W) int32``: the first and last walk position of the obstacle component at
    each walk position of every anchor (``M`` and ``-1`` on free cells and past ``walk_len``).
    ``lab (M, H, W)``: the walk cells' obstacle labels."""
    m = lab.shape[0]
    pos = jnp.arange(m)
    lab = jnp.where((pos < walk_len)[:, None, None], lab, -1)
    same = (lab[:, None] == lab[None, :]) & (lab >= 0)[None]  # (M, M, H, W): [i, j] position j shares i's
    lo = jnp.min(jnp.where(same, pos[None, :, None, None], m), axis=1)
    hi = jnp.max(jnp.where(same, pos[None, :, None, None], -1), axis=1)
    return lo, hi


def port_separations(lo: jax.Array, hi: jax.Array, rank_walk: jax.Array) -> jax.Array:
    """``(P (P - 1) / 2 + 1, H, W) bool``: entry ``pair_index(P)[L, a]`` says a component separates
    the ports of ranks ``a`` and ``b = a + L`` (walk order) at each anchor, for ``L >= 1`` and
    ``b < P``; the last plane (where every other pair points) is False.

    Ports at walk positions ``pa <= pb`` are separated exactly when one obstacle component touches
    the footprint on both walk ranges between them: some position strictly between them belongs to
    a component whose span (:func:`component_spans`) reaches before ``pa`` or after ``pb`` (the port
    cells themselves are free, so closed and open ranges agree, and a port not free is masked off
    later). Ranks cut the walk into pieces ``[rank_walk[j], rank_walk[j + 1])``; the range between
    ranks a < b is pieces a..b-1, so each length's least ``lo`` and greatest ``hi`` over the range
    come from the previous length's by one more piece: static slices, no gather by anchor.
    """
    m = lo.shape[0]
    p = rank_walk.shape[0]
    pos = jnp.arange(m)
    in_piece = (pos[None] >= rank_walk[:-1, None]) & (pos[None] < rank_walk[1:, None])  # (P - 1, M)
    low = jnp.full((p - 1, *lo.shape[1:]), m, lo.dtype)
    high = jnp.full((p - 1, *lo.shape[1:]), -1, hi.dtype)
    for i in range(m):  # unrolled into elementwise fusions (a reduction over the middle axis is slower)
        low = jnp.minimum(low, jnp.where(in_piece[:, i, None, None], lo[i][None], m))
        high = jnp.maximum(high, jnp.where(in_piece[:, i, None, None], hi[i][None], -1))
    run_lo, run_hi = low, high  # run_*[a]: pieces a .. a + L - 1
    out = []  # only the pairs that exist: half the planes of a (P, P) table
    for length in range(1, p):
        if length > 1:
            run_lo = jnp.minimum(run_lo[:-1], low[length - 1 :])
            run_hi = jnp.maximum(run_hi[:-1], high[length - 1 :])
        pa, pb = rank_walk[: p - length, None, None], rank_walk[length:, None, None]
        out.append((run_lo < pa) | (run_hi > pb))
    return jnp.concatenate([*out, jnp.zeros((1, *lo.shape[1:]), bool)])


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
    lo, hi = component_spans(windows(t.labels, t.walk, h, w), t.walk_len)
    sep = bits.pack(port_separations(lo, hi, t.rank_walk))
    lo = jnp.minimum(t.port_rank[:, None], t.port_rank[None, :])
    gap = jnp.abs(t.port_rank[:, None] - t.port_rank[None, :])
    conn = ~sep[
        jnp.asarray(pair_index(len(t.port_rank)))[gap, lo]
    ]  # (P, P, H, NW) by slot: a gather of packed planes
    return PortPlanes(bits.pack(valid), port_ok, conn & port_ok[:, None] & port_ok[None, :])


class Geometry(NamedTuple):
    """The grid and shape geometry a port search needs besides the :class:`PortPlanes` (the robot's
    own cells: floods and contacts); ports by slot."""

    free: jax.Array  # (H, NW) packed free cells of the grid
    foot: jax.Array  # (K, 2) int32 footprint offsets
    foot_mask: jax.Array  # (K,) bool
    port_off: jax.Array  # (P, 2) int32
    port_slot: jax.Array  # (P,) int32 slot of each port


class Layout(NamedTuple):
    """The static layout of a *graph record*: one grid's :class:`PortPlanes` and :class:`Geometry`
    for one shape as ONE flat uint32 vector (the graph kernel's output, the search's input, the
    cache's entry: one array each way instead of eight)."""

    h: int  # rows of the bucket
    nw: int  # words a row
    k: int  # footprint table size
    p: int  # ports

    def fields(self) -> tuple[tuple[str, tuple[int, ...], type], ...]:
        h, nw, k, p = self
        return (
            ("valid", (h, nw), jnp.uint32),
            ("port_ok", (p, h, nw), jnp.uint32),
            ("slot_conn", (p, p, h, nw), jnp.uint32),
            ("free", (h, nw), jnp.uint32),
            ("foot", (k, 2), jnp.int32),
            ("foot_mask", (k,), jnp.bool_),
            ("port_off", (p, 2), jnp.int32),
            ("port_slot", (p,), jnp.int32),
        )

    @property
    def size(self) -> int:
        return sum(math.prod(shape) for _, shape, _ in self.fields())


def graph_record(tables: PortTables) -> jax.Array:
    """``(Layout.size,) uint32``: the graph record of one grid and shape (see :class:`Layout`)."""
    planes = port_planes(tables)
    parts = (
        *planes,
        bits.pack(~tables.obst),
        tables.foot,
        tables.foot_mask,
        tables.port_off,
        tables.port_slot,
    )
    words = [
        x.astype(jnp.uint32) if x.dtype == jnp.bool_ else jax.lax.bitcast_convert_type(x, jnp.uint32)
        for x in parts
    ]
    return jnp.concatenate([x.reshape(-1) for x in words])


def record_parts(record: jax.Array, layout: Layout) -> tuple[PortPlanes, Geometry]:
    """The planes and geometry of a graph record (static slices)."""
    out, at = [], 0
    for _, shape, dtype in layout.fields():
        n = math.prod(shape)
        x = record[at : at + n].reshape(shape)
        at += n
        out.append(x != 0 if dtype == jnp.bool_ else jax.lax.bitcast_convert_type(x, dtype))
    return PortPlanes(*out[:3]), Geometry(*out[3:])


class PortGraph:
    """One query's view of a grid's :class:`PortPlanes` and :class:`Geometry`. The width is the
    planes' words' (``32 NW``): cells past the grid are never valid nor free."""

    def __init__(self, planes: PortPlanes, geometry: Geometry) -> None:
        self.valid, self.port_ok, self.slot_conn = planes
        self.h = self.valid.shape[-2]
        self.w = bits.WORD * self.valid.shape[-1]
        self.free = geometry.free
        self.foot, self.foot_mask = geometry.foot, geometry.foot_mask
        self.port_off, self.port_slot = geometry.port_off, geometry.port_slot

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
        out = [
            bits.fill(reach[d * g : (d + 1) * g], self.valid[None], d, self.h if d < 2 else self.w)
            for d in range(4)
        ]
        return jnp.concatenate(out) & self.port_ok

    def cell_plane(self, rows: jax.Array, cols: jax.Array, on: jax.Array) -> jax.Array:
        """``(H, NW)`` packed plane with the cells ``(rows, cols)`` where ``on`` set (cells outside the
        grid dropped): compares against the grid's coordinates, one elementwise pass (no scatter)."""
        r = jnp.arange(self.h)[None, :, None]
        c = jnp.arange(self.w)[None, None, :]
        hit = on[:, None, None] & (rows[:, None, None] == r) & (cols[:, None, None] == c)
        return bits.pack(jnp.any(hit, axis=0))

    def footprint_free(self, anchor: jax.Array) -> jax.Array:
        """``(H, NW)`` packed robot-free cells with the movable at ``anchor``."""
        cover = self.cell_plane(anchor[0] + self.foot[:, 0], anchor[1] + self.foot[:, 1], self.foot_mask)
        return self.free & ~cover

    def port_cells(self, anchor: jax.Array) -> tuple[jax.Array, jax.Array]:
        """``(P,)`` rows and cols of the port cells at ``anchor``."""
        return anchor[0] + self.port_off[:, 0], anchor[1] + self.port_off[:, 1]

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
        plane = self.cell_plane(start[0:1], start[1:2], jnp.ones(1, bool))
        return jnp.where(ok[:, None, None], plane[None], jnp.uint32(0))

    def reached(self, reach: jax.Array, anchor: jax.Array) -> jax.Array:
        """``(P,)``: which ports are reached at ``anchor``."""
        return bits.test_bit(reach, anchor[0], anchor[1])

    def search(self, reach: jax.Array, goal: jax.Array, stop_at_goal: jax.Array) -> jax.Array:
        """Alternate transit closure and push runs until nothing changes, or until the goal is met
        (``stop_at_goal``, a traced bool: some port there reached) or cannot gain more (every usable
        port there reached: the contacts need no more)."""
        usable = bits.test_bit(self.port_ok, goal[0], goal[1])

        def body(state):
            cur, _ = state
            new = self.close(self.push(cur))
            return new, jnp.any(new != cur)

        def cond(state):
            cur, changed = state
            at_goal = self.reached(cur, goal)
            return changed & ~jnp.where(stop_at_goal, jnp.any(at_goal), jnp.all(at_goal == usable))

        out, _ = jax.lax.while_loop(cond, body, (self.close(reach), jnp.bool_(True)))
        return out


#: The columns of a query row (int32) of :func:`search_row`.
QUERY_COLUMNS = (
    "graph",
    "start_r",
    "start_c",
    "goal_r",
    "goal_c",
    "robot_r",
    "robot_c",
    "robot_goal_r",
    "robot_goal_c",
    "goal_known",
    "robot_known",
    "first_only",
)


def search_row(record: jax.Array, query: jax.Array, layout: Layout) -> jax.Array:
    """The port search of one query row (:data:`QUERY_COLUMNS`) on its graph record:
    ``(2 + P,) int8``: pushable, robot_ok, then the ports at the goal (see :func:`port_search`)."""
    planes, geometry = record_parts(record, layout)
    pushable, at_goal, robot_ok = port_search(
        planes,
        geometry,
        query[1:3],
        query[3:5],
        query[5:7],
        query[7:9],
        query[9] != 0,
        query[10] != 0,
        query[11] != 0,
    )
    return jnp.concatenate([jnp.stack([pushable, robot_ok]), at_goal]).astype(jnp.int8)


def port_search(planes, geometry, start, goal, robot, robot_goal, goal_known, robot_known, first_only):
    """The port search of one query, both questions in one program: IsPushable and the reachable
    contacts. Returns ``(pushable, at_goal, robot_ok)``: some push plan takes the movable from
    ``start`` to ``goal``; ``(P,)`` the ports at ``goal`` the robot can end in (port order), from
    the robot at ``robot`` (anywhere unless ``robot_known``); whether it can end at ``robot_goal``
    (False unless ``goal_known``). With ``first_only`` (IsPushable) the search stops at the first
    port reached at the goal, otherwise once every usable port there is reached.

    Two robot floods, independent of the port search, run as one stacked flood (one loop body): the
    robot's region with the movable at ``start``, and the component of ``robot_goal`` with the
    movable at ``goal``; skipped (a ``cond``) when neither cell is known. The robot ends at
    ``robot_goal`` iff that component holds a port cell reached at the goal, or (``start == goal``)
    a cell of the robot's region."""
    graph = PortGraph(planes, geometry)
    one = jnp.ones(1, bool)

    def floods():
        free = jnp.stack([graph.footprint_free(start), graph.footprint_free(goal)])
        seeds = jnp.stack(
            [
                jnp.where(robot_known, graph.cell_plane(robot[0:1], robot[1:2], one), free[0]),
                graph.cell_plane(robot_goal[0:1], robot_goal[1:2], goal_known[None]),
            ]
        )
        return bits.flood(seeds, free, graph.h, graph.w)

    def anywhere():  # every free cell around the start (port_ok already says which are free), none at the goal
        ones = jnp.full_like(graph.valid, jnp.uint32(0xFFFFFFFF))
        return jnp.stack([ones, jnp.zeros_like(ones)])

    region, goal_region = jax.lax.cond(robot_known | goal_known, floods, anywhere)
    region = jnp.where(graph.valid_at(start), region, jnp.uint32(0))  # no state at all
    reach = graph.search(graph.start_ports(start, region), goal, first_only)
    at_goal = graph.reached(reach, goal)
    pr, pc = graph.port_cells(goal)
    same = jnp.all(start == goal)
    robot_ok = jnp.any(at_goal & graph.test_cells(goal_region, pr, pc)) | (
        same & jnp.any(region & goal_region != 0)
    )
    pushable = (same & graph.valid_at(start)) | jnp.any(at_goal)
    return pushable, at_goal[graph.port_slot], goal_known & robot_ok
