"""The JAX path's cold start: few programs, compiled once (warm-up), loaded from the persistent cache.

Programs are counted from JAX's own monitoring events (``ppp_jax.kernels.compiles``), never timed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ppp_jax import warmup
from ppp_jax.generate import SHAPES
from ppp_jax.world import Shape

ROOT = Path(__file__).resolve().parent.parent
KERNELS = {"jit(port_graph)", "jit(port_search)", "jit(cost_map)", "jit(c_path)"}
pytest.importorskip("jax")


def sweep_report(tmp_path: Path, cache: Path, out: str) -> dict:
    """Run the README's main job on the tiny generator (n = 3..10, two problems each) on JAX in a
    fresh process with the persistent cache ``cache``; the compile report it writes at exit."""
    report = tmp_path / f"{out}.json"
    env = {
        **os.environ,
        "PPP_JAX_CACHE": str(cache),
        "PPP_JAX_COMPILE_REPORT": str(report),
        "JAX_PLATFORMS": "cpu",
    }
    run = subprocess.run(
        [
            sys.executable,
            str(ROOT / "experiments" / "sweep.py"),
            "backend=jax",
            "generator=tiny",
            "experiment.problems_per_n=2",
            f"out_dir={tmp_path / out}",
            "tables.print=false",
            "progress=false",
            "experiment.allow_errors=true",
        ],  # 12x12 maps hold no 9 or 10 movables
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(report.read_text())


def test_the_default_sweep_compiles_each_kernel_once_per_grid_bucket_then_loads_them(tmp_path):
    """A cold sweep over n = 3..10 (one grid bucket, 1x1 and 2x2-class shapes, batches of every
    length) needs one program per kernel and at most 12 in all; a second process with the same
    cache compiles none and loads the same programs."""
    cold = sweep_report(tmp_path, tmp_path / "cache", "cold")
    assert set(cold["compiled"]) >= KERNELS and not cold["loaded"]
    assert all(cold["compiled"][k] == 1 for k in KERNELS)
    assert sum(cold["compiled"].values()) <= 12
    warm = sweep_report(tmp_path, tmp_path / "cache", "warm")
    assert {k: v for k, v in warm["compiled"].items() if k in KERNELS} == {}
    assert {k: warm["loaded"].get(k) for k in KERNELS} == dict.fromkeys(KERNELS, 1)


def test_a_warmed_bucket_serves_real_queries_without_a_new_trace():
    """After :func:`warmup.warm` on a grid size, queries of other grids in the same bucket (and
    shapes of the same class) trace nothing new: the warm-up covers what a sweep asks (grids of at
    most half the bucket's cells, so every query fits the first anchor cap)."""
    from ppp_jax.backends import get_backend
    from ppp_jax.kernels import batch
    from ppp_jax.queries import PushQuery
    from ppp_jax.reference import valid_anchors

    shapes = [Shape(SHAPES[k]) for k in ("1x1", "2x2", "1x2")]
    warmup.warm([(12, 12)], shapes)
    before = dict(batch.TRACES)
    rng = np.random.default_rng(5)
    be = get_backend("jax")
    asked = 0
    for h, w in ((12, 12), (9, 14), (11, 7)):
        grid = rng.random((h, w)) < 0.15
        grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = True
        for shape in shapes:
            ok = [tuple(int(v) for v in a) for a in np.argwhere(valid_anchors(grid, shape))]
            covered = set(shape.cells_at(ok[0])) | set(shape.cells_at(ok[-1]))
            robot = next(
                tuple(int(v) for v in c)
                for c in np.argwhere(~grid)
                if tuple(int(v) for v in c) not in covered
            )
            q = PushQuery(grid, shape, ok[0], ok[-1], robot, None)
            be.is_pushable([q, q])
            be.reachable_contacts([q])
            be.push_c_paths([q])
            be.cost_maps([q])
            asked += 1
    assert asked == 9 and dict(batch.TRACES) == before


def test_warmup_command_names_a_bad_grid_or_shape():
    from ppp_jax.cli import main

    assert main(["warmup", "--grid", "32by32"]) == 2
    assert main(["warmup", "--shapes", "3x3"]) == 2
