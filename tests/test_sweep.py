"""The Hydra sweep end to end on tiny problems: records, failures as rows, resume, launchers."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from ppp_jax import records
from ppp_jax.io import parse_json
from ppp_jax.simulate import replay

from .doc_commands import hydra_app

ROOT = Path(__file__).resolve().parent.parent
TINY = ["generator=tiny", "experiment.problems_per_n=2", "backend=reference", "progress=false"]


def sweep(tmp_path: Path, *overrides: str, check: bool = True) -> subprocess.CompletedProcess:
    """``python experiments/sweep.py`` with ``overrides``, in this process (as tests/doc_commands.py
    runs the documented sweeps: the entry point's ``__main__`` block, Hydra and its exit code)."""
    flags = [o for o in overrides if o.startswith("-")]
    overrides = tuple(o for o in overrides if not o.startswith("-"))
    cmd = [
        str(ROOT / "experiments" / "sweep.py"),
        *flags,
        f"out_dir={tmp_path / 'rec'}",
        f"hydra.sweep.dir={tmp_path / 'multirun'}",
        f"hydra.run.dir={tmp_path / 'run'}",
        *TINY,
        *overrides,
    ]
    proc = subprocess.CompletedProcess(cmd, *hydra_app(cmd, tmp_path))
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


#: A small multirun: two jobs (n = 2, 3), the one-process (basic) launcher unless told otherwise.
SMALL = ("-m", "n=2,3", "chunk=0", "tables.bootstrap=50")
#: The records' columns that differ between two runs of one config: the times, and the config's out_dir.
TIMES = ["precedence_s", "perturb_s", "search_s", "paths_s", "total_s", "kernel_s"]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """The small multirun in one process, shared by the tests that read it."""
    tmp = tmp_path_factory.mktemp("basic")
    return tmp, sweep(tmp, *SMALL)


def comparable(df):
    """``df`` less what two runs of one config may differ in, in a fixed row order."""
    import json

    out = df.drop(columns=TIMES).sort_values(["n", "index", "mode"]).reset_index(drop=True)
    out["config"] = [
        json.dumps({k: v for k, v in json.loads(c).items() if k != "out_dir"}, sort_keys=True)
        for c in out["config"]
    ]
    return out


def test_multirun_writes_one_record_file_per_job_and_every_plan_replays(small_run):
    tmp_path, proc = small_run
    files = sorted((tmp_path / "rec").rglob("*.parquet"))
    assert [f.relative_to(tmp_path / "rec").as_posix() for f in files] == [
        "n2/chunk0.parquet",
        "n3/chunk0.parquet",
    ]
    df = records.read([tmp_path / "rec"])
    assert len(df) == 2 * 2 * 2  # n values x problems x modes
    assert set(df["status"]) <= set(records.OUTCOMES)
    assert df["config_hash"].nunique() == 1 and df["git_revision"].notna().all()
    solved = df[df["status"] == "solved"]
    assert len(solved) > 0 and solved["plan_valid"].all()
    for _, row in solved.iterrows():
        assert replay(parse_json(row["problem_json"], "records"), row["moves"]).ok
    assert proc.stdout.count("[job]") == 2
    # the multirun ends with Tables II-IV, printed and written beside the records
    assert "## Table II" in proc.stdout and "## Table IV" in proc.stdout
    written = {p.name for p in (tmp_path / "rec" / "tables").iterdir()}
    assert {"table2.md", "table2.csv", "table2.tex"} <= written


def test_a_failing_problem_becomes_an_error_row_the_rest_survive_and_the_sweep_says_so(tmp_path):
    proc = sweep(tmp_path, "experiment.n_values=[2]", "experiment.fail_index=1", check=False)
    df = records.read([tmp_path / "rec"])
    assert len(df) == 4
    bad = df[df["index"] == 1]
    assert (bad["status"] == "error").all() and bad["reason"].str.contains("injected failure").all()
    assert (df[df["index"] == 0]["status"] != "error").all()
    # exit code 3 (docs/cli.md), one summary line at the end, error rows marked in the tables
    summary = "2 of 4 rows are errors; first: n=2 index 1 graph: RuntimeError: injected failure at problem 1"
    assert proc.returncode == 3 and summary in proc.stderr.strip().splitlines()[-1], proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "Error rows (left out of every statistic)" in proc.stdout
    # allow_errors: exit 0, the same records resumed (it does not change the config hash)
    again = sweep(
        tmp_path,
        "experiment.n_values=[2]",
        "experiment.fail_index=1",
        "experiment.allow_errors=true",
        "tables.print=false",
    )
    assert "0 problems planned, 4 rows resumed" in again.stdout and summary in again.stderr


def test_a_rerun_skips_finished_work_and_refuses_a_changed_config(tmp_path):
    sweep(tmp_path, "experiment.n_values=[2]", "tables.print=false")
    before = records.read([tmp_path / "rec"])
    again = sweep(tmp_path, "experiment.n_values=[2]", "tables.print=false")
    assert "2 problems planned" not in again.stdout and "0 problems planned" in again.stdout
    after = records.read([tmp_path / "rec"])
    assert after.drop(columns=["total_s"]).equals(before.drop(columns=["total_s"]))
    changed = sweep(tmp_path, "experiment.n_values=[2]", "planner.eps=2.0", "tables.print=false", check=False)
    assert changed.returncode == 2 and "another configuration" in changed.stderr
    assert "Traceback" not in changed.stderr


def test_joblib_launcher_runs_jobs_in_parallel_processes_with_the_one_process_records(tmp_path, small_run):
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher")
    proc = sweep(tmp_path, *SMALL, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2")
    assert "Joblib.Parallel(n_jobs=2" in proc.stdout + proc.stderr
    parallel, alone = records.read([tmp_path / "rec"]), records.read([small_run[0] / "rec"])
    assert len(parallel) == 8 and comparable(parallel).equals(comparable(alone))
    assert (tmp_path / "rec" / "tables" / "table2.md").read_text() != ""  # the callback ran in the parent


def test_paper_tables_runs_its_jobs_on_every_core_largest_n_first():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=paper_tables"], return_hydra_config=True)
        alone = compose(
            "config", overrides=["experiment=paper_tables", "hydra/launcher=basic"], return_hydra_config=True
        )
    assert "JoblibLauncher" in cfg.hydra.launcher._target_ and cfg.hydra.launcher.n_jobs == -1
    assert "BasicLauncher" in alone.hydra.launcher._target_
    assert cfg.hydra.sweeper.params.n == "range(10,2,-1)" and cfg.experiment.n_values == list(range(3, 11))


@pytest.mark.slow
def test_submitit_local_launcher_runs_the_sweep(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep(tmp_path, "-m", "n=2", "chunk=0", "hydra/launcher=submitit_local", "tables.print=false")
    assert len(records.read([tmp_path / "rec"])) == 4


def test_lee_kim_table1_experiment_records_every_method_and_prints_table1(tmp_path):
    """With ``backend=auto`` (the default): the tabletop world's fastest backend here, never numba
    (every row was ``error: unknown backend 'numba'`` and the table said "Solved 0%")."""
    from ppp_jax import budget
    from ppp_jax.tabletop.motion import BACKENDS

    proc = sweep(
        tmp_path,
        "experiment=lee_kim_table1",
        "experiment.n_values=[15]",
        "tables.bootstrap=50",
        "backend=auto",
    )
    df = records.read([tmp_path / "rec"])
    assert sorted(df["mode"].unique()) == ["clearance", "srivastava"] and len(df) == 4
    assert (df["status"] == "solved").all() and df["plan_valid"].all()
    assert set(df["backend"]) == {budget.default_backend(BACKENDS)} and "numba" not in set(df["backend"])
    assert (df[df["mode"] == "clearance"]["duplicated"] == 0).all()
    assert "Table 1 (Lee & Kim)" in proc.stdout and "(paper 3.4)" in proc.stdout
    assert "Goal reached" not in proc.stdout + proc.stderr  # planner logging stays quiet


@pytest.mark.slow
def test_ray_launcher_in_local_mode_runs_the_sweep(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    sweep(
        tmp_path,
        "-m",
        "n=2",
        "chunk=0",
        "hydra/launcher=ray",
        "+hydra.launcher.ray.init.num_cpus=1",
        "tables.print=false",
    )
    assert len(records.read([tmp_path / "rec"])) == 4


def test_backend_auto_is_numba_on_a_cpu_when_installed_else_jax(monkeypatch, tmp_path):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from ppp_jax import budget, configs
    from ppp_jax.io import load_problem

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[f"out_dir={tmp_path}"])  # the sweep's default backend: auto
    plain = OmegaConf.to_container(cfg, resolve=True)
    plain.pop("hydra", None)
    assert plain["backend"]["name"] == "auto"
    corridor = load_problem(ROOT / "examples" / "corridor.txt")
    has_numba = budget.available("numba")
    assert configs.validate(plain)["backend"]["name"] == ("numba" if has_numba else "jax")
    assert budget.choose_backend(corridor) == ("numba" if has_numba else "reference")
    monkeypatch.setattr(budget, "available", lambda module: module != "numba")
    assert (
        configs.validate(plain)["backend"]["name"] == "jax" and budget.choose_backend(corridor) == "reference"
    )
    monkeypatch.setattr(budget, "available", lambda module: True)
    monkeypatch.setenv("JAX_PLATFORMS", "cuda,cpu")  # an accelerator: JAX's batched path
    assert configs.validate(plain)["backend"]["name"] == "jax"
