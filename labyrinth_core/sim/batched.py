"""B independent boards of one maze stepped together, bit-identical to `BoardSim`.

The boards' balls share one ShapeFilter group, so they never touch each other, and live in
a few pymunk spaces of at most `balls_per_space` balls each: balls that start on the same
spot all overlap in the broad phase, and the cost of those pairs grows with the square of
the crowd. `pymunk.batch`'s iterators write the forces of all bodies of a space, and read
back their positions and velocities, in one C call each, through arrays shared by all
spaces; the rest of the model is the same arithmetic as `BoardSim.step`, in two numba kernels
(`_before_chipmunk`: the tilt's rate limit, its pull and rolling resistance into the forces,
balls held at rest or in a hole stopped; `_take_states`: the new states read in, and the hole
test). Each kernel is a plain loop over the boards with `BoardSim`'s branches, in IEEE double
arithmetic (no fastmath: no fused or reordered operations), so the trajectories are BoardSim's
to the bit (a test).

Where the time goes (`labyrinth bench qlearn` prints it for a learning run): Chipmunk's own
work, ≈ 0.3 µs per ball per substep for a ball touching walls, and the Python calls into it
(≈ 10 per control step and space) are most of a step; the kernels take a few µs for 30 boards.
"""

from __future__ import annotations

import math

import numba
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
    forget_position_correction,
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
        """The records as a flat float array, valid until the next get() (the given array, if any)."""
        self.floats.num = 0
        _cp.cpSpaceEachBody(self._space, _GET_BODIES, self.data)
        arr = self.floats
        if self._view is None or arr.arr != self._view_ptr or self._view.size != arr.num:
            self._view_ptr = arr.arr
            self._view = np.frombuffer(ffi.buffer(arr.arr, ffi.sizeof("cpFloat") * arr.num), dtype=np.float64)
        return self._view


class _Group:
    """One pymunk space holding the balls of boards [lo, hi); its records are rows [first, first +
    n_records) of the simulator's shared force, velocity and state arrays (`attach`)."""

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
        self.n_records = n_records

    def attach(self, first: int, force: np.ndarray, vel: np.ndarray, state: np.ndarray) -> None:
        """Transfer through rows [first, first + n_records) of the shared (records, 2), (records, 2) and
        (records + spare, 4) arrays (views: the buffers are the arrays themselves)."""
        rows = slice(first, first + self.n_records)
        self.force = force[rows]  # written before every substep (Chipmunk clears forces)
        self.vel = vel[rows]  # sent only when a ball was stopped
        self.force_io = _BodyIO(self.space, pb.BodyFields.FORCE, self.force)
        self.vel_io = _BodyIO(self.space, pb.BodyFields.VELOCITY, self.vel)
        # Read into our own rows too: one spare record keeps pymunk's push from ever growing the buffer.
        self.state = state[first : first + self.n_records + 1]
        self.state_io = _BodyIO(self.space, pb.BodyFields.POSITION | pb.BodyFields.VELOCITY, self.state)
        self.state_io.get()
        at = int(ffi.cast("uintptr_t", self.state_io.floats.arr))
        if at != self.state.ctypes.data or self.state_io.floats.num != 4 * self.n_records:
            raise RuntimeError("pymunk did not read the bodies into the given buffer")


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
        # Every space's body records in three shared arrays; board b's ball is record _rec_row[b].
        firsts = np.cumsum([0] + [g.n_records for g in self.groups])
        self._force = np.zeros((firsts[-1], 2))
        self._vel = np.zeros((firsts[-1], 2))
        self._rec = np.zeros((firsts[-1] + 1, 4))  # x, y, vx, vy; a spare last row (see _Group.attach)
        for g, first in zip(self.groups, firsts[:-1].tolist()):
            g.attach(first, self._force, self._vel, self._rec)
        self._rec_row = np.concatenate([np.arange(g.hi - g.lo) + f for g, f in zip(self.groups, firsts)]).astype(
            np.intp
        )
        self._dirty = np.zeros(n_spaces, dtype=np.bool_)  # spaces with a ball stopped this step
        self.holes = HoleLookup(maze)
        self._hole_grid = _HoleGrid(self.holes, *_near_hole_table(maze))
        self._h = cfg.dt / cfg.substeps
        self._dt = cfg.dt
        # max tilt, max tilt change per step, dt; the tilt polynomials highest power first (terms, 4):
        # sin x, sin y, cos x (scaled), cos y, as physics.tilt_accelerations
        self._limits = np.array([cfg.max_tilt, cfg.max_tilt_rate * cfg.dt, cfg.dt])
        self._k_desc = np.ascontiguousarray(tilt_coefficients(cfg)[::-1])
        self._st = np.zeros((4, n))  # x, y, vx, vy
        self._tt = np.zeros((2, n))  # tx, ty
        self.position = self._st[0:2].T
        self.velocity = self._st[2:4].T
        self.tilt = self._tt.T
        self.hole = np.full(n, -1)
        self._n_fallen = 0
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
            forget_position_correction(body)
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
        self.advance(commands)
        self._n_fallen = _take_states(self._rec, self._rec_row, self._st, self.hole, *self._hole_grid.arrays)
        return self.hole

    def advance(self, commands: np.ndarray) -> None:
        """The step up to Chipmunk's new states, which `_rec` then holds (`step` reads them in)."""
        cmd = np.asarray(commands, dtype=np.float64)
        if cmd.shape != (self.n, 2) or not cmd.flags.c_contiguous:
            cmd = np.ascontiguousarray(cmd.reshape(self.n, 2))
        if not _before_chipmunk(
            cmd,
            self._tt,
            self._st,
            self.hole,
            self._limits,
            self._k_desc,
            self._force,
            self._vel,
            self._rec_row,
            self._group_of,
            self._dirty,
        ):
            raise ValueError("tilt commands must not be NaN")
        h = self._h
        substeps = range(self.config.substeps)
        space_step, each_body = _cp.cpSpaceStep, _cp.cpSpaceEachBody
        dirty = self._dirty
        for gi, grp in enumerate(self.groups):
            if dirty[gi]:
                grp.vel_io.set()
            sp = grp.space_ptr
            fio = grp.force_io
            floats, data = fio.floats, fio.data
            for _ in substeps:  # Chipmunk clears the forces at every step: set them each time
                floats.num = 0
                each_body(sp, _SET_BODIES, data)
                space_step(sp, h)
            sio = grp.state_io
            sio.floats.num = 0
            each_body(sp, _GET_BODIES, sio.data)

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


