"""The JAX kernels agree exactly with the reference backend (randomized), and compile once."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from ppp_jax import reference as ref
from ppp_jax.backends import get_backend
from ppp_jax.queries import Costs, PushQuery
from ppp_jax.world import Shape

from .brute import SHAPES, random_walls
from .test_reference import random_query

jax_backend = pytest.importorskip("ppp_jax.kernels").JaxBackend

EXTRA_SHAPES = {
    "T": Shape(((0, 0), (0, 1), (0, 2), (1, 1))),
    "U": Shape(((0, 0), (0, 1), (0, 2), (1, 0), (1, 2))),
    "S": Shape(((0, 0), (0, 1), (1, 1), (1, 2))),
    "2x3-cof": Shape(((0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)), cof=(1.0, 0.7)),
}
ALL_SHAPES = {**SHAPES, **EXTRA_SHAPES}


@pytest.fixture(scope="module")
def backend():
    return jax_backend()


def query_from(seed: int, shape_name: str) -> PushQuery:
    """A random query on maps of 5..20 cells a side (three grid buckets), random robot cells."""
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(5, 21)), int(rng.integers(5, 21))
    walls = random_walls(rng, h, w, float(rng.uniform(0.05, 0.35)))
    shape = ALL_SHAPES[shape_name]
    ok = np.argwhere(ref.valid_anchors(walls, shape))
    while len(ok) < 2:
        walls[1:-1, 1:-1] &= rng.random((h - 2, w - 2)) < 0.5
        ok = np.argwhere(ref.valid_anchors(walls, shape))
    i, j = rng.choice(len(ok), 2, replace=False) if rng.random() < 0.9 else (0, 0)
    start, goal = tuple(int(v) for v in ok[i]), tuple(int(v) for v in ok[j])
    free = np.argwhere(~walls)
    robot = tuple(int(v) for v in free[rng.integers(len(free))])
    robot_goal = tuple(int(v) for v in free[rng.integers(len(free))]) if rng.random() < 0.4 else None
    return PushQuery(walls, shape, start, goal, robot if rng.random() < 0.9 else None, robot_goal)


def test_port_connectivity_equals_connected_components_of_the_free_space(backend):
    """The planar rule of port_tables against SciPy's labelling, for every anchor and port pair."""
    import jax

    from ppp_jax.kernels import bits, ports
    from ppp_jax.kernels.batch import TABLE_KEYS, bucket_of, pack
    from ppp_jax.port_tables import PortTables

    rng = np.random.default_rng(7)
    checked = 0
    for trial in range(24):
        shape = list(ALL_SHAPES.values())[trial % len(ALL_SHAPES)]
        h, w = int(rng.integers(6, 15)), int(rng.integers(6, 15))
        walls = rng.random((h, w)) < rng.uniform(0.1, 0.45)
        q = PushQuery(walls, shape, (0, 0), (0, 0))
        packed = pack([(walls, shape)], bucket_of(q), 1)
        slot_conn = jax.jit(lambda *t: ports.port_planes(PortTables(*t)).slot_conn)(
            *(packed[k][0] for k in TABLE_KEYS)
        )
        slot = packed["port_slot"][0]
        graph = slot_conn[slot[:, None], slot[None, :]]  # by port
        conn = np.asarray(bits.unpack(graph, packed["obst"].shape[2]))
        offsets = [o for _, o in shape.pusher_offsets]
        for ar, ac in np.argwhere(ref.valid_anchors(walls, shape)):
            free = ~walls.copy()
            free[ar + shape.offsets[:, 0], ac + shape.offsets[:, 1]] = False
            labels, _ = ndimage.label(free)
            lab = [
                labels[ar + o[0], ac + o[1]] if 0 <= ar + o[0] < h and 0 <= ac + o[1] < w else 0
                for o in offsets
            ]
            for p in range(len(offsets)):
                for q_ in range(len(offsets)):
                    expected = lab[p] > 0 and lab[p] == lab[q_]
                    assert conn[p, q_, ar, ac] == expected, (shape, (ar, ac), offsets[p], offsets[q_])
                    checked += 1
    assert checked > 10_000


BATCHES = dict(
    seeds=st.lists(st.integers(0, 10**6), min_size=1, max_size=40),
    names=st.lists(st.sampled_from(sorted(ALL_SHAPES)), min_size=1, max_size=40),
)


