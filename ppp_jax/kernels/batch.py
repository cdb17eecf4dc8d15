"""The one kernel dispatch: the only place that jits, vmaps, pads, loops and pipelines.

:func:`jit_kernel` compiles every kernel of the package (ports, cost maps, the tabletop tables),
counting its traces in the one :data:`TRACES` counter and applying :func:`~.config.configure`'s
settings before the first call. Port-graph queries run in two phases: :func:`port_graphs` builds
the graph record (:class:`~.ports.Layout`) once per distinct ``(grid, shape)`` (vmapped over a fixed
pair of lanes, no ``while_loop``) and keeps it in the :data:`GRAPHS` cache for later calls; then
:func:`search_ports` answers IsPushable and the contacts, a call's queries searched one after
another by one looped program (:func:`looped`).

Grids are padded with walls up to multiples of :data:`~ppp_jax.port_tables.GRID_QUANTUM`, shape tables to size
classes (:data:`MIN_SIZES`), and calls to fixed capacities whose use is data (the query count), so
a sweep compiles each kernel once per grid bucket (see docs/kernels.md, "Cold start"). Results
return to NumPy once per call, one array each.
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

from ..port_tables import PortTables, grid_bucket, obstacle_labels, shape_tables, table_stack
from ..queries import PushQuery
from ..world import Shape
from . import bits, ports
from .config import ensure_configured, env_int

#: Queries per port-search call (``PPP_JAX_SEARCH_CAPACITY``): a batch is cut into calls of at most
#: this many queries, which the kernel searches one after another in a ``fori_loop`` whose trip
#: count is data. So one program serves every batch length: a short batch costs its own queries
#: (no padded lane is searched) and no query waits for a slower one, as lanes of a vmapped
#: ``while_loop`` do. Measured on the default sweep's IsPushable queries (one core, 32x32): 0.011-0.014
#: ms a query in calls of 32 against 0.034 in vmapped chunks of 8 and 0.09 one query a call.
SEARCH_CAPACITY = env_int("PPP_JAX_SEARCH_CAPACITY", 32)
#: Distinct port graphs per search call (``PPP_JAX_GRAPH_CAPACITY``): a call's graph records are
#: sent whole (10 KiB each at 32x32), so a call of one query sends 8, not 32.
GRAPH_CAPACITY = env_int("PPP_JAX_GRAPH_CAPACITY", 8)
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


def jit_kernel(
    name: str,
    fn: Callable,
    *,
    vmapped: bool = False,
    static_argnames: Sequence[str] = (),
    sizes: Callable[..., tuple] | None = None,
) -> Callable:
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


def pack(grids: Sequence[tuple[np.ndarray, Shape]], bucket: Bucket, size: int) -> dict[str, np.ndarray]:
    """Stack ``(grid, shape)`` pairs (grids at most the bucket's size, padded with walls) into the
    inputs of :func:`~.ports.port_planes` (:class:`~ppp_jax.port_tables.PortTables` fields), ``size`` rows: the
    rows past ``len(grids)`` (padding lanes) are all walls with the first row's shape."""
    obst, labels = obstacle_labels([g for g, _ in grids], bucket.height, bucket.width, bucket.margin, size)
    shapes = [shape for _, shape in grids]
    tables = table_stack(bucket.sizes).rows(shapes + [shapes[0]] * (size - len(shapes)))
    return {"obst": obst, "labels": labels, **tables}


def layout_of(bucket: Bucket) -> ports.Layout:
    """The graph-record layout of a bucket (static: part of its compiled programs)."""
    return ports.Layout(bucket.height, bits.n_words(bucket.width), bucket.sizes[0], bucket.sizes[2])


def query_rows(
    queries: Sequence[PushQuery], graph_rows: Sequence[int], first_only: bool, capacity: int
) -> np.ndarray:
    """``(capacity, 12) int32``: one row per query (:data:`~.ports.QUERY_COLUMNS`), zeros past them.
    IsPushable (``first_only``) ignores the robot's cells."""
    out = np.zeros((capacity, len(ports.QUERY_COLUMNS)), np.int32)
    for k, (q, g) in enumerate(zip(queries, graph_rows, strict=True)):
        robot = (-1, -1) if first_only or q.robot_start is None else q.robot_start
        robot_goal = (-1, -1) if first_only or q.robot_goal is None else q.robot_goal
        out[k] = (
            g,
            *q.start,
            *q.goal,
            *robot,
            *robot_goal,
            not first_only and q.robot_goal is not None,
            not first_only and q.robot_start is not None,
            first_only,
        )
    return out


TABLE_KEYS = PortTables._fields


class GraphCache:
    """Least-recently-used graph records (NumPy, :class:`~.ports.Layout`) by ``(bucket, shape, grid
    size, grid bytes)``: the queries of a precedence batch share a few grids (walls plus one frozen
    partner), and later batches of a planner run meet the same grids again."""

    def __init__(self, maxsize: int) -> None:
        self.maxsize = maxsize
        self.hits = self.misses = 0
        self._entries: OrderedDict[tuple, np.ndarray] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: tuple) -> bool:
        return key in self._entries

    def get(self, key: tuple) -> np.ndarray | None:
        record = self._entries.get(key)
        if record is None:
            self.misses += 1
            return None
        self.hits += 1
        self._entries.move_to_end(key)
        return record

    def put(self, key: tuple, record: np.ndarray) -> None:
        self._entries[key] = record
        self._entries.move_to_end(key)
        while len(self._entries) > self.maxsize:
            self._entries.popitem(last=False)

    def clear(self) -> None:
        self._entries.clear()
        self.hits = self.misses = 0

    @property
    def nbytes(self) -> int:
        """Bytes held by the cached records and their keys' grids."""
        return sum(len(key[-1]) + np.asarray(record).nbytes for key, record in self._entries.items())


