"""Pictures of problems, cost maps and plans: terminal text, PNG images and GIF animations.

Every picture of a problem goes through one drawing routine, :class:`Scene`: the static parts
(walls, grid, goal outlines, the robot's goal) are drawn once, and :meth:`Scene.show` places the
movables, the robot, its trail and the title for one configuration. ``problem_png`` calls it once;
``plan_gif`` calls it per frame and grabs the canvas as pixels.

Cells are drawn with column ``c`` spanning ``x in [c, c+1]`` and row ``r`` spanning ``y in [r, r+1]``,
the y axis inverted so that row 0 is at the top. Every file is written atomically: to a temporary
file in the target's directory, then ``os.replace``; on error nothing is left behind.
"""

from __future__ import annotations

import os
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path

import matplotlib

if "matplotlib.pyplot" not in sys.modules:  # headless by default, without hijacking a live session
    matplotlib.use("Agg")

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize, to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle, PathPatch
from matplotlib.path import Path as MplPath
from matplotlib.transforms import Affine2D
from PIL import Image

from .files import atomic_write
from .simulate import Replay, replay
from .vocab import INF
from .world import Cell, Config, Problem, Shape, in_bounds

__all__ = [
    "INF",
    "Scene",
    "ascii_art",
    "cost_map_png",
    "figure_size",
    "movable_colour",
    "plan_gif",
    "quantize",
    "problem_png",
]

WALL_COLOUR = "#404040"
FREE_COLOUR = "#ffffff"
GRID_COLOUR = "#d9d9d9"
ROBOT_COLOUR = "#111111"
DPI = 100
#: How many past robot cells the GIF's trail shows.
TRAIL_LENGTH = 8


# ----------------------------------------------------------------------------------------- text


def ascii_art(problem: Problem, config: Config | None = None, goals: bool = True) -> str:
    """The grid as text, one line per row, then one legend line per movable.

    ``#`` wall, ``@`` robot, a movable's cells the first character of its name; with ``goals``, free
    cells of some movable's goal footprint ``.`` and the robot's goal ``+`` when free.
    """
    config = problem.start if config is None else config
    _check_config(problem, config)
    h, w = problem.shape
    rows = [["#" if problem.walls[r, c] else " " for c in range(w)] for r in range(h)]
    if goals:
        for m in problem.movables:
            for r, c in _cells_inside(problem.shape, m.shape, m.goal) if m.goal is not None else ():
                if rows[r][c] == " ":
                    rows[r][c] = "."
        if problem.robot_goal is not None and _inside(problem.shape, problem.robot_goal):
            r, c = problem.robot_goal
            if not problem.walls[r, c]:
                rows[r][c] = "+"
    for m, anchor in zip(problem.movables, config.anchors, strict=True):
        letter = m.name[:1] or "?"
        for r, c in _cells_inside(problem.shape, m.shape, anchor):
            rows[r][c] = letter
    if _inside(problem.shape, config.robot):
        r, c = config.robot
        rows[r][c] = "@"
    lines = ["".join(row) for row in rows]
    for m, anchor in zip(problem.movables, config.anchors, strict=True):
        r0, c0, r1, c1 = m.shape.bbox
        goal = "none" if m.goal is None else _fmt(m.goal)
        line = f"{m.name}: {r1 - r0 + 1}x{c1 - c0 + 1} start {_fmt(m.start)} goal {goal}"
        if m.group is not None:
            line += f" (group {m.group})"
        if tuple(anchor) != tuple(m.start):
            line += f" now {_fmt(anchor)}"
        lines.append(line)
    if problem.pushes != "single":
        lines.append(f"pushes: {problem.pushes} (a pushed movable pushes every movable it runs into)")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------- scene


def figure_size(
    grid_shape: tuple[int, int],
    title_lines: int = 0,
    inch_per_cell: float = 0.3,
    min_side: float = 2.5,
    max_side: float = 16.0,
) -> tuple[float, float, float]:
    """``(width, height, cell)`` in inches of a picture of an ``(H, W)`` grid.

    About ``inch_per_cell`` per cell, scaled so that the grid's longer side lies within
    ``[min_side, max_side]`` inches; a margin of 0.1 inch around, and 0.17 inch per title line.
    """
    h, w = grid_shape
    longest = max(h, w, 1)
    cell = float(np.clip(inch_per_cell, min_side / longest, max_side / longest))
    return (w * cell + 2 * _PAD, h * cell + 2 * _PAD + title_lines * _TITLE_LINE, cell)