def check_random_batch(backend, seeds, names) -> None:
    queries = [query_from(s, names[i % len(names)]) for i, s in enumerate(seeds)]
    assert backend.is_pushable(queries).tolist() == [ref.is_pushable(q) for q in queries]
    assert backend.reachable_contacts(queries) == [ref.reachable_contacts(q) for q in queries]


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(**BATCHES)
def test_is_pushable_and_contacts_equal_the_reference_on_random_batches(backend, seeds, names):
    """10 random batches here (16 s); the slow run draws 100 (the default suite's budget, README)."""
    check_random_batch(backend, seeds, names)


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(**BATCHES)
def test_is_pushable_and_contacts_equal_the_reference_on_more_random_batches(backend, seeds, names):
    check_random_batch(backend, seeds, names)


@pytest.mark.parametrize("costs", [Costs(), Costs(1, 3), Costs(2, 1)])
def test_cost_maps_equal_the_reference_on_every_state(backend, costs):
    queries = [query_from(s, name) for s, name in zip(range(14), sorted(ALL_SHAPES) * 2, strict=False)]
    for got, want in zip(
        backend.cost_maps(queries, costs), (ref.cost_map(q, costs) for q in queries), strict=True
    ):
        assert np.array_equal(got, want)
    for got, want in zip(
        backend.forward_maps(queries, costs), (ref.forward_map(q, costs) for q in queries), strict=True
    ):
        assert np.array_equal(got, want)


def test_paths_and_neighbourhoods_equal_the_reference(backend):
    queries = [random_query(seed, name) for seed in range(3) for name in SHAPES]
    assert backend.push_c_paths(queries, Costs(1, 2)) == [ref.push_c_path(q, Costs(1, 2)) for q in queries]
    assert backend.neighbourhoods(queries, 2.5) == [ref.neighbourhood(q, 2.5) for q in queries]


def c_path_cases() -> list[PushQuery]:
    """C-path queries for the early exit: an open grid (many tied descents, the first in u d l r
    order wins), a goal behind a wall (unreachable), goal = start (with the robot's goal, elsewhere
    and anywhere), and robot starts on the movable, on a wall and outside the grid."""
    open_grid = np.zeros((14, 14), bool)
    open_grid[0, :] = open_grid[-1, :] = open_grid[:, 0] = open_grid[:, -1] = True
    split = open_grid.copy()
    split[:, 7] = True
    sq, dot = SHAPES["2x2"], SHAPES["1x1"]
    return [
        PushQuery(open_grid, sq, (3, 3), (8, 9), (1, 1), (7, 9)),  # ties: a long descent
        PushQuery(open_grid, sq, (5, 5), (7, 5), (4, 6), None),  # goal near: the search stops early
        PushQuery(open_grid, dot, (6, 6), (6, 8), (12, 12), (6, 9)),
        PushQuery(split, sq, (3, 2), (3, 9), (3, 1)),  # unreachable: None
        PushQuery(open_grid, sq, (4, 4), (4, 4), (3, 4), (3, 4)),  # goal = start: no step
        PushQuery(open_grid, sq, (4, 4), (4, 4), (3, 4), None),
        PushQuery(open_grid, sq, (4, 4), (4, 4), (3, 4), (10, 10)),  # goal = start, robot elsewhere
        PushQuery(open_grid, sq, (4, 4), (8, 8), (4, 5)),  # robot on the movable: None
        PushQuery(open_grid, sq, (4, 4), (8, 8), (0, 3)),  # robot on a wall: None
        PushQuery(open_grid, sq, (4, 4), (8, 8), (3, 20)),
    ]  # robot outside: None


def ties_on(query: PushQuery, costs: Costs) -> int:
    """The states of the reference's path from which more than one move descends (ties)."""
    from ppp_jax.world import DIR_LETTERS, Config, Movable, Problem

    cmap, path = ref.cost_map(query, costs), ref.push_c_path(query, costs)
    world = Problem(
        "q", query.obstacles, query.robot_start, None, (Movable("M", query.shape, query.start, query.goal),)
    )
    ties, (anchor, robot), cost = 0, (query.start, query.robot_start), path.cost
    for step in path.steps:
        down = 0
        for letter in DIR_LETTERS:
            nxt = ref.successor(world, Config(robot, (anchor,)), letter)
            if nxt is not None:
                (r, (a,)), pushed = (nxt[0].robot, nxt[0].anchors), nxt[1]
                down += int(cmap[a[0], a[1], r[0], r[1]]) == cost - (costs.push if pushed else costs.transit)
        ties += down > 1
        anchor, robot, cost = step.anchor, step.robot, int(cmap[step.anchor + step.robot])
    return ties


