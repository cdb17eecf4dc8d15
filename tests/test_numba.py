"""The numba backend agrees exactly with the reference (randomized, the JAX tests' generators)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ppp_jax import reference as ref
from ppp_jax.backends import get_backend
from ppp_jax.queries import Costs, PushQuery
from ppp_jax.world import Shape

from .brute import SHAPES, random_walls
from .test_kernels import ALL_SHAPES, c_path_cases, query_from
from .test_reference import random_query

pytest.importorskip("numba")
from ppp_jax.numba_kernels import NumbaBackend  # noqa: E402

BACKEND = NumbaBackend()
NOT_DISKS = {
    "diagonal": Shape(((0, 0), (1, 1))),
    "ring": Shape(((0, 0), (0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1), (2, 2))),
}


@settings(max_examples=15, deadline=None)
@given(
    seeds=st.lists(st.integers(0, 10**6), min_size=1, max_size=30),
    names=st.lists(st.sampled_from(sorted(ALL_SHAPES)), min_size=1, max_size=30),
)
def test_is_pushable_and_contacts_equal_the_reference_on_random_batches(seeds, names):
    queries = [query_from(s, names[i % len(names)]) for i, s in enumerate(seeds)]
    assert BACKEND.is_pushable(queries).tolist() == [ref.is_pushable(q) for q in queries]
    assert BACKEND.reachable_contacts(queries) == [ref.reachable_contacts(q) for q in queries]


@pytest.mark.parametrize("costs", [Costs(), Costs(1, 3), Costs(2, 1)])
def test_cost_maps_equal_the_reference_on_every_state(costs):
    queries = [query_from(s, name) for s, name in zip(range(8), sorted(ALL_SHAPES), strict=False)]
    for got, want in zip(
        BACKEND.cost_maps(queries, costs), (ref.cost_map(q, costs) for q in queries), strict=True
    ):
        assert np.array_equal(got, want)
    for got, want in zip(
        BACKEND.forward_maps(queries, costs), (ref.forward_map(q, costs) for q in queries), strict=True
    ):
        assert np.array_equal(got, want)


def test_paths_and_neighbourhoods_equal_the_reference():
    queries = [random_query(seed, name) for seed in range(3) for name in SHAPES]
    assert BACKEND.push_c_paths(queries, Costs(1, 2)) == [ref.push_c_path(q, Costs(1, 2)) for q in queries]
    assert BACKEND.neighbourhoods(queries, 2.5) == [ref.neighbourhood(q, 2.5) for q in queries]
    assert any(p is not None and p.steps for p in BACKEND.push_c_paths(queries))


def test_c_paths_stop_early_and_equal_the_reference_with_ties_and_edge_cases():
    """The compiled C-path (search stopped at the start, descent compiled, no dense map) returns the
    reference's path on every case and cost pair, and settles fewer states than the whole map."""
    from ppp_jax.numba_kernels import states
    from ppp_jax.numba_kernels.backend import shape_arrays, state_map

    cases = c_path_cases()
    for costs in (Costs(), Costs(1, 3), Costs(2, 1)):
        assert BACKEND.push_c_paths(cases, costs) == [ref.push_c_path(q, costs) for q in cases]
    near = cases[1]
    arr, (h, w) = shape_arrays(near.shape), near.obstacles.shape
    touched = np.zeros((h * w, h * w), np.int32)
    total, moves = states.c_path_moves(
        near.obstacles,
        arr.lut,
        arr.lo[0],
        arr.lo[1],
        arr.port_off,
        arr.port_dir,
        ref.valid_anchors(near.obstacles, near.shape),
        np.array(near.goal),
        np.array([-1, -1]),
        np.array(near.start),
        np.array(near.robot_start),
        1,
        1,
        touched,
        -1,
        states.walk_distances(near.obstacles, *near.robot_start),
        0,
    )
    assert total == ref.push_c_path(near).cost and len(moves) == total
    assert 0 < np.count_nonzero(touched) < np.count_nonzero(state_map(near, Costs(), True) < ref.INF) // 2


def far_walks() -> list[PushQuery]:
    """C-path queries on 40x40 rooms-and-corridors maps with the robot starting anywhere (often far
    from the movable: most of the path is its walk), its goal set or anywhere, some unreachable."""
    from ppp_jax.generate import rooms_and_corridors

    out = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        walls = rooms_and_corridors(rng, 40, 40, (3, 3), (6, 10))
        for name in ("1x1", "2x2", "1x3"):
            shape = ALL_SHAPES[name]
            ok = np.argwhere(ref.valid_anchors(walls, shape))
            free = np.argwhere(~walls)
            for _ in range(3):
                start, goal = (tuple(int(v) for v in ok[i]) for i in rng.choice(len(ok), 2, replace=False))
                goal = (
                    goal
                    if rng.random() < 0.3
                    else min(
                        map(tuple, ok.tolist()),
                        key=lambda a, s=start: abs(a[0] - s[0] - 3) + abs(a[1] - s[1]),
                    )
                )
                cover = set(shape.cells_at(start))
                robots = [
                    tuple(int(v) for v in c)
                    for c in free[rng.permutation(len(free))[:6]]
                    if tuple(c) not in cover
                ]
                out.append(PushQuery(walls, shape, start, goal, robots[0], None))
                out.append(PushQuery(walls, shape, start, goal, robots[1], robots[2]))
    return out


