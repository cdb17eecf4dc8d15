from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from ppp_jax.cli import main
from ppp_jax.simulate import replay

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_writes_a_plan_that_validates_and_replays(tmp_path, capsys):
    plan = tmp_path / "p.json"
    code, out, _ = run(capsys, "plan", str(EXAMPLES / "two_by_two.txt"), "--out", str(plan))
    assert code == 0 and "solved" in out
    data = json.loads(plan.read_text())
    assert data["status"] == "solved" and data["format"] == "ppp-jax-plan/1"
    from ppp_jax.io import load_problem

    assert replay(load_problem(EXAMPLES / "two_by_two.txt"), data["moves"]).ok
    code, out, _ = run(capsys, "validate", str(EXAMPLES / "two_by_two.txt"), str(plan))
    assert code == 0 and out.startswith("valid")


def test_validate_names_the_first_invalid_move_and_exits_one(tmp_path, capsys):
    plan = tmp_path / "bad.json"
    plan.write_text(json.dumps({"status": "solved", "moves": "uuuuuuu"}))
    code, out, _ = run(capsys, "validate", str(EXAMPLES / "two_by_two.txt"), str(plan))
    assert code == 1 and "invalid at move 7" in out and "wall" in out


def test_plan_reports_an_unsolvable_problem_with_exit_one(tmp_path, capsys):
    trap = tmp_path / "trap.txt"
    trap.write_text("[start]\n#####\n#A  #\n#  @#\n#####\n[goal]\n#####\n#   #\n#  A#\n#####\n")
    out_plan = tmp_path / "trap.plan.json"
    code, out, _ = run(capsys, "plan", str(trap), "--out", str(out_plan))
    assert code == 1 and "unsolvable" in out
    assert json.loads(out_plan.read_text())["status"] == "unsolvable"


def test_plan_learn_proves_no_linear_plan_and_auto_plans_it(tmp_path, capsys):
    pytest.importorskip("numba")
    from .test_lplan_learn import LOCK

    lock = tmp_path / "lock.txt"
    lock.write_text(LOCK)
    code, out, _ = run(
        capsys,
        "plan",
        str(lock),
        "--planner",
        "lplan",
        "--learn",
        "--backend",
        "numba",
        "--out",
        str(tmp_path / "l.json"),
    )
    assert code == 1 and "no linear plan exists" in out and "'S'" in out
    code, out, _ = run(
        capsys,
        "plan",
        str(lock),
        "--planner",
        "lplan",
        "--no-learn",
        "--backend",
        "numba",
        "--out",
        str(tmp_path / "n.json"),
    )
    assert code == 1 and "no linear plan exists" not in out


def test_bad_input_is_one_line_with_position_and_exit_two(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("[start]\n####\n#@*#\n####\n[goal]\n####\n#@ #\n####\n")
    out_file = tmp_path / "out.json"
    code, out, err = run(capsys, "convert", str(bad), str(out_file))
    assert code == 2
    assert err.count("\n") == 1 and err.startswith(f"ppp-jax: error: {bad}:3:3:")
    assert "Traceback" not in err and not out_file.exists()


def test_missing_file_is_bad_input(capsys, tmp_path):
    code, _, err = run(capsys, "show", str(tmp_path / "nope.json"))
    assert code == 2 and "nope.json" in err


def test_convert_round_trips_through_json_and_show_draws_png(tmp_path, capsys):
    js, txt, png = tmp_path / "a.json", tmp_path / "a.txt", tmp_path / "a.png"
    assert run(capsys, "convert", str(EXAMPLES / "corridor.txt"), str(js))[0] == 0
    assert run(capsys, "convert", str(js), str(txt))[0] == 0
    from ppp_jax.io import load_problem

    assert (
        load_problem(txt).to_dict()["movables"]
        == load_problem(EXAMPLES / "corridor.txt").to_dict()["movables"]
    )
    code, out, _ = run(capsys, "show", str(txt), "--png", str(png))
    assert code == 0 and "#" in out
    assert Image.open(png).size[0] > 50


def test_convert_refuses_to_overwrite_its_input(tmp_path, capsys, monkeypatch):
    """``convert a.txt a.txt`` rewrote the file and dropped its comments; the same file by another
    name (``./a.txt``, a hard link) is refused too, and the file is untouched."""
    src = tmp_path / "a.txt"
    src.write_text((EXAMPLES / "corridor.txt").read_text())
    before = src.read_bytes()
    (tmp_path / "b.txt").hardlink_to(src)
    monkeypatch.chdir(tmp_path)
    for out in ("a.txt", "./a.txt", str(src), "b.txt"):
        code, _, err = run(capsys, "convert", str(src), out)
        assert code == 2 and err.count("\n") == 1 and f"{out}: is the input file" in err, err
    assert src.read_bytes() == before and b";" in before


def test_show_cost_map_and_plan_gif(tmp_path, capsys):
    cmap, gif = tmp_path / "c.png", tmp_path / "p.gif"
    assert run(capsys, "show", str(EXAMPLES / "one_box.txt"), "--cost-map", str(cmap))[0] == 0
    assert Image.open(cmap).format == "PNG"
    assert run(capsys, "plan", str(EXAMPLES / "one_box.txt"), "--gif", str(gif))[0] == 0
    assert Image.open(gif).n_frames > 2


def test_xsb_level_selection(tmp_path, capsys):
    out = tmp_path / "l2.json"
    code, _, err = run(capsys, "convert", str(EXAMPLES / "levels.xsb"), str(out))
    assert code == 2 and "--level" in err
    assert run(capsys, "convert", str(EXAMPLES / "levels.xsb"), str(out), "--level", "2")[0] == 0
    assert json.loads(out.read_text())["movables"]


def test_every_command_has_help(capsys):
    for cmd in ("show", "convert", "plan", "validate"):
        with pytest.raises(SystemExit) as exc:
            main([cmd, "--help"])
        assert exc.value.code == 0
        assert "usage: ppp-jax" in capsys.readouterr().out