def test_c_paths_stop_early_and_equal_the_reference_with_ties_and_edge_cases(backend):
    """The C-path kernel (map searched up to the start's block, descent in the kernel) returns the
    reference's path on every case and cost pair, and its search really stops early."""
    import jax

    from ppp_jax.kernels.costmap import cost_map_kernel, inputs_of

    cases = c_path_cases()
    for costs in (Costs(), Costs(1, 2)):  # the other tests' costs: no extra compiles
        want = [ref.push_c_path(q, costs) for q in cases]
        assert backend.push_c_paths(cases, costs) == want
        assert [p is None for p in want] == [False] * 3 + [True] + [False] * 3 + [True] * 3
        assert (
            want[4].steps == want[5].steps == ()
            and want[6].steps
            and all(st.letter.islower() for st in want[6].steps)
        )
    assert ties_on(cases[0], Costs()) > 0
    levels = jax.jit(lambda x: cost_map_kernel(x, transit=1, push=1)[1])
    near = cases[1]
    assert int(levels(inputs_of(near, 16, 16, True, stop_at_start=True))) < int(
        levels(inputs_of(near, 16, 16, True))
    )


def test_cost_maps_of_grids_33_to_64_cells_wide_equal_the_reference(backend):
    """Buckets 48 and 64 cells wide run on one 64-bit word a row (traced under x64): every map
    direction, a stop state and the streamed order on low, wide grids (cheap for the reference)."""
    from ppp_jax.kernels.costmap import word_type

    rng = np.random.default_rng(11)
    queries = []
    for (h, w), name in (((7, 40), "2x2"), ((5, 61), "T")):
        walls = random_walls(rng, h, w, 0.1)
        ok = np.argwhere(ref.valid_anchors(walls, ALL_SHAPES[name]))
        start, goal = (tuple(int(v) for v in ok[i]) for i in rng.choice(len(ok), 2, replace=False))
        cover = {(start[0] + dr, start[1] + dc) for dr, dc in ALL_SHAPES[name].cells}
        free = [tuple(int(v) for v in c) for c in np.argwhere(~walls) if tuple(c) not in cover]
        queries.append(PushQuery(walls, ALL_SHAPES[name], start, goal, free[int(rng.integers(len(free)))]))
    assert {word_type(w) for w in (48, 64)} == {np.uint64} and word_type(32) is np.uint32
    for got, want in zip(
        backend.iter_cost_maps(queries, Costs(1, 2)),
        (ref.cost_map(q, Costs(1, 2)) for q in queries),
        strict=True,
    ):
        assert np.array_equal(got, want)
    costs = Costs(1, 2)  # one compiled kernel for every direction (and a ring of two layers)
    for got, want in zip(
        backend.forward_maps(queries, costs), (ref.forward_map(q, costs) for q in queries), strict=True
    ):
        assert np.array_equal(got, want)
    assert backend.push_c_paths(queries, costs) == [ref.push_c_path(q, costs) for q in queries]
    assert backend.neighbourhoods(queries, 3.0, costs) == [ref.neighbourhood(q, 3.0, costs) for q in queries]


def test_large_dense_maps_spread_on_the_device_equal_the_reference(backend, monkeypatch):
    """Maps above SPREAD_ON_HOST bytes are spread by a jitted gather instead of ``np.take``."""
    from ppp_jax.kernels import costmap

    monkeypatch.setattr(costmap, "SPREAD_ON_HOST", 0)
    queries = [q for q in (query_from(s, "2x2") for s in range(40, 60))][:4]
    for got, want in zip(
        backend.iter_cost_maps(queries, Costs(1, 2)),
        (ref.cost_map(q, Costs(1, 2)) for q in queries),
        strict=True,
    ):
        assert np.array_equal(got, want)


