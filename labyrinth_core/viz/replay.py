"""Replay a recorded game in 3D, offline: a self-contained HTML page made with viser's scene serializer.

The board is built in a throw-away viser server on 127.0.0.1 (any free port, stopped at
once), and every replay frame sets the board's tilt and the ball's position followed by a
sleep; the serializer records those messages and viser's client plays them back from
`file://` with pause, scrub and speed controls. Frames are downsampled (30 fps by default)
but the steps with a hole fall or a reset, and the step after, are always kept so the ball
is seen reaching the hole before it is put back on the path.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..demos.atomic import atomic_write_bytes
from ..demos.gamefile import GameFile
from ..errors import LabyrinthError
from ..sim.game import Event
from ..sim.maze import Maze
from .scene import add_marker, board_camera, build_board_scene, set_board_pose

HOLE_MARK = (200, 30, 30)
RESET_MARK = (230, 120, 20)
TRAIL = (220, 60, 160)
TRAIL_SECONDS = 1.0  # one trail node per second of play: the path so far, without resending it


def default_replays_dir() -> Path:
    """`static/replays/` beside the package: where the web app's 'Export replay page' writes."""
    return Path(__file__).resolve().parents[2] / "static" / "replays"


@dataclass(frozen=True)
class ReplayInfo:
    path: Path
    frames: int
    seconds: float
    bytes: int


def replay_frames(game: GameFile, fps: float) -> np.ndarray:
    """Rows of the game to show: about `fps` per second, plus each failure step and the step after it."""
    if not fps > 0:
        raise LabyrinthError(f"fps must be positive, got {fps}")
    t = game.time
    slot = np.floor(t * fps + 1e-9).astype(np.int64)
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = slot[1:] != slot[:-1]  # the first step of each 1/fps slot
    fail = np.flatnonzero(game.events & int(Event.HOLE | Event.RESET))
    keep[fail] = True
    keep[np.minimum(fail + 1, len(t) - 1)] = True
    keep[-1] = True
    return np.flatnonzero(keep)


def _hud(game: GameFile, k: int | None) -> str:
    if k is None:
        return f"{game.meta.player} · {game.meta.maze} · 0.0 s"
    ev = game.events[: k + 1]
    falls = int(np.count_nonzero(ev & int(Event.HOLE)))
    resets = int(np.count_nonzero(ev & int(Event.RESET)))
    clock = float(game.time[k]) + game.meta.rules.penalty_seconds * (falls + resets)
    text = f"{game.meta.player} · {game.meta.maze} · {clock:.1f} s"
    if falls or resets:
        text += f" · {falls} fall{'s' * (falls != 1)}, {resets} reset{'s' * (resets != 1)}"
    if ev[-1] & int(Event.GOAL):
        text += " · goal!"
    return text


def replay_html(game: GameFile, maze: Maze, fps: float = 30.0) -> tuple[str, int]:
    """The page's HTML and the number of frames in it."""
    import viser  # lazy: viser takes ~1 s to import, and the CLI imports this module (cli.serve) for its folder

    if game.meta.maze_hash != maze.geometry_hash():
        raise LabyrinthError(f"game {game.id or '(unsaved)'} was not played on maze {maze.name!r}")
    frames = replay_frames(game, fps)
    with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner even when not verbose
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        scene = server.scene
        position, look_at = board_camera(maze)
        server.initial_camera.position = position
        server.initial_camera.look_at = look_at
        board = build_board_scene(scene, maze)
        hud = scene.add_label(
            "/hud", _hud(game, None), position=(-maze.field_size[0] / 2, maze.field_size[1] / 2 + 0.02, 0.03)
        )
        start = game.meta.start
        set_board_pose(board, start.tilt, start.position)
        ser = server.get_scene_serializer()
        pos, tilt, ev, t = game.position, game.tilt, game.events, game.time
        fail_mask = int(Event.HOLE | Event.RESET)
        prev_t, prev_xy, prev_fail = 0.0, np.asarray(start.position, float), False
        trail: list[np.ndarray] = []
        trail_start, n_trail, last_hud = 0.0, 0, ""
        for k in frames:
            ser.insert_sleep(max(0.0, float(t[k]) - prev_t))
            prev_t = float(t[k])
            xy = pos[k]
            if not prev_fail:  # no trail across the jump from a failure to where the ball was put
                trail.append(np.array([[*prev_xy, 0.0012], [*xy, 0.0012]]))
            set_board_pose(board, tilt[k], xy)
            if ev[k] & fail_mask:
                kind = "fall" if ev[k] & int(Event.HOLE) else "reset"
                add_marker(scene, board, f"marks/{kind}-{k}", xy, HOLE_MARK if kind == "fall" else RESET_MARK)
            if trail and (prev_t - trail_start >= TRAIL_SECONDS or k == frames[-1]):
                scene.add_line_segments(
                    f"{board.prefix}/trail/{n_trail}", np.stack(trail), colors=TRAIL, thickness=0.0016
                )
                n_trail, trail, trail_start = n_trail + 1, [], prev_t
            text = _hud(game, int(k))
            if text != last_hud:
                hud.text = text
                last_hud = text
            prev_xy, prev_fail = xy, bool(ev[k] & fail_mask)
        ser.insert_sleep(1.0)  # hold the last frame a moment before the player loops
        return ser.as_html(), len(frames)
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def write_replay_html(game: GameFile, maze: Maze, out: str | Path, fps: float = 30.0) -> ReplayInfo:
    """Write the replay page atomically (temporary file, then rename)."""
    out = Path(out)
    html, n = replay_html(game, maze, fps)
    data = html.encode("utf-8")
    try:
        atomic_write_bytes(out, data)
    except OSError as exc:
        raise LabyrinthError(f"cannot write {out}: {exc.strerror or exc}") from None
    return ReplayInfo(path=out, frames=n, seconds=float(game.time[-1]), bytes=len(data))
