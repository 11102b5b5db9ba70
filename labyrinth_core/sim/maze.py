"""Mazes as data: a pydantic model of a Labyrinth board, loading by name or file, validation.

Coordinates are metres in the board frame: origin at one corner of the playing field,
x along its width, y along its height. The field is enclosed by a frame the simulator adds.
"""

from __future__ import annotations

import hashlib
import math
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, ValidationError, model_validator

from ..errors import MazeError, one_line
from ..files import read_regular_file
from ..strict_json import dumps_json, parse_json
from .geometry import point_segment_distance
from .strict import StrictModel

DEFAULT_MAZE = "brio-medium"
MAZE_FORMAT_VERSION = 1
DEFAULT_BALL_RADIUS = 0.0127 / 2
DEFAULT_HOLE_RADIUS = 0.0075
DEFAULT_WALL_THICKNESS = 0.005

# Load-time limits. A maze file is data from anywhere: without them a 1e300 m field or 100,000
# walls passes validation and then exhausts memory in the simulator. The BRIO boards are
# 0.276 x 0.231 m with at most 53 walls, 40 holes and 71 path points (files of 12 KB).
MAX_MAZE_FILE_BYTES = 1024 * 1024
MAX_FIELD_SIDE = 2.0  # m: no tabletop board is larger; every coordinate lies inside the field
MAX_WALLS = 1000
MAX_HOLES = 500
MAX_PATH_POINTS = 1000
MAX_BALL_RADIUS = 0.05  # m, like every radius and thickness below: boards are centimetres, not metres
MAX_HOLE_RADIUS = 0.05
MAX_GOAL_RADIUS = 0.1
MAX_WALL_THICKNESS = 0.05
# The path-progress table projects each cell of a 2 mm grid over the field onto every path
# segment, then tests its sight line against every wall: (cells x segments) and (cells x walls)
# arrays of ~70 bytes an entry (measured). 6 M entries keep that near 0.4 GB and a few seconds
# of building; brio-hard needs 1.1 M (path) and 1.0 M (walls).
GRID_CELL = 0.002
MAX_GRID_ENTRIES = 6_000_000

Point = tuple[float, float]
FieldSide = Annotated[float, Field(gt=0, le=MAX_FIELD_SIDE)]


class Wall(StrictModel):
    """A straight wall: the segment a→b, swept by half its thickness on each side."""

    a: Point
    b: Point
    thickness: float = Field(DEFAULT_WALL_THICKNESS, gt=0, le=MAX_WALL_THICKNESS)


class Hole(StrictModel):
    centre: Point
    radius: float = Field(DEFAULT_HOLE_RADIUS, gt=0, le=MAX_HOLE_RADIUS)


class GoalRegion(StrictModel):
    """The ball has finished when its centre is within `radius` of `centre`."""

    centre: Point
    radius: float = Field(0.012, gt=0, le=MAX_GOAL_RADIUS)


