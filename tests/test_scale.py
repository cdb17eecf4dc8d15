"""Many movables on big maps (issue 15): names beyond 62, the rooms64 generator, the scale table."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ppp_jax import experiment, generate, io
from ppp_jax.backends import get_backend
from ppp_jax.generate import NAMES, GeneratorConfig, movable_name, random_problem
from ppp_jax.queries import PushQuery
from ppp_jax.simulate import replay
from ppp_jax.world import problem_errors

ROOT = Path(__file__).resolve().parents[1]
SPEC = importlib.util.spec_from_file_location("scale_benchmark", ROOT / "benchmarks" / "scale.py")
scale = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(scale)

#: Digests of seeds 0-2 drawn by the generator before the large-n settings existed (commit c2f5f24):
#: the defaults and maze32 must keep drawing exactly these problems.
BEFORE = {
    "default n=3": (
        GeneratorConfig(movables=3),
        (
            "e58941d26e971477c71c1d5861f1fa7c8a96bf7a3e07b11a8e9c70307763471b",
            "c6ec49d222292fe2759378e683f9676dfbf6813d4df74564ad14c092e2c3ce64",
            "d171171557044a0007ab33b7963ac9ccaed293e8614b181fd2d46e7adc1d7e0a",
        ),
    ),
    "maze32 n=6": (
        GeneratorConfig(height=32, width=32, room_size=(5, 8), corridor_width=3, narrow_bias=1.0, movables=6),
        (
            "7e3ae7476e48a0efe09f38d8c0b5e3d489528f876ecf87a3b093bb35de8c129e",
            "ce6996d4c8d8a95b27fbd118b5660dc0791eceea0e63eb03fbc109f5ce49dc07",
            "db5fe6ea29119986f26be8dc70636bac0461f2b510f47a08937ca82cf4692a9e",
        ),
    ),
}


def backend():
    pytest.importorskip("numba")
    return get_backend("numba")


def test_existing_configs_draw_the_same_problems_as_before():
    be = backend()
    for what, (cfg, digests) in BEFORE.items():
        seeds = range(2 if cfg.height < 32 else 1)  # maze32's filters reject many draws: one seed
        assert (
            tuple(random_problem(cfg, seed, backend=be).digest for seed in seeds) == digests[: len(seeds)]
        ), what


def test_names_beyond_62_are_unique_and_the_first_62_unchanged():
    assert [movable_name(k) for k in range(62)] == list(NAMES)
    names = [movable_name(k) for k in range(200)]
    assert len(set(names)) == 200 and movable_name(62) == "m62"
    cfg = GeneratorConfig(
        height=32,
        width=32,
        rooms=(2, 2),
        room_size=(10, 13),
        movables=70,
        shapes=(("1x1", 1.0),),
        require_pushable_alone=False,
        nontrivial=False,
    )
    p = random_problem(cfg, 0)
    assert len(p.movables) == 70 and problem_errors(p) == [] and p.movables[-1].name == "m69"
    assert io.parse_json(io.format_json(p)).digest == p.digest  # JSON holds any name
    with pytest.raises(Exception, match="one letter or digit"):
        io.format_text(p)  # the text format holds one character a movable


@pytest.mark.parametrize(
    "bad",
    [
        dict(narrow_bias=-1.5),
        dict(goal_radius=-1),
        dict(repair_rounds=-1),
        dict(corridor_margin=-2),
        dict(wall_margin=-1),
        dict(movables=0),
    ],
)
def test_bad_large_n_settings_are_refused(bad):
    with pytest.raises(ValueError):
        GeneratorConfig(**bad)


def test_rooms64_draws_what_it_says():
    """Goals within goal_radius of their starts, no footprint wholly within corridor_margin of a narrow
    cell or wall_margin of a wall, every movable pushable alone (the filter, after the repair)."""
    be = backend()
    cfg = scale.scaled("rooms64", 32, 12)
    assert (cfg.height, cfg.rooms, cfg.goal_radius, cfg.narrow_bias, cfg.wall_margin) == (
        32,
        (2, 2),
        4,
        -1.0,
        1,
    )
    from scipy import ndimage

    for seed in range(2):
        p = random_problem(cfg, seed, backend=be)
        near = ndimage.binary_dilation(
            generate.narrow_cells(p.walls, cfg.corridor_width),
            np.ones((3, 3), bool),
            iterations=cfg.corridor_margin,
        )
        near |= ndimage.binary_dilation(p.walls, np.ones((3, 3), bool), iterations=cfg.wall_margin)
        for m in p.movables:
            assert abs(m.start[0] - m.goal[0]) + abs(m.start[1] - m.goal[1]) <= cfg.goal_radius
            for anchor in (m.start, m.goal):
                cells = m.shape.footprint(anchor)
                assert not near[cells[:, 0], cells[:, 1]].all()
        assert be.is_pushable([PushQuery(p.walls, m.shape, m.start, m.goal) for m in p.movables]).all()


def test_repair_redraws_only_the_movables_that_fail_alone():
    """A first draw of 40 movables on 48x48 has a movable that cannot reach its goal alone (the
    filter would reject the whole draw); the repaired draw passes and keeps every other movable."""
    be = backend()
    cfg = scale.scaled("rooms64", 48, 40)
    plain = replace(cfg, repair_rounds=0)

    def alone(p):
        return be.is_pushable([PushQuery(p.walls, m.shape, m.start, m.goal) for m in p.movables])

    failing = 0
    for seed in range(3):
        before = generate._draw(plain, np.random.default_rng([seed, 0]), "p", be)
        after = generate._draw(cfg, np.random.default_rng([seed, 0]), "p", be)
        ok = alone(before)
        failing += int((~ok).sum())
        assert alone(after).all()
        kept = {(m.shape, m.start, m.goal) for m, good in zip(before.movables, ok, strict=True) if good}
        assert kept <= {(m.shape, m.start, m.goal) for m in after.movables}
    assert failing > 0


def test_late_settings_at_their_defaults_leave_the_records_config_hash_alone():
    from .test_configs import composed

    for gen in ("maze32", "rooms64"):
        body = experiment.record_config(composed(f"generator={gen}"))["generator"]
        assert ("goal_radius" in body) == (gen == "rooms64")
    assert set(generate.LATE_DEFAULTS) <= {f for f in GeneratorConfig.__dataclass_fields__}


def test_a_scale_cell_plans_and_replays():
    backend()
    out = scale.cell(8, 32, 0, "numba", "elplan", "rooms64")
    assert out["queries"] == 8 + 2 * 8 * 7 and out["status"] in ("solved", "unsolvable", "limit")
    if out["status"] == "solved":  # cell() replays every plan; here again, for the test
        p = random_problem(scale.scaled("rooms64", 32, 8), 0, backend="numba")
        assert replay(p, scale.planned(p, "elplan", get_backend("numba"), True).moves).ok
    assert out["total_s"] >= out["plan_s"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_64_movables_on_64x64_end_in_60_s_with_the_graph_in_5_s(seed):
    """Seed 1 is solved; seed 0 has no linear plan (three movables lock each other), which ELPLAN's
    learning Plan() proves at its first failure (chronological Plan() ran past 60 s)."""
    backend()
    out = scale.cell(64, 64, seed, "numba", "elplan", "rooms64")
    assert out["total_s"] <= 60 and out["graph_s"] <= 5
    assert out["status"] == "solved" if seed else "lock each other" in out["reason"]


@pytest.mark.slow
def test_the_scale_table_runs_each_cell_in_its_own_process():
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "scale.py"),
            "--n",
            "6",
            "10",
            "--sizes",
            "32",
            "--seeds",
            "0",
            "--timeout",
            "60",
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # this checkout's package
    rows = [
        line
        for line in done.stdout.splitlines()
        if line.startswith(("| rooms64 | 6 | 32 |", "| rooms64 | 10 | 32 |"))
    ]  # not the summary
    assert len(rows) == 2 and all("| solved |" in r or "| unsolvable |" in r for r in rows), done.stdout


def test_the_sequential_planner_asks_forward_maps_in_capped_batches(monkeypatch):
    """A state's successors at n = 64 on 64x64 once asked 64 dense 64 MiB maps in one batch (4.5 GiB):
    the batches now hold at most FORWARD_MAP_BYTES of maps, and the maps are the same, in order."""
    from ppp_jax.planners import sequential
    from ppp_jax.world import Shape

    be = get_backend("reference")
    sizes = []

    class Counting:
        def forward_maps(self, queries, costs):
            sizes.append(len(queries))
            return be.forward_maps(queries, costs)

    walls = np.ones((8, 8), bool)
    walls[1:-1, 1:-1] = False
    queries = [PushQuery(walls, Shape(((0, 0),)), (r, 3), (r, 3), (6, 6)) for r in (2, 3, 4, 5, 2)]
    monkeypatch.setattr(sequential, "FORWARD_MAP_BYTES", 2 * 4 * (8 * 8) ** 2)  # two 8x8 maps
    maps = list(sequential.chunked_forward_maps(Counting(), queries, sequential.Costs()))
    assert sizes == [2, 2, 1]
    assert all(np.array_equal(a, b) for a, b in zip(maps, be.forward_maps(queries), strict=True))


def fresh_cell(generator: str, n: int, size: int, seed: int, timeout: float) -> dict:
    """One scale run in a fresh process (its own peak memory) under a CPU limit of ``timeout`` s."""
    from types import SimpleNamespace

    args = SimpleNamespace(timeout=timeout, wall_factor=20.0, backend="numba", planner="elplan", learn=True)
    return scale.run_cell(generator, n, size, seed, args)


@pytest.mark.slow
def test_256_movables_on_128x128_with_near_goals_plan_in_60_s():
    """Issue 26: seed 0 is solved (replayed by the run) within 60 CPU s, its graph within 5 s, peak under
    2 GiB; most pair tests settled without a kernel call."""
    backend()
    out = fresh_cell("big:near", 256, 128, 0, 60)
    assert (
        out["status"] == "solved" and out["total_s"] <= 60 and out["graph_s"] <= 5 and out["peak_mib"] < 2048
    )
    assert out["settled"] > 0.95 and out["gen_s"] < 0.1 * out["plan_s"]


@pytest.mark.slow
def test_400_movables_on_192x192_end_with_a_verdict_in_120_s():
    backend()
    out = fresh_cell("big:near", 400, 192, 0, 120)
    assert out["status"] in ("solved", "unsolvable") and out["total_s"] <= 120 and out["failure"] != "limit"
