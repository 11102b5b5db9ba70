"""The game file: one recorded game (a person's, the teacher's or an agent's) per `.npz` file.

A game file is a plain (compressed) NumPy `.npz` archive, a zip of `.npy` arrays. Row k of
every per-step array is control step k (see `labyrinth_core.game` for the convention):

  time      (N,)   float64  s of play since the game began: (k + 1) / control_hz
  command   (N, 2) float64  board tilt commanded in step k (x, y), rad
  tilt      (N, 2) float64  board tilt after step k, rad; +x tilt rolls the ball towards +x
  position  (N, 2) float64  ball centre after step k, m, board frame
  velocity  (N, 2) float64  ball velocity after step k, m/s, board frame
  events    (N,)   uint8    events of step k, a bitmask: 1 hole fall, 2 no-progress reset, 4 goal
  meta      (M,)   uint8    UTF-8 JSON of `GameMeta` (format version, maze, player, result, ...)

Read with `numpy.load(path, allow_pickle=False)`: nothing in the file is a Python object.
Files are written to a temporary name, flushed to disk and renamed, so a crash never leaves
half a file under the final name; the same game and metadata give byte-identical files.
"""

from __future__ import annotations

import hashlib
import io
import math
import re
import zipfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StringConstraints, ValidationError, field_validator, model_validator

from .. import __version__
from ..errors import GameFileError, GameFileExistsError, one_line
from ..files import read_regular_file
from ..sim.game import Event, Game, GameResult, GameRules
from ..sim.maze import MAX_FIELD_SIDE, Maze
from ..sim.physics import PhysicsConfig
from ..strict_json import parse_json
from .atomic import atomic_output

GAME_FORMAT_VERSION = 1
ARRAY_SHAPES: dict[str, tuple[int, ...]] = {
    "time": (),
    "command": (2,),
    "tilt": (2,),
    "position": (2,),
    "velocity": (2,),
    "events": (),
}
ARRAY_DTYPES: dict[str, type] = {"events": np.uint8}  # every other array is float64
KNOWN_EVENTS = int(Event.HOLE | Event.RESET | Event.GOAL)
# A one-hour game is ≈ 16 MB of arrays; anything far beyond that is not a game file (or a zip bomb).
MAX_FILE_BYTES = 256 * 1024 * 1024
# How far (m) a recorded ball centre may be beyond the field's edge: the ball never reaches the
# edge (its radius keeps it off the frame), so this is room for rounding, not for play.
ON_BOARD_SLACK = 0.001
# The metadata of a shipped game is ≈ 5 KB (intent labels included).
MAX_META_BYTES = 1024 * 1024
# `policy:` is what `play --policy NAME[:ARGS]` writes: NAME:ARGS:SEED, where ARGS are numbers,
# key=value pairs, ids and paths; never markup or control characters. [0-9], not \d: that is any Unicode digit.
PLAYER_PATTERN = (
    r"^(human:[A-Za-z0-9 _.\-]{1,40}|teacher:[0-9]{1,12}|agent:[A-Za-z0-9_.:\-]{1,80}"
    r"|policy:[a-z][A-Za-z0-9 _.,:=+/~\-]{0,79})$"
)
Player = Annotated[str, StringConstraints(pattern=PLAYER_PATTERN)]


