"""Pictures of tabletop scenes: terminal text and GIF animations of executed plans.

The GIF reuses :mod:`ppp_jax.render`'s sizing, colours, palette and atomic writes. Walls are dark,
tables tan, floor white; the target's negative goal region is shaded red; objects are coloured
squares (the target outlined in red), the robot a black disc carrying the held object's colour,
and a pick or place draws the arm's reach.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from .. import render as base_render
from .motion import reference_tables
from .simulate import replay
from .tamp import Step
from .world import TABLE, WALL, Scene, State

TABLE_COLOUR = "#d9bf8c"
NGR_COLOUR = "#e34a33"


def scene_ascii(scene: Scene, state: State | None = None) -> str:
    """The scene as text: ``#`` wall, ``T`` table, ``@`` the robot, ``*`` the target, objects by the
    last character of their names (``*`` for the target), the held object named on a last line."""
    state = scene.start if state is None else state
    rows = [["#" if k == WALL else "T" if k == TABLE else " " for k in row] for row in scene.kinds]
    for i, cell in enumerate(state.cells):
        if cell is not None:
            rows[cell[0]][cell[1]] = "*" if i == scene.target_index else scene.names[i][-1]
    rows[state.base[0]][state.base[1]] = "@"
    lines = ["".join(row) for row in rows]
    if state.held is not None:
        lines.append(f"holding {scene.names[state.held]}")
    return "\n".join(lines)


def plan_gif(
    scene: Scene, steps: Sequence[Step], path: str | os.PathLike, fps: float = 4, max_frames: int = 300
) -> None:
    """Write a GIF of ``steps`` replayed on ``scene``: a frame per base cell, reach and result."""
    result = replay(scene, steps, require_goal=False)
    frames: list[tuple[State, Step | None, str]] = [(scene.start, None, "start")]
    for k, (step, after) in enumerate(zip(steps, result.states[1:], strict=False)):
        label = f"{k + 1}/{len(steps)} {step.action.name}" + (f" {step.obj}" if step.obj else "")
        before = result.states[k]
        if step.kind == "move":
            frames += [(before.moved(tuple(cell)), None, label) for cell in step.path[1:]]
        else:
            frames.append((before, step, label))
        frames.append((after, None, label))
    picture = _Picture(scene)
    chosen = base_render.subsample(len(frames), max_frames)
    base_render.write_gif(path, [picture.draw(*frames[i]) for i in chosen], fps)


class _Picture:
    """One figure of a scene: the map drawn once, objects, robot and arm redrawn per frame."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        h, w = scene.shape
        width, height, cell = base_render.figure_size(scene.shape, title_lines=1)
        self.figure = Figure(figsize=(width, height), dpi=base_render.DPI)
        FigureCanvasAgg(self.figure)
        pad = 0.1
        self.axes = ax = self.figure.add_axes(
            (pad / width, pad / height, w * cell / width, h * cell / height)
        )
        image = np.ones((h, w, 3))
        image[scene.kinds == TABLE] = to_rgb(TABLE_COLOUR)
        image[scene.kinds == WALL] = to_rgb(base_render.WALL_COLOUR)
        ax.imshow(image, extent=(0, w, h, 0), interpolation="nearest", zorder=0)
        ngr = reference_tables(
            scene.kinds, scene.start.occupant(scene.shape), scene.robot, scene.reach, len(scene.objects)
        ).ngr[scene.target_index]
        shade = np.zeros((h, w, 4))
        shade[ngr] = (*to_rgb(NGR_COLOUR), 0.3)
        ax.imshow(shade, extent=(0, w, h, 0), interpolation="nearest", zorder=1)
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
        ax.set_axis_off()
        self.text_size = float(np.clip(0.4 * cell * 72, 3.0, 10.0))
        self.title = self.figure.text(0.5, 1 - 0.05 / height, "", ha="center", va="top", fontsize=8)
        self.colours = [base_render.movable_colour(i, len(scene.objects)) for i in range(len(scene.objects))]
        self.artists: list = []

    def draw(self, state: State, reaching: Step | None, title: str) -> np.ndarray:
        """The frame of ``state`` (with the arm of ``reaching`` drawn) as ``(H, W, 3)`` uint8 pixels."""
        for artist in self.artists:
            artist.remove()
        ax, scene = self.axes, self.scene
        self.artists = []
        for i, cell in enumerate(state.cells):
            if cell is None:
                continue
            target = i == scene.target_index
            self.artists.append(
                ax.add_patch(
                    Rectangle(
                        (cell[1] + 0.1, cell[0] + 0.1),
                        0.8,
                        0.8,
                        facecolor=self.colours[i],
                        edgecolor=NGR_COLOUR if target else "black",
                        linewidth=2.0 if target else 0.5,
                        zorder=3,
                    )
                )
            )
            self.artists.append(
                ax.text(
                    cell[1] + 0.5,
                    cell[0] + 0.5,
                    scene.names[i].removeprefix("object"),
                    ha="center",
                    va="center",
                    fontsize=self.text_size,
                    zorder=4,
                )
            )
        r, c = state.base
        self.artists.append(ax.add_patch(Circle((c + 0.5, r + 0.5), 0.38, facecolor="#111111", zorder=5)))
        if state.held is not None:
            self.artists.append(
                ax.add_patch(
                    Rectangle((c + 0.3, r + 0.3), 0.4, 0.4, zorder=6, facecolor=self.colours[state.held])
                )
            )
        if reaching is not None and reaching.reach is not None:
            end = reaching.reach.cell
            (line,) = ax.plot(
                [c + 0.5, end[1] + 0.5],
                [r + 0.5, end[0] + 0.5],
                color="#111111",
                linewidth=2.5,
                zorder=7,
                solid_capstyle="round",
            )
            self.artists.append(line)
        self.title.set_text(title)
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[..., :3].copy()
