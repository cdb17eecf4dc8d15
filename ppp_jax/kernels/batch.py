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

#: Queries per port-search call (``PPP_JAX_SEARCH_CAPACITY``): a batch is cut into calls of at most
#: this many queries, which the kernel searches one after another in a ``fori_loop`` whose trip
#: count is data. So one program serves every batch length: a short batch costs its own queries
#: (no padded lane is searched) and no query waits for a slower one, as lanes of a vmapped
#: ``while_loop`` do. Measured on the default sweep's IsPushable queries (one core, 32x32): 0.011-0.014
#: ms a query in calls of 32 against 0.034 in vmapped chunks of 8 and 0.09 one query a call.
SEARCH_CAPACITY = env_int("PPP_JAX_SEARCH_CAPACITY", 32)
#: Port graphs per vmapped build call (``PPP_JAX_GRAPH_LANES``), fixed: the build has no
#: ``while_loop``, and a call of 2 lanes costs about one of 1 (the call's fixed cost is most of it).
GRAPH_LANES = env_int("PPP_JAX_GRAPH_LANES", 2)
#: The smallest shape tables (footprint cells, boundary walk, ports): every shape within them (1x1 and
#: 2x2 squares, bars, small L and T shapes) shares one compiled program per grid bucket; a larger
#: shape's tables double the sizes it overflows (another program, only when such a shape occurs).
MIN_SIZES = (8, 16, 8)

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

    traced.__name__ = traced.__qualname__ = name  # JAX's compile logs and events name the kernel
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


#: Smallest label margin: every shape within 7 cells of its anchor (all that fit :data:`MIN_SIZES`
#: with their anchor in their bounding box) shares one compiled kernel.
MIN_MARGIN = 8


def bucket_of(query: PushQuery) -> Bucket:
    return _bucket(query.obstacles.shape, query.shape)


@lru_cache(maxsize=1024)
def _bucket(grid_shape: tuple[int, int], shape: Shape) -> Bucket:
    h, w = grid_bucket(*grid_shape)
    t = shape_tables(shape)  # sizes already powers of two
    sizes = tuple(max(n, m) for n, m in zip(t.sizes, MIN_SIZES, strict=True))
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


def pack_call(queries: Sequence[PushQuery], graph_keys: Sequence[tuple], graphs: Mapping[tuple, PortPlanes],
              bucket: Bucket, keys: Sequence[str], capacity: int, fixed: Mapping[str, object] | None = None) -> dict:
    """The inputs of one looped search call (:func:`looped`) named by ``keys``, every array with a
    leading axis of ``capacity`` (rows past the call's queries or graphs are never read).

    Per distinct port graph of the call (``graph_keys[i]`` is query i's, ``graphs`` their planes):
    ``planes`` (a :class:`~.ports.PortPlanes`) and ``search`` (a :class:`~.tables.SearchTables`: the
    padded grid and the shape tables); per query its fields (``start``, ``goal``, ...); then
    ``graph_of`` (each query's graph row) and ``n`` (the number of queries). ``fixed`` overrides
    query fields with one value for every query (``first_only``, the known flags)."""
    distinct = list(dict.fromkeys(graph_keys))
    row = {key: k for k, key in enumerate(distinct)}
    firsts = {}
    for q, key in zip(queries, graph_keys, strict=True):
        firsts.setdefault(key, q)
    reps = [firsts[key] for key in distinct]  # a query of each graph: its grid and shape

    def stacked(arrays: Sequence[np.ndarray]) -> np.ndarray:
        out = np.zeros((capacity, *arrays[0].shape), arrays[0].dtype)
        out[: len(arrays)] = arrays
        return out

    def planes() -> PortPlanes:
        return PortPlanes(*(stacked(a) for a in zip(*(graphs[key] for key in distinct), strict=True)))

    def search() -> SearchTables:
        obst = padded_grids([q.obstacles for q in reps], bucket.height, bucket.width, size=capacity)
        t = table_stack(bucket.sizes).rows([q.shape for q in reps] + [reps[0].shape] * (capacity - len(reps)))
        return SearchTables(obst, t["foot"], t["foot_mask"], t["port_off"], t["port_slot"])

    def field(values: list, dtype) -> np.ndarray:
        out = np.zeros((capacity, *np.shape(values[0])), dtype)
        out[: len(values)] = values
        return out

    fields: dict[str, Callable[[], object]] = {
        "planes": planes,
        "search": search,
        "start": lambda: field([q.start for q in queries], np.int32),
        "goal": lambda: field([q.goal for q in queries], np.int32),
        "robot": lambda: field([_cell(q.robot_start, (-1, -1)) for q in queries], np.int32),
        "robot_goal": lambda: field([_cell(q.robot_goal, (-1, -1)) for q in queries], np.int32),
        "goal_known": lambda: field([q.robot_goal is not None for q in queries], bool),
        "robot_known": lambda: field([q.robot_start is not None for q in queries], bool),
        "graph_of": lambda: field([row[key] for key in graph_keys], np.int32),
        "n": lambda: np.int32(len(queries)),
    }
    for k, value in (fixed or {}).items():
        fields[k] = lambda value=value: np.full(capacity, value)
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


def graph_key(query: PushQuery, bucket: Bucket) -> tuple:
    """The :data:`GRAPHS` key of a query's port graph: its bucket, shape and unpadded grid."""
    return (bucket, query.shape, query.obstacles.shape, query.obstacles.tobytes())