#: Port graphs kept between calls (``PPP_JAX_GRAPH_CACHE`` entries; with its key's grid an entry
#: is about 10 KiB at 32x32 (8 ports), 37 KiB at 64x64).
GRAPHS = GraphCache(env_int("PPP_JAX_GRAPH_CACHE", 256))


def clear_grid_caches() -> None:
    """Forget every per-grid result (the port graphs), e.g. to time new grids."""
    GRAPHS.clear()


def graph_key(query: PushQuery, bucket: Bucket) -> tuple:
    """The :data:`GRAPHS` key of a query's port graph: its bucket, shape and unpadded grid."""
    return (bucket, query.shape, query.obstacles.shape, query.obstacles.tobytes())


def port_graphs(
    queries: Sequence[PushQuery], bucket: Bucket, cached: dict
) -> tuple[list[tuple], dict[tuple, np.ndarray]]:
    """Each query's port-graph key (:func:`graph_key`) and the graph record (:class:`~.ports.Layout`)
    of each distinct key: from :data:`GRAPHS`, the missing ones built once per distinct ``(grid,
    shape)``, :data:`GRAPH_LANES` to a vmapped call (the last call's spare lanes all walls)."""
    keys = [graph_key(q, bucket) for q in queries]
    found: dict[tuple, np.ndarray | None] = {}  # held here: building the rest may evict them
    todo: list[int] = []
    for i, key in enumerate(keys):
        if key not in found:
            found[key] = GRAPHS.get(key)
            if found[key] is None:
                todo.append(i)
    lanes = GRAPH_LANES
    fn = _compiled("port_graph", lambda *t: ports.graph_record(PortTables(*t)), cached, vmapped=True)

    def launch(part, device):
        packed = pack([(queries[i].obstacles, queries[i].shape) for i in part], bucket, lanes)
        return fn(*(placed(packed[k], device) for k in TABLE_KEYS))

    for part, out in pipelined([todo[lo : lo + lanes] for lo in range(0, len(todo), lanes)], launch):
        for j, i in enumerate(part):  # copies: an entry must not hold its whole call alive
            found[keys[i]] = out[j].copy()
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


