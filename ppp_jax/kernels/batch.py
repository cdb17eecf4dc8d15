"""The one kernel dispatch: the only place that jits, vmaps, pads, chunks and pipelines.

:func:`jit_kernel` compiles every kernel of the package (ports, cost maps, the tabletop tables),
counting its traces in the one :data:`TRACES` counter and applying :func:`~.config.configure`'s
settings before the first call. :func:`run_batched` packs port-graph queries into padded buckets,
runs a kernel per chunk and unpacks. Port-graph queries run in two phases: :func:`port_graphs`
builds the port planes once per distinct ``(grid, shape)`` of a call (vmapped, no ``while_loop``)
and keeps them in the :data:`GRAPHS` cache for later calls; the IsPushable and contacts kernels
then only search.

Grids are padded with walls up to multiples of :data:`~.tables.GRID_QUANTUM`, shape tables to
fixed minimum sizes, and batches to chunks of :data:`CHUNK` (a single query runs alone), so a sweep
compiles each kernel once per grid size and chunk size. Results return to NumPy once per chunk.
"""

from __future__ import annotations

from collections import Counter, OrderedDict, defaultdict, deque
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TypeVar

import jax
import jax.numpy as jnp
import numpy as np

from ..queries import PushQuery
from ..world import Shape
from . import ports
from .config import ensure_configured, env_int
from .ports import PortPlanes
from .tables import (
    PortTables,
    SearchTables,
    grid_bucket,
    obstacle_labels,
    padded_grids,
    shape_tables,
    table_stack,
)

#: Queries per vmapped call; a batch is cut into chunks of this size (the last one padded). On a
#: CPU a vmapped ``while_loop`` waits for its slowest member, so small chunks are fastest (measured
#: in benchmarks/kernels.py); on a GPU raise it (environment variable ``PPP_JAX_CHUNK``).
CHUNK = env_int("PPP_JAX_CHUNK", 4)
#: A batch's last chunk, when it has at most this many queries, runs one query per call instead of
#: padded: on a CPU a padded lane costs about as much as a real one. On a GPU, where lanes are
#: cheap, lower it to 1 (``PPP_JAX_REMAINDER_ALONE``). 2: with the redesigned kernels a chunk of 4
#: costs about 2.1 single calls (below), so 3 queries run padded, 2 alone.
REMAINDER_ALONE = env_int("PPP_JAX_REMAINDER_ALONE", 2)
#: Queries per vmapped call in a long batch (``PPP_JAX_BIG_CHUNK``; 0 or at most CHUNK: never): a bucket of
#: at least this many queries runs in chunks of this size first (the rest as above). On one CPU core,
#: over the chunk sample's real queries sorted by difficulty (``benchmarks/sweep.py --chunks``, load
#: 0.5-5), CPU ms a query in chunks of 1 / 4 / 8 / 16: IsPushable 0.67-0.94 / 0.34-0.46 / 0.31-0.33 /
#: 0.29-0.30, contacts 0.86-0.96 / 0.44-0.53 / 0.40-0.46 / 0.38-0.43: a chunk of 8 costs about 3.7
#: single calls. (16 is a little cheaper still; 8 keeps a short batch's padding small.)
BIG_CHUNK = env_int("PPP_JAX_BIG_CHUNK", 8)
#: Smallest table sizes (footprint cells, boundary walk, ports): 1x1 shapes (4 ports, a walk of 8)
#: get their own small kernel (the port planes and the search scale with ports^2); 1x2 to 2x2
#: shapes, bars and small L/T shapes share one.
MIN_SIZES = (8, 8, 4)

#: Kernel calls in flight per device: the host prepares and unpacks neighbours while they run.
DEPTH = 2
T = TypeVar("T")

#: How many times each kernel was traced (compiled), by ``(kernel name, *sizes)``; tests read it.
TRACES: Counter[tuple] = Counter()


def traces(name: str) -> int:
    """Traces of kernel ``name`` over all its sizes."""
    return sum(v for k, v in TRACES.items() if k[0] == name)


