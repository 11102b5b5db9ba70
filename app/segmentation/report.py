"""What the Segmentation panel shows of a segmented game: the legend of the overlay's symbols and
colours, a summary, the table of instances and the paper's Figure 3 as a picture."""

from __future__ import annotations

import html
import threading
from typing import Any

import numpy as np

from app.board.shapes import SVG_SYMBOL, svg_icon
from app.text import escape_markdown
from labyrinth_core.segmentation import Segmentation
from labyrinth_core.segmentation.primitives import PrimitiveType
from labyrinth_core.sim.maze import Maze
from labyrinth_core.viz.figure3 import CONTACT, RAW, figure3

# The order of the paper's legend.
LEGEND_ORDER = (
    PrimitiveType.ROLL_TO_CORNER,
    PrimitiveType.CORNER,
    PrimitiveType.ROLL_OFF_WALL,
    PrimitiveType.ROLL_FROM_WALL,
    PrimitiveType.GUIDE,
)
FRAME_WALL_NAMES = ("frame (bottom)", "frame (top)", "frame (left)", "frame (right)")


def legend_html(data: dict[str, Any]) -> str:
    """The symbols and colours of the overlay, as in the paper's Figure 3 (inline SVG)."""
    counts = {k.value: 0 for k in PrimitiveType}
    for p in data["primitives"]:
        counts[p["kind"]] += 1
    rows = []
    for kind in LEGEND_ORDER:
        entry = data["legend"][kind.value]
        icon = svg_icon(SVG_SYMBOL[kind].format(c=entry["colour"]))
        count = f"<span style='opacity:.6'>× {counts[kind.value]}</span>"
        rows.append(f"<div>{icon} {html.escape(entry['title'])} {count}</div>")

    def line(colour: str, width: float) -> str:
        return f'<line x1="1" y1="8" x2="15" y2="8" stroke="{colour}" stroke-width="{width}" stroke-linecap="round"/>'

    dot = '<circle cx="8" cy="8" r="2.2" fill="#555"/>'
    rows += [
        f"<div>{svg_icon(line(RAW, 1.2))} raw trajectory</div>",
        f"<div>{svg_icon(line(CONTACT, 4))} wall contact</div>",
        f"<div>{svg_icon(dot)} subgoal (in the primitive's colour)</div>",
    ]
    return "<div style='font-size:0.85em;line-height:1.6;columns:2;column-gap:10px'>" + "".join(rows) + "</div>"


def wall_name(index: int, maze: Maze) -> str:
    """A wall index of the segmentation (maze walls, then the four frame walls) in words."""
    n = len(maze.walls)
    if 0 <= index < n:
        return f"wall {index}"
    k = index - n
    return FRAME_WALL_NAMES[k] if 0 <= k < len(FRAME_WALL_NAMES) else f"wall {index}"


def summary_text(data: dict[str, Any], game_id: str, elapsed_ms: float) -> str:
    n = len(data["primitives"])
    return (
        f"**{escape_markdown(game_id)}**: {n} primitive{'s' * (n != 1)} "
        f"over {data['steps'] * data['dt']:.1f} s of play, "
        f"{data['coverage']:.0%} of it covered, {len(data['contacts'])} wall contacts, "
        f"{len(data['gaps'])} gaps.\n\nSegmented in {elapsed_ms:.0f} ms."
    )


def instances_table(data: dict[str, Any], maze: Maze) -> str:
    """A markdown table of the instances: type, start and end time, walls."""
    if not data["primitives"]:
        return "No primitive found in this game."
    rows = ["| # | type | start (s) | end (s) | walls |", "|---:|---|---:|---:|---|"]
    for k, p in enumerate(data["primitives"], 1):
        walls = ", ".join(wall_name(w, maze) for w in p["walls"]) or "–"
        rows.append(f"| {k} | {p['title']} | {p['start_time']:.2f} | {p['end_time']:.2f} | {walls} |")
    return "\n".join(rows)


_figure_lock = threading.Lock()  # matplotlib's pyplot keeps global state: one figure at a time


def figure3_image(maze: Maze, seg: Segmentation, title: str = "", dpi: int = 60) -> np.ndarray:
    """The three-panel Figure 3 of `labyrinth segment --png`, as an (H, W, 3) uint8 picture."""
    from labyrinth_core.viz.maze_picture import plt  # lazy: matplotlib, only for the Figure 3 picture

    with _figure_lock:
        fig = figure3(maze, seg, title)
        try:
            fig.set_dpi(dpi)
            fig.canvas.draw()
            return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        finally:
            plt.close(fig)
