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

import jax
import jax.numpy as jnp

from . import bits
from .tables import PortTables


def obstacle_labels(obst: jax.Array) -> jax.Array:
    """8-connected component labels of ``obst`` padded with a one-cell obstacle ring.

    ``(H+2, W+2) int32``: the flat index of the component's smallest cell for obstacle cells,
    ``-1`` for free cells. The ring (the outside of the grid) is one component.
    """
    padded = jnp.pad(obst, 1, constant_values=True)
    hp, wp = padded.shape
    n = hp * wp
    big = jnp.int32(n)
    init = jnp.where(padded, jnp.arange(n, dtype=jnp.int32).reshape(hp, wp), big)

    def step(labels: jax.Array) -> jax.Array:
        ring = jnp.pad(labels, 1, constant_values=big)
        best = labels
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                best = jnp.minimum(best, ring[1 + dr : 1 + dr + hp, 1 + dc : 1 + dc + wp])
        best = jnp.where(padded, best, big)
        flat = best.ravel()
        for _ in range(2):  # pointer jumping: a label is a cell index whose own label is smaller
            flat = jnp.where(flat < big, flat[jnp.minimum(flat, n - 1)], big)
        return flat.reshape(hp, wp)

    def cond(state):
        return state[1]

    def body(state):
        labels, _ = state
        new = step(labels)
        return new, jnp.any(new != labels)

    labels, _ = jax.lax.while_loop(cond, body, (init, jnp.bool_(True)))
    return jnp.where(padded, labels, -1)


def valid_anchors(obst: jax.Array, foot: jax.Array, foot_mask: jax.Array) -> jax.Array:
    """``(H, W) bool``: anchors whose footprint cells are all inside the grid and free."""
    h, w = obst.shape
    rows = jnp.arange(h)[:, None, None] + foot[None, None, :, 0]
    cols = jnp.arange(w)[None, :, None] + foot[None, None, :, 1]
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    free = ~obst[jnp.clip(rows, 0, h - 1), jnp.clip(cols, 0, w - 1)] & inside
    return jnp.all(free | ~foot_mask[None, None, :], axis=-1)


def walk_labels(labels: jax.Array, walk: jax.Array, walk_len: jax.Array) -> jax.Array:
    """``(H, W, M) int32``: for every anchor, the obstacle label of each boundary-walk cell (-1 free).

    Cells outside the grid take the ring's label. Only the first copy of the doubled walk is read;
    positions past ``walk_len`` are marked free so they never count.
    """
    hp, wp = labels.shape
    h, w = hp - 2, wp - 2
    m = walk.shape[0] // 2
    rows = jnp.clip(jnp.arange(h)[:, None, None] + walk[None, None, :m, 0] + 1, 0, hp - 1)
    cols = jnp.clip(jnp.arange(w)[None, :, None] + walk[None, None, :m, 1] + 1, 0, wp - 1)
    lab = labels[rows, cols]
    return jnp.where(jnp.arange(m)[None, None, :] < walk_len, lab, -1)


def port_connectivity(lab: jax.Array, walk_len: jax.Array, pair_start: jax.Array,
                      pair_len: jax.Array) -> jax.Array:
    """``(P, P, H, W) bool``: ports p and q are joined by transit at each anchor (both free assumed).

    They are separated exactly when one obstacle component touches the footprint on both open walk
    ranges between them. Each label becomes one bit of a mask (its first walk position), the two
    ranges' masks are range-ORs read off a sparse table, and a shared bit means a separation.
    """
    h, w, m = lab.shape
    first = jnp.argmax(lab[..., :, None] == lab[..., None, :], axis=-1)  # (H, W, M) first equal position
    bits = jnp.where(lab >= 0, jnp.left_shift(jnp.uint32(1), first.astype(jnp.uint32)), jnp.uint32(0))
    cyc = jnp.arange(2 * m) % jnp.maximum(walk_len, 1)
    table = [bits[..., cyc]]  # level k: OR of the 2**k positions starting at each index
    span = 1
    while 2 * span <= m:
        prev = table[-1]
        shifted = jnp.concatenate([prev[..., span:], jnp.zeros_like(prev[..., :span])], axis=-1)
        table.append(prev | shifted)
        span *= 2
    levels = jnp.stack(table)  # (L, H, W, 2M)

    def range_or(start: jax.Array, length: jax.Array) -> jax.Array:
        k = jnp.where(length > 0, jnp.floor(jnp.log2(jnp.maximum(length, 1))).astype(jnp.int32), 0)
        k = jnp.minimum(k, len(table) - 1)
        a = levels[k, :, :, start]
        b = levels[k, :, :, start + length - jnp.left_shift(1, k)]
        return jnp.where(length > 0, a | b, jnp.uint32(0))

    ranges = jax.vmap(jax.vmap(lambda s, n: range_or(s[0], n[0]) & range_or(s[1], n[1])))
    shared = ranges(pair_start, pair_len)  # (P, P, H, W)
    return shared == 0