def test_cost_maps_of_footprints_that_are_not_disks_equal_the_reference(backend):
    """The cost-map kernel needs no boundary walk: holes and corner-only joints run in JAX too."""
    diagonal = Shape(((0, 0), (1, 1)))
    ring = Shape(((0, 0), (0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1), (2, 2)))
    rng = np.random.default_rng(5)
    queries = []
    for shape in (diagonal, ring, diagonal):
        walls = random_walls(rng, 11, 11, 0.05)
        ok = np.argwhere(ref.valid_anchors(walls, shape))
        queries.append(PushQuery(walls, shape, tuple(ok[0]), tuple(ok[-1]), robot_start=None))
    for got, want in zip(backend.cost_maps(queries), (ref.cost_map(q) for q in queries), strict=True):
        assert np.array_equal(got, want)
    for got, want in zip(backend.forward_maps(queries), (ref.forward_map(q) for q in queries), strict=True):
        assert np.array_equal(got, want)


def test_streamed_cost_maps_come_in_query_order_on_both_backends(backend):
    """A batch over several grid buckets and every local device streams back in order."""
    queries = [query_from(s, name) for s, name in zip(range(40, 52), sorted(ALL_SHAPES) * 2, strict=False)]
    want = [ref.cost_map(q) for q in queries]
    for be in (backend, get_backend("reference")):
        got = list(be.iter_cost_maps(queries))
        assert len(got) == len(want)
        assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


@pytest.mark.slow
def test_vmapped_cost_map_chunks_equal_one_query_per_call():
    """The GPU-style mode (``PPP_JAX_MAP_CHUNK`` > 1): chunks of queries with the same input shapes
    share one vmapped call, partial chunks are padded, results keep the query order. Slow (30 s of
    compiles for a mode a CPU does not use by default): in the slow run, for the default suite's budget."""
    from ppp_jax.kernels.costmap import iter_cost_maps

    queries = [
        query_from(s, name) for s, name in zip(range(60, 71), ["2x2", "1x1", "L", "2x2"] * 3, strict=False)
    ]
    queries.append(
        PushQuery(queries[0].obstacles, queries[0].shape, (0, 0), (0, 0))
    )  # goal on a wall: all INF
    for backward, eps, stop in (
        (True, None, False),
        (False, None, False),
        (False, 2.5, False),
        (True, None, True),
    ):
        single = list(iter_cost_maps(queries, Costs(1, 2), backward, {}, eps, stop, chunk=1))
        chunked = list(iter_cost_maps(queries, Costs(1, 2), backward, {}, eps, stop, chunk=3))
        assert all(np.array_equal(a, b) for a, b in zip(single, chunked, strict=True))
    want = [ref.cost_map(q, Costs(1, 2)) for q in queries]
    got = iter_cost_maps(queries, Costs(1, 2), True, {}, chunk=3)
    assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


def test_footprints_that_are_not_disks_fall_back_to_the_reference(backend):
    diagonal = Shape(((0, 0), (1, 1)))
    ring = Shape(((0, 0), (0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1), (2, 2)))
    rng = np.random.default_rng(3)
    walls = random_walls(rng, 9, 9, 0.05)
    for shape in (diagonal, ring):
        ok = np.argwhere(ref.valid_anchors(walls, shape))
        q = PushQuery(
            walls, shape, tuple(ok[0]), tuple(ok[-1]), robot_start=(4, 4) if not walls[4, 4] else None
        )
        assert backend.is_pushable([q])[0] == ref.is_pushable(q)


