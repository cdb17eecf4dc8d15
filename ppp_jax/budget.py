"""The size guard and the ``auto`` backend: which backend runs a problem, and whether it fits.

:func:`estimate` is the peak resident memory of a ``ppp-jax plan`` process on one backend (the
process, the planner's largest backend query, the answers it holds and their processing; a model
per backend, calibrated by ``python benchmarks/memory.py`` to be never below the measured peak and
at most twice it); :func:`choose` refuses a problem (one line, exit 2) only when no backend the world
supports fits the budget, and names the one that would; :func:`preference` is ``auto``'s order.
See docs/benchmarks.md, "Memory" (the model and the measurements) and docs/cli.md (``--backend
auto``).
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .backend_registry import needs
from .backends import BACKENDS
from .errors import InputError
from .world import Problem

MIB = 1 << 20
#: Resident memory of a plan process before its queries: the interpreter, NumPy, SciPy and the
#: planners; numba's compiled kernels; JAX's runtime and its compiled programs. Measured: a 12x16
#: problem peaks at 166 / 267 MiB (reference / numba), a 32x32 one with 8 movables at 270 MiB on
#: numba and 338 MiB on JAX; JAX's base rises with the grid (its programs for the bucket, compiling:
#: 0.39-0.54 GiB at 48x48 and 64x64 with maps of 21 and 67 MiB), so its base is taken at 500 MiB.
BASE = {"reference": 200 * MIB, "numba": 300 * MIB, "jax": 500 * MIB}
#: Bytes of the reference backend per composite state (measured: 238-250 at 32x32-64x64).
REFERENCE_BYTES_PER_STATE = 260
#: Bytes of the numba backend's FIFO queues per state: an int64 state and an int32 key, per queue.
NUMBA_QUEUE_BYTES = 12
#: Bit planes of ``(A, H, W/32)`` words the JAX cost-map kernels hold per query: 16 cost planes,
#: the ring, masks and the decode (24: refitted after issue 21 on 32x32 to 128x128 maps).
JAX_PLANES = 24
#: The sequential planner's open list and its maps of states, per second of its time budget (a
#: 32x32 map with 8 movables: 140 MiB in 10 s on numba).
SEARCH_BYTES_PER_S = 16 * MIB
#: The default budget: this share of the machine's (or the container's) memory.
DEFAULT_SHARE = 0.5
#: On a CPU, ``auto`` puts JAX before the reference when free cells x movables reach this. A
#: reference query costs about 1 us per composite state (free cells squared: 0.1 s at 300 free
#: cells, 0.9 s at 930, 4 s at 1700) and a problem asks O(movables^2) of them; JAX pays 2-5 s of
#: tracing and compiling, then milliseconds a query. At 2000 (e.g. 3 movables on 700 free cells)
#: both take a few seconds.
AUTO_JAX_WORK = 2000
#: What each planner asks beyond IsPushable and contact queries: C-paths only, one
#: eps-neighbourhood at a time, one full forward map at a time, or batches of maps (see above).
PLANNER_QUERIES = {
    "lplan": "c_path",
    "flat": "c_path",
    "basic": "c_path",
    "exact": "c_path",
    "elplan": "neighbourhood",
    "elplan-k": "forward",
    "sequential": "maps",
    "auto": "maps",
    "cost-map": "forward",
}  # ppp-jax show --cost-map


class Estimate(NamedTuple):
    """The peak memory of planning a problem on one backend (the model: docs/benchmarks.md, "Memory")."""

    bytes: int
    states: int  # (anchor, robot cell) states of its largest query
    backend: str
    in_flight: int  # dense maps held at once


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


def estimate(
    problem: Problem, backend: str, planner: str = "elplan", seconds: float | None = None, queues: int = 1
) -> Estimate:
    """The peak memory of planning ``problem`` with ``planner`` on ``backend`` (see the module
    docstring); ``seconds`` is the sequential planner's time budget (its default when None), and
    ``queues`` 2 when the transit and push costs differ (numba's two FIFO queues)."""
    from .planners.elplan import DEFAULT_EPS
    from .planners.sequential import DEFAULT_TIME_BUDGET, FORWARD_MAP_BYTES

    h, w = problem.shape
    free = int((~np.asarray(problem.walls, dtype=bool)).sum())
    anchors = _anchors(problem)
    states = anchors * free
    kind = PLANNER_QUERIES.get(planner, "maps")
    near = min(anchors, int((2 * DEFAULT_EPS + 1) ** 2)) * free  # the states of an eps-neighbourhood
    if backend == "jax":
        from .port_tables import grid_bucket

        hb, wb = grid_bucket(h, w)
        dense = (hb * wb) ** 2 * 4
        planes = anchors * hb * (-(-wb // 32)) * 4 * JAX_PLANES
        c_path, one_map = 2 * planes, dense + planes
    elif backend == "numba":
        dense = (h * w) ** 2 * 4
        queue = NUMBA_QUEUE_BYTES * queues
        c_path = anchors * h * w * 4 + queue * states
        one_map = dense + queue * (near if kind == "neighbourhood" else states)
    else:
        dense = (h * w) ** 2 * 4
        c_path = one_map = dense + REFERENCE_BYTES_PER_STATE * states
    held = 1
    if kind == "c_path":
        query = c_path
    elif kind in ("neighbourhood", "forward"):
        query = max(c_path, one_map)
    else:  # a batch of forward maps, the previous one and its processing, the open list
        per = max(1, min(len(problem.movables), FORWARD_MAP_BYTES // dense))
        held = per + 1
        search = SEARCH_BYTES_PER_S * (DEFAULT_TIME_BUDGET if seconds is None else seconds)
        processing = 3 * dense // 2 + one_map - dense  # the reached mask, its components, the transient
        query = max(c_path, held * dense + processing) + int(search)
    return Estimate(BASE[backend] + int(query), states, backend, held)


def installed(backend: str) -> bool:
    """Whether ``backend``'s module (its registry entry's) can be imported (found without importing it)."""
    module = needs(backend)[0]
    return module is None or available(module)


def preference(supported: Sequence[str] = BACKENDS, problem: Problem | None = None) -> list[str]:
    """The installed backends of ``supported`` (fastest on a CPU first) in the order ``auto`` tries
    them: JAX first on an accelerator; on a CPU, for a problem too small to repay JAX's start-up
    (:data:`AUTO_JAX_WORK`), the reference before JAX."""
    order = [b for b in supported if installed(b)]
    if "jax" in order and on_accelerator():
        order.remove("jax")
        order.insert(0, "jax")
    elif problem is not None and "jax" in order and "reference" in order:
        free = int((~np.asarray(problem.walls, dtype=bool)).sum())
        if free * max(len(problem.movables), 1) < AUTO_JAX_WORK and order.index("jax") < order.index(
            "reference"
        ):
            order.remove("reference")
            order.insert(order.index("jax"), "reference")
    return order


def default_backend(supported: Sequence[str] = BACKENDS) -> str:
    """``auto`` for a sweep of a world supporting ``supported``: the first of :func:`preference`
    (numba on a CPU when installed and supported, JAX on an accelerator, else JAX, else the reference)."""
    order = preference(supported)
    if not order:
        raise InputError(f"none of its backends ({', '.join(supported)}) is installed", "backend.name")
    return order[0]


def resolve_backend(name: str, supported: Sequence[str], key: str = "backend.name") -> str:
    """The backend ``name`` stands for among a world's ``supported`` ones (its
    :class:`~ppp_jax.backend_registry.BackendRegistry`, or their names; ``auto``: the fastest
    installed here, :func:`default_backend`), installed; else InputError naming ``key``."""
    from .backend_registry import needs
    from .configs import one_of

    if name == "auto":
        return default_backend(supported)
    name = one_of(name, key, supported)
    if not installed(name):
        extra = needs(name)[1] or name
        raise InputError(f"the {name} backend is not installed here (pip install '.[{extra}]')", key)
    return name


def choose(
    problem: Problem,
    backend: str,
    budget: int,
    source: str,
    planner: str = "elplan",
    supported: Sequence[str] = BACKENDS,
    seconds: float | None = None,
    queues: int = 1,
) -> Estimate:
    """The backend that plans ``problem`` and its estimate: ``backend`` itself, or for ``auto`` the
    first of :func:`preference` that fits ``budget``. InputError (naming ``source``) when it does not
    fit, with every supported backend's estimate and the one that would fit, if any."""
    order = preference(supported, problem) if backend == "auto" else [backend]
    tried = []
    for name in order:
        est = estimate(problem, name, planner, seconds, queues)
        if est.bytes <= budget:
            return est
        tried.append(est)
    others = [
        estimate(problem, b, planner, seconds, queues)
        for b in preference(supported, problem)
        if b not in order
    ]
    fits = [e for e in others if e.bytes <= budget]
    h, w = problem.shape
    needs = ", ".join(f"{gib(e.bytes)} on {e.backend}" for e in tried + [e for e in others if e not in fits])
    if fits:
        advice = f"the {fits[0].backend} backend would fit (about {gib(fits[0].bytes)}): use --backend {fits[0].backend}"
    else:
        advice = "no installed backend fits: use a smaller map"
    raise InputError(
        f"this {h}x{w} problem needs about {needs} ({tried[0].states:,} composite states a query), "
        f"above the memory budget of {gib(budget)}: {advice}, or raise --memory-budget",
        source,
    )


def choose_backend(problem: Problem, supported: Sequence[str] = BACKENDS, planner: str = "elplan") -> str:
    """``auto``'s backend for ``problem`` under the default budget (:func:`choose`)."""
    return choose(problem, "auto", default_budget(), problem.name, planner, supported).backend


def available(module: str) -> bool:
    """Whether ``module`` can be imported (found without importing it)."""
    return importlib.util.find_spec(module) is not None


def on_accelerator() -> bool:
    """Whether ``JAX_PLATFORMS`` asks JAX for an accelerator first (read without importing JAX)."""
    first = os.environ.get("JAX_PLATFORMS", "").split(",")[0].strip().lower()
    return first not in ("", "cpu")
