"""Perturb()'s epsilon-neighbourhood on the host, without a dense cost map (issue 26: memory).

:meth:`~ppp_jax.backends.Backend.neighbourhoods` answers from a forward cost map of the whole
composite space, ``(H, W, H, W)`` int32: 1 GiB at 128x128 and 5.4 GiB at 192x192 on the numba
backend, for an answer about the few anchors within eps of the start (29 at eps = 3).
:func:`local_neighbourhood` computes the same answer (:func:`ppp_jax.reference.neighbourhood`'s
definition: the anchors the forward wave reaches without the movable leaving the ball, with their
least costs, in cost then row-major order) by a search of the composite graph restricted to the
ball's anchors, the robot anywhere: at 128x128 0.05 s where the numba backend takes 0.64 s.
ELPLAN asks it instead of the backend on maps of at least :data:`LOCAL_FROM_CELLS` cells
(:func:`use_local`).
"""

from __future__ import annotations

import numpy as np

from ..queries import Costs, PushQuery
from ..reference import CompositeGraph
from ..vocab import Cell

#: Maps of at least this many cells (64x64: a dense map of 64 MiB) get :func:`local_neighbourhood`.
LOCAL_FROM_CELLS = 64 * 64
#: ... for an eps of at most this many cells (a bigger ball makes the restricted graph the whole map).
LOCAL_MAX_EPS = 8.0


def use_local(query: PushQuery, eps: float) -> bool:
    """Whether ELPLAN computes ``query``'s neighbourhood with :func:`local_neighbourhood`."""
    return query.obstacles.size >= LOCAL_FROM_CELLS and eps <= LOCAL_MAX_EPS


def local_neighbourhood(query: PushQuery, eps: float, costs: Costs = Costs()) -> dict[Cell, int]:
    """The anchors within Euclidean ``eps`` of ``query.start`` that pushing reaches from ``(start,
    robot_start)`` without the movable leaving that ball, with the least cost of each (robot ending
    anywhere), sorted by cost then row-major: what ``Backend.neighbourhoods`` answers."""
    graph = CompositeGraph(query.obstacles, query.shape, costs, within=(query.start, eps))
    if graph.n_states == 0:
        return {}
    dist = graph.search(graph.states_at(query.start, query.robot_start), backward=False)
    sid = graph.sid
    best = np.where(sid >= 0, dist[np.maximum(sid, 0)], np.inf).reshape(len(graph.anchors), -1).min(axis=1)
    items = sorted(
        (int(d), int(r), int(c)) for d, (r, c) in zip(best, graph.anchors, strict=True) if np.isfinite(d)
    )
    return {(r, c): d for d, r, c in items}