class _HoleGrid:
    """`HoleLookup` as arrays for the kernels: the near-hole table (a cheap first test), and the
    lookup's own grid of candidate holes (`HoleLookup._cells`) as a dense grid of lists."""

    def __init__(self, holes: HoleLookup, near: np.ndarray, near_cell: float) -> None:
        cells = holes._cells
        i0 = min((i for i, _ in cells), default=0)
        j0 = min((j for _, j in cells), default=0)
        ni = max((i for i, _ in cells), default=-1) - i0 + 1
        nj = max((j for _, j in cells), default=-1) - j0 + 1
        start = np.zeros(ni * nj + 1, dtype=np.intp)
        lists = [cells.get((i0 + c // nj, j0 + c % nj), ()) for c in range(ni * nj)]
        start[1:] = np.cumsum([len(c) for c in lists])
        cands = np.array([k for c in lists for k in c], dtype=np.intp)
        geom = np.array([1.0 / near_cell, near.shape[0] - 1.0, near.shape[1] - 1.0, holes.cell, i0, j0, ni, nj])
        centres = np.array(holes.centres, dtype=np.float64).reshape(-1, 2)
        radii_sq = np.array(holes.radii_sq, dtype=np.float64)
        self.arrays = (near, geom, start, cands, centres, radii_sq)


@numba.njit(cache=True, nogil=True)
def _clamp(v: float, lo: float, hi: float) -> float:
    """min(max(v, lo), hi), as numpy's maximum and minimum (and Python's) for numbers."""
    if v < lo:
        v = lo
    if v > hi:
        v = hi
    return v


@numba.njit(cache=True, nogil=True)
def _before_chipmunk(cmd, tilt, st, hole, limits, k, force, vel, rec_row, group_of, dirty) -> bool:
    """`BoardSim.step` up to Chipmunk, for every board: the tilt follows the command at a limited rate,
    the tilt's pull less rolling resistance becomes the ball's force (its record in `force`), and
    a ball that is held at rest or lies in a hole is stopped (its velocity 0 in `st` and `vel`,
    its space marked `dirty`). False, with nothing changed, if a command is NaN."""
    n = st.shape[1]
    for b in range(n):
        if math.isnan(cmd[b, 0]) or math.isnan(cmd[b, 1]):
            return False
    m, r, dt = limits[0], limits[1], limits[2]
    dirty[:] = False
    for b in range(n):
        tx = tilt[0, b]
        ty = tilt[1, b]
        tx = _clamp(tx + _clamp(_clamp(cmd[b, 0], -m, m) - tx, -r, r), -m, m)
        ty = _clamp(ty + _clamp(_clamp(cmd[b, 1], -m, m) - ty, -r, r), -m, m)
        tilt[0, b] = tx
        tilt[1, b] = ty
        # Tilt accelerations: physics.tilt_accelerations, Horner's rule from the highest power.
        ux = tx * tx
        uy = ty * ty
        px = ux * k[0, 0] + k[1, 0]
        py = uy * k[0, 1] + k[1, 1]
        pr = ux * k[0, 2] + k[1, 2]
        pc = uy * k[0, 3] + k[1, 3]
        for i in range(2, k.shape[0]):
            px = px * ux + k[i, 0]
            py = py * uy + k[i, 1]
            pr = pr * ux + k[i, 2]
            pc = pc * uy + k[i, 3]
        gx = tx * px
        gy = ty * py
        rr = pr * pc
        # Rolling resistance opposes the motion: a = g - rr·d/|d| with d the velocity, or, for a
        # ball too slow for that (|v| <= rr·dt), d = g: it starts rolling downhill, unless
        # rolling resistance holds it (|g| <= rr).
        vx = st[2, b]
        vy = st[3, b]
        norm = math.sqrt(vx * vx + vy * vy)
        dx, dy = vx, vy
        held = False
        if norm <= rr * dt:
            dx, dy = gx, gy
            norm = math.sqrt(gx * gx + gy * gy)
            held = norm <= rr
        norm = max(norm, _TINY)
        ax = gx - rr * dx / norm
        ay = gy - rr * dy / norm
        if held or hole[b] >= 0:  # a fallen ball stays put until the caller moves it
            ax = ay = 0.0
            st[2, b] = 0.0
            st[3, b] = 0.0
            dirty[group_of[b]] = True
        row = rec_row[b]
        force[row, 0] = ax
        force[row, 1] = ay
        vel[row, 0] = st[2, b]
        vel[row, 1] = st[3, b]
    return True


@numba.njit(cache=True, nogil=True)
def _hole_at(x, y, near, geom, start, cands, centres, radii_sq) -> int:
    """`HoleLookup.find`: the hole the point is in, or -1 (the near-hole table rules out most points)."""
    i = int(_clamp(x * geom[0], 0.0, geom[1]))
    j = int(_clamp(y * geom[0], 0.0, geom[2]))
    if not near[i, j]:
        return -1
    i = int(x // geom[3]) - int(geom[4])
    j = int(y // geom[3]) - int(geom[5])
    ni, nj = int(geom[6]), int(geom[7])
    if i < 0 or i >= ni or j < 0 or j >= nj:
        return -1
    c = i * nj + j
    for p in range(start[c], start[c + 1]):
        k = cands[p]
        cx = centres[k, 0]
        cy = centres[k, 1]
        if (x - cx) * (x - cx) + (y - cy) * (y - cy) < radii_sq[k]:
            return k
    return -1


@numba.njit(cache=True, nogil=True)
def _take_states(rec, rec_row, st, hole, near, geom, start, cands, centres, radii_sq) -> int:
    """Chipmunk's new states into `st`, and the hole of every ball (a fallen ball's velocity set to 0);
    how many balls are in a hole."""
    fallen = 0
    for b in range(st.shape[1]):
        row = rec_row[b]
        x = rec[row, 0]
        y = rec[row, 1]
        st[0, b] = x
        st[1, b] = y
        st[2, b] = rec[row, 2]
        st[3, b] = rec[row, 3]
        k = _hole_at(x, y, near, geom, start, cands, centres, radii_sq)
        hole[b] = k
        if k >= 0:
            st[2, b] = 0.0
            st[3, b] = 0.0
            fallen += 1
    return fallen
