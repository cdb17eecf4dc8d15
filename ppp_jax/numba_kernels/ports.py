"""Lazy port-graph search, compiled: IsPushable and reachable contacts of one movable.

The graph is :mod:`ppp_jax.kernels.ports`'s: nodes ``(anchor, port)``, a push moves ``(a, p)`` to
``(a + d_p, p)``, and transit joins the ports of one anchor that the planar rule of
:mod:`ppp_jax.port_tables` connects. Here the obstacles are labelled once per query and an
anchor's port classes are computed only when the search first reaches it; IsPushable stops at the
goal. Port sets are ``uint64`` bit masks (at most :data:`MAX_PORTS`; shapes with more ports take the
state-space search of :mod:`.states`).

Arrays: ``obst (H, W) bool``; ``foot (K, 2)``, ``walk (M, 2)``, ``port_off (P, 2)`` int64 offsets;
``port_dir (P,)`` in 0..3 (u d l r); ``port_walk (P,)`` each port cell's first walk position.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: The most ports a shape may have here (its port sets are one uint64 each).
MAX_PORTS = 64
#: Row and column steps of the directions u, d, l, r (the vocabulary's order).
DR = np.array([-1, 1, 0, 0], np.int64)
DC = np.array([0, 0, -1, 1], np.int64)


#: The 8 king steps (the obstacle components' connectivity).
DR8 = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
DC8 = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)


@njit(cache=True)
def fill(mask, labels, r0, c0, value, dr, dc, stack):
    """Flood fill: give ``value`` to every cell of ``mask`` (H, W) connected to ``(r0, c0)`` by the
    steps ``(dr, dc)`` whose ``labels`` (H, W) is still negative; ``stack`` holds H*W int64."""
    h, w = mask.shape
    labels[r0, c0] = value
    stack[0] = r0 * w + c0
    top = 1
    while top:
        top -= 1
        r, c = divmod(stack[top], w)
        for d in range(dr.size):
            rr, cc = r + dr[d], c + dc[d]
            if 0 <= rr < h and 0 <= cc < w and mask[rr, cc] and labels[rr, cc] < 0:
                labels[rr, cc] = value
                stack[top] = rr * w + cc
                top += 1


@njit(cache=True)
def obstacle_labels(obst):
    """``(H+2, W+2) int32``: 8-connected obstacle components of ``obst`` inside a one-cell obstacle
    ring (the outside of the grid, one component); ``-1`` on free cells."""
    h, w = obst.shape
    hp, wp = h + 2, w + 2
    blocked = np.ones((hp, wp), np.bool_)
    blocked[1:-1, 1:-1] = obst
    labels = np.full((hp, wp), -1, np.int32)
    stack = np.empty(hp * wp, np.int64)
    n = 0
    for r0 in range(hp):
        for c0 in range(wp):
            if blocked[r0, c0] and labels[r0, c0] < 0:
                fill(blocked, labels, r0, c0, n, DR8, DC8, stack)
                n += 1
    return labels


@njit(cache=True)
def valid_anchors(obst, foot):
    """``(H, W) bool``: anchors whose footprint lies on free in-grid cells."""
    h, w = obst.shape
    out = np.zeros((h, w), np.bool_)
    for r in range(h):
        for c in range(w):
            ok = True
            for k in range(foot.shape[0]):
                rr, cc = r + foot[k, 0], c + foot[k, 1]
                if rr < 0 or rr >= h or cc < 0 or cc >= w or obst[rr, cc]:
                    ok = False
                    break
            out[r, c] = ok
    return out


@njit(cache=True)
def _classes(labels, r, c, walk, port_off, port_walk, out):
    """Fill ``out[p]`` (``uint64``) with the ports transit joins to port ``p`` at valid anchor
    ``(r, c)`` (``p`` itself included), 0 where port ``p``'s cell is not free."""
    m = walk.shape[0]
    n_ports = port_off.shape[0]
    lab = np.empty(m, np.int64)
    bit = np.zeros(m, np.uint64)
    for i in range(m):  # walk cells of a valid anchor lie in the padded grid
        lab[i] = labels[r + walk[i, 0] + 1, c + walk[i, 1] + 1]
        if lab[i] >= 0:
            j = 0
            while lab[j] != lab[i]:
                j += 1
            bit[i] = np.uint64(1) << np.uint64(j)  # one bit per component: its first walk position
    for p in range(n_ports):
        out[p] = 0
        if labels[r + port_off[p, 0] + 1, c + port_off[p, 1] + 1] < 0:
            out[p] = np.uint64(1) << np.uint64(p)
    for p in range(n_ports):
        if out[p] == 0:
            continue
        for q in range(p + 1, n_ports):
            if out[q] == 0:
                continue
            lo, hi = min(port_walk[p], port_walk[q]), max(port_walk[p], port_walk[q])
            inner = np.uint64(0)
            for i in range(lo + 1, hi):
                inner |= bit[i]
            outer = np.uint64(0)
            for i in range(hi + 1, m):
                outer |= bit[i]
            for i in range(lo):
                outer |= bit[i]
            if lo == hi or (inner & outer) == 0:  # no component touches both sides: joined
                out[p] |= np.uint64(1) << np.uint64(q)
                out[q] |= np.uint64(1) << np.uint64(p)
    # transit is an equivalence: close each class (a few rounds suffice for few ports)
    changed = True
    while changed:
        changed = False
        for p in range(n_ports):
            acc = out[p]
            for q in range(n_ports):
                if (out[p] >> np.uint64(q)) & np.uint64(1):
                    acc |= out[q]
            if acc != out[p]:
                out[p] = acc
                changed = True


