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
def state_costs(obst, lut, lo_r, lo_c, port_off, port_dir, anchor_ok, source, robot, backward,
                transit, push, stop_anchor, stop_robot):
    """``(H*W, H*W) int32`` least costs from (forward) or to (backward) the source states.

    ``anchor_ok (H, W)``: the anchors the movable may occupy. Sources: the movable at ``source``
    with the robot at ``robot`` (anywhere free if its row is -1). The search ends once a state with
    the anchor ``stop_anchor`` (flat, -1 for none) and the robot at ``stop_robot`` (flat, -1 for any)
    is settled: every cost below its cost is then final.
    """
    h, w = obst.shape
    n = h * w
    cost = np.full((n, n), _INF, np.int32)
    if not anchor_ok[source[0], source[1]]:
        return cost
    free = ~obst.ravel()
    n_free = 0
    for r in range(n):
        n_free += free[r]
    n_anchors = 0
    for a in range(n):
        n_anchors += anchor_ok.ravel()[a]
    size = n_anchors * n_free + 1
    queues = np.empty((2, size), np.int64)
    keys = np.empty((2, size), np.int32)
    heads = np.zeros(2, np.int64)
    tails = np.zeros(2, np.int64)
    a0 = source[0] * w + source[1]
    for r in range(n):
        if robot[0] >= 0 and r != robot[0] * w + robot[1]:
            continue
        if free[r] and not _in_foot(lut, lo_r, lo_c, source[0], source[1], r // w, r % w):
            cost[a0, r] = 0
            queues[0, tails[0]] = a0 * n + r
            keys[0, tails[0]] = 0
            tails[0] += 1
    push_queue = 0 if transit == push else 1
    sign = -1 if backward else 1
    n_ports = port_off.shape[0]
    while heads[0] < tails[0] or heads[1] < tails[1]:
        k = 0
        if heads[0] == tails[0] or (heads[1] < tails[1] and keys[1, heads[1]] < keys[0, heads[0]]):
            k = 1
        state, key = queues[k, heads[k]], keys[k, heads[k]]
        heads[k] += 1
        a, r = divmod(state, n)
        if key > cost[a, r]:
            continue  # stale: settled cheaper through the other queue
        if a == stop_anchor and (stop_robot < 0 or r == stop_robot):
            break
        ar, ac = divmod(a, w)
        rr, rc = divmod(r, w)
        for d in range(4):  # transit (symmetric): the robot steps, the movable stays
            r2, c2 = rr + DR[d], rc + DC[d]
            if 0 <= r2 < h and 0 <= c2 < w and free[r2 * w + c2] and not _in_foot(lut, lo_r, lo_c, ar, ac, r2, c2):
                nxt = key + transit
                if nxt < cost[a, r2 * w + c2]:
                    cost[a, r2 * w + c2] = nxt
                    queues[0, tails[0]] = a * n + r2 * w + c2
                    keys[0, tails[0]] = nxt
                    tails[0] += 1
        for p in range(n_ports):  # a push keeps the robot at the port's offset from the anchor
            if rr != ar + port_off[p, 0] or rc != ac + port_off[p, 1]:
                continue
            br, bc = ar + sign * DR[port_dir[p]], ac + sign * DC[port_dir[p]]
            if br < 0 or br >= h or bc < 0 or bc >= w or not anchor_ok[br, bc]:
                continue
            tr, tc = rr + sign * DR[port_dir[p]], rc + sign * DC[port_dir[p]]
            if not (0 <= tr < h and 0 <= tc < w and free[tr * w + tc]):
                continue  # backward: the robot's cell before the push must be free
            b, t = br * w + bc, tr * w + tc
            nxt = key + push
            if nxt < cost[b, t]:
                cost[b, t] = nxt
                queues[push_queue, tails[push_queue]] = b * n + t
                keys[push_queue, tails[push_queue]] = nxt
                tails[push_queue] += 1
    return cost
