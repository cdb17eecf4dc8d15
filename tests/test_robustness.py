"""Bad input and big input (issue 13): every mistake one line with exit 2 and no file left behind;
bounded costs, failing writers, stale temporary files, the COF range, the size guard, the progress
line, a linear-time replay, and a hypothesis test driving the CLI with random flags and files."""

from __future__ import annotations

import io as stdio
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ppp_jax import budget, cli, files, io, render
from ppp_jax.errors import InputError
from ppp_jax.progress import CountingBackend, Progress
from ppp_jax.queries import MAX_COST, Costs, PushQuery
from ppp_jax.simulate import InvalidMove, apply_move, replay

ROOT = Path(__file__).resolve().parent.parent
ONE_BOX = ROOT / "examples" / "one_box.txt"
CORRIDOR = ROOT / "examples" / "corridor.txt"
SCENES = sorted((ROOT / "examples" / "tabletop").glob("*.scene.txt"))


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """``ppp_jax.cli.main(argv)`` in-process: (exit code, stdout, stderr); argparse's exits included."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exit_:
        code = int(exit_.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and ": error: " in lines[0], err
    for needle in needles:
        assert needle in lines[0], lines[0]


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*"))


# ------------------------------------------------------------------------------------- costs


def test_costs_at_the_bound_plan_and_beyond_it_are_refused(tmp_path, capsys):
    out = tmp_path / "p.json"
    code, _, err = run_cli(
        ["plan", ONE_BOX, "--transit-cost", MAX_COST, "--push-cost", MAX_COST, "--out", out], capsys
    )
    assert code == 0, err
    plan = json.loads(out.read_text())
    assert replay(io.load_problem(ONE_BOX), plan["moves"]).ok
    for flag, value in (
        ("--push-cost", MAX_COST + 1),
        ("--push-cost", 2**31),
        ("--push-cost", 2**30),
        ("--transit-cost", 0),
        ("--transit-cost", -3),
    ):
        code, _, err = run_cli(["plan", ONE_BOX, flag, value, "--out", tmp_path / "q.json"], capsys)
        assert_one_line_error(code, err, flag, f"from 1 to {MAX_COST}", str(value))
    assert not (tmp_path / "q.json").exists()
    with pytest.raises(ValueError, match=f"from 1 to {MAX_COST}"):
        Costs(1, MAX_COST + 1)


@pytest.mark.slow  # compiles the cost-map kernel with a ring of MAX_COST planes (~10 s)
def test_the_jax_kernel_agrees_with_the_reference_at_the_largest_costs():
    from ppp_jax.backends import get_backend

    problem = io.load_problem(CORRIDOR)
    m = problem.movables[0]
    query = PushQuery(problem.walls, m.shape, m.start, m.goal)
    costs = Costs(MAX_COST, MAX_COST - 1)
    want = get_backend("reference").cost_maps([query], costs)[0]
    got = get_backend("jax").cost_maps([query], costs)[0]
    assert np.array_equal(got, want) and want[want < 2**30].max() > 16 * MAX_COST


# ----------------------------------------------------------------------------------- writers


@pytest.mark.parametrize(
    "argv",
    [
        ["show", ONE_BOX, "--png", "nodir/x.png"],
        ["show", ONE_BOX, "--cost-map", "nodir/c.png"],
        ["plan", ONE_BOX, "--gif", "nodir/x.gif"],
        ["plan", ONE_BOX, "--out", "nodir/x.json"],
        *([["retrieve", SCENES[0], "--gif", "nodir/x.gif"]] if SCENES else []),
    ],
)
def test_a_picture_or_plan_to_a_missing_folder_is_one_line_and_exit_two(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(argv, capsys)
    assert_one_line_error(code, err, "nodir/", "does not exist")
    assert leftovers(tmp_path) == []


def test_writers_turn_os_errors_into_one_line_input_errors(tmp_path):
    problem = io.load_problem(ONE_BOX)
    (tmp_path / "afile").write_text("x")
    for path in (tmp_path / "nodir" / "x.gif", tmp_path / "afile" / "x.gif", tmp_path):
        with pytest.raises(InputError, match="cannot write the file") as err:
            render.plan_gif(problem, "Rull", path, max_frames=2)
        assert "\n" not in str(err.value) and str(path) in str(err.value)
    with pytest.raises(InputError, match="does not exist"):
        io.save_plan({"status": "solved", "moves": "", "planner": "x"}, tmp_path / "nodir" / "p.json")
    assert leftovers(tmp_path) == ["afile"]


def test_stale_temporary_files_of_a_killed_writer_are_removed_on_the_next_write(tmp_path):
    target = tmp_path / "plan.json"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    host = files._host()
    stale_pid = tmp_path / f".plan.json.{host}-{dead.pid}.abc123.tmp"
    stale_old = tmp_path / ".plan.json.k3j4_x.tmp"  # the naming before pids, from a kill -9
    live = tmp_path / f".plan.json.{host}-{os.getppid()}.zz9.tmp"  # a running writer: kept
    other = tmp_path / ".other.json.k3j4_x.tmp"  # another target's: kept
    for p in (stale_pid, stale_old, live, other):
        p.write_text("half")
    old = time.time() - files.STALE_AGE_S - 60
    os.utime(stale_old, (old, old))
    files.write_text_atomic(target, "{}\n")
    assert target.read_text() == "{}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([target.name, live.name, other.name])


# ------------------------------------------------------------------------ problem mistakes


def test_a_cof_outside_the_footprint_is_refused_where_it_enters(tmp_path, capsys):
    text = ONE_BOX.read_text().rstrip("\n") + "\n[cof]\n"
    name = io.load_problem(ONE_BOX).movables[0].name
    bad = tmp_path / "bad.txt"
    bad.write_text(text + f"{name} 0.5 7\n")
    code, _, err = run_cli(["show", bad], capsys)
    assert_one_line_error(code, err, f"{bad}:", "outside the footprint", "x in [0, 1]")
    ok = tmp_path / "ok.txt"
    ok.write_text(text + f"{name} 0.5 1\n")  # on the footprint's edge: allowed
    assert run_cli(["show", ok], capsys)[0] == 0
    obj = json.loads(io.format_json(io.load_problem(ONE_BOX)))
    obj["movables"][0]["cof"] = [-40.0, 0.5]
    bad_json = tmp_path / "bad.json"
    bad_json.write_text(json.dumps(obj))
    code, _, err = run_cli(["plan", bad_json], capsys)
    assert_one_line_error(code, err, "field movables[0].cof", "y in [0, 1]")


def test_planner_refusals_name_the_file_not_the_problem(tmp_path, capsys):
    empty = tmp_path / "empty.txt"
    empty.write_text("[start]\n####\n#@ #\n####\n[goal]\n####\n# @#\n####\n")
    code, _, err = run_cli(["plan", empty], capsys)
    assert_one_line_error(code, err, f"{empty}: nothing to rearrange")
    code, _, err = run_cli(["plan", CORRIDOR, "--planner", "exact", "--state-budget", "10"], capsys)
    assert_one_line_error(code, err, f"{CORRIDOR}: the exact planner")


# --------------------------------------------------------------------------------- big input


def test_the_size_guard_refuses_with_the_estimate_and_the_budget(tmp_path, capsys):
    out = tmp_path / "p.json"
    code, _, err = run_cli(["plan", CORRIDOR, "--memory-budget", "1K", "--out", out], capsys)
    assert_one_line_error(
        code, err, "needs about", "on jax", "on reference", "memory budget of", "--memory-budget"
    )
    assert not out.exists()
    code, _, err = run_cli(["plan", CORRIDOR, "--memory-budget", "lots"], capsys)
    assert_one_line_error(code, err, "--memory-budget")
    assert budget.parse_size("512M") == 512 << 20 and budget.parse_size("1.5G") == 3 << 29
    assert budget.parse_size("2") == 2 << 30 and 0 < budget.default_budget() < budget.machine_memory()
    problem = io.load_problem(CORRIDOR)
    small, large = budget.estimate(problem, "reference"), budget.estimate(problem, "jax")
    assert 0 < small.bytes < large.bytes and small.states == large.states > 0


def test_auto_picks_the_reference_for_small_problems_and_jax_for_large_ones(monkeypatch):
    from dataclasses import replace

    from ppp_jax.world import Problem

    monkeypatch.setattr(budget, "available", lambda module: module != "numba")  # without the numba extra
    small = io.load_problem(CORRIDOR)
    assert budget.choose_backend(small) == "reference"
    walls = np.zeros((40, 40), bool)
    walls[[0, -1], :] = walls[:, [0, -1]] = True
    movables = tuple(
        replace(m, start=(m.start[0] + 3, m.start[1] + 3), goal=(m.goal[0] + 3, m.goal[1] + 3))
        for m in small.movables
    )
    assert budget.choose_backend(Problem("room", walls, (1, 1), None, movables)) == "jax"


def test_the_guard_refuses_only_when_no_backend_fits_and_names_the_one_that_would(monkeypatch, capsys):
    """``auto`` falls back to the next installed backend that fits; a named backend that does not fit
    is refused with the one that would; the header line says which runs and its estimate."""
    monkeypatch.setattr(budget, "available", lambda module: True)  # every backend installed
    problem = io.load_problem(CORRIDOR)
    est = {b: budget.estimate(problem, b).bytes for b in ("numba", "jax", "reference")}
    assert est["reference"] < est["numba"] < est["jax"]  # the corridor is tiny: the process base dominates
    between = (est["reference"] + est["numba"]) // 2
    assert budget.choose(problem, "auto", est["jax"], "p").backend == "numba"  # the fastest on a CPU
    assert budget.choose(problem, "auto", between, "p").backend == "reference"  # numba and jax do not fit
    with pytest.raises(
        InputError,
        match=r"needs about .* on jax, .*the reference backend would fit .*"
        r"use --backend reference, or raise --memory-budget",
    ):
        budget.choose(problem, "jax", between, "p")
    with pytest.raises(InputError, match="no installed backend fits"):
        budget.choose(problem, "auto", est["reference"] - 1, "p")
    code, out, err = run_cli(["plan", CORRIDOR, "--memory-budget", f"{between >> 10}K"], capsys)
    assert code == 0 and err.startswith("ppp-jax: corridor: ") and "backend reference (auto)" in err


def test_auto_takes_the_worlds_first_installed_backend_and_jax_on_an_accelerator(monkeypatch):
    from ppp_jax.tabletop.motion import BACKENDS as TABLETOP

    monkeypatch.setattr(budget, "available", lambda module: True)
    assert budget.default_backend() == "numba" and budget.default_backend(TABLETOP) == "reference"
    monkeypatch.setattr(budget, "available", lambda module: module != "numba")
    assert budget.default_backend() == "jax" and budget.default_backend(TABLETOP) == "reference"
    monkeypatch.setenv("JAX_PLATFORMS", "cuda,cpu")
    assert budget.default_backend() == "jax" and budget.default_backend(TABLETOP) == "jax"


def test_the_memory_estimates_follow_the_calibrated_model():
    """The figures of ``benchmarks/memory.py`` (docs/benchmarks.md): on a 128x128 map with 16 movables
    the numba estimate is 1.53 GiB (measured peak 0.77 GiB) and JAX's 2.37 GiB (1.44 GiB); the
    sequential planner adds its batch of maps and its open list."""
    from ppp_jax.generate import rooms_and_corridors
    from ppp_jax.world import Movable, Problem, Shape

    walls = rooms_and_corridors(np.random.default_rng(0), 128, 128, (8, 8), (8, 13), 3)
    free = [(int(r), int(c)) for r, c in np.argwhere(~walls)]
    problem = Problem("big", walls, free[0], None, (Movable("A", Shape(((0, 0),)), free[1], free[2]),))
    numba, jax = budget.estimate(problem, "numba"), budget.estimate(problem, "jax")
    h, w = walls.shape
    anchors, cells = int((~walls).sum()), int((~walls).sum())
    lazy = anchors * h * w * 4 + budget.NUMBA_QUEUE_BYTES * anchors * cells
    assert numba.bytes == budget.BASE["numba"] + max(lazy, (h * w) ** 2 * 4 + 12 * 49 * cells)
    dense = (h * w) ** 2 * 4  # a perturbation's dense map, and on JAX the kernels' planes beside it
    assert budget.BASE["jax"] + dense < jax.bytes < budget.BASE["jax"] + 2 * dense
    assert budget.estimate(problem, "jax", "lplan").bytes < jax.bytes  # C-paths only, no dense map
    assert budget.estimate(problem, "numba", "sequential").bytes > numba.bytes
    assert budget.estimate(problem, "numba", queues=2).bytes > numba.bytes  # two FIFO queues


def test_the_progress_line_counts_the_queries_answered_and_leaves_the_plan_alone():
    from ppp_jax.backends import get_backend
    from ppp_jax.planners import plan_problem

    problem = io.load_problem(CORRIDOR)
    plain = plan_problem(problem, backend="reference")

    class Slow(CountingBackend):
        def push_c_paths(self, queries, costs=Costs()):
            time.sleep(0.05)
            return super().push_c_paths(queries, costs)

    backend, stream = Slow(get_backend("reference"), piece=1), stdio.StringIO()
    with Progress(backend, stream, period=0.01) as progress:
        counted = plan_problem(problem, backend=backend)
    assert counted.moves == plain.moves and counted.status == plain.status
    lines = stream.getvalue().splitlines()
    assert progress.lines == len(lines) >= 1 and lines[0].startswith("ppp-jax: planning on reference")
    assert sum(backend.counts.values()) > 0 and "push_c_paths" in backend.counts
    queries = [
        PushQuery(problem.walls, m.shape, m.start, g) for m in problem.movables for g in (m.goal, m.start)
    ]
    assert list(CountingBackend(get_backend("reference"), piece=1).is_pushable(queries)) == list(
        get_backend("reference").is_pushable(queries)
    )


# ------------------------------------------------------------------------------------ replay


def test_replay_keeps_its_occupancy_in_step_with_a_fresh_one_on_random_moves():
    problem = io.load_problem(ROOT / "examples" / "two_by_two.txt")
    rng = random.Random(0)
    for _ in range(30):
        moves = "".join(rng.choice("udlrUDLR") for _ in range(rng.randint(1, 60)))
        got = replay(problem, moves, require_goal=False)
        config, want_index, want_reason = problem.start, None, None
        for k, move in enumerate(moves):  # the old way: occupancy rebuilt for every move
            try:
                config = apply_move(problem, config, move)
            except InvalidMove as err:
                want_index, want_reason = k, str(err)
                break
            assert got.configs[k + 1] == config
        assert (got.error_index, got.reason) == (want_index, want_reason)


@pytest.mark.slow
def test_replay_of_a_million_moves_takes_the_same_time_per_move_on_a_large_map():
    """Linear in the plan's length: a move costs the same on a 5x7 and a 96x96 map."""
    from ppp_jax.world import Problem

    small = io.load_problem(ONE_BOX)
    walls = np.zeros((96, 96), bool)
    walls[[0, -1], :] = walls[:, [0, -1]] = True
    big = Problem("big", walls, (1, 1), None, small.movables)

    def per_move(problem) -> float:
        pair = next(m for m in ("lr", "rl", "ud", "du") if replay(problem, m, require_goal=False).ok)
        moves = pair * 200_000
        t0 = time.process_time()
        assert replay(problem, moves, require_goal=False).ok
        return (time.process_time() - t0) / len(moves)

    assert per_move(big) < 2.5 * per_move(small)