_PAD = 0.1
_TITLE_LINE = 0.17
_TITLE_FONT = 8.0


def movable_colour(index: int, count: int) -> tuple[float, float, float]:
    """The colour of movable ``index`` of ``count``: tab10 up to ten movables, else tab20 (cycled)."""
    cmap = colormaps["tab10" if count <= 10 else "tab20"]
    return tuple(cmap(index % cmap.N)[:3])  # type: ignore[return-value]


class Scene:
    """A figure of one problem: the static parts drawn at construction, a configuration by ``show``."""

    def __init__(self, problem: Problem, title_lines: int = 1) -> None:
        self.problem = problem
        h, w = problem.shape
        width, height, cell = figure_size(problem.shape, title_lines)
        self.figure = Figure(figsize=(width, height), dpi=DPI)
        FigureCanvasAgg(self.figure)
        self.axes = ax = self.figure.add_axes(
            (_PAD / width, _PAD / height, w * cell / width, h * cell / height)
        )
        ax.imshow(_wall_image(problem.walls), extent=(0, w, h, 0), interpolation="nearest", zorder=0)
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
        ax.set_aspect("equal")
        ax.set_axis_off()
        cell_points = cell * 72.0
        text_size = float(np.clip(0.55 * cell_points, 4.0, 14.0))
        lines = [((0, r), (w, r)) for r in range(h + 1)] + [((c, 0), (c, h)) for c in range(w + 1)]
        ax.add_collection(LineCollection(lines, colors=GRID_COLOUR, linewidths=0.5, zorder=1))

        n = len(problem.movables)
        self._movables = []
        for i, m in enumerate(problem.movables):
            colour = movable_colour(i, n)
            if m.goal is not None:  # a movable without a goal has no outline to reach
                goal = Affine2D().translate(m.goal[1], m.goal[0]) + ax.transData
                ax.add_patch(
                    PathPatch(
                        _cells_path(m.shape),
                        facecolor=colour,
                        alpha=0.15,
                        edgecolor="none",
                        transform=goal,
                        zorder=2,
                    )
                )
                ax.add_collection(
                    LineCollection(
                        _outline(m.shape),
                        colors=[colour],
                        linewidths=1.6,
                        linestyles=(0, (3, 2)),
                        transform=goal,
                        zorder=3,
                    )
                )
            offset = Affine2D()
            moving = offset + ax.transData
            body = PathPatch(
                _cells_path(m.shape), facecolor=colour, edgecolor="none", transform=moving, zorder=4
            )
            edge = LineCollection(
                _outline(m.shape), colors=[_darker(colour)], linewidths=1.0, transform=moving, zorder=5
            )
            ty, tx = _label_cell(m.shape)
            label = ax.text(
                tx + 0.5,
                ty + 0.5,
                m.name,
                ha="center",
                va="center",
                fontsize=text_size,
                color=_ink(colour),
                fontweight="bold",
                transform=moving,
                zorder=6,
                clip_on=True,
            )
            for artist in (body, edge):
                ax.add_artist(artist)
            self._movables.append((offset, (body, edge, label)))

        if problem.robot_goal is not None:
            gr, gc = problem.robot_goal
            ax.plot(
                [gc + 0.5],
                [gr + 0.5],
                marker="x",
                markersize=0.6 * cell_points,
                color=ROBOT_COLOUR,
                markeredgewidth=1.5,
                linestyle="none",
                zorder=7,
            )
        (self._trail,) = ax.plot(
            [],
            [],
            color="#d62728",
            linewidth=1.5,
            alpha=0.6,
            marker="o",
            markersize=0.15 * cell_points,
            solid_capstyle="round",
            zorder=8,
        )
        self._robot = Circle(
            (0.5, 0.5), 0.35, facecolor=ROBOT_COLOUR, edgecolor="white", linewidth=1.0, zorder=9
        )
        ax.add_patch(self._robot)
        self._title = self.figure.text(
            0.5, 1 - 0.5 * _PAD / height, "", ha="center", va="top", fontsize=_TITLE_FONT, linespacing=1.1
        )
        self.width_chars = max(int(width * 72 / (0.6 * _TITLE_FONT)), 12)

    def show(
        self, config: Config | None = None, title: str | None = None, trail: Sequence[Cell] = ()
    ) -> Scene:
        """Place the movables and the robot at ``config`` (default: the start), with a trail and title."""
        config = self.problem.start if config is None else config
        _check_config(self.problem, config)
        for (offset, _), anchor in zip(self._movables, config.anchors, strict=True):
            offset.clear().translate(anchor[1], anchor[0])
        r, c = config.robot
        self._robot.set_center((c + 0.5, r + 0.5))
        cells = list(trail)
        self._trail.set_data([p[1] + 0.5 for p in cells], [p[0] + 0.5 for p in cells])
        self._title.set_text(title or "")
        return self

    def pixels(self) -> np.ndarray:
        """The canvas as an ``(H, W, 3)`` uint8 array."""
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[..., :3].copy()

    def save(self, path: str | os.PathLike) -> None:
        self.figure.savefig(path, format="png", dpi=DPI)

    def close(self) -> None:
        self.figure.clear()


