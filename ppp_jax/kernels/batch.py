"""The one kernel dispatch: the only place that jits, vmaps, pads, chunks and pipelines.

:func:`jit_kernel` compiles every kernel of the package (ports, cost maps, the tabletop tables),
counting its traces in the one :data:`TRACES` counter and applying :func:`~.config.configure`'s
settings before the first call. :func:`run_batched` packs port-graph queries into padded buckets,
runs a kernel per chunk and unpacks.

Grids are padded with walls up to multiples of :data:`~.tables.GRID_QUANTUM`, shape tables to
fixed minimum sizes, and batches to chunks of :data:`CHUNK` (a single query runs alone), so a sweep
compiles each kernel once per grid size and chunk size. Results return to NumPy once per chunk.
"""

from __future__ import annotations

from collections import Counter, defaultdict, deque
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

import jax
import jax.numpy as jnp
import numpy as np

from ..queries import PushQuery
from .config import ensure_configured, env_int
from .tables import PortTables, grid_bucket, obstacle_labels, shape_tables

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
#: Smallest table sizes (footprint cells, boundary walk, ports): 1x1 to 2x2 shapes, bars and
#: small L/T shapes all share one compiled kernel.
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
    h, w = grid_bucket(*query.obstacles.shape)
    t = shape_tables(query.shape)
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


def pack(queries: Sequence[PushQuery], bucket: Bucket, size: int) -> dict[str, np.ndarray]:
    """Stack ``queries`` (padded to ``size`` with copies of the first) into kernel inputs."""
    rows = list(queries) + [queries[0]] * (size - len(queries))
    obst = np.ones((size, bucket.height, bucket.width), dtype=bool)
    tables = [shape_tables(q.shape, bucket.sizes) for q in rows]
    for i, q in enumerate(rows):
        h, w = q.obstacles.shape
        obst[i, :h, :w] = q.obstacles
    stack = lambda name: np.stack([getattr(t, name) for t in tables])  # noqa: E731
    slot = stack("slot_port")
    by_slot = lambda name: np.take_along_axis(stack(name), slot, axis=1)  # noqa: E731
    return {
        "obst": obst, "labels": np.stack([obstacle_labels(o, bucket.margin) for o in obst]),
        "foot": stack("foot"), "foot_mask": stack("foot_mask"), "walk": stack("walk"),
        "walk_len": np.array([t.walk_len for t in tables], np.int32),
        "port_off": np.take_along_axis(stack("port_off"), slot[..., None], axis=1),
        "port_mask": by_slot("port_mask"), "port_rank": by_slot("port_rank"), "rank_walk": stack("rank_walk"),
        "port_slot": stack("port_slot"),
        "start": np.array([q.start for q in rows], np.int32),
        "goal": np.array([q.goal for q in rows], np.int32),
        "robot": np.array([_cell(q.robot_start, (-1, -1)) for q in rows], np.int32),
        "robot_goal": np.array([_cell(q.robot_goal, (-1, -1)) for q in rows], np.int32),
        "goal_known": np.array([q.robot_goal is not None for q in rows], bool),
        "robot_known": np.array([q.robot_start is not None for q in rows], bool),
    }


TABLE_KEYS = PortTables._fields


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
            yield done, jax.device_get(out)
    while pending:
        done, out = pending.popleft()
        yield done, jax.device_get(out)


def run_batched(name: str, kernel: Callable, keys: Sequence[str], queries: Sequence[PushQuery],
                cached: dict) -> list:
    """Apply ``kernel`` (one query's function of ``tables, *keys``) to every query, batched.

    Returns one result (a tuple of NumPy arrays, or one array) per query, in order.
    """
    results: list = [None] * len(queries)
    chunks = []
    for bucket, idx in group(queries).items():
        # similar queries side by side: a vmapped while_loop runs as long as its slowest member
        idx = sorted(idx, key=lambda i: _difficulty(queries[i]))
        at = 0
        for size in chunk_sizes(len(idx)):
            chunks.append((bucket, size, idx[at : at + size]))
            at += size

    ensure_configured()  # before JAX's first computation fixes the device count
    single = len(jax.local_devices()) == 1

    def launch(chunk, device):
        bucket, size, part = chunk
        packed = pack([queries[i] for i in part], bucket, size)
        if not single:  # one device: the jitted call takes NumPy itself; device_put of every array cost more
            packed = jax.device_put(packed, device)
        return _compiled(name, kernel, keys, size, cached)(*(packed[k] for k in TABLE_KEYS),
                                                           *(packed[k] for k in keys))

    for (_, _, part), out in pipelined(chunks, launch):
        for j, i in enumerate(part):
            results[i] = tuple(o[j] for o in out) if isinstance(out, tuple) else out[j]
    return results


def chunk_sizes(count: int) -> list[int]:
    """The vmapped chunk sizes (one of 1, :data:`CHUNK`, :data:`BIG_CHUNK`) that run ``count`` queries of one
    bucket, in order; a chunk may hold fewer queries than its size (padded). Few fixed sizes: a sweep
    compiles each kernel at most three times per bucket."""
    big = BIG_CHUNK if BIG_CHUNK > CHUNK and count >= BIG_CHUNK else 0
    sizes = [big] * (count // big) if big else []
    rest = count - sum(sizes)
    alone = rest % CHUNK if rest % CHUNK <= REMAINDER_ALONE else 0
    return sizes + [CHUNK] * -(-(rest - alone) // CHUNK) + [1] * alone


def _difficulty(query: PushQuery) -> int:
    """A cheap proxy of how many search rounds a query needs: the start-goal distance."""
    return abs(query.start[0] - query.goal[0]) + abs(query.start[1] - query.goal[1])


def _compiled(name: str, kernel: Callable, keys: Sequence[str], size: int, cached: dict) -> Callable:
    key = (name, size)
    if key not in cached:
        def one(*args):
            return kernel(PortTables(*args[: len(TABLE_KEYS)]), *args[len(TABLE_KEYS) :])

        if size == 1:
            def single(*args):
                out = one(*(a[0] for a in args))
                return jax.tree_util.tree_map(lambda x: jnp.expand_dims(x, 0), out)

            cached[key] = jit_kernel(name, single, sizes=lambda *a: (1,))
        else:
            cached[key] = jit_kernel(name, one, vmapped=True, sizes=lambda *a: (size,))
    return cached[key]
