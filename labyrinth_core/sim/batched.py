"""B independent boards of one maze stepped together, bit-identical to `BoardSim`.

The boards' balls share one ShapeFilter group, so they never touch each other, and live in
a few pymunk spaces of at most `balls_per_space` balls each: balls that start on the same
spot all overlap in the broad phase, and the cost of those pairs grows with the square of
the crowd. `pymunk.batch`'s iterators write the forces of all bodies of a space, and read
back their positions and velocities, in one C call each; the rest of the model is the
same arithmetic as `BoardSim.step`, on numpy arrays.

Where the time goes (`labyrinth bench sim` prints it): Chipmunk's own work, ≈ 0.3 µs per
ball per substep for a ball touching walls (most do, under a random policy), is the floor;
around it, a control step costs ≈ 30 µs of numpy calls (about 45, on preallocated
contiguous arrays) plus ≈ 5 µs of calls into Chipmunk per space. So at B = 30 the two
halves are about equal, and at B = 256 Chipmunk is ~85 % of the time.

Every branch of `BoardSim.step` is computed for all boards at once and selected with masks
(a ball pressed into a corner is "too slow to roll" at every step: that is common); the
rare cases (a ball in a hole, a ball held at rest) are patched on the rows they concern.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pb
from pymunk._chipmunk_cffi import ffi
from pymunk._chipmunk_cffi import lib as _cp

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
    tilt_coefficients,
)

_SET_BODIES = ffi.addressof(_cp, "pmSpaceBodySetIteratorFuncBatched")
_GET_BODIES = ffi.addressof(_cp, "pmSpaceBodyGetIteratorFuncBatched")
_TINY = 1e-300  # stands in for a zero speed in a division whose result is then replaced


class _BodyIO:
    """A reusable `pymunk.batch` transfer of some body fields for every body of one space.

    pymunk.batch.set_space_bodies/get_space_bodies allocate their descriptor on every call;
    this keeps one, which halves the cost of a transfer (≈ 0.5 µs instead of ≈ 1.5 µs).
    """

    def __init__(self, space: pymunk.Space, fields: pb.BodyFields, array: np.ndarray | None = None) -> None:
        self._space = space._space
        self.buffer = pb.Buffer()
        if array is not None:  # setter: records come from our own array
            self.buffer.set_float_buf(array)
        self.floats = self.buffer._float_arr
        self.data = ffi.new("pmBatchedData *")
        self.data.fields = fields.value
        self.data.floatArray = self.floats
        self.data.intArray = self.buffer._int_arr
        self._view: np.ndarray | None = None
        self._view_ptr = None

    def set(self) -> None:
        self.floats.num = 0
        _cp.cpSpaceEachBody(self._space, _SET_BODIES, self.data)

    def get(self) -> np.ndarray:
        """The records as a flat float array, valid until the next get()."""
        self.floats.num = 0
        _cp.cpSpaceEachBody(self._space, _GET_BODIES, self.data)
        arr = self.floats
        if self._view is None or arr.arr != self._view_ptr or self._view.size != arr.num:
            self._view_ptr = arr.arr
            self._view = np.frombuffer(ffi.buffer(arr.arr, ffi.sizeof("cpFloat") * arr.num), dtype=np.float64)
        return self._view


class _Group:
    """One pymunk space holding the balls of boards [lo, hi)."""

    def __init__(self, maze: Maze, cfg: PhysicsConfig, lo: int, hi: int) -> None:
        self.lo, self.hi = lo, hi
        self.space = _new_space(cfg)
        self.wall_index = _add_walls(self.space, maze, cfg)
        self.bodies = [_new_ball(self.space, maze) for _ in range(hi - lo)]
        self.space.step(0.0)  # pymunk's one-off checks of new bodies (a zero step moves nothing)
        self.space_ptr = self.space._space
        # Records come in the space's own body order (the static body among them); the
        # balls must be rows 0..m-1 in the order added, so that slices replace fancy indexing.
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        order = list(np.frombuffer(ids.int_buf(), dtype=np.uintp))
        n_records = len(order)
        if [order.index(b.id) for b in self.bodies] != list(range(hi - lo)):
            raise RuntimeError("pymunk lists this space's bodies in an unexpected order")
        self.force = np.zeros((n_records, 2))  # written before every substep (Chipmunk clears forces)
        self.vel = np.zeros((n_records, 2))  # written only when a ball was stopped
        self.force_io = _BodyIO(self.space, pb.BodyFields.FORCE, self.force)
        self.vel_io = _BodyIO(self.space, pb.BodyFields.VELOCITY, self.vel)
        self.state_io = _BodyIO(self.space, pb.BodyFields.POSITION | pb.BodyFields.VELOCITY)
        self.n_records = n_records


class BatchedBoardSim:
    """B boards in lockstep. `position`, `velocity`, `tilt` are (B, 2) arrays; `hole` is (B,).

    The arrays are views of the simulator's own storage, updated in place by `step` and
    `reset`: copy them to keep a snapshot. Internally every quantity is stored per axis
    ((2, B) or (B,) rows, contiguous), the layout numpy's ufuncs run fastest on.
    """

    def __init__(
        self, maze: Maze, n_boards: int, config: PhysicsConfig | None = None, balls_per_space: int = 32
    ) -> None:
        if n_boards < 1:
            raise ValueError("n_boards must be at least 1")
        if balls_per_space < 1:
            raise ValueError("balls_per_space must be at least 1")
        self.maze = maze
        self.config = cfg = config or PhysicsConfig()
        self.n = n = n_boards
        n_spaces = math.ceil(n / balls_per_space)
        bounds = [round(i * n / n_spaces) for i in range(n_spaces + 1)]  # spread the balls evenly
        self.groups = [_Group(maze, cfg, lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:])]
        self._group_of = np.repeat(np.arange(n_spaces), np.diff(bounds))
        self.holes = HoleLookup(maze)
        near, self._near_cell = _near_hole_table(maze)
        self._near_hole = near
        self._h = cfg.dt / cfg.substeps
        self._dt = cfg.dt
        m, r = cfg.max_tilt, cfg.max_tilt_rate * cfg.dt
        # Constants as full arrays: numpy's ufuncs are quicker with arrays than with scalars.
        self._lim_m = (np.full((2, n), -m), np.full((2, n), m))
        self._lim_r = (np.full((2, n), -r), np.full((2, n), r))
        k = tilt_coefficients(cfg)  # (power, column): sin x, sin y, cos x (scaled), cos y
        self._k_desc = [np.repeat(row[:, None], n, axis=1) for row in k[::-1]]  # (4, n) each, highest power first
        self._st = np.zeros((4, n))  # x, y, vx, vy
        self._tt = np.zeros((2, n))  # tx, ty
        self.position = self._st[0:2].T
        self.velocity = self._st[2:4].T
        self.tilt = self._tt.T
        self.hole = np.full(n, -1)
        self._n_fallen = 0
        # Scratch arrays for step().
        self._a = np.zeros((2, n))
        self._u = np.zeros((4, n))
        self._p = np.zeros((4, n))
        self._g = np.zeros((2, n))
        self._rr = np.zeros(n)
        self._rrdt = np.zeros(n)
        self._d2 = np.zeros((2, n))
        self._dir = np.zeros((2, n))
        self._norm = np.zeros(n)
        self._gnorm = np.zeros(n)
        self._slow = np.zeros(n, dtype=bool)
        self._held = np.zeros(n, dtype=bool)
        self._acc = np.zeros((2, n))
        self._cell = np.zeros((2, n))
        self._cell_lo = np.zeros((2, n))
        self._cell_hi = np.array(near.shape, dtype=float)[:, None] - 1.0 + np.zeros((2, n))
        self.reset()

    def reset(self, states: list[BoardState] | None = None, boards: np.ndarray | list[int] | None = None) -> None:
        """Put boards (all by default) into the given states (the maze start by default)."""
        idx = np.arange(self.n) if boards is None else np.asarray(boards, dtype=int).reshape(-1)
        if states is None:
            states = [BoardState(position=self.maze.start)] * len(idx)
        if len(states) != len(idx):
            raise ValueError(f"{len(states)} states for {len(idx)} boards")
        for b, st in zip(idx.tolist(), states):
            g = self.groups[self._group_of[b]]
            body = g.bodies[b - g.lo]
            body.position = st.position
            body.velocity = st.velocity
            g.space.reindex_shapes_for_body(body)
            p, v = body.position, body.velocity
            self._st[:, b] = (p.x, p.y, v.x, v.y)
            self._tt[:, b] = st.tilt
            self.hole[b] = self.holes.find(p.x, p.y)
        self._n_fallen = int(np.count_nonzero(self.hole >= 0))

    @property
    def motion_rows(self) -> np.ndarray:
        """(4, B) rows x, y, vx, vy: the storage itself (read only; valid across steps)."""
        return self._st

    @property
    def tilt_rows(self) -> np.ndarray:
        """(2, B) rows tilt x, tilt y: the storage itself (read only; valid across steps)."""
        return self._tt

    @property
    def n_fallen(self) -> int:
        """How many balls are in a hole (the caller moves them with `reset`)."""
        return self._n_fallen

    def state(self, board: int) -> BoardState:
        x, y, vx, vy = self._st[:, board].tolist()
        tx, ty = self._tt[:, board].tolist()
        return BoardState((x, y), (vx, vy), (tx, ty))

    def step(self, commands: np.ndarray) -> np.ndarray:
        """One control step for every board; commands is (B, 2). Returns `hole` (B,)."""
        n = self.n
        cmd = np.asarray(commands, dtype=np.float64)
        if cmd.shape != (n, 2):
            cmd = cmd.reshape(n, 2)
        lo_m, hi_m = self._lim_m
        lo_r, hi_r = self._lim_r
        a, tilt = self._a, self._tt
        # The board follows the command at a limited rate: as BoardSim, min(max(.)) per axis.
        np.maximum(cmd.T, lo_m, out=a)
        np.minimum(a, hi_m, out=a)
        if math.isnan(np.add.reduce(a, axis=None)):
            raise ValueError("tilt commands must not be NaN")
        np.subtract(a, tilt, out=a)
        np.maximum(a, lo_r, out=a)
        np.minimum(a, hi_r, out=a)
        np.add(tilt, a, out=tilt)
        np.maximum(tilt, lo_m, out=tilt)
        np.minimum(tilt, hi_m, out=tilt)

        # Tilt accelerations: the polynomials of physics.tilt_accelerations, all four at once.
        u, p, k = self._u, self._p, self._k_desc
        np.multiply(tilt, tilt, out=u[0:2])
        u[2:4] = u[0:2]
        np.multiply(u, k[0], out=p)
        np.add(p, k[1], out=p)
        for row in k[2:]:
            np.multiply(p, u, out=p)
            np.add(p, row, out=p)
        g, rr = self._g, self._rr
        np.multiply(tilt, p[0:2], out=g)
        np.multiply(p[2], p[3], out=rr)

        # Rolling resistance opposes the motion: a = g - rr·d/|d| with d the velocity, or,
        # for a ball too slow for that (|v| <= rr·dt), d = g: it starts rolling downhill,
        # unless rolling resistance holds it (|g| <= rr). The same formulas as BoardSim.step.
        vel, d2, norm, slow = self._st[2:4], self._d2, self._norm, self._slow
        np.multiply(vel, vel, out=d2)
        np.add(d2[0], d2[1], out=norm)
        np.sqrt(norm, out=norm)
        np.multiply(rr, self._dt, out=self._rrdt)
        np.less_equal(norm, self._rrdt, out=slow)
        n_slow = np.count_nonzero(slow)
        direction = vel
        if n_slow:
            direction = self._dir
            np.copyto(direction, vel)
            np.copyto(direction, g, where=slow)
            np.multiply(g, g, out=d2)
            np.add(d2[0], d2[1], out=self._gnorm)
            np.sqrt(self._gnorm, out=self._gnorm)
            np.copyto(norm, self._gnorm, where=slow)
        acc = self._acc
        np.multiply(rr, direction, out=acc)
        np.maximum(norm, _TINY, out=norm)  # a zero norm only occurs where the result is replaced
        np.divide(acc, norm, out=acc)
        np.subtract(g, acc, out=acc)
        stopped = None
        if n_slow:
            held = self._held
            np.less_equal(self._gnorm, rr, out=held)
            np.logical_and(held, slow, out=held)
            if np.count_nonzero(held):
                stopped = np.flatnonzero(held)
                acc[:, stopped] = 0.0
        if self._n_fallen:  # a fallen ball stays put until the caller moves it
            fallen = np.flatnonzero(self.hole >= 0)
            acc[:, fallen] = 0.0
            stopped = fallen if stopped is None else np.concatenate([stopped, fallen])
        dirty: set[int] | tuple[()] = ()
        if stopped is not None:
            vel[:, stopped] = 0.0
            dirty = set(self._group_of[stopped].tolist())

        h = self._h
        substeps = range(self.config.substeps)
        space_step, each_body = _cp.cpSpaceStep, _cp.cpSpaceEachBody
        st = self._st
        for gi, grp in enumerate(self.groups):
            lo, hi = grp.lo, grp.hi
            mb = hi - lo
            np.copyto(grp.force[:mb], acc[:, lo:hi].T)
            if gi in dirty:
                np.copyto(grp.vel[:mb], vel[:, lo:hi].T)
                grp.vel_io.set()
            sp = grp.space_ptr
            fio = grp.force_io
            floats, data = fio.floats, fio.data
            for _ in substeps:  # Chipmunk clears the forces at every step: set them each time
                floats.num = 0
                each_body(sp, _SET_BODIES, data)
                space_step(sp, h)
            rec = grp.state_io.get()
            np.copyto(st[:, lo:hi], rec[: 4 * mb].reshape(mb, 4).T)

        self._find_holes()
        return self.hole

    def _find_holes(self) -> None:
        """`HoleLookup.find` for every ball: a table rules out most balls, the rest are tested exactly."""
        cell = self._cell
        np.multiply(self._st[0:2], 1.0 / self._near_cell, out=cell)
        np.maximum(cell, self._cell_lo, out=cell)
        np.minimum(cell, self._cell_hi, out=cell)
        ij = cell.astype(np.intp)
        cands = self._near_hole[ij[0], ij[1]].nonzero()[0]
        hole = self.hole
        if self._n_fallen:
            hole.fill(-1)
            self._n_fallen = 0
        if cands.size:
            find = self.holes.find
            xs, ys = self._st[0:2, cands].tolist()
            for b, x, y in zip(cands.tolist(), xs, ys):
                k = find(x, y)
                if k >= 0:
                    hole[b] = k
                    self._st[2:4, b] = 0.0
                    self._n_fallen += 1

    def contacts(self, board: int) -> list[WallContact]:
        g = self.groups[self._group_of[board]]
        return ball_contacts(g.bodies[board - g.lo], g.wall_index)


def _near_hole_table(maze: Maze, cell: float = 0.002) -> tuple[np.ndarray, float]:
    """A boolean table over the field: False where no point of the cell is in any hole.

    Conservative: cells are widened by a margin for rounding, and the outermost ring of
    cells (where positions off the field are clamped to) is always True.
    """
    width, height = maze.field_size
    nx, ny = int(math.ceil(width / cell)) + 1, int(math.ceil(height / cell)) + 1
    near = np.zeros((nx, ny), dtype=bool)
    near[0, :] = near[-1, :] = near[:, 0] = near[:, -1] = True
    margin = 1e-6
    x0 = np.arange(nx)[:, None] * cell - margin
    y0 = np.arange(ny)[None, :] * cell - margin
    x1, y1 = x0 + cell + 2 * margin, y0 + cell + 2 * margin
    for (cx, cy), radius in zip(maze.hole_centres, maze.hole_radii):
        dx = np.maximum(np.maximum(x0 - cx, cx - x1), 0.0)  # distance from the centre to the cell
        dy = np.maximum(np.maximum(y0 - cy, cy - y1), 0.0)
        near |= dx * dx + dy * dy <= (radius + margin) ** 2
    return near, cell
