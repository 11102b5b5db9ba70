"""B independent boards of one maze stepped together, bit-identical to `BoardSim`.

The boards' balls share one ShapeFilter group, so they never touch each other, and live in
a few pymunk spaces of at most `balls_per_space` balls each: balls that start on the same
spot all overlap in the broad phase, and the cost of those pairs grows with the square of
the crowd. `pymunk.batch` reads and writes all bodies of a space in one call; the rest of
the model is the same arithmetic as `BoardSim.step`, on numpy arrays.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb

from .maze import Maze
from .physics import (
    BoardState,
    HoleLookup,
    PhysicsConfig,
    WallContact,
    _add_walls,
    _new_ball,
    _new_space,
    ball_contacts,
    cos_small,
    sin_small,
)

_STATE = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_VEL_FORCE = pb.BodyFields.VELOCITY | pb.BodyFields.FORCE


class _Group:
    """One pymunk space holding the balls of boards [lo, hi)."""

    def __init__(self, maze: Maze, cfg: PhysicsConfig, lo: int, hi: int) -> None:
        self.lo, self.hi = lo, hi
        self.space = _new_space(cfg)
        self.wall_index = _add_walls(self.space, maze, cfg)
        self.bodies = [_new_ball(self.space, maze) for _ in range(hi - lo)]
        # Records come in the space's own body order; find where each ball sits in it.
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        order = list(np.frombuffer(ids.int_buf(), dtype=np.int64))
        self.rows = np.array([order.index(b.id) for b in self.bodies])
        self.n_records = len(order)
        self.read_buf = pb.Buffer()
        self.vel_force = np.zeros((self.n_records, 4))  # vx, vy, fx, fy per record
        self.force = np.zeros((self.n_records, 2))
        self.vf_buf = pb.Buffer()
        self.vf_buf.set_float_buf(self.vel_force)
        self.f_buf = pb.Buffer()
        self.f_buf.set_float_buf(self.force)

    def read(self, pos: np.ndarray, vel: np.ndarray) -> None:
        self.read_buf.clear()
        pb.get_space_bodies(self.space, _STATE, self.read_buf)
        rec = np.frombuffer(self.read_buf.float_buf()).reshape(self.n_records, 4)[self.rows]
        pos[self.lo : self.hi] = rec[:, 0:2]
        vel[self.lo : self.hi] = rec[:, 2:4]


class BatchedBoardSim:
    """B boards in lockstep. Arrays are (B, 2): `position`, `velocity`, `tilt`; `hole` is (B,)."""

    def __init__(
        self, maze: Maze, n_boards: int, config: PhysicsConfig | None = None, balls_per_space: int = 32
    ) -> None:
        if n_boards < 1:
            raise ValueError("n_boards must be at least 1")
        self.maze = maze
        self.config = cfg = config or PhysicsConfig()
        self.n = n_boards
        self.groups = [
            _Group(maze, cfg, lo, min(lo + balls_per_space, n_boards)) for lo in range(0, n_boards, balls_per_space)
        ]
        self.holes = HoleLookup(maze)
        self._h = cfg.dt / cfg.substeps
        self._g57 = 5.0 / 7.0 * cfg.gravity
        self._rate = cfg.max_tilt_rate * cfg.dt
        self.position = np.zeros((n_boards, 2))
        self.velocity = np.zeros((n_boards, 2))
        self.tilt = np.zeros((n_boards, 2))
        self.hole = np.full(n_boards, -1)
        self.reset()

    def reset(self, states: list[BoardState] | None = None, boards: np.ndarray | list[int] | None = None) -> None:
        """Put boards (all by default) into the given states (the maze start by default)."""
        idx = np.arange(self.n) if boards is None else np.asarray(boards, dtype=int)
        if states is None:
            states = [BoardState(position=self.maze.start)] * len(idx)
        if len(states) != len(idx):
            raise ValueError(f"{len(states)} states for {len(idx)} boards")
        for b, st in zip(idx, states):
            g = self.groups[b // len(self.groups[0].bodies)]
            body = g.bodies[b - g.lo]
            body.position = st.position
            body.velocity = st.velocity
            g.space.reindex_shapes_for_body(body)
            self.position[b] = st.position
            self.velocity[b] = st.velocity
            self.tilt[b] = st.tilt
            self.hole[b] = self.holes.find(float(st.position[0]), float(st.position[1]))

    def state(self, board: int) -> BoardState:
        p, v, t = self.position[board], self.velocity[board], self.tilt[board]
        return BoardState((float(p[0]), float(p[1])), (float(v[0]), float(v[1])), (float(t[0]), float(t[1])))

    def step(self, commands: np.ndarray) -> np.ndarray:
        """One control step for every board; commands is (B, 2). Returns `hole` (B,)."""
        cfg = self.config
        m, r = cfg.max_tilt, self._rate
        cmd = np.clip(np.asarray(commands, dtype=float).reshape(self.n, 2), -m, m)
        tilt = np.clip(self.tilt + np.clip(cmd - self.tilt, -r, r), -m, m)
        self.tilt = tilt
        g57 = self._g57
        g = g57 * sin_small(tilt)  # (B, 2)
        tx, ty = tilt[:, 0], tilt[:, 1]
        rr = g57 * cfg.rolling_resistance * cos_small(tx) * cos_small(ty)
        vel = self.velocity
        speed = np.sqrt(vel[:, 0] * vel[:, 0] + vel[:, 1] * vel[:, 1])
        gmag = np.sqrt(g[:, 0] * g[:, 0] + g[:, 1] * g[:, 1])
        fallen = self.hole >= 0
        moving = ~fallen & (speed > rr * cfg.dt)
        held = ~fallen & ~moving & (gmag <= rr)
        starting = ~fallen & ~moving & ~held
        with np.errstate(invalid="ignore", divide="ignore"):
            acc = np.where(
                moving[:, None],
                g - rr[:, None] * vel / speed[:, None],
                np.where(starting[:, None], g - rr[:, None] * g / gmag[:, None], 0.0),
            )
        vel[fallen | held] = 0.0
        h = self._h
        for grp in self.groups:
            sl = slice(grp.lo, grp.hi)
            grp.vel_force[grp.rows, 0:2] = vel[sl]
            grp.vel_force[grp.rows, 2:4] = acc[sl]
            grp.force[grp.rows] = acc[sl]
            pb.set_space_bodies(grp.space, _VEL_FORCE, grp.vf_buf)
            grp.space.step(h)
            for _ in range(cfg.substeps - 1):
                pb.set_space_bodies(grp.space, pb.BodyFields.FORCE, grp.f_buf)  # pymunk clears forces each step
                grp.space.step(h)
            grp.read(self.position, self.velocity)
        self.hole = self.holes.find_many(self.position, self.maze.hole_centres, self.maze.hole_radii)
        self.velocity[self.hole >= 0] = 0.0
        return self.hole

    def contacts(self, board: int) -> list[WallContact]:
        g = self.groups[board // len(self.groups[0].bodies)]
        return ball_contacts(g.bodies[board - g.lo], g.wall_index)
