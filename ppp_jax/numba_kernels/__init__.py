"""The ``numba`` backend: the Backend protocol compiled for one CPU core (optional extra ``numba``).

The strong CPU baseline of the JAX kernels (issue 15): the same port-graph algorithm as
:mod:`ppp_jax.kernels.ports`, run lazily (obstacle labelling once per query, port connectivity
only at the anchors the search reaches, early exit at the goal), and a plain two-queue Dijkstra
over the dense ``(anchor, robot cell)`` states for cost maps. Exact: every answer equals the
reference's. Never imports jax; compiled kernels are cached on disk (``cache=True``).
"""

from __future__ import annotations

__all__ = ["NumbaBackend"]


def __getattr__(name: str):
    if name == "NumbaBackend":  # numba compiles on first use: import it only when asked
        from .backend import NumbaBackend

        return NumbaBackend
    raise AttributeError(name)