# ------------------------------------------------------------------------- the CLI, at random

FLAG_VALUES = {
    "--push-cost": st.integers(-3, 40),
    "--transit-cost": st.integers(-3, 40),
    "--eps": st.sampled_from(["-1", "0", "2.5", "nan", "inf", "x"]),
    "--limit": st.integers(-2, 6).map(str),
    "--planner": st.sampled_from(["elplan", "lplan", "flat", "basic", "exact", "nope"]),
    "--state-budget": st.integers(-1, 5000).map(str),
    "--memory-budget": st.sampled_from(["1K", "4G", "0", "x"]),
    "--level": st.integers(-1, 3).map(str),
    "--backend": st.sampled_from(["auto", "reference", "gpu"]),
}


def _mutate(text: str, data: st.DataObject) -> str:
    chars = list(text)
    for _ in range(data.draw(st.integers(0, 3), label="edits")):
        k = data.draw(st.integers(0, len(chars)), label="at")
        op = data.draw(st.sampled_from(["replace", "delete", "insert"]), label="op")
        ch = data.draw(st.sampled_from(list('#@A .B[]\n0-9:,"{}x')), label="char")
        if op == "insert" or k == len(chars):
            chars.insert(k, ch)
        elif op == "delete":
            del chars[k]
        else:
            chars[k] = ch
    return "".join(chars)


