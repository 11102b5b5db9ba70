"""The paper's Figure 3 for one game: raw data, wall contacts, and where each primitive starts.

Three panels on the maze (centimetres, board frame): the raw observed trajectory; the same with
the detected wall contacts as thick segments; and the trajectory coloured by primitive with a
symbol at the start of each instance (o Roll To Corner, square Roll Off Wall, diamond Guide,
* Roll From Wall, x Corner), gaps in grey.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..segmentation.primitives import SYMBOLS, PrimitiveType
from ..segmentation.segmenter import Segmentation
from ..sim.maze import Maze
from .maze_picture import draw_maze, plt, save_figure

COLOURS = {
    PrimitiveType.ROLL_TO_CORNER: "#d62728",
    PrimitiveType.ROLL_OFF_WALL: "#1f77b4",
    PrimitiveType.GUIDE: "#2ca02c",
    PrimitiveType.ROLL_FROM_WALL: "#9467bd",
    PrimitiveType.CORNER: "#ff7f0e",
}
CONTACT = "#c2185b"
RAW = "#202020"
GAP = "#9a9a9a"


def _trajectory(ax, seg: Segmentation, colour: str = RAW, width: float = 0.9) -> None:
    """The ball's path, broken where it was moved (hole falls, resets)."""
    p = seg.position * 100
    cuts = [e.step for e in seg.events if e.kind == "break"]
    for a, b in zip([0, *cuts], [*cuts, seg.steps]):
        ax.plot(p[a:b, 0], p[a:b, 1], color=colour, linewidth=width, zorder=4)


def draw_raw(ax, maze: Maze, seg: Segmentation) -> None:
    draw_maze(ax, maze, path=False)
    _trajectory(ax, seg)
    ax.set_title("raw observed data")


def draw_contacts(ax, maze: Maze, seg: Segmentation) -> None:
    draw_maze(ax, maze, path=False)
    _trajectory(ax, seg, width=0.7)
    p = seg.position * 100
    for k, c in enumerate(seg.contacts):
        e = min(c.end + 1, seg.steps) if c.end < seg.steps and c.end - c.start < 2 else c.end
        q = p[c.start : e]
        if len(q) == 1:
            ax.plot(q[:, 0], q[:, 1], "o", color=CONTACT, markersize=4, zorder=5)
        else:
            ax.plot(
                q[:, 0],
                q[:, 1],
                color=CONTACT,
                linewidth=4.5,
                solid_capstyle="round",
                alpha=0.85,
                zorder=5,
                label="wall contact" if k == 0 else None,
            )
    ax.set_title(f"wall contact ({len(seg.contacts)} contacts)")
    if seg.contacts:
        handles, labels = ax.get_legend_handles_labels()
        keep = [(h, lab) for h, lab in zip(handles, labels) if lab == "wall contact"]
        ax.legend([h for h, _ in keep], [lab for _, lab in keep], loc="lower right", fontsize=8, framealpha=0.9)


def draw_primitives(ax, maze: Maze, seg: Segmentation, legend: bool = True) -> None:
    draw_maze(ax, maze, path=False)
    p = seg.position * 100
    moved = {e.step for e in seg.events if e.kind == "break"}  # rows where the ball was put elsewhere

    def stretch(a: int, b: int) -> np.ndarray:
        # Join each piece to the next one's first point, except across a move.
        return p[a : b + 1 if b < seg.steps and b not in moved else b]

    for a, b in seg.gaps:
        q = stretch(a, b)
        ax.plot(q[:, 0], q[:, 1], color=GAP, linewidth=1.0, zorder=4)
    for inst in seg.instances:
        kind = PrimitiveType(inst.kind)
        q = stretch(inst.start, inst.end)
        ax.plot(q[:, 0], q[:, 1], color=COLOURS[kind], linewidth=1.4, zorder=4)
    seen: set[PrimitiveType] = set()
    for inst in seg.instances:
        kind = PrimitiveType(inst.kind)
        x, y = p[inst.start]
        ax.plot(
            [x],
            [y],
            SYMBOLS[kind],
            markersize=8 if kind is not PrimitiveType.ROLL_FROM_WALL else 10,
            markerfacecolor="none" if SYMBOLS[kind] in "osD" else COLOURS[kind],
            markeredgecolor=COLOURS[kind],
            markeredgewidth=1.6,
            zorder=6,
            label=kind.title if kind not in seen else None,
        )
        seen.add(kind)
    ax.set_title(f"primitives ({len(seg.instances)} instances, {seg.coverage:.0%} of the game covered)")
    if legend:
        handles, labels = ax.get_legend_handles_labels()
        order = [
            PrimitiveType.ROLL_TO_CORNER.title,
            PrimitiveType.ROLL_OFF_WALL.title,
            PrimitiveType.GUIDE.title,
            PrimitiveType.ROLL_FROM_WALL.title,
            PrimitiveType.CORNER.title,
        ]
        pairs = sorted(((lab, h) for lab, h in zip(labels, handles) if lab in order), key=lambda lh: order.index(lh[0]))
        if seg.gaps:
            pairs.append(("gap", plt.Line2D([], [], color=GAP, linewidth=1.0)))
        ax.legend(
            [h for _, h in pairs],
            [lab for lab, _ in pairs],
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            fontsize=9,
            framealpha=0.95,
            title="start of each primitive",
            title_fontsize=9,
        )


def figure3(maze: Maze, seg: Segmentation, title: str = "") -> plt.Figure:
    fig = plt.figure(figsize=(13, 11), dpi=110)
    grid = fig.add_gridspec(2, 2, height_ratios=[1, 1.25])
    draw_raw(fig.add_subplot(grid[0, 0]), maze, seg)
    draw_contacts(fig.add_subplot(grid[0, 1]), maze, seg)
    draw_primitives(fig.add_subplot(grid[1, :]), maze, seg)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def save_figure3(maze: Maze, seg: Segmentation, out: str | Path, title: str = "") -> Path:
    """Write the three-panel picture as a PNG (atomically)."""
    return save_figure(figure3(maze, seg, title), out)


__all__ = ["COLOURS", "draw_contacts", "draw_primitives", "draw_raw", "figure3", "save_figure3"]
