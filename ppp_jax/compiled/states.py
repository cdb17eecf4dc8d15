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
                cost[ar0 * w + ac0, rr * w + rc] = 0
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
        if key > cost[a, rr * w + rc]:
            continue  # stale: settled cheaper through the other queue
        if a == stop_anchor and (stop_robot < 0 or rr * w + rc == stop_robot):
            break
        nxt = key + transit
        for d in range(4):  # transit (symmetric): the robot steps, the movable stays
            r2, c2 = rr + DR[d], rc + DC[d]
            if not (0 <= r2 < h and 0 <= c2 < w and free[r2, c2]) or _in_foot(lut, lo_r, lo_c, ar, ac, r2, c2):
                continue
            if nxt < cost[a, r2 * w + c2]:
                cost[a, r2 * w + c2] = nxt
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
            if nxt < cost[b, t]:
                cost[b, t] = nxt
                if split:
                    queue1[tail1] = _pack(br, bc, tr, tc)
                    keys1[tail1] = nxt
                    tail1 += 1
                else:
                    queue0[tail0] = _pack(br, bc, tr, tc)
                    keys0[tail0] = nxt
                    tail0 += 1
    return cost