def test_long_batches_run_in_calls_of_the_search_capacity_with_the_reference_answers(backend, monkeypatch):
    """A bucket longer than SEARCH_CAPACITY runs in several looped calls (the last one short) of one
    program, and the answers are the reference's."""
    from ppp_jax.kernels import batch

    monkeypatch.setattr(batch, "SEARCH_CAPACITY", 8)
    queries = [
        q
        for q in (query_from(s, "2x2") for s in range(500, 600))
        if 8 < q.obstacles.shape[0] <= 16 and 8 < q.obstacles.shape[1] <= 16
    ][: 2 * 8 + 3]
    assert [len(idx) for idx in batch.group(queries).values()] == [19]  # one bucket, three calls
    calls = []
    pipelined = batch.pipelined

    def counted(items, launch):
        items = list(items)
        calls.append(
            [len(item[0]) for item in items if isinstance(item, tuple)]
        )  # search calls: (part, graphs)
        return pipelined(items, launch)

    monkeypatch.setattr(batch, "pipelined", counted)
    fresh = jax_backend()
    assert fresh.is_pushable(queries).tolist() == [ref.is_pushable(q) for q in queries]
    assert fresh.reachable_contacts(queries) == [ref.reachable_contacts(q) for q in queries]
    assert [c for c in calls if c] == [[8, 8, 3], [8, 8, 3]]
    assert any(k[0] == "port_search" and k[2] == (8, 12) for k in batch.TRACES)  # query rows: capacity 8
    # a call also holds at most GRAPH_CAPACITY distinct graphs: queries in order, split at either bound
    asked = [(i, f"g{i // 2}") for i in range(20)]  # 10 graphs, two queries each
    cut = batch.search_calls(asked)
    assert [len(part) for part, _ in cut] == [8, 8, 4] and [len(rows) for _, rows in cut] == [4, 4, 2]
    monkeypatch.setattr(batch, "GRAPH_CAPACITY", 3)
    cut = batch.search_calls(asked)
    assert [len(part) for part, _ in cut] == [6, 6, 6, 2] and all(len(rows) <= 3 for _, rows in cut)
    assert [i for part, _ in cut for i, _ in part] == list(range(20))
    assert all(rows[key] < len(rows) for part, rows in cut for _, key in part)


def test_stacked_labels_equal_labelling_each_grid():
    """One labelling call over a stack of grids gives each grid the labels it would get alone: the
    same partition of its obstacle cells, with the outside and the margin one component."""
    from ppp_jax.port_tables import obstacle_labels

    rng = np.random.default_rng(3)
    grids = [rng.random((int(rng.integers(3, 17)), int(rng.integers(3, 17)))) < 0.4 for _ in range(5)]
    obst, labels = obstacle_labels(grids, 16, 16, 4, 7)
    assert obst.shape == (7, 16, 16) and labels.shape == (7, 24, 24) and labels.dtype == np.int32
    assert obst[5:].all() and (labels[5:] >= 0).all()
    for k, grid in enumerate(grids):
        ring = np.ones((24, 24), bool)
        ring[4 : 4 + grid.shape[0], 4 : 4 + grid.shape[1]] = grid
        alone, _ = ndimage.label(ring, structure=np.ones((3, 3), bool))
        assert np.array_equal(obst[k], ring[4:20, 4:20]) and np.array_equal(labels[k] < 0, ~ring)
        pairs = set(zip(alone[ring].tolist(), labels[k][ring].tolist(), strict=True))
        assert len(pairs) == len({a for a, _ in pairs}) == len({b for _, b in pairs})  # one-to-one
    assert not set(labels[0][labels[0] >= 0].tolist()) & set(labels[1][labels[1] >= 0].tolist())


def test_each_port_kernel_compiles_once_per_grid_bucket_whatever_the_batch(backend, monkeypatch):
    """Batches of every length, 1x1 and 2x2 shapes mixed, new and cached grids: each port kernel
    (the graph build; the search, which answers IsPushable and the contacts) is traced once per grid
    bucket, and not again."""
    from ppp_jax.kernels import batch
    from ppp_jax.kernels.batch import traces

    monkeypatch.setattr(batch, "GRAPHS", batch.GraphCache(256))
    names = ("port_search", "port_graph")
    start = {name: traces(name) for name in names}
    fresh = jax_backend()
    small = [
        q
        for q in (query_from(s, "2x2" if s % 2 else "1x1") for s in range(100, 200))
        if q.obstacles.shape[0] <= 16 and q.obstacles.shape[1] <= 16
    ]
    assert {batch.bucket_of(q) for q in small} == {batch.bucket_of(small[0])}  # 1x1 and 2x2 share one
    for lo, hi in ((0, 1), (1, 3), (3, 10), (10, len(small)), (0, 5)):  # lengths 1, 2, 7, many; cached grids
        fresh.is_pushable(small[lo:hi])
        fresh.reachable_contacts(small[lo:hi])
    assert {name: traces(name) - start[name] for name in names} == dict.fromkeys(names, 1)


