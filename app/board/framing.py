"""Where the camera goes so that the whole board is seen in the part of the page the panel leaves free.

No viser here, only geometry. viser 1.1.1 lays its GUI panel out in one of two ways (checked in
headless chromium): on a page wider than mantine's `xs` breakpoint (36em = 576 px) it floats at
the top right, 24em = 384 px wide for `control_width="large"`, 15 px from the edges, as tall as
its contents (a long panel reaches the bottom: it is taken as a full-height column); on a
narrower page it is a sheet at the bottom, up to 60% of the page tall. `free_rect` gives the
rest of the canvas; `frame_board` places a camera of fixed orientation (looking down at the board
from a little in front) and field of view so that the board's bounding box, tilted either way,
fits that rectangle with a margin, as large as it can be and centred in it.

The fit has a closed form: with the orientation fixed and the camera at a·right + b·down +
c·forward, every corner's pixel bound is linear in (a, b) once c is chosen, the feasible interval
of a (and of b) shrinks linearly as c grows, and the nearest camera is where the first interval
closes. The sideways position is then chosen to centre the board's image in the rectangle.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from labyrinth_core.sim.maze import Maze
from labyrinth_core.sim.physics import PhysicsConfig
from labyrinth_core.viz.scene import BASE_DEPTH, WALL_HEIGHT, tilt_wxyz

MOBILE_MAX_WIDTH = 576  # px: mantine's xs breakpoint; at most this wide, viser shows a bottom sheet
PANEL_WIDTH = 384  # px: the floating panel with control_width="large" (24em)
PANEL_INSET = 15  # px between the floating panel and the page's edge
PANEL_GAP = 8  # px kept clear between the board and the panel
SHEET_MAX_FRACTION = 0.6  # of the page's height: the bottom sheet's largest height
MARGIN_FRACTION = 0.03  # of the free rectangle's smaller side, around the board
MIN_MARGIN = 6.0  # px
VIEW_FROM_VERTICAL = math.radians(16.0)  # the camera looks down at the board, tipped this much towards +y
FOV = math.radians(50.0)  # vertical field of view
DEFAULT_WINDOW = (1280, 800)  # the server's initial camera is framed for this page
UP = np.array([0.0, 0.0, 1.0])


class Rect(NamedTuple):
    """A rectangle of the canvas in pixels, x to the right and y down from the top-left corner."""

    left: float
    top: float
    right: float
    bottom: float

    @property
    def width(self) -> float:
        return self.right - self.left

    @property
    def height(self) -> float:
        return self.bottom - self.top

    def inset(self, by: float) -> Rect:
        return Rect(self.left + by, self.top + by, self.right - by, self.bottom - by)


class CameraPose(NamedTuple):
    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    fov: float  # vertical, rad


def free_rect(width: float, height: float) -> Rect:
    """The part of a `width` × `height` (CSS px) canvas that viser's GUI panel does not cover."""
    if width <= 0 or height <= 0:
        raise ValueError(f"the canvas must have a size, got {width} × {height}")
    if width <= MOBILE_MAX_WIDTH:
        return Rect(0.0, 0.0, float(width), float(height) * (1.0 - SHEET_MAX_FRACTION))
    right = max(width - PANEL_INSET - PANEL_WIDTH - PANEL_GAP, 0.25 * width)  # a tiny window: keep a strip
    return Rect(0.0, 0.0, float(right), float(height))


def rotation(wxyz: np.ndarray) -> np.ndarray:
    """The 3 × 3 rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


TILT_SAMPLES = 5  # per axis, from -max_tilt to max_tilt: a corner's extremes lie at or near the samples
BOX_PAD = 0.001  # m on every side: what a corner can reach between the samples (< 0.1 mm at 0.14 rad)


def board_corners(maze: Maze, max_tilt: float) -> np.ndarray:
    """(8, 3) world corners of a box holding the board (frame, walls, base, ball) at any tilt up to
    `max_tilt` either way: the scene's board is centred on the origin, its field level at z = 0, and
    tilts about its centre as `set_board_pose` turns it."""
    w, h = maze.field_size
    t = maze.frame_walls()[0].thickness
    half_x, half_y = w / 2 + t, h / 2 + t
    top = max(WALL_HEIGHT, 2 * maze.ball_radius)
    flat = np.array([(sx * half_x, sy * half_y, z) for sx in (-1, 1) for sy in (-1, 1) for z in (-BASE_DEPTH, top)])
    angles = np.linspace(-max_tilt, max_tilt, TILT_SAMPLES)
    turned = np.concatenate([flat @ rotation(tilt_wxyz((tx, ty))).T for tx in angles for ty in angles])
    lo, hi = turned.min(axis=0) - BOX_PAD, turned.max(axis=0) + BOX_PAD
    return np.array([(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def view_axes(tipped: float = VIEW_FROM_VERTICAL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, down, forward) of a camera looking down, tipped `tipped` rad from vertical towards +y,
    with +z up (OpenCV axes, as viser's camera uses)."""
    forward = np.array([0.0, math.sin(tipped), -math.cos(tipped)])
    up = UP - (UP @ forward) * forward
    down = -up / np.linalg.norm(up)
    return np.cross(down, forward), down, forward


