"""The scene side of Watch: what the agent is doing, drawn on the tab's board.

- the whole memory: a faint dot where each stored experience starts;
- the experiences the current subgoal was drawn from: larger dots in the primitive's colour,
  each with a thin line to its own subgoal;
- the current subgoal: a ring in the primitive's colour, labelled with the primitive's name.
Everything is redrawn only when the agent begins a new primitive.
"""

from __future__ import annotations

import threading

import numpy as np
import viser

from app.board.shapes import at_height, hex_rgb, ring_segments
from labyrinth_core.learning.live import AgentFrame
from labyrinth_core.viz.figure3 import COLOURS
from labyrinth_core.viz.scene import BoardScene

MEMORY_RGB = (120, 120, 120)
Z_MEMORY, Z_USED, Z_SUBGOAL = 0.0011, 0.0013, 0.0017


class AgentMarks:
    def __init__(
        self,
        host: viser.ClientHandle | viser.ViserServer,
        board: BoardScene,
        memory_positions: np.ndarray,
        name: str = "agent",
    ) -> None:
        """`host`: a viser client (or server): its `.scene` gets the marks, its `.atomic()` batches updates."""
        self.host = host
        scene = host.scene
        self.root_name = f"{board.prefix}/{name}"
        self._lock = threading.Lock()
        self._shown = -1  # the primitive number drawn
        r = board.maze.ball_radius
        self.root = scene.add_frame(self.root_name, show_axes=False)
        self.memory = scene.add_point_cloud(
            f"{self.root_name}/memory",
            at_height(memory_positions, Z_MEMORY),
            colors=MEMORY_RGB,
            point_size=0.0018,
            point_shape="circle",
            point_shading="flat",
            precision="float32",
        )
        self.used = scene.add_point_cloud(
            f"{self.root_name}/used",
            np.zeros((1, 3), np.float32),
            colors=MEMORY_RGB,
            point_size=0.0045,
            point_shape="circle",
            point_shading="flat",
            precision="float32",
            visible=False,
        )
        self.used_lines = scene.add_line_segments(
            f"{self.root_name}/used_lines",
            np.zeros((1, 2, 3), np.float32),
            colors=MEMORY_RGB,
            thickness=0.0007,
            visible=False,
        )
        self.subgoal = scene.add_line_segments(
            f"{self.root_name}/subgoal",
            ring_segments((0.0, 0.0), 1.35 * r, 0.0),
            colors=MEMORY_RGB,
            thickness=0.35 * r,
            position=(0.0, 0.0, Z_SUBGOAL),
            visible=False,
        )
        self.label = scene.add_label(
            f"{self.root_name}/subgoal/label",
            "",
            position=(0.0, 1.7 * r, 0.002),
            font_screen_scale=0.9,
            anchor="bottom-center",
            visible=False,
        )

    def show(self, fr: AgentFrame) -> bool:
        """Draw the primitive of this frame if it is not the one drawn; True if anything was sent."""
        with self._lock:
            if fr.primitive == self._shown:
                return False
            self._shown = fr.primitive
            with self.host.atomic():
                if fr.kind is None or fr.subgoal is None:
                    for h in (self.used, self.used_lines, self.subgoal, self.label):
                        h.visible = False
                    return True
                rgb = hex_rgb(COLOURS[fr.kind])
                self.subgoal.position = (fr.subgoal[0], fr.subgoal[1], Z_SUBGOAL)
                self.subgoal.colors = np.array(rgb, np.uint8)
                self.label.text = f"{fr.kind.title} #{fr.primitive}"
                used = len(fr.memory_points) > 0
                if used:
                    a = at_height(fr.memory_points, Z_USED)
                    self.used.points = a
                    self.used.colors = np.array(rgb, np.uint8)
                    self.used_lines.points = np.stack([a, at_height(fr.memory_subgoals, Z_USED)], axis=1)
                    self.used_lines.colors = np.array(rgb, np.uint8)
                for h, on in ((self.used, used), (self.used_lines, used), (self.subgoal, True), (self.label, True)):
                    h.visible = on
            return True

    def node_names(self) -> list[str]:
        return [h.name for h in (self.memory, self.used, self.used_lines, self.subgoal, self.label)]

    def remove(self) -> None:
        with self._lock:
            self.root.remove()
