"""Dense cost maps of ``CS_R x CS_M``: a layered (Dial) BFS over bit-packed robot planes.

The state of one query is ``(A, H, NW)`` words: for each of the ``A`` anchors that pushes join to
the source (compacted, padded to one of two caps per bucket, :func:`anchor_cap`; the others are never reached), the
robot cells as packed rows, one uint64 a row in buckets 33..64 cells wide, else uint32 words
(:func:`word_type`). Layer ``L`` holds the states first reached at cost ``L``. A transit step shifts
the robot plane. A push can only start or end on a pushing contact (a *port*) and keeps the robot at
the same offset from the anchor, so pushes are computed on the port bits alone: one gather of the
``A x Q`` bits that pushes bring onto each port cell (their sources are known on the host) and one
scatter back into a plane. A layer is then a few passes over the planes; whole-plane pushes with
row gathers cost 4x more on a CPU.

Costs are written as 16 bit planes: each layer ORs its new states into the 4 low planes its number
within a block of 16 selects (a stack of the block's layers, ORed once per block, cost 1.2-1.5x
more: XLA zeroes or copies it every block), the high 12 come from each block's newly reached set.
The frontier ring is a tuple of planes (XLA copies a carried stack that it also reads). The planes
are decoded into ``(A, H, W)`` int32 costs of the compacted anchors in one fused pass; the host
spreads them over the ``(H*W, H, W)`` map with one ``np.take`` (an XLA gather fused into the decode
recomputed it for every anchor cell: 2-3x the whole decode at 48x48); maps above
:data:`SPREAD_ON_HOST` bytes (64x64) by a separate jitted gather, whose pooled buffers avoid the
fresh pages a large NumPy array costs.

A C-path never leaves the kernel (:func:`c_path_kernel`): the backward search stops with the
block in which the start is reached, and the reference's steepest descent runs on the bit planes
in a second ``while_loop``; only the moves come back. Queries run one jitted call each,
dispatched asynchronously round-robin over the local devices (:func:`~.batch.pipelined`): a dense
map is large, and ``vmap`` of a ``while_loop`` would make every query wait for the slowest.
"""

from __future__ import annotations

import functools
import operator
from collections.abc import Iterator, Sequence
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..port_tables import c_path_of_moves, grid_bucket, padded
from ..queries import INF, Costs, CPath, PushQuery
from ..reference import valid_anchors as np_valid_anchors
from ..reference import within_radius
from ..world import DIR_LETTERS, DIRECTIONS, Cell, Shape, shifted
from . import bits
from .batch import DEPTH, jit_kernel, pipelined, placed
from .config import env_int, env_shares

#: Layers per block; the low LOW bits of a cost come from the layer within its block.
LOW = 4
BLOCK = 1 << LOW
PLANES = 16
#: Compacted anchor counts are padded to one of a few caps per grid bucket, shares of the bucket's
#: cells (plus a spare anchor, the dump): a padded anchor costs as much as a real one, but each cap
#: is one more program per bucket. Buckets up to 32x32 take two caps (:data:`SMALL_SHARES`): half
#: the bucket holds every query of the default sweep (maze32: at most 448 anchors a query) and the
#: layer work stays in cache; larger buckets take :data:`LARGE_SHARES`, where half-bucket padding
#: made cost maps 1.5-1.8x slower (perf.py, 48x48 and 64x64). ``PPP_JAX_ANCHOR_SHARES`` (e.g.
#: ``0.25,0.5,1``) sets one ladder for every bucket; the last share is always 1.
SMALL_SHARES = (0.5, 1.0)
LARGE_SHARES = (0.25, 0.375, 0.5, 0.75, 1.0)
ANCHOR_SHARES = env_shares("PPP_JAX_ANCHOR_SHARES", ())
#: Port cells per anchor are padded to at least this (a 2x2 square has 8; a 1x1 cell 4).
MIN_PORT_CELLS = 8
#: Directions per port cell are padded to one of these (a cell of a concave shape can touch the
#: footprint on several sides; convex shapes need one).
DIRS_PER_CELL = (1, 2, 4)
#: Cost-map queries per vmapped call (``PPP_JAX_MAP_CHUNK``). 1 on a CPU: a vmapped ``while_loop``
#: runs as long as its slowest query and a vmapped ``cond`` runs both branches (measured at 32x32,
#: 2x2, one device: 4.5 ms a query alone, 7.3 / 8.7 / 9.8 ms in chunks of 2 / 4 / 8). On a GPU one
#: query per call leaves the device idle: raise it there.
MAP_CHUNK = env_int("PPP_JAX_MAP_CHUNK", 1)


