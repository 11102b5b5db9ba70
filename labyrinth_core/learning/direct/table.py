"""The sparse Q table of many learners, with soft-max selection and the Q update, all vectorised.

Every learner's cells live in one index (`cellindex.CellIndex`), keyed by `learner * n_cells +
cell key`, whose values are rows of one growing (rows, 9) array of Q values. Row 0 is not a
cell: it holds Qinit for every action and stands for all the cells not created yet, so a
lookup is one index lookup for all learners and one gather. A cell is created when it is
first updated.
"""

from __future__ import annotations

import numpy as np

from .cellindex import CellIndex
from .config import DirectQConfig

N_ACTIONS = 9


def action_deltas(step: float) -> np.ndarray:
    """(9, 2): action a changes tilt x by (a // 3 - 1)·step and tilt y by (a % 3 - 1)·step."""
    return np.array([[(a // 3 - 1) * step, (a % 3 - 1) * step] for a in range(N_ACTIONS)])


def nearest_actions(tilt_change: np.ndarray, step: float) -> np.ndarray:
    """The action whose tilt change is nearest to each recorded one (N, 2) -> (N,)."""
    k = np.clip(np.rint(np.asarray(tilt_change, dtype=float) / step), -1, 1).astype(np.int64) + 1
    return k[:, 0] * 3 + k[:, 1]


def softmax_choice(q: np.ndarray, u: np.ndarray, q_init: float, tau: float) -> np.ndarray:
    """Actions (B,) drawn with P(a) ∝ exp((Q(a) - Qinit) / τ), one uniform in [0, 1) per row of q (B, 9).

    The action is the first whose cumulative weight exceeds u times the total. The exponent
    stays far inside float range: Q lies between the worst penalties (a hole, -1,000, and
    -1 per step) and the whole path's progress reward (≈ 10 per cm), so |Q - Qinit| / τ < 700."""
    return SoftMax(len(q), q_init, tau).choose(q, u)


class SoftMax:
    """`softmax_choice` for B rows at a time, into buffers kept between calls (a learner step's choice).

    The weights are laid out (9, B), one contiguous row per action, where numpy's ufuncs and
    its running sum along axis 0 are quickest on few columns; the arithmetic is the same, in the
    same order, so the draws are bit for bit those of the plain formula."""

    def __init__(self, n: int, q_init: float, tau: float) -> None:
        self.q_init, self.tau = q_init, tau
        self.rows = np.empty((n, N_ACTIONS))  # the gathered Q rows, for callers that gather into it
        self._w = np.empty((N_ACTIONS, n))
        self._below = np.empty((N_ACTIONS - 1, n), dtype=bool)
        self._threshold = np.empty(n)

    def choose(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Actions (B,) for the Q rows q (B, 9) and uniforms u (B,)."""
        w = self._w
        np.subtract(q.T, self.q_init, out=w)
        np.divide(w, self.tau, out=w)
        np.exp(w, out=w)
        np.add.accumulate(w, axis=0, out=w)  # sequential sums, as np.cumsum along the row
        np.multiply(u, w[-1], out=self._threshold)
        # Counting the first 8 cumulative weights below u·total is counting all 9, capped at 8.
        np.less(w[:-1], self._threshold, out=self._below)
        return np.add.reduce(self._below, axis=0, dtype=np.intp)


def td_targets(reward: np.ndarray, lookahead: np.ndarray, terminal: np.ndarray) -> np.ndarray:
    """The update's targets: r + γ·max_a Q(s', a) (`lookahead`), or just r where the step ended
    the chain (a hole, the goal)."""
    return np.where(terminal, reward, lookahead)


class QTable:
    """The Q values of `n_learners` learners over `n_cells` cells each."""

    def __init__(self, cfg: DirectQConfig, n_learners: int, n_cells: int, capacity: int = 1 << 16) -> None:
        self.cfg = cfg
        self.n_learners = n_learners
        self.n_cells = n_cells
        self.index = CellIndex()  # global key -> row
        self.q = np.full((max(capacity, 2), N_ACTIONS), cfg.q_init)
        self._offsets = np.arange(n_learners, dtype=np.int64) * n_cells

    def global_keys(self, keys: np.ndarray) -> np.ndarray:
        """Learner b's cell key for board b, as the index's keys."""
        return keys + self._offsets

    def lookup(self, gkeys: np.ndarray) -> np.ndarray:
        """Rows of the cells (0 for cells not created yet)."""
        return self.index.rows_of(gkeys)

    def create(self, gkeys: list[int]) -> np.ndarray:
        """New cells for these distinct keys (all actions at Qinit); their rows."""
        first = len(self.index) + 1
        end = first + len(gkeys)
        rows = np.arange(first, end, dtype=np.intp)
        if end > len(self.q):  # grown by a quarter: a copy per cell every few growths, little unused room
            grown = np.full((max(end, len(self.q) + len(self.q) // 4), N_ACTIONS), self.cfg.q_init)
            grown[: len(self.q)] = self.q
            self.q = grown
        self.index.add(gkeys, rows.tolist())
        return rows

    def update(self, rows: np.ndarray, actions: np.ndarray, targets: np.ndarray) -> None:
        """Q(s, a) += α (target - Q(s, a)) on distinct created rows."""
        self.update_flat(rows * N_ACTIONS + actions, targets)

    def update_flat(self, flat: np.ndarray, targets: np.ndarray) -> None:
        """`update` at flat indices row·9 + action of the Q array (one gather and one scatter)."""
        q = self.q.reshape(-1)  # a view: the array is contiguous
        q_sa = q[flat]
        change = targets - q_sa
        change *= self.cfg.alpha
        change += q_sa  # q_sa + α (target - q_sa), in the same order
        q[flat] = change

    # -- size ------------------------------------------------------------------------------
    @property
    def cells(self) -> int:
        return len(self.index)

    def cells_of(self) -> np.ndarray:
        """Cells created, per learner."""
        return np.bincount(self.index.keys_by_row() // self.n_cells, minlength=self.n_learners)

    def bytes_per_cell(self) -> float:
        """Memory per created cell: its Q row and its share of the index (unused room of the Q array aside)."""
        if not self.cells:
            return 0.0
        return N_ACTIONS * self.q.itemsize + self.index.nbytes() / self.cells

    def nbytes(self) -> int:
        """Memory the table holds: the whole Q array (its unused room included) and the index."""
        return self.q.nbytes + self.index.nbytes()

    # -- the cells as plain arrays, for checkpoints (no pickle) ---------------------------
    def export(self, copy: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Every created cell's global key (learner * n_cells + cell key) and its Q row, in creation order
        (the Q rows a view of the table's own array if not `copy`: valid until the table changes)."""
        q = self.q[1 : self.cells + 1]
        return self.index.keys_by_row(), q.copy() if copy else q

    def load(self, keys: np.ndarray, q: np.ndarray) -> None:
        """Cells as `export` gave them, into an empty table."""
        if self.cells:
            raise ValueError("the table already has cells")
        if len(keys) != len(q) or keys.size and not 0 <= keys.min() <= keys.max() < self.n_learners * self.n_cells:
            raise ValueError("cell keys and Q rows do not fit this table")
        if len(np.unique(keys)) != len(keys):
            raise ValueError("cell keys repeat")
        self.index.load(keys)
        self.q = np.full((max(len(keys) + len(keys) // 4 + 2, len(self.q)), N_ACTIONS), self.cfg.q_init)
        self.q[1 : len(keys) + 1] = q