def _drive_cli(tmp_path: Path, data: st.DataObject, capsys) -> None:
    work = Path(tempfile.mkdtemp(dir=tmp_path))
    fmt = data.draw(st.sampled_from(["txt", "json"]), label="format")
    problem = io.load_problem(
        ONE_BOX if data.draw(st.booleans(), label="which") else ROOT / "examples" / "two_by_two.txt"
    )
    source = io.format_text(problem) if fmt == "txt" else io.format_json(problem)
    path = work / f"p.{fmt}"
    path.write_text(_mutate(source, data))
    out = work / "out" / "plan.json" if data.draw(st.booleans(), label="nodir") else work / "plan.json"
    argv = ["plan", str(path), "--out", str(out)]
    for flag in data.draw(
        st.lists(st.sampled_from(sorted(FLAG_VALUES)), max_size=3, unique=True), label="flags"
    ):
        argv += [flag, str(data.draw(FLAG_VALUES[flag], label=flag))]
    code, _, err = run_cli(argv, capsys)
    assert code in (0, 1, 2), (argv, err)
    assert "Traceback" not in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and ": error: " in err, (argv, err)
        assert not out.exists(), argv
    assert not [p for p in work.rglob("*.tmp")], argv
    if code == 0:
        assert replay(io.load_problem(path), json.loads(out.read_text())["moves"]).ok


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_the_cli_on_random_flags_and_mutated_files_exits_0_1_or_2_with_one_line_errors(
    tmp_path, capsys, data
):
    _drive_cli(tmp_path, data, capsys)


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_the_cli_at_random_bigger_profile(tmp_path, capsys, data):
    _drive_cli(tmp_path, data, capsys)