def search_ports(queries: Sequence[PushQuery], first_only: bool, cached: dict) -> list[np.ndarray]:
    """The port search (:func:`~.ports.search_row`) of every query: ``(2 + P,) int8`` each, in
    order (pushable, robot_ok, the ports at the goal). The graph records come from
    :func:`port_graphs` (once per distinct grid); each call holds at most :data:`SEARCH_CAPACITY`
    queries on at most :data:`GRAPH_CAPACITY` graphs and searches them one after another
    (:func:`looped`): one program per grid bucket, whatever the batch."""
    results: list = [None] * len(queries)
    fn = _compiled("port_search", looped(ports.search_row), cached, static_argnames=("layout",))
    for bucket, idx in group(queries).items():
        keys, records = port_graphs([queries[i] for i in idx], bucket, cached)
        layout = layout_of(bucket)

        def launch(call, device, records=records, layout=layout):
            part, rows = call
            # rows past the call's graphs are never read: empty, not zeros (a fresh 77 KiB of zeros
            # cost 60 us a call, half of a one-query call's host work)
            table = np.empty((GRAPH_CAPACITY, layout.size), np.uint32)
            table[: len(rows)] = [records[key] for key in rows]
            q = query_rows(
                [queries[i] for i, _ in part], [rows[key] for _, key in part], first_only, SEARCH_CAPACITY
            )
            return fn(placed(table, device), placed(q, device), np.int32(len(part)), layout=layout)

        for (part, _), out in pipelined(search_calls(list(zip(idx, keys, strict=True))), launch):
            for j, (i, _) in enumerate(part):
                results[i] = out[j]
    return results


def search_calls(asked: list[tuple[int, tuple]]) -> list[tuple[list[tuple[int, tuple]], dict[tuple, int]]]:
    """``(query index, graph key)`` pairs cut, in order, into calls of at most :data:`SEARCH_CAPACITY`
    queries on at most :data:`GRAPH_CAPACITY` distinct graphs: ``(part, rows)``, ``rows`` giving
    each graph of the call its record row."""
    calls: list = []
    part: list[tuple[int, tuple]] = []
    rows: dict[tuple, int] = {}
    for i, key in asked:
        if len(part) == SEARCH_CAPACITY or (key not in rows and len(rows) == GRAPH_CAPACITY):
            calls.append((part, rows))
            part, rows = [], {}
        part.append((i, key))
        rows.setdefault(key, len(rows))
    return [*calls, (part, rows)] if part else calls


def looped(one: Callable) -> Callable:
    """``one(record, query_row, layout)`` (one query on its graph record) over a call:
    ``f(records (G, L), queries (Q, C), n, layout=...)``: a ``fori_loop`` whose trip count ``n``
    is data runs query rows ``0..n-1`` one after another (row ``i`` reads record ``queries[i, 0]``),
    so one program serves every call length; output rows past ``n`` are zeros."""

    def kernel(records, queries, n, *, layout):
        shape = jax.eval_shape(lambda r, q: one(r, q, layout), records[0], queries[0])
        init = jnp.zeros((queries.shape[0], *shape.shape), shape.dtype)

        def body(i, out):
            return out.at[i].set(one(records[queries[i, 0]], queries[i], layout))

        return jax.lax.fori_loop(0, n, body, init)

    return kernel


def placed(array, device: jax.Device):
    """``array`` (or a tuple of arrays) on ``device``; with one device the jitted call takes NumPy
    itself (a ``device_put`` of every array cost more)."""
    return array if len(jax.local_devices()) == 1 else jax.device_put(array, device)


def _compiled(
    name: str, kernel: Callable, cached: dict, vmapped: bool = False, static_argnames: Sequence[str] = ()
) -> Callable:
    """The one jitted ``kernel`` of ``name`` (per backend instance; jit itself keys its programs by
    the inputs' shapes and static arguments, counted in :data:`TRACES` by :func:`_shapes`)."""
    if name not in cached:
        cached[name] = jit_kernel(
            name,
            kernel,
            vmapped=vmapped,
            static_argnames=static_argnames,
            sizes=lambda *a, **kw: (*_shapes(a), *kw.values()),
        )
    return cached[name]


def _shapes(args) -> tuple:
    """The shapes of every array in ``args``: a trace's key tells its grid and table sizes apart."""
    return tuple(np.shape(x) for x in jax.tree_util.tree_leaves(args))
