"""A progress line for long plans, without touching the planners: a backend proxy that counts the
queries it answers, and a timer thread that prints the phase, the counts and the time elapsed."""

from __future__ import annotations

import sys
import threading
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from typing import TextIO

import numpy as np

from .backends import QUERY_METHODS, Backend
from .queries import Costs, PushQuery

#: Seconds between progress lines (the first comes after one period: short plans print nothing).
PERIOD_S = 2.0
#: IsPushable queries per call while a progress line is shown.
PIECE = 256


class CountingBackend:
    """``inner`` with a count of the queries answered per kind and the kind being asked now.

    With ``piece``, an IsPushable batch (a precedence graph: thousands of queries at 40 movables) is
    asked ``piece`` queries at a time, so the count moves while it runs; the answers are the same.
    """

    def __init__(self, inner: Backend, piece: int | None = None) -> None:
        self.inner = inner
        self.name = inner.name
        self.piece = piece
        self.counts: Counter[str] = Counter()
        self.phase = "starting"

    def _batch(self, kind: str, queries: Sequence[PushQuery]) -> None:
        self.phase = f"{kind} ({len(queries)} queries)"

    def is_pushable(self, queries):
        self._batch("is_pushable", queries)
        step = self.piece or max(len(queries), 1)
        parts = []
        for lo in range(0, len(queries), step):
            parts.append(np.asarray(self.inner.is_pushable(queries[lo : lo + step]), dtype=bool))
            self.counts["is_pushable"] += len(parts[-1])
        return np.concatenate(parts) if parts else np.zeros(0, dtype=bool)

    def iter_cost_maps(self, queries, costs: Costs = Costs()) -> Iterator:
        self._batch("cost_maps", queries)
        for cmap in self.inner.iter_cost_maps(queries, costs):
            self.counts["cost_maps"] += 1
            yield cmap

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def line(self, elapsed: float) -> str:
        total = sum(self.counts.values())
        parts = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        return (
            f"ppp-jax: planning on {self.name}, {elapsed:.0f} s: {total} queries answered"
            + (f" ({parts})" if parts else "")
            + f"; now {self.phase}"
        )


def _counted(kind: str):
    """A query method of :class:`CountingBackend` that notes the batch and counts it once answered."""

    def call(self: CountingBackend, queries, *args, **kwargs):
        self._batch(kind, queries)
        out = getattr(self.inner, kind)(queries, *args, **kwargs)
        self.counts[kind] += len(queries)
        return out

    call.__name__ = kind
    return call


for _kind in QUERY_METHODS:  # the plain ones; is_pushable and iter_cost_maps are written out above
    if _kind not in vars(CountingBackend):
        setattr(CountingBackend, _kind, _counted(_kind))


class Progress:
    """A context manager that prints ``backend.line()`` to ``stream`` every :data:`PERIOD_S` seconds."""

    def __init__(
        self, backend: CountingBackend, stream: TextIO | None = None, period: float = PERIOD_S
    ) -> None:
        self.backend = backend
        self.stream = stream if stream is not None else sys.stderr
        self.period = period
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ppp-jax-progress", daemon=True)
        self._t0 = 0.0
        self.lines = 0

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            print(self.backend.line(time.perf_counter() - self._t0), file=self.stream, flush=True)
            self.lines += 1

    def __enter__(self) -> Progress:
        self._t0 = time.perf_counter()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
