"""Dense cost maps of ``CS_R x CS_M``, compiled: Dijkstra with two FIFO queues.

Every edge costs either ``transit`` or ``push``. Settling states in cost order makes the keys
entering each queue non-decreasing, so two FIFO queues (one per edge cost, one when they are
equal) replace a heap and each state enters each queue at most once. Any footprint works (no
boundary walk needed). Costs are indexed ``[anchor_row * W + anchor_col, robot_row * W + robot_col]``
with :data:`~ppp_jax.vocab.INF` where a state is invalid or unreached, as in :mod:`ppp_jax.reference`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..vocab import INF
from .ports import DC, DR

_INF = np.int32(INF)


@njit(cache=True)
def _in_foot(lut, lo_r, lo_c, ar, ac, r, c):
    """Whether cell ``(r, c)`` is covered by the movable at anchor ``(ar, ac)``."""
    i, j = r - ar - lo_r, c - ac - lo_c
    return 0 <= i < lut.shape[0] and 0 <= j < lut.shape[1] and lut[i, j]


@njit(cache=True)
def _pack(ar, ac, rr, rc):
    """A state as one int64: 16 bits per coordinate (no divisions to unpack it)."""
    return (((ar << 16) | ac) << 32) | (rr << 16) | rc


@njit(cache=True)
def _get(cost, a, t, lazy):
    """State ``(a, t)``'s cost; a ``lazy`` array holds cost + 1, 0 where unreached."""
    v = cost[a, t]
    if lazy:
        return _INF if v == 0 else v - 1
    return v


@njit(cache=True)
def _put(cost, a, t, v, lazy):
    cost[a, t] = v + 1 if lazy else v


@njit(cache=True)
def state_costs(
    obst,
    lut,
    lo_r,
    lo_c,
    port_off,
    port_dir,
    anchor_ok,
    source,
    robot,
    backward,
    transit,
    push,
    stop_anchor,
    stop_robot,
):
    """``(H*W, H*W) int32`` least costs from (forward) or to (backward) the source states.

    ``anchor_ok (H, W)``: the anchors the movable may occupy. Sources: the movable at ``source``
    with the robot at ``robot`` (anywhere free if its row is -1). The search ends once a state with
    the anchor ``stop_anchor`` (flat, -1 for none) and the robot at ``stop_robot`` (flat, -1 for any)
    is settled: every cost below its cost is then final.
    """
    n = obst.shape[0] * obst.shape[1]
    cost = np.full((n, n), _INF, np.int32)
    _settle(
        obst,
        lut,
        lo_r,
        lo_c,
        port_off,
        port_dir,
        anchor_ok,
        source,
        robot,
        backward,
        transit,
        push,
        stop_anchor,
        stop_robot,
        cost,
        False,
        -1,
        _NO_WALK,
        _NO_WALK,
    )
    return cost


#: No bound for :func:`_settle` (its ``walk`` argument unread).
_NO_WALK = np.zeros(1, np.int64)


@njit(cache=True)
def walk_distances(obst, r0, c0):
    """``(H*W,) int64``: each cell's robot steps from ``(r0, c0)`` on the free cells of ``obst`` (BFS,
    4-connected), :data:`~ppp_jax.vocab.INF` where none: a lower bound on the moves of any C-path
    from there (every move steps the robot one cell; a movable only adds obstacles)."""
    h, w = obst.shape
    dist = np.full(h * w, np.int64(_INF), np.int64)
    queue = np.empty(h * w, np.int64)
    dist[r0 * w + c0] = 0
    queue[0] = r0 * w + c0
    head, tail = 0, 1
    while head < tail:
        v = queue[head]
        head += 1
        r, c = v // w, v % w
        for d in range(4):
            r2, c2 = r + DR[d], c + DC[d]
            if 0 <= r2 < h and 0 <= c2 < w and not obst[r2, c2] and dist[r2 * w + c2] == _INF:
                dist[r2 * w + c2] = dist[v] + 1
                queue[tail] = r2 * w + c2
                tail += 1
    return dist


@njit(cache=True)
def _beyond(walk, start, bound, key, ar, ac, rr, rc, transit, push):
    """Whether state ``(ar, ac, rr, rc)`` reached at cost ``key`` lies beyond ``bound``: ``key`` plus a
    lower bound on its cost from the state ``start`` (anchor row, col, robot row, col, the grid's
    width, the least cost of the robot's walk to a cell beside the movable) exceeds it.

    The lower bound is the larger of the robot's walk (``walk``: :func:`walk_distances` from the
    start's robot cell, at the cheaper cost a step: every move steps the robot one cell) and, once
    the anchor has left its start, that walk to the movable's side plus a push a cell of the
    anchor's distance. Consistent (along a move it grows by at most the move's cost): the first push
    leaves the robot beside the start's footprint, so its walk there was at least the least one.
    """
    if bound < 0:
        return False
    robot = min(transit, push) * walk[rr * start[4] + rc]
    moved = abs(ar - start[0]) + abs(ac - start[1])
    anchor = start[5] + push * moved if moved else 0
    return key + max(robot, anchor) > bound


