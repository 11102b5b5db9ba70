"""The simulated board: a marble rolling on a tilting Labyrinth, with pymunk.

The model (see shared/notes/physics.md):
- the board tilt (tx, ty) is a state that follows the commanded tilt at a limited rate and
  is clamped to ±max_tilt; tx tilts the board so that the ball rolls towards +x;
- a solid ball rolling without slipping accelerates at (5/7)·g·sin(tilt) along each axis,
  less rolling resistance (5/7)·g·μ_rr·cos(tilt) against its motion;
- walls are pymunk segments with restitution and rubbing friction; the ball has infinite
  moment so it slides along walls instead of spinning like a coin;
- the ball falls into a hole when its centre is inside the hole's radius.

The tilt acceleration is applied once per control step (as gravity here, as a per-body
force in the batched simulator). With a unit mass both are the same floating-point
numbers, so the two simulators give identical trajectories.

Speed: the step calls Chipmunk through pymunk's cffi `lib` directly (`cpSpaceStep`,
`cpBodyGetPosition`, ...). pymunk's Python wrappers cost ≈ 2 µs per `Space.step` and
≈ 1 µs per property, more than the C step of one ball (≈ 0.3 µs); the space is ours
alone, so none of the wrapper's bookkeeping (adding and removing objects during a step,
post-step callbacks) is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
from pydantic import BaseModel, ConfigDict, Field
from pymunk._chipmunk_cffi import lib as _cp

from .maze import Maze

BALL_GROUP = 1  # balls share a ShapeFilter group: boards in one space never touch each other


class PhysicsConfig(BaseModel):
    """Physical constants and integration settings (SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    gravity: float = Field(9.81, gt=0)
    rolling_resistance: float = Field(0.0012, ge=0, le=0.1, description="μ_rr, dimensionless")
    wall_restitution: float = Field(0.2, ge=0, le=1)
    wall_friction: float = Field(0.05, ge=0, le=2, description="Coulomb friction of the ball rubbing a wall")
    max_tilt: float = Field(0.14, gt=0, le=0.5, description="rad")
    max_tilt_rate: float = Field(1.0, gt=0, description="rad/s: how fast the board follows the command")
    control_hz: int = Field(60, ge=10, le=1000)
    substeps: int = Field(4, ge=1, le=32)
    solver_iterations: int = Field(4, ge=1, le=50)

    @property
    def dt(self) -> float:
        return 1.0 / self.control_hz


# Taylor series of sin(x)/x and cos(x) in u = x², truncated where the first omitted term of
# cos (the larger) is below TILT_SERIES_TOLERANCE at the tilt limit: 4 terms at 0.14 rad.
# The truncation is ~1e-10 relative to the tilt's pull: far below anything physical, and
# every dropped term saves numpy calls in the batched simulator.
TILT_SERIES_TOLERANCE = 1e-10


def _series_terms(max_tilt: float) -> int:
    terms = 2
    while max_tilt ** (2 * terms) / math.factorial(2 * terms) > TILT_SERIES_TOLERANCE:
        terms += 1
    return terms


def tilt_coefficients(cfg: PhysicsConfig) -> np.ndarray:
    """Polynomial coefficients (terms, 4), lowest power first, for the tilt accelerations.

    With u = tilt² per axis, the columns are g₅₇·sin(x)/x (for x and y), g₅₇·μ_rr·cos(x)
    and cos(y), so that gx = tx·P₀(tx²), gy = ty·P₁(ty²), rr = P₂(tx²)·P₃(ty²).
    The evaluation uses + and * only, in Horner order, so a Python float and a numpy
    array give bit-identical results (libm's sin and numpy's vectorised sin may differ
    in the last bit).
    """
    g57 = 5.0 / 7.0 * cfg.gravity
    g57mu = g57 * cfg.rolling_resistance
    rows = []
    for j in range(_series_terms(cfg.max_tilt)):
        s = (-1) ** j / math.factorial(2 * j + 1)
        c = (-1) ** j / math.factorial(2 * j)
        rows.append([g57 * s, g57 * s, g57mu * c, c])
    return np.array(rows)


def tilt_accelerations(tx: float, ty: float, rows_desc: list[list[float]]) -> tuple[float, float, float]:
    """(gx, gy, rr) for one board: the tilt's pull per axis and the rolling resistance.

    rows_desc: tilt_coefficients(cfg) highest power first, as lists (`k[::-1].tolist()`).
    """
    ux = tx * tx
    uy = ty * ty
    top, nxt = rows_desc[0], rows_desc[1]
    px = top[0] * ux + nxt[0]
    py = top[1] * uy + nxt[1]
    pr = top[2] * ux + nxt[2]
    pc = top[3] * uy + nxt[3]
    for i in range(2, len(rows_desc)):
        row = rows_desc[i]
        px = px * ux + row[0]
        py = py * uy + row[1]
        pr = pr * ux + row[2]
        pc = pc * uy + row[3]
    return tx * px, ty * py, pr * pc


@dataclass(frozen=True)
class WallContact:
    wall: int  # index into maze.walls; len(maze.walls) + k for the frame's walls
    normal: tuple[float, float]  # unit vector from the wall towards the ball


@dataclass
class BoardState:
    """Everything that defines the board's future, given the commands."""

    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    tilt: tuple[float, float] = (0.0, 0.0)


def _add_walls(space: pymunk.Space, maze: Maze, cfg: PhysicsConfig) -> dict[pymunk.Shape, int]:
    index = {}
    for i, wall in enumerate(maze.all_walls):
        seg = pymunk.Segment(space.static_body, wall.a, wall.b, wall.thickness / 2)
        seg.elasticity = cfg.wall_restitution
        seg.friction = cfg.wall_friction
        space.add(seg)
        index[seg] = i
    return index


def _new_space(cfg: PhysicsConfig) -> pymunk.Space:
    space = pymunk.Space()
    space.collision_slop = 1e-4  # metres; pymunk's default 0.1 would be 10 cm
    space.iterations = cfg.solver_iterations
    return space


def _new_ball(space: pymunk.Space, maze: Maze) -> pymunk.Body:
    body = pymunk.Body(1.0, float("inf"))  # unit mass: force == acceleration, exactly
    shape = pymunk.Circle(body, maze.ball_radius)
    shape.elasticity = 1.0  # pymunk multiplies: the wall's value is the restitution
    shape.friction = 1.0
    shape.filter = pymunk.ShapeFilter(group=BALL_GROUP)
    space.add(body, shape)
    return body


class HoleLookup:
    """Which hole (if any) a ball centre is in: a coarse grid of candidates, then an exact test."""

    def __init__(self, maze: Maze, cell: float = 0.004) -> None:
        self.cell = cell
        self.centres = [tuple(map(float, c)) for c in maze.hole_centres]
        self.radii_sq = [float(r) ** 2 for r in maze.hole_radii]
        self._cells: dict[tuple[int, int], tuple[int, ...]] = {}
        for k, ((cx, cy), r) in enumerate(zip(self.centres, maze.hole_radii)):
            for i in range(int((cx - r) // cell), int((cx + r) // cell) + 1):
                for j in range(int((cy - r) // cell), int((cy + r) // cell) + 1):
                    self._cells[(i, j)] = self._cells.get((i, j), ()) + (k,)

    def find(self, x: float, y: float) -> int:
        cands = self._cells.get((int(x // self.cell), int(y // self.cell)))
        if cands:
            for k in cands:
                cx, cy = self.centres[k]
                if (x - cx) * (x - cx) + (y - cy) * (y - cy) < self.radii_sq[k]:
                    return k
        return -1

    def find_many(self, xy: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
        if len(centres) == 0:
            return np.full(len(xy), -1)
        d2 = ((xy[:, None, :] - centres[None, :, :]) ** 2).sum(axis=-1)
        inside = d2 < radii[None, :] ** 2
        return np.where(inside.any(axis=1), inside.argmax(axis=1), -1)


def forget_position_correction(body: pymunk.Body) -> None:
    """Clear the velocity Chipmunk's solver left to push the ball out of a wall it overlapped
    (`v_bias`): it is spent on the body's next position update, so a ball moved by `reset` while it
    touched a wall went on from its new place by the old contact's correction, and the first step of
    its next game depended on where and how long it had waited before (found by a lockstep run that
    paused between games). A position update of zero length clears it and moves nothing."""
    _cp.cpBodyUpdatePosition(body._body, 0.0)


class BoardSim:
    """One board. `step(cmd)` advances one control step (1/control_hz s).

    Set the ball's state through `reset()`: the step keeps Chipmunk's pointers and reads
    the body through them, and `state` reports what the last step or reset left.
    """

    def __init__(self, maze: Maze, config: PhysicsConfig | None = None) -> None:
        self.maze = maze
        self.config = cfg = config or PhysicsConfig()
        self.space = _new_space(cfg)
        self._wall_index = _add_walls(self.space, maze, cfg)
        self.body = _new_ball(self.space, maze)
        self.space.step(0.0)  # lets pymunk run its checks of the new body once (a zero step moves nothing)
        self._space_ptr = self.space._space
        self._body_ptr = self.body._body
        self.holes = HoleLookup(maze)
        self._h = cfg.dt / cfg.substeps
        self._k = tilt_coefficients(cfg)[::-1].tolist()
        self._rate = cfg.max_tilt_rate * cfg.dt
        self._rest_speed_factor = cfg.dt
        self.tilt = (0.0, 0.0)
        self.position = (0.0, 0.0)
        self.velocity = (0.0, 0.0)
        self.hole = -1  # index of the hole the ball is in, or -1
        self.reset()

    def reset(self, state: BoardState | None = None) -> None:
        state = state or BoardState(position=self.maze.start)
        self.body.position = state.position
        self.body.velocity = state.velocity
        forget_position_correction(self.body)
        p, v = self.body.position, self.body.velocity
        self.position = (p.x, p.y)
        self.velocity = (v.x, v.y)
        self.tilt = (float(state.tilt[0]), float(state.tilt[1]))
        self.hole = self.holes.find(p.x, p.y)
        self.space.reindex_shapes_for_body(self.body)

    @property
    def state(self) -> BoardState:
        return BoardState(self.position, self.velocity, self.tilt)

    def step(self, cmd_x: float, cmd_y: float) -> int:
        """One control step with the commanded tilt. Returns the hole the ball fell in, or -1."""
        cfg = self.config
        m, r = cfg.max_tilt, self._rate
        tx, ty = self.tilt
        cx = min(max(cmd_x, -m), m)
        cy = min(max(cmd_y, -m), m)
        tx = min(max(tx + min(max(cx - tx, -r), r), -m), m)
        ty = min(max(ty + min(max(cy - ty, -r), r), -m), m)
        self.tilt = (tx, ty)
        gx, gy, rr = tilt_accelerations(tx, ty, self._k)
        vx, vy = self.velocity
        speed = math.sqrt(vx * vx + vy * vy)
        bp = self._body_ptr
        if self.hole >= 0:  # a fallen ball stays put until the game moves it
            ax = ay = 0.0
            _cp.cpBodySetVelocity(bp, (0.0, 0.0))
        elif speed > rr * self._rest_speed_factor:
            ax = gx - rr * vx / speed
            ay = gy - rr * vy / speed
        else:
            gmag = math.sqrt(gx * gx + gy * gy)
            if gmag <= rr:  # rolling resistance holds the ball at rest
                ax = ay = 0.0
                _cp.cpBodySetVelocity(bp, (0.0, 0.0))
            else:
                ax = gx - rr * gx / gmag
                ay = gy - rr * gy / gmag
        sp = self._space_ptr
        _cp.cpSpaceSetGravity(sp, (ax, ay))
        h = self._h
        space_step = _cp.cpSpaceStep
        for _ in range(cfg.substeps):
            space_step(sp, h)
        p = _cp.cpBodyGetPosition(bp)
        x, y = p.x, p.y
        self.position = (x, y)
        self.hole = hole = self.holes.find(x, y)
        if hole >= 0:
            _cp.cpBodySetVelocity(bp, (0.0, 0.0))
            self.velocity = (0.0, 0.0)
        else:
            v = _cp.cpBodyGetVelocity(bp)
            self.velocity = (v.x, v.y)
        return hole

    def contacts(self) -> list[WallContact]:
        """The walls the ball touches after the last step, with normals from wall to ball."""
        return ball_contacts(self.body, self._wall_index)


def ball_contacts(body: pymunk.Body, wall_index: dict[pymunk.Shape, int]) -> list[WallContact]:
    found: list[WallContact] = []

    def visit(arb: pymunk.Arbiter) -> None:
        a, b = arb.shapes
        n = arb.normal  # points from shape a to shape b
        if a.body is body:
            found.append(WallContact(wall_index[b], (-n.x, -n.y)))
        else:
            found.append(WallContact(wall_index[a], (n.x, n.y)))

    body.each_arbiter(visit)
    return sorted(found, key=lambda c: c.wall)