class CostMapInputs(NamedTuple):
    """Host-built kernel inputs of one query (``A`` compacted anchors, ``Q`` port cells; words are
    :func:`word_type`)."""

    free: np.ndarray  # (A, H, NW) words: robot cells free of walls and the movable at each anchor
    cell_word: np.ndarray  # (A, Q) int32: flat word index of each port cell (a dump word if none)
    cell_bit: np.ndarray  # (A, Q) words: its bit in that word
    push_word: np.ndarray  # (R, A, Q) int32: word of the port cell whose bit a push brings here
    push_bit: np.ndarray  # (R, A, Q) words: its bit
    push_dir: np.ndarray  # (R, Q) int32: the direction (0..3 = u d l r) of each push slot, -1 if none
    source: np.int32  # index of the source anchor
    robot: np.ndarray  # (2,) the source's robot cell, if robot_known
    robot_known: np.bool_
    stop: np.int32  # anchor index of the stop state, or -1
    stop_cell: np.ndarray  # (2,) its robot cell
    cell_anchor: np.ndarray  # (H*W,) int32: the compacted anchor at each grid cell (the dump if none)


class Searched(NamedTuple):
    """The costs of one query's search as bit planes (``(A, H, NW)`` words each)."""

    planes: tuple  # PLANES planes: bit b of every reached state's cost
    visited: jax.Array  # the reached states
    levels: jax.Array  # int32: the layers run (a multiple of BLOCK)