def test_cost_maps_compile_once_per_grid_size_and_anchor_cap(backend):
    """Cost maps compile per (grid bucket, padded anchor count): a second run of batches on the same
    buckets and caps compiles nothing new, and the compiles never exceed the distinct pairs (the
    anchors are those pushes join to the source, so a forward map may have another cap)."""
    from ppp_jax.kernels.batch import traces
    from ppp_jax.kernels.costmap import _anchors
    from ppp_jax.port_tables import grid_bucket

    fresh = jax_backend()
    queries = [query_from(s, "2x2") for s in range(500, 530)]

    def keys(source, backward):
        return {
            (
                grid_bucket(*q.obstacles.shape),
                _anchors(q, *grid_bucket(*q.obstacles.shape), source=source(q), backward=backward).cap,
            )
            for q in queries
        }

    before = traces("cost_map")
    fresh.cost_maps(queries)
    backward = keys(lambda q: q.goal, True)
    assert 0 < traces("cost_map") - before <= len(backward)
    fresh.forward_maps(queries)  # the direction is data: new compiles only for new caps
    assert traces("cost_map") - before <= len(backward | keys(lambda q: q.start, False))
    compiled = traces("cost_map")
    fresh.cost_maps(queries[::-1])
    fresh.forward_maps(queries[::-1])
    assert traces("cost_map") == compiled


def test_backend_switch_names_both_backends():
    assert get_backend("jax").name == "jax" and get_backend("reference").name == "reference"
    with pytest.raises(ValueError, match="unknown backend"):
        get_backend("gpu")


def test_kernel_settings_from_the_environment_name_the_variable_when_bad(monkeypatch):
    from ppp_jax.kernels.batch import env_int

    monkeypatch.setenv("PPP_JAX_CHUNK", "8")
    assert env_int("PPP_JAX_CHUNK", 4) == 8
    monkeypatch.delenv("PPP_JAX_CHUNK")
    assert env_int("PPP_JAX_CHUNK", 4) == 4
    for bad in ("zero", "0", "-2"):
        monkeypatch.setenv("PPP_JAX_DEVICES", bad)
        with pytest.raises(ValueError, match=f"PPP_JAX_DEVICES='{bad}'"):
            env_int("PPP_JAX_DEVICES", 2)


IMPORT_ONLY = """
import sys
import ppp_jax.kernels
print("jax" in sys.modules)
import jax
before = dict(jax.config.values)
from ppp_jax.kernels import backend, batch, bits, config, costmap, ports  # noqa: F401
from ppp_jax.tabletop import motion_jax  # noqa: F401 - jitted through kernels.batch
print(dict(jax.config.values) == before, config.APPLIED is None)
"""


def test_importing_the_kernels_changes_no_jax_setting_and_configure_applies_them_once():
    """Import-time side effects are gone: ``import ppp_jax.kernels`` does not even import jax, and
    importing every kernel module leaves ``jax.config`` as it was; the settings apply on first use."""
    import subprocess
    import sys

    import jax

    from ppp_jax.kernels import config

    out = subprocess.run([sys.executable, "-c", IMPORT_ONLY], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "True"]
    jax_backend()
    assert config.APPLIED == config.REQUESTED is not None
    assert jax.config.values["jax_compilation_cache_dir"] == config.APPLIED[1]


#: Shapes that exercise the port slots and ranks: several ports per direction (Sokoban's contact
#: rule), three ports on one cell (inside the U), footprints away from their anchor (a label
#: margin above the minimum). One bucket, so one compile per kernel.
FAR_SHAPES = [
    Shape(((4, 4), (4, 5), (4, 6)), contact="any"),
    Shape(((4, 4), (4, 5), (4, 6), (5, 4), (5, 6)), contact="any"),
]