class KernelTraces(Mapping):
    """One kernel's share of :data:`TRACES`, keyed by its sizes (0 for sizes never traced)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __getitem__(self, sizes: tuple) -> int:
        return TRACES[(self.name, *sizes)]

    def __iter__(self) -> Iterator[tuple]:
        return (k[1:] for k in list(TRACES) if k[0] == self.name)

    def __len__(self) -> int:
        return sum(1 for _ in self)


def jit_kernel(name: str, fn: Callable, *, vmapped: bool = False, static_argnames: Sequence[str] = (),
               sizes: Callable[..., tuple] | None = None) -> Callable:
    """``fn`` jitted (vmapped over the leading axis of every argument when ``vmapped``).

    Each trace adds one to ``TRACES[(name, *sizes(*args, **kwargs))]`` (the arguments as traced:
    one query's when vmapped). The settings of :func:`~.config.configure` apply before the first call.
    """
    def traced(*args, **kwargs):
        TRACES[(name, *(sizes(*args, **kwargs) if sizes else ()))] += 1
        return fn(*args, **kwargs)

    compiled = jax.jit(jax.vmap(traced) if vmapped else traced, static_argnames=tuple(static_argnames))

    def call(*args, **kwargs):
        ensure_configured()
        return compiled(*args, **kwargs)

    return call


@dataclass(frozen=True)
class Bucket:
    """Padded grid size and table sizes shared by every query of one compiled call."""

    height: int
    width: int
    sizes: tuple[int, int, int]
    margin: int  # obstacle labels are padded by this much (a power of two, at least MIN_MARGIN)


#: Smallest label margin: every shape within 3 cells of its anchor shares one compiled kernel.
MIN_MARGIN = 4


def bucket_of(query: PushQuery) -> Bucket:
    return _bucket(query.obstacles.shape, query.shape)


@lru_cache(maxsize=1024)
def _bucket(grid_shape: tuple[int, int], shape: Shape) -> Bucket:
    h, w = grid_bucket(*grid_shape)
    t = shape_tables(shape)
    sizes = tuple(max(a, b) for a, b in zip(t.sizes, MIN_SIZES, strict=True))
    return Bucket(h, w, sizes, max(MIN_MARGIN, 1 << (t.margin - 1).bit_length()))


def group(queries: Sequence[PushQuery]) -> dict[Bucket, list[int]]:
    """Query indices by bucket, in order."""
    out: dict[Bucket, list[int]] = defaultdict(list)
    for i, q in enumerate(queries):
        out[bucket_of(q)].append(i)
    return dict(out)


def _cell(cell, default=(0, 0)) -> tuple[int, int]:
    return default if cell is None else (int(cell[0]), int(cell[1]))


def pack(grids: Sequence[tuple[np.ndarray, Shape]], bucket: Bucket, size: int) -> dict[str, np.ndarray]:
    """Stack ``(grid, shape)`` pairs (grids at most the bucket's size, padded with walls) into the
    inputs of :func:`~.ports.port_planes` (:class:`~.tables.PortTables` fields), ``size`` rows: the
    rows past ``len(grids)`` (padding lanes) are all walls with the first row's shape."""
    obst, labels = obstacle_labels([g for g, _ in grids], bucket.height, bucket.width, bucket.margin, size)
    shapes = [shape for _, shape in grids]
    tables = table_stack(bucket.sizes).rows(shapes + [shapes[0]] * (size - len(shapes)))
    return {"obst": obst, "labels": labels, **tables}


def pack_queries(queries: Sequence[PushQuery], planes: Sequence[PortPlanes], bucket: Bucket, size: int,
                 keys: Sequence[str]) -> dict:
    """Stack ``queries`` with their port planes (padded to ``size`` with copies of the first) into the
    search kernels' inputs named by ``keys``: ``planes`` (a :class:`~.ports.PortPlanes`), ``search``
    (a :class:`~.tables.SearchTables`: padded grids and shape tables) and query fields."""
    pad = size - len(queries)
    rows, planes = (list(x) + [x[0]] * pad for x in (queries, planes))

    def search() -> SearchTables:
        obst = padded_grids([q.obstacles for q in queries], bucket.height, bucket.width, size=size)
        t = table_stack(bucket.sizes).rows([q.shape for q in rows])
        return SearchTables(obst, t["foot"], t["foot_mask"], t["port_off"], t["port_slot"])

    fields: dict[str, Callable[[], object]] = {
        "planes": lambda: PortPlanes(*(a[None] for a in planes[0])) if size == 1 else PortPlanes(
            *(np.stack(a) for a in zip(*planes, strict=True))),
        "search": search,
        "start": lambda: np.array([q.start for q in rows], np.int32),
        "goal": lambda: np.array([q.goal for q in rows], np.int32),
        "robot": lambda: np.array([_cell(q.robot_start, (-1, -1)) for q in rows], np.int32),
        "robot_goal": lambda: np.array([_cell(q.robot_goal, (-1, -1)) for q in rows], np.int32),
        "goal_known": lambda: np.array([q.robot_goal is not None for q in rows], bool),
        "robot_known": lambda: np.array([q.robot_start is not None for q in rows], bool),
    }
    return {k: fields[k]() for k in keys}


TABLE_KEYS = PortTables._fields


class GraphCache:
    """Least-recently-used port planes (:class:`~.ports.PortPlanes` of NumPy arrays) by
    ``(bucket, shape, grid size, grid bytes)``: the queries of a precedence batch share a few grids
    (walls plus one frozen partner), and later batches of a planner run meet the same grids again."""

    def __init__(self, maxsize: int) -> None:
        self.maxsize = maxsize
        self.hits = self.misses = 0
        self._entries: OrderedDict[tuple, PortPlanes] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: tuple) -> bool:
        return key in self._entries

    def get(self, key: tuple) -> PortPlanes | None:
        planes = self._entries.get(key)
        if planes is None:
            self.misses += 1
            return None
        self.hits += 1
        self._entries.move_to_end(key)
        return planes

    def put(self, key: tuple, planes: PortPlanes) -> None:
        self._entries[key] = planes
        self._entries.move_to_end(key)
        while len(self._entries) > self.maxsize:
            self._entries.popitem(last=False)

    def clear(self) -> None:
        self._entries.clear()
        self.hits = self.misses = 0

    @property
    def nbytes(self) -> int:
        """Bytes held by the cached planes and their keys' grids."""
        return sum(len(key[-1]) + sum(a.nbytes for a in planes) for key, planes in self._entries.items())


#: Port graphs kept between calls (``PPP_JAX_GRAPH_CACHE`` entries; with its key's grid an entry
#: is 3 KiB for 1x1 shapes at 32x32, 30 KiB for 8 ports at 48x48, 42 KiB at 64x64).
GRAPHS = GraphCache(env_int("PPP_JAX_GRAPH_CACHE", 256))


def clear_grid_caches() -> None:
    """Forget every per-grid result (the port graphs), e.g. to time new grids."""
    GRAPHS.clear()


#: Distinct port graphs per vmapped build call: no ``while_loop``, so lanes cost no waiting.
GRAPH_CHUNK = env_int("PPP_JAX_GRAPH_CHUNK", 8)


def port_graphs(queries: Sequence[PushQuery], bucket: Bucket, cached: dict) -> list[PortPlanes]:
    """The :class:`~.ports.PortPlanes` of each query: from :data:`GRAPHS`, the missing ones built
    once per distinct ``(grid, shape)``, vmapped in chunks of :func:`graph_chunk_sizes`."""
    keys = [(bucket, q.shape, q.obstacles.shape, q.obstacles.tobytes()) for q in queries]
    found: dict[tuple, PortPlanes | None] = {}  # held here: building the rest may evict them
    todo: list[int] = []
    for i, key in enumerate(keys):
        if key not in found:
            found[key] = GRAPHS.get(key)
            if found[key] is None:
                todo.append(i)
    chunks = cut(todo, graph_chunk_sizes(len(todo)))

    def launch(chunk, device):
        size, part = chunk
        packed = pack([(queries[i].obstacles, queries[i].shape) for i in part], bucket, size)
        fn = _compiled("port_graph", lambda *t: ports.port_planes(PortTables(*t)), size, cached)
        return fn(*(placed(packed[k], device) for k in TABLE_KEYS))

    for (size, part), out in pipelined(chunks, launch):
        for j, i in enumerate(part):  # copies: an entry must not hold its whole chunk alive
            found[keys[i]] = PortPlanes(*(a[j] if size == 1 else np.array(a[j]) for a in out))
            GRAPHS.put(keys[i], found[keys[i]])
    return [found[key] for key in keys]


def pipelined(items: Iterable[T], launch: Callable[[T, jax.Device], object]) -> Iterator[tuple[T, object]]:
    """``(item, launch(item, device))`` in order, round-robin over the local devices.

    JAX dispatch is asynchronous, so up to :data:`DEPTH` calls per device are in flight while the
    host packs the next inputs; results are fetched to NumPy (one transfer per call) in order.
    On a CPU each device is one core (see ``PPP_JAX_DEVICES``), so independent queries run side by
    side without a vmapped ``while_loop`` making them wait for each other.
    """
    ensure_configured()  # before JAX's first computation fixes the device count
    devices = jax.local_devices()
    pending: deque = deque()
    for k, item in enumerate(items):
        pending.append((item, launch(item, devices[k % len(devices)])))
        if len(pending) > DEPTH * len(devices):
            done, out = pending.popleft()
            yield done, fetched(out)
    while pending:
        done, out = pending.popleft()
        yield done, fetched(out)


def fetched(out):
    """``out`` (a pytree of arrays) as NumPy: ``np.asarray`` of each leaf, which waits for it.
    ``jax.device_get`` does the same with 40 microseconds more per call (its tree and async copies)."""
    if isinstance(out, tuple) and all(isinstance(x, jax.Array) for x in out):  # a NamedTuple keeps its type
        arrays = [np.asarray(x) for x in out]
        return type(out)(*arrays) if hasattr(out, "_fields") else tuple(arrays)
    if isinstance(out, jax.Array):
        return np.asarray(out)
    return jax.tree_util.tree_map(np.asarray, out)


def run_batched(name: str, kernel: Callable, keys: Sequence[str], queries: Sequence[PushQuery],
                cached: dict) -> list:
    """Apply ``kernel`` (one query's function of the inputs named by ``keys``, see
    :func:`pack_queries`) to every query, batched: the port planes come from :func:`port_graphs`
    (once per distinct grid), the kernel only searches.

    Returns one result (a tuple of NumPy arrays, or one array) per query, in order.
    """
    results: list = [None] * len(queries)
    planes: dict[int, PortPlanes] = {}
    chunks = []
    for bucket, idx in group(queries).items():
        planes.update(zip(idx, port_graphs([queries[i] for i in idx], bucket, cached), strict=True))
        # similar queries side by side: a vmapped while_loop runs as long as its slowest member
        idx = sorted(idx, key=lambda i: _difficulty(queries[i]))
        chunks += [(bucket, size, part) for size, part in cut(idx, chunk_sizes(len(idx)))]

    def launch(chunk, device):
        bucket, size, part = chunk
        packed = pack_queries([queries[i] for i in part], [planes[i] for i in part], bucket, size, keys)
        return _compiled(name, kernel, size, cached)(*(placed(packed[k], device) for k in keys))

    for (_, _, part), out in pipelined(chunks, launch):
        for j, i in enumerate(part):
            results[i] = tuple(o[j] for o in out) if isinstance(out, tuple) else out[j]
    return results


def placed(array, device: jax.Device):
    """``array`` (or a tuple of arrays) on ``device``; with one device the jitted call takes NumPy
    itself (a ``device_put`` of every array cost more)."""
    return array if len(jax.local_devices()) == 1 else jax.device_put(array, device)


def cut(idx: list[int], sizes: list[int]) -> list[tuple[int, list[int]]]:
    """``(size, indices)`` chunks of ``idx`` by :func:`chunk_sizes` (a chunk's last may be short)."""
    out, lo = [], 0
    for size in sizes:
        out.append((size, idx[lo : lo + size]))
        lo += size
    return out


def graph_chunk_sizes(count: int) -> list[int]:
    """The vmapped chunk sizes that build ``count`` port graphs: chunks of :data:`GRAPH_CHUNK`, the
    rest in one chunk of the next power of two (at most GRAPH_CHUNK). The build has no
    ``while_loop``, so a lane costs its share of the call alone, and a call's fixed cost is most of
    a small chunk's (CPU ms a call at 32x32, chunks of 1 / 2 / 4 / 8: 0.39 / 0.37 / 0.60 / 0.94):
    so 2 graphs run as one chunk of 2, 3 as a chunk of 4. Sizes 1, 2, 4, 8: a sweep compiles the
    build at most four times per bucket."""
    sizes = [GRAPH_CHUNK] * (count // GRAPH_CHUNK)
    rest = count % GRAPH_CHUNK
    return sizes + ([min(1 << (rest - 1).bit_length(), GRAPH_CHUNK)] if rest else [])


def chunk_sizes(count: int, big: int = BIG_CHUNK, chunk: int = CHUNK) -> list[int]:
    """The vmapped chunk sizes (one of 1, ``chunk``, ``big``) that run ``count`` queries of one
    bucket, in order; a chunk may hold fewer queries than its size (padded). Few fixed sizes: a sweep
    compiles each kernel at most three times per bucket."""
    big = big if big > chunk and count >= big else 0
    sizes = [big] * (count // big) if big else []
    rest = count - sum(sizes)
    alone = rest % chunk if rest % chunk <= REMAINDER_ALONE else 0
    return sizes + [chunk] * -(-(rest - alone) // chunk) + [1] * alone


def _difficulty(query: PushQuery) -> int:
    """A cheap proxy of how many search rounds a query needs: the start-goal distance."""
    return abs(query.start[0] - query.goal[0]) + abs(query.start[1] - query.goal[1])


def _compiled(name: str, kernel: Callable, size: int, cached: dict) -> Callable:
    key = (name, size)
    if key not in cached:
        cached[key] = _jit_sized(name, kernel, size)
    return cached[key]


def _jit_sized(name: str, one: Callable, size: int) -> Callable:
    """``one`` (a function of one query's arrays) jitted over a leading axis of ``size``: vmapped,
    or called on the only row when ``size`` is 1 (no vmap of a single lane)."""
    if size == 1:
        def single(*args):
            out = one(*jax.tree_util.tree_map(lambda a: a[0], args))
            return jax.tree_util.tree_map(lambda x: jnp.expand_dims(x, 0), out)

        return jit_kernel(name, single, sizes=lambda *a: (1, *_shapes(a)))
    return jit_kernel(name, one, vmapped=True, sizes=lambda *a: (size, *_shapes(a)))


def _shapes(args) -> tuple:
    """The shapes of every array in ``args``: a trace's key tells its grid and table sizes apart."""
    return tuple(x.shape for x in jax.tree_util.tree_leaves(args))
