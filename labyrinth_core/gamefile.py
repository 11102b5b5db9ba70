"""The game file: one recorded game (a person's, the teacher's or an agent's) per `.npz` file.

Arrays (row k is control step k; see `labyrinth_core.game` for the convention):
  time      (N,)   float64  s since the game began, (k + 1) / control_hz
  command   (N, 2) float64  commanded board tilt, rad
  tilt      (N, 2) float64  board tilt after the step, rad
  position  (N, 2) float64  ball centre after the step, m, board frame
  velocity  (N, 2) float64  ball velocity after the step, m/s
  events    (N,)   uint8    bitmask: 1 hole fall, 2 no-progress reset, 4 goal
  meta      (M,)   uint8    UTF-8 JSON of `GameMeta`

Read with `numpy.load(path, allow_pickle=False)`: nothing in the file is a Python object.
Files are written to a temporary name and renamed, so a crash never leaves half a file.
"""

from __future__ import annotations

import io
import json
import os
import re
import tempfile
import zipfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StringConstraints, ValidationError

from .errors import GameFileError
from .game import Game, GameResult, GameRules
from .maze import Maze
from .physics import PhysicsConfig

GAME_FORMAT_VERSION = 1
ARRAY_SHAPES: dict[str, tuple[int, ...]] = {
    "time": (),
    "command": (2,),
    "tilt": (2,),
    "position": (2,),
    "velocity": (2,),
    "events": (),
}
ARRAY_DTYPES = {"events": np.uint8}
PLAYER_PATTERN = r"^(human:[A-Za-z0-9 _.\-]{1,40}|teacher:\d{1,12}|agent:[A-Za-z0-9_.:\-]{1,80}|policy:.{1,80})$"
Player = Annotated[str, StringConstraints(pattern=PLAYER_PATTERN)]


class IntentSpan(BaseModel):
    """The teacher's own label for steps [start, end): ground truth for the segmenter, never for learners."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    start: int = Field(ge=0)
    end: int = Field(ge=0)
    label: str


class StartState(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    tilt: tuple[float, float] = (0.0, 0.0)


class GameMeta(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    format_version: int = GAME_FORMAT_VERSION
    maze: str
    maze_hash: str
    player: Player
    created: str = Field(description="ISO 8601, UTC")
    result: GameResult
    software_version: str
    control_hz: int
    start: StartState
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    rules: GameRules = Field(default_factory=GameRules)
    intent: list[IntentSpan] | None = None
    notes: dict[str, str] = Field(default_factory=dict)

    @classmethod
    def for_game(cls, game: Game, player: str, created: str | None = None, **extra) -> "GameMeta":
        from . import __version__

        return cls(
            maze=game.maze.name,
            maze_hash=game.maze.geometry_hash(),
            player=player,
            created=created or datetime.now(timezone.utc).isoformat(timespec="seconds"),
            result=game.result(),
            software_version=__version__,
            control_hz=game.sim.config.control_hz,
            start=StartState(position=game.maze.start),
            physics=game.sim.config,
            rules=game.rules,
            **extra,
        )


class GameFile(BaseModel):
    """A loaded game: metadata and the per-step arrays."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)
    meta: GameMeta
    arrays: dict[str, np.ndarray]

    @property
    def steps(self) -> int:
        return len(self.arrays["time"])

    def __getattr__(self, name: str):  # game.position, game.velocity, ...
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)


def _check_arrays(arrays: dict[str, np.ndarray], origin: str) -> None:
    missing = [k for k in ARRAY_SHAPES if k not in arrays]
    if missing:
        raise GameFileError(f"{origin}: missing array(s) {', '.join(missing)}")
    n = len(arrays["time"])
    if n == 0:
        raise GameFileError(f"{origin}: the game has no steps")
    for key, tail in ARRAY_SHAPES.items():
        a = arrays[key]
        if a.shape != (n, *tail):
            raise GameFileError(f"{origin}: array {key!r} has shape {a.shape}, expected {(n, *tail)}")
        if key in ARRAY_DTYPES:
            if a.dtype != ARRAY_DTYPES[key]:
                raise GameFileError(f"{origin}: array {key!r} has dtype {a.dtype}, expected {np.dtype(ARRAY_DTYPES[key])}")
        elif not np.issubdtype(a.dtype, np.floating):
            raise GameFileError(f"{origin}: array {key!r} has dtype {a.dtype}, expected float64")
        elif not np.all(np.isfinite(a)):
            raise GameFileError(f"{origin}: array {key!r} contains NaN or infinite values")
    if np.any(np.diff(arrays["time"]) <= 0):
        k = int(np.argmax(np.diff(arrays["time"]) <= 0))
        raise GameFileError(f"{origin}: time does not increase at step {k + 1}")


def game_arrays(game: Game) -> dict[str, np.ndarray]:
    return game.recording.arrays()


def save_game(path: str | Path, game: Game | dict[str, np.ndarray], meta: GameMeta) -> Path:
    """Write a game file atomically (temporary file, fsync, rename). Returns the path."""
    path = Path(path)
    arrays = game_arrays(game) if isinstance(game, Game) else game
    _check_arrays(arrays, str(path))
    if meta.result.steps != len(arrays["time"]):
        raise GameFileError(f"{path}: metadata says {meta.result.steps} steps, arrays have {len(arrays['time'])}")
    payload = {k: np.ascontiguousarray(arrays[k], dtype=ARRAY_DTYPES.get(k, np.float64)) for k in ARRAY_SHAPES}
    payload["meta"] = np.frombuffer(meta.model_dump_json().encode("utf-8"), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_game(path: str | Path, maze: Maze | None = None) -> GameFile:
    """Read and check a game file; with `maze`, also check it was played on that geometry."""
    path = Path(path)
    origin = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise GameFileError(f"{origin}: no such game file") from None
    except OSError as exc:
        raise GameFileError(f"{origin}: cannot read: {exc.strerror}") from None
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, zipfile.LargeZipFile) as exc:
        raise GameFileError(f"{origin}: not a readable game file (truncated or corrupted: {exc})") from None
    if "meta" not in arrays:
        raise GameFileError(f"{origin}: missing the 'meta' record")
    try:
        meta_json = json.loads(arrays.pop("meta").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise GameFileError(f"{origin}: the 'meta' record is not valid JSON") from None
    version = meta_json.get("format_version") if isinstance(meta_json, dict) else None
    if isinstance(version, int) and version > GAME_FORMAT_VERSION:
        raise GameFileError(
            f"{origin}: format version {version} is newer than this software reads ({GAME_FORMAT_VERSION}); upgrade labyrinth"
        )
    try:
        meta = GameMeta.model_validate(meta_json)
    except ValidationError as err:
        e = err.errors()[0]
        loc = ".".join(str(x) for x in e["loc"])
        raise GameFileError(f"{origin}: bad metadata at {loc}: {e['msg']}") from None
    _check_arrays(arrays, origin)
    if meta.result.steps != len(arrays["time"]):
        raise GameFileError(f"{origin}: metadata says {meta.result.steps} steps, arrays have {len(arrays['time'])}")
    if maze is not None and meta.maze_hash != maze.geometry_hash():
        raise GameFileError(
            f"{origin}: recorded on maze {meta.maze!r} (geometry {meta.maze_hash}), "
            f"not on {maze.name!r} (geometry {maze.geometry_hash()})"
        )
    return GameFile(meta=meta, arrays={k: arrays[k] for k in ARRAY_SHAPES})


def safe_id(text: str) -> str:
    """A file-name-safe id fragment: letters, digits, '-' and '_' only."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-")[:60] or "game"