class IntentSpan(BaseModel):
    """The teacher's own label for steps [start, end): ground truth for the segmenter, never for learners."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    start: int = Field(ge=0)
    end: int = Field(ge=0)
    label: str = Field(min_length=1, max_length=60)

    @model_validator(mode="after")
    def _ordered(self) -> IntentSpan:
        if self.end <= self.start:
            raise ValueError(f"intent span [{self.start}, {self.end}) is empty or reversed")
        return self


class StartState(BaseModel):
    """The ball and board before the first step (board frame, SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    tilt: tuple[float, float] = (0.0, 0.0)


class GameMeta(BaseModel):
    """Everything about a game that is not a per-step array; stored as the file's `meta` record."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    format_version: int = Field(GAME_FORMAT_VERSION, ge=1, le=GAME_FORMAT_VERSION)
    maze: str = Field(min_length=1, max_length=100, description="the maze's name")
    maze_hash: str = Field(pattern=r"^[0-9a-f]{16}$", description="Maze.geometry_hash() of the board played")
    player: Player = Field(description="human:NAME, teacher:SEED, agent:ID or policy:SPEC")
    created: str = Field(description="when the game was played: ISO 8601 with a time zone")
    result: GameResult
    software_version: str = Field(min_length=1)
    control_hz: int = Field(ge=1, description="steps per second; equals physics.control_hz")
    start: StartState
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    rules: GameRules = Field(default_factory=GameRules)
    intent: list[IntentSpan] | None = Field(None, description="the teacher's labels; learners must not read them")
    notes: dict[str, str] = Field(default_factory=dict)

    @field_validator("created")
    @classmethod
    def _iso_with_zone(cls, value: str) -> str:
        try:
            when = datetime.fromisoformat(value)
        except ValueError:
            raise ValueError(f"{value!r} is not an ISO 8601 date and time") from None
        if when.tzinfo is None:
            raise ValueError(f"{value!r} has no time zone (write it in UTC, e.g. 2025-01-31T12:00:00+00:00)")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> GameMeta:
        if self.control_hz != self.physics.control_hz:
            raise ValueError(f"control_hz {self.control_hz} differs from physics.control_hz {self.physics.control_hz}")
        r = self.result
        if r.penalties != r.hole_falls + r.resets:
            raise ValueError(f"result.penalties {r.penalties} is not hole_falls + resets ({r.hole_falls + r.resets})")
        if self.intent:
            for a, b in zip(self.intent, self.intent[1:]):
                if b.start < a.end:
                    raise ValueError(f"intent spans overlap or are out of order at step {b.start}")
            if self.intent[-1].end > r.steps:
                raise ValueError(f"intent span ends at step {self.intent[-1].end}, after the game's {r.steps} steps")
        return self

    @classmethod
    def for_game(
        cls,
        game: Game,
        player: str,
        created: str | None = None,
        start: StartState | None = None,
        **extra: Any,
    ) -> GameMeta:
        """Metadata for a finished `Game`. Pass `created` for reproducible files (default: now, UTC),
        and `start` if the game was reset to a state other than the maze's start."""
        return cls(
            maze=game.maze.name,
            maze_hash=game.maze.geometry_hash(),
            player=player,
            created=created or datetime.now(timezone.utc).isoformat(timespec="seconds"),
            result=game.result(),
            software_version=__version__,
            control_hz=game.sim.config.control_hz,
            start=start or StartState(position=game.maze.start),
            physics=game.sim.config,
            rules=game.rules,
            **extra,
        )


class GameFile(BaseModel):
    """A loaded game: metadata and the per-step arrays (read-only), and where it was read from."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)
    meta: GameMeta
    arrays: dict[str, np.ndarray]
    path: Path | None = None
    content_hash: str = Field("", description="SHA-256 (hex) of the file's bytes as read; '' if not read from a file")

    @property
    def id(self) -> str:
        """The store id: the file name without `.npz` ('' for a game not read from a file)."""
        return self.path.stem if self.path is not None else ""

    @property
    def steps(self) -> int:
        return len(self.arrays["time"])

    @property
    def time(self) -> np.ndarray:
        return self.arrays["time"]

    @property
    def command(self) -> np.ndarray:
        return self.arrays["command"]

    @property
    def tilt(self) -> np.ndarray:
        return self.arrays["tilt"]

    @property
    def position(self) -> np.ndarray:
        return self.arrays["position"]

    @property
    def velocity(self) -> np.ndarray:
        return self.arrays["velocity"]

    @property
    def events(self) -> np.ndarray:
        return self.arrays["events"]

    def steps_with(self, event: Event) -> np.ndarray:
        """Indices of the steps whose events include `event` (e.g. Event.HOLE)."""
        return np.flatnonzero(self.arrays["events"] & int(event))


def _check_arrays(arrays: dict[str, np.ndarray], origin: str) -> None:
    missing = [k for k in ARRAY_SHAPES if k not in arrays]
    if missing:
        raise GameFileError(f"{origin}: missing array(s) {', '.join(missing)}")
    if arrays["time"].ndim != 1:
        raise GameFileError(f"{origin}: array 'time' has shape {arrays['time'].shape}, expected (steps,)")
    n = len(arrays["time"])
    if n == 0:
        raise GameFileError(f"{origin}: the game has no steps")
    for key, tail in ARRAY_SHAPES.items():
        a = arrays[key]
        if a.shape != (n, *tail):
            raise GameFileError(f"{origin}: array {key!r} has shape {a.shape}, expected {(n, *tail)}")
        want = np.dtype(ARRAY_DTYPES.get(key, np.float64))
        if a.dtype != want:
            raise GameFileError(f"{origin}: array {key!r} has dtype {a.dtype}, expected {want}")
        if want.kind == "f" and not np.all(np.isfinite(a)):
            k = int(np.argmax(~np.isfinite(a).reshape(n, -1).all(axis=1)))
            raise GameFileError(f"{origin}: array {key!r} contains NaN or infinite values (first at step {k})")
    bad_time = np.diff(arrays["time"]) <= 0
    if arrays["time"][0] < 0:
        raise GameFileError(f"{origin}: time starts at {arrays['time'][0]} s, before the game began")
    if np.any(bad_time):
        k = int(np.argmax(bad_time)) + 1
        raise GameFileError(
            f"{origin}: time does not increase at step {k} ({arrays['time'][k - 1]} s then {arrays['time'][k]} s)"
        )
    unknown = arrays["events"] & ~np.uint8(KNOWN_EVENTS)
    if np.any(unknown):
        k = int(np.argmax(unknown != 0))
        raise GameFileError(f"{origin}: events at step {k} has unknown bits ({int(arrays['events'][k])})")


def _check_against_meta(arrays: dict[str, np.ndarray], meta: GameMeta, origin: str) -> None:
    """The arrays and the recorded result must tell the same story."""
    r = meta.result
    n = len(arrays["time"])
    if r.steps != n:
        raise GameFileError(f"{origin}: metadata says {r.steps} steps, arrays have {n}")
    events = arrays["events"]
    holes = int(np.count_nonzero(events & int(Event.HOLE)))
    resets = int(np.count_nonzero(events & int(Event.RESET)))
    goals = np.flatnonzero(events & int(Event.GOAL))
    if holes != r.hole_falls:
        raise GameFileError(f"{origin}: metadata says {r.hole_falls} hole falls, events show {holes}")
    if resets != r.resets:
        raise GameFileError(f"{origin}: metadata says {r.resets} resets, events show {resets}")
    if r.completed != (len(goals) > 0) or (len(goals) and list(goals) != [n - 1]):
        raise GameFileError(
            f"{origin}: metadata says completed={r.completed}, but the goal event is at step(s) {goals.tolist()} of {n}"
        )
    if not math.isclose(float(arrays["time"][-1]), r.play_time, rel_tol=0, abs_tol=1e-6):
        raise GameFileError(f"{origin}: metadata says {r.play_time} s of play, time ends at {arrays['time'][-1]} s")
    clock = r.play_time + r.penalties * meta.rules.penalty_seconds
    if not math.isclose(r.time, clock, rel_tol=0, abs_tol=1e-6):
        raise GameFileError(
            f"{origin}: metadata says {r.time} s on the clock, but {r.play_time} s of play + {r.penalties} penalties "
            f"x {meta.rules.penalty_seconds:g} s make {clock:g} s"
        )


def _check_on_board(arrays: dict[str, np.ndarray], meta: GameMeta, origin: str, maze: Maze | None) -> None:
    """The ball stays on the board (the maze's field, or the largest field a maze may have) and the
    board within its tilt limit: a position of 1e300 m is finite, but no game of this software."""
    width, height = maze.field_size if maze is not None else (MAX_FIELD_SIDE, MAX_FIELD_SIDE)
    where = f"the {width:g} x {height:g} m field" if maze is not None else "any board"
    slack = ON_BOARD_SLACK
    points = np.vstack([np.asarray(meta.start.position, float)[None, :], arrays["position"]])
    off = (points < -slack).any(axis=1) | (points[:, 0] > width + slack) | (points[:, 1] > height + slack)
    if np.any(off):
        k = int(np.argmax(off))
        label = "the start position" if k == 0 else f"position at step {k - 1}"
        raise GameFileError(f"{origin}: {label} {tuple(points[k].tolist())} m is off {where}")
    limit = meta.physics.max_tilt * (1 + 1e-9)
    steep = np.abs(arrays["tilt"]).max(axis=1) > limit
    if np.any(steep):
        k = int(np.argmax(steep))
        raise GameFileError(
            f"{origin}: tilt at step {k} {tuple(arrays['tilt'][k].tolist())} rad is beyond the "
            f"board's limit of {meta.physics.max_tilt:g} rad"
        )


def game_arrays(game: Game) -> dict[str, np.ndarray]:
    return game.recording.arrays()


def save_game(path: str | Path, game: Game | dict[str, np.ndarray], meta: GameMeta, overwrite: bool = True) -> Path:
    """Write a game file atomically (temporary file, fsync, rename). Returns the path.

    With `overwrite=False` an existing file is never replaced, even by a racing writer
    (raises GameFileExistsError).
    """
    path = Path(path)
    maze = game.maze if isinstance(game, Game) else None
    arrays = game_arrays(game) if isinstance(game, Game) else game
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    _check_arrays(arrays, str(path))
    _check_against_meta(arrays, meta, str(path))
    _check_on_board(arrays, meta, str(path), maze)
    payload = {k: np.ascontiguousarray(arrays[k]) for k in ARRAY_SHAPES}
    payload["meta"] = np.frombuffer(meta.model_dump_json().encode("utf-8"), dtype=np.uint8)
    if not overwrite and path.exists():
        raise GameFileExistsError(f"{path} already exists")
    try:
        with atomic_output(path, overwrite) as fh:
            np.savez_compressed(fh, **payload)
    except FileExistsError:
        raise GameFileExistsError(f"{path} already exists") from None
    except OSError as exc:
        raise GameFileError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def _check_members(zf: zipfile.ZipFile, origin: str) -> None:
    """Unambiguous members within the size limit, checked before anything is decompressed."""
    infos = zf.infolist()
    names = [i.filename for i in infos]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:  # readers disagree on which copy counts: refuse rather than pick one
        raise GameFileError(f"{origin}: the zip holds member {twice[0]!r} more than once")
    if sum(i.file_size for i in infos) > MAX_FILE_BYTES:
        raise GameFileError(f"{origin}: too large to be a game file (over {MAX_FILE_BYTES >> 20} MiB unpacked)")


def _read_container(raw: bytes, origin: str) -> dict[str, np.ndarray]:
    """The arrays of an `.npz`, refusing anything that is not plain arrays in an intact zip."""
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as zf:
            _check_members(zf, origin)
            if zf.testzip() is not None:
                raise zipfile.BadZipFile("a member fails its CRC check")
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except GameFileError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc):
            raise GameFileError(
                f"{origin}: holds Python objects (pickled data); game files hold plain arrays only"
            ) from None
        raise GameFileError(f"{origin}: not a readable game file (truncated or corrupted: {one_line(exc)})") from None
    except Exception as exc:  # noqa: BLE001 - zlib, zip and .npy header errors all mean a damaged file
        raise GameFileError(f"{origin}: not a readable game file (truncated or corrupted: {one_line(exc)})") from None


def _parse_meta(meta_arr: np.ndarray, origin: str) -> GameMeta:
    if meta_arr.dtype != np.uint8 or meta_arr.ndim != 1:
        raise GameFileError(
            f"{origin}: the 'meta' record is not UTF-8 bytes (dtype {meta_arr.dtype}, shape {meta_arr.shape})"
        )
    if meta_arr.nbytes > MAX_META_BYTES:
        raise GameFileError(f"{origin}: the 'meta' record is over the {MAX_META_BYTES >> 20} MiB limit")
    try:
        meta_json = parse_json(meta_arr.tobytes())
    except ValueError as exc:
        raise GameFileError(f"{origin}: the 'meta' record is not valid JSON ({exc})") from None
    if not isinstance(meta_json, dict):
        raise GameFileError(f"{origin}: the 'meta' record is not a JSON object")
    version = meta_json.get("format_version")
    if isinstance(version, int) and version > GAME_FORMAT_VERSION:
        raise GameFileError(
            f"{origin}: format version {version} is newer than this software reads ({GAME_FORMAT_VERSION}); upgrade labyrinth"
        )
    try:
        return GameMeta.model_validate(meta_json)
    except ValidationError as err:
        e = err.errors()[0]
        loc = ".".join(str(x) for x in e["loc"]) or "(top level)"
        msg = "unknown field" if e["type"] == "extra_forbidden" else e["msg"].removeprefix("Value error, ")
        raise GameFileError(f"{origin}: bad metadata at {loc}: {one_line(msg)}") from None


def load_game(path: str | Path, maze: Maze | None = None) -> GameFile:
    """Read and check a game file; with `maze`, also check it was played on that geometry.

    Whatever the file holds, the only error raised is GameFileError (one line, naming the file).
    """
    path = Path(path)
    try:
        return _load_game(path, maze)
    except GameFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - a reader of untrusted files must fail in one known way
        raise GameFileError(f"{path}: not a readable game file ({type(exc).__name__}: {one_line(exc)})") from None


def _load_game(path: Path, maze: Maze | None) -> GameFile:
    origin = str(path)
    raw = read_regular_file(path, MAX_FILE_BYTES, "game file", GameFileError)
    arrays = _read_container(raw, origin)
    if "meta" not in arrays:
        raise GameFileError(f"{origin}: missing the 'meta' record")
    meta = _parse_meta(arrays.pop("meta"), origin)
    _check_arrays(arrays, origin)
    _check_against_meta(arrays, meta, origin)
    if maze is not None and meta.maze_hash != maze.geometry_hash():
        raise GameFileError(
            f"{origin}: recorded on maze {meta.maze!r} (geometry {meta.maze_hash}), "
            f"not on {maze.name!r} (geometry {maze.geometry_hash()})"
        )
    _check_on_board(arrays, meta, origin, maze)
    out = {}
    for k in ARRAY_SHAPES:
        a = arrays[k]
        a.setflags(write=False)  # a loaded game is a record: learners must not edit it in place
        out[k] = a
    return GameFile(meta=meta, arrays=out, path=path, content_hash=hashlib.sha256(raw).hexdigest())


def safe_id(text: str) -> str:
    """A file-name-safe id fragment: letters, digits, '-' and '_' only, starting with a letter or digit."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-_")[:60] or "game"