@njit(cache=True)
def search(obst, foot, walk, port_off, port_dir, port_walk, start, goal, seed_mask, stop_at_goal):
    """``uint64``: the ports reached at ``goal`` from the ports ``seed_mask`` at ``start`` (closed
    under transit first); with ``stop_at_goal`` the search ends at the first one reached."""
    h, w = obst.shape
    valid = valid_anchors(obst, foot)
    if not valid[start[0], start[1]]:
        return np.uint64(0)
    labels = obstacle_labels(obst)
    n_ports = port_off.shape[0]
    classes = np.zeros((h * w, n_ports), np.uint64)
    known = np.zeros(h * w, np.bool_)
    reached = np.zeros(h * w, np.uint64)
    queue = np.empty(h * w * n_ports, np.int64)
    s = start[0] * w + start[1]
    g = goal[0] * w + goal[1]
    _classes(labels, start[0], start[1], walk, port_off, port_walk, classes[s])
    known[s] = True
    init = np.uint64(0)
    for p in range(n_ports):
        if (seed_mask >> np.uint64(p)) & np.uint64(1):
            init |= classes[s, p]
    reached[s] = init
    tail = 0
    for p in range(n_ports):
        if (init >> np.uint64(p)) & np.uint64(1):
            queue[tail] = s * n_ports + p
            tail += 1
    if stop_at_goal and s == g and init:
        return init
    head = 0
    while head < tail:
        a, p = divmod(queue[head], n_ports)
        head += 1
        r, c = divmod(a, w)
        r2, c2 = r + DR[port_dir[p]], c + DC[port_dir[p]]
        if r2 < 0 or r2 >= h or c2 < 0 or c2 >= w or not valid[r2, c2]:
            continue
        a2 = r2 * w + c2
        if (reached[a2] >> np.uint64(p)) & np.uint64(1):
            continue
        if not known[a2]:
            _classes(labels, r2, c2, walk, port_off, port_walk, classes[a2])
            known[a2] = True
        new = classes[a2, p] & ~reached[a2]
        reached[a2] |= new
        for q in range(n_ports):
            if (new >> np.uint64(q)) & np.uint64(1):
                queue[tail] = a2 * n_ports + q
                tail += 1
        if stop_at_goal and a2 == g:
            break
    return reached[g]


@njit(cache=True)
def flood(free, seeds):
    """``(H, W) bool``: cells reachable from the ``seeds`` by 4-connected steps within ``free``."""
    h, w = free.shape
    out = seeds & free
    stack = np.empty(h * w, np.int64)
    top = 0
    for r in range(h):
        for c in range(w):
            if out[r, c]:
                stack[top] = r * w + c
                top += 1
    while top:
        top -= 1
        r, c = divmod(stack[top], w)
        for d in range(4):
            rr, cc = r + DR[d], c + DC[d]
            if 0 <= rr < h and 0 <= cc < w and free[rr, cc] and not out[rr, cc]:
                out[rr, cc] = True
                stack[top] = rr * w + cc
                top += 1
    return out


@njit(cache=True)
def robot_free(obst, foot, anchor):
    """``(H, W) bool``: cells free of obstacles and of the movable at ``anchor``."""
    h, w = obst.shape
    free = ~obst
    for k in range(foot.shape[0]):
        rr, cc = anchor[0] + foot[k, 0], anchor[1] + foot[k, 1]
        if 0 <= rr < h and 0 <= cc < w:
            free[rr, cc] = False
    return free


@njit(cache=True)
def goal_contacts(obst, foot, walk, port_off, port_dir, port_walk, start, goal, robot, robot_goal):
    """From the robot at ``robot`` (anywhere if its row is -1) and the movable at ``start``: the
    ``uint64`` ports reached at ``goal``, and whether the robot can end at ``robot_goal`` (False
    when its row is -1)."""
    h, w = obst.shape
    n_ports = port_off.shape[0]
    if not valid_anchors(obst, foot)[start[0], start[1]]:
        return np.uint64(0), False
    free = robot_free(obst, foot, start)
    if robot[0] < 0:
        region = free.copy()
    else:
        seed = np.zeros((h, w), np.bool_)
        if 0 <= robot[0] < h and 0 <= robot[1] < w:
            seed[robot[0], robot[1]] = True
        region = flood(free, seed)
    mask = np.uint64(0)
    for p in range(n_ports):
        rr, cc = start[0] + port_off[p, 0], start[1] + port_off[p, 1]
        if 0 <= rr < h and 0 <= cc < w and region[rr, cc]:
            mask |= np.uint64(1) << np.uint64(p)
    at_goal = search(obst, foot, walk, port_off, port_dir, port_walk, start, goal, mask, False)
    if robot_goal[0] < 0:
        return at_goal, False
    seeds = np.zeros((h, w), np.bool_)
    if start[0] == goal[0] and start[1] == goal[1]:
        seeds |= region
    for p in range(n_ports):
        if (at_goal >> np.uint64(p)) & np.uint64(1):
            seeds[goal[0] + port_off[p, 0], goal[1] + port_off[p, 1]] = True
    final = flood(robot_free(obst, foot, goal), seeds)
    inside = 0 <= robot_goal[0] < h and 0 <= robot_goal[1] < w
    return at_goal, inside and final[robot_goal[0], robot_goal[1]]