@njit(cache=True)
def _settle(
    obst,
    lut,
    lo_r,
    lo_c,
    port_off,
    port_dir,
    anchor_ok,
    source,
    robot,
    backward,
    transit,
    push,
    stop_anchor,
    stop_robot,
    cost,
    lazy,
    bound,
    walk,
    start,
):
    """:func:`state_costs` into ``cost`` (``(H*W, H*W)`` int32: INF everywhere, or zeros when
    ``lazy``: costs + 1 are written, so a lazily zeroed array is touched only where reached).

    ``bound`` >= 0: no state :func:`_beyond` it (from state ``start``: anchor row, col, robot row,
    col, the grid's width; ``walk`` from its robot cell) is entered. Every state whose cost plus its
    lower bound from ``start`` is at most ``bound`` still gets its exact cost (the states
    of its least-cost path to the sources have no larger sum: the lower bound is consistent), in the
    same order; the others are left unreached or at a cost no lower than theirs."""
    h, w = obst.shape
    if not anchor_ok[source[0], source[1]]:
        return
    free = ~obst
    n_free = 0
    for r in range(h):
        for c in range(w):
            n_free += free[r, c]
    n_anchors = 0
    for r in range(h):
        for c in range(w):
            n_anchors += anchor_ok[r, c]
    size = n_anchors * n_free + 1
    # ports by robot offset from the anchor: a bit mask per offset in the ports' bounding box
    p_lo_r, p_lo_c = port_off[:, 0].min(), port_off[:, 1].min()
    port_lut = np.zeros((port_off[:, 0].max() - p_lo_r + 1, port_off[:, 1].max() - p_lo_c + 1), np.int64)
    for p in range(port_off.shape[0]):
        port_lut[port_off[p, 0] - p_lo_r, port_off[p, 1] - p_lo_c] |= 1 << p
    queue0 = np.empty(size, np.int64)
    keys0 = np.empty(size, np.int32)
    queue1 = np.empty(size if transit != push else 1, np.int64)
    keys1 = np.empty(size if transit != push else 1, np.int32)
    head0 = tail0 = head1 = tail1 = 0
    ar0, ac0 = source[0], source[1]
    for rr in range(h):
        for rc in range(w):
            if robot[0] >= 0 and (rr != robot[0] or rc != robot[1]):
                continue
            if free[rr, rc] and not _in_foot(lut, lo_r, lo_c, ar0, ac0, rr, rc):
                if _beyond(walk, start, bound, 0, ar0, ac0, rr, rc, transit, push):
                    continue
                _put(cost, ar0 * w + ac0, rr * w + rc, 0, lazy)
                queue0[tail0] = _pack(ar0, ac0, rr, rc)
                keys0[tail0] = 0
                tail0 += 1
    split = transit != push
    sign = -1 if backward else 1
    mask = np.int64(0xFFFF)
    while head0 < tail0 or head1 < tail1:
        if head0 < tail0 and (head1 == tail1 or keys0[head0] <= keys1[head1]):
            state, key = queue0[head0], keys0[head0]
            head0 += 1
        else:
            state, key = queue1[head1], keys1[head1]
            head1 += 1
        ar, ac, rr, rc = (state >> 48) & mask, (state >> 32) & mask, (state >> 16) & mask, state & mask
        a = ar * w + ac
        if key > _get(cost, a, rr * w + rc, lazy):
            continue  # stale: settled cheaper through the other queue
        if a == stop_anchor and (stop_robot < 0 or rr * w + rc == stop_robot):
            break
        nxt = key + transit
        for d in range(4):  # transit (symmetric): the robot steps, the movable stays
            r2, c2 = rr + DR[d], rc + DC[d]
            if not (0 <= r2 < h and 0 <= c2 < w and free[r2, c2]) or _in_foot(
                lut, lo_r, lo_c, ar, ac, r2, c2
            ):
                continue
            if nxt < _get(cost, a, r2 * w + c2, lazy) and not _beyond(
                walk, start, bound, nxt, ar, ac, r2, c2, transit, push
            ):
                _put(cost, a, r2 * w + c2, nxt, lazy)
                queue0[tail0] = _pack(ar, ac, r2, c2)
                keys0[tail0] = nxt
                tail0 += 1
        i, j = rr - ar - p_lo_r, rc - ac - p_lo_c
        if not (0 <= i < port_lut.shape[0] and 0 <= j < port_lut.shape[1]) or port_lut[i, j] == 0:
            continue
        nxt = key + push
        for p in range(port_off.shape[0]):  # a push keeps the robot at the port's offset from the anchor
            if not (port_lut[i, j] >> p) & 1:
                continue
            br, bc = ar + sign * DR[port_dir[p]], ac + sign * DC[port_dir[p]]
            if br < 0 or br >= h or bc < 0 or bc >= w or not anchor_ok[br, bc]:
                continue
            tr, tc = rr + sign * DR[port_dir[p]], rc + sign * DC[port_dir[p]]
            if not (0 <= tr < h and 0 <= tc < w and free[tr, tc]):
                continue  # backward: the robot's cell before the push must be free
            b, t = br * w + bc, tr * w + tc
            if nxt < _get(cost, b, t, lazy) and not _beyond(
                walk, start, bound, nxt, br, bc, tr, tc, transit, push
            ):
                _put(cost, b, t, nxt, lazy)
                if split:
                    queue1[tail1] = _pack(br, bc, tr, tc)
                    keys1[tail1] = nxt
                    tail1 += 1
                else:
                    queue0[tail0] = _pack(br, bc, tr, tc)
                    keys0[tail0] = nxt
                    tail0 += 1


