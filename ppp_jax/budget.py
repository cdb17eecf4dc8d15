"""The size guard: the memory one query needs, checked against a budget before planning; and the
``auto`` backend choice (numba on a CPU when installed).

A query's memory grows with the square of the map's area: every backend returns dense
``(H, W, H, W)`` int32 cost maps, the reference builds the explicit composite graph (about
:data:`REFERENCE_BYTES_PER_STATE` bytes per (anchor, robot cell) state: node ids, COO and CSR
edges, its transpose, Dijkstra's distances) one query at a time, and the JAX kernel holds
bit-packed planes of ``(A, H, W/32)`` words (see :mod:`ppp_jax.kernels.costmap`), decodes them into
the padded dense map, keeps several calls in flight and returns a batch's maps as one list (the
planners ask for up to one map per movable in a batch). Calibrated with ``ppp-jax plan`` under
``/usr/bin/time -v``: one query at 32x32-64x64 (both backends), a 64x64 map with 40 movables
(jax: estimate 3.30 GiB, peak 3.20 GiB) and a 128x128 map with 16 movables (jax: estimate
24.2 GiB, peak 17.3 GiB).
"""

from __future__ import annotations

import importlib.util
import os
from typing import NamedTuple

import numpy as np

from .errors import InputError
from .world import Problem

#: Bytes of the reference backend per composite state (measured: 238-250 at 32x32-64x64).
REFERENCE_BYTES_PER_STATE = 260
#: The JAX kernels pad grids to multiples of this (``kernels.tables.GRID_QUANTUM``).
JAX_GRID_QUANTUM = 16
#: Calls in flight per JAX device (``kernels.batch.DEPTH``): ``JAX_DEPTH * devices + 1`` at once.
JAX_DEPTH = 2
#: Fixed cost of the JAX backend (XLA's compiled programs for the port and cost-map kernels at
#: their padded sizes, and its buffers): ~110 MiB for one kernel, more for several.
JAX_OVERHEAD = 256 << 20
#: The default budget: this share of the machine's (or the container's) memory.
DEFAULT_SHARE = 0.5
#: ``auto`` picks jax when free cells x movables reach this. A reference query costs about 1 us
#: per composite state (free cells squared: 0.1 s at 300 free cells, 0.9 s at 930, 4 s at 1700)
#: and a problem asks O(movables^2) of them; JAX pays 2-5 s of tracing and compiling, then
#: milliseconds a query. At 2000 (e.g. 3 movables on 700 free cells) both take a few seconds.
AUTO_JAX_WORK = 2000


class Estimate(NamedTuple):
    """Memory of the largest query of a problem on one backend, times the queries held at once."""

    bytes: int
    states: int     # (anchor, robot cell) states of its composite graph
    backend: str
    in_flight: int  # queries (dense maps) the backend holds at once


def jax_devices() -> int:
    """The JAX CPU devices ``ppp_jax.kernels`` configures (``PPP_JAX_DEVICES``, else one), read
    without importing JAX."""
    from .kernels.config import requested_devices

    return requested_devices()


def machine_memory() -> int:
    """Bytes of memory this process may use: the machine's, or its cgroup's limit if lower."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = open(path).read().strip()  # noqa: SIM115 - a one-line kernel file
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < total:
            total = int(text)
    return total


def default_budget() -> int:
    return int(machine_memory() * DEFAULT_SHARE)


def parse_size(text: str, key: str = "--memory-budget") -> int:
    """Bytes from ``512M``, ``8G``, ``1.5G``, ``2T`` or a plain number of GiB."""
    units = {"k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}
    raw = str(text).strip().lower().removesuffix("b").removesuffix("i")
    scale = units.get(raw[-1:])
    number = raw[:-1] if scale else raw
    try:
        value = float(number) * (scale or units["g"])
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise InputError(f"must be a positive size such as 512M or 8G, got {text!r}", key)
    return int(value)


def gib(n: int) -> str:
    return f"{n / (1 << 30):.2f} GiB" if n >= 1 << 28 else f"{n / (1 << 20):.0f} MiB"


def _anchors(problem: Problem) -> int:
    """The most valid anchors any movable has with the others removed (its query's size)."""
    from .reference import valid_anchors

    counts = [int(valid_anchors(problem.walls, shape).sum()) for shape in {m.shape for m in problem.movables}]
    return max(counts, default=0)


def estimate(problem: Problem, backend: str) -> Estimate:
    """The memory of the largest one-movable query of ``problem`` on ``backend``."""
    h, w = problem.shape
    free = int((~np.asarray(problem.walls, dtype=bool)).sum())
    anchors = _anchors(problem)
    states = anchors * free
    if backend == "jax":
        q = JAX_GRID_QUANTUM
        hb, wb = -(-h // q) * q, -(-w // q) * q
        dense = (hb * wb) ** 2 * 4
        planes = anchors * hb * (-(-wb // 32)) * 4 * 40  # 16 cost planes, the ring, masks, the decode
        flight = JAX_DEPTH * jax_devices() + 1
        held = max(flight, len(problem.movables))  # a batch's maps, returned as one list
        total = JAX_OVERHEAD + held * dense + flight * (dense + planes)  # + each call's decode buffers
        return Estimate(total, states, backend, held)
    dense = (h * w) ** 2 * 4
    return Estimate(dense + REFERENCE_BYTES_PER_STATE * states, states, backend, 1)


def check(problem: Problem, backend: str, budget: int, source: str) -> Estimate:
    """The estimate, or InputError naming it and the budget when it is above."""
    est = estimate(problem, backend)
    if est.bytes > budget:
        h, w = problem.shape
        held = f", {est.in_flight} dense maps at once" if est.in_flight > 1 else ""
        other = backend != "jax" and estimate(problem, "jax").bytes <= budget
        raise InputError(
            f"this {h}x{w} problem needs about {gib(est.bytes)} on the {backend} backend "
            f"({est.states:,} composite states a query{held}), above the memory budget of {gib(budget)}: "
            f"use a smaller map{', the jax backend' if other else ''}, or raise --memory-budget",
            source)
    return est


def available(module: str) -> bool:
    """Whether ``module`` can be imported (found without importing it)."""
    return importlib.util.find_spec(module) is not None


def on_accelerator() -> bool:
    """Whether ``JAX_PLATFORMS`` asks JAX for an accelerator first (read without importing JAX)."""
    first = os.environ.get("JAX_PLATFORMS", "").split(",")[0].strip().lower()
    return first not in ("", "cpu")


def default_backend() -> str:
    """The sweeps' ``backend=auto``: numba when installed (the fastest CPU backend; its kernels are
    compiled once and cached on disk), unless ``JAX_PLATFORMS`` names an accelerator; else jax
    (the batched path), else the reference."""
    if available("numba") and not on_accelerator():
        return "numba"
    return "jax" if available("jax") else "reference"


def choose_backend(problem: Problem) -> str:
    """``auto``'s choice for one problem: numba when installed (the fastest on a CPU), unless
    ``JAX_PLATFORMS`` names an accelerator or its (conservative, the reference's) memory estimate
    is above the default budget; else jax for problems large enough to repay its start-up and
    reference for the others (also when jax cannot be imported)."""
    if available("numba") and not on_accelerator() and estimate(problem, "numba").bytes <= default_budget():
        return "numba"
    free = int((~np.asarray(problem.walls, dtype=bool)).sum())
    if free * max(len(problem.movables), 1) < AUTO_JAX_WORK:
        return "reference"
    return "jax" if available("jax") else "reference"
