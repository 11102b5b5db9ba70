"""The board in a viser 3D scene: shared by the replay pages and the live web app.

    board = build_board_scene(server.scene, maze)            # once
    set_board_pose(board, tilt=(tx, ty), ball=(x, y))         # every frame (wrap in server.atomic())
    server.initial_camera.position, server.initial_camera.look_at = board_camera(maze)

Everything that tilts (field, frame and walls, holes, the marked path, start, goal, the ball)
sits under one frame, `root` (default "/board"), whose pivot is the centre of the field.
Below it, `<root>/maze` puts the board frame of `labyrinth_core.maze` (metres, origin at a
corner of the field, x along its width, y along its height, z up out of the field, the
playing surface at z = 0) at the right place, so children are placed in board coordinates.
World units are metres and z is up (viser's default).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..sim.maze import Maze, Wall

if TYPE_CHECKING:  # the scene is the caller's: this module itself never imports viser (~1 s)
    import viser

WALL_HEIGHT = 0.012  # m above the playing surface
BASE_DEPTH = 0.008  # m of wood under it
WOOD = (232, 207, 159)
WALL_WOOD = (140, 98, 60)
HOLE = (24, 24, 24)
PATH = (47, 111, 181)
START = (46, 158, 68)
GOAL = (212, 160, 23)
BALL = (196, 200, 210)


@dataclass
class BoardScene:
    """Handles of one board in a scene. `root` tilts; `maze_frame` holds the board-frame children."""

    maze: Maze
    root: viser.FrameHandle
    maze_frame: viser.FrameHandle
    ball: viser.IcosphereHandle
    prefix: str  # scene name of maze_frame; add your own board-frame nodes below it


def tilt_wxyz(tilt: Sequence[float]) -> np.ndarray:
    """The board's orientation for tilt (tx, ty) in rad, as a quaternion (w, x, y, z).

    As in the simulator, tx > 0 lowers the +x edge (the ball rolls towards +x) and ty > 0
    lowers the +y edge: a rotation by tx about +y after one by -ty about +x (an outer and an
    inner gimbal; for these small angles the order hardly matters).
    """
    tx, ty = float(tilt[0]), float(tilt[1])
    cy, sy = math.cos(tx / 2), math.sin(tx / 2)  # about +y by tx
    cx, sx = math.cos(-ty / 2), math.sin(-ty / 2)  # about +x by -ty
    # (cy, 0, sy, 0) * (cx, sx, 0, 0)
    return np.array([cy * cx, cy * sx, sy * cx, -sy * sx])


def board_camera(maze: Maze) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A camera (position, look_at) in front of and above the board that shows all of it."""
    w, h = maze.field_size
    size = max(w, h)
    return (0.0, -0.5 * size, 0.95 * size), (0.0, -0.03 * size, 0.0)


def build_board_scene(scene: viser.SceneApi, maze: Maze, root: str = "/board", path: bool = True) -> BoardScene:
    """Add the board to a viser scene (`server.scene`, or a client's) and return its handles."""
    w, h = maze.field_size
    t = maze.frame_walls()[0].thickness
    root_frame = scene.add_frame(root, show_axes=False)
    prefix = f"{root}/maze"
    maze_frame = scene.add_frame(prefix, show_axes=False, position=(-w / 2, -h / 2, 0.0))
    scene.add_box(
        f"{prefix}/base",
        color=WOOD,
        dimensions=(w + 2 * t, h + 2 * t, BASE_DEPTH),
        position=(w / 2, h / 2, -BASE_DEPTH / 2),
        flat_shading=True,
    )
    verts, faces = wall_mesh(maze.all_walls, WALL_HEIGHT)
    scene.add_mesh_simple(f"{prefix}/walls", verts, faces, color=WALL_WOOD, flat_shading=True)
    if maze.holes:
        verts, faces = disc_mesh(maze.hole_centres, maze.hole_radii, z=0.0004)
        scene.add_mesh_simple(f"{prefix}/holes", verts, faces, color=HOLE, receive_shadow=False, cast_shadow=False)
    if path:
        add_marked_path(scene, prefix, maze)
    verts, faces = disc_mesh(np.array([maze.start]), np.array([maze.ball_radius * 1.2]), z=0.0005)
    scene.add_mesh_simple(f"{prefix}/start", verts, faces, color=START, cast_shadow=False)
    g = maze.goal
    verts, faces = ring_mesh(g.centre, g.radius, g.radius * 0.8, z=0.0005)
    scene.add_mesh_simple(f"{prefix}/goal", verts, faces, color=GOAL, cast_shadow=False)
    ball = scene.add_icosphere(
        f"{prefix}/ball",
        radius=maze.ball_radius,
        color=BALL,
        subdivisions=3,
        position=(maze.start[0], maze.start[1], maze.ball_radius),
    )
    return BoardScene(maze=maze, root=root_frame, maze_frame=maze_frame, ball=ball, prefix=prefix)


