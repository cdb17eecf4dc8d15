"""A thin timing proxy around a backend: how much of a planner's time its one-movable queries take."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from ..backends import Backend

#: The backend methods that answer queries (each call's wall time is added to ``seconds``).
QUERIES = ("is_pushable", "cost_maps", "forward_maps", "reachable_contacts", "neighbourhoods", "push_c_paths")


class TimedBackend:
    """``inner`` with the wall time of every query method call summed in ``seconds`` (``kernel_s`` of
    the results: on the jax backend, kernel time plus the transfers; on the reference, the NumPy
    searches). Everything else passes through."""

    def __init__(self, inner: Backend) -> None:
        self.inner = inner
        self.name = inner.name
        self.seconds = 0.0

    def __getattr__(self, attr: str) -> Any:
        value = getattr(self.inner, attr)
        if attr not in QUERIES:
            return value
        return self._timed(value)

    def _timed(self, method: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        return call