def problem_png(
    problem: Problem, path: str | os.PathLike, config: Config | None = None, title: str | None = None
) -> Path:
    """Write a PNG of ``problem`` at ``config`` (default: its start)."""
    title_lines = 0 if not title else len(title.splitlines())
    scene = Scene(problem, title_lines=title_lines).show(config, title=title)
    try:
        return atomic_write(path, scene.save)
    finally:
        scene.close()


# ------------------------------------------------------------------------------------- cost map


def cost_map_png(
    obstacles: np.ndarray,
    cost_map: np.ndarray,
    path: str | os.PathLike,
    title: str | None = None,
    robot: Cell | None = None,
    inf: int = INF,
) -> Path:
    """Write a heat map of a cost map ``[anchor_row, anchor_col, robot_row, robot_col]``.

    Each anchor shows its least cost over robot cells, or with ``robot=(r, c)`` the cost with the
    robot at that cell. Entries ``>= inf`` are blank; ``obstacles`` (``(H, W)`` bool) are dark.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    cost_map = np.asarray(cost_map)
    if obstacles.ndim != 2:
        raise ValueError(f"obstacles must be an (H, W) array, got shape {obstacles.shape}")
    h, w = obstacles.shape
    if cost_map.shape != (h, w, h, w):
        raise ValueError(
            f"cost map of shape {cost_map.shape} does not match the {h}x{w} grid: expected {(h, w, h, w)}"
        )
    if robot is None:
        heat = cost_map.min(axis=(2, 3)) if cost_map.size else np.zeros((h, w), dtype=cost_map.dtype)
        label = "least cost over robot cells"
    else:
        rr, rc = robot
        if not (0 <= rr < h and 0 <= rc < w):
            raise ValueError(f"robot cell {[rr, rc]} is outside the {h}x{w} grid")
        heat = cost_map[:, :, rr, rc]
        label = f"robot at {[rr, rc]}"
    masked = np.ma.masked_where(heat >= inf, heat)

    width, height, cell = figure_size((h, w), title_lines=0)
    fig = Figure(figsize=(width + 1.3, height + 0.5), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    try:
        ax = fig.add_subplot()
        ax.imshow(_wall_image(obstacles), extent=(0, w, h, 0), interpolation="nearest", zorder=0)
        finite = masked.compressed()
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        if hi <= lo:
            hi = lo + 1
        levels = int(hi - lo) + 1
        cmap = colormaps["viridis"]
        ticks = None
        if np.issubdtype(masked.dtype, np.integer) and levels <= 24:  # few integer costs: one colour each
            cmap = ListedColormap(cmap(np.linspace(0, 1, levels)))
            norm: Normalize = BoundaryNorm(np.arange(lo - 0.5, lo + levels), levels)
            ticks = np.arange(lo, lo + levels, max(1, levels // 8))
        else:
            norm = Normalize(lo, hi)
        image = ax.imshow(
            masked, extent=(0, w, h, 0), interpolation="nearest", cmap=cmap, norm=norm, zorder=1
        )
        lines = [((0, r), (w, r)) for r in range(h + 1)] + [((c, 0), (c, h)) for c in range(w + 1)]
        ax.add_collection(LineCollection(lines, colors=GRID_COLOUR, linewidths=0.5, zorder=2))
        if robot is not None:
            ax.plot(
                [robot[1] + 0.5],
                [robot[0] + 0.5],
                marker="o",
                color=ROBOT_COLOUR,
                markeredgecolor="white",
                markersize=max(0.5 * cell * 72, 3),
                zorder=3,
            )
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
        ax.set_aspect("equal")
        ax.set_axis_off()
        bar = fig.colorbar(image, ax=ax, shrink=0.9, ticks=ticks)
        bar.set_label("cost to goal")
        ax.set_title(title or label, fontsize=_TITLE_FONT)
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))
    finally:
        fig.clear()


# ------------------------------------------------------------------------------------------ gif


def plan_gif(
    problem: Problem,
    moves: str,
    path: str | os.PathLike,
    fps: float = 8,
    max_frames: int = 400,
    start: Config | None = None,
) -> Replay:
    """Write a GIF of ``moves`` replayed on ``problem``: one frame per configuration, evenly subsampled.

    The frames are the start and the configuration after each valid move; with more than
    ``max_frames`` an even subsample that keeps the first and the last. If the replay stops at an
    invalid move, the last frame's title says which and why. Returns the replay.
    """
    if max_frames < 2:
        raise ValueError(f"max_frames must be at least 2, got {max_frames}")
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    result = replay(problem, moves, start=start, require_goal=False)
    configs = result.configs
    total = len(moves)
    invalid = result.error_index is not None
    indices = subsample(len(configs), max_frames)
    pushes = np.concatenate([[0], np.cumsum([m.isupper() for m in moves[: len(configs) - 1]])]).astype(int)

    scene = Scene(problem, title_lines=1)
    failure = ""
    if invalid:
        k = result.error_index
        wrapped = textwrap.wrap(f"invalid move {k + 1} {moves[k]!r}: {result.reason}", scene.width_chars)
        failure = "\n".join(wrapped[:3])
        scene.close()
        scene = Scene(problem, title_lines=1 + min(len(wrapped), 3))
    try:
        frames = []
        for k in indices:
            title = f"step {k}/{total}  pushes {pushes[k]}" + (
                "  (chain)" if problem.pushes == "chain" else ""
            )
            if invalid and k == len(configs) - 1:
                title += "\n" + failure
            trail = [c.robot for c in configs[max(0, k - TRAIL_LENGTH) : k + 1]]
            frames.append(scene.show(configs[k], title=title, trail=trail).pixels())
    finally:
        scene.close()

    write_gif(path, frames, fps)
    return result


def write_gif(path: str | os.PathLike, frames: Sequence[np.ndarray], fps: float) -> None:
    """Write ``frames`` (RGB pixel arrays, one palette for all: :func:`quantize`) as a looping GIF at
    ``fps`` frames a second (20 ms a frame at least), holding the last frame 1.5 s; atomically."""
    images = quantize(frames)
    step_ms = max(int(round(1000 / fps)), 20)
    durations = [step_ms] * len(images)
    durations[-1] = max(step_ms, 1500)  # hold the last frame

    def write(tmp: str) -> None:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=durations,
            loop=0,
            disposal=1,
            optimize=False,
        )

    atomic_write(path, write)


def subsample(count: int, max_frames: int) -> list[int]:
    """At most ``max_frames`` evenly spaced indices into ``range(count)``, first and last included."""
    if count <= max_frames:
        return list(range(count))
    return [int(i) for i in np.unique(np.round(np.linspace(0, count - 1, max_frames)).astype(int))]


def quantize(frames: Sequence[np.ndarray]) -> list[Image.Image]:
    """The frames as palette images sharing one palette (no flicker between frames).

    The palette holds the 256 most frequent exact colours of the first and the last frame, so the
    flat colours (free, walls, movables, robot) come out exact and the same frame always gives the
    same pixels; any other colour (antialiased edges, text) goes to its nearest palette entry.
    """

    def pack(rgb: np.ndarray) -> np.ndarray:
        rgb = rgb.reshape(-1, 3).astype(np.int64)
        return (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]

    codes, counts = np.unique(pack(np.concatenate([frames[0], frames[-1]])), return_counts=True)
    top = np.sort(codes[np.argsort(-counts, kind="stable")[:256]])
    colours = np.stack([(top >> 16) & 255, (top >> 8) & 255, top & 255], axis=1)
    flat_palette = colours.astype(np.uint8).ravel().tolist() + [0] * (3 * (256 - len(colours)))
    images = []
    for frame in frames:
        code = pack(frame)
        index = np.minimum(np.searchsorted(top, code), len(top) - 1)
        miss = top[index] != code
        if miss.any():
            rgb = frame.reshape(-1, 3)[miss].astype(np.int64)
            index[miss] = ((rgb[:, None, :] - colours[None, :, :]) ** 2).sum(axis=2).argmin(axis=1)
        image = Image.fromarray(index.astype(np.uint8).reshape(frame.shape[:2]), mode="P")
        image.putpalette(flat_palette)
        images.append(image)
    return images


# -------------------------------------------------------------------------------------- helpers


def _check_config(problem: Problem, config: Config) -> None:
    if len(config.anchors) != len(problem.movables):
        raise ValueError(
            f"configuration has {len(config.anchors)} anchors for {len(problem.movables)} movables"
        )


def _inside(shape: tuple[int, int], cell: Cell) -> bool:
    return 0 <= cell[0] < shape[0] and 0 <= cell[1] < shape[1]


def _cells_inside(grid_shape: tuple[int, int], shape: Shape, anchor: Cell) -> list[Cell]:
    cells = shape.footprint(anchor)
    return [(int(r), int(c)) for r, c in cells[in_bounds(grid_shape, cells)]]


def _fmt(cell: Cell) -> str:
    return f"[{int(cell[0])}, {int(cell[1])}]"


def _wall_image(walls: np.ndarray) -> np.ndarray:
    image = np.empty(walls.shape + (3,), dtype=float)
    image[...] = to_rgb(FREE_COLOUR)
    image[walls] = to_rgb(WALL_COLOUR)
    return image


def _cells_path(shape: Shape) -> MplPath:
    """The footprint as one compound path of unit squares, in local ``(x=col, y=row)`` coordinates."""
    squares = [MplPath.unit_rectangle().transformed(Affine2D().translate(c, r)) for r, c in shape.cells]
    return MplPath.make_compound_path(*squares)


def _outline(shape: Shape) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """The boundary edges of the footprint (edges not shared by two of its cells), as ``(x, y)`` segments."""
    cells = set(shape.cells)
    segments = []
    for r, c in shape.cells:
        if (r - 1, c) not in cells:
            segments.append(((c, r), (c + 1, r)))
        if (r + 1, c) not in cells:
            segments.append(((c, r + 1), (c + 1, r + 1)))
        if (r, c - 1) not in cells:
            segments.append(((c, r), (c, r + 1)))
        if (r, c + 1) not in cells:
            segments.append(((c + 1, r), (c + 1, r + 1)))
    return segments


def _label_cell(shape: Shape) -> Cell:
    """The footprint cell nearest the mean of the cell centres (where the name is written)."""
    centre = shape.offsets.mean(axis=0)
    distance = ((shape.offsets - centre) ** 2).sum(axis=1)
    r, c = shape.offsets[int(np.argmin(distance))]
    return (int(r), int(c))


def _ink(colour: tuple[float, float, float]) -> str:
    """Black or white, whichever reads better on ``colour``."""
    r, g, b = colour
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.55 else "white"


def _darker(colour: tuple[float, float, float], factor: float = 0.6) -> tuple[float, float, float]:
    return tuple(v * factor for v in colour)  # type: ignore[return-value]