class PortGraph:
    """Per-query port graph as packed bit planes (built inside the jitted function).

    ``valid (H, NW)``: valid anchors; ``port_ok (P, H, NW)``: port p usable at the anchor (free);
    ``conn (P, P, H, NW)``: transit joins ports p and q at the anchor.
    """

    def __init__(self, tables: PortTables) -> None:
        obst, foot, foot_mask, walk, walk_len, port_off, port_dir, port_mask, pair_start, pair_len = tables
        h, w = obst.shape
        self.h, self.w = h, w
        self.obst = obst
        self.foot, self.foot_mask = foot, foot_mask
        self.port_off, self.port_dir = port_off, port_dir
        valid = valid_anchors(obst, foot, foot_mask)
        labels = obstacle_labels(obst)
        lab = walk_labels(labels, walk, walk_len)
        rows = jnp.clip(jnp.arange(h)[None, :, None] + port_off[:, None, None, 0] + 1, 0, h + 1)
        cols = jnp.clip(jnp.arange(w)[None, None, :] + port_off[:, None, None, 1] + 1, 0, w + 1)
        port_ok = (labels[rows, cols] < 0) & valid[None] & port_mask[:, None, None]  # (P, H, W)
        conn = port_connectivity(lab, walk_len, pair_start, pair_len) & port_ok[:, None] & port_ok[None, :]
        self.valid = bits.pack(valid)
        self.port_ok = bits.pack(port_ok)
        self.conn = bits.pack(conn)
        self.valid_bool = valid

    def close(self, reach: jax.Array) -> jax.Array:
        """Join every port reached at an anchor with the ports transit connects it to."""
        return reach | jnp.bitwise_or.reduce(reach[:, None] & self.conn, axis=0)

    def push(self, reach: jax.Array) -> jax.Array:
        """Every port node reached by runs of pushes from ``reach`` (``(P, H, NW)``)."""
        out = jnp.zeros_like(reach)
        for d in range(4):
            filled = bits.fill(reach, self.valid[None], d, self.h if d < 2 else self.w)
            out = jnp.where((self.port_dir == d)[:, None, None], filled, out)
        return out & self.port_ok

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
        """Alternate transit closure and push runs until nothing changes (or the goal is met)."""

        def body(state):
            cur, _ = state
            new = self.close(self.push(cur))
            return new, jnp.any(new != cur)

        def cond(state):
            cur, changed = state
            if stop_at_goal:
                return changed & ~jnp.any(self.reached(cur, goal))
            return changed

        out, _ = jax.lax.while_loop(cond, body, (self.close(reach), jnp.bool_(True)))
        return out


def is_pushable(tables, start, goal):
    """IsPushable of one query: some push plan takes the movable from ``start`` to ``goal``."""
    graph = PortGraph(tables)
    reach = graph.search(graph.start_ports(start, None), goal, stop_at_goal=True)
    same = jnp.all(start == goal) & graph.valid_bool[start[0], start[1]]
    return same | jnp.any(graph.reached(reach, goal))


def goal_contacts(tables, start, goal, robot, robot_goal, goal_known, robot_known):
    """From the robot at ``robot`` (anywhere unless ``robot_known``) and the movable at ``start``:
    ``(P,)`` ports at ``goal`` the robot can end in, and whether it can end at ``robot_goal`` (False
    unless ``goal_known``)."""
    graph = PortGraph(tables)
    region = jnp.where(robot_known, graph.robot_region(start, robot), graph.footprint_free(start))
    region = jnp.where(graph.valid_bool[start[0], start[1]], region, jnp.uint32(0))  # no state at all
    reach = graph.search(graph.start_ports(start, region), goal, stop_at_goal=False)
    at_goal = graph.reached(reach, goal)
    pr, pc = graph.port_cells(goal)
    seeds = graph.cell_bits(pr, pc, at_goal)
    seeds = seeds | jnp.where(jnp.all(start == goal), region, jnp.uint32(0))
    final = bits.flood(seeds, graph.footprint_free(goal), graph.h, graph.w)
    return at_goal, goal_known & graph.test_cells(final, robot_goal[0:1], robot_goal[1:2])[0]
