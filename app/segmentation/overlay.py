"""The Segmentation view: the paper's Figure 3 of one demonstration, drawn on a tab's 3D board.

The data comes from `labyrinth_core.segmentation.overlay_data` (nothing is segmented here):
the raw trajectory (thin, dark), the wall contacts (thick), the paper's symbol at the start of
each primitive in its type's colour, and a dot at each subgoal. Lines and flat dots are drawn
unlit, so the board shows the legend's colours exactly. All of it sits under one
frame below the board's maze frame, so it tilts with the board and goes with one remove().
The legend and the table of instances for the GUI are built here too, from the same data.
"""

from __future__ import annotations

import html
import threading
from typing import Any

import numpy as np

from labyrinth_core.sim.maze import Maze
from labyrinth_core.segmentation.primitives import PrimitiveType
from labyrinth_core.viz.scene import BoardScene
from labyrinth_core.segmentation import Segmentation
from labyrinth_core.viz.figure3 import CONTACT, RAW, figure3

from app.marks import SVG_SYMBOL, hex_rgb, polyline_segments, svg_icon, symbol_segments

LAYERS = ("trajectory", "contacts", "starts", "subgoals")
# heights above the playing surface (m): over the marked path (0.6 mm) and the fall marks (0.9 mm)
Z_TRAJECTORY, Z_CONTACT, Z_SUBGOAL, Z_SYMBOL = 0.0010, 0.0012, 0.0014, 0.0016
# The order of the paper's legend.
LEGEND_ORDER = (
    PrimitiveType.ROLL_TO_CORNER,
    PrimitiveType.CORNER,
    PrimitiveType.ROLL_OFF_WALL,
    PrimitiveType.ROLL_FROM_WALL,
    PrimitiveType.GUIDE,
)
FRAME_WALL_NAMES = ("frame (bottom)", "frame (top)", "frame (left)", "frame (right)")


SYMBOL_LINE = 0.2  # stroke width of a symbol, as a fraction of its size


def _at(points: Any, z: float) -> np.ndarray:
    p = np.asarray(points, float).reshape(-1, 2)
    return np.column_stack([p, np.full(len(p), z)]).astype(np.float32)


class SegmentationOverlay:
    """The overlay of one segmented game in `scene` on `board`; `remove()` takes it all away."""

    def __init__(self, scene: Any, board: BoardScene, data: dict[str, Any], name: str = "segmentation") -> None:
        self.data = data
        self.root_name = f"{board.prefix}/{name}"
        self._lock = threading.Lock()
        r = board.maze.ball_radius
        self.root = scene.add_frame(self.root_name, show_axes=False)
        self.layers: dict[str, list[Any]] = {k: [] for k in LAYERS}
        segs = [polyline_segments(p, Z_TRAJECTORY) for p in data["trajectory"]]
        segs = [s for s in segs if len(s)]
        if segs:
            self.layers["trajectory"].append(scene.add_line_segments(
                f"{self.root_name}/trajectory", np.concatenate(segs), colors=hex_rgb(RAW), thickness=0.0009))
        contact_rgb = hex_rgb(CONTACT)
        lines = [polyline_segments(c["points"], Z_CONTACT) for c in data["contacts"]]
        lines = [s for s in lines if len(s)]
        if lines:
            self.layers["contacts"].append(scene.add_line_segments(
                f"{self.root_name}/contacts", np.concatenate(lines), colors=contact_rgb, thickness=0.003))
        touches = [c["points"][0] for c in data["contacts"] if len(c["points"]) == 1]  # a one-step touch: a dot
        if touches:
            self.layers["contacts"].append(scene.add_point_cloud(
                f"{self.root_name}/touches", _at(touches, Z_CONTACT), colors=contact_rgb, point_size=0.003,
                point_shape="circle", point_shading="flat", precision="float32"))
        size = 2.2 * r
        for kind in PrimitiveType:
            prims = [p for p in data["primitives"] if p["kind"] == kind.value]
            if not prims:
                continue
            rgb = hex_rgb(data["legend"][kind.value]["colour"])
            segs = symbol_segments(kind, np.array([p["position"] for p in prims]), size, Z_SYMBOL)
            self.layers["starts"].append(scene.add_line_segments(
                f"{self.root_name}/starts/{kind.value}", segs, colors=rgb, thickness=SYMBOL_LINE * size))
            self.layers["subgoals"].append(scene.add_point_cloud(
                f"{self.root_name}/subgoals/{kind.value}", _at([p["subgoal"] for p in prims], Z_SUBGOAL), colors=rgb,
                point_size=0.45 * r, point_shape="circle", point_shading="flat", precision="float32"))

    def node_names(self) -> list[str]:
        return [h.name for hs in self.layers.values() for h in hs]

    def set_visible(self, layer: str, visible: bool) -> None:
        if layer not in self.layers:
            raise ValueError(f"no layer {layer!r}; layers are {', '.join(LAYERS)}")
        with self._lock:
            for h in self.layers[layer]:
                h.visible = visible

    def remove(self) -> None:
        with self._lock:
            self.root.remove()
            self.layers = {k: [] for k in LAYERS}


# --- the GUI side: legend, summary and table --------------------------------------------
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
    return ("<div style='font-size:0.85em;line-height:1.6;columns:2;column-gap:10px'>"
            + "".join(rows) + "</div>")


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
        f"**{game_id}**: {n} primitive{'s' * (n != 1)} over {data['steps'] * data['dt']:.1f} s of play, "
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
    from labyrinth_core.viz.maze_picture import plt

    with _figure_lock:
        fig = figure3(maze, seg, title)
        try:
            fig.set_dpi(dpi)
            fig.canvas.draw()
            return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        finally:
            plt.close(fig)