def test_port_slots_shared_port_cells_and_wide_margins_equal_the_reference(backend):
    from ppp_jax.kernels.batch import bucket_of
    from ppp_jax.port_tables import shape_tables

    t = shape_tables(FAR_SHAPES[0])
    assert t.sizes[2] == 16 and sorted(t.slot_port.tolist()) == list(range(16))  # 3 ports up: 4 slots each
    assert len({bucket_of(PushQuery(np.zeros((12, 12), bool), s, (0, 0), (0, 0))) for s in FAR_SHAPES}) == 1
    assert bucket_of(PushQuery(np.zeros((12, 12), bool), FAR_SHAPES[1], (0, 0), (0, 0))).margin == 8
    rng = np.random.default_rng(11)
    queries = []
    while len(queries) < 8:
        shape = FAR_SHAPES[len(queries) % len(FAR_SHAPES)]
        walls = random_walls(rng, 14, 15, 0.12)
        ok = np.argwhere(ref.valid_anchors(walls, shape))
        if len(ok) < 2:
            continue
        i, j = rng.choice(len(ok), 2, replace=False)
        free = np.argwhere(~walls)
        robot = tuple(int(v) for v in free[rng.integers(len(free))])
        robot_goal = tuple(int(v) for v in free[rng.integers(len(free))]) if len(queries) % 3 == 0 else None
        queries.append(
            PushQuery(
                walls,
                shape,
                tuple(int(v) for v in ok[i]),
                tuple(int(v) for v in ok[j]),
                robot if len(queries) % 4 else None,
                robot_goal,
            )
        )
    want = [ref.is_pushable(q) for q in queries]
    assert 0 < sum(want) < len(want)  # both answers occur
    assert backend.is_pushable(queries).tolist() == want
    assert backend.reachable_contacts(queries) == [ref.reachable_contacts(q) for q in queries]


def _grid_queries(grids, shapes, seed: int, per_pair: int = 3) -> list[PushQuery]:
    """``per_pair`` random queries for every (grid, shape) pair, robot cells random or unknown."""
    rng = np.random.default_rng(seed)
    out = []
    for walls in grids:
        free = np.argwhere(~walls)
        for shape in shapes:
            ok = np.argwhere(ref.valid_anchors(walls, shape))
            for k in range(per_pair):
                i, j = rng.choice(len(ok), 2, replace=False)
                robot = tuple(int(v) for v in free[rng.integers(len(free))]) if k % 3 else None
                robot_goal = tuple(int(v) for v in free[rng.integers(len(free))]) if k % 3 == 2 else None
                out.append(
                    PushQuery(
                        walls,
                        shape,
                        tuple(int(v) for v in ok[i]),
                        tuple(int(v) for v in ok[j]),
                        robot,
                        robot_goal,
                    )
                )
    return out


def test_port_graphs_are_built_once_per_grid_and_shape_and_reused_by_later_calls(backend, monkeypatch):
    """A batch mixing grids, shapes and grid buckets builds one port graph per distinct (grid,
    shape); a later call on the same grids with other starts and goals builds none (cache hits);
    a 4x4 movable (a boundary walk of 20 cells, its own table bucket) runs too; answers equal the
    reference on both calls."""
    from ppp_jax.kernels import batch

    monkeypatch.setattr(batch, "GRAPHS", batch.GraphCache(64))
    rng = np.random.default_rng(21)
    grids = [random_walls(rng, 12, 13, 0.12), random_walls(rng, 12, 13, 0.12), random_walls(rng, 14, 11, 0.1)]
    shapes = [ALL_SHAPES["1x1"], ALL_SHAPES["2x2"], ALL_SHAPES["L"]]
    big = Shape(tuple((r, c) for r in range(4) for c in range(4)))
    open_grid = random_walls(rng, 12, 12, 0.0)
    first = _grid_queries(grids, shapes, 1) + _grid_queries([open_grid], [big], 1, per_pair=2)
    assert backend.is_pushable(first).tolist() == [ref.is_pushable(q) for q in first]
    assert len(batch.GRAPHS) == batch.GRAPHS.misses == 3 * 3 + 1  # 30 queries, 10 (grid, shape) pairs
    assert backend.reachable_contacts(first) == [ref.reachable_contacts(q) for q in first]
    assert batch.GRAPHS.misses == 10
    again = _grid_queries(grids, shapes, 2)  # other starts and goals on the same grids
    assert {(q.start, q.goal) for q in again} != {(q.start, q.goal) for q in first[: len(again)]}
    assert backend.is_pushable(again).tolist() == [ref.is_pushable(q) for q in again]
    assert backend.reachable_contacts(again) == [ref.reachable_contacts(q) for q in again]
    assert batch.GRAPHS.misses == 10 and batch.GRAPHS.hits == 10 + 9 + 9


