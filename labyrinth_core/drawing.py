"""Top-view pictures of mazes and games (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from .maze import Maze  # noqa: E402

WOOD = "#e8cf9f"
WALL = "#6b4a2b"


def draw_maze(ax: Axes, maze: Maze, path: bool = True) -> None:
    """Field, frame, walls, holes, marked path, start and goal, in centimetres."""
    w, h = maze.field_size
    ax.add_patch(matplotlib.patches.Rectangle((0, 0), w * 100, h * 100, color=WOOD, zorder=0))
    for wall in maze.walls + maze.frame_walls():
        ax.plot([wall.a[0] * 100, wall.b[0] * 100], [wall.a[1] * 100, wall.b[1] * 100], color=WALL,
                linewidth=wall.thickness * 100 * 5.2, solid_capstyle="round", zorder=2)
    for k, hole in enumerate(maze.holes):
        ax.add_patch(Circle((hole.centre[0] * 100, hole.centre[1] * 100), hole.radius * 100, color="#1a1a1a", zorder=1))
        ax.text(hole.centre[0] * 100, hole.centre[1] * 100, str(k), color="white", fontsize=5, ha="center",
                va="center", zorder=1)
    if path:
        pts = maze.path_points * 100
        ax.plot(pts[:, 0], pts[:, 1], color="#2f6fb5", linewidth=1.2, linestyle="--", zorder=1.5, label="marked path")
    ax.add_patch(Circle((maze.start[0] * 100, maze.start[1] * 100), maze.ball_radius * 100, color="#2e9e44",
                        zorder=3, label="start"))
    g = maze.goal
    ax.add_patch(Circle((g.centre[0] * 100, g.centre[1] * 100), g.radius * 100, fill=False, color="#d4a017",
                        linewidth=2, zorder=3, label="goal"))
    ax.set_xlim(-1, w * 100 + 1)
    ax.set_ylim(-1, h * 100 + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")


def save_maze_png(maze: Maze, out: str | Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 7), dpi=120)
    draw_maze(ax, maze)
    ax.set_title(f"{maze.name}: {len(maze.holes)} holes, path {maze.path_length:.2f} m")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    return save_figure(fig, out)


def save_figure(fig: plt.Figure, out: str | Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(out)
    return out
