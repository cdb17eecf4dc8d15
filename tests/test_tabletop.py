"""The tabletop world: scenes and their files, motion queries (brute force, NumPy, JAX), simulator,
generator, pictures and the ``retrieve`` command."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from ppp_jax.errors import InputError
from ppp_jax.tabletop.cli import add_retrieve_parser
from ppp_jax.tabletop.generate import ROOM, SIZES, object_scene, room_from_config
from ppp_jax.tabletop.io import (
    format_scene_text,
    load_plan,
    load_scene,
    parse_scene_json,
    parse_scene_text,
    plan_steps,
    save_scene,
)
from ppp_jax.tabletop.motion import INF, MotionTables, motion_tables, reference_tables
from ppp_jax.tabletop.pddl import TaskAction
from ppp_jax.tabletop.render import plan_gif, scene_ascii
from ppp_jax.tabletop.simulate import replay
from ppp_jax.tabletop.tamp import Step
from ppp_jax.tabletop.world import FLOOR, TABLE, VECTORS, WALL, Reach, Scene, TableObject, inside

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "tabletop"
SHELF = EXAMPLES / "crowded_shelf.scene.txt"


def scene_from(text: str) -> Scene:
    return parse_scene_text(text, "test.scene.txt")


SMALL = """\
; target: X
; reach: 3
[scene]
#######
#TTTTT#
#TXAbT#
#     #
#@    #
#######
"""


# ------------------------------------------------------------------------------ world and files


def test_reach_cells_and_swept_cells():
    reach = Reach((5, 3), 0, 3)  # up from (5, 3)
    assert reach.cell == (2, 3) and reach.swept == ((4, 3), (3, 3)) and reach.letter == "u"
    assert Reach((1, 1), 3, 1).swept == ()


def test_text_scene_reads_objects_robot_and_fields():
    scene = scene_from(SMALL)
    assert scene.name == "test" and scene.target == "X" and scene.reach == 3 and scene.robot == (4, 1)
    assert [(o.name, o.cell) for o in scene.objects] == [("X", (2, 2)), ("A", (2, 3)), ("b", (2, 4))]
    assert scene.kinds[2, 2] == TABLE and scene.kinds[3, 2] == FLOOR and scene.kinds[0, 0] == WALL
    assert scene_ascii(scene).splitlines()[2] == "#T*AbT#"


def test_scene_files_round_trip_in_both_formats(tmp_path):
    shelf = load_scene(SHELF)
    for name in ("shelf.scene.txt", "shelf.scene.json"):
        save_scene(shelf, tmp_path / name)
        again = load_scene(tmp_path / name)
        assert again.digest == shelf.digest and again.name == "crowded_shelf"
    generated = object_scene(20, seed=3)
    save_scene(generated, tmp_path / "g.scene.json")
    assert load_scene(tmp_path / "g.scene.json").digest == generated.digest
    data = json.loads((tmp_path / "g.scene.json").read_text())
    assert data["movables"] == [] and data["target"] == "object1" and data["reach"] == 7


def test_writing_refuses_what_the_format_cannot_hold_and_leaves_no_file(tmp_path):
    with pytest.raises(InputError, match="one letter other than 'T'"):
        save_scene(object_scene(15), tmp_path / "g.scene.txt")
    assert not list(tmp_path.iterdir())
    with pytest.raises(InputError, match="unknown scene extension"):
        save_scene(load_scene(SHELF), tmp_path / "g.scene")


GRID = ["#####", "#TT #", "#   #", "#####"]


def scene_json(**changes) -> str:
    body = {
        "name": "s",
        "grid": GRID,
        "robot": {"start": [2, 1]},
        "objects": [{"name": "A", "cell": [1, 1]}, {"name": "B", "cell": [1, 2]}],
        "target": "A",
    }
    body.update(changes)
    return json.dumps(body)


@pytest.mark.parametrize(
    "changes, message",
    [
        (
            {"objects": [{"name": "A", "cell": [2, 2]}]},
            "s.json: field objects[0].cell: object 'A' at [2, 2] is not on a table",
        ),
        (
            {"objects": [{"name": "A", "cell": [1, 1]}, {"name": "B", "cell": [1, 1]}]},
            "s.json: field objects[1].cell: objects 'A' and 'B' share the cell [1, 1]",
        ),
        (
            {"objects": [{"name": "A", "cell": [1, 1]}, {"name": "a", "cell": [1, 2]}]},
            "s.json: field objects[1].name: objects 'A' and 'a' share a name (ignoring case)",
        ),
        (
            {"objects": [{"name": "loc", "cell": [1, 1]}], "target": "loc"},
            "s.json: field objects[0].name: object name 'loc'",
        ),
        (
            {"objects": [{"name": "A", "cell": [1]}]},
            "s.json: field objects[0].cell: expected a [row, col] pair",
        ),
        ({"target": "Z"}, "s.json: field target: target 'Z' is not one of the objects"),
        ({"reach": 0}, "s.json: field reach: reach 0 is not a positive integer"),
        ({"reach": "4"}, "s.json: field reach: expected an integer"),
        ({"reach": 6}, "s.json: field reach: reach 6 is longer than the 4x5 grid"),
        ({"robot": {"start": [1, 1]}}, "s.json: field robot.start: robot start [1, 1] is not a floor cell"),
        ({"grid": ["#####", "#TT#"]}, "s.json: field grid[1]: row has length 4, expected 5"),
        ({"objects": None}, "s.json: field objects: expected a list"),
    ],
)
def test_malformed_json_scenes_name_the_field(changes, message):
    with pytest.raises(InputError) as err:
        parse_scene_json(scene_json(**changes), "s.json")
    assert str(err.value).startswith(message)


def test_missing_json_fields_and_syntax_errors():
    body = json.loads(scene_json())
    del body["target"]
    with pytest.raises(InputError, match="field target: missing"):
        parse_scene_json(json.dumps(body), "s.json")
    with pytest.raises(InputError) as err:
        parse_scene_json('{"name": "s",\n  "grid": [}', "s.json")
    assert str(err.value).startswith("s.json:2:")


@pytest.mark.parametrize(
    "text, message",
    [
        ("; target: X\n[scene]\n####\n#X?#\n#@ #\n", "t.scene.txt:4:3: unexpected character '?'"),
        ("; target: X\n[scene]\n####\n#X #\n#@@#\n", "t.scene.txt:5:3: a second robot"),
        ("; target: X\n[scene]\n####\n#XX#\n#@ #\n", "t.scene.txt:4:3: object 'X' is drawn twice"),
        ("[scene]\n####\n#XT#\n#@ #\n", "t.scene.txt: missing the '; target: NAME' line"),
        (
            "; target: Y\n[scene]\n####\n#XT#\n#@ #\n",
            "t.scene.txt:1:11: target 'Y' is not one of the objects",
        ),
        (
            "; target: X\n; reach: two\n[scene]\n####\n#XT#\n#@ #\n",
            "t.scene.txt:2:10: expected a positive integer",
        ),
        (
            "; target: X\n; reach: 0\n[scene]\n####\n#XT#\n#@ #\n",
            "t.scene.txt:2:10: reach 0 is not a positive",
        ),
        ("; target: X\n[scene]\n####\n#XT#\n#  #\n", "t.scene.txt:2: no robot"),
        ("; target: X\n####\n", "t.scene.txt:2:1: expected the [scene] header"),
        ("; target: X\n", "t.scene.txt: missing the [scene] section"),
        ("; target: loc\n[scene]\n####\n#XT#\n#@ #\n", "t.scene.txt:1:11: target 'loc'"),
        # a letter on the floor (issue 13): its group of letters touches no 'T'; a group that does is fine
        (
            "; target: X\n[scene]\n#####\n#TAB#\n#   #\n#X  #\n#@  #\n",
            "t.scene.txt:6:2: object 'X' is drawn on the floor",
        ),
        (
            "; target: X\n[scene]\n#####\n#XAB#\n#   #\n#@  #\n",
            "t.scene.txt:4:2: object 'X' is drawn on the floor",
        ),
    ],
)
def test_malformed_text_scenes_name_line_and_column(text, message):
    with pytest.raises(InputError) as err:
        parse_scene_text(text, "t.scene.txt")
    assert str(err.value).startswith(message)


def test_unreadable_scene_file(tmp_path):
    with pytest.raises(InputError, match="cannot read the file"):
        load_scene(tmp_path / "none.scene.json")
    (tmp_path / "bad.scene.txt").write_bytes(b"; target: X\n[scene]\n\xff\n")
    with pytest.raises(InputError, match=r"bad.scene.txt:3:1: not UTF-8"):
        load_scene(tmp_path / "bad.scene.txt")


# ------------------------------------------------------------------------------ motion queries


def random_case(rng: np.random.Generator, h: int, w: int, reach: int, n_max: int):
    """A random map (floor, tables, walls), objects on table cells, a base on a floor cell."""
    while True:
        kinds = rng.choice([FLOOR, TABLE, WALL], size=(h, w), p=[0.45, 0.45, 0.1]).astype(np.int8)
        floors, tables = np.argwhere(kinds == FLOOR), np.argwhere(kinds == TABLE)
        if len(floors) and len(tables):
            break
    n = int(rng.integers(0, min(len(tables), n_max) + 1))
    occupant = np.full((h, w), -1, dtype=np.int32)
    for i, k in enumerate(rng.choice(len(tables), n, replace=False)):
        occupant[tuple(tables[k])] = i
    base = tuple(int(v) for v in floors[rng.integers(len(floors))])
    return kinds, occupant, base, reach, n


def brute_tables(kinds, occupant, base, reach, n) -> MotionTables:
    """Every query by explicit loops over cells, directions and lengths."""
    h, w = kinds.shape
    distance = np.full((h, w), INF, dtype=np.int32)
    distance[base] = 0
    changed = True
    while changed:
        changed = False
        for r in range(h):
            for c in range(w):
                for dr, dc in VECTORS:
                    nr, nc = r + dr, c + dc
                    if (
                        kinds[r, c] == FLOOR
                        and inside((h, w), (nr, nc))
                        and distance[nr, nc] + 1 < distance[r, c]
                    ):
                        distance[r, c] = distance[nr, nc] + 1
                        changed = True
    valid = np.zeros((4, reach, h, w), dtype=bool)
    obstructs = np.zeros((4, reach, h, w, n), dtype=bool)
    placeable = np.zeros((h, w), dtype=bool)
    ngr = np.zeros((n, h, w), dtype=bool)
    for r in range(h):
        for c in range(w):
            if distance[r, c] >= INF:
                continue
            for d in range(4):
                for k in range(1, reach + 1):
                    line = [Reach((r, c), d, k).cell_at(j) for j in range(1, k + 1)]
                    if not all(inside((h, w), x) and kinds[x] == TABLE for x in line):
                        continue
                    valid[d, k - 1, r, c] = True
                    for x in line[:-1]:
                        if occupant[x] >= 0:
                            obstructs[d, k - 1, r, c, occupant[x]] = True
                    if occupant[line[-1]] >= 0:
                        for x in line[:-1]:
                            ngr[occupant[line[-1]]][x] = True
                    elif not any(occupant[x] >= 0 for x in line[:-1]):
                        placeable[line[-1]] = True
    return MotionTables(distance, valid, obstructs, placeable, ngr)


FIELDS = ("distance", "valid", "obstructs", "placeable", "ngr")


def test_reference_tables_match_brute_force_on_random_scenes():
    rng = np.random.default_rng(1)
    for _ in range(25):
        case = random_case(rng, int(rng.integers(3, 9)), int(rng.integers(3, 9)), int(rng.integers(1, 5)), 6)
        ours, brute = reference_tables(*case), brute_tables(*case)
        for name in FIELDS:
            assert np.array_equal(getattr(ours, name), getattr(brute, name)), name


def test_jax_tables_agree_exactly_with_the_reference_on_random_scenes():
    from ppp_jax.tabletop import motion_jax as kernel

    rng = np.random.default_rng(2)
    for _ in range(20):
        case = random_case(rng, int(rng.integers(9, 17)), int(rng.integers(9, 17)), 3, 8)
        ours, theirs = reference_tables(*case), kernel.motion_tables(*case)
        for name in FIELDS:
            assert theirs[name].dtype == getattr(ours, name).dtype
            assert np.array_equal(getattr(ours, name), theirs[name]), name


def test_jax_kernel_compiles_once_per_padded_size_across_a_batch():
    from ppp_jax.tabletop import motion_jax as kernel

    rng = np.random.default_rng(3)
    for h, w in [(9, 10), (16, 16), (12, 9), (10, 15), (17, 3), (20, 8)]:
        kernel.motion_tables(*random_case(rng, h, w, 2, 5))
    assert kernel.TRACES[(16, 16, 2, 8)] == 1
    assert kernel.TRACES[(24, 8, 2, 8)] == 1


def test_motion_tables_backend_switch():
    scene = load_scene(SHELF)
    reference = motion_tables(scene, scene.start)
    with pytest.raises(ValueError, match="unknown backend"):
        motion_tables(scene, scene.start, backend="cuda")
    x = scene.target_index
    assert reference.ngr[x].sum() == 2 and reference.ngr[x][4, 3] and reference.ngr[x][3, 3]
    grasp = reference.reaches_to((2, 3))
    assert grasp == [Reach((5, 3), 0, 3)]
    assert [scene.names[i] for i in reference.blockers(grasp[0])] == ["A", "B"]
    assert reference.base_path((5, 3)) == ((6, 1), (6, 2), (6, 3), (5, 3))  # walked back u, d, l, r first


# ------------------------------------------------------------------------------ simulator


def step(kind: str, obj: str | None = None, reach: Reach | None = None, path=()) -> Step:
    return Step(TaskAction("test", ()), kind, obj=obj, path=tuple(path), reach=reach)


def test_simulator_replays_valid_steps_and_names_the_first_invalid_one():
    scene = scene_from(SMALL)  # X (2,2), A (2,3), b (2,4); base (4, 1); reach 3
    pick_x = step("pick", "X", Reach((3, 2), 0, 1))
    good = [step("move", path=[(4, 1), (3, 1), (3, 2)]), pick_x]
    assert replay(scene, good).ok and replay(scene, good).final.held == scene.target_index
    cases = [
        ([step("move", path=[(4, 1), (2, 1)])], 0, "jumps"),
        ([step("move", path=[(4, 1), (3, 1), (2, 1)])], 0, "leaves the floor at [2, 1]"),
        ([step("move", path=[(3, 1)])], 0, "does not start at the base"),
        ([pick_x], 0, "the base is at [4, 1]"),
        (
            [step("move", path=[(4, 1), (3, 1)]), step("pick", "A", Reach((3, 1), 3, 2))],
            1,
            "leaves the table",
        ),
        (
            [
                step("move", path=[(4, 1), (3, 1), (3, 2), (3, 3), (3, 4)]),
                step("pick", "X", Reach((3, 4), 2, 2)),
            ],
            1,
            "leaves the table",
        ),
        (
            [step("move", path=[(4, 1), (3, 1), (3, 2)]), step("pick", "A", Reach((3, 2), 0, 1))],
            1,
            "is not at [2, 2]",
        ),
        (
            [
                step("move", path=[(4, 1), (3, 1), (3, 2), (3, 3)]),
                step("pick", "A", Reach((3, 3), 0, 1)),
                step("place", "A", Reach((3, 3), 0, 1)),
                step("place", "A", Reach((3, 3), 0, 1)),
            ],
            3,
            "does not hold",
        ),
        (
            [
                step("move", path=[(4, 1), (3, 1), (3, 2), (3, 3)]),
                step("pick", "A", Reach((3, 3), 0, 1)),
                step("pick", "X", Reach((3, 2), 0, 1)),
            ],
            2,
            "the gripper already holds 'A'",
        ),
        (
            [
                step("move", path=[(4, 1), (3, 1), (3, 2), (3, 3), (3, 4)]),
                step("pick", "b", Reach((3, 4), 0, 1)),
                step("place", "b", Reach((3, 4), 0, 4)),
            ],
            2,
            "outside 1..3",
        ),
        (
            [
                step("move", path=[(4, 1), (3, 1), (3, 2), (3, 3)]),
                step("pick", "A", Reach((3, 3), 0, 1)),
                step("move", path=[(3, 3), (3, 2)]),
                step("place", "A", Reach((3, 2), 0, 1)),
            ],
            3,
            "holds object 'X'",
        ),
        ([step("move", path=[(4, 1), (3, 1), (3, 2), (3, 3)])], 1, "not in the gripper"),
    ]
    for steps, index, reason in cases:
        result = replay(scene, steps)
        assert (result.error_index, reason in (result.reason or "")) == (index, True), (reason, result.reason)


def test_simulator_rejects_a_reach_past_an_object():
    scene = scene_from("; target: X\n[scene]\n###\n#X#\n#A#\n#T#\n#@#\n###\n")
    result = replay(scene, [step("pick", "X", Reach((4, 1), 0, 3))])
    assert result.error_index == 0 and "object 'A' obstructs the reach at [2, 1]" in result.reason


# ------------------------------------------------------------------------------ generator and pictures


def test_generated_scenes_have_six_tables_a_target_with_two_obstructed_grasps_and_named_slots():
    assert object_scene(25, seed=4).digest == object_scene(25, seed=4).digest
    assert object_scene(25, seed=4).digest != object_scene(25, seed=5).digest
    for n in SIZES:
        scene = object_scene(n, seed=1)
        assert len(scene.objects) == n and scene.name == f"Object-{n}" and scene.target == "object1"
        assert {slot.split("_")[0] for slot in scene.slots.values()} == {f"table{k}" for k in range(1, 7)}
        tables = motion_tables(scene, scene.start)
        grasps = tables.reaches_to(scene.objects[0].cell)
        assert len(grasps) == 2 and all(len(tables.blockers(g)) >= 1 for g in grasps)
    assert ROOM.kinds().shape == (14, 20) and int((ROOM.kinds() == TABLE).sum()) == 49 + 5 * 6
    assert scene.slots[(1, 1)] == "table1_loc1" and scene.slots[(10, 5)] == "table6_loc3"
    wide = room_from_config(
        {"tables": [[1, 1, 3, 3], [5, 1, 2, 2]], "shape": [8, 6], "reach": 2, "spread": 0}
    )
    assert wide.tables == ((1, 1, 3, 3), (5, 1, 2, 2)) and len(object_scene(4, 0, wide).objects) == 4
    for config, message in [
        ({"tabels": []}, "unknown room settings ['tabels']"),
        ({"tables": [[1, 1, 20, 3]]}, "does not fit inside the 14x20 room"),
        ({"tables": [[1, 1, 2, 2], [2, 2, 2, 2]]}, "overlaps another table"),
    ]:
        with pytest.raises(InputError, match=re.escape(message)):
            room_from_config(config)


def test_json_objects_may_name_their_slot_and_old_files_still_load(tmp_path):
    by_slot = json.loads(
        scene_json(objects=[{"name": "A", "slot": "table1_loc1"}, {"name": "B", "cell": [1, 2]}])
    )
    assert (
        parse_scene_json(json.dumps(by_slot), "s.json").digest
        == parse_scene_json(scene_json(), "s.json").digest
    )
    with pytest.raises(InputError, match=r"field objects\[0\]\.slot: no location slot 'table2_loc1'"):
        parse_scene_json(scene_json(objects=[{"name": "A", "slot": "table2_loc1"}]), "s.json")
    old = load_scene(EXAMPLES / "object40.scene.json")  # written by the one-counter generator
    assert len(old.objects) == 40 and old.slots[old.objects[0].cell] == "table1_loc7"
    for name in ("shelf.scene.txt", "crowded_shelf.scene.txt"):
        assert load_scene(EXAMPLES / name).target == "X"
    path = tmp_path / "old.plan.json"  # the plan files' status before the shared vocabulary
    path.write_text(json.dumps({"status": "failed", "steps": []}))
    assert load_plan(path)["status"] == "unsolvable"
    base = scene_from("; target: X\n[scene]\n######\n#TX  #\n#    #\n#@   #\n######\n")
    kinds = base.kinds.copy()
    kinds[4, 4] = TABLE  # a one-cell table under A: the text format would draw A on the floor
    covered = Scene("c", kinds, base.robot, (*base.objects, TableObject("A", (4, 4))), "X", 4)
    with pytest.raises(InputError, match="table table2 is wholly covered by objects"):
        format_scene_text(covered)


def test_plan_gif_animates_the_plan(tmp_path):
    from ppp_jax.tabletop.tamp import retrieve

    scene = load_scene(SHELF)
    result = retrieve(scene)
    plan_gif(scene, result.steps, tmp_path / "shelf.gif")
    with Image.open(tmp_path / "shelf.gif") as image:
        assert image.n_frames > len(result.steps)
    assert [p.name for p in tmp_path.iterdir()] == ["shelf.gif"]


# ------------------------------------------------------------------------------ command line


def run_cli(capsys, *argv: str) -> tuple[int, str]:
    parser = argparse.ArgumentParser()
    add_retrieve_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    code = args.func(args)
    return code, capsys.readouterr().out


def test_retrieve_prints_rounds_poses_counts_and_writes_a_plan_that_replays(tmp_path, capsys):
    out_file = tmp_path / "plan.json"
    code, out = run_cli(capsys, "retrieve", str(SHELF), "--out", str(out_file))
    assert code == 0
    assert "round 1: task plan of 2 actions" in out and "<- A, B obstruct the grasp of 'X'" in out
    assert "learned: obstructs(A, larm_mp_gp_X, X), obstructs(B, larm_mp_gp_X, X)" in out
    assert "robot_gp_X = [5, 3]" in out and "clearances 2, duplicated 0" in out
    plan = load_plan(out_file)
    assert plan["status"] == "solved" and plan["counts"]["clearances"] == 2
    assert replay(load_scene(SHELF), plan_steps(plan)).ok


def test_retrieve_exits_one_without_a_grasp_and_raises_input_errors(tmp_path, capsys):
    far = tmp_path / "far.scene.txt"
    far.write_text("; target: X\n; reach: 1\n[scene]\n###\n#X#\n#T#\n#@#\n###\n")
    code, out = run_cli(capsys, "retrieve", str(far))
    assert code == 1 and "status: unsolvable (no reachable grasp of 'X')" in out
    bad = tmp_path / "bad.scene.txt"
    bad.write_text("; target: X\n[scene]\n###\n#X?\n")
    with pytest.raises(InputError, match="bad.scene.txt:4:3"):
        run_cli(capsys, "retrieve", str(bad))
    with pytest.raises(InputError, match="--max-rounds"):
        run_cli(capsys, "retrieve", str(SHELF), "--max-rounds", "0")


def test_plan_files_with_bad_steps_are_rejected(tmp_path):
    path = tmp_path / "p.json"
    step_ = {
        "action": "PickUp",
        "args": [],
        "kind": "pick",
        "object": "X",
        "reach": {"base": [5, 3], "direction": "x", "length": 3},
    }
    for plan, message in [
        ({"status": "done", "steps": []}, "field status"),
        ({"status": "solved", "steps": {}}, "field steps"),
        ({"status": "solved", "steps": [step_]}, "field steps[0].reach.direction"),
        ({"status": "solved", "steps": [{**step_, "kind": "jump"}]}, "field steps[0].kind"),
    ]:
        path.write_text(json.dumps(plan))
        with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
            load_plan(path)


def test_text_format_round_trip_keeps_every_field():
    scene = scene_from(SMALL)
    assert parse_scene_text(format_scene_text(scene), "test.scene.txt").digest == scene.digest
    odd = Scene("odd", scene.kinds, scene.robot, (TableObject("X", (2, 2)),), "X", 2)
    assert "; reach: 2" in format_scene_text(odd)
