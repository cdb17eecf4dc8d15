"""A thin timing proxy around a backend: how much of a planner's time its one-movable queries take."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

from ..backends import QUERY_METHODS, Backend


class TimedBackend:
    """``inner`` with the wall time of every query method call summed in ``seconds`` (``kernel_s`` of
    the results: on the jax backend, kernel time plus the transfers; on the reference, the NumPy
    searches); a streamed ``iter_cost_maps`` is timed map by map. Everything else passes through."""

    def __init__(self, inner: Backend) -> None:
        self.inner = inner
        self.name = inner.name
        self.seconds = 0.0

    def __getattr__(self, attr: str) -> Any:
        value = getattr(self.inner, attr)
        if attr not in QUERY_METHODS:
            return value
        return self._streamed(value) if attr == "iter_cost_maps" else self._timed(value)

    def _timed(self, method: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        return call

    def _streamed(self, method: Callable[..., Iterator[Any]]) -> Callable[..., Iterator[Any]]:
        def call(*args: Any, **kwargs: Any) -> Iterator[Any]:
            items = self._timed(method)(*args, **kwargs)
            step = self._timed(lambda: next(items, _END))
            while (item := step()) is not _END:
                yield item

        return call


_END = object()