def search(inputs: CostMapInputs, *, transit: int, push: int) -> Searched:
    """The layered BFS of one query.

    The direction (backward to the source, or forward from it) lives in ``push_word``/``push_bit``.
    With ``stop >= 0`` the search ends with the block in which the state (anchor ``stop``, robot
    ``stop_cell``) is reached: every cost below its cost is then final and every state not reached
    costs more (enough for a restoration).
    """
    free, cell_word, cell_bit = inputs.free, inputs.cell_word, inputs.cell_bit
    n_anchors, h, nw = free.shape
    word = free.dtype.itemsize * 8
    assert word == bits.WORD or nw == 1, "64-bit words only one to a row (bits.shift carries 32 bits)"

    def transits(state):
        out = bits.shift(state, 0)
        for d in range(1, 4):
            out = out | bits.shift(state, d)
        return out

    def step(prev_transit, prev_push):
        """States one transit or one push away from the given frontiers (before masking)."""
        flat = prev_push.reshape(-1)
        moved = (flat[inputs.push_word[0]] >> inputs.push_bit[0]) & 1  # (A, Q): bits pushed onto each port
        for r in range(1, inputs.push_word.shape[0]):
            moved = moved | ((flat[inputs.push_word[r]] >> inputs.push_bit[r]) & 1)
        # adding into zeros is OR-ing: distinct cells of one anchor have distinct bits
        pushed = jnp.zeros_like(flat).at[cell_word].add(moved << cell_bit, mode="promise_in_bounds")
        return transits(prev_transit) | pushed.reshape(free.shape)

    row = jnp.arange(h)[:, None]
    col = jnp.arange(nw)[None, :]
    one = jnp.where(
        (row == inputs.robot[0]) & (col == inputs.robot[1] // word),
        jnp.ones((), free.dtype) << (inputs.robot[1] % word).astype(free.dtype),
        0,
    ).astype(free.dtype)
    robot_plane = jnp.where(inputs.robot_known, one, ~jnp.zeros((), free.dtype))
    source_state = (
        jnp.where((jnp.arange(n_anchors) == inputs.source)[:, None, None], robot_plane[None], 0) & free
    )
    zero = jnp.zeros_like(free)
    depth = max(transit, push)

    # the ring is a tuple of planes (XLA would copy a stack it reads from every layer); each layer
    # ORs its states into the low planes its number within the block selects
    def layer(level, carry):
        unseen, ring, low = carry
        # layer 0 is the source itself (the ring is empty then); one loop body for every layer
        seed = jnp.where(level == 0, source_state, jnp.zeros((), free.dtype))
        new = (step(ring[transit - 1], ring[push - 1]) | seed) & unseen
        low = tuple(
            p | (new & jnp.where((level >> b) & 1 == 1, ~jnp.zeros((), free.dtype), 0).astype(free.dtype))
            for b, p in enumerate(low)
        )
        return unseen & ~new, (new,) + ring[:-1], low  # unseen: free states not reached yet

    def block(carry):
        unseen, ring, planes, level, _ = carry
        before = unseen
        unseen, ring, low = jax.lax.fori_loop(level, level + BLOCK, layer, (unseen, ring, planes[:LOW]))
        fresh = before & ~unseen
        number = level // BLOCK  # high bits: the block's number
        # a high plane takes the block's states where the block's number has its bit (selects, not
        # one cond a plane: each cond is a computation of its own to compile)
        high = tuple(
            p
            | (fresh & jnp.where(((number >> b) & 1) == 1, ~jnp.zeros((), free.dtype), 0).astype(free.dtype))
            for b, p in enumerate(planes[LOW:])
        )
        alive = functools.reduce(operator.or_, [jnp.any(r != 0) for r in ring])  # later layers need these
        return unseen, ring, low + high, level + BLOCK, alive

    def going(carry):
        unseen, _, _, level, alive = carry
        stop = inputs.stop
        at = jnp.maximum(stop, 0)
        r, c = inputs.stop_cell
        seen = (free[at] & ~unseen[at])[r, c // word]
        reached = (stop >= 0) & (((seen >> (c % word).astype(free.dtype)) & 1) == 1)
        return alive & ~reached & (level < (1 << PLANES) - BLOCK)

    # (with a stop state at the source, block 0 computes up to 15 layers more, all exact)
    init = (free, (zero,) * depth, (zero,) * PLANES, jnp.int32(0), jnp.bool_(True))
    unseen, _, planes, levels, _ = jax.lax.while_loop(going, block, init)
    return Searched(planes, free & ~unseen, levels)


def cost_map_kernel(inputs: CostMapInputs, *, transit: int, push: int) -> tuple[jax.Array, jax.Array]:
    """``(A, H, W) int32`` costs of the compacted anchors' states (INF where unreached or invalid;
    the host spreads them over the ``H*W`` anchor cells, a copy NumPy makes 1.5x faster than an
    XLA gather), and the number of layers run."""
    found = search(inputs, transit=transit, push=push)
    n_anchors, h, nw = inputs.free.shape
    word = inputs.free.dtype.itemsize * 8
    shifts = jnp.arange(word, dtype=inputs.free.dtype)

    def decode(n: int) -> jax.Array:  # one fused pass: bit planes -> int32, INF where unreached
        cost = jnp.zeros(inputs.free.shape + (word,), jnp.uint32)
        for b in range(n):
            cost = cost | (((found.planes[b][..., None] >> shifts) & 1).astype(jnp.uint32) << b)
        reached = ((found.visited[..., None] >> shifts) & 1) == 1
        # the bucket's own width (48 of a 64-bit word): a smaller output, contiguous on the host
        out = jnp.where(reached, cost.astype(jnp.int32), INF).reshape(n_anchors, h, nw * word)
        return out[:, :, : inputs.cell_anchor.shape[0] // h]

    return jax.lax.cond(found.levels <= 256, lambda: decode(8), lambda: decode(PLANES)), found.levels


#: Steps a C-path kernel can write: every step costs at least 1 and costs stay below 2**PLANES.
MAX_STEPS = 1 << PLANES


class PathSteps(NamedTuple):
    """One C-path as the kernel finds it."""

    moves: np.ndarray  # (n,) int8: direction (0..3 = u d l r) + 4 for a push
    total: int  # the start's cost (INF: unreachable)
    stuck: bool  # no descending move somewhere (an inconsistent map; never expected)

    @staticmethod
    def packed(moves: jax.Array, n: jax.Array, total: jax.Array, stuck: jax.Array) -> jax.Array:
        """``(3 + MAX_STEPS // 4,) int32``: ``n, total, stuck``, then the ``(MAX_STEPS,) int8`` moves
        four to a word: one output array (each output of a call costs the host about 15 us)."""
        head = jnp.stack([n.astype(jnp.int32), total.astype(jnp.int32), stuck.astype(jnp.int32)])
        return jnp.concatenate([head, jax.lax.bitcast_convert_type(moves.reshape(-1, 4), jnp.int32)])

    @classmethod
    def unpacked(cls, out: np.ndarray) -> PathSteps:
        """The path of a :meth:`packed` array fetched to the host."""
        n, total, stuck = (int(x) for x in out[:3])
        return cls(np.ascontiguousarray(out[3:]).view(np.int8)[:n], total, bool(stuck))


def c_path_kernel(inputs: CostMapInputs, *, transit: int, push: int) -> jax.Array:
    """PushCPath of one query, the map never leaving the kernel: the backward search stopped at the
    start (``inputs.stop``, ``inputs.stop_cell``), then :func:`ppp_jax.reference.restore`'s
    steepest descent on its bit planes: at each state the first direction in the order u d l r
    whose move (a transit when the cell is free, else a push from a port of that direction, else
    none) reaches a state costing exactly the move's cost less. Every state it reads costs less
    than the start or was never reached (INF), so the search's early stop changes no step.
    Returns :meth:`PathSteps.packed`."""
    found = search(inputs, transit=transit, push=push)
    free = inputs.free
    n_anchors, h, nw = free.shape
    word = free.dtype.itemsize * 8
    width = nw * word
    flat_free = free.reshape(-1)
    # the cost bits and the reached flag of a state in one gather: (PLANES + 1, A * H * NW) words
    stack = jnp.stack([*(p.reshape(-1) for p in found.planes), found.visited.reshape(-1)])
    weights = jnp.left_shift(1, jnp.arange(PLANES))[:, None]
    steps = jnp.array([step for _, step in DIRECTIONS], jnp.int32)  # (4, 2), u d l r
    dirs = jnp.arange(4)
    i32 = lambda x: x.astype(jnp.int32)  # noqa: E731 (x64 traces widen sums to 64 bits)

    def bits_at(words, w, b):
        return i32((words[..., w] >> b.astype(free.dtype)) & 1)

    def descend(carry):
        """One step of the descent: the four moves' states side by side (one gather each)."""
        w, b, cost, n, moves, _ = carry
        a, r, c = w // (h * nw), (w // nw) % h, (w % nw) * word + b
        r2, c2 = r + steps[:, 0], c + steps[:, 1]  # (4,)
        inside = (r2 >= 0) & (r2 < h) & (c2 >= 0) & (c2 < width)
        cc = jnp.clip(c2, 0, width - 1)
        tw, tb = (a * h + jnp.clip(r2, 0, h - 1)) * nw + cc // word, cc % word
        transit_ok = inside & (bits_at(flat_free, tw, tb) == 1)
        at_port = (inputs.cell_word[a] == w) & (inputs.cell_bit[a] == b.astype(free.dtype))  # (Q,)
        hit = at_port[None, :, None] & (inputs.push_dir[:, :, None] == dirs)  # (R, Q, 4): a push of d here
        pw = jnp.sum(jnp.where(hit, inputs.push_word[:, a, :, None], 0), axis=(0, 1))
        pb = jnp.sum(jnp.where(hit, inputs.push_bit[:, a, :, None].astype(jnp.int32), 0), axis=(0, 1))
        pushed = ~transit_ok & jnp.any(hit, axis=(0, 1))
        w2, b2 = i32(jnp.where(pushed, pw, tw)), i32(jnp.where(pushed, pb, tb))
        state = bits_at(stack, w2, b2)  # (PLANES + 1, 4)
        costs = jnp.where(state[PLANES] == 1, jnp.sum(state[:PLANES] * weights, axis=0), INF)
        want = cost - jnp.where(pushed, push, transit)
        good = (transit_ok | pushed) & (costs == want)
        d = jnp.argmax(good)  # the first matching direction in u d l r order
        found_d = jnp.where(good[d], d + 4 * i32(pushed[d]), -1)
        moves = moves.at[n].set(found_d.astype(jnp.int8))
        nxt = jnp.where(good[d], jnp.stack([w2[d], b2[d], want[d]]), jnp.stack([w, b, cost]))
        return (*(i32(x) for x in nxt), n + 1, moves, found_d < 0)

    def going(carry):
        _, _, cost, n, _, stuck = carry
        return (cost > 0) & ~stuck & (n < MAX_STEPS)

    r0, c0 = inputs.stop_cell
    w0 = (jnp.maximum(inputs.stop, 0) * h + r0) * nw + c0 // word
    b0 = c0 % word
    start = bits_at(stack, w0, b0)
    total = jnp.where((inputs.stop >= 0) & (start[PLANES] == 1), jnp.sum(start[:PLANES] * weights[:, 0]), INF)
    init = (
        *(i32(x) for x in (w0, b0, jnp.where(total < INF, total, 0))),
        jnp.int32(0),
        jnp.zeros(MAX_STEPS, jnp.int8),
        jnp.bool_(False),
    )
    _, _, _, n, moves, stuck = jax.lax.while_loop(going, descend, init)
    return PathSteps.packed(moves, n, total, stuck)


class _Anchors(NamedTuple):
    anchors: np.ndarray  # (n, 2) the valid anchors, row-major
    cap: int  # padded count
    index: np.ndarray  # (H+2, W+2) anchor index of each cell (offset by one), cap where invalid


def _anchors(
    query: PushQuery, height: int, width: int, within=None, source: Cell | None = None, backward: bool = True
) -> _Anchors:
    """Valid anchors (optionally only those within ``(centre, radius)``), padded to a cap; with a
    valid ``source``, only those the movable can be pushed to from it (forward) or from which it can
    be pushed to it (``backward``), robot connectivity ignored: no other anchor is ever reached."""
    valid = np_valid_anchors(query.obstacles, query.shape)
    if within is not None:
        valid &= within_radius(valid.shape, *within)
    h, w = valid.shape
    if source is not None and 0 <= source[0] < h and 0 <= source[1] < w and valid[source]:
        valid = _pushable_to(query, valid, source, backward)
    anchors = np.argwhere(valid).astype(np.int32)
    # at least one spare anchor: kernels use the last one as a dump that is never free
    cap = anchor_cap(len(anchors), height, width)
    index = np.full((height + 2, width + 2), cap, np.int32)
    index[anchors[:, 0] + 1, anchors[:, 1] + 1] = np.arange(len(anchors))
    return _Anchors(anchors, cap, index)


def anchor_cap(n: int, height: int, width: int) -> int:
    """The padded anchor count of ``n`` compacted anchors in a ``height x width`` bucket: the first
    cap above ``n`` (its shares of the bucket's cells, a multiple of 64; see :data:`SMALL_SHARES`)."""
    area = height * width
    shares = ANCHOR_SHARES or (SMALL_SHARES if area <= 32 * 32 else LARGE_SHARES)
    caps = [-(-int(share * area) // 64) * 64 + 64 * (share == 1.0) for share in shares]
    return next(c for c in caps if c > n)


def _pushable_to(query: PushQuery, valid: np.ndarray, source: Cell, backward: bool) -> np.ndarray:
    """``(H, W)`` bool: the anchors of ``valid`` joined to ``source`` by pushes, each one needing its
    pushing contact free and its target anchor valid.

    A bit-parallel BFS on Python integers (bit ``r * (W + 1) + c`` is cell ``(r, c)``; a zero guard
    column ends each row, so a one-column shift never wraps into the next row): per direction, the
    anchors whose push of that direction is possible, then rounds that extend the set along each
    direction by a doubling (Kogge-Stone) fill until nothing changes; a few big-integer operations a
    round instead of a sparse graph per query (5x faster at 32x32)."""
    h, w = valid.shape
    stride = w + 1
    free = ~np.asarray(query.obstacles, dtype=bool)
    pusher = {}  # direction -> (H, W) anchors with a free pushing contact of that direction
    for letter, off in query.shape.pusher_offsets:
        pusher[letter] = pusher.get(letter, False) | shifted(free, off)
    fills = []
    for letter, step in DIRECTIONS:
        if letter not in pusher:
            continue
        shift = step[0] * stride + step[1]
        # backward: a joins when a + step has joined; forward: t joins when t - step has
        can = valid & (pusher[letter] if backward else shifted(pusher[letter], (-step[0], -step[1])))
        fills.append((_bits(can), shift if backward else -shift))
    reached = 1 << int(source[0] * stride + source[1])
    while True:
        before = reached
        for can, shift in fills:
            reached = _fill(reached, can, shift, max(h, w))
        if reached == before:
            return _unbits(reached, h, w)


def _bits(mask: np.ndarray) -> int:
    """``(H, W)`` bool as an integer: bit ``r * (W + 1) + c`` (a zero guard column ends each row)."""
    h, w = mask.shape
    guarded = np.zeros((h, w + 1), bool)
    guarded[:, :w] = mask
    return int.from_bytes(np.packbits(guarded, bitorder="little").tobytes(), "little")


def _unbits(x: int, h: int, w: int) -> np.ndarray:
    """The ``(H, W)`` bool mask of :func:`_bits`."""
    n = h * (w + 1)
    raw = np.frombuffer(x.to_bytes(-(-n // 8), "little"), np.uint8)
    return np.unpackbits(raw, count=n, bitorder="little").reshape(h, w + 1)[:, :w].astype(bool)


def _fill(x: int, can: int, shift: int, length: int) -> int:
    """``x`` plus every bit of ``can`` joined to it by a chain of ``can`` bits ``shift`` apart (bit
    ``i`` joins when bit ``i + shift`` has), up to ``length`` links (at least one): a doubling fill."""
    span = 1
    while True:
        x |= can & (x >> shift if shift > 0 else x << -shift)
        span *= 2
        if span >= length or not can:
            return x
        can &= can >> shift if shift > 0 else can << -shift
        shift *= 2


def word_type(width: int) -> type[np.unsignedinteger]:
    """The word of a bucket ``width`` cells wide: one uint64 a row up to 64 cells (no carries between
    the words of a row: at 48x48 a layer's transit shifts cost 2.2x less than on two uint32 words),
    else uint32 words. 64-bit kernels run under ``jax.enable_x64``."""
    return np.uint64 if bits.WORD < width <= 64 else np.uint32


def _packed_free(obstacles: np.ndarray, height: int, nw: int, word: type) -> np.ndarray:
    """``(height, nw)`` words: the free cells of the padded grid, bit ``c % B`` of word ``c // B``
    (``B`` bits a word)."""
    free = np.zeros((height, nw * np.dtype(word).itemsize * 8), bool)
    h, w = obstacles.shape
    free[:h, :w] = ~obstacles
    return np.packbits(free, axis=1, bitorder="little").view(np.dtype(word).newbyteorder("<")).astype(word)


def inputs_of(
    query: PushQuery, height: int, width: int, backward: bool, within=None, stop_at_start: bool = False
) -> CostMapInputs | None:
    """The kernel inputs of one query in a ``height x width`` bucket; None when the source state is
    not a valid anchor (the map is then all INF)."""
    anchor, cell = (query.goal, query.robot_goal) if backward else (query.start, query.robot_start)
    at = _anchors(query, height, width, within, anchor, backward)
    n, cap = len(at.anchors), at.cap
    word = word_type(width)
    size = np.dtype(word).itemsize * 8
    nw = -(-width // size)
    source = _index(at, anchor, query)
    if source >= n:
        return None
    rows = np.arange(n)
    free = np.zeros((cap, height, nw), word)  # anchors n..cap-1 stay empty: the last is the dump
    free[:n] = _packed_free(query.obstacles, height, nw, word)
    for dr, dc in query.shape.cells:  # the movable's own cells are not free for the robot
        r, c = at.anchors[:, 0] + dr, at.anchors[:, 1] + dc
        free[rows, r, c // size] &= ~(word(1) << (c % size).astype(word))
    cells, dirs = _port_cells(query.shape)
    q_size, r_size = max(MIN_PORT_CELLS, padded(len(cells))), dirs.shape[0]
    dump = (cap - 1) * height * nw  # a word of the last (never valid) anchor: always masked off
    cell_word = np.full((cap + 1, q_size), dump, np.int32)  # row cap: "no anchor"
    cell_bit = np.zeros((cap + 1, q_size), word)
    push_word = np.full((r_size, cap, q_size), dump, np.int32)
    push_bit = np.zeros((r_size, cap, q_size), word)
    push_dir = np.full((r_size, q_size), -1, np.int32)
    nq = len(cells)
    push_dir[:, :nq] = dirs
    q = np.arange(nq)
    r, c = at.anchors[:, :1] + cells[:, 0], at.anchors[:, 1:] + cells[:, 1]  # (n, Q) port cells
    ok = (r >= 0) & (r < height) & (c >= 0) & (c < width)
    cell_word[:n, :nq] = np.where(ok, (rows[:, None] * height + r) * nw + c // size, dump)
    cell_bit[:n, :nq] = np.where(ok, c % size, 0)
    sign = 1 if backward else -1  # backward: a push from here lands on the neighbour's same port;
    for j in range(r_size):  # forward: the push came from the opposite neighbour
        step = sign * _STEPS[dirs[j]]  # (Q, 2), zero for no direction (masked below)
        nbr = at.index[at.anchors[:, :1] + step[:, 0] + 1, at.anchors[:, 1:] + step[:, 1] + 1]
        nbr[:, dirs[j] < 0] = cap
        push_word[j, :n, :nq] = cell_word[nbr, q]
        push_bit[j, :n, :nq] = cell_bit[nbr, q]
    cell_word, cell_bit = cell_word[:cap], cell_bit[:cap]
    stop = _index(at, query.start, query) if stop_at_start and query.robot_start is not None else cap
    stop = stop if stop < n else -1
    return CostMapInputs(
        free,
        cell_word,
        cell_bit,
        push_word,
        push_bit,
        push_dir,
        np.int32(source),
        np.array(cell if cell is not None else (0, 0), np.int32),
        np.bool_(cell is not None),
        np.int32(stop),
        np.array(query.robot_start if stop >= 0 else (0, 0), np.int32),
        np.minimum(at.index[1:-1, 1:-1], cap - 1).reshape(-1),
    )


#: ``(5, 2)``: the step of each direction 0..3 (u d l r), then a zero step for "no direction" (-1).
_STEPS = np.array([step for _, step in DIRECTIONS] + [(0, 0)], np.int64)


@functools.lru_cache(maxsize=256)
def _port_cells(shape: Shape) -> tuple[np.ndarray, np.ndarray]:
    """The distinct port cells of ``shape`` (``(Q, 2)`` offsets, in :attr:`Shape.pusher_offsets`
    order) and the directions of each (``(R, Q)``: the ``j``-th direction of port cell ``q``, -1
    where it has fewer; ``R`` padded to one of :data:`DIRS_PER_CELL`)."""
    ports = [(off, DIR_LETTERS.index(letter)) for letter, off in shape.pusher_offsets]
    cells = list(dict.fromkeys(off for off, _ in ports))
    dirs = [[d for off, d in ports if off == c] for c in cells]
    r_size = next(k for k in DIRS_PER_CELL if k >= max(map(len, dirs), default=1))
    table = np.full((r_size, len(cells)), -1, np.int32)
    for k, ds in enumerate(dirs):
        table[: len(ds), k] = ds
    return np.array(cells, np.int64).reshape(-1, 2), table


def _index(at: _Anchors, cell, query: PushQuery) -> int:
    """The compacted index of anchor ``cell``, or ``at.cap`` when it is not a valid anchor."""
    h, w = query.obstacles.shape
    return int(at.index[cell[0] + 1, cell[1] + 1]) if 0 <= cell[0] < h and 0 <= cell[1] < w else at.cap


def iter_cost_maps(
    queries: Sequence[PushQuery],
    costs: Costs,
    backward: bool,
    cached: dict,
    eps: float | None = None,
    stop_at_start: bool = False,
    chunk: int | None = None,
) -> Iterator[np.ndarray]:
    """Dense ``(H, W, H, W)`` cost maps of ``queries`` in order (see :mod:`ppp_jax.reference`),
    streamed, so a long batch need not hold every map; with ``eps`` the movable is kept within that
    distance of its start (Perturb()'s forward wave); with ``stop_at_start`` a backward map is only
    final below the start's cost (for restorations). ``chunk`` (default :data:`MAP_CHUNK`) queries
    of one shape share a vmapped call."""
    chunk = chunk or MAP_CHUNK
    key = ("cost_map", costs.transit, costs.push, chunk)
    if key not in cached:
        one = partial(cost_map_kernel, transit=costs.transit, push=costs.push)
        cached[key] = jit_kernel("cost_map", one, vmapped=chunk > 1, sizes=lambda inputs: inputs.free.shape)
    fn = cached[key]

    def build(query: PushQuery):
        within = None if eps is None else (query.start, eps)
        return inputs_of(query, *grid_bucket(*query.obstacles.shape), backward, within, stop_at_start)

    if chunk == 1:  # build each query's inputs while the previous ones run

        def launch(query: PushQuery, device):
            built = build(query)
            return None if built is None else (_call(fn, built, device)[0], built.cell_anchor)

        for q, cost in pipelined(queries, launch):
            yield _dense(q, cost)
        return

    def launch_chunk(call: tuple[list[int], list[CostMapInputs]], device):
        rows = call[1] + [call[1][0]] * (chunk - len(call[1]))  # padded with copies of the first
        return _call(fn, jax.tree_util.tree_map(lambda *xs: np.stack(xs), *rows), device)[0]

    window = chunk * DEPTH * len(jax.local_devices())
    for lo in range(0, len(queries), window):
        part = list(queries[lo : lo + window])
        built = [build(q) for q in part]
        groups: dict[tuple, list[int]] = {}  # queries whose inputs have the same shapes
        for i, b in enumerate(built):
            if b is not None:
                groups.setdefault(tuple(np.shape(x) for x in b), []).append(i)
        calls = [
            (idx[k : k + chunk], [built[i] for i in idx[k : k + chunk]])
            for idx in groups.values()
            for k in range(0, len(idx), chunk)
        ]
        costs_of: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for (idx, _), cost in pipelined(calls, launch_chunk):
            costs_of.update({i: (cost[j], built[i].cell_anchor) for j, i in enumerate(idx)})
        for i, q in enumerate(part):
            yield _dense(q, costs_of.get(i))


def _call(fn, inputs: CostMapInputs, device):
    """``fn``'s outputs on ``inputs`` (put on ``device`` only when there are several: the jitted
    call takes NumPy itself, 0.3 ms a query cheaper); 64-bit words are traced under x64 (outside it
    JAX would narrow them to 32 bits)."""
    with jax.enable_x64(inputs.free.dtype == np.uint64):
        return fn(placed(inputs, device))


def _dense(query: PushQuery, out: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """The ``(H, W, H, W)`` map of one query from the kernel's ``(A, H, W)`` costs of the compacted
    anchors and the anchor index of each bucket cell (None: all INF)."""
    h, w = query.obstacles.shape
    if out is None:
        return np.full((h, w, h, w), INF, np.int32)
    cost, cell_anchor = out
    height, width = grid_bucket(h, w)
    cells = cell_anchor.reshape(height, width)[:h, :w].reshape(-1)
    if 4 * (h * w) ** 2 <= SPREAD_ON_HOST:
        return np.take(cost[:, :h, :w], cells, axis=0).reshape(h, w, h, w)
    return np.asarray(_spread(cost, cells.astype(np.int32))[:, :h, :w]).reshape(h, w, h, w)


#: Dense maps up to this many bytes are spread on the host (``np.take``: 2.8 ms against XLA's 7.5
#: for a 48x48 map); larger ones by a jitted gather. Above glibc's largest mmap threshold (32 MiB)
#: every NumPy map is a fresh mapping, and first-touch page faults on this machine's VM made one
#: 64 MiB ``np.take`` take 15 ms or 900 ms by turns; XLA's pooled buffers took 40-60 ms every time.
SPREAD_ON_HOST = 32 << 20
_spread = jit_kernel(
    "dense_map", lambda cost, cells: jnp.take(cost, cells, axis=0), sizes=lambda cost, cells: cost.shape
)


def cost_maps(
    queries: Sequence[PushQuery],
    costs: Costs,
    backward: bool,
    cached: dict,
    eps: float | None = None,
    stop_at_start: bool = False,
) -> list[np.ndarray]:
    """All of :func:`iter_cost_maps` as a list."""
    return list(iter_cost_maps(queries, costs, backward, cached, eps, stop_at_start))


def c_paths(queries: Sequence[PushQuery], costs: Costs, cached: dict) -> list[CPath | None]:
    """PushCPath of each query (``robot_start`` set), equal to :func:`ppp_jax.reference.push_c_path`:
    one :func:`c_path_kernel` call each, pipelined; only the moves come back, not the map."""
    key = ("c_path", costs.transit, costs.push)
    if key not in cached:
        one = partial(c_path_kernel, transit=costs.transit, push=costs.push)
        cached[key] = jit_kernel("c_path", one, sizes=lambda inputs: inputs.free.shape)
    fn = cached[key]

    def launch(query: PushQuery, device):
        h, w = query.obstacles.shape
        inside = all(0 <= x[0] < h and 0 <= x[1] < w for x in (query.start, query.robot_start))
        built = inputs_of(query, *grid_bucket(h, w), True, stop_at_start=True) if inside else None
        return None if built is None else _call(fn, built, device)

    return [
        None if out is None else _path(q, PathSteps.unpacked(out)) for q, out in pipelined(queries, launch)
    ]


def _path(query: PushQuery, out: PathSteps) -> CPath | None:
    """The C-path of the kernel's moves (None when the start is unreachable)."""
    if out.total >= INF:
        return None
    if out.stuck:  # pragma: no cover - a consistent cost map always has a descending move
        raise RuntimeError("cost map is inconsistent: no descending move")
    return c_path_of_moves(query, out.moves, out.total)