class Maze(StrictModel):
    format_version: int = MAZE_FORMAT_VERSION
    name: str = Field(min_length=1, max_length=100)
    description: str = ""
    source: str = ""
    field_size: tuple[FieldSide, FieldSide]
    ball_radius: float = Field(DEFAULT_BALL_RADIUS, gt=0, le=MAX_BALL_RADIUS)
    walls: list[Wall] = Field(default_factory=list, max_length=MAX_WALLS)
    holes: list[Hole] = Field(default_factory=list, max_length=MAX_HOLES)
    path: list[Point] = Field(max_length=MAX_PATH_POINTS)
    start: Point
    goal: GoalRegion

    @model_validator(mode="after")
    def _check_geometry(self) -> Maze:
        if self.format_version > MAZE_FORMAT_VERSION:
            raise ValueError(
                f"format_version {self.format_version} is newer than this software reads ({MAZE_FORMAT_VERSION})"
            )
        width, height = self.field_size
        eps = 1e-9

        def inside(p: Point) -> bool:
            return -eps <= p[0] <= width + eps and -eps <= p[1] <= height + eps

        for i, wall in enumerate(self.walls):
            for end in ("a", "b"):
                if not inside(getattr(wall, end)):
                    raise ValueError(f"walls[{i}].{end} {getattr(wall, end)} is outside the {width}x{height} m field")
        for i, hole in enumerate(self.holes):
            if not inside(hole.centre):
                raise ValueError(f"holes[{i}].centre {hole.centre} is outside the {width}x{height} m field")
        if len(self.path) < 2:
            raise ValueError(f"path has {len(self.path)} point(s); it needs at least two (start and goal)")
        self._check_grid_size()
        for i, p in enumerate(self.path):
            if not inside(p):
                raise ValueError(f"path[{i}] {p} is outside the field")
        for label, p in (("start", self.start), ("goal.centre", self.goal.centre)):
            if not inside(p):
                raise ValueError(f"{label} {p} is outside the field")
            for i, hole in enumerate(self.holes):
                if math.dist(p, hole.centre) < hole.radius:
                    raise ValueError(f"{label} {p} is inside holes[{i}]")
            if self.walls:
                dist = point_segment_distance(np.array([p]), self.wall_a, self.wall_b)[0]
                clearance = dist - self.wall_thickness / 2
                i = int(np.argmin(clearance))
                if clearance[i] < (self.ball_radius if label == "start" else 0.0):
                    raise ValueError(f"{label} {p} is inside walls[{i}] (the ball does not fit there)")
        if self.holes:
            pts = np.array(self.path, dtype=float)
            centres = np.array([h.centre for h in self.holes])
            dist = point_segment_distance(centres, pts[:-1], pts[1:])  # (holes, segments)
            radii = np.array([h.radius for h in self.holes])
            bad = np.argwhere(dist < radii[:, None])
            if len(bad):
                h, s = bad[0]
                raise ValueError(f"path segment {s} (path[{s}] to path[{s + 1}]) crosses holes[{h}]")
        return self

    def _check_grid_size(self) -> None:
        width, height = self.field_size
        nx, ny = math.ceil(width / GRID_CELL), math.ceil(height / GRID_CELL)
        for label, count in (
            ("path segments", len(self.path) - 1),
            ("walls (with the frame's 4)", len(self.walls) + 4),
        ):
            if nx * ny * count > MAX_GRID_ENTRIES:
                raise ValueError(
                    f"field_size {width:g} x {height:g} m with {count} {label} is too much to simulate: "
                    f"{nx} x {ny} grid cells x {count} = {nx * ny * count:,} entries, over the limit of "
                    f"{MAX_GRID_ENTRIES:,} (use a smaller field or fewer {label.split()[0]})"
                )

    def __eq__(self, other: object) -> bool:
        # pydantic compares __dict__, where the cached numpy views below also live (and
        # `array == array` has no truth value): compare the fields only.
        if not isinstance(other, Maze):
            return NotImplemented
        return all(getattr(self, f) == getattr(other, f) for f in type(self).model_fields)

    def model_copy(self, *, update: dict | None = None, deep: bool = False) -> Maze:
        """A validated copy; never carries the cached arrays of the original over."""
        data = {name: getattr(self, name) for name in type(self).model_fields}
        data.update(update or {})
        return type(self).model_validate(data)

    # Array views for the simulator and geometry code (computed once per maze object).
    @cached_property
    def wall_a(self) -> np.ndarray:
        return np.array([w.a for w in self.walls], dtype=float).reshape(-1, 2)

    @cached_property
    def wall_b(self) -> np.ndarray:
        return np.array([w.b for w in self.walls], dtype=float).reshape(-1, 2)

    @cached_property
    def wall_thickness(self) -> np.ndarray:
        return np.array([w.thickness for w in self.walls], dtype=float)

    @cached_property
    def hole_centres(self) -> np.ndarray:
        return np.array([h.centre for h in self.holes], dtype=float).reshape(-1, 2)

    @cached_property
    def hole_radii(self) -> np.ndarray:
        return np.array([h.radius for h in self.holes], dtype=float)

    @cached_property
    def path_points(self) -> np.ndarray:
        return np.array(self.path, dtype=float)

    @cached_property
    def path_length(self) -> float:
        return float(np.linalg.norm(np.diff(self.path_points, axis=0), axis=1).sum())

    def frame_walls(self) -> list[Wall]:
        """The board's frame: four walls just outside the field, inner faces on its edges."""
        w, h = self.field_size
        t = DEFAULT_WALL_THICKNESS
        o = t / 2
        return [
            Wall(a=(-t, -o), b=(w + t, -o), thickness=t),
            Wall(a=(-t, h + o), b=(w + t, h + o), thickness=t),
            Wall(a=(-o, -t), b=(-o, h + t), thickness=t),
            Wall(a=(w + o, -t), b=(w + o, h + t), thickness=t),
        ]

    @cached_property
    def all_walls(self) -> tuple[Wall, ...]:
        """The maze's walls, then the frame's: the order every wall index (contacts, primitives) counts in."""
        return (*self.walls, *self.frame_walls())

    def geometry_hash(self) -> str:
        """A hash of everything that shapes play (not the name or description)."""
        geometry = self.model_dump(include={"field_size", "ball_radius", "walls", "holes", "path", "start", "goal"})
        blob = dumps_json(geometry, sort_keys=True, separators=(",", ":")).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def to_json(self) -> str:
        return self.model_dump_json(indent=1) + "\n"