@pytest.mark.parametrize("costs", [Costs(), Costs(1, 3), Costs(3, 1)])
def test_c_paths_searched_within_bounds_equal_the_unbounded_search(costs, monkeypatch):
    """The C-path searched within growing cost bounds (only the states that can lie on a path that
    cheap) returns exactly the path of the search of every state cheaper than the path (the descent
    and its ties included), also when the robot walks far, and None where there is no path."""
    from ppp_jax.numba_kernels import backend

    queries = far_walks()
    bounded = BACKEND.push_c_paths(queries, costs)
    monkeypatch.setattr(backend, "BOUNDED_TRIES", 0)
    assert bounded == BACKEND.push_c_paths(queries, costs)
    assert sum(p is not None for p in bounded) > len(queries) // 2 and any(p is None for p in bounded)
    assert max(len(p.steps) for p in bounded if p is not None) > 60  # far walks: several bounds tried


def test_footprints_that_are_not_disks_use_the_state_search_and_equal_the_reference():
    rng = np.random.default_rng(5)
    queries = []
    for shape in (*NOT_DISKS.values(), NOT_DISKS["diagonal"]):
        walls = random_walls(rng, 11, 11, 0.05)
        ok = np.argwhere(ref.valid_anchors(walls, shape))
        free = np.argwhere(~walls)
        queries.append(PushQuery(walls, shape, tuple(ok[0]), tuple(ok[-1]), tuple(free[len(free) // 2])))
    assert BACKEND.is_pushable(queries).tolist() == [ref.is_pushable(q) for q in queries]
    assert BACKEND.reachable_contacts(queries) == [ref.reachable_contacts(q) for q in queries]
    for got, want in zip(BACKEND.cost_maps(queries), (ref.cost_map(q) for q in queries), strict=True):
        assert np.array_equal(got, want)


def test_degenerate_queries_equal_the_reference():
    """Start = goal, anchors on walls or outside the grid, robot cells on walls or outside, the
    robot anywhere: every answer is the reference's."""
    base = query_from(11, "2x2")
    walls, shape = base.obstacles, base.shape
    h, w = walls.shape
    wall = tuple(int(v) for v in np.argwhere(walls)[0])
    cases = [
        PushQuery(walls, shape, base.start, base.start, base.robot_start, base.robot_goal),
        PushQuery(walls, shape, base.start, base.start, None, None),
        PushQuery(walls, shape, base.start, base.goal, None, base.robot_goal),
        PushQuery(walls, shape, wall, base.goal, base.robot_start),
        PushQuery(walls, shape, base.start, (h + 2, 0), base.robot_start),
        PushQuery(walls, shape, base.start, base.goal, wall, (0, w + 3)),
        PushQuery(walls, shape, base.start, base.goal, (-1, 2), None),
    ]
    assert BACKEND.is_pushable(cases).tolist() == [ref.is_pushable(q) for q in cases]
    assert BACKEND.reachable_contacts(cases) == [ref.reachable_contacts(q) for q in cases]
    for got, want in zip(BACKEND.cost_maps(cases), (ref.cost_map(q) for q in cases), strict=True):
        assert np.array_equal(got, want)
    for got, want in zip(BACKEND.forward_maps(cases), (ref.forward_map(q) for q in cases), strict=True):
        assert np.array_equal(got, want)


SUBPROCESS = """
import sys
import numpy as np
from ppp_jax.backends import get_backend
from ppp_jax.queries import PushQuery
from ppp_jax.world import Shape
be = get_backend("numba")
q = PushQuery(np.zeros((6, 6), bool), Shape(((0, 0), (0, 1), (1, 0), (1, 1))), (1, 1), (3, 3))
print(be.is_pushable([q])[0], len(be.cost_maps([q])), "jax" in sys.modules)
"""


def test_get_backend_shares_one_numba_backend_per_process_and_never_imports_jax():
    assert get_backend("numba") is get_backend("numba") and get_backend("numba").name == "numba"
    out = subprocess.run([sys.executable, "-c", SUBPROCESS], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "1", "False"]


def test_a_numba_first_call_that_compiles_says_so_once_and_a_quick_one_says_nothing(monkeypatch, capsys):
    """The notice comes from the first call's duration (numba compiling), not a guess about its
    cache: a slow first call prints it after NOTICE_AFTER_S, once a process; a fast one never."""
    import threading
    import time

    from ppp_jax.numba_kernels import backend as nb

    monkeypatch.setattr(nb, "_noticed", threading.Event())
    monkeypatch.setattr(nb, "NOTICE_AFTER_S", 0.05)
    quick = nb.announced(lambda x: x + 1)
    slow = nb.announced(lambda x: time.sleep(0.3) or x)
    assert quick(1) == 2 and capsys.readouterr().err == ""
    assert slow(5) == 5 and capsys.readouterr().err == nb.NOTICE + "\n"
    also_slow = nb.announced(lambda: time.sleep(0.3))
    also_slow()
    slow(1)
    assert capsys.readouterr().err == ""  # once a process


@pytest.mark.slow
def test_plan_says_something_within_2_s_while_numba_compiles_cold(tmp_path):
    """The issue's first run: 31 s of silence while numba compiled everything."""
    import os
    import time
    from pathlib import Path

    cmd = [
        sys.executable,
        "-m",
        "ppp_jax.cli",
        "plan",
        str(Path(__file__).parents[1] / "examples" / "two_by_two.txt"),
        "--backend",
        "numba",
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)},
    )
    first = proc.stdout.readline()
    elapsed = time.perf_counter() - t0
    rest = proc.stdout.read()
    assert proc.wait() == 0 and "two_by_two: solved" in rest
    assert first.startswith("ppp-jax: two_by_two: ") and elapsed < 2.0, (elapsed, first)
    assert rest.startswith("ppp-jax: compiling the numba kernels")