@njit(cache=True)
def c_path_moves(
    obst,
    lut,
    lo_r,
    lo_c,
    port_off,
    port_dir,
    anchor_ok,
    goal,
    robot_goal,
    start,
    robot_start,
    transit,
    push,
    cost,
    bound,
    walk,
    near,
):
    """PushCPath from ``(start, robot_start)`` to ``(goal, robot_goal)``: the start's cost and the
    moves (int8: direction 0..3 = u d l r, plus 4 for a push; None with no descending move).

    The backward search ends once the start is settled (every state costing less is then final, any
    other holds at least its cost), then :func:`ppp_jax.reference.restore`'s steepest descent: at
    each state the first direction in the order u d l r whose move (a transit into a free cell, else a
    push from a port of that direction to a valid anchor, else none) reaches a state costing exactly
    the move's cost less. ``cost``: a zeroed ``(H*W, H*W)`` int32 array (NumPy's large zeros are
    mapped lazily: only the pages of reached states are touched). ``bound`` >= 0: the search enters
    only states whose cost plus a lower bound on their cost from the start is at most ``bound``
    (:func:`_settle`); a start cost at most ``bound`` is then the exact one, and so is every cost the
    descent reads (those of states on least-cost paths from the start), so the moves are the same as
    unbounded; a larger or no start cost returns INF (try a larger bound). ``walk``:
    :func:`walk_distances` from ``robot_start``, ``near`` the least cost of the robot's walk to a cell
    beside the movable at ``start`` (both read only with a bound).
    """
    h, w = obst.shape
    ar, ac, rr, rc = start[0], start[1], robot_start[0], robot_start[1]
    _settle(
        obst,
        lut,
        lo_r,
        lo_c,
        port_off,
        port_dir,
        anchor_ok,
        goal,
        robot_goal,
        True,
        transit,
        push,
        ar * w + ac,
        rr * w + rc,
        cost,
        True,
        bound,
        walk,
        np.array([ar, ac, rr, rc, w, near], np.int64),
    )
    total = _get(cost, ar * w + ac, rr * w + rc, True)
    if bound >= 0 and total > bound:
        total = _INF
    moves = np.empty(0 if total >= _INF else total // min(transit, push), np.int8)
    if total >= _INF:
        return total, moves
    left, n = total, 0
    while left > 0:
        found = False
        for d in range(4):
            r2, c2 = rr + DR[d], rc + DC[d]
            if not (0 <= r2 < h and 0 <= c2 < w) or obst[r2, c2]:
                continue
            if not _in_foot(lut, lo_r, lo_c, ar, ac, r2, c2):  # a transit
                if _get(cost, ar * w + ac, r2 * w + c2, True) == left - transit:
                    rr, rc, left, found = r2, c2, left - transit, True
                    moves[n] = d
                    break
                continue
            b_r, b_c = ar + DR[d], ac + DC[d]
            port = False
            for p in range(port_off.shape[0]):
                if port_dir[p] == d and port_off[p, 0] == rr - ar and port_off[p, 1] == rc - ac:
                    port = True
            if not port or not (0 <= b_r < h and 0 <= b_c < w) or not anchor_ok[b_r, b_c]:
                continue
            if _get(cost, b_r * w + b_c, r2 * w + c2, True) == left - push:
                ar, ac, rr, rc, left, found = b_r, b_c, r2, c2, left - push, True
                moves[n] = d + 4
                break
        if not found:
            return total, None
        n += 1
    return total, moves[:n]