def test_the_port_graph_cache_evicts_the_least_recently_used_and_answers_stay_exact(backend, monkeypatch):
    from ppp_jax.kernels import batch

    cache = batch.GraphCache(2)
    planes = [np.full(3, k, np.uint32) for k in range(3)]
    cache.put(("a",), planes[0])
    cache.put(("b",), planes[1])
    assert cache.get(("a",)) is planes[0]  # now b is the least recently used
    cache.put(("c",), planes[2])
    assert ("b",) not in cache and ("a",) in cache and ("c",) in cache and len(cache) == 2
    assert cache.get(("b",)) is None and (cache.hits, cache.misses) == (1, 1)
    # a batch of 6 distinct graphs through a cache of 1: entries evicted within the call still serve it
    monkeypatch.setattr(batch, "GRAPHS", batch.GraphCache(1))
    rng = np.random.default_rng(4)
    grids = [random_walls(rng, 12, 13, 0.12) for _ in range(3)]
    queries = _grid_queries(grids, [ALL_SHAPES["1x1"], ALL_SHAPES["2x2"]], 5, per_pair=2)
    for _ in range(2):
        assert backend.is_pushable(queries).tolist() == [ref.is_pushable(q) for q in queries]
        assert backend.reachable_contacts(queries) == [ref.reachable_contacts(q) for q in queries]
    # 6 graphs a call, 4 calls: each later call finds only the graph the previous one built last
    assert len(batch.GRAPHS) == 1 and batch.GRAPHS.misses == 6 + 3 * 5


def test_movables_of_any_number_of_cells_equal_the_reference_on_every_backend():
    """A 9x9 movable (81 cells, a walk of 40, 36 ports: past the old 64-entry tables) on JAX (a size
    class of its own) and numba gives the reference's IsPushable, contacts and C-path."""
    big = Shape(tuple((r, c) for r in range(9) for c in range(9)))
    walls = np.zeros((16, 22), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    walls[12:, 10] = True
    queries = [
        PushQuery(walls, big, (2, 2), (3, 11), (1, 1), None),
        PushQuery(walls, big, (2, 2), (6, 2), (1, 13), None),
        PushQuery(walls, big, (3, 11), (2, 2), (1, 21 - 1), (12, 4)),
    ]
    backends = [get_backend("jax")] + ([get_backend("numba")] if importlib.util.find_spec("numba") else [])
    want = (
        [ref.is_pushable(q) for q in queries],
        [ref.reachable_contacts(q) for q in queries],
        [ref.push_c_path(q) for q in queries],
    )
    assert want[0] == [True, False, True] and want[2][0] is not None and want[2][1] is None
    for be in backends:
        assert (
            be.is_pushable(queries).tolist(),
            be.reachable_contacts(queries),
            be.push_c_paths(queries),
        ) == want


def test_anchor_caps_are_few_per_bucket_hold_every_count_and_pad_large_buckets_finely(monkeypatch):
    """Two caps at 32x32 and below (every default-sweep count, at most 448, shares the first), a
    finer ladder above (at most 1.5x padding past a quarter of the bucket), always a spare anchor;
    PPP_JAX_ANCHOR_SHARES sets one ladder and names itself when malformed."""
    from ppp_jax.kernels import config, costmap

    for h, w in ((16, 16), (32, 32), (48, 48), (64, 64)):
        caps = {costmap.anchor_cap(n, h, w) for n in range(h * w + 1)}
        assert all(costmap.anchor_cap(n, h, w) > n for n in range(h * w + 1))
        assert len(caps) == (2 if h * w <= 1024 else 5)
        if h * w > 1024:
            assert all(costmap.anchor_cap(n, h, w) <= 1.5 * n + 64 for n in range(h * w // 4, h * w))
    assert {costmap.anchor_cap(n, 32, 32) for n in range(449)} == {512}
    monkeypatch.setattr(costmap, "ANCHOR_SHARES", config.env_shares("X", (0.25, 0.5)))
    assert costmap.anchor_cap(10, 32, 32) == 256 and costmap.anchor_cap(300, 32, 32) == 512
    for bad in ("0.5,0.25", "0,1", "half", "1.5"):
        monkeypatch.setenv("PPP_JAX_ANCHOR_SHARES", bad)
        with pytest.raises(ValueError, match="PPP_JAX_ANCHOR_SHARES"):
            config.env_shares("PPP_JAX_ANCHOR_SHARES", ())
    monkeypatch.setenv("PPP_JAX_ANCHOR_SHARES", "0.25,0.5")
    assert config.env_shares("PPP_JAX_ANCHOR_SHARES", ()) == (0.25, 0.5, 1.0)