def port_graphs(queries: Sequence[PushQuery], bucket: Bucket, cached: dict) -> tuple[list[tuple], dict[tuple, PortPlanes]]:
    """Each query's port-graph key (:func:`graph_key`) and the :class:`~.ports.PortPlanes` of each
    distinct key: from :data:`GRAPHS`, the missing ones built once per distinct ``(grid, shape)``,
    :data:`GRAPH_LANES` to a vmapped call (the last call's spare lanes all walls)."""
    keys = [graph_key(q, bucket) for q in queries]
    found: dict[tuple, PortPlanes | None] = {}  # held here: building the rest may evict them
    todo: list[int] = []
    for i, key in enumerate(keys):
        if key not in found:
            found[key] = GRAPHS.get(key)
            if found[key] is None:
                todo.append(i)
    lanes = GRAPH_LANES
    fn = _compiled("port_graph", lambda *t: ports.port_planes(PortTables(*t)), cached, vmapped=True)

    def launch(part, device):
        packed = pack([(queries[i].obstacles, queries[i].shape) for i in part], bucket, lanes)
        return fn(*(placed(packed[k], device) for k in TABLE_KEYS))

    for part, out in pipelined([todo[lo : lo + lanes] for lo in range(0, len(todo), lanes)], launch):
        for j, i in enumerate(part):  # copies: an entry must not hold its whole call alive
            found[keys[i]] = PortPlanes(*(np.array(a[j]) for a in out))
            GRAPHS.put(keys[i], found[keys[i]])
    return keys, found  # type: ignore[return-value]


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


def run_batched(name: str, kernel: Callable, graph_inputs: Sequence[str], query_inputs: Sequence[str],
                queries: Sequence[PushQuery], cached: dict, fixed: Mapping[str, object] | None = None) -> list:
    """Apply ``kernel`` (one query's function of the inputs named by ``graph_inputs``, then
    ``query_inputs``; see :func:`pack_call`) to every query: the port planes come from
    :func:`port_graphs` (once per distinct grid), the kernel only searches, :data:`SEARCH_CAPACITY`
    queries a call, one after another (:func:`looped`): one program per grid bucket, whatever the
    batch's length. ``fixed``: query fields with one value for every query (see :func:`pack_call`).

    Returns one result (a tuple of NumPy arrays, or one array) per query, in order.
    """
    results: list = [None] * len(queries)
    keys = (*graph_inputs, *query_inputs, "graph_of", "n")
    fn = _compiled(name, looped(kernel, len(graph_inputs)), cached)
    calls = []
    graph_of: dict[int, tuple] = {}  # query index -> its port graph's key
    capacity = SEARCH_CAPACITY
    for bucket, idx in group(queries).items():
        graph_keys, graphs = port_graphs([queries[i] for i in idx], bucket, cached)
        graph_of.update(zip(idx, graph_keys, strict=True))
        calls += [(bucket, graphs, idx[lo : lo + capacity]) for lo in range(0, len(idx), capacity)]

    def launch(call, device):
        bucket, graphs, part = call
        packed = pack_call([queries[i] for i in part], [graph_of[i] for i in part], graphs, bucket, keys, capacity,
                           fixed)
        return fn(*(placed(packed[k], device) for k in keys))

    for (_, _, part), out in pipelined(calls, launch):
        for j, i in enumerate(part):
            results[i] = tuple(o[j] for o in out) if isinstance(out, tuple) else out[j]
    return results


def looped(one: Callable, n_graph: int) -> Callable:
    """``one`` (a function of one query's arrays: its port graph's ``n_graph`` inputs, then its own)
    over a call's queries: ``f(*graph_inputs, *query_inputs, graph_of, n)``, every input with a
    leading axis of the call's capacity; query ``i < n`` reads graph row ``graph_of[i]``. A
    ``fori_loop`` whose trip count is data runs the queries one after another, so one program
    serves every call length; rows past ``n`` of the outputs are zeros."""

    def kernel(*args):
        *inputs, graph_of, n = args
        graph_in, query_in = inputs[:n_graph], inputs[n_graph:]

        def at(i):
            g = graph_of[i]
            return (*(jax.tree_util.tree_map(lambda a: a[g], x) for x in graph_in),
                    *(jax.tree_util.tree_map(lambda a: a[i], x) for x in query_in))

        shapes = jax.eval_shape(one, *at(0))
        init = jax.tree_util.tree_map(lambda s: jnp.zeros((graph_of.shape[0], *s.shape), s.dtype), shapes)

        def body(i, out):
            return jax.tree_util.tree_map(lambda o, r: o.at[i].set(r), out, one(*at(i)))

        return jax.lax.fori_loop(0, n, body, init)

    return kernel


def placed(array, device: jax.Device):
    """``array`` (or a tuple of arrays) on ``device``; with one device the jitted call takes NumPy
    itself (a ``device_put`` of every array cost more)."""
    return array if len(jax.local_devices()) == 1 else jax.device_put(array, device)


def _compiled(name: str, kernel: Callable, cached: dict, vmapped: bool = False) -> Callable:
    """The one jitted ``kernel`` of ``name`` (per backend instance; jit itself keys its programs by
    the inputs' shapes, counted in :data:`TRACES` by :func:`_shapes`)."""
    if name not in cached:
        cached[name] = jit_kernel(name, kernel, vmapped=vmapped, sizes=lambda *a: _shapes(a))
    return cached[name]


def _shapes(args) -> tuple:
    """The shapes of every array in ``args``: a trace's key tells its grid and table sizes apart."""
    return tuple(np.shape(x) for x in jax.tree_util.tree_leaves(args))
