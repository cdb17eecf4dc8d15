"""The sequential planner's component labelling, compiled (issue 22): per plane of a stack of
reached robot cells, the first cell (row-major) of each 4-connected set, in plane then row-major
order, as :func:`ppp_jax.planners.sequential.components` finds them with ``ndimage.label`` (its
NumPy fallback when numba is absent). A flood fill per plane: no labels array over the stack."""

from __future__ import annotations

import numpy as np
from numba import njit

from .ports import DC, DR, fill


@njit(cache=True)
def plane_components(reached):
    """``(planes (C,), rows (C,), cols (C,))`` int64 of the components of ``reached`` ``(K, H, W)`` bool."""
    k_count, h, w = reached.shape
    labels = np.empty((h, w), dtype=np.int64)
    stack = np.empty(h * w, dtype=np.int64)
    planes = np.empty(k_count * h * w, dtype=np.int64)
    rows = np.empty(k_count * h * w, dtype=np.int64)
    cols = np.empty(k_count * h * w, dtype=np.int64)
    n = 0
    for k in range(k_count):
        labels[:, :] = -1
        plane = reached[k]
        for r0 in range(h):
            for c0 in range(w):
                if plane[r0, c0] and labels[r0, c0] < 0:
                    planes[n], rows[n], cols[n] = k, r0, c0
                    fill(plane, labels, r0, c0, n, DR, DC, stack)
                    n += 1
    return planes[:n], rows[:n], cols[:n]
