"""Top-view pictures of mazes and games (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.patches import Circle

from ..demos.atomic import atomic_output
from ..sim.maze import Maze

WOOD = "#e8cf9f"
WALL = "#6b4a2b"


def draw_maze(ax: Axes, maze: Maze, path: bool = True) -> None:
    """Field, frame, walls, holes, marked path, start and goal, in centimetres."""
    w, h = maze.field_size
    ax.add_patch(matplotlib.patches.Rectangle((0, 0), w * 100, h * 100, color=WOOD, zorder=0))
    for wall in maze.all_walls:
        _draw_wall(ax, wall.a, wall.b, wall.thickness)
    for k, hole in enumerate(maze.holes):
        ax.add_patch(Circle((hole.centre[0] * 100, hole.centre[1] * 100), hole.radius * 100, color="#1a1a1a", zorder=1))
        ax.text(
            hole.centre[0] * 100,
            hole.centre[1] * 100,
            str(k),
            color="white",
            fontsize=5,
            ha="center",
            va="center",
            zorder=1,
        )
    if path:
        pts = maze.path_points * 100
        ax.plot(pts[:, 0], pts[:, 1], color="#2f6fb5", linewidth=1.2, linestyle="--", zorder=1.5, label="marked path")
    ax.add_patch(
        Circle(
            (maze.start[0] * 100, maze.start[1] * 100), maze.ball_radius * 100, color="#2e9e44", zorder=3, label="start"
        )
    )
    g = maze.goal
    ax.add_patch(
        Circle(
            (g.centre[0] * 100, g.centre[1] * 100),
            g.radius * 100,
            fill=False,
            color="#d4a017",
            linewidth=2,
            zorder=3,
            label="goal",
        )
    )
    ax.set_xlim(-1, w * 100 + 1)
    ax.set_ylim(-1, h * 100 + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")


def _draw_wall(ax: Axes, a: tuple[float, float], b: tuple[float, float], thickness: float) -> None:
    """A wall at its true width (in data units, so it scales with the figure): a stadium shape."""
    ax_, ay_ = a[0] * 100, a[1] * 100
    bx, by = b[0] * 100, b[1] * 100
    r = thickness * 100 / 2
    dx, dy = bx - ax_, by - ay_
    length = (dx * dx + dy * dy) ** 0.5 or 1.0
    nx, ny = -dy / length * r, dx / length * r
    corners = [(ax_ + nx, ay_ + ny), (bx + nx, by + ny), (bx - nx, by - ny), (ax_ - nx, ay_ - ny)]
    ax.add_patch(matplotlib.patches.Polygon(corners, closed=True, color=WALL, zorder=2, linewidth=0))
    for cx, cy in ((ax_, ay_), (bx, by)):
        ax.add_patch(Circle((cx, cy), r, color=WALL, zorder=2, linewidth=0))


def save_maze_png(maze: Maze, out: str | Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 7), dpi=120)
    draw_maze(ax, maze)
    ax.set_title(f"{maze.name}: {len(maze.holes)} holes, path {maze.path_length:.2f} m")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    return save_figure(fig, out)


def picture_format(path: Path) -> str:
    """The format a picture is written in: its file's suffix (PNG without one)."""
    return path.suffix.lstrip(".").lower() or "png"


def picture_format_problem(path: Path) -> str | None:
    """None if `save_figure` can write `path`'s format, else why not (one line, with the formats it can)."""
    formats = FigureCanvasAgg.get_supported_filetypes()  # the canvas save_figure draws on
    if picture_format(path) in formats:
        return None
    return f"format {picture_format(path)!r} is not supported; the supported formats are {', '.join(sorted(formats))}"


def save_figure(fig: plt.Figure, out: str | Path) -> Path:
    """Write `fig` atomically in its suffix's format (see `picture_format_problem` to check that first)."""
    out = Path(out)
    try:
        with atomic_output(out) as fh:
            fig.savefig(fh, format=picture_format(out), bbox_inches="tight")
    finally:
        plt.close(fig)
    return out
