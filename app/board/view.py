"""The scene side of one tab: the board in `client.scene`, grabbed and pushed with the mouse.

The board is drawn by `labyrinth_core.viz.scene` (the same board as the replay pages). The camera
is framed per client (`app.board.framing`) so the whole board lies in the part of the canvas
viser's panel leaves free, and framed again when the window's shape changes. A left
drag anywhere on it becomes a tilt command through `DragTilt`; drags on empty space orbit
the camera as usual. Fall and reset marks are drawn here; the features' overlays
(segmentation, the agent's marks) hang under `board.prefix` and cover the marked path while
they are shown (`cover_path`), as in the paper's Figure 3, where its blue is Roll Off Wall's.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import viser

from app.board.framing import CameraPose, CanvasScale, app_camera, board_corners, frame_board
from app.board.tilt import DragTilt
from labyrinth_core.sim.maze import Maze
from labyrinth_core.viz.scene import BoardScene, add_marked_path, add_marker, build_board_scene, set_board_pose

__all__ = ["BoardView", "app_camera"]  # app_camera (the server's initial camera) lives in app.board.framing

FALL_MARK = (214, 48, 49)
RESET_MARK = (230, 126, 34)
MAX_MARKS = 60


class BoardView:
    def __init__(
        self,
        client: viser.ClientHandle,
        maze: Maze,
        max_tilt: float,
        command: Callable[[], tuple[float, float]],
        on_tilt: Callable[[float, float], None],
        on_grab: Callable[[], None],
        initial_camera: CameraPose | None = None,
    ) -> None:
        self.client = client
        # The server's initial camera: viser's client goes back to it by itself (its "Reset View",
        # and once on opening, when the initial camera reaches it after this tab's own framing).
        self._initial_camera = initial_camera
        self.drag = DragTilt(max_tilt)
        self._command = command
        self._on_tilt = on_tilt
        self._on_grab = on_grab
        self._lock = threading.Lock()
        self._marks: list[viser.MeshHandle] = []
        self._shown: tuple | None = None
        self._path_covers: set[str] = set()  # the overlays shown over the board, each hiding the marked path
        self._camera_lock = threading.Lock()
        self._canvas = CanvasScale()
        self._css_size: tuple[float, float] | None = None  # the canvas in CSS px, once the client reported it
        self._reported_pose: np.ndarray | None = None  # the camera's position and wxyz as the client last told
        self.pose: CameraPose | None = None  # the framing last sent to the client
        self.framings = 0  # how many times the camera was framed (lets a test wait for a resize's)
        self.drags_started = self.drags_ended = 0  # drags on the board (lets a test wait for the last one)
        self.board: BoardScene | None = None
        self.path: viser.LineSegmentsHandle | None = (
            None  # the marked path (hidden under the Segmentation overlay, as in Figure 3)
        )
        self.build(maze)
        client.camera.on_update(self._camera_reported)

    @property
    def canvas_css_size(self) -> tuple[float, float] | None:
        """The canvas in CSS pixels as this tab last framed for (None before the client reported it):
        not the reported drawing-buffer size, which viser's client lowers when frames are slow."""
        return self._css_size

    def build(self, maze: Maze, move_camera: bool = True) -> None:
        """(Re)draw the board for `maze`, replacing any board already in the scene."""
        with self._lock:
            if self.board is not None:
                self.board.root.remove()
                self.board = None  # until the new one is built (if that fails, the next build starts clean)
            self._marks = []
            self._shown = None
            self.drag.end()
            # Shadows halve the frame rate of software WebGL and add little to a board seen from above.
            self.client.scene.configure_default_lights(True, cast_shadow=False)
            self.board = build_board_scene(self.client.scene, maze, path=False)
            # the path is kept apart so that the overlays can hide it
            self.path = add_marked_path(self.client.scene, self.board.prefix, maze, visible=not self._path_covers)
            self.board.root.on_drag(self._handle_drag)
        if move_camera:
            self.reset_camera()

    def reset_camera(self) -> None:
        """The opening view of the board: framed on the canvas the panel leaves free (before the
        client has told its canvas's size, the server's default for a 1280 × 800 page)."""
        with self._camera_lock:
            if self._css_size is None:
                self._css_size = self._reported_size()
            self._frame_camera()

    def _reported_size(self) -> tuple[float, float] | None:
        camera = self.client.camera
        try:
            width, height = camera.image_width, camera.image_height
        except AssertionError:  # viser: no camera message from the browser yet
            return None
        return self._canvas.css_size(width, height)[0] if width > 0 and height > 0 else None

    def _camera_reported(self, camera: viser.CameraHandle) -> None:
        """The browser sent its camera: if the window changed size, frame the board again."""
        width, height = camera.image_width, camera.image_height
        if width <= 0 or height <= 0:
            return
        pose = np.concatenate([camera.position, camera.wxyz])
        with self._camera_lock:
            last, self._reported_pose = self._reported_pose, pose
            moved = last is not None and not np.allclose(pose, last, rtol=0.0, atol=1e-7)
            size, changed = self._canvas.css_size(width, height, moved)
            if not changed and self._css_size is not None:
                if moved and self._went_back_to_initial_camera(camera):
                    self._frame_camera()
                return
            self._css_size = size
            self._frame_camera()

    def _went_back_to_initial_camera(self, camera: viser.CameraHandle) -> bool:
        """Whether the client's camera is the server's initial one while this tab framed another:
        the client put it there by itself (a person orbiting never lands on it exactly)."""
        initial, framed = self._initial_camera, self.pose
        if initial is None or framed is None or np.allclose(framed.position, initial.position, atol=1e-6):
            return False
        return bool(
            np.allclose(camera.position, initial.position, atol=1e-6)
            and np.allclose(camera.look_at, initial.look_at, atol=1e-6)
        )

    def _frame_camera(self) -> None:
        board = self.board
        if board is None:
            return
        if self._css_size is None:
            pose = app_camera(board.maze, self.drag.max_tilt)
        else:
            pose = frame_board(board_corners(board.maze, self.drag.max_tilt), *self._css_size)
        camera = self.client.camera
        camera.fov = pose.fov
        camera.up_direction = (0.0, 0.0, 1.0)
        camera.position = pose.position
        camera.look_at = pose.look_at  # after the position: setting the position moves look_at along
        self.pose = pose
        self.framings += 1

    async def _handle_drag(self, event: viser.SceneNodeDragEvent[viser.FrameHandle]) -> None:
        # async: viser runs these in order on its event loop, so "start" always precedes "update".
        camera = event.client.camera.position
        if event.phase == "start":
            self.drags_started += 1
            self.drag.begin(event.start_position, camera, self._command())
            self._on_grab()
        elif event.phase == "update" and self.drag.active:
            self._on_tilt(*self.drag.update(event.end_position, camera))
        elif event.phase == "end":
            try:
                if self.drag.active:
                    self._on_tilt(*self.drag.update(event.end_position, camera))
            finally:  # the hand is off the board whatever the last update did
                self.drag.end()
                self.drags_ended += 1

    def show(self, tilt: tuple[float, float], ball: tuple[float, float]) -> None:
        """Draw the board at this tilt with the ball here; nothing is sent if nothing changed."""
        key = (tilt, ball)
        with self._lock:
            if key == self._shown or self.board is None:
                return
            self._shown = key
            with self.client.atomic():
                set_board_pose(self.board, tilt, ball)
        self.client.flush()

    def cover_path(self, overlay: str, covered: bool) -> None:
        """Overlay `overlay` is shown (covered) or gone: the marked path shows only under none."""
        with self._lock:
            if covered:
                self._path_covers.add(overlay)
            else:
                self._path_covers.discard(overlay)
            visible = not self._path_covers
            if self.path is not None and self.path.visible != visible:
                self.path.visible = visible

    def mark(self, kind: str, where: tuple[float, float]) -> None:
        """A small disc where the ball fell into a hole (red) or was moved on for no progress (orange)."""
        with self._lock:
            if self.board is None or len(self._marks) >= MAX_MARKS:
                return
            color = FALL_MARK if kind == "hole" else RESET_MARK
            self._marks.append(add_marker(self.client.scene, self.board, f"mark{len(self._marks)}", where, color))

    def clear_marks(self) -> None:
        with self._lock:
            for m in self._marks:
                m.remove()
            self._marks = []
