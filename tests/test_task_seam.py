"""The task seam: a third world (tests/corridor_world.py, outside ppp_jax) runs through
experiment.run and through the Hydra app, the records and its own table, with a setting, a table
and a backend list of its own, touching no shared module."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from ppp_jax import records, tables
from ppp_jax import task as tasks
from ppp_jax.errors import InputError
from ppp_jax.experiment import run

from . import corridor_world
from .corridor_world import COLUMNS, CorridorTask

ROOT = Path(__file__).resolve().parent.parent
CONF = ROOT / "tests" / "fixtures" / "corridor_conf"


@pytest.fixture
def corridor_task(monkeypatch):
    monkeypatch.setenv(tasks.EXTRA, "tests.corridor_world")
    tasks.register(corridor_world.TASK)
    yield
    tasks.unregister("corridor")


def corridor_cfg(tmp_path, **experiment) -> dict:
    return {
        "experiment": {"name": "corridor", "kind": "corridor", "problems_per_n": 3, **experiment},
        "backend": {"name": "auto"},
        "out_dir": str(tmp_path),
        "progress": False,
    }


def test_a_third_world_runs_through_the_sweep_the_records_and_a_table(tmp_path, corridor_task):
    cfg = corridor_cfg(tmp_path)
    df = run(cfg)
    assert list(df.columns) == list(COLUMNS)
    assert len(df) == 6 and set(df["status"]) == {"solved"} and df["plan_valid"].all()
    assert set(df["backend"]) == {"reference"}  # its only backend, whatever is installed
    back = records.read([tmp_path])
    # pushes: the box starts at column 1 or 2 and ends at column n + 2
    expected = {(n, i): n + 1 - i % 2 for n in (2, 4) for i in range(3)}
    assert {(int(r.n), int(r.index)): int(r.pushes) for r in back.itertuples()} == expected
    built = tables.build_tables(back, bootstrap=20)
    table = built["corridor"]
    assert table.loc[("Average pushes", "ours"), 2] == pytest.approx((3 + 2 + 3) / 3)
    assert table.loc[("Average pushes", "ours"), 4] == pytest.approx((5 + 4 + 5) / 3)
    assert table.loc[("Average pushes", "paper"), 4] == 4.5  # the paper values its spec carries
    report = tables.markdown_report(built)
    assert report.startswith("# Corridor world") and "Corridor: pushes per problem" in report
    assert run(cfg)["pushes"].tolist() == df["pushes"].tolist()  # resumed, not re-planned


def test_the_third_worlds_own_setting_is_typed_checked_and_hashed(tmp_path, corridor_task):
    wide = run(corridor_cfg(tmp_path / "wide", corridor_width=3))
    assert set(wide["width"]) == {3}
    assert set(run(corridor_cfg(tmp_path / "narrow"))["width"]) == {1}  # its schema's default
    assert wide["config_hash"].iloc[0] != records.read([tmp_path / "narrow"])["config_hash"].iloc[0]
    with pytest.raises(InputError, match=r"^experiment\.corridor_width: must be an integer from 1 to 9"):
        run(corridor_cfg(tmp_path / "bad", corridor_width=0))
    with pytest.raises(InputError, match=r"^experiment\.exact_labels: unknown key"):  # the pushing world's
        run(corridor_cfg(tmp_path / "bad", exact_labels=True))
    with pytest.raises(InputError, match=r"^backend\.name: must be one of reference, got 'numba'"):
        run({**corridor_cfg(tmp_path / "bad"), "backend": {"name": "numba"}})


def sweep_app(*overrides: str, tmp_path: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, tasks.EXTRA: "tests.corridor_world", "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [
            sys.executable,
            str(ROOT / "experiments" / "sweep.py"),
            f"hydra.searchpath=[file://{CONF}]",
            "experiment=corridor",
            f"out_dir={tmp_path}",
            "tables.bootstrap=20",
            "hydra.run.dir=" + str(tmp_path / "hydra"),
            *overrides,
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
    )


def test_a_third_world_runs_through_the_hydra_app_with_its_own_setting(tmp_path):
    done = sweep_app("experiment.corridor_width=2", tmp_path=tmp_path / "rec")
    assert done.returncode == 0, done.stderr
    assert "# Corridor world" in done.stdout and "Corridor: pushes per problem" in done.stdout
    df = records.read([tmp_path / "rec"])
    assert len(df) == 6 and df["plan_valid"].all() and set(df["width"]) == {2}
    assert set(df["backend"]) == {"reference"}  # backend=auto, resolved by the world
    assert (tmp_path / "rec" / "tables" / "corridor.md").exists()
    bad = sweep_app("experiment.corridor_width=0", tmp_path=tmp_path / "bad")
    assert bad.returncode == 2 and "experiment.corridor_width: must be an integer from 1 to 9" in bad.stderr
    assert not (tmp_path / "bad" / "n2").exists()
    typo = sweep_app("experiment.corridor_widht=2", tmp_path=tmp_path / "typo")
    assert typo.returncode == 2 and "corridor_widht" in typo.stderr


def test_records_of_two_worlds_or_of_no_known_world_are_refused(corridor_task):
    mixed = pd.DataFrame({"mode": ["walk", "graph"]})
    with pytest.raises(InputError, match="do not belong to one task"):
        tasks.of_modes(mixed["mode"])
    with pytest.raises(InputError, match="unknown task kind 'sokoban'"):
        tasks.get("sokoban")
    with pytest.raises(ValueError, match="already belongs to task 'ppp'"):
        tasks.register(type("Clash", (CorridorTask,), {"kind": "clash", "modes": ("graph",)})())


def test_a_world_module_that_cannot_be_imported_is_one_line_naming_it(monkeypatch):
    monkeypatch.setenv(tasks.EXTRA, "tests.no_such_world")
    with pytest.raises(
        InputError, match=r"^PPP_JAX_TASKS: cannot import the world module 'tests.no_such_world'"
    ):
        tasks.tasks()
