"""The sequential planner's component labelling, compiled (issue 22): per plane of a stack of
reached robot cells, the first cell (row-major) of each 4-connected set, in plane then row-major
order, as :func:`ppp_jax.planners.sequential.components` finds them with ``ndimage.label`` (its
NumPy fallback when numba is absent). A flood fill per plane: no labels array over the stack."""

from __future__ import annotations

import numpy as np
from numba import njit

from .ports import DC, DR


@njit(cache=True)
def plane_components(reached):
    """``(planes (C,), rows (C,), cols (C,))`` int64 of the components of ``reached`` ``(K, H, W)`` bool."""
    k_count, h, w = reached.shape
    seen = np.zeros((h, w), dtype=np.bool_)
    stack = np.empty(h * w, dtype=np.int64)
    planes = np.empty(k_count * h * w, dtype=np.int64)
    rows = np.empty(k_count * h * w, dtype=np.int64)
    cols = np.empty(k_count * h * w, dtype=np.int64)
    n = 0
    for k in range(k_count):
        seen[:, :] = False
        for r0 in range(h):
            for c0 in range(w):
                if not reached[k, r0, c0] or seen[r0, c0]:
                    continue
                planes[n], rows[n], cols[n] = k, r0, c0
                n += 1
                seen[r0, c0] = True
                stack[0] = r0 * w + c0
                top = 1
                while top:
                    top -= 1
                    r, c = divmod(stack[top], w)
                    for d in range(4):
                        rr, cc = r + DR[d], c + DC[d]
                        if 0 <= rr < h and 0 <= cc < w and reached[k, rr, cc] and not seen[rr, cc]:
                            seen[rr, cc] = True
                            stack[top] = rr * w + cc
                            top += 1
    return planes[:n], rows[:n], cols[:n]