def project(
    points: np.ndarray,
    position: np.ndarray,
    axes: tuple[np.ndarray, np.ndarray, np.ndarray],
    width: float,
    height: float,
    fov: float,
) -> np.ndarray:
    """(n, 2) pixels of world `points` seen from `position` with camera `axes` (right, down, forward)."""
    right, down, forward = axes
    d = np.asarray(points, dtype=float) - position
    depth = d @ forward
    if np.any(depth <= 0):
        raise ValueError("a point is behind the camera")
    f = (height / 2) / math.tan(fov / 2)
    return np.stack([width / 2 + f * (d @ right) / depth, height / 2 + f * (d @ down) / depth], axis=1)


def _centred(along: np.ndarray, depth0: np.ndarray, c: float, lo: float, hi: float) -> float:
    """The camera's coordinate `a` along one image axis that centres the corners' image between the
    bounds lo..hi of the line of sight's slope (the pixel is the image's centre + f (along_i - a) / depth_i)."""
    depth = depth0 - c
    # the feasible interval of a (every corner inside [lo, hi]), in closed form
    a_min = float(np.max(along - hi * depth))
    a_max = float(np.min(along - lo * depth))
    target = (lo + hi) / 2
    for _ in range(60):  # bisection: the middle of the image's extent, as a function of a, only falls
        a = (a_min + a_max) / 2
        ratio = (along - a) / depth
        if (ratio.min() + ratio.max()) / 2 > target:
            a_min = a
        else:
            a_max = a
    return (a_min + a_max) / 2


def frame_board(
    corners: np.ndarray,
    width: float,
    height: float,
    rect: Rect | None = None,
    fov: float = FOV,
    tipped: float = VIEW_FROM_VERTICAL,
) -> CameraPose:
    """The camera (position, look_at on the board's plane, fov) that shows `corners` as large as they
    fit in `rect` (default: `free_rect(width, height)`, less a margin), centred in it."""
    rect = rect or free_rect(width, height)
    margin = max(MIN_MARGIN, MARGIN_FRACTION * min(rect.width, rect.height))
    inner = rect.inset(margin) if min(rect.width, rect.height) > 4 * margin else rect
    right, down, forward = view_axes(tipped)
    f = (height / 2) / math.tan(fov / 2)
    # pixel bounds as slopes of the line of sight: x/z in [alpha_lo, alpha_hi], y/z in [beta_lo, beta_hi]
    alpha = ((inner.left - width / 2) / f, (inner.right - width / 2) / f)
    beta = ((inner.top - height / 2) / f, (inner.bottom - height / 2) / f)
    along_r, along_d, depth0 = corners @ right, corners @ down, corners @ forward
    # the interval of a is [max(along - alpha_hi (depth0 - c)), min(along - alpha_lo (depth0 - c))]:
    # it is empty once c > (min(along - alpha_lo depth0) - max(along - alpha_hi depth0)) / (alpha_hi - alpha_lo)
    c_r = (np.min(along_r - alpha[0] * depth0) - np.max(along_r - alpha[1] * depth0)) / (alpha[1] - alpha[0])
    c_d = (np.min(along_d - beta[0] * depth0) - np.max(along_d - beta[1] * depth0)) / (beta[1] - beta[0])
    c = float(min(c_r, c_d))
    if not c < depth0.min():
        raise ValueError("the board cannot be framed in front of the camera")
    a = _centred(along_r, depth0, c, alpha[0], alpha[1])
    b = _centred(along_d, depth0, c, beta[0], beta[1])
    position = a * right + b * down + c * forward
    t = -position[2] / forward[2]  # where the line of sight meets the board's plane: the orbit's centre
    look_at = position + t * forward
    return CameraPose(tuple(float(v) for v in position), tuple(float(v) for v in look_at), float(fov))


def app_camera(
    maze: Maze, max_tilt: float = PhysicsConfig().max_tilt, size: tuple[float, float] = DEFAULT_WINDOW
) -> CameraPose:
    """The camera that frames `maze`'s board in a page of `size` CSS px beside viser's panel."""
    return frame_board(board_corners(maze, max_tilt), *size)


class CanvasScale:
    """How many canvas pixels make one CSS pixel, followed from the sizes a client reports.

    viser reports the canvas's drawing-buffer size, and its client lowers the drawing resolution
    when frames are slow (the same page, fewer pixels). Such a change sends no message of its
    own: the new size arrives with the next camera move. A window that changes size sends its
    camera unmoved. So a new size with the camera unmoved is a new window (framed again); a new
    size that comes with a move and keeps the aspect ratio is a new resolution of the same page
    (no new framing: the picture is the same, in fewer pixels). The first size is taken as CSS
    pixels (true at a device pixel ratio of 1; on a high-DPI screen the panel is then taken as
    narrower than it is)."""

    ASPECT_TOLERANCE = 0.01

    def __init__(self) -> None:
        self.scale = 1.0
        self._last: tuple[int, int] | None = None

    def css_size(self, width: int, height: int, moved: bool = False) -> tuple[tuple[float, float], bool]:
        """(the canvas's CSS size, whether the window changed) for a size reported with the camera
        `moved` since its last report, or not."""
        last = self._last
        self._last = (width, height)
        if last is not None and (width, height) != last and moved:
            same_aspect = abs(width / height - last[0] / last[1]) <= self.ASPECT_TOLERANCE * (last[0] / last[1])
            if same_aspect:
                self.scale *= width / last[0]  # the same page drawn at another resolution
                return (width / self.scale, height / self.scale), False
        return (width / self.scale, height / self.scale), last is None or (width, height) != last
