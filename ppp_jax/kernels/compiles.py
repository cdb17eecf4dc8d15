"""The XLA programs a process compiles or loads from the persistent cache, counted from JAX's own
monitoring events (never from timings or logs).

Every program JAX needs passes through one backend-compile event (``fun_name`` names the jitted
function, e.g. ``jit(port_search)``); when the persistent cache held it, a cache-hit event fires
first. :data:`COUNTS` keeps both per program name, with seconds; :func:`install` registers the
listeners (once, when the first kernel runs); ``PPP_JAX_COMPILE_REPORT=<file>`` writes the counts
as JSON when the process exits (the compile-count test and ``benchmarks/coldstart.py`` read it).
"""

from __future__ import annotations

import atexit
import json
import os
import threading
from collections import Counter
from dataclasses import dataclass, field

BACKEND_COMPILE = "/jax/core/compile/backend_compile_duration"
CACHE_HIT = "/jax/compilation_cache/cache_hits"


@dataclass
class CompileCounts:
    """Programs compiled and loaded from the persistent cache, per program name, with seconds."""

    compiled: Counter = field(default_factory=Counter)
    loaded: Counter = field(default_factory=Counter)
    compile_s: float = 0.0
    load_s: float = 0.0

    def copy(self) -> CompileCounts:
        return CompileCounts(Counter(self.compiled), Counter(self.loaded), self.compile_s, self.load_s)

    def since(self, before: CompileCounts) -> CompileCounts:
        """What happened after ``before`` (a :meth:`copy` taken earlier)."""
        return CompileCounts(
            self.compiled - before.compiled,
            self.loaded - before.loaded,
            self.compile_s - before.compile_s,
            self.load_s - before.load_s,
        )

    @property
    def programs(self) -> int:
        return sum(self.compiled.values()) + sum(self.loaded.values())

    def to_dict(self) -> dict:
        return {
            "compiled": dict(self.compiled),
            "loaded": dict(self.loaded),
            "compile_s": round(self.compile_s, 3),
            "load_s": round(self.load_s, 3),
        }

    def describe(self) -> str:
        """``4 programs compiled (6.1 s), 0 loaded from the cache (0.0 s)``."""
        return (
            f"{sum(self.compiled.values())} programs compiled ({self.compile_s:.1f} s), "
            f"{sum(self.loaded.values())} loaded from the cache ({self.load_s:.1f} s)"
        )


COUNTS = CompileCounts()
_hit = threading.local()  # a cache hit seen by this thread, waiting for its compile event
_installed = False


def _on_event(event: str, **kwargs) -> None:
    if event == CACHE_HIT:
        _hit.pending = True


def _on_duration(event: str, duration: float, **kwargs) -> None:
    if event != BACKEND_COMPILE:
        return
    name = str(kwargs.get("fun_name", "?"))
    if getattr(_hit, "pending", False):
        _hit.pending = False
        COUNTS.loaded[name] += 1
        COUNTS.load_s += duration
    else:
        COUNTS.compiled[name] += 1
        COUNTS.compile_s += duration


def install() -> None:
    """Count from now on (idempotent); with ``PPP_JAX_COMPILE_REPORT`` set, write the counts there
    at exit."""
    global _installed
    if _installed:
        return
    from jax import monitoring

    monitoring.register_event_listener(_on_event)
    monitoring.register_event_duration_secs_listener(_on_duration)
    _installed = True
    path = os.environ.get("PPP_JAX_COMPILE_REPORT")
    if path:
        atexit.register(lambda: _write(path))


def _write(path: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        json.dump(COUNTS.to_dict(), f, indent=1, sort_keys=True)