def add_marked_path(
    scene: viser.SceneApi, prefix: str, maze: Maze, visible: bool = True
) -> viser.LineSegmentsHandle | None:
    """The maze's marked path as line segments under the board frame `prefix`; None without a path."""
    if len(maze.path) < 2:
        return None
    pts = np.column_stack([maze.path_points, np.full(len(maze.path), 0.0006)])
    segs = np.stack([pts[:-1], pts[1:]], axis=1)
    return scene.add_line_segments(f"{prefix}/path", segs, colors=PATH, thickness=0.0015, visible=visible)


def set_board_pose(board: BoardScene, tilt: Sequence[float], ball: Sequence[float], visible: bool = True) -> None:
    """Tilt the board to (tx, ty) rad and put the ball's centre at (x, y) m in board coordinates."""
    board.root.wxyz = tilt_wxyz(tilt)
    board.ball.position = (float(ball[0]), float(ball[1]), board.maze.ball_radius)
    if board.ball.visible != visible:
        board.ball.visible = visible


def add_marker(
    scene: viser.SceneApi, board: BoardScene, name: str, position: Sequence[float], color: tuple[int, int, int]
) -> viser.MeshHandle:
    """A small flat disc on the board at (x, y), e.g. where the ball fell into a hole."""
    verts, faces = disc_mesh(np.array([position[:2]]), np.array([board.maze.ball_radius * 0.7]), z=0.0009, sides=16)
    return scene.add_mesh_simple(f"{board.prefix}/{name}", verts, faces, color=color, cast_shadow=False)


# -- meshes ------------------------------------------------------------------------------
_BOX_FACES = np.array(
    [
        [0, 2, 1], [0, 3, 2],  # bottom (z = 0), facing -z
        [4, 5, 6], [4, 6, 7],  # top, facing +z
        [0, 1, 5], [0, 5, 4],  # side a-b, right
        [1, 2, 6], [1, 6, 5],  # end b
        [2, 3, 7], [2, 7, 6],  # side b-a, left
        [3, 0, 4], [3, 4, 7],  # end a
    ]
)  # fmt: skip


def wall_mesh(walls: Sequence[Wall], height: float) -> tuple[np.ndarray, np.ndarray]:
    """One mesh of boxes: each wall's segment swept by half its thickness, its ends squared off."""
    verts, faces = [], []
    for i, wall in enumerate(walls):
        a, b = np.asarray(wall.a, float), np.asarray(wall.b, float)
        d = b - a
        length = float(np.hypot(*d))
        u = d / length if length > 0 else np.array([1.0, 0.0])
        n = np.array([u[1], -u[0]])  # right of a -> b
        r = wall.thickness / 2
        a0, b0 = a - u * r, b + u * r
        corners = [a0 + n * r, b0 + n * r, b0 - n * r, a0 - n * r]
        for z in (0.0, height):
            verts.extend([(c[0], c[1], z) for c in corners])
        faces.append(_BOX_FACES + 8 * i)
    return np.array(verts, dtype=np.float32), np.concatenate(faces).astype(np.uint32)


def disc_mesh(centres: np.ndarray, radii: np.ndarray, z: float, sides: int = 28) -> tuple[np.ndarray, np.ndarray]:
    """Flat discs facing +z, one triangle fan each."""
    ang = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    verts, faces = [], []
    for k, (c, r) in enumerate(zip(np.asarray(centres, float), np.asarray(radii, float))):
        base = k * (sides + 1)
        verts.append([c[0], c[1], z])
        verts.extend(np.column_stack([c + r * ring, np.full(sides, z)]).tolist())
        faces.extend([base, base + 1 + j, base + 1 + (j + 1) % sides] for j in range(sides))
    return np.array(verts, dtype=np.float32), np.array(faces, dtype=np.uint32)


def ring_mesh(
    centre: Sequence[float], outer: float, inner: float, z: float, sides: int = 40
) -> tuple[np.ndarray, np.ndarray]:
    """A flat annulus facing +z."""
    ang = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    c = np.asarray(centre, float)
    verts = np.vstack([c + outer * ring, c + inner * ring])
    verts = np.column_stack([verts, np.full(2 * sides, z)])
    faces = []
    for j in range(sides):
        k = (j + 1) % sides
        faces += [[j, k, sides + k], [j, sides + k, sides + j]]
    return verts.astype(np.float32), np.array(faces, dtype=np.uint32)