def _format_validation_error(err: ValidationError, origin: str, most: int = 10) -> str:
    lines = []
    errors = err.errors()
    for e in errors[:most]:
        loc = ".".join(str(x) for x in e["loc"]) or "(top level)"
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown field"
        lines.append(one_line(f"{loc[:100]}: {msg}"))
    more = f"; and {len(errors) - most} more" if len(errors) > most else ""
    return f"{origin} is not a valid maze: " + "; ".join(lines) + more


def builtin_maze_names() -> list[str]:
    folder = resources.files("labyrinth_core.sim") / "mazes"
    return sorted(p.name.removesuffix(".json") for p in folder.iterdir() if p.name.endswith(".json"))


def maze_from_json(text: str | bytes, origin: str = "maze") -> Maze:
    """A maze from JSON text; whatever the text holds, the only error raised is MazeError (one line)."""
    if len(text) > MAX_MAZE_FILE_BYTES:
        raise MazeError(f"{origin}: over the {MAX_MAZE_FILE_BYTES >> 20} MiB limit for a maze file")
    try:
        data = parse_json(text)
    except ValueError as exc:
        raise MazeError(f"{origin} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise MazeError(f"{origin} is not a valid maze: the top level must be a JSON object")
    try:
        return Maze.model_validate(data)
    except ValidationError as err:
        raise MazeError(_format_validation_error(err, origin)) from None
    except Exception as exc:  # noqa: BLE001 - e.g. MemoryError: a loader of untrusted files fails one known way
        raise MazeError(f"{origin} is not a valid maze ({type(exc).__name__}: {one_line(exc)})") from None


def load_maze(name_or_path: str | Path = DEFAULT_MAZE) -> Maze:
    """A built-in maze by name (`brio-medium`) or a maze JSON file by path; MazeError for anything else."""
    name = str(name_or_path)
    if name in builtin_maze_names():
        text = (resources.files("labyrinth_core.sim") / "mazes" / f"{name}.json").read_text()
        return maze_from_json(text, f"built-in maze {name!r}")
    path = Path(name)
    try:
        if not path.exists():
            raise MazeError(f"no maze {name!r}: not a built-in ({', '.join(builtin_maze_names())}) and no such file")
        if path.is_dir():
            raise MazeError(f"{path} is a folder, not a maze file")
    except (OSError, ValueError) as exc:  # a name too long for the file system, a NUL byte in it
        raise MazeError(f"no maze {one_line(name)[:200]!r}: {one_line(exc)}") from None
    return maze_from_json(read_regular_file(path, MAX_MAZE_FILE_BYTES, "maze file", MazeError), str(path))
