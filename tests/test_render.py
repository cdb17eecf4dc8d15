"""Tests of ppp_jax.render: terminal text, PNGs of problems and cost maps, GIFs of plans."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from ppp_jax import Config, Movable, Problem, Shape
from ppp_jax.errors import InputError
from ppp_jax.render import (
    INF,
    ascii_art,
    cost_map_png,
    figure_size,
    movable_colour,
    plan_gif,
    problem_png,
    subsample,
)

SQUARE = Shape(((0, 0), (0, 1), (1, 0), (1, 1)))
ONE = Shape(((0, 0),))


def bordered(h: int, w: int) -> np.ndarray:
    walls = np.zeros((h, w), dtype=bool)
    walls[0] = walls[-1] = True
    walls[:, 0] = walls[:, -1] = True
    return walls


@pytest.fixture
def square_problem() -> Problem:
    """7x8 room, an inner wall at (5, 1), a 2x2 movable A from (2, 2) to (3, 4), robot (1, 1) -> (1, 3)."""
    walls = bordered(7, 8)
    walls[5, 1] = True
    return Problem("t", walls, (1, 1), (1, 3), (Movable("A", SQUARE, (2, 2), (3, 4)),))


@pytest.fixture
def corridor() -> Problem:
    """A 5x8 room: robot at (2, 1) left of a 1x1 movable B at (2, 2), whose goal is (2, 5)."""
    return Problem("c", bordered(5, 8), (2, 1), None, (Movable("B", ONE, (2, 2), (2, 5)),))


def frames_of(path) -> list[np.ndarray]:
    with Image.open(path) as im:
        out = []
        for i in range(im.n_frames):
            im.seek(i)
            out.append(np.asarray(im.convert("RGB")).copy())
    return out


def leftovers(directory) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


# ------------------------------------------------------------------------------------------ ascii


def test_ascii_art_places_walls_robot_movable_and_goal_marks(square_problem):
    lines = ascii_art(square_problem).splitlines()
    grid, legend = lines[:7], lines[7:]
    assert all(len(row) == 8 for row in grid)
    assert grid[0] == "#" * 8 and grid[6] == "#" * 8
    assert grid[5][1] == "#"  # the inner wall
    assert grid[1][1] == "@"
    assert grid[1][3] == "+"  # robot goal, free
    for r, c in [(2, 2), (2, 3), (3, 2), (3, 3)]:
        assert grid[r][c] == "A"
    # goal footprint (3..4, 4..5): (3, 4), (4, 4), (4, 5), (3, 5) are free -> dots
    for r, c in [(3, 4), (3, 5), (4, 4), (4, 5)]:
        assert grid[r][c] == "."
    assert grid[2][4] == " " and grid[4][2] == " "
    assert legend == ["A: 2x2 start [2, 2] goal [3, 4]"]


def test_ascii_art_movable_cells_win_over_goal_marks_and_goals_can_be_hidden(square_problem):
    moved = Config((1, 3), ((3, 3),))  # A covers (3..4, 3..4), overlapping its goal; robot on its goal
    grid = ascii_art(square_problem, moved).splitlines()
    assert grid[3][4] == "A" and grid[4][4] == "A"
    assert grid[3][5] == "." and grid[4][5] == "."
    assert grid[1][3] == "@"  # robot drawn over its own goal
    assert grid[-1] == "A: 2x2 start [2, 2] goal [3, 4] now [3, 3]"
    plain = ascii_art(square_problem, goals=False).splitlines()
    assert "." not in "".join(plain[:7]) and "+" not in "".join(plain[:7])


def test_ascii_art_rejects_a_config_with_the_wrong_number_of_anchors(square_problem):
    with pytest.raises(ValueError, match="anchors"):
        ascii_art(square_problem, Config((1, 1), ()))


# -------------------------------------------------------------------------------------- problem


def test_problem_png_size_follows_the_grid_and_movable_pixels_differ_from_free_space(
    square_problem, tmp_path
):
    path = tmp_path / "p.png"
    problem_png(square_problem, path)
    with Image.open(path) as im:
        assert im.format == "PNG"
        rgb = np.asarray(im.convert("RGB")).astype(int)
    width, height, cell = figure_size(square_problem.shape)
    assert abs(rgb.shape[1] - width * 100) <= 2 and abs(rgb.shape[0] - height * 100) <= 2
    pad = 0.1 * 100
    px = cell * 100

    def centre(r, c):  # pixel at the centre of grid cell (r, c), sampled a little off the label
        return rgb[int(pad + (r + 0.8) * px), int(pad + (c + 0.8) * px)]

    free, wall, movable = centre(4, 2), centre(0, 0), centre(3, 3)
    assert free.tolist() == [255, 255, 255]
    assert wall.sum() < 3 * 100
    expected = np.array(movable_colour(0, 1)) * 255
    assert np.abs(movable - expected).max() < 10
    assert np.abs(movable - free).sum() > 100


def test_problem_png_draws_a_given_config_and_title(square_problem, tmp_path):
    start, moved = tmp_path / "a.png", tmp_path / "b.png"
    problem_png(square_problem, start, title="start")
    problem_png(square_problem, moved, config=Config((1, 1), ((3, 4),)), title="goal")
    with Image.open(start) as a, Image.open(moved) as b:
        assert a.size[0] == b.size[0]
        assert not np.array_equal(np.asarray(a), np.asarray(b))


def test_figure_size_is_about_a_third_of_an_inch_per_cell_and_clamped():
    width, height, cell = figure_size((20, 30))
    assert cell == pytest.approx(0.3)
    assert cell * 30 < width < cell * 30 + 0.5
    assert figure_size((3, 3))[2] * 3 == pytest.approx(2.5)  # small grids are blown up
    assert figure_size((200, 100))[2] * 200 == pytest.approx(16.0)  # big ones shrunk


# ------------------------------------------------------------------------------------- cost map


def test_cost_map_png_writes_a_heat_map_with_inf_entries(tmp_path):
    walls = bordered(6, 7)
    rng = np.random.default_rng(0)
    cost = rng.integers(0, 40, size=(6, 7, 6, 7))
    cost[rng.random(cost.shape) < 0.5] = INF
    cost[walls] = INF
    cost[2, 2] = INF  # an anchor unreachable from every robot cell
    path = tmp_path / "c.png"
    cost_map_png(walls, cost, path, title="random")
    cost_map_png(walls, cost, tmp_path / "r.png", robot=(1, 1))
    cost_map_png(walls, np.full(cost.shape, INF), tmp_path / "none.png")
    for name in ["c.png", "r.png", "none.png"]:
        with Image.open(tmp_path / name) as im:
            assert im.format == "PNG" and im.size[0] > 100 and im.size[1] > 100
    assert leftovers(tmp_path) == ["c.png", "none.png", "r.png"]


def test_cost_map_png_rejects_a_cost_map_of_the_wrong_shape(tmp_path):
    with pytest.raises(ValueError, match="does not match"):
        cost_map_png(bordered(4, 4), np.zeros((4, 4, 4, 5), dtype=int), tmp_path / "c.png")
    assert leftovers(tmp_path) == []


# ------------------------------------------------------------------------------------------ gif


def test_plan_gif_has_one_frame_per_configuration_and_consecutive_frames_differ(corridor, tmp_path):
    path = tmp_path / "plan.gif"
    moves = "RRRu"  # push B from (2, 2) to (2, 5), then step up
    result = plan_gif(corridor, moves, path)
    assert result.ok and result.pushes == 3
    with Image.open(path) as im:
        assert im.format == "GIF"
    frames = frames_of(path)
    assert len(frames) == len(moves) + 1
    for a, b in zip(frames, frames[1:], strict=False):
        assert not np.array_equal(a, b)


def test_plan_gif_with_a_single_push_has_two_frames(corridor, tmp_path):
    path = tmp_path / "one.gif"
    plan_gif(corridor, "R", path)
    frames = frames_of(path)
    assert len(frames) == 2 and not np.array_equal(frames[0], frames[1])


def test_plan_gif_subsamples_long_plans_keeping_first_and_last(corridor, tmp_path):
    moves = "R" + "ud" * 30  # 61 moves, 62 configurations
    full, sub = tmp_path / "full.gif", tmp_path / "sub.gif"
    plan_gif(corridor, moves, full, max_frames=100)
    plan_gif(corridor, moves, sub, max_frames=10)
    all_frames, some = frames_of(full), frames_of(sub)
    assert len(all_frames) == 62
    assert len(some) <= 10
    assert np.array_equal(some[0], all_frames[0])
    assert np.array_equal(some[-1], all_frames[-1])


def test_subsample_is_even_and_keeps_the_ends():
    assert subsample(5, 10) == [0, 1, 2, 3, 4]
    picks = subsample(1001, 7)
    assert picks[0] == 0 and picks[-1] == 1000 and len(picks) == 7
    assert np.ptp(np.diff(picks)) <= 1


def test_plan_gif_of_an_invalid_plan_ends_at_the_invalid_move(corridor, tmp_path):
    path = tmp_path / "bad.gif"
    moves = "RRRRRu"  # four pushes take B to (2, 6); the fifth would drive it into the wall at (2, 7)
    result = plan_gif(corridor, moves, path)
    assert result.error_index == 4 and "wall" in result.reason
    frames = frames_of(path)
    assert len(frames) == 5  # the start and the four valid moves, nothing after the invalid one

    def title_ink(frame):  # dark pixels above the grid's top wall row (the first row mostly wall-grey)
        wall = (np.abs(frame.astype(int) - 64).sum(axis=2) == 0).mean(axis=1) > 0.5
        top = int(np.argmax(wall))
        assert top > 0
        return int((frame[:top].sum(axis=2) < 384).sum())

    # the last frame's title carries the failure: a lot more text than "step k/N  pushes p"
    assert title_ink(frames[-1]) > 2 * title_ink(frames[-2])


def test_plan_gif_invalid_first_move_gives_a_one_frame_gif(corridor, tmp_path):
    path = tmp_path / "first.gif"
    result = plan_gif(corridor, "L", path)  # pushes nothing: no movable on the left
    assert result.error_index == 0
    assert len(frames_of(path)) == 1


def test_plan_gif_rejects_too_few_frames(corridor, tmp_path):
    with pytest.raises(ValueError, match="max_frames"):
        plan_gif(corridor, "R", tmp_path / "x.gif", max_frames=1)
    assert leftovers(tmp_path) == []


# --------------------------------------------------------------------------------------- atomic


@pytest.mark.parametrize("kind", ["png", "gif", "cost"])
def test_writing_into_a_missing_directory_raises_and_leaves_nothing(kind, corridor, tmp_path):
    target = tmp_path / "missing" / f"out.{kind}"
    with pytest.raises(InputError, match="the folder .* does not exist"):
        if kind == "png":
            problem_png(corridor, target)
        elif kind == "gif":
            plan_gif(corridor, "R", target)
        else:
            cost_map_png(corridor.walls, np.full(corridor.shape * 2, INF), target)
    assert leftovers(tmp_path) == []


def test_a_write_failing_midway_leaves_no_temp_file_and_keeps_the_old_file(corridor, tmp_path, monkeypatch):
    path = tmp_path / "p.png"
    path.write_bytes(b"old")

    def broken(self, fname, **kwargs):
        with open(fname, "wb") as f:
            f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(InputError, match="cannot write the file: disk full"):
        problem_png(corridor, path)
    assert leftovers(tmp_path) == ["p.png"]
    assert path.read_bytes() == b"old"


def test_a_gif_write_failing_midway_leaves_no_temp_file(corridor, tmp_path, monkeypatch):
    def broken(self, fp, *args, **kwargs):
        with open(fp, "wb") as f:
            f.write(b"GIF89a")
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", broken)
    with pytest.raises(InputError, match="cannot write the file: disk full"):
        plan_gif(corridor, "R", tmp_path / "plan.gif")
    assert leftovers(tmp_path) == []
