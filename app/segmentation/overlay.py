"""The Segmentation overlay: the paper's Figure 3 of one demonstration, drawn on a tab's 3D board.

The data comes from `labyrinth_core.segmentation.overlay_data` (nothing is segmented here):
the raw trajectory (thin, dark), the wall contacts (thick), the paper's symbol at the start of
each primitive in its type's colour, and a dot at each subgoal. Lines and flat dots are drawn
unlit, so the board shows the legend's colours exactly. All of it sits under one
frame below the board's maze frame, so it tilts with the board and goes with one remove().
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
import viser

from app.board.shapes import at_height, hex_rgb, polyline_segments, symbol_segments
from labyrinth_core.segmentation.primitives import PrimitiveType
from labyrinth_core.viz.figure3 import CONTACT, RAW
from labyrinth_core.viz.scene import BoardScene

LAYERS = ("trajectory", "contacts", "starts", "subgoals")
# heights above the playing surface (m): over the marked path (0.6 mm) and the fall marks (0.9 mm)
Z_TRAJECTORY, Z_CONTACT, Z_SUBGOAL, Z_SYMBOL = 0.0010, 0.0012, 0.0014, 0.0016
SYMBOL_LINE = 0.2  # stroke width of a symbol, as a fraction of its size


class SegmentationOverlay:
    """The overlay of one segmented game in `scene` on `board`; `remove()` takes it all away."""

    def __init__(
        self, scene: viser.SceneApi, board: BoardScene, data: dict[str, Any], name: str = "segmentation"
    ) -> None:
        self.data = data
        self.root_name = f"{board.prefix}/{name}"
        self._lock = threading.Lock()
        r = board.maze.ball_radius
        self.root = scene.add_frame(self.root_name, show_axes=False)
        self.layers: dict[str, list[viser.SceneNodeHandle]] = {k: [] for k in LAYERS}
        segs = [polyline_segments(p, Z_TRAJECTORY) for p in data["trajectory"]]
        segs = [s for s in segs if len(s)]
        if segs:
            self.layers["trajectory"].append(
                scene.add_line_segments(
                    f"{self.root_name}/trajectory", np.concatenate(segs), colors=hex_rgb(RAW), thickness=0.0009
                )
            )
        contact_rgb = hex_rgb(CONTACT)
        lines = [polyline_segments(c["points"], Z_CONTACT) for c in data["contacts"]]
        lines = [s for s in lines if len(s)]
        if lines:
            self.layers["contacts"].append(
                scene.add_line_segments(
                    f"{self.root_name}/contacts", np.concatenate(lines), colors=contact_rgb, thickness=0.003
                )
            )
        touches = [c["points"][0] for c in data["contacts"] if len(c["points"]) == 1]  # a one-step touch: a dot
        if touches:
            self.layers["contacts"].append(
                scene.add_point_cloud(
                    f"{self.root_name}/touches",
                    at_height(touches, Z_CONTACT),
                    colors=contact_rgb,
                    point_size=0.003,
                    point_shape="circle",
                    point_shading="flat",
                    precision="float32",
                )
            )
        size = 2.2 * r
        for kind in PrimitiveType:
            prims = [p for p in data["primitives"] if p["kind"] == kind.value]
            if not prims:
                continue
            rgb = hex_rgb(data["legend"][kind.value]["colour"])
            segs = symbol_segments(kind, np.array([p["position"] for p in prims]), size, Z_SYMBOL)
            self.layers["starts"].append(
                scene.add_line_segments(
                    f"{self.root_name}/starts/{kind.value}", segs, colors=rgb, thickness=SYMBOL_LINE * size
                )
            )
            self.layers["subgoals"].append(
                scene.add_point_cloud(
                    f"{self.root_name}/subgoals/{kind.value}",
                    at_height([p["subgoal"] for p in prims], Z_SUBGOAL),
                    colors=rgb,
                    point_size=0.45 * r,
                    point_shape="circle",
                    point_shading="flat",
                    precision="float32",
                )
            )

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
